"""Hostile weights files: every case gives one AntislipInputError line, or loads exactly.

The checksum of a weights file is a plain sha256 anyone can recompute, so these cases
recompute it after each edit: what stands between a hostile file and the kernels is the
loader's own checking of every field, every zip entry and every ``.npy`` header. The cases
are generated per class (:func:`cases`): edited settings values with the checksum redone,
missing and unknown keys, edited state entries, zip structure (extra, missing, raw,
duplicate, compressed, encrypted, oversized members; a zip bomb), ``.npy`` headers, and
random byte flips and truncations of a valid file. A case *holds* when loading it raises
:class:`~antislip.errors.AntislipInputError` with one line naming the file, or returns a
controller equal to the one saved (a flip in a byte nothing reads).
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from antislip.control.dhp import N_STATE, S_COV, S_K, S_WA
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.control.weights_file import MAX_WEIGHTS_BYTES, read_weights_bytes
from antislip.errors import AntislipInputError
from antislip.model.params import VehicleParams

NAMES = ("format", "version", "meta", "state", "checksum")
#: Values no field of a weights file may hold, whatever its type (JSON spellings).
HOSTILE_VALUES: tuple[Any, ...] = (
    "Infinity", "-Infinity", "NaN", -1, 0, 1e308, -1e308, 10**400, 2**63, -(2**63), 1e-300,
    "0.1", True, False, None, [], {}, [1.0], {"a": 1}, 0.5, 1.5, 7,
)  # fmt: skip


def _npy(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(arr), allow_pickle=False)
    return buf.getvalue()


def _zip(members: list[tuple[str, bytes]], compress: int = zipfile.ZIP_STORED) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=compress) as zf:
        for name, data in members:
            zf.writestr(name, data)
    return buf.getvalue()


def _checksum(state: np.ndarray, meta: str) -> str:
    h = hashlib.sha256(np.ascontiguousarray(state, dtype="<f8").tobytes())
    h.update(meta.encode())
    return h.hexdigest()


def _base() -> tuple[DHPController, dict[str, Any], np.ndarray]:
    ctrl = DHPController(DHPSettings(model="rls"), seed=3)
    return ctrl, json.loads(ctrl._meta()), ctrl.state.copy()


def _file(meta: dict[str, Any] | str, state: np.ndarray, /, **override: np.ndarray) -> bytes:
    """A weights file of ``meta`` and ``state`` with a correct checksum (then overrides)."""
    text = meta if isinstance(meta, str) else json.dumps(meta, sort_keys=True)
    # json.dumps spells the floats inf and nan as Infinity and NaN: a hostile file may too.
    arrays = {
        "format": np.array("antislip-dhp-weights"),
        "version": np.array(1),
        "meta": np.array(text),
        "state": state,
        "checksum": np.array(_checksum(state, text)),
    }
    arrays.update(override)
    return _zip([(f"{k}.npy", _npy(v)) for k, v in arrays.items()])


def _set(meta: dict[str, Any], path: tuple[str, ...], value: Any) -> str:
    m = json.loads(json.dumps(meta))
    d = m
    for p in path[:-1]:
        d = d[p]
    d[path[-1]] = value
    text = json.dumps(m, sort_keys=True)
    if isinstance(value, str) and value in ("Infinity", "-Infinity", "NaN"):
        text = text.replace(json.dumps(value), value)  # the bare JSON constant
    return text


def _fields(meta: dict[str, Any]) -> Iterator[tuple[str, ...]]:
    for k, v in meta.items():
        if isinstance(v, dict):
            for kk in v:
                yield (k, kk)
        else:
            yield (k,)


# --- the cases, by class --------------------------------------------------------------------------


def cases() -> dict[str, list[tuple[str, bytes]]]:
    """Class -> [(label, file bytes)]: every hostile case of this suite but the hypothesis ones."""
    ctrl, meta, state = _base()
    out: dict[str, list[tuple[str, bytes]]] = {}
    out["settings values"] = [
        (f"{'.'.join(p)}={v!r:.12}", _file(_set(meta, p, v), state))
        for p in _fields(meta)
        for v in HOSTILE_VALUES
    ]
    keys: list[tuple[str, bytes]] = []
    for p in _fields(meta):
        m = json.loads(json.dumps(meta))
        d = m
        for q in p[:-1]:
            d = d[q]
        del d[p[-1]]
        keys.append((f"missing {'.'.join(p)}", _file(m, state)))
    for where in ((), ("settings",), ("vehicle",)):
        m = json.loads(json.dumps(meta))
        d = m
        for q in where:
            d = d[q]
        d["extra"] = 1.0
        keys.append((f"unknown key in {where or 'top'}", _file(m, state)))
    for text in ("[]", "1", '"x"', "null", "{", "[" * 5000 + "]" * 5000, "{}", "x" * 20000):
        keys.append((f"meta {text[:10]!r}", _file(text, state)))
    out["keys and JSON"] = keys
    states: list[tuple[str, bytes]] = []
    for i in (S_WA, S_WA + 7, S_COV, S_COV + 1, S_COV + 5, S_K, S_K + 1, N_STATE - 1):
        for v in (np.nan, np.inf, -np.inf, 1e300, -1e300, 1e14, -1.0, 0.5, -5.0):
            s = state.copy()
            s[i] = v
            states.append((f"state[{i}]={v}", _file(meta, s)))
    s = state.copy()
    s[S_COV : S_COV + 16] = -np.eye(4).ravel()
    states.append(("negative definite covariance", _file(meta, s)))
    for dtype in ("<f4", ">f8", "<i8", "<c16", "|b1"):
        states.append((f"state as {dtype}", _file(meta, state, state=state.astype(dtype))))
    for shape in ((N_STATE + 1,), (N_STATE - 1,), (1, N_STATE), (0,), ()):
        arr = np.resize(state, shape) if shape else np.array(1.0)
        states.append((f"state of shape {shape}", _file(meta, arr, state=arr)))
    out["state"] = states
    good = {k: _npy(v) for k, v in _arrays(_file(meta, state)).items()}

    def with_(*extra: tuple[str, bytes], drop: tuple[str, ...] = ()) -> list[tuple[str, bytes]]:
        return [*[(f"{k}.npy", good[k]) for k in NAMES if k not in drop], *extra]

    deflated = zipfile.ZIP_DEFLATED
    zips: list[tuple[str, bytes]] = [
        ("extra member", _zip(with_(("x.npy", good["version"])))),
        ("raw member", _zip(with_(("checksum", b"abc"), drop=("checksum",)))),
        ("missing member", _zip(with_(drop=("format",)))),
        ("path member", _zip(with_(("../state.npy", b"")))),
        ("compressed", _zip(with_(), deflated)),
        ("bomb", _zip(with_(("checksum.npy", bytes(50 * 2**20)), drop=("checksum",)), deflated)),
        ("too large", _zip(with_(("pad", bytes(MAX_WEIGHTS_BYTES))))),
        ("empty", b""),
        ("not a zip", b"PK\x03\x04" + bytes(100)),
        ("text", b"hello\n"),
    ]
    dup = io.BytesIO()
    with zipfile.ZipFile(dup, "w") as zf, pytest.warns(UserWarning):
        for k in NAMES:
            zf.writestr(f"{k}.npy", good[k])
        zf.writestr("state.npy", good["state"])
    zips.append(("duplicate member", dup.getvalue()))
    enc = bytearray(_zip([(f"{k}.npy", good[k]) for k in NAMES]))
    cd = enc.rfind(b"PK\x01\x02", 0)
    while cd >= 0:  # set the "encrypted" flag of every central directory entry
        enc[cd + 8] |= 0x01
        cd = enc.rfind(b"PK\x01\x02", 0, cd)
    zips.append(("encrypted flag", bytes(enc)))
    out["zip structure"] = zips
    heads: list[tuple[str, bytes]] = []
    pickled = io.BytesIO()
    np.lib.format.write_array(pickled, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    for name in NAMES:
        for label, raw in (
            ("object dtype (pickle)", pickled.getvalue()),
            ("bad magic", b"\x93NUMPX" + good[name][6:]),
            ("version 3", good[name][:6] + b"\x03\x00" + good[name][8:]),
            ("truncated header", good[name][:20]),
            ("truncated data", good[name][:-3]),
            (
                "huge shape",
                good[name]
                .replace(b"'shape': ()", b"'shape': (10**12,)")
                .replace(f"'shape': ({N_STATE},)".encode(), b"'shape': (100000000000,)"),
            ),
            ("header garbage", good[name][:10] + b"{" * 50 + good[name][60:]),
        ):
            members = [(f"{k}.npy", raw if k == name else good[k]) for k in NAMES]
            heads.append((f"{name}: {label}", _zip(members)))
        for arr in (
            np.array(b"x"),
            np.array([1, 2]),
            np.array(1.5),
            np.array("antislip-dhp-weights" * 2),
        ):
            members = [(f"{k}.npy", _npy(arr) if k == name else good[k]) for k in NAMES]
            heads.append((f"{name} = {arr!r}", _zip(members)))
    out["npy headers"] = heads
    return out


def _arrays(data: bytes) -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def held(load: Callable[[Path], DHPController], path: Path, data: bytes) -> bool:
    """Whether loading ``data`` from ``path`` refuses it in one line, or loads what it holds.

    A load holds when the controller's state and settings JSON are the file's own (read
    here by numpy, trusting nothing); where numpy cannot read the file, the valid base file's.
    """
    path.write_bytes(data)
    try:
        got = load(path)
    except AntislipInputError as exc:
        msg = str(exc)
        return "\n" not in msg and str(path) in msg and len(msg) < 600
    except Exception:
        return False
    ctrl, _, state = _base()
    try:
        arrays = _arrays(data)
        state, meta = arrays["state"], json.loads(str(arrays["meta"]))
    except Exception:
        meta = json.loads(ctrl._meta())
    return bool(np.array_equal(got.state, state)) and json.loads(got._meta()) == meta


ALL = [(cls, label, data) for cls, items in cases().items() for label, data in items]


@pytest.mark.parametrize(("cls", "label", "data"), ALL, ids=[f"{c}: {lb}" for c, lb, _ in ALL])
def test_hostile_case_holds(tmp_path: Path, cls: str, label: str, data: bytes) -> None:
    assert held(DHPController.load, tmp_path / "w.npz", data), (cls, label)


def test_the_valid_base_file_loads(tmp_path: Path) -> None:
    ctrl, meta, state = _base()
    path = tmp_path / "w.npz"
    path.write_bytes(_file(meta, state))
    got = DHPController.load(path)
    assert np.array_equal(got.state, state) and got.settings == ctrl.settings
    ctrl.save(path)  # what save writes loads too, and read_weights_bytes returns it whole
    assert read_weights_bytes(path) == path.read_bytes()


def test_a_weights_file_holds_only_the_five_members(tmp_path: Path) -> None:
    path = DHPController(seed=2).save(tmp_path / "w.npz")
    with zipfile.ZipFile(path) as zf:
        assert sorted(i.filename for i in zf.infolist()) == sorted(f"{k}.npy" for k in NAMES)
        assert {i.compress_type for i in zf.infolist()} == {zipfile.ZIP_STORED}
    assert path.stat().st_size < MAX_WEIGHTS_BYTES / 10


def test_a_bomb_is_refused_before_anything_is_inflated(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    bomb = dict(cases()["zip structure"])["bomb"]
    assert len(bomb) < MAX_WEIGHTS_BYTES
    path = tmp_path / "bomb.npz"
    path.write_bytes(bomb)

    def no_inflate(*args: object, **kwargs: object) -> None:
        raise AssertionError("a member was opened")

    monkeypatch.setattr(zipfile.ZipFile, "open", no_inflate)
    with pytest.raises(AntislipInputError, match="compressed"):
        DHPController.load(path)


def test_an_oversized_file_is_refused_from_its_size(tmp_path: Path) -> None:
    path = tmp_path / "big.npz"
    path.write_bytes(bytes(MAX_WEIGHTS_BYTES + 1))
    with pytest.raises(AntislipInputError, match=f"at most {MAX_WEIGHTS_BYTES}"):
        DHPController.load(path)


def test_a_folder_or_fifo_is_not_read(tmp_path: Path) -> None:
    import os

    with pytest.raises(AntislipInputError, match="folder"):
        DHPController.load(tmp_path)
    if hasattr(os, "mkfifo"):
        fifo = tmp_path / "fifo.npz"
        os.mkfifo(fifo)
        with pytest.raises(AntislipInputError, match="FIFO"):
            DHPController.load(fifo)


def test_seed_in_a_weights_file_is_an_integer_in_range(tmp_path: Path) -> None:
    _, meta, state = _base()
    path = tmp_path / "w.npz"
    for seed, ok in ((0, True), (2**63 - 1, True), (2**63, False), (-1, False), (1.0, False)):
        path.write_bytes(_file(_set(meta, ("seed",), seed), state))
        if ok:
            assert DHPController.load(path).seed == seed
        else:
            with pytest.raises(AntislipInputError, match="seed"):
                DHPController.load(path)


def test_the_vehicle_check_still_applies(tmp_path: Path) -> None:
    _, meta, state = _base()
    path = tmp_path / "w.npz"
    path.write_bytes(_file(meta, state))
    with pytest.raises(AntislipInputError, match="another vehicle"):
        DHPController.load(path, params=VehicleParams(m_c=100.0))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_byte_flips_and_truncations_hold(tmp_path_factory: Any, data: Any) -> None:
    _, meta, state = _base()
    raw = bytearray(_file(meta, state))
    n_flips = data.draw(st.integers(0, 4))
    for _ in range(n_flips):
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i] ^= data.draw(st.integers(1, 255))
    cut = data.draw(st.integers(1, len(raw)))
    path = tmp_path_factory.mktemp("flip") / "w.npz"
    assert held(DHPController.load, path, bytes(raw[:cut]))


@settings(max_examples=300, deadline=None)
@given(
    field=st.sampled_from(list(_fields(_base()[1]))),
    value=st.one_of(
        st.floats(allow_nan=False, allow_infinity=False),
        st.integers(min_value=-(2**70), max_value=2**70),
        st.text(max_size=20),
        st.booleans(),
        st.none(),
        st.lists(st.integers(), max_size=3),
    ),
)
def test_random_settings_values_hold(
    tmp_path_factory: Any, field: tuple[str, ...], value: Any
) -> None:
    # A value in a field's range loads (with that value); any other gives one line.
    _, meta, state = _base()
    path = tmp_path_factory.mktemp("meta") / "w.npz"
    path.write_bytes(_file(_set(meta, field, value), state))
    try:
        got = DHPController.load(path)
    except AntislipInputError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)
        return
    if field == ("seed",):
        assert got.seed == value
    elif field == ("T",):
        assert got.T == float(value)
    elif field[0] in ("settings", "vehicle"):
        rec = got.settings if field[0] == "settings" else got.params
        assert getattr(rec, field[1]) == value
    else:  # state_size and network_shapes take one value each
        assert json.loads(got._meta())[field[0]] == value
