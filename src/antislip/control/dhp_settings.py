"""The adaptive critic's settings (Section 3), its two presets and their packing for the kernels.

``paper`` is the controller of Section 3 as printed ([`antislip.control.dhp`][]); ``deploy`` is
the residual adaptive critic of [`antislip.control.dhp_deploy`][], beyond the paper
(``docs/adaptive-critic.md``). [`DHPSettings`][] holds both; [`DHPSettings.packed`][] gives
the config vector of the preset's kernel.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from antislip import _validate
from antislip.control.baselines import PIParams
from antislip.control.dhp import (
    C_ALPHA,
    C_COV_MAX,
    C_ETA,
    C_FORGET,
    C_GAMMA,
    C_MODEL,
    C_PERIOD,
    C_SIGMA_V,
    C_SIGMA_W,
    C_TAU_MAX,
    MODEL_FIXED,
    MODEL_RLS,
    N_CONFIG,
    N_STATE,
)
from antislip.control.dhp_deploy import (
    BASE_NONE,
    BASE_PI,
    BASE_TRACTION,
    INPUTS_ERROR,
    INPUTS_RAW,
    N_DEPLOY_CONFIG,
    N_DEPLOY_STATE,
    P_BASE,
    P_BASE_PARAMS,
    P_GAIN_HI,
    P_GAIN_LO,
    P_INPUTS,
    P_KC_V,
    P_KC_W,
    P_KE_V,
    P_KE_W,
    P_NORMALIZED,
    P_RHO_U,
    P_THETA0,
    P_W_BOUND,
)
from antislip.control.dhp_slip import (
    N_SLIP_CONFIG,
    N_SLIP_STATE,
    Q_B,
    Q_BETA_MIN,
    Q_FLOOR,
    Q_FREE,
    Q_J,
    Q_KS,
    Q_LOAD,
    Q_ON,
    Q_R,
    Q_REG,
    Q_SLIP_MIN,
    Q_STALL,
    Q_T,
    Q_TAU_F,
    Q_TAU_MIN,
    Q_V_GUARD,
    Q_WHEEL_MODEL,
    Q_WS,
)
from antislip.control.slip_regulator import SlipRegulatorParams, slip_regulator_packed
from antislip.control.traction import SlipLimiterParams, traction_packed
from antislip.control.vehicle_model import N_THETA, nominal_theta
from antislip.errors import AntislipInputError
from antislip.model.params import VehicleParams

MODELS = {"fixed": MODEL_FIXED, "rls": MODEL_RLS}


#: Largest weight bound of the divergence guard (weights of a sound run stay far below).
STATE_BOUND_WEIGHTS = 1e6
#: Allowed range of each numeric setting: (low, high, low end open, unit). The paper fixes
#: none of these bounds; they are the widest ranges that keep the learning a computation of
#: finite numbers: discount and forgetting in (0, 1] and [0.5, 1] (below 0.5 the RLS model
#: forgets half of what it knows every step), utility weights and learning rates up to 1e6
#: (far past where learning diverges: such a run ends "diverged at step k"), a torque limit
#: up to 1 MN m (eq. 25; 30 N m in the paper; far past any robot's motor, so a run can still
#: be driven to divergence on purpose), initial weights up to 10 (the hidden units saturate
#: well below), RLS covariances up to 1e6 and 1e12.
SETTING_RANGES: dict[str, tuple[float, float, bool, str]] = {
    "sigma_v": (0.0, 1e6, True, "s^2/m^2"),
    "sigma_omega": (0.0, 1e6, True, "s^2/rad^2"),
    "gamma": (0.0, 1.0, True, ""),
    "alpha": (0.0, 1e6, True, ""),
    "eta": (0.0, 1e6, True, ""),
    "torque_limit": (0.0, 1e6, True, "N m"),
    "forgetting": (0.5, 1.0, False, ""),
    "cov_init": (0.0, 1e6, True, ""),
    "cov_max": (0.0, 1e12, True, ""),
    "init_scale": (0.0, 10.0, False, ""),
    "error_scale_v": (0.0, 1e3, True, "s/m"),
    "error_scale_omega": (0.0, 1e3, True, "s/rad"),
    "command_scale_v": (0.0, 1e3, True, "s/m"),
    "command_scale_omega": (0.0, 1e3, True, "s/rad"),
    "torque_penalty": (0.0, 1e6, False, ""),
    "weight_bound": (0.0, STATE_BOUND_WEIGHTS, False, ""),
    "gain_floor": (0.0, 1.0, False, ""),
    "gain_ceiling": (1.0, 1e3, False, ""),
    "slip_input_scale": (0.0, 1e3, False, ""),
    "slip_weight": (0.0, 1e6, False, ""),
    "slip_floor": (0.0, 1.0, False, ""),
}
#: The settings that name a choice, and their allowed values.
CHOICES: dict[str, tuple[str, ...]] = {
    "model": tuple(MODELS),
    "preset": ("paper", "deploy"),
    "inputs": ("raw", "error"),
    "base": ("none", "pi", "traction"),
    "base_design": ("paper", "tyre"),
    "wheels": ("blind", "slip"),
}
PRESETS = CHOICES["preset"]
#: The name `DHPSettings.from_preset` takes for the deploy preset with the slip-aware critic.
SLIP_PRESET = "deploy-slip"
#: The slip-aware kernel's settings (antislip.control.dhp_slip); at their defaults the deploy
#: preset is the encoder-blind one, and they are left out of ``to_dict`` there, so that every
#: record written before they existed reads the same.
SLIP_FIELDS = ("wheels", "wheel_model", "slip_input_scale", "slip_weight", "slip_floor")
#: The deploy kernel's switches (at their defaults, it computes the paper's step).
DEPLOY_FIELDS = (
    "inputs", "error_scale_v", "error_scale_omega", "command_scale_v", "command_scale_omega",
    "base", "base_design", "torque_penalty", "normalized", "weight_bound", "gain_floor",
    "gain_ceiling",
)  # fmt: skip
#: Each numeric setting's entry in a packed config: the paper kernel's (``C_*``), and those
#: the deploy kernel reads beyond them (``P_*``). Packing and :func:`~antislip.control.
#: dhp_controller.check_packed`'s reading back both go by these maps.
PAPER_ENTRIES: dict[str, int] = {
    "sigma_v": C_SIGMA_V, "sigma_omega": C_SIGMA_W, "gamma": C_GAMMA, "alpha": C_ALPHA,
    "eta": C_ETA, "torque_limit": C_TAU_MAX, "forgetting": C_FORGET, "cov_max": C_COV_MAX,
}  # fmt: skip
DEPLOY_ENTRIES: dict[str, int] = {
    "error_scale_v": P_KE_V, "error_scale_omega": P_KE_W, "command_scale_v": P_KC_V,
    "command_scale_omega": P_KC_W, "torque_penalty": P_RHO_U, "weight_bound": P_W_BOUND,
    "gain_floor": P_GAIN_LO, "gain_ceiling": P_GAIN_HI,
}  # fmt: skip
#: Steps of the deploy critic's pretraining on the excitation curriculum (300 s at T = 0.01 s;
#: antislip.experiments.curriculum).
DEPLOY_PRETRAIN_STEPS = 30_000
#: The settings that give a controller's weights their meaning (what the networks read and
#: how big their outputs are): a weights file must agree with the scenario on these.
STRUCTURAL = (
    "preset", "inputs", "error_scale_v", "error_scale_omega", "command_scale_v",
    "command_scale_omega", "base", "base_design", "torque_limit", "wheels", "slip_input_scale",
)  # fmt: skip
#: The ``deploy`` preset (:meth:`DHPSettings.from_preset`), chosen by the procedure of
#: docs/studies/adaptive_critic.py on the suite's design plant; docs/adaptive-critic.md.
DEPLOY_SETTINGS: dict[str, Any] = {
    "inputs": "error",
    "error_scale_v": 2.0,
    "error_scale_omega": 1.0,
    "command_scale_v": 0.5,
    "command_scale_omega": 0.5,
    "base": "none",
    "alpha": 0.1,
    "eta": 0.01,
    "torque_penalty": 0.0,
    "normalized": True,
    "weight_bound": 50.0,
}
#: The slip utility's weight set a priori (docs/adaptive-critic.md): a slip 0.1 past its
#: threshold costs in U what a velocity error of 1 m/s costs (sigma_v / 0.1^2 = 25).
SLIP_WEIGHT_A_PRIORI = 25.0
#: What the slip-aware ``deploy`` preset adds on the ``tyre`` plant (docs/adaptive-critic.md,
#: "The slip-aware critic"). Set a priori: a slip 0.2 past its threshold reads as 1 at the
#: networks; the threshold never falls below 0.05, twice the slip the encoder noise
#: (0.2 rad/s at r = 0.125 m) makes at the slip estimate's 0.5 m/s guard. Chosen by the
#: design procedure of docs/studies/slip_critic.py (no suite scenario): the wheel model on,
#: and the slip utility off (``slip_weight = 0``), since at SLIP_WEIGHT_A_PRIORI it scored
#: worse there (its velocity errors; it spins less).
SLIP_SETTINGS: dict[str, Any] = {
    "wheels": "slip",
    "wheel_model": True,
    "slip_input_scale": 5.0,
    "slip_weight": 0.0,
    "slip_floor": 0.05,
}
#: Largest copy period (learning steps between critic refreshes, step 8 of Section 3.2).
MAX_PERIOD = 10**9


@dataclass(frozen=True)
class DHPSettings:
    """Settings of the adaptive critic controller (Section 3; defaults of Simulation 1).

    Parameters
    ----------
    sigma_v, sigma_omega : float
        Utility weights of eq. (22) [s^2/m^2, s^2/rad^2]; 0.25 each in Simulation 1.
    gamma : float
        Discount factor of eq. (23), in (0, 1]; 1 in Simulation 1.
    alpha : float
        Action-network learning rate of eq. (34). Not given in the paper: chosen by the study
        in ``docs/learning-rates.md``.
    eta : float
        Verification-network learning rate of eq. (37); chosen by the same study.
    copy_period : int
        The critic copies the verification weights every ``copy_period`` learning steps
        (5 in the paper, step 8).
    torque_limit : float
        Output gain of the action network, eq. (25) (30 N m): the largest torque it can give.
    model : {"fixed", "rls"}
        Vehicle model: the fixed nominal no-slip model, or the same model with on-line
        recursive-least-squares parameter update (reading-decisions.md).
    forgetting : float
        RLS forgetting factor, in (0, 1].
    cov_init, cov_max : float
        Initial RLS covariance (times identity) and the cap on its trace.
    init_scale : float
        Initial weights are uniform in [-init_scale, init_scale] (0.1 in Simulation 1).
    preset : {"paper", "deploy"}
        ``paper``: the controller of Section 3 as printed (the reproduction's). ``deploy``:
        the residual adaptive critic of [`antislip.control.dhp_deploy`][], beyond the paper
        (``docs/adaptive-critic.md``); [`from_preset`][] gives its documented settings.
        The fields below are the deploy kernel's switches and must keep their defaults
        under ``paper``.
    inputs : {"raw", "error"}
        What the networks read: the raw (v, omega, v_d, omega_d) of eq. (24), or error
        coordinates ``(k_e (v_d - v), k_e' (omega_d - omega), k_c v_d, k_c' omega_d)``.
    error_scale_v, error_scale_omega : float
        k_e [s/m] and k_e' [s/rad] of the error coordinates.
    command_scale_v, command_scale_omega : float
        k_c [s/m] and k_c' [s/rad] of the command inputs.
    base : {"none", "pi", "traction"}
        The fixed controller the action network's output is added to: none (the network
        gives the whole torque, as in the paper), the designed PI, or traction control (the
        designed PI with its slip limiter; it reads the wheel encoders).
    base_design : {"paper", "tyre"}
        Which stored design the baseline takes: the one made on the paper's plant
        (``DESIGNED_PI``) or on the ``tyre`` plant (``DESIGNED_TYRE_PI`` and
        ``DESIGNED_SLIP_LIMITER``), [`antislip.control.gains`][].
    torque_penalty : float
        rho_u [1/(N m)^2 s^2-weighted like eq. (22)]: the utility gains ``rho_u (u_l^2 +
        u_r^2)`` on the network's torques u.
    normalized : bool
        Divide every weight step by ``1 + |gradient|^2``.
    weight_bound : float
        Divergence guard: when a network weight passes it the learning stops and the
        network's output is switched off (0: no guard).
    gain_floor, gain_ceiling : float
        With ``model = "rls"``: each identified input gain is held between these fractions
        of its nominal value, sign kept (a projection; ``gain_floor = 0``: not held).
    """

    sigma_v: float = 0.25
    sigma_omega: float = 0.25
    gamma: float = 1.0
    alpha: float = 0.1
    eta: float = 0.003
    copy_period: int = 5
    torque_limit: float = 30.0
    model: str = "fixed"
    forgetting: float = 0.999
    cov_init: float = 1e-3
    cov_max: float = 1.0
    init_scale: float = 0.1
    preset: str = "paper"
    inputs: str = "raw"
    error_scale_v: float = 1.0
    error_scale_omega: float = 1.0
    command_scale_v: float = 1.0
    command_scale_omega: float = 1.0
    base: str = "none"
    base_design: str = "paper"
    torque_penalty: float = 0.0
    normalized: bool = False
    weight_bound: float = 0.0
    gain_floor: float = 0.0
    gain_ceiling: float = 1.0
    wheels: str = "blind"
    wheel_model: bool = False
    slip_input_scale: float = 0.0
    slip_weight: float = 0.0
    slip_floor: float = 0.05

    def __post_init__(self) -> None:
        for name, (lo, hi, lo_open, unit) in SETTING_RANGES.items():
            value = _validate.in_range(
                name, getattr(self, name), lo, hi, lo_open=lo_open, unit=unit
            )
            object.__setattr__(self, name, value)
        object.__setattr__(
            self, "copy_period", _validate.integer("copy_period", self.copy_period, 1, MAX_PERIOD)
        )
        for name, allowed in CHOICES.items():
            value = getattr(self, name)
            if not isinstance(value, str) or value not in allowed:
                raise AntislipInputError(
                    f"{name} = {value!r} is not allowed; allowed: {', '.join(allowed)}"
                )
        for name in ("normalized", "wheel_model"):
            if not isinstance(getattr(self, name), bool):
                raise AntislipInputError(f"{name} = {getattr(self, name)!r} must be true or false")
        self._check_slip()
        if self.preset == "paper":
            moved = [
                f.name
                for f in fields(self)
                if f.name in (*DEPLOY_FIELDS, *SLIP_FIELDS) and getattr(self, f.name) != f.default
            ]
            if moved:
                raise AntislipInputError(
                    f"{', '.join(moved)}: a setting of the deploy critic; the paper preset "
                    'keeps it at its default (set preset = "deploy")'
                )

    def _check_slip(self) -> None:
        """The slip-aware kernel's settings: only with ``wheels = "slip"``, and that kernel
        has no baseline, no on-line RLS model and no torque penalty."""
        if self.wheels == "blind":
            moved = [n for n in SLIP_FIELDS[1:] if getattr(self, n) != _DEFAULTS[n]]
            if moved:
                raise AntislipInputError(
                    f"{', '.join(moved)}: a setting of the slip-aware critic; it needs "
                    'wheels = "slip"'
                )
            return
        clash = {"base": "none", "model": "fixed", "torque_penalty": 0.0}
        bad = [n for n, want in clash.items() if getattr(self, n) != want]
        if bad:
            raise AntislipInputError(
                f'{", ".join(bad)}: the slip-aware critic (wheels = "slip") has no baseline, '
                'no RLS model and no torque penalty; keep base = "none", model = "fixed", '
                "torque_penalty = 0"
            )

    @classmethod
    def from_preset(cls, name: str, variant: str = "tyre", **changes: Any) -> DHPSettings:
        """The settings of preset ``name`` for a plant of slip ``variant``, with ``changes``.

        ``"paper"`` is ``DHPSettings(**changes)``. ``"deploy"`` is the configuration chosen
        by the procedure of ``docs/adaptive-critic.md`` (`DEPLOY_SETTINGS`): the encoder-blind
        critic, which that procedure also prefers to every slip-aware candidate.
        ``"deploy-slip"`` (or ``"deploy"`` with ``wheels = "slip"`` among ``changes``) adds
        the slip-aware critic's `SLIP_SETTINGS`; it needs the ``tyre`` plant (the one whose
        wheels spin), the fixed model and no baseline. ``variant`` picks the stored designs a
        baseline takes if ``changes`` ask for one (``base``): the tyre plant's under ``tyre``,
        the paper plant's under ``paper`` and ``traction``.
        """
        if name not in (*PRESETS, SLIP_PRESET):
            raise AntislipInputError(
                f"preset = {name!r} is not allowed; allowed: {', '.join(PRESETS)}, {SLIP_PRESET}"
            )
        if name == "paper":
            return cls(**{**changes, "preset": "paper"})
        if variant not in ("paper", "traction", "tyre"):
            raise AntislipInputError(f"variant = {variant!r} is not a slip variant")
        design = {"base_design": "tyre" if variant == "tyre" else "paper"}
        aware = name == SLIP_PRESET or changes.get("wheels", "blind") == "slip"
        if aware and variant != "tyre":
            raise AntislipInputError(
                f"the slip-aware critic (wheels = 'slip') needs plant.variant = 'tyre', "
                f"not {variant!r}: only there do the wheels spin"
            )
        plain = changes.get("base", "none") == "none" and changes.get("model", "fixed") == "fixed"
        if aware and not plain:
            raise AntislipInputError(
                "the slip-aware critic (wheels = 'slip') takes no baseline (base = 'none') "
                "and the fixed model (model = 'fixed')"
            )
        slip = SLIP_SETTINGS if aware else {}
        return cls(**{**DEPLOY_SETTINGS, **slip, **design, **changes, "preset": "deploy"})

    def packed(self, vehicle: VehicleParams | None = None, T: float = 0.01) -> np.ndarray:
        """The config vector the kernel of the preset takes.

        ``paper``: [`antislip.control.dhp.dhp_step`][]'s ``N_CONFIG`` entries. ``deploy``:
        [`antislip.control.dhp_deploy.deploy_step`][]'s, with the nominal model of
        ``vehicle`` (Table 1 by default) at sampling interval ``T`` [s] and the baseline's
        packed parameters last (traction control reads r and b of ``vehicle``).
        """
        if self.wheels == "slip":
            return slip_packed(self, deploy_packed(self, self._paper_packed(), vehicle, T),
                               vehicle, T)  # fmt: skip
        if self.preset == "deploy":
            return deploy_packed(self, self._paper_packed(), vehicle, T)
        return self._paper_packed()

    def _paper_packed(self) -> np.ndarray:
        cfg = np.zeros(N_CONFIG)
        for name, i in PAPER_ENTRIES.items():
            cfg[i] = getattr(self, name)
        cfg[C_PERIOD] = self.copy_period
        cfg[C_MODEL] = MODELS[self.model]
        return cfg

    def to_dict(self) -> dict[str, Any]:
        """All fields as a plain dict; the slip-aware critic's only when it is on."""
        d = asdict(self)
        if self.wheels == "blind":
            for name in SLIP_FIELDS:
                del d[name]
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DHPSettings:
        """Build from a dict, rejecting unknown keys by name."""
        _validate.only_known_keys("DHP setting", data, (f.name for f in fields(cls)))
        return cls(**data)


