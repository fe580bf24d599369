"""Open-loop simulation of the slip model: a thin Python layer over the compiled integrator."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from antislip import _validate
from antislip.errors import AntislipInputError
from antislip.io import read_numeric_csv
from antislip.model.integrate import (
    N_STATE,
    TYRE,
    anti_slip_factors,
    plant_state,
    simulate_open_loop,
    state_diverged,
    state_size,
)
from antislip.model.params import P_CAP_L, P_CAP_R, VehicleParams, variant_code
from antislip.model.roads import AntiSlipField, constant_field, surface_value
from antislip.model.slip import wheel_speeds
from antislip.model.tyre import tyre_loads, tyre_slip
from antislip.names import Status
from antislip.result import RunResult


@dataclass(frozen=True)
class PlantConfig:
    """Everything that defines the simulated robot and its ground.

    Parameters
    ----------
    params : VehicleParams
        The robot (Table 1 by default).
    variant : {"paper", "traction", "tyre"}
        Slip model (reading-decisions.md; ``tyre``: docs/tyre-model.md).
    road : AntiSlipField
        rho(x, y) and, for ``tyre``, the surface of each zone; a dry road (rho = 1, dry
        asphalt) by default.
    T : float
        Sampling interval [s] (0.01 in the paper).
    substeps : int
        Sub-steps per sampling interval: RK4 steps (``paper``, ``traction``) or ROS2 steps
        (``tyre``; the stability argument for the default is in docs/tyre-model.md).
    disturbance : tuple of float
        Bounds (a_v [N], a_omega [N m]) of a disturbance term of eq. (17), drawn uniformly in
        [-a, a] for each sampling interval from ``seed`` and held over it; (0, 0) = none.
    seed : int
        Seed of the disturbance stream.
    """

    params: VehicleParams = field(default_factory=VehicleParams)
    variant: str = "paper"
    road: AntiSlipField = field(default_factory=lambda: constant_field(1.0))
    T: float = 0.01
    substeps: int = 2
    disturbance: tuple[float, float] = (0.0, 0.0)
    seed: int = 0

    def __post_init__(self) -> None:
        if variant_code(self.variant) == TYRE:
            self.params.check_tyre_loads()
        object.__setattr__(self, "T", _validate.in_range("T", self.T, *_validate.T_RANGE, unit="s"))
        object.__setattr__(
            self,
            "substeps",
            _validate.integer("substeps", self.substeps, 1, _validate.MAX_SUBSTEPS),
        )
        object.__setattr__(self, "seed", _validate.seed("seed", self.seed))
        a = tuple(
            _validate.in_range(f"disturbance[{i}]", d, 0.0, 1e4)
            for i, d in enumerate(self.disturbance)
        )
        if len(a) != 2:
            raise AntislipInputError(f"disturbance needs 2 bounds (a_v, a_omega); got {len(a)}")
        object.__setattr__(self, "disturbance", a)

    @property
    def variant_code(self) -> int:
        """Integer code of the slip variant for the kernels."""
        return variant_code(self.variant)

    @property
    def state_size(self) -> int:
        """Length of the plant state (5, or 8 under ``tyre``; [`state_size`][])."""
        return state_size(self.variant_code)

    def disturbance_sequence(self, n: int) -> np.ndarray:
        """The (n, 2) disturbance samples (h_v, h_omega) for n sampling intervals."""
        out = np.zeros((n, 2))
        if self.disturbance != (0.0, 0.0):
            rng = np.random.default_rng(np.random.SeedSequence(self.seed))
            out[:] = rng.uniform(-1.0, 1.0, size=(n, 2)) * np.asarray(self.disturbance)
        return out


#: The series of an open-loop run (and the arrays of ``antislip simulate``'s ``run.npz``):
#: ``tau_l[k], tau_r[k]`` are the torques held over [k T, (k+1) T), the last entry repeating
#: the final held value; ``wheel_l, wheel_r`` the wheel speeds of eq. (9) [rad/s] and
#: ``slip_l, slip_r`` the kinematic slip ratio of the paper's model, 1 - rho.
OPEN_LOOP_SERIES = (
    "time", "x", "y", "theta", "v", "omega", "wheel_l", "wheel_r", "rho_l", "rho_r",
    "tau_l", "tau_r", "slip_l", "slip_r",
)  # fmt: skip
#: The series of a ``tyre`` open-loop run: ``wheel_l, wheel_r`` are states, ``v_lat`` the
#: lateral velocity of P [m/s], ``slip_l, slip_r`` the longitudinal slip ratios, and
#: ``rho_l, rho_r`` the grip under each wheel, the surface's peak friction coefficient (as
#: the closed-loop logs hold it under ``tyre``); ``load_l, load_r`` the driving wheels'
#: normal loads with load transfer [N].
TYRE_SERIES = (
    "time", "x", "y", "theta", "v", "omega", "v_lat", "wheel_l", "wheel_r", "slip_l",
    "slip_r", "rho_l", "rho_r", "tau_l", "tau_r", "load_l", "load_r",
)  # fmt: skip
#: Largest open-loop torque magnitude a run takes [N m] (the paper's motors give 30 N m).
MAX_TORQUE = 1e5
#: An open-loop run is a :class:`~antislip.result.RunResult` of kind "open_loop".
Trajectory = RunResult


def initial_state(
    x: float = 0.0, y: float = 0.0, theta: float = 0.0, v: float = 0.0, omega: float = 0.0
) -> np.ndarray:
    """A plant state vector (x, y, theta, v, omega), validated finite.

    [`simulate`][] extends it to the variant's state (``tyre``: no side slip, both
    wheels rolling; [`antislip.model.integrate.plant_state`][]).
    """
    return _validate.finite_array("initial state", [x, y, theta, v, omega])


def simulate(
    torques: np.ndarray,
    config: PlantConfig | None = None,
    state0: np.ndarray | None = None,
) -> RunResult:
    """Drive the robot open loop with held torques ``torques[k] = (tau_l, tau_r)`` [N m].

    Returns a [`RunResult`][antislip.result.RunResult] at the ``len(torques) + 1`` sampling
    instants (series `OPEN_LOOP_SERIES`, or `TYRE_SERIES` under ``tyre``).
    ``state0`` is (x, y, theta, v, omega) or the variant's whole state. A run whose state
    leaves the physical regime ([`state_diverged`][antislip.model.integrate.state_diverged]) stops:
    its status is ``diverged``, ``diverged_at`` the interval k whose step produced that
    state, and the series end with it (row k + 1).
    """
    cfg = config or PlantConfig()
    u = _validate.finite_array("torques", torques, (2,))
    if u.ndim != 2 or u.shape[0] < 1:
        raise AntislipInputError(f"torques must have shape (N, 2) with N >= 1; got {u.shape}")
    if np.abs(u).max() > MAX_TORQUE:
        raise AntislipInputError(
            f"torque {np.abs(u).max():g} N m is outside [-{MAX_TORQUE:g}, {MAX_TORQUE:g}] N m"
        )
    p = cfg.params.packed()
    n_state = state_size(cfg.variant_code)
    if state0 is None:
        s0 = plant_state(initial_state(), cfg.variant_code, p)
    else:
        s_in = _validate.finite_array("initial state", state0)
        if s_in.shape not in ((N_STATE,), (n_state,)):
            raise AntislipInputError(
                f"initial state has shape {s_in.shape}; expected ({N_STATE},) or ({n_state},)"
            )
        s0 = plant_state(s_in, cfg.variant_code, p)
    fa = cfg.road.arrays
    states = simulate_open_loop(
        s0, u, cfg.disturbance_sequence(u.shape[0]), p, cfg.variant_code, fa, cfg.T, cfg.substeps
    )
    bad = [k for k in range(states.shape[0]) if state_diverged(states[k], cfg.variant_code)]
    if bad:
        return trajectory_from_states(states[: bad[0] + 1], u, cfg, diverged_at=max(bad[0] - 1, 0))
    return trajectory_from_states(states, u, cfg)


def trajectory_from_states(
    states: np.ndarray, torques: np.ndarray, cfg: PlantConfig, diverged_at: int | None = None
) -> RunResult:
    """Fill in the derived series (rho or grip, wheel speeds, slip ratios) of a state history."""
    p = cfg.params.packed()
    fa = cfg.road.arrays
    n = states.shape[0]
    tau = np.vstack([torques, torques[-1:]])[:n]
    if cfg.variant_code == TYRE:
        slip = np.array([tyre_slip(s, p) for s in states]).reshape(n, 2)
        loads = np.array([tyre_loads(s, p, fa) for s in states]).reshape(n, 2)
        grip = np.empty((n, 2))
        for k in range(n):
            x, y, th = states[k, :3]
            c, s = np.cos(th), np.sin(th)
            b = cfg.params.b
            grip[k, 0] = surface_value(x - b * s, y + b * c, fa)[4] * p[P_CAP_L]
            grip[k, 1] = surface_value(x + b * s, y - b * c, fa)[4] * p[P_CAP_R]
        columns = (np.arange(n) * cfg.T, *states.T, *slip.T, *grip.T, *tau.T, *loads.T)
        names: tuple[str, ...] = TYRE_SERIES
    else:
        rho = np.empty((n, 2))
        wheels = np.empty((n, 2))
        for k in range(n):
            x, y, th, v, w = states[k]
            rl, rr, _, _ = anti_slip_factors(x, y, th, v, w, p, fa)
            rho[k] = rl, rr
            wheels[k] = wheel_speeds(v, w, rl, rr, p)
        columns = (np.arange(n) * cfg.T, *states.T, *wheels.T, *rho.T, *tau.T, *(1.0 - rho).T)
        names = OPEN_LOOP_SERIES
    return RunResult(
        kind="open_loop",
        series={k: np.array(c) for k, c in zip(names, columns, strict=True)},
        status=Status.OK if diverged_at is None else Status.DIVERGED,
        diverged_at=diverged_at,
        settings={
            "vehicle": cfg.params.to_dict(),
            "variant": cfg.variant,
            "road": cfg.road.to_dict(),
            "T": cfg.T,
            "substeps": cfg.substeps,
            "disturbance": list(cfg.disturbance),
        },
        seed=cfg.seed,
    )


# --- torque profiles ---------------------------------------------------------------------


def constant_torques(tau_l: float, tau_r: float, n: int) -> np.ndarray:
    """``n`` intervals of the same torque pair."""
    tl = _validate.finite("tau_l", tau_l)
    tr = _validate.finite("tau_r", tau_r)
    return np.tile([tl, tr], (_validate.positive_int("steps", n), 1))


def stepped_torques(breakpoints: list[tuple[float, float, float]], n: int, T: float) -> np.ndarray:
    """Piecewise-constant torques: each ``(t_start, tau_l, tau_r)`` holds from ``t_start`` on.

    The first breakpoint must start at t <= 0 and the start times must increase.
    """
    if not breakpoints:
        raise AntislipInputError("a stepped torque profile needs at least one (t, tau_l, tau_r)")
    ts = [_validate.finite("step time", b[0]) for b in breakpoints]
    if ts[0] > 0.0:
        raise AntislipInputError(
            f"the first torque step starts at t = {ts[0]}; it must start at t <= 0"
        )
    if any(b <= a for a, b in zip(ts, ts[1:], strict=False)):
        raise AntislipInputError(f"torque step times {ts} must be strictly increasing")
    vals = np.array(
        [[_validate.finite("tau_l", b[1]), _validate.finite("tau_r", b[2])] for b in breakpoints]
    )
    t = np.arange(_validate.positive_int("steps", n)) * T
    idx = np.searchsorted(np.asarray(ts), t + 1e-12 * T, side="right") - 1
    return vals[idx]


def parse_steps(spec: str) -> list[tuple[float, float, float]]:
    """Parse ``"t:tau_l,tau_r;t:tau_l,tau_r;..."`` into breakpoints; an empty step (``;;``,
    a leading or trailing ``;``) is refused, as an empty item of any list flag is."""
    out = []
    for part in spec.split(";"):
        part = part.strip()
        if not part:
            raise AntislipInputError(f"torque steps {spec!r}: an empty step between semicolons")
        try:
            t, rest = part.split(":")
            tl, tr = rest.split(",")
            out.append((float(t), float(tl), float(tr)))
        except ValueError:
            raise AntislipInputError(
                f"torque step {part!r} is not of the form t:tau_l,tau_r"
            ) from None
    return out


def read_torque_csv(path: str | os.PathLike[str]) -> list[tuple[float, float, float]]:
    """Read breakpoints from a CSV with the header ``t,tau_l,tau_r`` (held until the next row).

    Times must increase strictly; errors name the file and line
    ([`antislip.io.read_numeric_csv`][]).
    """
    rows = read_numeric_csv(path, ("t", "tau_l", "tau_r"), what="torque")
    return [(t, tau_l, tau_r) for t, tau_l, tau_r in rows]
