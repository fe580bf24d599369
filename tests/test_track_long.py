"""``antislip track`` as a long run (issue 24, item 5): in chunks, so SIGTERM and Ctrl-C are
honoured between two chunks; checkpointed and resumable to the files of an uninterrupted
run; every command cleans a stage a killed run left; a forged checkpoint is refused.

The signal tests wait for a condition (a checkpoint file appearing), never a fixed delay.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from antislip.app import cli
from antislip.control.spec import pi_controller
from antislip.errors import AntislipInputError
from antislip.experiments.driver import CHUNK, read_resume
from antislip.experiments.longrun import CHECKPOINT, RUN_DIR
from antislip.experiments.longrun_checkpoint import read_checkpoint
from antislip.experiments.tracking import TRACK_CHUNK, TrackChunks, TrackingConfig, track
from antislip.io import read_npz, write_npz
from antislip.loops.faults import Faults
from antislip.loops.log import LOG_COLUMNS
from antislip.model.plant import PlantConfig
from antislip.writers.run_folder import CheckpointFiles, write_checkpoint

ANTISLIP = Path(sys.executable).with_name("antislip")
#: Three chunks and a bit of the PI controller (fast: no pretraining), checkpoint at each.
ARGS = ["--controller", "pi", "--extra-time", "1800", "--checkpoint-every", str(CHUNK)]


def _start(out: Path, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [str(ANTISLIP), "track", *ARGS, *extra, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for_checkpoint(proc: subprocess.Popen[str], out: Path) -> None:
    path = out / RUN_DIR / CHECKPOINT
    deadline = time.monotonic() + 300  # a bound on a broken run, not a timing
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no checkpoint written"
        time.sleep(0.005)


def _results(out: Path) -> dict[str, Any]:
    return {
        "run": read_npz(out / "run.npz"),
        "metrics": json.loads((out / "metrics.json").read_text()),
    }


def _same(a: Path, b: Path) -> None:
    ra, rb = _results(a), _results(b)
    assert ra["metrics"] == rb["metrics"]
    assert sorted(ra["run"]) == sorted(rb["run"])
    for name, arr in ra["run"].items():
        assert np.array_equal(arr, rb["run"][name]), name
    for name in ("path.png", "v.png", "omega.png", "scenario.toml"):
        assert (b / name).exists(), name
    assert not (b / RUN_DIR).exists()
    assert not list(b.glob(".antislip-stage-*"))


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ref") / "track"
    assert cli.main(["track", *ARGS, "--out", str(out)]) == cli.EXIT_OK
    return out


@pytest.mark.slow
def test_a_killed_track_resumes_to_the_files_of_an_uninterrupted_run(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "killed"
    proc = _start(out)
    _wait_for_checkpoint(proc, out)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate()
    assert not (out / "run.npz").exists()
    assert list(out.glob(".antislip-stage-*"))  # the killed run's stage
    assert cli.main(["track", "--resume", str(out)]) == cli.EXIT_OK
    capsys.readouterr()
    _same(reference, out)


@pytest.mark.slow
def test_ctrl_c_ends_a_track_after_its_chunk_exits_130_and_resumes(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "stopped"
    proc = _start(out)
    _wait_for_checkpoint(proc, out)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == cli.EXIT_INTERRUPTED, err
    assert err.count("\n") == 1 and "interrupted at step" in err, err
    metrics = json.loads((out / "metrics.json").read_text())
    k = int(metrics["status"].rsplit(" ", 1)[1])
    assert 0 < k and k % TRACK_CHUNK == 0
    assert read_npz(out / "run.npz")["time"].size == k
    assert cli.main(["track", "--resume", str(out)]) == cli.EXIT_OK
    capsys.readouterr()
    _same(reference, out)


def test_sigterm_stops_a_day_long_track_between_two_chunks(tmp_path: Path) -> None:
    out = tmp_path / "day"
    proc = subprocess.Popen(
        [str(ANTISLIP), "track", "--controller", "pi", "--extra-time", "86400",
         "--checkpoint-every", str(CHUNK), "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    _wait_for_checkpoint(proc, out)  # inside the compiled loop's run, a chunk done
    proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=120)  # a bound on a deaf run, not a timing
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail("SIGTERM ignored by a long track run")
    assert proc.returncode == cli.EXIT_TERMINATED, err
    assert err.count("\n") == 1 and "terminated" in err, err
    assert not list(out.glob(".antislip-stage-*")) and not (out / "run.npz").exists()
    assert (out / RUN_DIR / CHECKPOINT).exists()  # a resume goes on from there


@pytest.mark.parametrize("command", ["track", "simulate"])
def test_every_command_cleans_a_stale_stage(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "o"
    stale = out / ".antislip-stage-x1y2z3"
    (stale / "sub").mkdir(parents=True)
    (stale / "run.npz").write_bytes(b"half written")
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "keep.txt").write_text("mine")
    (stale / "sub" / "link").symlink_to(outside)
    planted = out / ".antislip-stage-link"
    planted.symlink_to(outside)
    args = ["--controller", "pi", "--extra-time", "0"] if command == "track" else []
    assert cli.main([command, *args, "--out", str(out)]) == cli.EXIT_OK
    capsys.readouterr()
    assert not stale.exists()
    assert planted.is_symlink() and (outside / "keep.txt").read_text() == "mine"


# -- forged tracking checkpoints ---------------------------------------------------------------
T_CHUNK, T_EVERY = 500, 1000
CFG = TrackingConfig(
    PlantConfig(disturbance=(0.5, 0.2), seed=2), extra_time=2.0,
    faults=Faults(noise_v=0.01, noise_seed=4),
)  # fmt: skip
SPEC = pi_controller()

Arrays = dict[str, np.ndarray]
Mutation = Callable[[Arrays, dict[str, Any], Path], None]


def _arr(name: str, fn: Callable[[np.ndarray], np.ndarray]) -> Mutation:
    def f(a: Arrays, m: dict[str, Any], work: Path) -> None:
        a[name] = fn(np.array(a[name], dtype=a[name].dtype))

    return f


def _put(i: int, value: float) -> Callable[[np.ndarray], np.ndarray]:
    def f(x: np.ndarray) -> np.ndarray:
        x = x.astype(np.float64)
        x[i] = value
        return x

    return f


def _part(fn: Callable[[np.ndarray], np.ndarray], redigest: bool) -> Mutation:
    """Edit the first log part; with ``redigest`` list its new digest too."""

    def f(a: Arrays, m: dict[str, Any], work: Path) -> None:
        name = m["parts"][0][0]
        log = fn(read_npz(work / name)["log"].copy())
        write_npz(work / name, {"log": log})
        if redigest:
            import hashlib

            m["parts"][0][3] = hashlib.sha256(log.tobytes()).hexdigest()

    return f


def _row(col: int, value: float) -> Callable[[np.ndarray], np.ndarray]:
    def f(x: np.ndarray) -> np.ndarray:
        x[7, col] = value
        return x

    return f


def _shift_times(x: np.ndarray) -> np.ndarray:
    x[:, LOG_COLUMNS.index("time")] += 1e-3
    return x


def _meta(fn: Callable[[dict[str, Any]], None]) -> Mutation:
    def f(a: Arrays, m: dict[str, Any], work: Path) -> None:
        fn(m)

    return f


TRACK_MUTATIONS: dict[str, Mutation] = {
    "k zero": _arr("k", lambda x: np.array(0)),
    "k off the grid": _arr("k", lambda x: x - 3),
    "k past the end": _arr("k", lambda x: np.array(10**9)),
    "k a float": _arr("k", lambda x: x.astype(float)),
    "plant state empty": _arr("plant_state", lambda x: x[:0]),
    "plant state NaN": _arr("plant_state", _put(4, np.nan)),
    "plant state 1e300": _arr("plant_state", _put(0, 1e300)),
    "controller state NaN": _arr("controller_state", _put(0, np.nan)),
    "controller state 1e300": _arr("controller_state", _put(0, 1e300)),
    "controller state longer": _arr("controller_state", lambda x: np.append(x, 0.0)),
    "chunk 0": _meta(lambda m: m.update(chunk=0)),
    "chunk 1": _meta(lambda m: m.update(chunk=1)),
    "no parts": _meta(lambda m: m.update(parts=[])),
    "part named outside": _meta(lambda m: m["parts"][0].__setitem__(0, "../../x.npz")),
    "part steps short": _meta(lambda m: m["parts"][0].__setitem__(2, m["parts"][0][2] - 1)),
    "part digest wrong": _meta(lambda m: m["parts"][0].__setitem__(3, "0" * 64)),
    "part file edited": _part(_row(1, 0.5), redigest=False),
    "part NaN, digest redone": _part(_row(1, np.nan), redigest=True),
    "part x 1e300, digest redone": _part(_row(1, 1e300), redigest=True),
    "part times shifted, digest redone": _part(_shift_times, redigest=True),
    "part a row short, digest redone": _part(lambda x: x[:-1], redigest=True),
    "part file missing": lambda a, m, w: (w / m["parts"][0][0]).unlink(),
    # a paper-variant run logs no wheel loads (nan): a value there is not this run's
    "part load on a paper run, digest redone": _part(
        _row(LOG_COLUMNS.index("load_l"), 300.0), redigest=True
    ),
    "streams garbage": _meta(lambda m: m.update(streams={"noise": 1})),
}


def _resume_track(work: Path) -> Any:
    def resume(run: TrackChunks) -> int:
        return read_resume(
            work / CHECKPOINT, lambda a, m: run.restore(a, m, work), run.layout, "id"
        )[0]

    return track(SPEC, CFG, chunk=T_CHUNK, resume=resume)


@pytest.fixture(scope="module")
def track_checkpoint(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any]:
    work = tmp_path_factory.mktemp("tck") / RUN_DIR
    obs = CheckpointFiles(work / CHECKPOINT, T_EVERY, "id", None)
    whole = track(SPEC, CFG, chunk=T_CHUNK, observers=[obs])
    assert int(read_checkpoint(work / CHECKPOINT)[0]["k"]) > 0
    return work, whole


def test_a_tracking_run_in_chunks_is_the_run_in_one_call(track_checkpoint: Any) -> None:
    _, whole = track_checkpoint
    one = track(SPEC, CFG, chunk=10**6)
    assert all(np.array_equal(one.series[n], whole.series[n]) for n in one.series)


def test_a_tracking_run_resumed_from_its_checkpoint_ends_as_it_did(
    track_checkpoint: Any, tmp_path: Path
) -> None:
    work, whole = track_checkpoint
    shutil.copytree(work, tmp_path / RUN_DIR)
    res = _resume_track(tmp_path / RUN_DIR)
    assert all(np.array_equal(res.series[n], whole.series[n]) for n in whole.series)
    assert np.array_equal(res.final_state, whole.final_state)


def test_a_tyre_tracking_run_with_its_loads_resumes_as_it_ended(tmp_path: Path) -> None:
    # Under tyre the log carries the wheel loads (finite); the paper variants' nan columns
    # must not make a tyre checkpoint unreadable, nor the other way round.
    cfg = TrackingConfig(PlantConfig(variant="tyre"), extra_time=0.5)
    work = tmp_path / RUN_DIR
    obs = CheckpointFiles(work / CHECKPOINT, T_EVERY, "id", None)
    whole = track(SPEC, cfg, chunk=T_CHUNK, observers=[obs])
    assert np.all(np.isfinite(whole.series["load_l"]))

    def resume(run: TrackChunks) -> int:
        return read_resume(
            work / CHECKPOINT, lambda a, m: run.restore(a, m, work), run.layout, "id"
        )[0]

    res = track(SPEC, cfg, chunk=T_CHUNK, resume=resume)
    assert all(np.array_equal(res.series[n], whole.series[n]) for n in whole.series)


@pytest.mark.parametrize("case", sorted(TRACK_MUTATIONS))
def test_a_forged_tracking_checkpoint_is_refused_in_one_line(
    case: str, track_checkpoint: Any, tmp_path: Path
) -> None:
    work = tmp_path / RUN_DIR
    shutil.copytree(track_checkpoint[0], work)
    arrays, meta = read_checkpoint(work / CHECKPOINT)
    meta = {k: v for k, v in meta.items() if k not in ("format", "version")}
    TRACK_MUTATIONS[case](arrays, meta, work)
    write_checkpoint(work / CHECKPOINT, arrays, meta)
    with pytest.raises(AntislipInputError) as info:
        _resume_track(work)
    assert "\n" not in str(info.value) and CHECKPOINT in str(info.value), str(info.value)


def test_track_resume_refuses_a_learn_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "learn"
    run_dir = out / RUN_DIR
    run_dir.mkdir(parents=True)
    assert cli.main(["learn", "--steps", "100", "--out", str(tmp_path / "x")]) == 0
    (run_dir / "scenario.toml").write_bytes((tmp_path / "x" / "scenario.toml").read_bytes())
    capsys.readouterr()
    assert cli.main(["track", "--resume", str(out)]) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a learn run" in err
