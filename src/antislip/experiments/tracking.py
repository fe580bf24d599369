"""Closed-loop trajectory tracking: path -> posture controller -> velocity controller -> plant.

One compiled kernel, :func:`run_tracking`, runs the cascade of Section 4 for N sampling
intervals and logs into a preallocated array (columns ``L_*``). Each instant is one
:func:`antislip.loops.step.closed_loop_step` (controller dispatch by code: 0 DHP, learning on
while it drives; 1 fuzzy; 2 PI; then the actuator faults and the plant).

Timing: at t_k = k T the posture controller reads the posture and the velocity controller
the (measured) velocities of state k; the torques are held over [t_k, t_k + T) (zero-order
hold) and the log row k holds state k, the commands, the torques the plant received and rho
at state k. A run whose state blows up stops there (status "diverged at step k") and keeps
the rows up to that step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from antislip import _validate
from antislip.control.baselines import (
    FuzzyVelocityParams,
    PIParams,
    fuzzy_initial_state,
    fuzzy_rule_base,
    pi_initial_state,
)
from antislip.control.dhp_controller import DHPController
from antislip.control.fuzzy import RuleBaseArrays
from antislip.control.path import PathParams, path_point, reference_at_time
from antislip.control.posture import PostureParams, posture_command, posture_rule_base
from antislip.errors import AntislipInputError
from antislip.loops.faults import NO_FAULTS, Faults
from antislip.loops.step import (
    CONTROLLER_CODES,
    STATUS_OK,
    VC_DHP,
    VC_FUZZY,
    VC_PI,
    closed_loop_step,
    diverged,
    plant_params_at,
    velocity_command,
)
from antislip.model.integrate import N_STATE, anti_slip_factors
from antislip.model.plant import PlantConfig
from antislip.model.roads import FieldArrays

LOG_COLUMNS = (
    "time", "x", "y", "theta", "v", "omega", "v_d", "omega_d",
    "tau_l", "tau_r", "rho_l", "rho_r", "x_ref", "y_ref", "e_x", "e_y",
)  # fmt: skip
(
    L_T, L_X, L_Y, L_THETA, L_V, L_OMEGA, L_VD, L_WD,
    L_TL, L_TR, L_RL, L_RR, L_XREF, L_YREF, L_EX, L_EY,
) = range(len(LOG_COLUMNS))  # fmt: skip
N_LOG = len(LOG_COLUMNS)


@njit(cache=True)
def _log_row(
    log: np.ndarray, k: int, t: float, s: np.ndarray, vd: float, wd: float,
    tl: float, tr: float, rl: float, rr: float, xr: float, yr: float, ex: float, ey: float,
) -> None:  # fmt: skip
    log[k, L_T] = t
    log[k, L_X] = s[0]
    log[k, L_Y] = s[1]
    log[k, L_THETA] = s[2]
    log[k, L_V] = s[3]
    log[k, L_OMEGA] = s[4]
    log[k, L_VD] = vd
    log[k, L_WD] = wd
    log[k, L_TL] = tl
    log[k, L_TR] = tr
    log[k, L_RL] = rl
    log[k, L_RR] = rr
    log[k, L_XREF] = xr
    log[k, L_YREF] = yr
    log[k, L_EX] = ex
    log[k, L_EY] = ey


@njit(cache=True)
def run_tracking(
    s: np.ndarray,
    code: int,
    cstate: np.ndarray,
    cparams: np.ndarray,
    vrb: RuleBaseArrays,
    pa: np.ndarray,
    pp: np.ndarray,
    prb: RuleBaseArrays,
    p: np.ndarray,
    p_lost: np.ndarray,
    faults: np.ndarray,
    noise: np.ndarray,
    variant: int,
    field: FieldArrays,
    disturbance: np.ndarray,
    T: float,
    substeps: int,
    log: np.ndarray,
) -> int:
    """Track the path for ``log.shape[0]`` sampling intervals; ``s`` and ``cstate`` in place.

    ``pa``: packed path; ``pp``, ``prb``: posture parameters and rule base; ``p``,
    ``variant``, ``field``: the plant (``p_lost`` after a grip loss); ``faults``, ``noise``:
    :mod:`antislip.loops.faults`; ``disturbance[k] = (h_v, h_omega)`` held over step k. Returns
    STATUS_OK or the step at which the run diverged.
    """
    diag = np.zeros(0)
    for k in range(log.shape[0]):
        t = k * T
        vd, wd, ex, ey = posture_command(s[0], s[1], s[2], t, pa, pp, prb)
        pk = plant_params_at(t, faults, p, p_lost)
        rl, rr, _, _ = anti_slip_factors(s[0], s[1], s[2], s[3], s[4], pk, field)
        xr, yr, _, _, _ = reference_at_time(t, pa)
        _log_row(log, k, t, s, vd, wd, 0.0, 0.0, rl, rr, xr, yr, ex, ey)
        tl, tr = closed_loop_step(
            s, t, vd, wd, code, cstate, cparams, vrb, True, diag, noise[k, 0], noise[k, 1],
            faults, p, p_lost, disturbance[k, 0], disturbance[k, 1], variant, field, T, substeps,
        )  # fmt: skip
        log[k, L_TL] = tl
        log[k, L_TR] = tr
        if diverged(s, code, cstate):
            return k
    return STATUS_OK


@njit(cache=True)
def run_velocity_loop(
    s: np.ndarray,
    code: int,
    cstate: np.ndarray,
    cparams: np.ndarray,
    vrb: RuleBaseArrays,
    commands: np.ndarray,
    p: np.ndarray,
    faults: np.ndarray,
    variant: int,
    field: FieldArrays,
    disturbance: np.ndarray,
    T: float,
    substeps: int,
    log: np.ndarray,
) -> int:
    """Velocity loop alone: follow ``commands[k] = (v_d, omega_d)`` (no posture controller).

    ``disturbance[k] = (h_v, h_omega)`` is held over step k; ``faults`` acts on the
    actuators only. Logs like :func:`run_tracking` (the reference and error columns are
    zero) and returns its status.
    """
    diag = np.zeros(0)
    for k in range(log.shape[0]):
        vd = commands[k, 0]
        wd = commands[k, 1]
        rl, rr, _, _ = anti_slip_factors(s[0], s[1], s[2], s[3], s[4], p, field)
        _log_row(log, k, k * T, s, vd, wd, 0.0, 0.0, rl, rr, 0.0, 0.0, 0.0, 0.0)
        tl, tr = closed_loop_step(
            s, k * T, vd, wd, code, cstate, cparams, vrb, True, diag, 0.0, 0.0, faults,
            p, p, disturbance[k, 0], disturbance[k, 1], variant, field, T, substeps,
        )  # fmt: skip
        log[k, L_TL] = tl
        log[k, L_TR] = tr
        if diverged(s, code, cstate):
            return k
    return STATUS_OK


# --- Python layer ------------------------------------------------------------------------


@dataclass(frozen=True)
class VelocityControllerSpec:
    """What the kernel needs to run one velocity controller.

    Parameters
    ----------
    name : str
        Label for reports.
    code : int
        Dispatch code of :func:`velocity_command`.
    params : numpy.ndarray
        Packed parameters (float64).
    state0 : numpy.ndarray
        Initial internal state (float64); copied for every run.
    """

    name: str
    code: int
    params: np.ndarray
    state0: np.ndarray

    def __post_init__(self) -> None:
        if self.code not in CONTROLLER_CODES.values():
            raise AntislipInputError(
                f"controller code = {self.code!r} is not one of {sorted(CONTROLLER_CODES.values())}"
            )
        object.__setattr__(self, "params", _validate.finite_array("controller params", self.params))
        object.__setattr__(self, "state0", _validate.finite_array("controller state", self.state0))


def fuzzy_controller(params: FuzzyVelocityParams | None = None) -> VelocityControllerSpec:
    """Spec of the fuzzy velocity controller (designed gains by default)."""
    from antislip.control.gains import DESIGNED_FUZZY

    prm = params or DESIGNED_FUZZY
    return VelocityControllerSpec("fuzzy", VC_FUZZY, prm.packed(), fuzzy_initial_state())


def pi_controller(params: PIParams | None = None) -> VelocityControllerSpec:
    """Spec of the PI velocity controller (designed gains by default)."""
    from antislip.control.gains import DESIGNED_PI

    prm = params or DESIGNED_PI
    return VelocityControllerSpec("pi", VC_PI, prm.packed(), pi_initial_state())


def dhp_controller_spec(controller: DHPController) -> VelocityControllerSpec:
    """Spec of the adaptive critic starting from ``controller``'s weights (copied)."""
    return VelocityControllerSpec(
        "dhp", VC_DHP, controller.settings.packed(), controller.state.copy()
    )


