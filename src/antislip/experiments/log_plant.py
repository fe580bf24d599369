"""The compiled plant driven by a log's torques: over uneven intervals, per surface segment.

The plant is the simulator's own ``tyre`` step ([`antislip.model.integrate.plant_step`][]);
this module only feeds it a log: each interval ``dt[k]`` with the torques held over it and
the surface of the segment the sample lies in. Identification ([`antislip.experiments.identify`][])
runs it over many short windows, replay ([`antislip.experiments.replay`][]) over whole
pieces of a log. A synthetic log of a given robot ([`synthetic_log`][]) is what the tests
identify.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from antislip.experiments.robot_log import RobotLog
from antislip.model.integrate import TYRE, plant_state, plant_step
from antislip.model.params import VehicleParams
from antislip.model.roads import surface_field
from antislip.model.surfaces import Surface
from antislip.model.tyre import I_WL, I_WR

#: Outputs compared with a log, in this order: v [m/s], omega [rad/s], wheel_l, wheel_r [rad/s].
OUTPUTS = ("v", "omega", "wheel_l", "wheel_r")


def surface_fields(surfaces: Sequence[Surface]) -> np.ndarray:
    """The packed road of each surface, one row per surface (uniform ground)."""
    return np.vstack([surface_field(s).arrays for s in surfaces])


def start_state(v: float, omega: float, wheel_l: float, wheel_r: float) -> np.ndarray:
    """A ``tyre`` plant state at the origin from logged velocities (no side slip)."""
    s = np.zeros(8)
    s[3], s[4], s[I_WL], s[I_WR] = v, omega, wheel_l, wheel_r
    return s


@njit(cache=True)
def _drive_from(
    s: np.ndarray, tau: np.ndarray, dt: np.ndarray, seg: np.ndarray, fields: np.ndarray,
    p: np.ndarray, substeps: int, out: np.ndarray,
) -> None:  # fmt: skip
    # Advance s in place over the log's intervals, writing the outputs after each into out.
    out[:] = np.nan
    for k in range(tau.shape[0]):
        plant_step(s, tau[k, 0], tau[k, 1], 0.0, 0.0, p, TYRE, fields[seg[k]], dt[k], substeps)
        if not (abs(s[3]) < 50.0 and abs(s[4]) < 50.0 and abs(s[6]) < 500.0 and abs(s[7]) < 500.0):
            return
        out[k, 0] = s[3]
        out[k, 1] = s[4]
        out[k, 2] = s[6]
        out[k, 3] = s[7]


@njit(cache=True)
def drive(
    s0: np.ndarray, tau: np.ndarray, dt: np.ndarray, seg: np.ndarray, fields: np.ndarray,
    p: np.ndarray, substeps: int,
) -> np.ndarray:  # fmt: skip
    """Outputs (v, omega, wheel_l, wheel_r) after each interval of a log.

    Parameters
    ----------
    s0 : array (8,)
        ``tyre`` state at the first sample.
    tau : array (n, 2)
        Torques [N m] held over interval k.
    dt : array (n,)
        Interval lengths [s].
    seg : array (n,) of int
        Row of ``fields`` (the surface) for interval k.
    fields : array (n_surfaces, width)
        Packed uniform roads ([`surface_fields`][]).
    p : array
        Packed vehicle parameters.
    substeps : int
        Sub-steps per interval.

    Returns
    -------
    array (n, 4)
        The outputs at samples 1..n; NaN from where the state left the physical regime.
    """
    out = np.empty((tau.shape[0], 4))
    _drive_from(s0.copy(), tau, dt, seg, fields, p, substeps, out)
    return out


@njit(cache=True)
def drive_windows(
    s0: np.ndarray, tau: np.ndarray, dt: np.ndarray, seg: np.ndarray, fields: np.ndarray,
    p: np.ndarray, substeps: int, follows: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """[`drive`][] over W windows at once: ``s0`` (W, 8), ``tau`` (W, H, 2), ``dt`` (W, H),
    ``seg`` (W,); returns (W, H, 4).

    The log has no lateral velocity: a window that ``follows`` the one before it (starts
    where it ends) takes that window's final lateral velocity, the others start at 0.
    """
    w, h = dt.shape
    out = np.empty((w, h, 4))
    segs = np.empty(h, dtype=np.int64)
    s = np.zeros(s0.shape[1])
    for i in range(w):
        v_lat = s[5] if (i > 0 and follows[i]) else 0.0
        s[:] = s0[i]
        s[5] = v_lat if np.isfinite(v_lat) else 0.0
        segs[:] = seg[i]
        _drive_from(s, tau[i], dt[i], segs, fields, p, substeps, out[i])
    return out


def synthetic_log(
    params: VehicleParams,
    surfaces: Sequence[Surface],
    durations: Sequence[float],
    rng: np.random.Generator,
    *,
    noise: tuple[float, float, float] = (0.01, 0.01, 0.2),
    T: float = 0.01,
    burst: tuple[float, float] = (1.2, 1.8),
    bursts_per_s: float = 1.0,
    labels: bool = True,
) -> RobotLog:
    """A log of ``params`` driven over ``surfaces`` in turn, made by the simulator.

    A velocity P loop follows random steps of (v, omega) references, and every second or
    so a burst of torque on one or both wheels, a ramp over 0.5-1.5 s, spins them (so the
    log sweeps each surface's friction curve through its peak and beyond). The readings
    carry white noise of standard deviations ``noise`` = (v [m/s], omega [rad/s], wheel
    speeds [rad/s]); the torques are exact. The loop's references are the log's commands
    ``v_d, omega_d``.

    Parameters
    ----------
    params : VehicleParams
        The robot.
    surfaces, durations : sequences
        Each surface and how long [s] the robot drives on it.
    rng : numpy.random.Generator
        Draws the references, the bursts and the noise.
    noise : tuple of float
        Sensor noise (the suite's by default).
    T : float
        Sampling interval [s].
    burst : tuple of float
        Range of a burst's torque, as a multiple of the torque the surface's peak friction
        holds at a wheel's static load (the loop's own command stays within half of it).
    bursts_per_s : float
        Mean number of bursts a second (0: the robot drives within grip throughout).
    labels : bool
        Whether the log carries the surface labels.
    """
    p = params.packed()
    fields = surface_fields(surfaces)
    s = plant_state(np.zeros(5), TYRE, p)
    rows: list[list[float]] = []
    names: list[str] = []
    t = 0.0
    v_ref = w_ref = 0.0
    kick = np.zeros(2)
    burst_left = burst_len = 0
    n_wheel = params.static_loads()[1]
    for i, duration in enumerate(durations):
        grip = params.r * surfaces[i].peak_friction * n_wheel
        for _ in range(round(duration / T)):
            if rng.random() < T / 1.5:
                v_ref = rng.uniform(-1.5, 1.5)
                w_ref = rng.uniform(-1.0, 1.0)
            if burst_left == 0 and rng.random() < T * bursts_per_s:
                kick = (
                    grip
                    * rng.uniform(*burst)
                    * rng.choice([-1.0, 1.0])
                    * rng.choice([np.array([1.0, 1.0]), np.array([1.0, 0.0]), np.array([0.0, 1.0])])
                )
                burst_len = burst_left = int(rng.integers(50, 150))
            f = 120.0 * (v_ref - s[3])
            m = 20.0 * (w_ref - s[4])
            tau = np.clip([0.5 * params.r * f - m * params.r / (2 * params.b),
                           0.5 * params.r * f + m * params.r / (2 * params.b)],
                          -0.5 * grip, 0.5 * grip)  # fmt: skip
            if burst_left > 0:
                # a ramp to the burst's torque: the slip rises through the curve's peak
                ramp = 1.0 - (burst_left - 1) / burst_len
                tau = np.where(kick != 0.0, ramp * kick, tau)
                burst_left -= 1
            rows.append([t, tau[0], tau[1], s[I_WL], s[I_WR], s[3], s[4], v_ref, w_ref])
            names.append(surfaces[i].name)
            plant_step(s, tau[0], tau[1], 0.0, 0.0, p, TYRE, fields[i], T, 2)
            t += T
    a = np.array(rows)
    sv, so, sw = noise
    n = a.shape[0]
    return RobotLog(
        t=a[:, 0], tau_l=a[:, 1], tau_r=a[:, 2],
        wheel_l=a[:, 3] + sw * rng.standard_normal(n),
        wheel_r=a[:, 4] + sw * rng.standard_normal(n),
        v=a[:, 5] + sv * rng.standard_normal(n),
        omega=a[:, 6] + so * rng.standard_normal(n),
        v_d=a[:, 7],
        omega_d=a[:, 8],
        surface=tuple(names) if labels else None,
        source="synthetic",
    )  # fmt: skip


__all__ = ["OUTPUTS", "drive", "drive_windows", "start_state", "surface_fields", "synthetic_log"]
