"""The deploy adaptive critic (``antislip.control.dhp_deploy``) and its presets.

The kernel against the slow oracle of ``dhp_deploy_oracle`` at every step (error coordinates,
a PI or traction-control baseline, torque penalty, normalised steps); with every switch off it
is the paper's kernel bit for bit; with its residual switched off it is its baseline bit for
bit; the guard stops the learning instead of letting the weights blow up.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from antislip.control.dhp import S_WA, S_WC, S_WV
from antislip.control.dhp_controller import DHPController, DHPSettings, check_packed
from antislip.control.dhp_deploy import (
    N_DEPLOY_STATE,
    P_BASE_PARAMS,
    P_THETA0,
    S_BASE,
    S_FROZEN,
    S_FROZEN_AT,
    project_gains,
)
from antislip.control.gains import DESIGNED_PI, DESIGNED_SLIP_LIMITER, DESIGNED_TYRE_PI
from antislip.control.networks import N_WEIGHTS
from antislip.control.spec import (
    VelocityControllerSpec,
    dhp_controller,
    pi_controller,
    traction_controller,
)
from antislip.errors import AntislipInputError
from antislip.experiments.learning import run_learning, simulation1_commands
from antislip.loops.log import log_series
from antislip.loops.runner import closed_loop
from antislip.model.integrate import plant_step
from antislip.model.params import VehicleParams
from antislip.model.plant import PlantConfig
from antislip.model.roads import constant_field, surface_field
from antislip.names import DHP_DEPLOY_CODE
from dhp_deploy_oracle import OracleDeploy

T = 0.01


def _commands(n: int) -> np.ndarray:
    t = np.arange(n) * T
    return np.column_stack([0.6 + 0.4 * np.sin(2.0 * t), 0.8 * np.cos(1.3 * t)])


CASES = {
    "error inputs, no baseline": {"base": "none"},
    "raw inputs, PI": {"inputs": "raw", "base": "pi"},
    "PI, penalty, plain steps": {"torque_penalty": 1e-3, "normalized": False, "alpha": 0.1},
    "PI, gamma < 1": {"gamma": 0.8, "eta": 0.5},
    "RLS model, gain bounds": {"model": "rls", "gain_floor": 0.5, "gain_ceiling": 1.2},
}


@pytest.mark.parametrize("case", list(CASES))
def test_step_matches_the_oracle_at_every_step(case: str) -> None:
    settings = DHPSettings.from_preset("deploy", "paper", **{"base": "pi", **CASES[case]})
    params = VehicleParams()
    ctrl = DHPController(settings, params, T, seed=4)
    st = ctrl.state
    base_p = ctrl.packed[P_BASE_PARAMS:]
    oracle = OracleDeploy(
        st[S_WA : S_WA + N_WEIGHTS].copy(),
        st[S_WV : S_WV + N_WEIGHTS].copy(),
        st[S_WC : S_WC + N_WEIGHTS].copy(),
        ctrl.model_parameters,
        settings,
        st[S_BASE:S_FROZEN].copy(),
        base_p.copy(),
        cov=ctrl.model_covariance,
    )
    p, road = params.packed(), constant_field(1.0).arrays
    s_pkg, s_orc = np.zeros(5), np.zeros(5)
    for k, (vd, wd) in enumerate(_commands(300)):
        tau = ctrl.step(s_pkg[3], s_pkg[4], vd, wd)
        u = oracle.step(s_orc[3], s_orc[4], vd, wd, np.nan, np.nan)
        for name, a, b in (
            ("torques", np.array(tau), u),
            ("action", ctrl.action_weights, oracle.wa),
            ("verification", ctrl.verification_weights, oracle.wv),
            ("critic", ctrl.critic_weights, oracle.wc),
            ("model", ctrl.model_parameters, oracle.theta),
        ):
            assert_allclose(a, b, rtol=1e-8, atol=1e-10, err_msg=f"{name} at step {k}")
        plant_step(s_pkg, tau[0], tau[1], 0.0, 0.0, p, 0, road, T, 2)
        plant_step(s_orc, u[0], u[1], 0.0, 0.0, p, 0, road, T, 2)
    assert np.abs(ctrl.action_weights - st[S_WA : S_WA + N_WEIGHTS]).max() == 0.0  # a view
    assert ctrl.steps == 300


def test_the_oracle_has_teeth() -> None:
    """Without the baseline's gain in the target (a plausible slip) the weights drift apart."""
    settings = DHPSettings.from_preset("deploy", "paper", base="pi")
    ctrl = DHPController(settings, VehicleParams(), T, seed=4)
    st = ctrl.state
    wrong = dataclasses.replace(settings, base="none")
    oracle = OracleDeploy(
        st[S_WA : S_WA + N_WEIGHTS].copy(),
        st[S_WV : S_WV + N_WEIGHTS].copy(),
        st[S_WC : S_WC + N_WEIGHTS].copy(),
        ctrl.model_parameters,
        wrong,
        st[S_BASE:S_FROZEN].copy(),
        ctrl.packed[P_BASE_PARAMS:].copy(),
    )
    for vd, wd in _commands(50):  # the same measurements for both: only the updates differ
        ctrl.step(0.3, 0.1, vd, wd)
        oracle.step(0.3, 0.1, vd, wd, np.nan, np.nan)
    assert np.abs(ctrl.verification_weights - oracle.wv).max() > 1e-6


