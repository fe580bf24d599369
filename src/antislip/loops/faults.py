"""Fault injection for closed-loop runs: sensor noise, weak or saturated actuators, lost grip.

A [`Faults`][] record is packed into a small float array for the compiled loops and,
for the noise, a pre-drawn (N, 2) array; both are applied by the kernels here, so every
closed loop treats faults the same way:

* measurement noise: the velocity controller sees (v + n_v, omega + n_omega), Gaussian,
  drawn from ``SeedSequence(noise_seed)``; the plant and the logged R are the true ones;
* encoder noise: a controller that measures the wheel spin speeds (traction control, the
  oracle, a Python controller that asks for them) sees each one plus Gaussian noise of std
  ``noise_wheel`` [rad/s], drawn from the first child of ``SeedSequence(noise_seed)`` (its
  own stream, so that adding encoder noise leaves the v/omega draws as they were);
* a weakened actuator: one wheel delivers ``weak_factor`` times the commanded torque;
* torque saturation: what the motors deliver is clipped to +-``torque_saturation``;
* lost grip: from ``grip_loss_time`` on, one wheel's anti-slip factor is at most
  ``grip_loss_rho`` wherever it is (the grip caps of [`antislip.model.params`][]).

The weakening acts before the saturation (a weak motor saturates at the same torque).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from antislip import _validate
from antislip.errors import AntislipInputError
from antislip.model.params import P_CAP_L, P_CAP_R

WHEELS = ("none", "left", "right")
F_SAT, F_WEAK_L, F_WEAK_R, F_LOSS_TIME = range(4)
N_FAULTS = 4


#: Upper bound and unit of the non-negative fault figures: noise far beyond any sensor
#: (100 m/s, 100 rad/s standard deviation) and a grip loss at most 1e9 s (32 years) in.
FAULT_RANGES = {
    "noise_v": (100.0, "m/s"),
    "noise_omega": (100.0, "rad/s"),
    "noise_wheel": (1e4, "rad/s"),
    "grip_loss_time": (1e9, "s"),
}


@dataclass(frozen=True)
class Faults:
    """Faults injected into a closed-loop run (all off by default).

    Parameters
    ----------
    noise_v, noise_omega : float
        Standard deviation of the measurement noise on v [m/s] and omega [rad/s].
    noise_seed : int
        Seed of the noise streams (v/omega; the encoders' is its first child).
    torque_saturation : float
        Largest torque magnitude a motor delivers [N m]; ``inf`` for none.
    weak_wheel : {"none", "left", "right"}
        The wheel whose actuator is weakened.
    weak_factor : float
        Fraction of the commanded torque the weak actuator delivers, in (0, 1].
    grip_loss_wheel : {"none", "left", "right"}
        The wheel that loses grip.
    grip_loss_time : float
        When it loses grip [s].
    grip_loss_rho : float
        Its anti-slip factor from then on (at most), in (0, 1]; 0.2 by default. Under the
        ``tyre`` variant it scales the surface's friction at that wheel.
    noise_wheel : float
        Standard deviation of the encoder noise on each wheel spin speed [rad/s]; it
        reaches only controllers that measure wheel speeds.
    """

    noise_v: float = _validate.declared(0.0, kind="float", lo=0.0, lo_open=False, unit="m/s",
                                        help="measurement noise on v (std)")  # fmt: skip
    noise_omega: float = _validate.declared(0.0, kind="float", lo=0.0, lo_open=False,
                                            unit="rad/s",
                                            help="measurement noise on omega (std)")  # fmt: skip
    noise_seed: int = _validate.declared(0, kind="int", help="seed of the noise streams")
    torque_saturation: float = _validate.declared(math.inf, kind="float", lo=0.0, allow_inf=True,
                                                  unit="N m",
                                                  help="largest motor torque")  # fmt: skip
    weak_wheel: str = _validate.declared("none", kind="str", choices=WHEELS,
                                         help="the weakened wheel")  # fmt: skip
    weak_factor: float = _validate.declared(1.0, kind="float", lo=0.0, hi=1.0,
                                            help="what the weak wheel delivers")  # fmt: skip
    grip_loss_wheel: str = _validate.declared("none", kind="str", choices=WHEELS,
                                              help="the wheel that loses grip")  # fmt: skip
    grip_loss_time: float = _validate.declared(0.0, kind="float", lo=0.0, lo_open=False,
                                               unit="s", help="when it loses grip")  # fmt: skip
    grip_loss_rho: float = _validate.declared(0.2, kind="float", lo=0.0, hi=1.0,
                                              help="its grip from then on")  # fmt: skip
    noise_wheel: float = _validate.declared(0.0, kind="float", lo=0.0, lo_open=False,
                                            unit="rad/s",
                                            help="encoder noise on each wheel (std)")  # fmt: skip

    def __post_init__(self) -> None:
        for name, (hi, unit) in FAULT_RANGES.items():
            value = _validate.in_range(name, getattr(self, name), 0.0, hi, unit=unit)
            object.__setattr__(self, name, value)
        sat = _validate.in_range(
            "torque_saturation", self.torque_saturation, 0.0, math.inf, lo_open=True, unit="N m"
        )
        object.__setattr__(self, "torque_saturation", sat)
        weak = _validate.in_range("weak_factor", self.weak_factor, 0.0, 1.0, lo_open=True)
        object.__setattr__(self, "weak_factor", weak)
        object.__setattr__(
            self, "grip_loss_rho", _validate.anti_slip_factor("grip_loss_rho", self.grip_loss_rho)
        )
        for name in ("weak_wheel", "grip_loss_wheel"):
            if getattr(self, name) not in WHEELS:
                raise AntislipInputError(
                    f"{name} = {getattr(self, name)!r} is not allowed; allowed: {', '.join(WHEELS)}"
                )
        _validate.seed("noise_seed", self.noise_seed)

    @property
    def any(self) -> bool:
        """Whether any fault is switched on."""
        return self != Faults()

    @property
    def noisy(self) -> bool:
        """Whether any measurement noise (v, omega or encoders) is switched on."""
        return self.noise_v > 0.0 or self.noise_omega > 0.0 or self.noise_wheel > 0.0

    def packed(self) -> np.ndarray:
        """The array [`actuate`][] and `plant_params_at` take."""
        out = np.empty(N_FAULTS)
        out[F_SAT] = self.torque_saturation
        out[F_WEAK_L] = self.weak_factor if self.weak_wheel == "left" else 1.0
        out[F_WEAK_R] = self.weak_factor if self.weak_wheel == "right" else 1.0
        out[F_LOSS_TIME] = self.grip_loss_time if self.grip_loss_wheel != "none" else math.inf
        return out

    def noise(self, n: int, k0: int = 0) -> np.ndarray:
        """The (n, 2) measurement-noise samples of steps k0 .. k0 + n - 1."""
        out = np.zeros((n, 2))
        if self.noise_v > 0.0 or self.noise_omega > 0.0:
            rng = np.random.default_rng(np.random.SeedSequence(self.noise_seed))
            draws = rng.standard_normal((k0 + n, 2))[k0:]
            out[:] = draws * np.array([self.noise_v, self.noise_omega])
        return out

    def encoder_noise(self, n: int, k0: int = 0) -> np.ndarray:
        """The (n, 2) encoder-noise samples (left, right) [rad/s] of steps k0 .. k0 + n - 1.

        Drawn from the first child of ``SeedSequence(noise_seed)``, a stream of its own.
        """
        out = np.zeros((n, 2))
        if self.noise_wheel > 0.0:
            child = np.random.SeedSequence(self.noise_seed).spawn(1)[0]
            draws = np.random.default_rng(child).standard_normal((k0 + n, 2))[k0:]
            out[:] = draws * self.noise_wheel
        return out

    def plant_params_after_loss(self, p: np.ndarray) -> np.ndarray:
        """The packed plant parameters once grip is lost (a copy with one cap lowered)."""
        q = p.copy()
        if self.grip_loss_wheel == "left":
            q[P_CAP_L] = self.grip_loss_rho
        elif self.grip_loss_wheel == "right":
            q[P_CAP_R] = self.grip_loss_rho
        return q

    def to_dict(self) -> dict[str, object]:
        """All fields (``inf`` saturation as the string "inf", for JSON).

        ``noise_wheel`` only when it is on: the records of runs without encoder noise are
        the ones written before encoders existed.
        """
        d = asdict(self)
        if math.isinf(self.torque_saturation):
            d["torque_saturation"] = "inf"
        if self.noise_wheel == 0.0:
            del d["noise_wheel"]
        return d


NO_FAULTS = Faults()


@njit(cache=True)
def actuate(tau_l: float, tau_r: float, fp: np.ndarray) -> tuple[float, float]:
    """The torques the motors deliver for commanded ones: weakened, then saturated."""
    tl = tau_l * fp[F_WEAK_L]
    tr = tau_r * fp[F_WEAK_R]
    sat = fp[F_SAT]
    return min(max(tl, -sat), sat), min(max(tr, -sat), sat)
