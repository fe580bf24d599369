"""Checkpoints of a long run: one ``.npz`` of named float and integer arrays, checksummed.

A checkpoint is what a run needs to go on from step k as if it had never stopped (the
controller and plant state, the random streams, the metric accumulators, the decimated
series so far; [`antislip.experiments.longrun`][] decides what). It is written like every
result file, atomically ([`antislip.writers.run_folder.write_checkpoint`][] through
[`antislip.io.write_npz`][]: a temporary file, fsync, rename), so a
SIGKILL leaves either the previous checkpoint or the new one, never half of one; and it
carries a SHA-256 over its arrays and its JSON text, so a file that was truncated, edited or
belongs to another format is refused in one line instead of resuming from garbage.

No pickle: arrays are plain numeric ``.npy`` members, the rest (the random generators'
states, a format tag, the scenario it belongs to) one JSON text member.

A checksum detects damage, not intent: whoever can edit the file can recompute it. So the
run that reads a checkpoint back checks every field as the weights loader does
([`CheckpointFields`][]: the members are exactly those expected, each of its dtype and
shape, finite, in its range and consistent with the step ``k``), and refuses it in one line
naming the field otherwise.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from antislip.errors import AntislipInputError
from antislip.io import read_npz
from antislip.loops.stream import ERROR_FIELDS, ErrorSums
from antislip.model.integrate import OMEGA_BOUND, V_BOUND, state_diverged, state_size
from antislip.model.plant import PlantConfig

CHECKPOINT_FORMAT = "antislip-checkpoint"
CHECKPOINT_VERSION = 1
#: Largest checkpoint read [bytes]: the decimated series and weights of a long run (a few MB).
MAX_CHECKPOINT_BYTES = 256 * 2**20
#: The members the file itself adds beside the caller's arrays.
_OWN = ("checkpoint_meta", "checkpoint_checksum")


def _digest(arrays: Mapping[str, np.ndarray], meta: str) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    h.update(meta.encode())
    return h.hexdigest()


def checkpoint_members(
    arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]
) -> dict[str, np.ndarray]:
    """The members of a checkpoint file of ``arrays`` and the JSON-able ``meta``: the
    arrays, the meta with the format tag and version, and their checksum
    ([`antislip.writers.run_folder.write_checkpoint`][] writes them).

    ``arrays`` must be numeric (float, int, bool).
    """
    clean = {k: np.asarray(v) for k, v in arrays.items()}
    for k, v in clean.items():
        if k in _OWN or v.dtype.kind not in "fiub":
            raise TypeError(f"checkpoint array {k!r}: a numeric array with a free name needed")
    text = json.dumps(
        {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, **meta}, sort_keys=True
    )
    members: dict[str, np.ndarray] = dict(clean)
    members["checkpoint_meta"] = np.array(text)
    members["checkpoint_checksum"] = np.array(_digest(clean, text))
    return members


def read_checkpoint(
    path: str | os.PathLike[str],
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The (arrays, meta) of a checkpoint that
    [`write_checkpoint`][antislip.writers.run_folder.write_checkpoint] wrote.

    Raises
    ------
    AntislipInputError
        One line naming ``path`` when it is missing, unreadable, of another format or
        version, or its checksum does not match (truncated, edited).
    """
    data = read_npz(path, limit=MAX_CHECKPOINT_BYTES, what="checkpoint")
    try:
        text = str(data.pop("checkpoint_meta"))
        checksum = str(data.pop("checkpoint_checksum"))
    except KeyError:
        raise AntislipInputError(f"{path}: not an antislip checkpoint") from None
    if _digest(data, text) != checksum:
        raise AntislipInputError(
            f"{path}: checksum mismatch: the checkpoint is corrupted or was edited"
        )
    try:
        meta = json.loads(text)
    except ValueError:
        raise AntislipInputError(f"{path}: unreadable checkpoint metadata") from None
    if not isinstance(meta, dict) or meta.get("format") != CHECKPOINT_FORMAT:
        raise AntislipInputError(f"{path}: not an antislip checkpoint")
    if meta.get("version") != CHECKPOINT_VERSION:
        raise AntislipInputError(
            f"{path}: checkpoint version {meta.get('version')!r}; this antislip reads "
            f"{CHECKPOINT_VERSION}"
        )
    return data, meta


