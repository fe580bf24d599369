"""Checkpoints whose checksum was recomputed after an edit (issue 24, item 3).

A checksum proves that a file was not damaged by accident, not that it was not written on
purpose: every field of a checkpoint is checked on read (sizes, finiteness, ranges, and
consistency with its step ``k`` and with the kept rows). Each case below takes a real
checkpoint, changes one field, writes it back with a valid checksum and resumes: the resume
must refuse in one line naming the file, and take nothing from it.
"""

from __future__ import annotations

import dataclasses
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from antislip.control.dhp_controller import DHPController
from antislip.errors import AntislipInputError
from antislip.experiments.longrun import (
    CHECKPOINT,
    RUN_DIR,
    LongRunOptions,
    StreamedRun,
    learn_streaming,
    simulation1_source,
)
from antislip.experiments.longrun_checkpoint import read_checkpoint
from antislip.loops.faults import Faults
from antislip.model.plant import PlantConfig
from antislip.writers.run_folder import folder_setup, write_checkpoint


def learn_in_folder(*args: Any, **kwargs: Any) -> StreamedRun:
    """learn_streaming(ctrl, plant, steps, commands, ...) into the output folder given
    fifth: its checkpoints, full log and resume (``folder_setup``)."""
    *head, folder = args
    return learn_streaming(*head, setup=folder_setup(folder), **kwargs)


STEPS, CHUNK, EVERY = 4600, 400, 3600
OPTS = LongRunOptions(checkpoint_every=EVERY, chunk=CHUNK)
FAULTS = Faults(noise_v=0.01, noise_omega=0.02, noise_seed=3)
PLANT = PlantConfig(disturbance=(0.5, 0.2), seed=3)

Arrays = dict[str, np.ndarray]
Mutation = Callable[[Arrays, dict[str, Any]], None]


def _set(name: str, value: object) -> Mutation:
    def f(a: Arrays, m: dict[str, Any]) -> None:
        a[name] = np.asarray(value)

    return f


def _edit(name: str, fn: Callable[[np.ndarray], np.ndarray]) -> Mutation:
    def f(a: Arrays, m: dict[str, Any]) -> None:
        a[name] = fn(a[name].copy())

    return f


def _at(index: int | tuple[int, ...], value: float) -> Callable[[np.ndarray], np.ndarray]:
    def f(x: np.ndarray) -> np.ndarray:
        x = x.astype(np.float64) if x.dtype.kind != "f" else x
        x[index] = value
        return x

    return f


def _meta(key: str, value: object) -> Mutation:
    def f(a: Arrays, m: dict[str, Any]) -> None:
        m[key] = value

    return f


def _drop(name: str) -> Mutation:
    def f(a: Arrays, m: dict[str, Any]) -> None:
        del a[name]

    return f


def _scale(i: int, factor: float) -> Callable[[np.ndarray], np.ndarray]:
    def f(x: np.ndarray) -> np.ndarray:
        x[i] *= factor
        return x

    return f


def _plus(i: int, d: float) -> Callable[[np.ndarray], np.ndarray]:
    def f(x: np.ndarray) -> np.ndarray:
        x[i] += d
        return x

    return f


def _streams(a: Arrays, m: dict[str, Any]) -> None:
    m["streams"] = {**m["streams"], "noise": {"bit_generator": "PCG64", "state": "x"}}


