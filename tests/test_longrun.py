"""Long learning runs in chunks (``antislip.experiments.longrun``): the on-line figures equal
the whole-log ones, a streamed run equals the run held in memory, checkpoints are checked."""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.errors import AntislipInputError
from antislip.experiments.learning import (
    LEARNING_SERIES,
    run_learning,
    simulation1_commands,
    weights_settled_step,
)
from antislip.experiments.longrun import (
    RUN_DIR,
    LongRunOptions,
    StreamedRun,
    full_log_parts,
    learn_streaming,
    read_full_log,
    simulation1_source,
    stepped_source,
)
from antislip.experiments.longrun_checkpoint import read_checkpoint
from antislip.io import read_npz
from antislip.loops.faults import Faults
from antislip.loops.stream import ErrorSums, SettleTracker, Thinned, last_bad_window
from antislip.model.plant import PlantConfig, stepped_torques
from antislip.writers.run_files import write_learning_files
from antislip.writers.run_folder import folder_setup, write_checkpoint

T = 0.01


def _chunks(n: int, rng: np.random.Generator) -> list[tuple[int, int]]:
    """Random consecutive (start, stop) pieces of range(n), some of length 1."""
    cuts = np.sort(rng.choice(np.arange(1, n), size=min(n - 1, 7), replace=False))
    edges = [0, *cuts.tolist(), n]
    return list(zip(edges[:-1], edges[1:], strict=True))


# -- the accumulators against the whole-log figures ----------------------------------------
@pytest.mark.parametrize("case", range(12))
def test_settle_tracker_fed_in_pieces_equals_the_whole_log(case: int) -> None:
    rng = np.random.default_rng(case)
    n = int(rng.integers(2, 400))
    spacing = int(rng.choice([1, 10, 25, 600]))
    steps = np.arange(n) * spacing + spacing * int(rng.integers(0, 3))
    # a random walk that calms down at a random point, sometimes never, sometimes with a NaN
    scale = np.where(np.arange(n) < rng.integers(0, n + 1), 0.05, 1e-5)
    w = np.cumsum(rng.standard_normal((n, 3)) * scale[:, None], axis=0)
    if case % 5 == 4:
        w[int(rng.integers(0, n)), 1] = np.nan
    tracker = SettleTracker(spacing, 3)
    for a, b in _chunks(n, rng):
        tracker.feed(steps[a:b], w[a:b])
    assert tracker.settled_step() == weights_settled_step(steps, w)


@pytest.mark.parametrize("w", [2, 3, 7, 50, 51])
def test_last_bad_window_is_the_brute_force_answer(w: int) -> None:
    rng = np.random.default_rng(w)
    for _ in range(20):
        n = int(rng.integers(1, 160))
        buf = np.cumsum(rng.standard_normal((n, 3)) * rng.choice([1e-3, 0.05]), axis=0)
        if rng.random() < 0.3:
            buf[int(rng.integers(0, n)), int(rng.integers(0, 3))] = np.nan
        tol = 0.05
        brute = -1
        for i in range(n - w + 1):
            win = buf[i : i + w]
            if (win.max(axis=0) - win.min(axis=0)).max() > tol:  # NaN: not over tol
                brute = i
        assert last_bad_window(buf, w, tol) == brute


def test_settle_tracker_state_round_trips() -> None:
    rng = np.random.default_rng(1)
    w = np.cumsum(rng.standard_normal((300, 2)) * 0.01, axis=0)
    steps = np.arange(300) * 10
    whole = SettleTracker(10, 2)
    whole.feed(steps, w)
    first = SettleTracker(10, 2)
    first.feed(steps[:123], w[:123])
    second = SettleTracker(10, 2)
    second.restore(*first.state())
    second.feed(steps[123:], w[123:])
    assert second.settled_step() == whole.settled_step() == weights_settled_step(steps, w)


def test_error_sums_in_one_piece_are_the_whole_log_rms_bit_for_bit() -> None:
    rng = np.random.default_rng(2)
    ev, ew = rng.standard_normal((2, 5000))
    sums = ErrorSums(3000, 1000)
    sums.add(0, ev, ew)
    rms = sums.rms()
    assert rms["rms_v_error"] == float(np.sqrt(np.mean(ev[3000:] ** 2)))
    assert rms["rms_omega_error_first_1000"] == float(np.sqrt(np.mean(ew[:1000] ** 2)))
    assert sums.max_after() == (float(np.max(np.abs(ev[3000:]))), float(np.max(np.abs(ew[3000:]))))


