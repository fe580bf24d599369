"""Pretraining the adaptive critic on commands that cover the operating envelope.

Simulation 1's commands (Section 4.1) only ever ask for omega_d in [1.449, 1.5] rad/s and a v_d
creeping from 0 to 1 m/s: a network trained on them alone is wrong wherever a path takes it
off that range (braking, driving straight, turning the other way). The excitation curriculum
here is a documented distribution of commands over the envelope a path asks of the robot:

* piecewise-constant targets held for a time uniform in ``hold`` [s], each drawn as
  ``v_d`` uniform in ``v_range`` [m/s] (negative values: reversing) and ``omega_d`` uniform
  in ``omega_range`` [rad/s] (both signs);
* with probability ``p_zero`` each, ``v_d = 0`` (standing, braking to a stop) and
  ``omega_d = 0`` (driving straight);
* the command moves from one target to the next at most at ``accel`` [m/s^2] and
  ``omega_accel`` [rad/s^2] (a path's posture controller asks for nothing steeper, and a
  step would only teach the network what saturated torques do).

It is seeded: the draws come from ``np.random.default_rng(SeedSequence(seed))``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass

import numpy as np

from antislip import _validate
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.control.dhp_settings import DEPLOY_PRETRAIN_STEPS
from antislip.errors import AntislipInputError
from antislip.experiments.learning import run_learning
from antislip.loops.faults import NO_FAULTS, Faults
from antislip.model.plant import PlantConfig
from antislip.result import RunResult


@dataclass(frozen=True)
class Curriculum:
    """The distribution of excitation commands (see the module docstring).

    Parameters
    ----------
    v_range : tuple of float
        Range of the target linear velocity [m/s].
    omega_range : tuple of float
        Range of the target angular velocity [rad/s].
    hold : tuple of float
        Range of the time a target is held [s].
    p_zero : float
        Probability of a zero target, for each of v_d and omega_d.
    accel, omega_accel : float
        Largest rates of change of the commands [m/s^2], [rad/s^2].
    """

    v_range: tuple[float, float] = (-1.0, 2.0)
    omega_range: tuple[float, float] = (-2.0, 2.0)
    hold: tuple[float, float] = (0.5, 3.0)
    p_zero: float = 0.2
    accel: float = 2.0
    omega_accel: float = 4.0

    def __post_init__(self) -> None:
        for name in ("v_range", "omega_range", "hold"):
            lo, hi = (
                _validate.finite(f"{name}[{i}]", x) for i, x in enumerate(getattr(self, name))
            )
            if not lo < hi:
                raise AntislipInputError(
                    f"{name} = ({lo}, {hi}): the low end must be below the high"
                )
            object.__setattr__(self, name, (lo, hi))
        if self.hold[0] <= 0.0:
            raise AntislipInputError(f"hold = {self.hold}: hold times must be positive")
        object.__setattr__(self, "p_zero", _validate.in_range("p_zero", self.p_zero, 0.0, 1.0))
        for name in ("accel", "omega_accel"):
            object.__setattr__(self, name, _validate.positive(name, getattr(self, name)))

    def to_dict(self) -> dict[str, object]:
        """All fields as a plain dict."""
        return asdict(self)


def excitation_commands(
    n: int, T: float = 0.01, seed: int = 0, curriculum: Curriculum | None = None
) -> np.ndarray:
    """``n`` x 2 commands (v_d [m/s], omega_d [rad/s]) drawn from ``curriculum``."""
    cur = curriculum or Curriculum()
    n = _validate.integer("steps", n, 1, _validate.MAX_RUN_STEPS)
    T = _validate.in_range("T", T, *_validate.T_RANGE, unit="s")
    rng = np.random.default_rng(np.random.SeedSequence(_validate.seed("seed", seed)))
    out = np.empty((n, 2))
    now = np.zeros(2)
    rates = np.array([cur.accel, cur.omega_accel]) * T
    k = 0
    while k < n:
        target = np.array([rng.uniform(*cur.v_range), rng.uniform(*cur.omega_range)])
        target[rng.uniform(size=2) < cur.p_zero] = 0.0
        length = max(1, round(rng.uniform(*cur.hold) / T))
        for _ in range(min(length, n - k)):
            now += np.clip(target - now, -rates, rates)
            out[k] = now
            k += 1
    return out


def pretrain(
    controller: DHPController,
    plant: PlantConfig,
    steps: int = DEPLOY_PRETRAIN_STEPS,
    seed: int = 0,
    curriculum: Curriculum | None = None,
    faults: Faults = NO_FAULTS,
) -> RunResult:
    """Learn on ``steps`` excitation commands (seed ``seed``) on ``plant``, measured through
    ``faults`` (the robot's sensor noise, say); ``controller``'s state is advanced in place.
    Returns the learning run (its status says if it diverged)."""
    cmd = excitation_commands(steps, plant.T, seed, curriculum)
    return run_learning(controller, cmd, plant, faults=faults)


def design_plant(plant: PlantConfig, variant: str) -> PlantConfig:
    """The plant a deploy critic pretrains on: ``plant``'s robot and sampling under
    ``variant``, on the ground its baseline was designed on (dry asphalt under ``tyre``, the
    no-slip road rho = 1 under the paper's readings)."""
    from antislip.model.roads import constant_field, surface_field

    ground = surface_field("dry") if variant == "tyre" else constant_field(1.0)
    return dataclasses.replace(plant, variant=variant, road=ground)


#: The slip-aware critic's pretraining (docs/adaptive-critic.md): stages of (surface, sensor
#: noise multiplier, share of the steps), each on one surface everywhere, with its own seeded
#: commands. Fixed a priori from the published surfaces and the noise range the issue asks
#: for (up to twice the robot's), not from any benchmark scenario: it starts and ends on dry
#: asphalt (the design plant) and passes through wet asphalt, snow and ice.
GRIP_STAGES: tuple[tuple[str, float, float], ...] = (
    ("dry", 1.0, 0.2),
    ("wet", 1.5, 0.15),
    ("snow", 2.0, 0.2),
    ("ice", 1.0, 0.2),
    ("snow", 0.5, 0.1),
    ("dry", 2.0, 0.15),
)


def pretrain_grip(
    controller: DHPController,
    plant: PlantConfig,
    steps: int = DEPLOY_PRETRAIN_STEPS,
    seed: int = 0,
    faults: Faults = NO_FAULTS,
    stages: tuple[tuple[str, float, float], ...] = GRIP_STAGES,
) -> RunResult:
    """Learn on the excitation curriculum over ``stages`` of ground and noise: stage i runs
    ``share * steps`` steps on its surface everywhere, with ``faults``' sensor noise times
    its multiplier (noise seed ``faults.noise_seed + i``) and commands of seed ``seed + i``.
    ``controller``'s state is advanced in place. Returns the last stage's run, or the first
    one that did not end ``ok``."""
    from antislip.model.roads import surface_field

    run: RunResult | None = None
    for i, (surface, noise, share) in enumerate(stages):
        n = max(1, round(share * steps))
        stage_faults = dataclasses.replace(
            faults,
            noise_v=faults.noise_v * noise,
            noise_omega=faults.noise_omega * noise,
            noise_wheel=faults.noise_wheel * noise,
            noise_seed=faults.noise_seed + i,
        )
        ground = dataclasses.replace(plant, variant="tyre", road=surface_field(surface))
        run = pretrain(controller, ground, n, seed + i, None, stage_faults)
        if run.status != "ok":
            return run
    assert run is not None
    return run


def pretrained_deploy(
    settings: DHPSettings,
    plant: PlantConfig,
    variant: str,
    steps: int = DEPLOY_PRETRAIN_STEPS,
    seed: int = 0,
    faults: Faults = NO_FAULTS,
) -> tuple[DHPController, RunResult]:
    """A deploy critic with weights from ``seed``, pretrained for ``steps`` on the excitation
    curriculum (seed ``seed``) on [`design_plant`][], through ``faults``; the slip-aware
    critic (``wheels = "slip"``) on the tyre plant over ``GRIP_STAGES`` instead
    ([`pretrain_grip`][])."""
    ctrl = DHPController(settings, plant.params, plant.T, seed)
    if settings.wheels == "slip" and variant == "tyre":
        return ctrl, pretrain_grip(ctrl, plant, steps, seed, faults)
    return ctrl, pretrain(ctrl, design_plant(plant, variant), steps, seed, None, faults)


__all__ = [
    "DEPLOY_PRETRAIN_STEPS",
    "GRIP_STAGES",
    "Curriculum",
    "design_plant",
    "excitation_commands",
    "pretrain",
    "pretrain_grip",
    "pretrained_deploy",
]
