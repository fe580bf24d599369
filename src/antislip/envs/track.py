"""``antislip/Track-v0``: the paper's path (or a scenario's), the posture controller in the loop.

The cascade of Section 4 with the agent as the velocity controller: at each instant the
fuzzy posture controller ([`posture_command`][antislip.control.posture.posture_command], the loop's
step 1) turns the posture error into the commands (v_d, omega_d); the agent observes
(v, omega, v_d, omega_d, e_x, e_y) (and, under ``tyre``, the wheel spin speeds) and
chooses the torques; the plant advances through the loop's own compiled step.

Reward: ``-(U + w_dist d^2)`` with U of eq. (22) at the new state against the new commands
and d [m] the distance from the axle centre to the extended path. An episode is the
path's duration plus ``track.extra_time``, as the CLI's ``antislip track`` run (2,186 steps
with the defaults), ending early if the state leaves the physical regime. Actions are
scaled, and the spaces are float32 by default, as in Velocity-v0 ([`antislip.envs.velocity`][]).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from antislip import _validate
from antislip.control.posture import posture_rule_base
from antislip.envs.base import MAX_EPISODE_STEPS, PlantEnv
from antislip.envs.env_steps import TrackArgs, track_observe, track_step
from antislip.envs.setup import env_setup
from antislip.errors import AntislipInputError
from antislip.model.integrate import OMEGA_BOUND, TYRE, V_BOUND, WHEEL_BOUND

#: Bound on the observed position errors e_x, e_y [m] (the observation space's).
ERROR_BOUND = 1e3


class TrackEnv(PlantEnv):
    """Path tracking through the posture controller (``antislip/Track-v0``).

    Parameters
    ----------
    scenario : str or path-like, optional
        A scenario file of kind ``track``: robot, plant, road, path, posture controller,
        extra time, faults, and ``controller.dhp``'s utility weights and torque limit.
    variant, road : str, optional
        Slip variant and road laid over the scenario (the paper's road1 by default).
    overrides : Mapping, optional
        Further scenario keys (``{"path.speed": 0.8}``).
    w_dist : float
        Weight of the squared path distance in the reward [1/m^2].
    normalize_actions : bool
        Actions in [-1, 1] scaled by ``tau_max`` (True) or torques in [-tau_max, tau_max].
    tau_max : float, optional
        Torque bound [N m]; ``controller.dhp.torque_limit`` (30) by default.
    render_mode : {"rgb_array"}, optional
        ``render()`` returns the robot and the path over the surface map.
    dtype : {numpy.float32, numpy.float64}
        The observation and action spaces' dtype (float32 by default); the plant and the
        reward are float64 either way ([`antislip.envs.base`][]).
    """

    def __init__(
        self,
        scenario: str | os.PathLike[str] | None = None,
        *,
        variant: str | None = None,
        road: str | None = None,
        overrides: Mapping[str, Any] | None = None,
        w_dist: float = 1.0,
        normalize_actions: bool = True,
        tau_max: float | None = None,
        render_mode: str | None = None,
        dtype: Any = np.float32,
    ) -> None:
        setup = env_setup("track", scenario, variant, road, overrides)
        steps = setup.track_steps
        if steps > MAX_EPISODE_STEPS:
            raise AntislipInputError(
                f"a Track-v0 episode of {steps} steps (path duration + extra_time over T) is "
                f"longer than {MAX_EPISODE_STEPS}: shorten the path or extra_time"
            )
        self.w_dist = _validate.in_range("w_dist", w_dist, 0.0, 1e6, lo_open=False)
        hi = [V_BOUND, OMEGA_BOUND, V_BOUND, OMEGA_BOUND, ERROR_BOUND, ERROR_BOUND]
        if setup.plant.variant_code == TYRE:
            hi += [WHEEL_BOUND, WHEEL_BOUND]
        self._init_plant(setup, steps, tau_max, normalize_actions, render_mode, hi, dtype)
        self._path = self.setup.path.packed()
        self._posture = self.setup.posture.packed()
        self._prb = posture_rule_base().arrays
        self.track_args = TrackArgs(
            self.env_args, self._path, self._posture, self._prb, self.w_dist
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at rest at the path's start pose (the CLI's initial state: the origin)."""
        super().reset(seed=seed)
        self._start_episode()
        track_observe(self._s, 0.0, self._path, self._posture, self._prb, self._variant, self._obs)
        return self._observation(), {"step": 0, "distance": 0.0}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold the torques of ``action`` over one sampling interval (module docstring)."""
        torques, k, load = self._begin_step(action)
        T = self.setup.plant.T
        reward, bad, d, tl, tr = track_step(
            self._s, torques, k * T, (k + 1) * T, load, self.track_args, self._obs
        )
        reward, terminated, truncated = self._end_step(reward, bad)
        info = {"step": self._k, "distance": float(d), "tau_l": tl, "tau_r": tr}
        return self._observation(), reward, terminated, truncated, info

    def _render_extras(self) -> dict[str, Any]:
        return {"path": self.setup.path}


__all__ = ["ERROR_BOUND", "TrackEnv"]