def test_error_sums_in_pieces_agree_to_rounding_and_maxima_exactly() -> None:
    rng = np.random.default_rng(3)
    ev, ew = rng.standard_normal((2, 7000))
    sums = ErrorSums(3000, 1000)
    for a, b in _chunks(7000, rng):
        sums.add(a, ev[a:b], ew[a:b])
    rms = sums.rms()
    after, first = rms["rms_v_error"], rms["rms_v_error_first_1000"]
    assert after is not None and first is not None
    assert_allclose(after, np.sqrt(np.mean(ev[3000:] ** 2)), rtol=1e-13)
    assert_allclose(first, np.sqrt(np.mean(ev[:1000] ** 2)), rtol=1e-13)
    assert sums.max_after()[1] == float(np.max(np.abs(ew[3000:])))
    short = ErrorSums(3000, 1000)
    short.add(0, ev[:2000], ew[:2000])
    assert short.rms()["rms_v_error"] is None and short.max_after() == (None, None)


def test_thinned_keeps_every_stride_th_absolute_step() -> None:
    x = np.arange(1003.0)
    th = Thinned(("x",), 1003, 7)
    rng = np.random.default_rng(4)
    for a, b in _chunks(1003, rng):
        th.add(a, {"x": x[a:b]})
    assert np.array_equal(th.kept()["x"], x[::7])


def test_stepped_source_in_chunks_equals_the_whole_profile() -> None:
    bp = [(0.0, 0.5, 0.0), (0.37, -1.0, 0.2), (2.0, 0.0, 1.0)]
    whole = stepped_torques(bp, 400, T)
    src = stepped_source(bp, T)
    assert np.array_equal(np.concatenate([src(0, 123), src(123, 277)]), whole)


def learn_in_folder(*args: Any, **kwargs: Any) -> StreamedRun:
    """learn_streaming(ctrl, plant, steps, commands, ...) into the output folder given
    fifth: its checkpoints, full log and resume (``folder_setup``)."""
    *head, folder = args
    return learn_streaming(*head, setup=folder_setup(folder), **kwargs)


# -- a streamed run is the run held in memory ------------------------------------------------
def _streamed(*args: Any, **kwargs: Any) -> StreamedRun:
    """learn_in_folder(ctrl, plant, steps, commands, folder, stage, ...), its record written
    into ``stage`` as ``antislip learn`` writes it (the record's one writer, the full log)."""
    *head, stage = args
    res = learn_in_folder(*head, **kwargs)
    Path(stage).mkdir(parents=True, exist_ok=True)
    write_learning_files(res.run, stage)
    for part in full_log_parts(head[4]):
        shutil.copyfile(part, Path(stage) / part.name)
    return res


FAULTS = Faults(noise_v=0.01, noise_omega=0.02, noise_wheel=0.1, noise_seed=3)


@pytest.mark.parametrize("model", ["fixed", "rls"])
def test_streamed_run_equals_the_run_in_memory(model: str, tmp_path: Path) -> None:
    settings = DHPSettings(model=model)
    plant = PlantConfig(T=T, disturbance=(2.0, 0.5), seed=8)
    n, dec = 5003, 10
    mem_ctrl = DHPController(settings, plant.params, T, seed=4)
    mem = run_learning(mem_ctrl, simulation1_commands(n, T), plant, faults=FAULTS)
    ctrl = DHPController(settings, plant.params, T, seed=4)
    opts = LongRunOptions(checkpoint_every=0, full_log=True, chunk=777, max_points=1000)
    stage = tmp_path / "stage"
    res = _streamed(
        ctrl, plant, n, simulation1_source(T), tmp_path, stage, faults=FAULTS,
        decimation=dec, options=opts,
    )  # fmt: skip
    assert res.ending == "ok" and res.steps_done == n
    assert np.array_equal(ctrl.state, mem_ctrl.state)
    files = read_npz(stage / "run.npz")
    stride = math.ceil(n / 1000)
    for name in LEARNING_SERIES:
        assert np.array_equal(files[name], mem.series[name][::stride]), name
    wstride = math.ceil(math.ceil(n / dec) / 1000)
    assert np.array_equal(files["weight_steps"], mem.weight_steps[::wstride])
    assert np.array_equal(files["action_weights"], mem.action_weights[::wstride])
    assert np.array_equal(files["final_plant_state"], mem.final_plant_state)
    full = read_full_log(stage)
    for name in LEARNING_SERIES:
        assert np.array_equal(full[name], mem.series[name]), name
    assert np.array_equal(full["verification_weights"], mem.verification_weights)
    m, ref = res.run.metrics, mem.metrics
    for key in ref:
        if key.startswith("rms"):
            assert_allclose(m[key], ref[key], rtol=1e-12)
        else:
            assert m[key] == ref[key], key