_DEFAULTS = {f.name: f.default for f in fields(DHPSettings)}


def state_size(settings: DHPSettings) -> int:
    """Entries of the state vector of the preset's kernel."""
    if settings.wheels == "slip":
        return N_SLIP_STATE
    return N_DEPLOY_STATE if settings.preset == "deploy" else N_STATE


def base_designs(settings: DHPSettings) -> tuple[PIParams, SlipLimiterParams]:
    """The stored PI and slip-limiter designs the deploy kernel's baseline takes."""
    from antislip.control.gains import DESIGNED_PI, DESIGNED_SLIP_LIMITER, DESIGNED_TYRE_PI

    pi = DESIGNED_TYRE_PI if settings.base_design == "tyre" else DESIGNED_PI
    return pi, DESIGNED_SLIP_LIMITER


def deploy_packed(
    settings: DHPSettings, paper: np.ndarray, vehicle: VehicleParams | None, T: float = 0.01
) -> np.ndarray:
    """The deploy kernel's config: the paper's entries ``paper``, the switches, the nominal
    model of ``vehicle`` at sampling interval ``T`` [s] (the gain bounds' reference), the
    baseline."""
    cfg = np.zeros(N_DEPLOY_CONFIG)
    cfg[:N_CONFIG] = paper
    for name, i in DEPLOY_ENTRIES.items():
        cfg[i] = getattr(settings, name)
    cfg[P_INPUTS] = INPUTS_ERROR if settings.inputs == "error" else INPUTS_RAW
    cfg[P_NORMALIZED] = 1.0 if settings.normalized else 0.0
    cfg[P_BASE] = {"none": BASE_NONE, "pi": BASE_PI, "traction": BASE_TRACTION}[settings.base]
    vp = vehicle or VehicleParams()
    cfg[P_THETA0 : P_THETA0 + 2 * N_THETA] = nominal_theta(vp, T).ravel()
    pi, limiter = base_designs(settings)
    base = traction_packed(dataclasses.replace(pi, T=T), limiter, vehicle)  # at the loop's T
    cfg[P_BASE_PARAMS : P_BASE_PARAMS + base.shape[0]] = base
    return cfg