def test_every_switch_off_is_the_paper_kernel_bit_for_bit() -> None:
    cmd = simulation1_commands(2000, T)
    paper = run_learning(DHPController(DHPSettings(), seed=2), cmd)
    off = DHPController(DHPSettings(preset="deploy"), seed=2)
    deploy = run_learning(off, cmd)
    for key in ("v", "omega", "tau_l", "tau_r"):
        assert np.array_equal(paper.series[key], deploy.series[key])
    assert np.array_equal(paper.extras["action_weights"], deploy.extras["action_weights"])


@pytest.mark.parametrize("variant", ["paper", "tyre"])
def test_residual_switched_off_is_the_baseline_bit_for_bit(variant: str) -> None:
    """With the guard tripped the deploy critic drives with its baseline alone."""
    base_name = "traction" if variant == "tyre" else "pi"
    settings = DHPSettings.from_preset("deploy", variant, base=base_name, torque_limit=10.0)
    spec = dhp_controller(settings, seed=1)
    spec.state0[S_FROZEN] = 1.0
    if variant == "tyre":
        base = traction_controller(DESIGNED_TYRE_PI, DESIGNED_SLIP_LIMITER)
        plant = PlantConfig(variant="tyre", road=surface_field("snow"))
    else:
        base = pi_controller(DESIGNED_PI)
        plant = PlantConfig(variant="paper", road=constant_field(0.5))
    cmd = _commands(1500)
    a = log_series(closed_loop(spec, plant, cmd.shape[0], commands=cmd).log)
    b = log_series(closed_loop(base, plant, cmd.shape[0], commands=cmd).log)
    assert a["utility"].max() > 0.0  # the critic's U(t); a baseline logs 0
    assert a.keys() == b.keys()  # every column (a paper run has no load_l, load_r)
    for key in set(a) - {"utility"}:
        assert np.array_equal(a[key], b[key], equal_nan=True), key


def test_the_guard_stops_learning_instead_of_diverging() -> None:
    settings = DHPSettings.from_preset(
        "deploy", "paper", alpha=1e5, eta=1e5, normalized=False, weight_bound=5.0, base="pi"
    )
    ctrl = DHPController(settings, seed=0)
    run = run_learning(ctrl, _commands(3000))
    assert run.status == "ok"
    assert ctrl.state[S_FROZEN] == 1.0
    k = ctrl.state[S_FROZEN_AT]
    assert 0 < k < 3000 and ctrl.steps == k  # no learning step after it tripped
    unguarded = dataclasses.replace(settings, weight_bound=0.0)
    assert run_learning(DHPController(unguarded, seed=0), _commands(3000)).status == "diverged"