def controller_by_name(name: str) -> VelocityControllerSpec:
    """``"fuzzy"`` or ``"pi"`` with the designed gains."""
    if name == "fuzzy":
        return fuzzy_controller()
    if name == "pi":
        return pi_controller()
    raise AntislipInputError(f"unknown velocity controller {name!r}; allowed: fuzzy, pi")


@dataclass(frozen=True)
class TrackingResult:
    """A tracking run: the logged series (one entry per sampling instant) and its setup."""

    controller: str
    road: str
    variant: str
    log: np.ndarray = field(repr=False)
    final_state: np.ndarray = field(repr=False)
    config: dict[str, object] = field(repr=False)
    status: str = "ok"

    def __getattr__(self, name: str) -> np.ndarray:
        # Series by column name: result.x, result.tau_l, ...
        if name in LOG_COLUMNS:
            return self.log[:, LOG_COLUMNS.index(name)]
        raise AttributeError(name)

    def arrays(self) -> dict[str, np.ndarray]:
        """All series by name."""
        return {c: self.log[:, i].copy() for i, c in enumerate(LOG_COLUMNS)}

    def segments(self, min_duration: float = 0.0) -> list[tuple[float, float, float, float]]:
        """Runs of constant (rho_l, rho_r): (rho_l, rho_r, t_start, t_end), in time order.

        Runs shorter than ``min_duration`` [s] (a wheel pair straddling a zone edge) are
        dropped and equal neighbours then merged.
        """
        rho = self.log[:, [L_RL, L_RR]]
        t = self.log[:, L_T]
        dt = t[1] - t[0] if t.size > 1 else 0.0
        cuts = np.flatnonzero(np.any(np.diff(rho, axis=0) != 0.0, axis=1)) + 1
        starts = np.concatenate([[0], cuts])
        stops = np.concatenate([cuts, [t.size]])
        runs: list[tuple[float, float, float, float]] = []
        for a, b in zip(starts, stops, strict=True):
            t0, t1 = float(t[a]), float(t[b - 1] + dt)
            if t1 - t0 < min_duration:
                continue
            rl, rr = float(rho[a, 0]), float(rho[a, 1])
            if runs and runs[-1][:2] == (rl, rr):
                runs[-1] = (rl, rr, runs[-1][2], t1)
            else:
                runs.append((rl, rr, t0, t1))
        return runs

    def path_deviation(self) -> np.ndarray:
        """Distance [m] from the axle centre to the (infinitely extended) reference path."""
        pa = PathParams(**self.config["path"]).packed()  # type: ignore[arg-type]
        return np.array([_distance_to_path(x, y, pa) for x, y in zip(self.x, self.y, strict=True)])


