"""The ``[plant]`` and ``[output]`` tables of a scenario, their keys declared once.

[`PlantSpec`][] holds the simulated plant's keys (slip variant, sampling interval, RK4
sub-steps, disturbance) with the defaults of [`PlantConfig`][antislip.model.plant.PlantConfig];
[`OutputSpec`][] the output folder. Each field is a key ([`antislip.config.keys.key`][]):
the reader, the writer of the resolved ``scenario.toml``, the command-line flags and
``--set`` come from these declarations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from antislip.config.checks import bad, to_floats, to_path_text
from antislip.config.keys import key
from antislip.limits import MAX_SUBSTEPS
from antislip.model.plant import PlantConfig
from antislip.names import VARIANTS

_PLANT = PlantConfig()


def _disturbance(key_path: str, value: object) -> tuple[float, float]:
    """Two bounds, each a finite number >= 0."""
    a, b = to_floats(key_path, value, 2)
    for i, d in enumerate((a, b)):
        if d < 0.0:
            raise bad(f"{key_path}[{i}]", d, "must be a number >= 0")
    return a, b


@dataclass(frozen=True)
class PlantSpec:
    """The ``[plant]`` table: how the robot is simulated (defaults: `PlantConfig`'s).

    Parameters
    ----------
    variant : str
        Slip model: ``paper``, ``traction`` or ``tyre``.
    T : float
        Sampling interval [s], in (0, 1].
    substeps : int
        RK4 sub-steps per interval.
    disturbance : tuple of float
        Bounds (a_v [N], a_omega [N m]) of a seeded uniform disturbance; (0, 0): none.
    disturbance_seed : int
        Seed of the disturbance.
    """

    variant: str = key(_PLANT.variant, kind="str", choices=VARIANTS,
                       help="slip model: paper, traction or tyre", flag="--variant")  # fmt: skip
    T: float = key(_PLANT.T, kind="float", lo=0.0, hi=1.0, unit="s", help="sampling interval",
                   flag="--T")  # fmt: skip
    substeps: int = key(_PLANT.substeps, kind="int", lo=1, hi=MAX_SUBSTEPS,
                        help="RK4 sub-steps per interval", flag="--substeps")  # fmt: skip
    disturbance: tuple[float, float] = key(
        _PLANT.disturbance, kind="floats", n=2, conv=_disturbance, unit="N, N m",
        help="bounds of a seeded uniform disturbance", flag="--disturbance",
        metavar="A_V,A_OMEGA",
    )  # fmt: skip
    disturbance_seed: int = key(_PLANT.seed, kind="int", help="seed of the disturbance",
                                flag="--disturbance-seed")  # fmt: skip

    def config_values(self) -> dict[str, Any]:
        """Its values as [`PlantConfig`][antislip.model.plant.PlantConfig]'s keyword arguments
        (besides the robot and the road)."""
        return {
            "variant": self.variant,
            "T": self.T,
            "substeps": self.substeps,
            "disturbance": self.disturbance,
            "seed": self.disturbance_seed,
        }


@dataclass(frozen=True)
class OutputSpec:
    """The ``[output]`` table: where the results go (the default depends on the kind)."""

    folder: str = key("out", kind="str", conv=to_path_text, help="output folder")


__all__ = ["OutputSpec", "PlantSpec"]