MUTATIONS: dict[str, Mutation] = {
    "k zero": _set("k", 0),
    "k the run's length": _set("k", STEPS),
    "k past the end": _set("k", 10**12),
    "k negative": _set("k", -CHUNK),
    "k off the chunk grid": _set("k", EVERY - 7),
    "k a float": _set("k", float(EVERY)),
    "k of shape (1,)": _set("k", [EVERY]),
    "controller state NaN": _edit("controller_state", _at(3, np.nan)),
    "controller state 1e300": _edit("controller_state", _at(3, 1e300)),
    "controller state short": _edit("controller_state", lambda x: x[:-1]),
    "plant state empty": _set("plant_state", np.zeros(0)),
    "plant state NaN": _edit("plant_state", _at(3, np.nan)),
    "plant state x 1e300": _edit("plant_state", _at(0, 1e300)),
    "plant state v 1e300": _edit("plant_state", _at(3, 1e300)),
    "plant state x beyond reach in k steps": _edit("plant_state", _at(0, 1e4)),
    "plant state of 4 entries": _edit("plant_state", lambda x: x[:4]),
    "plant state 2-d": _edit("plant_state", lambda x: x[None, :]),
    "error sums: sse_v doubled": _edit("error_sums", _scale(0, 2.0)),
    "error sums: sse_omega halved": _edit("error_sums", _scale(1, 0.5)),
    "error sums: early sse_v doubled": _edit("error_sums", _scale(5, 2.0)),
    "error sums: NaN": _edit("error_sums", _at(0, np.nan)),
    "error sums: negative": _edit("error_sums", _at(1, -1.0)),
    "error sums: count +1": _edit("error_sums", _plus(2, 1.0)),
    "error sums: early count -1": _edit("error_sums", _plus(7, -1.0)),
    "error sums: max_v raised": _edit("error_sums", _scale(3, 10.0)),
    "error sums: max_omega lowered": _edit("error_sums", _scale(4, 0.1)),
    "error sums: 7 entries": _edit("error_sums", lambda x: x[:7]),
    "settle counters: n_seen +1": _edit("settle_counters", _plus(0, 1)),
    "settle counters: first step moved": _edit("settle_counters", _plus(1, 10)),
    "settle counters: last bad forged": _edit("settle_counters", _at(2, 5)),
    "settle carry NaN": _edit("settle_carry", _at((0, 0), np.nan)),
    "settle carry edited": _edit("settle_carry", lambda x: x + 1e-3),
    "settle carry narrow": _edit("settle_carry", lambda x: x[:, :-1]),
    "series v NaN": _edit("series.v", _at(10, np.nan)),
    "series v 1e300": _edit("series.v", _at(10, 1e300)),
    "series v edited": _edit("series.v", lambda x: x + 1e-9),
    "series v a row short": _edit("series.v", lambda x: x[:-1]),
    "series all a row short": lambda a, m: a.update(
        {n: v[:-1] for n, v in a.items() if n.startswith("series.")}
    ),
    "series time shifted": _edit("series.time", lambda x: x + 0.01),
    "series utility inf": _edit("series.utility", _at(5, np.inf)),
    "weights action NaN": _edit("weights.action_weights", _at((3, 2), np.nan)),
    "weights verification 1e300": _edit("weights.verification_weights", _at((3, 2), 1e300)),
    "weights steps shifted": _edit("weights.weight_steps", lambda x: x + 1),
    "weights a row extra": lambda a, m: a.update(
        {n: np.concatenate([v, v[-1:]]) for n, v in a.items() if n.startswith("weights.")}
    ),
    "member missing": _drop("settle_carry"),
    "member unknown": _set("junk", np.zeros(3)),
    "chunk 0": _meta("chunk", 0),
    "chunk 1": _meta("chunk", 1),
    "chunk a string": _meta("chunk", str(CHUNK)),
    "chunk another grid": _meta("chunk", CHUNK // 2),
    "full_log not a bool": _meta("full_log", "yes"),
    "streams garbage": _streams,
    "streams missing": _meta("streams", {}),
}


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real checkpoint at step EVERY of a run of STEPS steps (its folder)."""
    folder = tmp_path_factory.mktemp("ckpt")
    learn_in_folder(
        DHPController(seed=5), PLANT, STEPS, simulation1_source(PLANT.T), folder,
        faults=FAULTS, options=OPTS,
    )  # fmt: skip
    arrays, _ = read_checkpoint(folder / RUN_DIR / CHECKPOINT)
    assert int(arrays["k"]) == EVERY
    return folder


def _forge(src: Path, dst: Path, mutate: Mutation) -> None:
    shutil.copytree(src / RUN_DIR, dst / RUN_DIR)
    path = dst / RUN_DIR / CHECKPOINT
    arrays, meta = read_checkpoint(path)
    meta = {k: v for k, v in meta.items() if k not in ("format", "version")}
    mutate(arrays, meta)
    write_checkpoint(path, arrays, meta)  # a valid checksum over the edited content


def _resume(folder: Path, ctrl: DHPController | None = None) -> Any:
    return learn_in_folder(
        ctrl or DHPController(seed=5), PLANT, STEPS, simulation1_source(PLANT.T), folder,
        faults=FAULTS, options=dataclasses.replace(OPTS, resume=True),
    )  # fmt: skip


def test_the_unedited_checkpoint_resumes(checkpoint: Path, tmp_path: Path) -> None:
    _forge(checkpoint, tmp_path, lambda a, m: None)
    res = _resume(tmp_path)
    assert res.ending == "ok" and res.steps_done == STEPS


@pytest.mark.parametrize("case", sorted(MUTATIONS))
def test_a_forged_checkpoint_is_refused_in_one_line(
    case: str, checkpoint: Path, tmp_path: Path
) -> None:
    _forge(checkpoint, tmp_path, MUTATIONS[case])
    ctrl = DHPController(seed=5)
    before = ctrl.state.copy()
    with pytest.raises(AntislipInputError) as info:
        _resume(tmp_path, ctrl)
    text = str(info.value)
    assert "\n" not in text and CHECKPOINT in text, text
    assert np.array_equal(ctrl.state, before)  # nothing of the refused file was taken


def test_full_log_cannot_be_added_by_a_resume(checkpoint: Path, tmp_path: Path) -> None:
    _forge(checkpoint, tmp_path, lambda a, m: None)  # a run started without the full log
    opts = dataclasses.replace(OPTS, resume=True, full_log=True)
    with pytest.raises(AntislipInputError, match="started without --full-log"):
        learn_in_folder(
            DHPController(seed=5), PLANT, STEPS, simulation1_source(PLANT.T), tmp_path,
            faults=FAULTS, options=opts,
        )  # fmt: skip
