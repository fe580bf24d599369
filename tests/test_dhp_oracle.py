"""The compiled DHP step (eqs. 34-37, steps 1-8) against the slow oracle of ``dhp_oracle``.

Package and oracle each drive their own copy of the plant (the RK4 slip model at rho = 1) in
closed loop from the same initial weights, and must agree at *every* step, to 1e-12, on the
torques and on the action, verification and critic weights (and the RLS model), for the
fixed and the on-line model, gamma = 1 and gamma < 1. Two drivers are checked: the Python
object (``DHPController.step``) and the compiled closed loop (``run_learning``).

The oracle has teeth: a variant that evaluates the critic at R(t) instead of the predicted
R(t+1) (the known bug of reading-decisions.md) drifts away from the package by many orders of
magnitude more than the tolerance, while the correct oracle stays within it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from numpy.testing import assert_allclose

from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.experiments.learning import run_learning, simulation1_commands
from antislip.model.integrate import plant_step
from antislip.model.params import VehicleParams
from antislip.model.plant import PlantConfig
from antislip.model.roads import constant_field
from dhp_oracle import OracleDHP, from_state

T = 0.01
N_STEPS = 300
RTOL = ATOL = 1e-12


def _commands(kind: str, n: int) -> np.ndarray:
    if kind == "simulation1":
        return simulation1_commands(n, T)
    # a livelier command than Simulation 1's first seconds (v_d ~ 0 there): v and omega both
    # move, so the omega^2 and omega v terms of the model and their Jacobians all matter
    t = np.arange(n) * T
    return np.column_stack([0.6 + 0.4 * np.sin(2.0 * t), 0.8 * np.cos(1.3 * t)])


def _oracle_for(ctrl: DHPController, critic_at: str = "predicted") -> OracleDHP:
    return from_state(
        ctrl.action_weights,
        ctrl.verification_weights,
        ctrl.critic_weights,
        ctrl.model_parameters,
        ctrl.model_covariance,
        ctrl.settings,
        critic_at,
    )


@dataclass
class History:
    torques: np.ndarray
    wa: np.ndarray
    wv: np.ndarray
    wc: np.ndarray
    theta: np.ndarray


def _side_by_side(
    settings: DHPSettings, seed: int, commands: np.ndarray, critic_at: str = "predicted"
) -> tuple[History, History]:
    params = VehicleParams()
    ctrl = DHPController(settings, params, T, seed)
    oracle = _oracle_for(ctrl, critic_at)
    p = params.packed()
    road = constant_field(1.0).arrays
    s_pkg = np.zeros(5)
    s_orc = np.zeros(5)
    n = commands.shape[0]
    pkg = History(*(np.empty((n, m)) for m in (2, 23, 23, 23, 8)))
    orc = History(*(np.empty((n, m)) for m in (2, 23, 23, 23, 8)))
    for k in range(n):
        vd, wd = commands[k]
        tl, tr = ctrl.step(s_pkg[3], s_pkg[4], vd, wd)
        u = oracle.step(s_orc[3], s_orc[4], vd, wd)
        pkg.torques[k] = tl, tr
        pkg.wa[k] = ctrl.action_weights
        pkg.wv[k] = ctrl.verification_weights
        pkg.wc[k] = ctrl.critic_weights
        pkg.theta[k] = ctrl.model_parameters.ravel()
        orc.torques[k] = u
        orc.wa[k] = oracle.wa
        orc.wv[k] = oracle.wv
        orc.wc[k] = oracle.wc
        orc.theta[k] = oracle.theta.ravel()
        plant_step(s_pkg, tl, tr, 0.0, 0.0, p, 0, road, T, 2)
        plant_step(s_orc, u[0], u[1], 0.0, 0.0, p, 0, road, T, 2)
    return pkg, orc


def _assert_every_step_agrees(pkg: History, orc: History) -> None:
    for name in ("torques", "wa", "wv", "wc", "theta"):
        a = getattr(pkg, name)
        b = getattr(orc, name)
        bad = ~np.isclose(a, b, rtol=RTOL, atol=ATOL)
        if bad.any():
            k = int(np.argwhere(bad)[0, 0])
            assert_allclose(
                a[k], b[k], err_msg=f"{name} differs first at step {k}", rtol=RTOL, atol=ATOL
            )


CASES = {
    "fixed, gamma 1": DHPSettings(),
    "rls, gamma 1": DHPSettings(model="rls"),
    "fixed, gamma 0.9": DHPSettings(gamma=0.9),
    "fixed, unequal sigmas": DHPSettings(sigma_v=0.2, sigma_omega=0.6),
    "rls, gamma 0.95": DHPSettings(model="rls", gamma=0.95),
    # (much faster rates, e.g. alpha 0.1 / eta 0.05, drive this loop into a saturated
    # excursion where rounding differences grow to ~1e-10: a test of the loop's
    # sensitivity, not of the update rules, so the rates stay moderate here)
    "fixed, copy period 3, faster rates": DHPSettings(copy_period=3, alpha=0.05, eta=0.02),
}


@pytest.mark.parametrize("commands", ["simulation1", "lively"])
@pytest.mark.parametrize("case", CASES)
def test_controller_step_matches_oracle_at_every_step(case: str, commands: str) -> None:
    settings = CASES[case]
    pkg, orc = _side_by_side(settings, seed=7, commands=_commands(commands, N_STEPS))
    _assert_every_step_agrees(pkg, orc)
    # the comparison is not vacuous: the weights really learned, the critic really copied
    assert np.max(np.abs(pkg.wa[-1] - pkg.wa[0])) > 1e-4
    assert np.max(np.abs(pkg.wv[-1] - pkg.wv[0])) > 1e-4
    assert not np.array_equal(pkg.wc[0], pkg.wc[-1])
    if settings.model == "rls":
        assert np.max(np.abs(pkg.theta[-1] - pkg.theta[0])) > 1e-9  # the model moved


@pytest.mark.parametrize("model", ["fixed", "rls"])
def test_compiled_closed_loop_matches_oracle(model: str) -> None:
    # run_learning's compiled loop (plant + dhp_step in one kernel), logging every step
    settings = DHPSettings(model=model, gamma=0.98)
    params = VehicleParams()
    cmds = _commands("lively", N_STEPS)
    ctrl = DHPController(settings, params, T, seed=3)
    oracle = _oracle_for(ctrl)
    run = run_learning(ctrl, cmds, PlantConfig(params=params, T=T, substeps=2), decimation=1)
    assert run.status == "ok"
    p = params.packed()
    road = constant_field(1.0).arrays
    s = np.zeros(5)
    for k in range(N_STEPS):
        assert_allclose([run.series["v"][k], run.series["omega"][k]], s[3:], rtol=RTOL, atol=ATOL)
        u = oracle.step(s[3], s[4], *cmds[k])
        assert_allclose([run.series["tau_l"][k], run.series["tau_r"][k]], u, rtol=RTOL, atol=ATOL)
        # the loop logs the weights after step k's update
        assert_allclose(run.action_weights[k], oracle.wa, err_msg=f"step {k}", rtol=RTOL, atol=ATOL)
        assert_allclose(
            run.verification_weights[k], oracle.wv, err_msg=f"step {k}", rtol=RTOL, atol=ATOL
        )
        plant_step(s, u[0], u[1], 0.0, 0.0, p, 0, road, T, 2)
    assert_allclose(ctrl.critic_weights, oracle.wc, rtol=RTOL, atol=ATOL)
    assert_allclose(ctrl.model_parameters, oracle.theta, rtol=RTOL, atol=ATOL)
    assert_allclose(run.final_plant_state, s, rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("commands", ["simulation1", "lively"])
def test_critic_is_evaluated_at_the_predicted_next_state(commands: str) -> None:
    cmds = _commands(commands, N_STEPS)
    pkg, right = _side_by_side(DHPSettings(), seed=7, commands=cmds)
    _, wrong = _side_by_side(DHPSettings(), seed=7, commands=cmds, critic_at="current")
    _assert_every_step_agrees(pkg, right)
    gap = max(np.max(np.abs(pkg.wv - wrong.wv)), np.max(np.abs(pkg.wa - wrong.wa)))
    # the R(t) variant differs by far more than the tolerance the right oracle meets
    assert gap > 1e-3, f"R(t) and R(t+1) critics are indistinguishable here (gap {gap:.3g})"


def test_oracle_variant_differs_in_the_first_learning_step() -> None:
    # one step from rest with a nonzero command: R(t+1) != R(t), so lambda(t+1) differs
    ctrl = DHPController(DHPSettings(), VehicleParams(), T, seed=1)
    right = _oracle_for(ctrl)
    wrong = _oracle_for(ctrl, critic_at="current")
    ctrl.step(0.0, 0.0, 0.5, 0.3)
    right.step(0.0, 0.0, 0.5, 0.3)
    wrong.step(0.0, 0.0, 0.5, 0.3)
    assert_allclose(ctrl.verification_weights, right.wv, rtol=RTOL, atol=ATOL)
    assert_allclose(ctrl.action_weights, right.wa, rtol=RTOL, atol=ATOL)
    gap = np.max(np.abs(ctrl.verification_weights - wrong.wv))
    assert gap > 1e-8, gap  # ~3e-7 here: 1e4 times the tolerance the right oracle meets