def test_a_run_of_one_chunk_writes_the_in_memory_metrics_exactly(tmp_path: Path) -> None:
    mem = run_learning(DHPController(seed=2), simulation1_commands(4000, T))
    res = _streamed(
        DHPController(seed=2), PlantConfig(), 4000, simulation1_source(T), tmp_path, tmp_path
    )
    assert res.run.metrics == mem.metrics


def test_a_diverging_streamed_run_stops_where_the_run_in_memory_does(tmp_path: Path) -> None:
    settings = DHPSettings(eta=1e3)
    mem = run_learning(DHPController(settings, seed=0), simulation1_commands(3000, T))
    opts = LongRunOptions(chunk=500)
    res = _streamed(
        DHPController(settings, seed=0), PlantConfig(), 3000, simulation1_source(T),
        tmp_path, tmp_path, options=opts,
    )  # fmt: skip
    assert res.ending == "diverged"
    assert res.run.metrics["status"] == mem.metrics["status"] == mem.status_text
    assert np.array_equal(read_npz(tmp_path / "run.npz")["v"], mem.series["v"])


# -- checkpoints -------------------------------------------------------------------------------
def test_checkpoint_round_trips_and_refuses_an_edited_file(tmp_path: Path) -> None:
    path = tmp_path / "c.npz"
    arrays = {"k": np.array(7), "x": np.linspace(0, 1, 5)}
    write_checkpoint(path, arrays, {"identity": "a", "chunk": 3})
    back, meta = read_checkpoint(path)
    assert np.array_equal(back["x"], arrays["x"]) and meta["identity"] == "a"
    with np.load(path) as data:
        members = {k: data[k] for k in data.files}
    members["x"] = members["x"] + 1e-9  # edited, and saved as a consistent zip again
    np.savez(path, **members)
    with pytest.raises(AntislipInputError, match="checksum mismatch"):
        read_checkpoint(path)
    raw = path.read_bytes()
    path.write_bytes(bytes(raw[:100]))
    with pytest.raises(AntislipInputError, match="c.npz"):
        read_checkpoint(path)


def test_resume_without_a_checkpoint_is_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(AntislipInputError, match="no checkpoint to resume from"):
        learn_in_folder(
            DHPController(), PlantConfig(), 100, simulation1_source(T), tmp_path,
            options=LongRunOptions(resume=True),
        )  # fmt: skip


def test_a_run_resumed_from_its_last_checkpoint_ends_as_it_did(tmp_path: Path) -> None:
    opts = LongRunOptions(checkpoint_every=300, chunk=100, max_points=50)
    whole = DHPController(seed=5)
    plant = PlantConfig(disturbance=(0.5, 0.2), seed=3)  # its stream resumes too
    done = _streamed(whole, plant, 1000, simulation1_source(T), tmp_path, tmp_path,
                           faults=FAULTS, options=opts)  # fmt: skip
    first = read_npz(tmp_path / "run.npz")
    ckpt = tmp_path / RUN_DIR / "checkpoint.npz"
    arrays, meta = read_checkpoint(ckpt)
    assert int(arrays["k"]) == 900  # the last one before the end
    again = DHPController(seed=5)
    resumed = dataclasses.replace(opts, resume=True)
    res = _streamed(again, plant, 1000, simulation1_source(T), tmp_path,
                          tmp_path / "s", faults=FAULTS, options=resumed)  # fmt: skip
    assert res.ending == "ok" and np.array_equal(again.state, whole.state)
    second = read_npz(tmp_path / "s" / "run.npz")
    assert all(np.array_equal(first[n], second[n]) for n in first)
    assert res.run.metrics == done.run.metrics  # the sums and the settling step resumed too
    # the same run resumed with another thinning: its kept rows would mean something else
    other = dataclasses.replace(resumed, max_points=60)
    with pytest.raises(AntislipInputError, match="the checkpoint was written for"):
        learn_in_folder(DHPController(seed=5), plant, 1000, simulation1_source(T), tmp_path,
                        faults=FAULTS, options=other)  # fmt: skip
    # a checkpoint with a good checksum but the state of another controller: one line
    arrays["controller_state"] = arrays["controller_state"][:-1]
    write_checkpoint(
        ckpt, arrays, {k: v for k, v in meta.items() if k not in ("format", "version")}
    )
    with pytest.raises(AntislipInputError, match="not a checkpoint of this run"):
        learn_in_folder(DHPController(seed=5), plant, 1000, simulation1_source(T),
                        tmp_path, faults=FAULTS, options=resumed)  # fmt: skip
