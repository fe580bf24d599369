"""The C export (``antislip.control.export_c``) against the compiled kernel, bit for bit.

Each case exports a controller, compiles the C with the system ``cc`` and runs it for 10^5
steps in closed loop with the compiled plant (the loop calls it back through ctypes as a
Python controller), and the numba controller in the all-compiled loop on the same plant and
commands: the torques and velocities at every step and the whole final state (weights,
model, covariances, counters, baseline, guard) must agree to 1e-12. Without ``cc`` every
test here skips, saying so.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from antislip.control.dhp import S_WA, S_WC, S_WV
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.control.dhp_deploy import S_FROZEN, S_FROZEN_AT
from antislip.control.networks import N_WEIGHTS
from antislip.experiments.learning import run_learning, simulation1_commands
from antislip.loops.log import log_series
from antislip.loops.runner import SlowControllerWarning, closed_loop
from antislip.model.plant import PlantConfig
from antislip.model.roads import constant_field, surface_field
from exported_c import CController, export_folder, need_cc

N = 100_000
#: The agreement required (the issue's); the tests measure exactly 0 on x86-64 with glibc.
TOL = 1e-12


def _commands(n: int) -> np.ndarray:
    """Simulation 1's slow sweep with steps of v_d on top (excites the limiter and the RLS)."""
    cmd = simulation1_commands(n)
    k = np.arange(n)
    cmd[:, 0] += 0.8 * ((k // 700) % 3 == 1)
    return cmd


CASES = {
    "paper-rls": (DHPSettings(model="rls"), PlantConfig(variant="paper", road=constant_field(0.5))),
    "deploy-tyre": (
        DHPSettings.from_preset("deploy", "tyre"),
        PlantConfig(variant="tyre", road=surface_field("snow")),
    ),
    # the guard trips at learning step 46822 of this run (pinned settings)
    "deploy-traction-rls-guard": (
        DHPSettings.from_preset(
            "deploy",
            "tyre",
            base="traction",
            model="rls",
            gain_floor=0.2,
            gain_ceiling=3.0,
            alpha=0.1,
            eta=0.01,
            normalized=True,
            weight_bound=50.0,
        ),
        PlantConfig(variant="tyre", road=surface_field("ice")),
    ),
    "deploy-pi": (
        DHPSettings.from_preset("deploy", "paper", base="pi"),
        PlantConfig(variant="paper", road=constant_field(0.5)),
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_c_step_equals_the_compiled_kernel_in_closed_loop(case: str, tmp_path: Path) -> None:
    need_cc()
    settings, plant = CASES[case]
    ctrl = DHPController(settings, seed=4)
    c = CController(export_folder(ctrl, tmp_path), ctrl.state.shape[0])
    assert np.array_equal(c.state, ctrl.state)  # the constants carry every bit
    w0 = ctrl.state[S_WA : S_WV + N_WEIGHTS].copy()
    cmd = _commands(N)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SlowControllerWarning)
        run_c = log_series(closed_loop(c, plant, N, commands=cmd).log)
    run_nb = run_learning(ctrl, cmd, plant, decimation=1)  # the all-compiled loop
    assert run_nb.status == "ok" and run_c["tau_l"].shape == (N,)
    for key in ("tau_l", "tau_r", "v", "omega"):
        diff = np.max(np.abs(run_c[key] - run_nb.series[key]))
        assert diff <= TOL, (key, diff)
    # the whole state: weights, model, covariances, step counter, baseline, guard
    assert np.max(np.abs(c.state - ctrl.state)) <= TOL
    assert np.all(c.state[S_WA : S_WV + N_WEIGHTS] != w0)  # every weight learned
    tripped = settings.preset == "deploy" and ctrl.state[S_FROZEN] == 1.0
    assert tripped == case.endswith("guard")  # in C as in numba: the states are equal
    assert ctrl.steps == (ctrl.state[S_FROZEN_AT] if tripped else N)
    if tripped:
        assert 1000 < ctrl.steps < N  # it learned a while, then the guard stopped it


def test_learning_switched_off_keeps_the_weights(tmp_path: Path) -> None:
    need_cc()
    ctrl = DHPController(DHPSettings.from_preset("deploy", "tyre"), seed=1)
    c = CController(export_folder(ctrl, tmp_path), ctrl.state.shape[0])
    c.learn = 0
    w0 = c.state.copy()
    for v in np.linspace(0.0, 1.0, 50):
        tl, tr = c.step(v, 0.1, 1.0, 0.0)
        assert (tl, tr) == ctrl.step(v, 0.1, 1.0, 0.0, learn=False)
    weights = slice(S_WA, S_WC + N_WEIGHTS)  # action, verification and critic
    assert np.array_equal(c.state[weights], w0[weights])  # they did not move


def test_a_non_finite_input_is_refused_and_changes_nothing(tmp_path: Path) -> None:
    need_cc()
    settings = DHPSettings.from_preset("deploy", "tyre", base="traction")
    ctrl = DHPController(settings, seed=1)
    c = CController(export_folder(ctrl, tmp_path), ctrl.state.shape[0])
    before = c.state.copy()
    for bad in ((math.nan, 0.0, 1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0, 0.0, math.inf)):
        with pytest.raises(ValueError, match="refused"):
            c.step(*bad)
    assert np.array_equal(c.state, before)


def test_the_kernels_are_compiled_without_fastmath() -> None:
    """The bit-level agreement rests on it: fastmath lets LLVM fuse and reorder."""
    from antislip.control import baselines, dhp, dhp_deploy, networks, traction, vehicle_model

    kernels = [
        networks.forward, networks.input_jacobian, networks.weight_gradient,
        vehicle_model.predict, vehicle_model.rls_update, dhp.dhp_step, dhp_deploy.deploy_step,
        dhp_deploy.project_gains, baselines.pi_limited, traction.traction_velocity_control,
    ]  # fmt: skip
    for k in kernels:
        assert not k.targetoptions.get("fastmath", False), k.__name__


def test_fused_multiply_adds_change_the_bits(tmp_path: Path) -> None:
    """The agreement check can fail: contracted into FMAs, the same C differs at once."""
    need_cc()
    if "fma" not in Path("/proc/cpuinfo").read_text(errors="replace").split():
        pytest.skip("this CPU has no FMA unit (or no /proc/cpuinfo): nothing to contract")
    ctrl = DHPController(DHPSettings.from_preset("deploy", "tyre"), seed=3)
    folder = export_folder(ctrl, tmp_path)
    n = ctrl.state.shape[0]
    exact = CController(folder, n)
    fused = CController(folder, n, flags=("-std=c99", "-O2", "-march=native", "-ffp-contract=fast"))
    rng = np.random.default_rng(0)
    for _ in range(200):
        x = rng.normal(size=4)
        exact.step(*x)
        fused.step(*x)
        ctrl.step(*x)
    assert np.array_equal(exact.state, ctrl.state)
    assert not np.array_equal(fused.state, ctrl.state)
