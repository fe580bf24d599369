"""Checkpoints of a long run: one ``.npz`` of named float and integer arrays, checksummed.

A checkpoint is what a run needs to go on from step k as if it had never stopped (the
controller and plant state, the random streams, the metric accumulators, the decimated
series so far; :mod:`antislip.experiments.longrun` decides what). It is written like every
result file, atomically (:func:`antislip.io.write_npz`: a temporary file, fsync, rename), so a
SIGKILL leaves either the previous checkpoint or the new one, never half of one; and it
carries a SHA-256 over its arrays and its JSON text, so a file that was truncated, edited or
belongs to another format is refused in one line instead of resuming from garbage.

No pickle: arrays are plain numeric ``.npy`` members, the rest (the random generators'
states, a format tag, the scenario it belongs to) one JSON text member.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from antislip.errors import AntislipInputError
from antislip.io import read_npz, write_npz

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


def write_checkpoint(
    path: str | os.PathLike[str], arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]
) -> Path:
    """Write ``arrays`` and the JSON-able ``meta`` as a checkpoint at ``path`` (atomic).

    ``arrays`` must be numeric (float, int, bool); ``meta`` gets the format tag and version.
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
    return write_npz(path, members)


def read_checkpoint(
    path: str | os.PathLike[str],
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The (arrays, meta) of a checkpoint written by :func:`write_checkpoint`.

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


__all__ = ["CHECKPOINT_FORMAT", "read_checkpoint", "write_checkpoint"]
