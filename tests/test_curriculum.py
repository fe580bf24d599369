"""The excitation curriculum of the deploy critic's pretraining, and the presets on the CLI."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.errors import AntislipInputError
from antislip.experiments.curriculum import (
    Curriculum,
    design_plant,
    excitation_commands,
    pretrained_deploy,
)
from antislip.model.plant import PlantConfig

T = 0.01


def test_commands_cover_the_envelope_within_their_rates() -> None:
    cur = Curriculum()
    cmd = excitation_commands(60_000, T, seed=3, curriculum=cur)
    v, w = cmd[:, 0], cmd[:, 1]
    assert cur.v_range[0] <= v.min() < -0.5 and 1.5 < v.max() <= cur.v_range[1]
    assert cur.omega_range[0] <= w.min() < -1.5 and 1.5 < w.max() <= cur.omega_range[1]
    assert np.mean(v == 0.0) > 0.05 and np.mean(w == 0.0) > 0.05  # standing, driving straight
    assert np.abs(np.diff(v)).max() <= cur.accel * T + 1e-12
    assert np.abs(np.diff(w)).max() <= cur.omega_accel * T + 1e-12
    assert np.any(np.diff(v) < 0.0)  # braking


def test_a_bad_sampling_interval_is_refused() -> None:
    with pytest.raises(AntislipInputError, match="^T = "):
        excitation_commands(10, T=0.0)


def test_commands_are_seeded() -> None:
    a = excitation_commands(5000, T, seed=1)
    assert np.array_equal(a, excitation_commands(5000, T, seed=1))
    assert not np.array_equal(a, excitation_commands(5000, T, seed=2))


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"v_range": (1.0, 1.0)}, "low end must be below"),
        ({"hold": (0.0, 1.0)}, "hold times must be positive"),
        ({"p_zero": 1.5}, "p_zero"),
        ({"accel": -1.0}, "accel"),
    ],
)
def test_bad_curriculum(changes: dict[str, object], match: str) -> None:
    with pytest.raises(AntislipInputError, match=match):
        Curriculum(**changes)  # type: ignore[arg-type]


def test_pretraining_runs_on_the_design_plant() -> None:
    plant = design_plant(PlantConfig(), "tyre")
    assert plant.variant == "tyre" and plant.road.name == "surface:dry"
    st = DHPSettings.from_preset("deploy", "tyre")
    ctrl, run = pretrained_deploy(st, PlantConfig(), "tyre", steps=3000, seed=0)
    assert run.status == "ok" and ctrl.steps == 3000
    again, _ = pretrained_deploy(st, PlantConfig(), "tyre", steps=3000, seed=0)
    assert np.array_equal(ctrl.state, again.state)
    assert not np.array_equal(ctrl.state, DHPController(st, seed=0).state)


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "antislip", *args], cwd=cwd, capture_output=True, text=True
    )


@pytest.mark.slow
def test_learn_and_track_take_the_deploy_preset(tmp_path: Path) -> None:
    out = _cli("learn", "--preset", "deploy", "--steps", "2000", "--out", "w", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    loaded = DHPController.load(tmp_path / "w" / "weights.npz")
    assert loaded.settings == DHPSettings.from_preset("deploy", "paper")
    out = _cli(
        "track", "--preset", "deploy", "--variant", "tyre", "--pretrain-steps", "1000",
        "--out", "t", cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "excitation curriculum" in out.stdout
    bad = _cli("learn", "--preset", "fancy", "--steps", "10", "--out", "b", cwd=tmp_path)
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and "preset" in bad.stderr


def test_weights_of_another_preset_are_refused(tmp_path: Path) -> None:
    path = DHPController(DHPSettings(), seed=0).save(tmp_path / "paper.npz")
    out = _cli("track", "--preset", "deploy", "--weights", str(path), "--out", "t", cwd=tmp_path)
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "learned with preset = 'paper'" in out.stderr and str(path) in out.stderr
    deploy = DHPController(DHPSettings.from_preset("deploy", "paper", inputs="raw"), seed=0)
    other = deploy.save(tmp_path / "raw.npz")
    out = _cli("track", "--preset", "deploy", "--weights", str(other), "--out", "t", cwd=tmp_path)
    assert out.returncode == 2 and "learned with inputs = 'raw'" in out.stderr
    out = _cli("track", "--preset", "deploy", "--controller", "pi", "--out", "t", cwd=tmp_path)
    assert out.returncode == 2 and "this scenario's controller is 'pi'" in out.stderr
