"""The DHP weights file (``.npz``, no pickle), read as hostile input.

A weights file is what [`antislip.control.dhp_controller.DHPController.save`][] writes: the
controller state, its settings and vehicle as JSON, a format name and version and a sha256
checksum over state and settings. [`parse_weights`][] checks every zip entry before anything
is inflated, every ``.npy`` header before its data is read, and the settings as the records
check them, so a truncated, tampered, oversized or hand-made file ends in one line.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
from dataclasses import fields
from typing import NamedTuple

import numpy as np

from antislip import _validate
from antislip.control.dhp import N_STATE, S_COV, S_K
from antislip.control.dhp_deploy import N_DEPLOY_STATE, S_FROZEN, S_FROZEN_AT
from antislip.control.dhp_settings import DEPLOY_FIELDS, DHPSettings, state_size
from antislip.control.dhp_slip import N_SLIP_STATE
from antislip.control.networks import N_HIDDEN, N_IN, N_OUT
from antislip.control.vehicle_model import N_THETA
from antislip.errors import AntislipInputError
from antislip.model.params import VehicleParams

WEIGHTS_FORMAT = "antislip-dhp-weights"
#: Layer sizes (inputs, hidden, outputs) of the networks a weights file holds (eqs. 24-33).
NETWORK_SHAPES = {
    "action": [N_IN, N_HIDDEN, N_OUT],
    "verification": [N_IN, N_HIDDEN, N_OUT],
    "critic": [N_IN, N_HIDDEN, N_OUT],
}
WEIGHTS_VERSION = 1


def checksum(state: np.ndarray, meta: str) -> str:
    """sha256 over a state (little-endian float64) and the settings' JSON text."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(state, dtype="<f8").tobytes())
    h.update(meta.encode())
    return h.hexdigest()


# -- the controller state, checked ----------------------------------------------------------
#: Largest magnitude of a state entry: weights, model parameters and covariances of a run
#: that has not diverged stay orders of magnitude below (covariances below cov_max <= 1e12).
STATE_BOUND = 1e13


def check_state(state: object, where: str, size: int = N_STATE) -> np.ndarray:
    """A controller state vector as float64, or raise: shape, finite, in range, covariances.

    Beyond shape and finiteness: every entry at most ``STATE_BOUND`` in magnitude, the step
    counter an integer in [0, 2**53], each RLS covariance block symmetric positive
    semi-definite (the kernel divides by ``forgetting + phi' P phi``, > 0 only then).
    ``size``: ``N_STATE`` (paper preset), ``N_DEPLOY_STATE`` (deploy) or ``N_SLIP_STATE``
    (the slip-aware deploy critic).
    """
    arr = _validate.finite_array(where, state)
    if arr.shape != (size,):
        raise AntislipInputError(f"{where} has shape {arr.shape}; expected ({size},)")
    if np.max(np.abs(arr)) > STATE_BOUND:
        raise AntislipInputError(f"{where} has an entry beyond +-{STATE_BOUND:g}")
    k = arr[S_K]
    if not (0.0 <= k <= 2.0**53 and k == math.floor(k)):
        raise AntislipInputError(f"{where}: step counter {k!r} is not an integer in [0, 2**53]")
    cov = arr[S_COV : S_COV + 2 * N_THETA * N_THETA].reshape(2, N_THETA, N_THETA)
    tol = 1e-9 * max(float(np.max(np.abs(cov))), 1e-300)
    asym = np.abs(cov - cov.transpose(0, 2, 1)).max()
    if asym > tol or np.linalg.eigvalsh(cov).min() < -tol:
        raise AntislipInputError(f"{where}: a model covariance is not positive semi-definite")
    if size in (N_DEPLOY_STATE, N_SLIP_STATE):  # the guard's flag and its learning step
        flag, at = arr[S_FROZEN], arr[S_FROZEN_AT]
        if flag not in (0.0, 1.0) or not (0.0 <= at <= k and at == math.floor(at)):
            raise AntislipInputError(
                f"{where}: the guard's entries ({flag!r}, {at!r}) are not a flag and a step"
            )
    return arr.copy()


class WeightsContent(NamedTuple):
    """What a weights file holds: the controller's settings, vehicle, T [s], seed and state."""

    settings: DHPSettings
    vehicle: VehicleParams
    T: float
    seed: int
    state: np.ndarray


#: Largest weights file read [bytes]; a real one is about 7 kB (the state, 4-byte characters
#: of the settings' JSON and the zip headers).
MAX_WEIGHTS_BYTES = 256 * 1024
#: Largest JSON settings text of a weights file [characters].
MAX_META_CHARS = 16 * 1024
#: The members of a weights file (np.savez, stored uncompressed) and the dtype kind of each.
_MEMBERS = {"format": "U", "version": "i", "meta": "U", "state": "f", "checksum": "U"}
#: Settings fields a file may lack: those added after the first version of the format.
LATER_FIELDS: dict[str, tuple[str, ...]] = {"settings": ("preset", *DEPLOY_FIELDS)}
_META_KEYS = ("T", "network_shapes", "seed", "settings", "state_size", "vehicle")


