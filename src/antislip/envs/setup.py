"""What an environment simulates, resolved from the same scenario files as the CLI.

[`env_setup`][] reads a scenario file (or none) through
[`antislip.app.resolve.load_scenario`][], with the environment's keyword arguments laid
over it as overrides (``variant`` -> ``plant.variant``, ``road`` -> ``road.name``), so a bad
key or value ends in the same one-line [`AntislipInputError`][antislip.errors.AntislipInputError] as
``antislip run`` gives. The result is a frozen [`EnvSetup`][].
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from antislip.config.loading import load_scenario
from antislip.config.records import SIMULATION1_COMMANDS
from antislip.control.dhp_controller import DHPSettings
from antislip.control.path import PathParams
from antislip.control.posture import PostureParams
from antislip.envs.env_steps import EnvArgs
from antislip.errors import AntislipInputError
from antislip.loops.faults import NO_FAULTS, Faults
from antislip.loops.runspec import plant_args, plant_disturbance, plant_rows
from antislip.model.plant import PlantConfig
from antislip.model.roads import FieldArrays


@dataclass(frozen=True)
class EnvSetup:
    """The plant, faults and task of an environment (resolved, every default filled in).

    Parameters
    ----------
    plant : PlantConfig
        Robot, slip variant, road, T, sub-steps, disturbance.
    faults : Faults
        Actuator and grip faults (sensor noise is refused: the observation is the state).
    sigma_v, sigma_omega : float
        Utility weights of eq. (22) (the scenario's ``controller.dhp``; 0.25 each).
    tau_max : float
        Largest torque magnitude an action gives [N m] (``controller.dhp.torque_limit``).
    commands : str
        ``"simulation1"`` or the command CSV of a ``learn`` scenario.
    path, posture : PathParams, PostureParams
        The reference path and posture controller (a ``track`` scenario's, or the paper's).
    extra_time : float
        Time simulated after the reference stops [s] (Track-v0's episode).
    seed : int
        The scenario's seed (the default seed of the first ``reset``).
    """

    plant: PlantConfig
    faults: Faults = NO_FAULTS
    sigma_v: float = 0.25
    sigma_omega: float = 0.25
    tau_max: float = 30.0
    commands: str = SIMULATION1_COMMANDS
    path: PathParams = PathParams()
    posture: PostureParams = PostureParams()
    extra_time: float = 2.0
    seed: int = 0

    @property
    def track_steps(self) -> int:
        """Sampling intervals of a Track-v0 episode: the path's duration plus extra time."""
        return int(math.ceil((self.path.duration + self.extra_time) / self.plant.T))


def env_setup(
    kind: str,
    scenario: str | os.PathLike[str] | None = None,
    variant: str | None = None,
    road: str | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> EnvSetup:
    """Resolve an environment's setup: ``kind`` "learn" (Velocity-v0) or "track" (Track-v0).

    Parameters
    ----------
    kind : {"learn", "track"}
        The scenario kind an environment stands for when no file is given.
    scenario : str or path-like, optional
        A scenario file (TOML) of kind ``learn`` or ``track`` (Track-v0: ``track``).
    variant, road : str, optional
        Slip variant (``paper``, ``traction``, ``tyre``) and road name (``road1``,
        ``constant:0.3``, ``surface:snow``, ...), laid over the file.
    overrides : Mapping, optional
        Further dotted key paths (``"plant.T"``, ``"vehicle.m_c"``), as ``--set`` takes.

    Raises
    ------
    AntislipInputError
        A bad file, key or value (one line), or a scenario of a kind the environment cannot
        run.
    """
    if overrides is not None and not isinstance(overrides, Mapping):
        kind_of = type(overrides).__name__
        raise AntislipInputError(f"overrides must be a mapping of dotted keys, not a {kind_of}")
    bad = [k for k in (overrides or {}) if not isinstance(k, str)]
    if bad:
        raise AntislipInputError(f"overrides key {bad[0]!r} is not a string (a dotted key path)")
    over: dict[str, Any] = dict(overrides or {})
    if scenario is None:
        over.setdefault("kind", kind)
    if variant is not None:
        over["plant.variant"] = variant
    if road is not None:
        over["road.name"] = road
    scn = load_scenario(scenario, over)
    allowed = ("learn", "track") if kind == "learn" else ("track",)
    if scn.kind not in allowed:
        where = f"{os.fspath(scenario)}: " if scenario is not None else ""
        raise AntislipInputError(
            f"{where}kind = {scn.kind!r}: this environment runs a scenario of kind "
            + " or ".join(repr(k) for k in allowed)
        )
    if scn.faults.noise_v > 0.0 or scn.faults.noise_omega > 0.0 or scn.faults.noise_wheel > 0.0:
        raise AntislipInputError(
            "faults.noise_v, noise_omega, noise_wheel: the environments observe the true state; "
            "add observation noise with a Gymnasium wrapper instead"
        )
    dhp = scn.controller.dhp if scn.controller is not None else DHPSettings()
    return EnvSetup(
        plant=scn.plant_config(),
        faults=scn.faults,
        sigma_v=dhp.sigma_v,
        sigma_omega=dhp.sigma_omega,
        tau_max=dhp.torque_limit,
        commands=scn.learn.commands if scn.learn is not None else SIMULATION1_COMMANDS,
        path=scn.path or PathParams(),
        posture=scn.posture or PostureParams(),
        extra_time=scn.extra_time,
        seed=scn.seed,
    )


def disturbance_rows(plant: PlantConfig, n: int) -> np.ndarray:
    """The plant's seeded disturbance for ``n`` intervals, (n, 2); (0, 2) when there is none.

    The same samples a closed-loop run gets ([`antislip.loops.runspec.plant_disturbance`][]).
    """
    return plant_disturbance(plant, 0, n)


class LoopArrays(NamedTuple):
    """What the compiled step reads of a setup: packed plant parameters (before and after a
    grip loss), packed faults, the road's arrays and the slip variant's code."""

    params: np.ndarray
    params_lost: np.ndarray
    faults: np.ndarray
    field: FieldArrays
    variant: int


def env_args(setup: EnvSetup) -> EnvArgs:
    """The bundle an environment hands to its compiled step, from ``setup``: the plant packed
    by the loop's own packer ([`antislip.loops.runspec.plant_rows`][]), the faults, the
    utility weights."""
    rows = plant_rows([setup.plant], [setup.faults])
    return EnvArgs(plant_args(rows, 0), setup.faults.packed(), setup.sigma_v, setup.sigma_omega)


def loop_arrays(setup: EnvSetup) -> LoopArrays:
    """The arrays an environment's compiled step reads, from ``setup`` (as [`env_args`][])."""
    a = env_args(setup)
    return LoopArrays(a.plant.params, a.plant.params_lost, a.faults, a.plant.field, a.plant.variant)


def action_array(action: Any, shape: tuple[int, ...], what: str = "action") -> np.ndarray:
    """``action`` as a float64 array of ``shape``: real numbers only, all finite.

    A string, bytes, a mapping, an object, a complex number or a ragged sequence is refused
    in one line (numpy would turn ``"1"`` into 1.0, or fail with its own error).
    """
    if isinstance(action, str | bytes | Mapping):
        raise AntislipInputError(f"{what} must be {shape} numbers, not a {type(action).__name__}")
    try:
        raw = np.asarray(action)
    except (TypeError, ValueError, OverflowError):  # ragged, or a failing __array__
        raise AntislipInputError(f"{what} must be {shape} numbers") from None
    if raw.dtype.kind not in "biuf":
        raise AntislipInputError(f"{what} must be {shape} real numbers, not of dtype {raw.dtype}")
    a = raw.astype(np.float64)
    if len(shape) == 1:  # one robot's action: any array of two numbers ((2,), (1, 2), ...)
        a = a.reshape(-1)
    if a.shape != shape:
        raise AntislipInputError(f"{what} has shape {raw.shape}; expected {shape}")
    if not np.all(np.isfinite(a)):
        raise AntislipInputError(
            f"{what} {a.tolist()} is not finite"
            if a.size <= 8
            else f"{what} hold a value that is not finite"
        )
    return a


def action_torques(
    action: Any, bound: float, tau_max: float, normalized: bool
) -> tuple[float, float]:
    """The (tau_l, tau_r) [N m] an action asks for: checked (two finite real numbers),
    clipped into ``[-bound, bound]`` and, for a normalised action, scaled by ``tau_max``."""
    scale = tau_max if normalized else 1.0
    if type(action) is np.ndarray and action.shape == (2,) and action.dtype.kind == "f":
        # The common case without the checks' array round trips (the same numbers).
        a0, a1 = float(action[0]), float(action[1])
        if math.isfinite(a0) and math.isfinite(a1):
            return min(max(a0, -bound), bound) * scale, min(max(a1, -bound), bound) * scale
    a = np.clip(action_array(action, (2,)), -bound, bound)
    return float(a[0] * scale), float(a[1] * scale)


def checked_render_mode(render_mode: str | None) -> str | None:
    """``render_mode`` if it is None or ``"rgb_array"``; otherwise one line on what is allowed."""
    if render_mode is not None and render_mode != "rgb_array":
        raise AntislipInputError(f"render_mode = {render_mode!r}; allowed: 'rgb_array'")
    return render_mode


__all__ = [
    "EnvSetup",
    "action_array",
    "action_torques",
    "LoopArrays",
    "checked_render_mode",
    "disturbance_rows",
    "env_args",
    "env_setup",
    "loop_arrays",
]
