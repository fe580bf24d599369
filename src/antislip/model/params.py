"""Vehicle parameters (Table 1) as a frozen, validated record."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from antislip import _validate
from antislip.errors import AntislipInputError
from antislip.names import Variant

# Index of each entry in the packed float64 array the compiled kernels take.
P_B, P_D, P_R, P_MC, P_M, P_I, P_IW, P_FRICTION, P_CAP_L, P_CAP_R = range(10)
N_PACKED = 10
#: What the kernels accept as parameters: :meth:`VehicleParams.packed` or the same values as
#: a tuple of floats (the integrator's hot path uses a tuple).
ParamsLike = np.ndarray | tuple[float, ...]


@dataclass(frozen=True)
class VehicleParams:
    """Mechanical figures of the robot vehicle (Table 1 of the paper as defaults).

    Parameters
    ----------
    b : float
        Half-width of the driving-wheel axle [m].
    d : float
        Displacement from the axle centre P to the centre of mass along X_c [m].
    r : float
        Driving-wheel radius [m].
    w_c : float
        Body width, used only for drawing [m].
    m_c : float
        Mass of the body without the driving wheels [kg].
    m_w : float
        Mass of one driving wheel with its rotor [kg].
    I_c : float
        Moment of inertia of the body about its centre of mass [kg m^2].
    I_w : float
        Moment of inertia of one driving wheel about its axle [kg m^2].
    I_m : float
        Moment of inertia of one driving wheel about a wheel diameter [kg m^2].
    wheel_friction : float
        Viscous friction coefficient at each wheel joint [N m s/rad]; 0 (the paper's
        frictionless default) switches the friction part of eq. (17) off.

    Notes
    -----
    The paper never defines ``m`` and ``I``; as in the model it cites (Fierro & Lewis),
    ``m = m_c + 2 m_w`` and ``I = I_c + m_c d^2 + 2 m_w b^2 + 2 I_m`` (see reading-decisions.md).
    """

    b: float = 0.265
    d: float = 0.1
    r: float = 0.125
    w_c: float = 0.8
    m_c: float = 110.0
    m_w: float = 5.0
    I_c: float = 1.057
    I_w: float = 0.004
    I_m: float = 0.002
    wheel_friction: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("d", "wheel_friction"):
                checked = (
                    _validate.finite(f.name, value)
                    if f.name == "d"
                    else _validate.non_negative(f.name, value)
                )
            else:
                checked = _validate.positive(f.name, value)
            object.__setattr__(self, f.name, checked)

    @property
    def m(self) -> float:
        """Total mass ``m = m_c + 2 m_w`` [kg]."""
        return self.m_c + 2.0 * self.m_w

    @property
    def I(self) -> float:  # noqa: E743 - the paper's symbol
        """Total yaw inertia about P, ``I = I_c + m_c d^2 + 2 m_w b^2 + 2 I_m`` [kg m^2]."""
        return self.I_c + self.m_c * self.d**2 + 2.0 * self.m_w * self.b**2 + 2.0 * self.I_m

    def packed(self) -> np.ndarray:
        """Return the float64 array the compiled kernels take (indices ``P_*`` above).

        Beyond the robot's figures it holds the two grip caps ``P_CAP_L``, ``P_CAP_R``
        (1: no cap), which fault injection lowers.
        """
        out = np.empty(N_PACKED)
        out[P_B] = self.b
        out[P_D] = self.d
        out[P_R] = self.r
        out[P_MC] = self.m_c
        out[P_M] = self.m
        out[P_I] = self.I
        out[P_IW] = self.I_w
        out[P_FRICTION] = self.wheel_friction
        # Grip caps: rho_l = min(rho(x_l, y_l), cap_l), likewise right. 1 leaves the road's
        # factor as it is; antislip.loops.faults lowers one to inject a sudden loss of grip.
        out[P_CAP_L] = 1.0
        out[P_CAP_R] = 1.0
        return out

    def to_dict(self) -> dict[str, float]:
        """All fields as a plain dict (for JSON)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> VehicleParams:
        """Build from a dict, rejecting unknown keys by name."""
        _validate.only_known_keys("vehicle parameter", data, (f.name for f in fields(cls)))
        return cls(**data)  # type: ignore[arg-type]


#: Slip-variant name -> the integer the kernels take (the names are :class:`Variant`'s).
VARIANTS: dict[str, int] = {v.value: v.code for v in Variant}


def variant_code(variant: str) -> int:
    """Map a slip-variant name to the integer the kernels take."""
    try:
        return Variant(variant).code
    except (ValueError, TypeError):
        raise AntislipInputError(
            f"unknown slip variant {variant!r}; allowed: {', '.join(VARIANTS)}"
        ) from None