def read_bounded(path: str | os.PathLike[str]) -> bytes:
    from antislip.io import read_regular_file

    if not os.path.lexists(path):
        raise AntislipInputError(f"{path}: no such file")
    try:
        return read_regular_file(path, limit=MAX_WEIGHTS_BYTES, what="weights")
    except AntislipInputError as exc:
        raise AntislipInputError(f"{path}: {exc}") from None


def read_weights_bytes(path: str | os.PathLike[str]) -> bytes:
    """The bytes of a weights file, read once (a regular file of at most
    ``MAX_WEIGHTS_BYTES``) and checked whole as [`DHPController.load`][] checks it.

    Copy these bytes, not the file: what is copied is then what was checked.
    """
    data = read_bounded(path)
    parse_weights(data, path)
    return data


def _members(data: bytes, where: object) -> dict[str, np.ndarray]:
    """The arrays of a weights npz, every zip entry checked before anything is inflated
    ([`antislip.safe_files.npz_arrays`][]: exactly the five members, stored, each header
    checked before its data), each a little-endian scalar or vector."""
    from antislip.safe_files import npz_arrays

    try:
        arrays = npz_arrays(io.BytesIO(data), size=len(data), kinds=_MEMBERS)
        for name, arr in arrays.items():
            if arr.dtype.byteorder == ">" or arr.ndim > 1:
                raise ValueError(f"{name}: dtype {arr.dtype.str}, shape {arr.shape}")
    except ValueError as exc:
        text = str(exc)
        if "zip members" in text or "compressed" in text:
            raise AntislipInputError(f"{where}: not an antislip weights file ({text})") from None
        raise AntislipInputError(f"{where}: not a readable .npz file ({text})") from None
    return arrays


def _no_constant(name: str) -> None:
    raise ValueError(f"{name} is not a JSON number")


def parse_weights(data: bytes, where: object) -> WeightsContent:
    """What a weights file holds (checked whole), or one line on what is wrong with it."""
    arrays = _members(data, where)
    for key, arr in arrays.items():
        if key != "state" and arr.shape != ():
            raise AntislipInputError(
                f"{where}: its {key} entry has shape {arr.shape}, not one value"
            )
    shape = arrays["state"].shape
    if shape not in ((N_STATE,), (N_DEPLOY_STATE,), (N_SLIP_STATE,)):
        raise AntislipInputError(
            f"{where}: weights state has shape {shape}; expected ({N_STATE},), "
            f"({N_DEPLOY_STATE},) or ({N_SLIP_STATE},)"
        )
    if str(arrays["format"]) != WEIGHTS_FORMAT:
        raise AntislipInputError(
            f"{where}: not an antislip weights file (format {_short(str(arrays['format']))})"
        )
    if int(arrays["version"]) != WEIGHTS_VERSION:
        raise AntislipInputError(
            f"{where}: weights format version {int(arrays['version'])}; this antislip reads "
            f"{WEIGHTS_VERSION}"
        )
    meta = str(arrays["meta"])
    if len(meta) > MAX_META_CHARS:
        raise AntislipInputError(
            f"{where}: settings of {len(meta)} characters; at most {MAX_META_CHARS}"
        )
    if checksum(arrays["state"], meta) != str(arrays["checksum"]):
        raise AntislipInputError(
            f"{where}: checksum mismatch: the weights file is corrupted or was edited"
        )
    state = check_state(arrays["state"], f"{where}: weights state", shape[0])
    try:
        info = json.loads(meta, parse_constant=_no_constant)
        if not isinstance(info, dict) or sorted(info) != sorted(_META_KEYS):
            raise ValueError(f"entries {_short(sorted(info) if isinstance(info, dict) else info)}")
        for part, rec in (("settings", DHPSettings()), ("vehicle", VehicleParams())):
            # Every field a record always writes, and no key it does not know.
            # The presets' fields came later: a file without "preset" is one of the first
            # format (a paper controller) and has none of them; a file with it has all.
            got, need = info[part], set(rec.to_dict())
            later = set(LATER_FIELDS.get(part, ()))
            if isinstance(got, dict) and later and "preset" not in got and not later & set(got):
                need -= later
            if not isinstance(got, dict) or not need <= set(got) <= {f.name for f in fields(rec)}:
                raise ValueError(f"{part} {_short(got)}: not the fields of its record")
        settings = DHPSettings.from_dict(info["settings"])
        vehicle = VehicleParams.from_dict(info["vehicle"])
        size = state_size(settings)
        _validate.integer("state_size", info["state_size"], size, size)
        if shape[0] != size:
            raise ValueError(f"a state of {shape[0]} entries for preset {settings.preset}")
        if info["network_shapes"] != NETWORK_SHAPES:
            raise ValueError(
                f"networks of shapes {_short(info['network_shapes'])}; this antislip has "
                f"{NETWORK_SHAPES}"
            )
        T = _validate.in_range("T", info["T"], *_validate.T_RANGE, unit="s")
        return WeightsContent(settings, vehicle, T, _validate.seed("seed", info["seed"]), state)
    except (ValueError, TypeError, RecursionError) as exc:  # AntislipInputError: a ValueError
        raise AntislipInputError(
            f"{where}: unreadable settings in weights file ({_short(str(exc), 200)})"
        ) from None


def _short(value: object, limit: int = 80) -> str:
    text = repr(value) if not isinstance(value, str) else value.encode("unicode_escape").decode()
    return text if len(text) <= limit else text[: limit - 3] + "..."
