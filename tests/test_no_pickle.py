"""No pickle anywhere in the package: results and weights are npz, JSON, CSV or TOML."""

from __future__ import annotations

import re
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "antislip"


def test_package_never_pickles() -> None:
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        text = path.read_text()
        if re.search(r"^\s*(import|from)\s+(c?pickle|dill|joblib|shelve)\b", text, re.M):
            offenders.append(f"{path.name}: imports a pickler")
        if re.search(r"allow_pickle\s*=\s*True", text):
            offenders.append(f"{path.name}: allow_pickle=True")
    assert offenders == []


def test_npz_reader_refuses_object_arrays(tmp_path: Path) -> None:
    import numpy as np
    import pytest

    from antislip.io import read_npz, write_npz

    path = tmp_path / "x.npz"
    np.savez(path, a=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ValueError, match="not a readable .npz"):
        read_npz(path)
    with pytest.raises(TypeError, match="without pickle"):
        write_npz(tmp_path / "y.npz", {"a": np.array([None], dtype=object)})
