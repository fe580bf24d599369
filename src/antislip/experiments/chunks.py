"""A restartable store of a study's finished chunks: one atomic file a chunk, as it finishes.

A study (a sweep, a Monte Carlo study) is cut into chunks, each one call of the batch engine
(:func:`~antislip.experiments.batch.run_batch`) that gives a block of per-run summary rows.
:class:`ChunkStore` keeps those blocks in a folder, ``chunk-NNNNNN.npz`` each, written
atomically (:func:`antislip.io.write_npz`: a temporary file renamed into place) the moment
the chunk is back, so a study killed at any instant (SIGKILL, a lost worker, a lost
scheduler) leaves only whole chunks behind. Rerunning the same study reads them back and
runs only the missing ones; the table it ends with is the same, since every run of the
batch engine is bit-identical whatever chunk or machine ran it.

The folder is bound to one study by the SHA-256 of the study's definition
(:func:`study_hash`: every resolved run, the chunk boundaries, the engine's summary layout),
kept in ``study.json`` and inside every chunk file: a store of another study is refused
in one line, never mixed in, and a chunk file that does not match (another study, a
truncated or damaged file, a wrong shape) is run again.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from antislip.errors import AntislipInputError
from antislip.io import json_text, read_npz, read_regular_file, write_json, write_npz
from antislip.loops.log import N_SUMMARY, SUMMARY_FIELDS

#: The store's folder inside a study's output folder.
STORE_NAME = "chunks"
FORMAT = "antislip-chunks"
VERSION = 1
_CHUNK_FILE = re.compile(r"^chunk-(\d{6})\.npz$")
#: Largest chunk file read back [bytes] (a chunk of 10^5 runs is about 30 MB).
MAX_CHUNK_BYTES = 1 << 30


def study_hash(definition: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of a study's definition, as its JSON result text (keys sorted).

    The definition holds everything that decides the results (each run's resolved setup,
    the chunk boundaries), beside the engine's summary layout and :func:`code_digest`, so a
    changed study, or the same study read by an engine that keeps other summaries or
    computes them differently, gets another hash.
    """
    full = {"format": FORMAT, "version": VERSION, "summary_fields": list(SUMMARY_FIELDS)}
    full["code"] = code_digest()
    full["definition"] = dict(definition)
    return hashlib.sha256(json_text(full).encode()).hexdigest()