def _distance_to_path(x: float, y: float, pa: np.ndarray) -> float:
    l1, rad = pa[0], pa[1]
    d1 = abs(y) if x <= l1 else math.hypot(x - l1, y)
    d2 = abs(math.hypot(x - l1, y - rad) - rad) if (x >= l1 and y <= rad) else math.inf
    d3 = abs(x - l1 - rad) if y >= rad else math.hypot(x - l1 - rad, y - rad)
    return min(d1, d2, d3)


@dataclass(frozen=True)
class TrackingConfig:
    """Setup of a tracking run.

    Parameters
    ----------
    plant : PlantConfig
        Robot, slip variant, road, sampling interval, disturbance.
    path : PathParams
        The reference path and its speed profile.
    posture : PostureParams
        The fuzzy posture controller.
    extra_time : float
        Time simulated after the reference has stopped [s].
    faults : Faults
        Sensor, actuator and grip faults injected into the loop (none by default).
    """

    plant: PlantConfig = field(default_factory=PlantConfig)
    path: PathParams = field(default_factory=PathParams)
    posture: PostureParams = field(default_factory=PostureParams)
    extra_time: float = 2.0
    faults: Faults = NO_FAULTS

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "extra_time", _validate.non_negative("extra_time", self.extra_time)
        )

    @property
    def n_steps(self) -> int:
        """Number of sampling intervals simulated."""
        return int(math.ceil((self.path.duration + self.extra_time) / self.plant.T))


