"""The left-turn reference path of Section 4 (Figs. 6/7 as reconstructed in reading-decisions.md).

Geometry (start pose (0, 0, 0), heading +X): a straight along y = 0 from x = 0 to ``l1``,
a left quarter circle of radius ``radius`` centred at (l1, radius), then a straight along
x = l1 + radius from y = radius to y = radius + ``l2``. With the defaults (4, 5, 6) the
corners are (4, 0) and (9, 5) and the path ends at (9, 11); its length is
``l1 + pi radius / 2 + l2`` = 17.854 m.

Timing: the reference speed rises from rest to ``v_ref`` by a raised-cosine ramp of
duration ``ramp_time``, ``v(t) = v_ref (1 - cos(pi t / ramp_time)) / 2``, cruises, and falls
back to rest by the mirrored ramp, arriving at the end of the path at ``duration``. Speed
and acceleration are continuous (the acceleration peaks at ``pi v_ref / (2 ramp_time)``).
Each ramp covers ``v_ref ramp_time / 2`` of path, so ``duration = length / v_ref +
ramp_time``.

Beyond the ends the geometry is extended along the first and the last straight, so a
look-ahead point (:mod:`antislip.control.posture`) is defined past the end of the path.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from antislip import _validate
from antislip.errors import AntislipInputError

# Index of each entry in the packed path array.
PA_L1, PA_RADIUS, PA_L2, PA_VREF, PA_RAMP = range(5)
N_PATH = 5


@dataclass(frozen=True)
class PathParams:
    """The left-turn path and its speed profile.

    Parameters
    ----------
    l1 : float
        Length of the first straight, along +X from the origin [m].
    radius : float
        Radius of the left quarter circle [m].
    l2 : float
        Length of the final straight, along +Y [m].
    v_ref : float
        Cruising reference speed [m/s].
    ramp_time : float
        Duration of the start and of the stop ramp [s]; the two ramps must fit in the path,
        ``v_ref ramp_time <= length``.
    """

    l1: float = 4.0
    radius: float = 5.0
    l2: float = 6.0
    v_ref: float = 1.0
    ramp_time: float = 2.0

    def __post_init__(self) -> None:
        for name in ("l1", "l2"):
            object.__setattr__(self, name, _validate.non_negative(name, getattr(self, name)))
        for name in ("radius", "v_ref", "ramp_time"):
            object.__setattr__(self, name, _validate.positive(name, getattr(self, name)))
        if self.v_ref * self.ramp_time > self.length:
            raise AntislipInputError(
                f"ramp_time = {self.ramp_time} is too long: the two ramps cover "
                f"{self.v_ref * self.ramp_time:g} m > path length {self.length:g} m; "
                f"allowed: ramp_time <= {self.length / self.v_ref:g}"
            )

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        return self.l1 + 0.5 * math.pi * self.radius + self.l2

    @property
    def duration(self) -> float:
        """Time from rest at the start to rest at the end [s]."""
        return path_duration(self.packed())

    def packed(self) -> np.ndarray:
        """The float64 array the kernels take (indices ``PA_*``)."""
        return np.array([self.l1, self.radius, self.l2, self.v_ref, self.ramp_time])

    def to_dict(self) -> dict[str, float]:
        """All fields as a plain dict."""
        return asdict(self)


@njit(cache=True)
def path_length(pa: np.ndarray) -> float:
    """Total arc length [m]."""
    return pa[PA_L1] + 0.5 * np.pi * pa[PA_RADIUS] + pa[PA_L2]


@njit(cache=True)
def path_duration(pa: np.ndarray) -> float:
    """Duration of the reference motion from rest to rest [s]."""
    return path_length(pa) / pa[PA_VREF] + pa[PA_RAMP]


@njit(cache=True)
def path_point(s: float, pa: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, theta, curvature) at arc length ``s`` [m], extended straight beyond the ends."""
    l1 = pa[PA_L1]
    rad = pa[PA_RADIUS]
    arc = 0.5 * np.pi * rad
    if s <= l1:
        return s, 0.0, 0.0, 0.0
    if s <= l1 + arc:
        phi = (s - l1) / rad
        return l1 + rad * np.sin(phi), rad * (1.0 - np.cos(phi)), phi, 1.0 / rad
    return l1 + rad, rad + (s - l1 - arc), 0.5 * np.pi, 0.0


@njit(cache=True)
def arc_length_at(t: float, pa: np.ndarray) -> tuple[float, float]:
    """(s, ds/dt) of the reference at time ``t`` [s]: ramp up, cruise, ramp down, rest."""
    vr = pa[PA_VREF]
    ta = pa[PA_RAMP]
    total = path_length(pa)
    t_end = total / vr + ta
    if t <= 0.0:
        return 0.0, 0.0
    if t >= t_end:
        return total, 0.0
    if t < ta:
        return 0.5 * vr * (t - ta / np.pi * np.sin(np.pi * t / ta)), 0.5 * vr * (
            1.0 - np.cos(np.pi * t / ta)
        )
    t_down = t_end - ta
    if t <= t_down:
        return 0.5 * vr * ta + vr * (t - ta), vr
    # Mirror of the start ramp about the end of the path.
    tau = t_end - t
    return total - 0.5 * vr * (tau - ta / np.pi * np.sin(np.pi * tau / ta)), 0.5 * vr * (
        1.0 - np.cos(np.pi * tau / ta)
    )


@njit(cache=True)
def reference_at_time(t: float, pa: np.ndarray) -> tuple[float, float, float, float, float]:
    """Reference (x_r, y_r, theta_r, v_r, omega_r) at time ``t`` [s] (omega_r = v_r kappa)."""
    s, v = arc_length_at(t, pa)
    x, y, th, kappa = path_point(s, pa)
    return x, y, th, v, v * kappa


def reference(t: float, params: PathParams | None = None) -> tuple[float, ...]:
    """(x_r [m], y_r [m], theta_r [rad], v_r [m/s], omega_r [rad/s]) at time ``t`` [s]."""
    pa = (params or PathParams()).packed()
    return tuple(float(v) for v in reference_at_time(_validate.finite("t", t), pa))


def reference_series(times: np.ndarray, params: PathParams | None = None) -> np.ndarray:
    """The reference at each of ``times``: an (n, 5) array of (x_r, y_r, theta_r, v_r, omega_r)."""
    pa = (params or PathParams()).packed()
    ts = _validate.finite_array("times", times).ravel()
    return np.array([reference_at_time(float(t), pa) for t in ts]).reshape(-1, 5)