class CheckpointFields:
    """Checked access to the members of a checkpoint read back; each check raises a
    ``ValueError`` naming the member (the caller turns it into one line naming the file).

    ``names`` are the members the run wrote; another set of members is refused whole.
    """

    def __init__(self, arrays: Mapping[str, np.ndarray], names: set[str]) -> None:
        if set(arrays) != names:
            extra, missing = sorted(set(arrays) - names), sorted(names - set(arrays))
            raise ValueError(f"members: unexpected {extra}, missing {missing}")
        self.arrays = arrays

    def integer(self, name: str, lo: int, hi: int) -> int:
        """A 0-d integer member in ``[lo, hi]``."""
        a = self.arrays[name]
        if a.shape != () or a.dtype.kind not in "iu":
            raise ValueError(f"{name}: a 0-d integer expected; got {a.dtype.str} {a.shape}")
        v = int(a)
        if not lo <= v <= hi:
            raise ValueError(f"{name} = {v} is outside [{lo}, {hi}]")
        return v

    def floats(
        self,
        name: str,
        shape: tuple[int, ...],
        bound: float = math.inf,
        nan_columns: tuple[int, ...] = (),
    ) -> np.ndarray:
        """A float64 member of ``shape``, finite, each entry at most ``bound`` in size.

        ``nan_columns`` (of a 2-d member): columns that must be nan throughout instead (what
        the run logs there is "not applicable", e.g. the wheel loads of a paper-variant run).
        """
        a = self.arrays[name]
        if a.dtype != np.float64 or a.shape != shape:
            raise ValueError(f"{name}: float64 {shape} expected; got {a.dtype.str} {a.shape}")
        if nan_columns:
            if not np.all(np.isnan(a[:, list(nan_columns)])):
                raise ValueError(f"{name}: a value where the run logs none")
            a = np.delete(a, list(nan_columns), axis=1)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: not finite")
        if a.size and float(np.max(np.abs(a))) > bound:
            raise ValueError(f"{name}: an entry beyond +-{bound:g}")
        return self.arrays[name]

    def ints(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        """An int64 member of ``shape``."""
        a = self.arrays[name]
        if a.dtype != np.int64 or a.shape != shape:
            raise ValueError(f"{name}: int64 {shape} expected; got {a.dtype.str} {a.shape}")
        return a

    def equal(self, name: str, expected: np.ndarray, what: str) -> None:
        """The member is ``expected`` exactly (what the run's other fields imply)."""
        if not np.array_equal(self.arrays[name], expected):
            raise ValueError(f"{name}: not {what}")


def check_plant_state(f: CheckpointFields, plant: PlantConfig, t: float) -> np.ndarray:
    """The checkpoint's plant state of a run started at rest at the origin ``t`` seconds ago:
    its variant's size, finite, not diverged (the kernel's own test) and within reach."""
    s = f.floats("plant_state", (state_size(plant.variant_code),))
    if state_diverged(s, plant.variant_code):
        raise ValueError("plant_state: beyond the bounds a run stops at (diverged)")
    reach = V_BOUND * t  # no faster than the velocity bound, from the origin
    if abs(s[0]) > reach or abs(s[1]) > reach or abs(s[2]) > OMEGA_BOUND * t:
        raise ValueError(f"plant_state: a pose {s[:3].tolist()} out of reach in {t:g} s")
    return s


def check_error_sums(
    f: CheckpointFields,
    k: int,
    chunk: int,
    kept: dict[str, np.ndarray],
    grid: np.ndarray,
    windows: tuple[int, int],
) -> ErrorSums:
    """The error sums of a checkpoint at step ``k``, checked against the kept rows.

    With every step kept (stride 1) they are recomputed from the rows, chunk by chunk as
    the run summed them, and must be equal bit for bit; otherwise their counts must be those
    of ``k`` and their sums and maxima consistent with each other and with the kept rows.
    ``windows``: the first step of the "after" window and the length of the early one.
    """
    e = f.arrays["error_sums"]
    if e.dtype != np.float64 or e.shape != (len(ERROR_FIELDS),) or np.any(np.isnan(e)):
        raise ValueError(f"error_sums: float64 ({len(ERROR_FIELDS)},) expected, no NaN")
    ev, ew = kept["v"] - kept["v_d"], kept["omega"] - kept["omega_d"]
    if grid.size == k:  # every step kept
        again = ErrorSums(*windows)
        for a in range(0, k, chunk):
            again.add(a, ev[a : a + chunk], ew[a : a + chunk])
        f.equal("error_sums", again.state(), "the sums of the kept rows")
        return again
    sse_v, sse_w, n, max_v, max_w, sse_v1, sse_w1, n1 = (float(x) for x in e)
    after = grid >= windows[0]
    ok = n == max(0, k - windows[0]) and n1 == min(k, windows[1])
    ok = ok and all(math.isfinite(x) and x >= 0.0 for x in (sse_v, sse_w, sse_v1, sse_w1))
    if n == 0:
        ok = ok and max_v == max_w == -math.inf and sse_v == sse_w == 0.0
    else:
        ok = ok and all(math.isfinite(x) for x in (max_v, max_w))
        ok = ok and sse_v <= n * max_v**2 * (1 + 1e-9) and sse_w <= n * max_w**2 * (1 + 1e-9)
        if np.any(after):
            ok = ok and max_v >= np.max(np.abs(ev[after])) and max_w >= np.max(np.abs(ew[after]))
    if not ok:
        raise ValueError(f"error_sums {e.tolist()} do not fit step {k} and the kept rows")
    return ErrorSums.from_state(*windows, e)


def meta_int(meta: Mapping[str, Any], key: str, expected: int) -> int:
    """A metadata entry that must be the integer ``expected`` (this run's value)."""
    v = meta.get(key)
    if type(v) is not int or v != expected:
        raise ValueError(f"{key} = {v!r}; this run has {expected}")
    return v


__all__ = [
    "CHECKPOINT_FORMAT",
    "CheckpointFields",
    "check_error_sums",
    "check_plant_state",
    "checkpoint_members",
    "meta_int",
    "read_checkpoint",
]
