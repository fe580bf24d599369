"""Golden regression: fixed runs give the same result files as when the set was written.

The set (``tests/golden/data``) and how to regenerate it are described in
``tests/golden/make_golden.py``. Arrays are compared bit for bit (dtype, shape and bytes),
JSON values exactly (floats included), CSV files as text. Only wall-clock fields differ
between two honest runs, and those are left out.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from golden.make_golden import DATA, cases, kept_files, run_case

#: JSON keys that hold wall-clock measurements, not results.
WALL_CLOCK = {"seconds"}


#: The cases over 10 s on an idle 2-core machine (the slow mark shows their cost).
SLOW_CASES = ("reproduce",)


def _without_wall_clock(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _without_wall_clock(v) for k, v in obj.items() if k not in WALL_CLOCK}
    if isinstance(obj, list):
        return [_without_wall_clock(v) for v in obj]
    return obj


def _assert_same_npz(new: Path, old: Path) -> None:
    with np.load(new, allow_pickle=False) as a, np.load(old, allow_pickle=False) as b:
        assert sorted(a.files) == sorted(b.files), f"{new.name}: arrays differ"
        for key in b.files:
            x, y = a[key], b[key]
            assert x.dtype == y.dtype and x.shape == y.shape, f"{new.name}[{key}]: dtype/shape"
            if x.tobytes() != y.tobytes():
                diff = np.nanmax(np.abs(x.astype(float) - y.astype(float))) if x.size else 0.0
                raise AssertionError(f"{new.name}[{key}] differs (max |diff| {diff:g})")


@pytest.mark.parametrize(
    "name",
    [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_CASES else n for n in sorted(cases())],
)
def test_golden_case(name: str, tmp_path: Path) -> None:
    out = run_case(name, tmp_path)
    golden = DATA / name
    expected = [p.relative_to(golden) for p in kept_files(golden)]
    assert expected, f"no golden files for {name}: run tests/golden/make_golden.py"
    assert [p.relative_to(out) for p in kept_files(out)] == expected
    for rel in expected:
        new, old = out / rel, golden / rel
        if rel.suffix == ".npz":
            _assert_same_npz(new, old)
        elif rel.suffix == ".json":
            got = _without_wall_clock(json.loads(new.read_text()))
            want = _without_wall_clock(json.loads(old.read_text()))
            assert got == want, f"{name}/{rel} differs"
        else:
            assert new.read_text() == old.read_text(), f"{name}/{rel} differs"