@functools.cache
def code_digest() -> str:
    """SHA-256 (hex) of the sources that compute a run's results (``model``, ``control``,
    ``loops``), so that chunks a changed engine would compute differently are not mixed
    with its own: a store written before an edit of the physics is refused."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for layer in ("model", "control", "loops"):
        for path in sorted((root / layer).glob("*.py")):
            h.update(f"{layer}/{path.name}\n".encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def file_digest(path: str | os.PathLike[str], limit: int = 1 << 32) -> str:
    """SHA-256 (hex) of an input file a study reads (weights), so its content is hashed too."""
    return hashlib.sha256(read_regular_file(path, limit=limit, what="input file")).hexdigest()


class ChunkStore:
    """The finished chunks of one study, in ``folder`` (created when missing).

    Parameters
    ----------
    folder : path-like
        The store (``OUT/chunks`` for a study written to ``OUT``).
    digest : str
        The study's :func:`study_hash`.
    sizes : sequence of int
        Runs in each chunk, in chunk order.
    description : mapping
        What ``study.json`` says of the study besides its hash (for a reader).
    replace_other : bool
        Drop the chunks of another study found in ``folder`` (and start this one afresh)
        instead of refusing.

    Raises
    ------
    AntislipInputError
        If ``folder`` holds the chunks of another study (unless ``replace_other``), or its
        ``study.json`` is unreadable.
    """

    def __init__(
        self,
        folder: str | os.PathLike[str],
        digest: str,
        sizes: Sequence[int],
        description: Mapping[str, Any] | None = None,
        *,
        replace_other: bool = False,
    ) -> None:
        self.folder = Path(folder)
        self.digest = digest
        self.sizes = [int(n) for n in sizes]
        self.folder.mkdir(parents=True, exist_ok=True)
        meta = self.folder / "study.json"
        if os.path.lexists(meta) and replace_other and _read_digest(meta, strict=False) != digest:
            for name in os.listdir(self.folder):  # another study's chunks: dropped, not mixed
                if _CHUNK_FILE.match(name) or name == "study.json":
                    (self.folder / name).unlink()
        if os.path.lexists(meta):
            found = _read_digest(meta) or ""
            if found != digest:
                raise AntislipInputError(
                    f"{self.folder}: holds the chunks of another study (hash {found[:12]}, "
                    f"this one {digest[:12]}); give another output folder, or remove "
                    f"{self.folder} to start this study afresh"
                )
        else:
            info = {"format": FORMAT, "version": VERSION, "study_hash": digest}
            info.update(chunks=len(self.sizes), runs=sum(self.sizes))
            info["description"] = dict(description or {})
            write_json(meta, info)

    def path(self, index: int) -> Path:
        """The file of chunk ``index``."""
        return self.folder / f"chunk-{index:06d}.npz"

    def finished(self) -> dict[int, np.ndarray]:
        """The chunks already in the store that belong to this study: index -> summary rows.

        A file that does not match (another study's, a wrong shape, a damaged file) is left
        out, so its chunk runs again and the file is replaced.
        """
        out: dict[int, np.ndarray] = {}
        for name in sorted(os.listdir(self.folder)):
            m = _CHUNK_FILE.match(name)
            if m is None:
                continue
            index = int(m.group(1))
            if index >= len(self.sizes):
                continue
            rows = self._read(index)
            if rows is not None:
                out[index] = rows
        return out

    def _read(self, index: int) -> np.ndarray | None:
        try:
            data = read_npz(self.path(index), limit=MAX_CHUNK_BYTES, what="chunk file")
        except AntislipInputError:
            return None
        rows = data.get("summary")
        study = data.get("study_hash")
        if rows is None or study is None or study.shape != () or str(study) != self.digest:
            return None
        if rows.dtype != np.float64 or rows.shape != (self.sizes[index], N_SUMMARY):
            return None
        if int(data.get("index", np.array(-1))) != index:
            return None
        return rows

    def write(self, index: int, rows: np.ndarray) -> Path:
        """Keep chunk ``index``'s summary rows (an atomic write: whole or not at all)."""
        rows = np.asarray(rows, dtype=np.float64)
        if rows.shape != (self.sizes[index], N_SUMMARY):
            raise ValueError(f"chunk {index}: rows of shape {rows.shape}, expected "
                             f"{(self.sizes[index], N_SUMMARY)}")  # fmt: skip
        arrays = {"summary": rows, "study_hash": np.array(self.digest), "index": np.array(index)}
        return write_npz(self.path(index), arrays)


def run_chunks(
    function: Callable[[Any, int | None], np.ndarray],
    payloads: Sequence[Any],
    sizes: Sequence[int],
    runner: Any = None,
    store: ChunkStore | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    on_chunk: Callable[[int], None] | None = None,
) -> tuple[list[np.ndarray], int]:
    """Every chunk's summary rows, from ``store`` where kept, else run by ``runner``.

    ``function(payloads[i], threads)`` gives chunk i's rows (``sizes[i]`` of them); a
    chunk's rows go to ``store`` (when given) the moment they are back. ``runner`` is a
    :class:`~antislip.experiments.distributed.LocalRunner` (the default) or
    :class:`~antislip.experiments.distributed.DaskRunner`. ``progress(runs_done, runs)``
    is called after each chunk, ``on_chunk(index)`` after it is kept.

    Returns
    -------
    rows : list of numpy.ndarray
        Chunk i's summary rows at position i.
    kept : int
        Chunks read back from the store (not run again).
    """
    from antislip.experiments.distributed import LocalRunner

    have = store.finished() if store is not None else {}
    rows: list[np.ndarray | None] = [have.get(i) for i in range(len(payloads))]
    total, done_runs = sum(sizes), sum(sizes[i] for i in have)
    if progress is not None:
        progress(done_runs, total)

    def done(index: int, block: np.ndarray) -> None:
        nonlocal done_runs
        if store is not None:
            store.write(index, block)
        rows[index] = np.asarray(block, dtype=np.float64)
        done_runs += sizes[index]
        if progress is not None:
            progress(done_runs, total)
        if on_chunk is not None:
            on_chunk(index)

    todo = {i: p for i, p in enumerate(payloads) if i not in have}
    (runner or LocalRunner()).run(function, todo, done)
    missing = [i for i, r in enumerate(rows) if r is None]
    if missing:  # a runner that returned without every chunk is a bug, not bad input
        raise RuntimeError(f"chunks {missing[:5]} did not come back")
    return [r for r in rows if r is not None], len(have)


def _read_digest(meta: Path, strict: bool = True) -> str | None:
    """The hash in a store's ``study.json``; unreadable: one line (``strict``) or None."""
    import json

    try:
        data = json.loads(read_regular_file(meta, limit=1 << 24, what="study.json"))
        digest = data["study_hash"] if isinstance(data, dict) else None
        ok = isinstance(digest, str) and data.get("format") == FORMAT
    except (AntislipInputError, OSError, ValueError, KeyError) as exc:
        if not strict:
            return None
        raise AntislipInputError(f"{meta}: not a readable study file ({exc})") from None
    if not ok:
        if not strict:
            return None
        raise AntislipInputError(f"{meta}: not an antislip chunk store's study.json")
    return digest


__all__ = ["STORE_NAME", "ChunkStore", "file_digest", "run_chunks", "study_hash"]