def test_presets() -> None:
    assert DHPSettings.from_preset("paper") == DHPSettings()
    tyre = DHPSettings.from_preset("deploy", "tyre")
    assert (tyre.base, tyre.base_design, tyre.inputs) == ("none", "tyre", "error")
    paper = DHPSettings.from_preset("deploy", "traction", alpha=3.0, base="pi")
    assert (paper.base, paper.base_design, paper.alpha) == ("pi", "paper", 3.0)
    with pytest.raises(AntislipInputError, match="not a slip variant"):
        DHPSettings.from_preset("deploy", "ice")
    with pytest.raises(AntislipInputError, match="preset = 'fancy' is not allowed"):
        DHPSettings.from_preset("fancy")
    with pytest.raises(AntislipInputError, match="^base, torque_penalty: a setting of the deploy"):
        DHPSettings(base="pi", torque_penalty=1.0)
    with pytest.raises(AntislipInputError, match="inputs = 'scaled' is not allowed"):
        DHPSettings(preset="deploy", inputs="scaled")
    with pytest.raises(AntislipInputError, match="normalized"):
        DHPSettings(preset="deploy", normalized=1)  # type: ignore[arg-type]


def test_spec_state_and_packing() -> None:
    spec = dhp_controller(DHPSettings.from_preset("deploy", "tyre"), seed=0)
    assert spec.code == DHP_DEPLOY_CODE and spec.state0.shape == (N_DEPLOY_STATE,)
    check_packed(spec.params, spec.state0)
    with pytest.raises(AntislipInputError, match="shape"):
        check_packed(spec.params, spec.state0[:-1])
    with pytest.raises(AntislipInputError, match="packed settings"):
        check_packed(spec.params[:-1], spec.state0)


def test_encoders_are_required_with_traction_control() -> None:
    assert not DHPController(DHPSettings.from_preset("deploy", "tyre"), seed=0).measures_wheels
    ctrl = DHPController(DHPSettings.from_preset("deploy", "tyre", base="traction"), seed=0)
    assert ctrl.measures_wheels
    with pytest.raises(AntislipInputError, match="wheel encoders"):
        ctrl.step(0.0, 0.0, 0.5, 0.0)
    for _ in range(20):  # from rest toward 0.5 m/s: the baseline's integrator pushes
        tl, tr = ctrl.step(0.0, 0.0, 0.5, 0.0, wl=0.0, wr=0.0)
    assert tl > 1.0 and tr > 1.0


def test_weights_file_round_trip(tmp_path) -> None:  # type: ignore[no-untyped-def]
    ctrl = DHPController(DHPSettings.from_preset("deploy", "tyre"), seed=5)
    run_learning(ctrl, _commands(500), PlantConfig(variant="tyre", road=surface_field("dry")))
    path = ctrl.save(tmp_path / "w.npz")
    back = DHPController.load(path)
    assert back.settings == ctrl.settings and np.array_equal(back.state, ctrl.state)


def test_gain_projection_keeps_sign_and_range() -> None:
    settings = DHPSettings.from_preset("deploy", "paper", model="rls", gain_floor=0.1)
    cfg = settings.packed(VehicleParams(), T)
    nominal = cfg[P_THETA0 : P_THETA0 + 8].reshape(2, 4).copy()
    theta = nominal.copy()
    theta[0, 0] = -5.0 * nominal[0, 0]  # a gain identified with the wrong sign
    theta[0, 1] = 10.0 * nominal[0, 1]  # ... and one ten times too large
    theta[1, 0] = 0.5 * nominal[1, 0]  # ... and one inside the bounds
    theta[0, 2] = 7.0  # not an input gain: left alone
    project_gains(theta, cfg)
    assert theta[0, 0] == pytest.approx(0.1 * nominal[0, 0])
    assert theta[0, 1] == pytest.approx(1.0 * nominal[0, 1])  # gain_ceiling's default 1
    assert theta[1, 0] == pytest.approx(0.5 * nominal[1, 0]) and theta[0, 2] == 7.0


