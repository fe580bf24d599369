"""examples/embedded: the firmware-style loop built on an export, against DHPController.step.

Built by the example's Makefile with the system ``cc`` (skipped, saying so, without ``cc`` or
``make``), fed rows of a closed-loop run's measurements and commands on standard input; its
torques (printed with %.17g, every bit) must be the Python controller's on the same rows,
learning on line.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.experiments.learning import simulation1_commands
from antislip.loops.log import log_series
from antislip.loops.runner import closed_loop
from antislip.model.plant import PlantConfig
from antislip.model.roads import surface_field
from exported_c import export_folder, need_cc

EMBEDDED = Path(__file__).resolve().parent.parent / "examples" / "embedded"
ROWS = 5000
COLUMNS = ("v", "omega", "v_d", "omega_d", "wheel_l", "wheel_r")


def _build(export: Path, out: Path) -> Path:
    need_cc()
    make = shutil.which("make")
    if make is None:
        pytest.skip("no `make` on PATH: examples/embedded is built by its Makefile")
    cmd = [make, "-s", "-C", str(EMBEDDED), f"EXPORT={export}", f"OUT={out}"]
    subprocess.run(cmd, check=True, capture_output=True)
    return out


def _rows(settings: DHPSettings) -> np.ndarray:
    """Measurements and commands of a run of the controller on snow (the wheels slip)."""
    plant = PlantConfig(variant="tyre", road=surface_field("snow"))
    cmd = simulation1_commands(ROWS) * 2.0
    log = log_series(closed_loop(DHPController(settings, seed=5), plant, ROWS, commands=cmd).log)
    return np.stack([log[c] for c in COLUMNS], axis=1)


def test_embedded_loop_gives_the_python_controllers_torques(tmp_path: Path) -> None:
    settings = DHPSettings.from_preset("deploy", "tyre", base="traction")
    ctrl = DHPController(settings, seed=9)
    binary = _build(export_folder(ctrl, tmp_path), tmp_path / "loop")
    rows = _rows(settings)
    text = (
        ",".join(COLUMNS) + "\n" + "".join(",".join(repr(float(x)) for x in r) + "\n" for r in rows)
    )
    run = subprocess.run([str(binary)], input=text, capture_output=True, text=True, check=True)
    got = np.array([[float(x) for x in line.split(",")] for line in run.stdout.splitlines()])
    want = np.array([ctrl.step(*r[:4], True, r[4], r[5]) for r in rows])
    assert got.shape == (ROWS, 2) and ctrl.steps > 0
    assert np.max(np.abs(got - want)) <= 1e-12, np.max(np.abs(got - want))


def test_embedded_loop_names_a_bad_row(tmp_path: Path) -> None:
    ctrl = DHPController(DHPSettings.from_preset("deploy", "tyre", base="traction"), seed=9)
    binary = _build(export_folder(ctrl, tmp_path), tmp_path / "loop")
    bad_rows = (
        ("0,0,1,0,0\n", "not six"),
        ("v,1,2,3,4,5\n", "not six"),
        ("0,0,1,0,0,nan\n", "finite"),
    )
    for bad, why in bad_rows:
        run = subprocess.run(
            [str(binary)], input="0,0,1,0,0,0\n" + bad, capture_output=True, text=True
        )
        assert run.returncode == 2 and run.stdout.count("\n") == 1
        assert run.stderr.startswith("row 2:") and why in run.stderr
