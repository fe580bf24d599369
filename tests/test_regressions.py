"""Defects found in review, each pinned by a test that fails if it comes back."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np
import pytest

from antislip.app import cli
from antislip.app.scenario import load_scenario
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.experiments.learning import weights_settled_step
from antislip.io import read_npz, write_npz, write_text

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="module")
def weights(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("w")
    path = out / "weights.npz"
    DHPController(DHPSettings(alpha=0.5), seed=3).save(path)
    return path


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, list[str]]:
    code = cli.main(argv)
    return code, capsys.readouterr().err.strip().splitlines()


def test_track_from_weights_writes_a_scenario_that_reruns(
    tmp_path: Path, weights: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    base = [
        "run",
        str(EXAMPLES / "sim2_road2.toml"),
        "--set",
        f"controller.weights={str(weights)!r}",
    ]
    code, err = _run(
        [*base, "--set", "track.extra_time=0.0", "--set", f"output.folder={str(a)!r}"], capsys
    )
    assert code == 0, err  # the example's pretrain_steps gives way to the weights given
    code, err = _run(
        ["run", str(a / "scenario.toml"), "--set", f"output.folder={str(b)!r}"], capsys
    )
    assert code == 0, err
    assert (a / "run.npz").read_bytes() == (b / "run.npz").read_bytes()


def test_reproduce_from_weights_reports_the_settings_it_learns_with(
    tmp_path: Path, weights: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r"
    code, err = _run(
        ["reproduce", "--weights", str(weights), "--variants", "paper", "--out", str(out)], capsys
    )
    assert code == 0, err
    text = (out / "REPORT.md").read_text()
    assert "Simulation 1 skipped" in text and "alpha = 0.1," in text  # the run's settings
    assert "Simulation 1 seed" not in text


def test_montecarlo_refuses_weights_of_another_sampling_interval_before_writing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "w02.npz"
    DHPController(T=0.02, seed=1).save(path)
    out = tmp_path / "mc"
    argv = [
        "montecarlo",
        "--study",
        "sim2",
        "--runs",
        "1",
        "--weights",
        str(path),
        "--out",
        str(out),
    ]
    code, err = _run(argv, capsys)
    assert code == 2 and len(err) == 1 and "T = 0.02" in err[0]
    assert not out.exists() or list(out.iterdir()) == []


def test_relative_montecarlo_weights_resolve_from_the_working_folder(
    tmp_path: Path, weights: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(weights.parent)
    scn = load_scenario(
        EXAMPLES / "montecarlo_random_roads.toml", {"montecarlo.weights": "weights.npz"}
    )
    assert scn.montecarlo is not None and scn.montecarlo.weights == str(weights.resolve())


def test_a_run_that_diverges_at_once_still_writes_metrics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "d"
    sets = ["controller.pretrain_steps=0", "controller.dhp.torque_limit=1e6", "plant.T=1.0"]
    argv = ["run", str(EXAMPLES / "sim2_road2.toml")]
    for s in [*sets, f"output.folder={str(out)!r}"]:
        argv += ["--set", s]
    code, err = _run(argv, capsys)
    assert code == 3, err
    assert "diverged" in err[-1]
    assert (out / "metrics.json").exists() and (out / "run.npz").exists()


def test_sparse_weight_logs_are_not_called_settled_at_once() -> None:
    steps = np.arange(0, 5000, 1000)
    w = np.array([[0.0], [0.9], [0.2], [0.2], [0.2]])
    assert weights_settled_step(steps, w) == 2000


@pytest.mark.slow
def test_a_reused_folder_keeps_nothing_from_the_run_before(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "o"
    out.mkdir()
    for stale in ("path.png", "v.png", "omega.png"):
        (out / stale).write_bytes(b"old")
    sets = ["controller.pretrain_steps=0", "controller.dhp.torque_limit=1e6", "plant.T=1.0"]
    argv = ["run", str(EXAMPLES / "sim2_road2.toml")]
    for s in [*sets, f"output.folder={str(out)!r}"]:
        argv += ["--set", s]
    assert _run(argv, capsys)[0] == 3
    assert not (out / "path.png").exists() and not (out / "v.png").exists()
    rep = tmp_path / "rep"
    rep.mkdir()
    from antislip.experiments.reproduce import ReproduceConfig
    from antislip.writers.reproduction import reproduce

    # a rerun removes what the run before wrote (its manifest says so), never the user's files
    reproduce(rep, ReproduceConfig(sim1_steps=200, variants=("traction",)), progress=lambda _: None)
    (rep / "keep.txt").write_text("not ours")
    (rep / "fig6_mine.png").write_bytes(b"mine")
    reproduce(rep, ReproduceConfig(sim1_steps=200, variants=("paper",)), progress=lambda _: None)
    assert not (rep / "fig6_trajectories_fuzzy_traction.png").exists()
    assert (rep / "fig6_trajectories_fuzzy_paper.png").exists() and (rep / "keep.txt").exists()
    assert (rep / "fig6_mine.png").exists()


def test_weights_file_with_an_array_version_is_one_clear_line(
    tmp_path: Path, weights: Path
) -> None:
    data = read_npz(weights)
    data["version"] = np.array([1, 2])
    bad = tmp_path / "bad.npz"
    write_npz(bad, data)
    with pytest.raises(ValueError, match="version entry"):
        DHPController.load(bad)


def test_result_files_follow_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        path = write_text(tmp_path / "x.txt", "hi")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