def test_a_weights_file_of_the_first_format_still_loads(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A file written before the presets (its settings without the deploy fields) is a paper
    controller; one that drops only some of them is refused."""
    import json

    from antislip.control.dhp_settings import DEPLOY_FIELDS
    from antislip.control.weights_file import checksum
    from antislip.io import write_npz

    ctrl = DHPController(DHPSettings(), seed=3)
    ctrl.save(tmp_path / "new.npz")
    with np.load(tmp_path / "new.npz", allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    meta = json.loads(str(arrays["meta"]))

    def _write(name: str, drop: tuple[str, ...]) -> object:
        m = json.loads(json.dumps(meta))
        for k in drop:
            del m["settings"][k]
        text = json.dumps(m, sort_keys=True)
        out = dict(arrays, meta=np.array(text), checksum=np.array(checksum(ctrl.state, text)))
        return write_npz(tmp_path / name, out)

    old = DHPController.load(_write("old.npz", ("preset", *DEPLOY_FIELDS)))
    assert old.settings == ctrl.settings and np.array_equal(old.state, ctrl.state)
    with pytest.raises(AntislipInputError, match="not the fields of its record"):
        DHPController.load(_write("half.npz", ("preset", "inputs")))
    with pytest.raises(AntislipInputError, match="not the fields of its record"):
        DHPController.load(_write("no-base.npz", ("base",)))


def test_kernel_code_and_packing_must_agree() -> None:
    paper = dhp_controller(DHPSettings(), seed=0)
    deploy = dhp_controller(DHPSettings.from_preset("deploy", "paper"), seed=0)
    with pytest.raises(AntislipInputError, match="runs the deploy kernel; its params are packed"):
        VelocityControllerSpec("dhp", DHP_DEPLOY_CODE, paper.params, paper.state0)
    with pytest.raises(AntislipInputError, match="runs the paper kernel"):
        VelocityControllerSpec("dhp", paper.code, deploy.params, deploy.state0)
    bad = deploy.params.copy()
    bad[P_BASE_PARAMS + 6] = 0.0  # the baseline's torque limit
    with pytest.raises(AntislipInputError, match="baseline gains"):
        VelocityControllerSpec("dhp", DHP_DEPLOY_CODE, bad, deploy.state0)
    state = deploy.state0.copy()
    state[S_FROZEN] = 0.5
    with pytest.raises(AntislipInputError, match="guard's entries"):
        VelocityControllerSpec("dhp", DHP_DEPLOY_CODE, deploy.params, state)


def test_a_tripped_guard_without_a_baseline_keeps_driving() -> None:
    settings = DHPSettings.from_preset("deploy", "paper", alpha=1e5, eta=1e5, normalized=False)
    ctrl = DHPController(dataclasses.replace(settings, weight_bound=5.0), seed=0)
    run = run_learning(ctrl, _commands(3000))
    assert ctrl.state[S_FROZEN] == 1.0 and run.metrics["guard_tripped_at_step"] == ctrl.steps
    k = int(ctrl.state[S_FROZEN_AT])
    assert np.abs(run.series["tau_l"][k + 5 :]).max() > 1.0  # torques after the trip
    fresh = DHPController(DHPSettings.from_preset("deploy", "paper"), seed=0)
    assert run_learning(fresh, _commands(3000)).metrics["guard_tripped_at_step"] is None
    assert (
        "guard_tripped_at_step"
        not in run_learning(DHPController(DHPSettings(), seed=0), _commands(3000)).metrics
    )
