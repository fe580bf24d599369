"""``bench/purepy.py``: the plain-Python rebuild of a numba kernel is faithful and numba-free."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import FunctionType, ModuleType

import numpy as np
from numpy.testing import assert_allclose

import antislip
from antislip.model.integrate import anti_slip_factors, simulate_open_loop
from antislip.model.params import VehicleParams


def _load_purepy() -> ModuleType:
    path = Path(__file__).resolve().parents[1] / "bench" / "purepy.py"
    spec = importlib.util.spec_from_file_location("antislip_bench_purepy", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


purepy = _load_purepy()


def _reachable(func: FunctionType, seen: set[int] | None = None) -> list[object]:
    """Every global value reachable from ``func`` through the functions it calls."""
    seen = set() if seen is None else seen
    out: list[object] = []
    if id(func) in seen:
        return out
    seen.add(id(func))
    for name in func.__code__.co_names:
        value = func.__globals__.get(name)
        out.append(value)
        if isinstance(value, FunctionType):
            out.extend(_reachable(value, seen))
    return out


def test_rebuild_contains_no_dispatcher() -> None:
    slow = purepy.pure_python(simulate_open_loop)
    assert isinstance(slow, FunctionType)
    reached = _reachable(slow)
    assert not any(purepy.is_dispatcher(v) for v in reached)
    assert sum(isinstance(v, FunctionType) for v in reached) >= 5  # the call tree was rebuilt
    # the package itself is untouched
    assert purepy.is_dispatcher(antislip.model.integrate.plant_step)


def test_rebuild_computes_the_same() -> None:
    p = VehicleParams().packed()
    field = antislip.road("road3", smoothing=0.4).arrays
    slow = purepy.pure_python(anti_slip_factors)
    for state in [(0.0, 0.1, 0.3, 1.0, 0.2), (2.0, 1.4, -1.0, 0.5, -0.7)]:
        assert_allclose(slow(*state, p, field), anti_slip_factors(*state, p, field), rtol=1e-14)
    s0 = np.array([0.0, -0.3, 0.5, 0.2, 0.0])
    u = np.tile([3.0, 2.0], (30, 1))
    args = (s0, u, np.zeros_like(u), p, 0, field, 0.01, 2)
    assert_allclose(
        purepy.pure_python(simulate_open_loop)(*args),
        simulate_open_loop(*args),
        rtol=1e-12,
        atol=1e-12,
    )


def test_rejects_plain_functions() -> None:
    import pytest

    with pytest.raises(TypeError, match="not a numba dispatcher"):
        purepy.pure_python(len)