#: The slip-aware kernel's fixed figures (docs/adaptive-critic.md): the slip estimate's
#: low-speed guard [m/s], the least transmission and the torque below which it is taken as
#: 1 [N m] (under it the force estimate's noise, a few N, is a large fraction).
SLIP_V_GUARD = 0.5
BETA_MIN = 0.1
TAU_MIN = 1.0


def slip_packed(
    settings: DHPSettings, deploy: np.ndarray, vehicle: VehicleParams | None, T: float = 0.01
) -> np.ndarray:
    """The slip-aware kernel's config: the deploy kernel's ``deploy``, then its own entries
    (the robot's wheel figures from ``vehicle``, Table 1 by default) and the slip
    regulator's reference curves and estimator settings (its designed ones)."""
    vp = vehicle or VehicleParams()
    reg = SlipRegulatorParams.for_vehicle(vp)
    cfg = np.zeros(N_SLIP_CONFIG)
    cfg[: deploy.shape[0]] = deploy
    cfg[Q_ON] = 1.0
    cfg[Q_KS] = settings.slip_input_scale
    cfg[Q_WS] = settings.slip_weight
    cfg[Q_FLOOR] = settings.slip_floor
    cfg[Q_WHEEL_MODEL] = 1.0 if settings.wheel_model else 0.0
    cfg[Q_J], cfg[Q_R], cfg[Q_B], cfg[Q_LOAD] = reg.inertia, reg.r, reg.b, reg.normal_load
    cfg[Q_V_GUARD], cfg[Q_TAU_F], cfg[Q_SLIP_MIN] = SLIP_V_GUARD, reg.tau_force, reg.slip_min
    cfg[Q_STALL], cfg[Q_FREE] = reg.stall_torque, reg.free_speed
    cfg[Q_BETA_MIN], cfg[Q_TAU_MIN], cfg[Q_T] = BETA_MIN, TAU_MIN, T
    pi, _ = base_designs(settings)
    packed = slip_regulator_packed(pi, reg)
    cfg[Q_REG : Q_REG + packed.shape[0]] = packed
    return cfg