def track(
    controller: VelocityControllerSpec | str, config: TrackingConfig | None = None
) -> TrackingResult:
    """Run the tracking cascade from rest at the start pose and return the logged result."""
    spec = controller_by_name(controller) if isinstance(controller, str) else controller
    cfg = config or TrackingConfig()
    pc = cfg.plant
    n = cfg.n_steps
    s = np.zeros(N_STATE)
    cstate = spec.state0.copy()
    log = np.zeros((n, N_LOG))
    p = pc.params.packed()
    fl = cfg.faults
    code = run_tracking(
        s, spec.code, cstate, spec.params, fuzzy_rule_base().arrays, cfg.path.packed(),
        cfg.posture.packed(), posture_rule_base().arrays, p, fl.plant_params_after_loss(p),
        fl.packed(), fl.noise(n), pc.variant_code, pc.road.arrays, pc.disturbance_sequence(n),
        pc.T, pc.substeps, log,
    )  # fmt: skip
    status = "ok" if code == STATUS_OK else f"diverged at step {code}"
    if code != STATUS_OK:
        log = log[: code + 1]
    conf: dict[str, object] = {
        "path": cfg.path.to_dict(),
        "posture": dict(zip(
            ("lookahead", "e_scale", "dv_max", "v_max", "omega_max"),
            cfg.posture.packed().tolist(), strict=True,
        )),
        "controller_params": spec.params.tolist(),
        "vehicle": pc.params.to_dict(),
        "road": pc.road.to_dict(),
        "T": pc.T,
        "substeps": pc.substeps,
        "disturbance": list(pc.disturbance),
        "seed": pc.seed,
        "faults": cfg.faults.to_dict(),
    }  # fmt: skip
    return TrackingResult(spec.name, pc.road.name, pc.variant, log, s, conf, status)


def velocity_response(
    controller: VelocityControllerSpec | str,
    commands: np.ndarray,
    plant: PlantConfig | None = None,
    disturbance: np.ndarray | None = None,
) -> np.ndarray:
    """Velocity loop alone from rest on ``commands[k] = (v_d, omega_d)``; the (N, N_LOG) log.

    ``disturbance[k] = (h_v [N], h_omega [N m])`` is an extra load term of eq. (17); by
    default the plant config's seeded disturbance (none unless configured).
    """
    spec = controller_by_name(controller) if isinstance(controller, str) else controller
    pc = plant or PlantConfig()
    cmd = _validate.finite_array("commands", commands, (2,))
    n = cmd.shape[0]
    dist = (
        pc.disturbance_sequence(n)
        if disturbance is None
        else _validate.finite_array("disturbance", disturbance, (2,))
    )
    if dist.shape != (n, 2):
        raise AntislipInputError(f"disturbance has shape {dist.shape}; expected ({n}, 2)")
    log = np.zeros((n, N_LOG))
    s = np.zeros(N_STATE)
    code = run_velocity_loop(
        s, spec.code, spec.state0.copy(), spec.params, fuzzy_rule_base().arrays, cmd,
        pc.params.packed(), NO_FAULTS.packed(), pc.variant_code, pc.road.arrays, dist, pc.T,
        pc.substeps, log,
    )  # fmt: skip
    return log if code == STATUS_OK else log[: code + 1]


__all__ = [
    "CONTROLLER_CODES",
    "LOG_COLUMNS",
    "N_LOG",
    "TrackingConfig",
    "TrackingResult",
    "VC_DHP",
    "VC_FUZZY",
    "VC_PI",
    "VelocityControllerSpec",
    "controller_by_name",
    "dhp_controller_spec",
    "fuzzy_controller",
    "pi_controller",
    "path_point",
    "run_tracking",
    "run_velocity_loop",
    "track",
    "velocity_command",
    "velocity_response",
]
