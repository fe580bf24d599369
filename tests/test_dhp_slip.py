"""The slip-aware deploy critic (``antislip.control.dhp_slip``) and its place in the presets.

The kernel against the slow complex-step oracle of ``dhp_slip_oracle`` at every step, on
measurements that drive the wheels past their slip thresholds, brake and stand; the oracle
has teeth; the preset is slip-aware on the tyre plant only, and the encoder-blind preset
keeps today's settings and records.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from antislip.control.dhp import S_WA, S_WC, S_WV
from antislip.control.dhp_controller import DHPController, DHPSettings, check_packed
from antislip.control.dhp_settings import DEPLOY_SETTINGS
from antislip.control.dhp_slip import (
    N_EXTRA,
    N_SLIP_STATE,
    T_LEFT,
    T_RIGHT,
    T_XA,
    T_XC,
    T_XV,
    W_SOPT,
)
from antislip.control.networks import N_WEIGHTS
from antislip.control.spec import dhp_controller
from antislip.errors import AntislipInputError
from antislip.model.params import VehicleParams
from antislip.names import DHP_DEPLOY_CODE
from dhp_slip_oracle import OracleSlip

T = 0.01


def _measurements(n: int) -> np.ndarray:
    """(v, omega, v_d, omega_d, wl, wr): a wheel that spins up and recovers, braking, rest."""
    t = np.arange(n) * T
    v = 0.8 + 0.6 * np.sin(1.5 * t)
    w = 0.4 * np.cos(0.9 * t)
    r, b = VehicleParams().r, VehicleParams().b
    spin_l = 1.0 + 0.5 * np.clip(np.sin(3.0 * t), 0.0, None)  # up to 50 % slip
    spin_r = 1.0 - 0.3 * np.clip(np.sin(2.0 * t + 1.0), 0.0, None)  # a locking wheel
    wl = (v - b * w) / r * spin_l
    wr = (v + b * w) / r * spin_r
    wl[n // 2 : n // 2 + 20] = 0.3  # near standstill: the guard of the slip's denominator
    vd = 1.0 + 0.5 * np.sin(0.7 * t)
    wd = 0.5 * np.sin(1.1 * t)
    return np.column_stack([v, w, vd, wd, wl, wr])


CASES = {
    "the preset": {},
    "the slip utility": {"slip_weight": 25.0},
    "no wheel model": {"wheel_model": False},
    "no wheel model, slip utility, gamma < 1": {
        "wheel_model": False,
        "slip_weight": 25.0,
        "gamma": 0.8,
    },
    "plain steps, high floor": {
        "normalized": False,
        "alpha": 0.05,
        "slip_floor": 0.2,
        "slip_weight": 25.0,
    },
}


def _oracle(ctrl: DHPController, settings: DHPSettings) -> OracleSlip:
    st = ctrl.state
    oracle = OracleSlip(
        np.concatenate([st[S_WA : S_WA + N_WEIGHTS], st[T_XA : T_XA + N_EXTRA]]),
        np.concatenate([st[S_WV : S_WV + N_WEIGHTS], st[T_XV : T_XV + N_EXTRA]]),
        np.concatenate([st[S_WC : S_WC + N_WEIGHTS], st[T_XC : T_XC + N_EXTRA]]),
        ctrl.model_parameters,
        settings,
        T,
    )
    oracle.sopt[:] = [st[T_LEFT + W_SOPT], st[T_RIGHT + W_SOPT]]
    return oracle


@pytest.mark.parametrize("case", list(CASES))
def test_step_matches_the_oracle_at_every_step(case: str) -> None:
    settings = DHPSettings.from_preset("deploy-slip", "tyre", **CASES[case])
    assert settings.wheels == "slip"
    ctrl = DHPController(settings, VehicleParams(), T, seed=3)
    oracle = _oracle(ctrl, settings)
    beyond = 0
    for k, (v, w, vd, wd, wl, wr) in enumerate(_measurements(400)):
        tau = ctrl.step(v, w, vd, wd, wl=wl, wr=wr)
        u = oracle.step(v, w, vd, wd, wl, wr)
        beyond += int(np.any(oracle.excess(oracle.slip(wl, v - 0.265 * w), 0.05) != 0.0))
        st = ctrl.state
        for name, a, b in (
            ("torques", np.array(tau), u),
            ("action", np.concatenate([ctrl.action_weights, st[T_XA : T_XA + N_EXTRA]]), oracle.wa),
            (
                "verification",
                np.concatenate([ctrl.verification_weights, st[T_XV : T_XV + N_EXTRA]]),
                oracle.wv,
            ),
            ("critic", np.concatenate([ctrl.critic_weights, st[T_XC : T_XC + N_EXTRA]]), oracle.wc),
        ):
            assert_allclose(a, b, rtol=1e-8, atol=1e-10, err_msg=f"{name} at step {k}")
    assert beyond > 50  # the slip terms were exercised
    assert ctrl.steps == 400


def test_the_oracle_has_teeth() -> None:
    """An oracle without the wheel model (a plausible slip) drifts from the kernel with it."""
    settings = DHPSettings.from_preset("deploy-slip", "tyre", slip_weight=25.0)
    ctrl = DHPController(settings, VehicleParams(), T, seed=3)
    oracle = _oracle(ctrl, dataclasses.replace(settings, wheel_model=False))
    for v, w, vd, wd, wl, wr in _measurements(200):
        ctrl.step(v, w, vd, wd, wl=wl, wr=wr)
        oracle.step(v, w, vd, wd, wl, wr)
    assert np.abs(ctrl.verification_weights - oracle.wv[:N_WEIGHTS]).max() > 1e-6


def test_the_deploy_preset_stays_blind_and_the_slip_aware_one_needs_the_tyre_plant() -> None:
    slip = DHPSettings.from_preset("deploy-slip", "tyre")
    assert (slip.wheels, slip.wheel_model, slip.slip_weight) == ("slip", True, 0.0)
    assert DHPSettings.from_preset("deploy", "tyre", wheels="slip") == slip
    for blind in (
        DHPSettings.from_preset("deploy", "tyre"),
        DHPSettings.from_preset("deploy", "paper"),
        DHPSettings.from_preset("deploy", "traction"),
        DHPSettings.from_preset("deploy", "tyre", base="pi"),
    ):
        assert blind.wheels == "blind"
        for name, value in DEPLOY_SETTINGS.items():
            assert getattr(blind, name) == value or name == "base"
        assert "wheels" not in blind.to_dict()  # records written before it read the same
    for variant in ("paper", "traction"):
        with pytest.raises(AntislipInputError, match="needs plant.variant = 'tyre'"):
            DHPSettings.from_preset("deploy-slip", variant)
    with pytest.raises(AntislipInputError, match="takes no baseline"):
        DHPSettings.from_preset("deploy-slip", "tyre", base="pi")
    assert DHPSettings.from_dict(slip.to_dict()) == slip


def test_packing_state_and_dispatch() -> None:
    settings = DHPSettings.from_preset("deploy-slip", "tyre")
    spec = dhp_controller(settings, seed=1)
    assert spec.code == DHP_DEPLOY_CODE
    assert spec.state0.shape == (N_SLIP_STATE,)
    check_packed(spec.params, spec.state0, DHP_DEPLOY_CODE)
    ctrl = DHPController(settings, seed=1)
    assert ctrl.measures_wheels
    with pytest.raises(AntislipInputError, match="wheel encoders"):
        ctrl.step(0.1, 0.0, 0.5, 0.0)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"wheels": "slip", "base": "pi"}, "no baseline"),
        ({"wheels": "slip", "model": "rls"}, "no RLS"),
        ({"slip_weight": 3.0}, 'needs wheels = "slip"'),
    ],
)
def test_settings_the_slip_kernel_does_not_have_are_refused(changes: dict, message: str) -> None:
    with pytest.raises(AntislipInputError, match=message):
        DHPSettings(**{**DEPLOY_SETTINGS, "preset": "deploy", **changes})


def test_the_grip_curriculum_covers_low_grip_and_twice_the_noise() -> None:
    from antislip.experiments.curriculum import GRIP_STAGES, pretrain_grip
    from antislip.loops.faults import Faults
    from antislip.model.plant import PlantConfig

    assert abs(sum(share for _, _, share in GRIP_STAGES) - 1.0) < 1e-12
    assert {"snow", "ice"} <= {surface for surface, _, _ in GRIP_STAGES}
    assert max(noise for _, noise, _ in GRIP_STAGES) == 2.0
    settings = DHPSettings.from_preset("deploy-slip", "tyre")
    ctrl = DHPController(settings, seed=0)
    noisy = Faults(noise_v=0.01, noise_omega=0.01, noise_wheel=0.2, noise_seed=7)
    run = pretrain_grip(ctrl, PlantConfig(variant="tyre"), 600, 0, noisy)
    assert run.status == "ok" and ctrl.steps == 600  # every stage learned
    quiet = DHPController(settings, seed=0)
    pretrain_grip(quiet, PlantConfig(variant="tyre"), 600, 0, Faults())
    assert not np.array_equal(quiet.state, ctrl.state)  # the noise reached the learning


def test_a_slip_aware_weights_file_round_trips(tmp_path) -> None:  # type: ignore[no-untyped-def]
    ctrl = DHPController(DHPSettings.from_preset("deploy-slip", "tyre"), seed=2)
    for v, w, vd, wd, wl, wr in _measurements(50):
        ctrl.step(v, w, vd, wd, wl=wl, wr=wr)
    back = DHPController.load(ctrl.save(tmp_path / "slip.npz"))
    assert back.settings == ctrl.settings and np.array_equal(back.state, ctrl.state)
    assert back.state.shape == (N_SLIP_STATE,)


def test_a_scenario_table_picks_the_slip_aware_critic_with_wheels_slip() -> None:
    from antislip.config.checks import Table
    from antislip.config.dhp_keys import DHP_CONVS, dhp_settings

    def read(data: dict[str, object], variant: str = "tyre") -> DHPSettings:
        return dhp_settings(Table(data, "controller.dhp", DHP_CONVS), variant)

    assert read({"preset": "deploy", "wheels": "slip"}) == DHPSettings.from_preset(
        "deploy-slip", "tyre"
    )
    assert read({"preset": "deploy", "wheels": "slip", "slip_weight": 25.0}) == (
        DHPSettings.from_preset("deploy-slip", "tyre", slip_weight=25.0)
    )
    assert read({"preset": "deploy"}) == DHPSettings.from_preset("deploy", "tyre")
    assert read({"preset": "deploy", "base": "pi"}) == DHPSettings.from_preset(
        "deploy", "tyre", base="pi"
    )
    with pytest.raises(AntislipInputError, match="needs plant.variant = 'tyre'"):
        read({"preset": "deploy", "wheels": "slip"}, "paper")
    with pytest.raises(AntislipInputError, match="takes no baseline"):
        read({"preset": "deploy", "wheels": "slip", "base": "traction"})
