"""The design procedure of the baseline velocity controllers, on road 1 (no slip) only.

Specification, the same for both controllers and both channels (docs/baselines.md):

* design steps from rest on road 1: ``v_d`` 0 -> 1 m/s with ``omega_d = 0`` (the cruising
  speed of the path), and ``omega_d`` 0 -> 1 rad/s with ``v_d = 0`` (five times the
  path's curvature rate, beyond what the posture controller commands in a normal turn);
* at ``LOAD_TIME`` = 1.5 s a constant load steps on, equivalent to 10 % of the torque
  limit on each wheel (3 N m: a braking force ``4 * 3 / r`` = 96 N on the v step, a yaw
  moment ``4 b * 3 / r`` = 25.4 N m on the omega step), standing for ground friction or a
  slope the no-slip model does not have; it must be rejected back into the 2 % band
  within 1 s (this is what asks for integral action: on an integrator plant a pure P
  controller is perfect for set-point steps but leaves a load offset);
* overshoot at most 5 %; no torque saturation: peak ``|tau_l|, |tau_r|`` below the 30 N m
  limit during the whole test (so the linear design is what runs);
* among the gains meeting that, the shortest sum of the 2 % settling time of the set-point
  step and the 2 % recovery time after the load, ties broken by the integral of the
  absolute error (IAE).

Search: both controllers are parametrised by the same equivalent linear 2-DOF PI gains
(K_p, K_i, beta) of the channel torque (beta: set-point weight of the proportional part,
the standard remedy for set-point overshoot on an integrating process), on the same grid,
and simulated on the full nonlinear slip model (``paper`` variant; at rho = 1 the
``traction`` variant is identical). The v channel is designed first (its step leaves
omega at zero exactly); the omega channel is designed with the v channel's gains in place,
so the coupling through the Coriolis term m_c d omega^2 is present during the omega step.

For the fuzzy PI the pair maps to scaling gains with the error scale fixed by the design
step (``g_e = 1 / step``: a design-size error fills the universe), then
``g_u = K_i T / (c g_e)`` and ``g_d = K_p / (c g_u)``, with c the slope of the normalised
table at the origin. The designed values below are this procedure's output
(``python docs/make_baselines.py`` reruns it and reports whether they agree).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from antislip.control.baselines import (
    FuzzyVelocityParams,
    PIParams,
    fuzzy_initial_state,
    fuzzy_rule_base,
    pi_initial_state,
)
from antislip.errors import AntislipInputError
from antislip.experiments.tracking import (
    VC_FUZZY,
    VC_PI,
    VelocityControllerSpec,
    velocity_response,
)
from antislip.model.plant import PlantConfig
from antislip.result import RunResult

STEP_V = 1.0  # [m/s]
STEP_OMEGA = 1.0  # [rad/s]
STEP_DURATION = 3.0  # [s]
LOAD_TIME = 1.5  # [s]
LOAD_TORQUE = 3.0  # [N m per wheel]
MAX_RECOVERY = 1.0  # [s]
MAX_OVERSHOOT = 0.05
SETTLE_BAND = 0.02
KP_GRID = np.geomspace(1.0, 300.0, 21)
KI_GRID = np.geomspace(1.0, 3000.0, 29)
BETA_GRID = (0.0, 0.5, 1.0)


@dataclass(frozen=True)
class StepMetrics:
    """Figures of merit of one design step (units of the stepped channel)."""

    overshoot: float
    settling_time: float
    recovery_time: float
    iae: float
    peak_torque: float
    cross_coupling: float
    final_error: float

    def meets_spec(self, tau_max: float = 30.0) -> bool:
        """Overshoot <= 5 %, no saturation, settled before the load, load rejected in time."""
        return (
            self.overshoot <= MAX_OVERSHOOT
            and self.peak_torque < 0.999 * tau_max
            and self.settling_time < LOAD_TIME - 0.2
            and self.recovery_time <= MAX_RECOVERY
        )


def step_commands(channel: str, size: float | None = None, T: float = 0.01) -> np.ndarray:
    """(N, 2) commands of a design step on ``channel`` ("v" or "omega") from t = 0."""
    n = int(round(STEP_DURATION / T))
    cmd = np.zeros((n, 2))
    if channel == "v":
        cmd[:, 0] = STEP_V if size is None else size
    elif channel == "omega":
        cmd[:, 1] = STEP_OMEGA if size is None else size
    else:
        raise AntislipInputError(f"unknown channel {channel!r}; allowed: v, omega")
    return cmd


def load_disturbance(channel: str, params: PlantConfig | None = None) -> np.ndarray:
    """(N, 2) load (h_v [N], h_omega [N m]) of the design test: 3 N m per wheel from 1.5 s."""
    pc = params or PlantConfig()
    r = pc.params.r
    b = pc.params.b
    n = int(round(STEP_DURATION / pc.T))
    out = np.zeros((n, 2))
    on = np.arange(n) * pc.T >= LOAD_TIME - 1e-9
    if channel == "v":
        out[on, 0] = 4.0 * LOAD_TORQUE / r
    elif channel == "omega":
        out[on, 1] = 4.0 * b * LOAD_TORQUE / r
    else:
        raise AntislipInputError(f"unknown channel {channel!r}; allowed: v, omega")
    return out


def step_metrics(run: RunResult, channel: str) -> StepMetrics:
    """Metrics of a design test run by ``velocity_response``."""
    col, other, size = ("v", "omega", STEP_V) if channel == "v" else ("omega", "v", STEP_OMEGA)
    y = run.series[col]
    t = run.time
    dt = t[1] - t[0]
    err = size - y
    pre = t < LOAD_TIME - 1e-9
    bad = np.abs(err) > SETTLE_BAND * size
    outside = np.flatnonzero(bad & pre)
    ts = float(t[outside[-1]] + dt) if outside.size else 0.0
    after = np.flatnonzero(bad & ~pre)
    tr = float(t[after[-1]] + dt - LOAD_TIME) if after.size else 0.0
    return StepMetrics(
        overshoot=float(max(0.0, (y[pre].max() - size) / size)),
        settling_time=ts,
        recovery_time=tr,
        iae=float(np.sum(np.abs(err)) * dt),
        peak_torque=float(max(np.max(np.abs(run.tau_l)), np.max(np.abs(run.tau_r)))),
        cross_coupling=float(np.max(np.abs(run.series[other]))),
        final_error=float(abs(err[-1])),
    )


def fuzzy_slope() -> float:
    """Slope c of the normalised fuzzy PI table at the origin (along either input)."""
    rb = fuzzy_rule_base()
    h = 1e-3
    return rb(h, 0.0) / h


Gains = tuple[float, float, float]  # (K_p, K_i, beta)


def _pi_params(v: Gains, w: Gains) -> PIParams:
    return PIParams(
        kp_v=v[0], ki_v=v[1], beta_v=v[2], kp_omega=w[0], ki_omega=w[1], beta_omega=w[2]
    )


def _pi_spec(v: Gains, w: Gains) -> VelocityControllerSpec:
    prm = _pi_params(v, w)
    return VelocityControllerSpec("pi", VC_PI, prm.packed(), pi_initial_state())


def fuzzy_gains(kp: float, ki: float, step: float, T: float = 0.01) -> tuple[float, float, float]:
    """(g_e, g_d, g_u) of a fuzzy PI channel with equivalent gains (kp, ki)."""
    c = fuzzy_slope()
    ge = 1.0 / step
    gu = ki * T / (c * ge)
    gd = kp / (c * gu)
    return ge, gd, gu


def _fuzzy_params(v: Gains, w: Gains) -> FuzzyVelocityParams:
    gev, gdv, guv = fuzzy_gains(v[0], v[1], STEP_V)
    gew, gdw, guw = fuzzy_gains(w[0], w[1], STEP_OMEGA)
    return FuzzyVelocityParams(
        ge_v=gev, gd_v=gdv, gu_v=guv, ge_omega=gew, gd_omega=gdw, gu_omega=guw,
        beta_v=v[2], beta_omega=w[2],
    )  # fmt: skip


def _fuzzy_spec(v: Gains, w: Gains) -> VelocityControllerSpec:
    prm = _fuzzy_params(v, w)
    return VelocityControllerSpec("fuzzy", VC_FUZZY, prm.packed(), fuzzy_initial_state())


@dataclass(frozen=True)
class ChannelDesign:
    """Chosen equivalent gains of one channel and their step metrics."""

    kp: float
    ki: float
    beta: float
    metrics: StepMetrics
    n_feasible: int


def _search(make: object, channel: str, plant: PlantConfig) -> ChannelDesign:
    best: tuple[tuple[float, float], Gains, StepMetrics] | None = None
    n_ok = 0
    cmd = step_commands(channel, T=plant.T)
    load = load_disturbance(channel, plant)
    for kp in KP_GRID:
        for ki in KI_GRID:
            for beta in BETA_GRID:
                g = (float(kp), float(ki), float(beta))
                spec = make(g)  # type: ignore[operator]
                m = step_metrics(velocity_response(spec, cmd, plant, load), channel)
                if not m.meets_spec():
                    continue
                n_ok += 1
                key = (m.settling_time + m.recovery_time, m.iae)
                if best is None or key < best[0]:
                    best = (key, g, m)
    if best is None:
        raise RuntimeError(f"no gains on the grid meet the specification on channel {channel}")
    return ChannelDesign(best[1][0], best[1][1], best[1][2], best[2], n_ok)


def design_pi(plant: PlantConfig | None = None) -> tuple[PIParams, ChannelDesign, ChannelDesign]:
    """Run the procedure for the PI controller on road 1: (params, v design, omega design)."""
    pc = plant or PlantConfig()
    dv = _search(lambda g: _pi_spec(g, (1.0, 1.0, 1.0)), "v", pc)
    gv = (dv.kp, dv.ki, dv.beta)
    dw = _search(lambda g: _pi_spec(gv, g), "omega", pc)
    return _pi_params(gv, (dw.kp, dw.ki, dw.beta)), dv, dw


def design_fuzzy(
    plant: PlantConfig | None = None,
) -> tuple[FuzzyVelocityParams, ChannelDesign, ChannelDesign]:
    """Run the procedure for the fuzzy PI on road 1: (params, v design, omega design)."""
    pc = plant or PlantConfig()
    dv = _search(lambda g: _fuzzy_spec(g, (1.0, 1.0, 1.0)), "v", pc)
    gv = (dv.kp, dv.ki, dv.beta)
    dw = _search(lambda g: _fuzzy_spec(gv, g), "omega", pc)
    return _fuzzy_params(gv, (dw.kp, dw.ki, dw.beta)), dv, dw
