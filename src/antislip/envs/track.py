"""``antislip/Track-v0``: the paper's path (or a scenario's), the posture controller in the loop.

The cascade of Section 4 with the agent as the velocity controller: at each instant the
fuzzy posture controller (:func:`~antislip.control.posture.posture_command`, the loop's
step 1) turns the posture error into the commands (v_d, omega_d); the agent observes
(v, omega, v_d, omega_d, e_x, e_y) (and, under ``tyre``, the wheel spin speeds) and
chooses the torques; the plant advances through the loop's own compiled step.

Reward: ``-(U + w_dist d^2)`` with U of eq. (22) at the new state against the new commands
and d [m] the distance from the axle centre to the extended path. An episode is the
path's duration plus ``track.extra_time``, as the CLI's ``antislip track`` run (2,186 steps
with the defaults), ending early if the state leaves the physical regime. Actions are
scaled as in Velocity-v0 (:mod:`antislip.envs.velocity`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from antislip import _validate
from antislip.control.posture import posture_rule_base
from antislip.envs.kernel import track_observe, track_step
from antislip.envs.setup import (
    action_torques,
    checked_render_mode,
    disturbance_rows,
    env_setup,
    loop_arrays,
)
from antislip.errors import AntislipInputError
from antislip.loops.runner import initial_plant_state
from antislip.model.integrate import OMEGA_BOUND, TYRE, V_BOUND, WHEEL_BOUND

#: Bound on the observed position errors e_x, e_y [m] (the observation space's).
ERROR_BOUND = 1e3


class TrackEnv(gym.Env[np.ndarray, np.ndarray]):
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
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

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
    ) -> None:
        self.setup = env_setup("track", scenario, variant, road, overrides)
        self.episode_steps = self.setup.track_steps
        self.w_dist = _validate.in_range("w_dist", w_dist, 0.0, 1e6, lo_open=False)
        self.tau_max = _validate.positive(
            "tau_max", self.setup.tau_max if tau_max is None else tau_max
        )
        self.render_mode = checked_render_mode(render_mode)
        self.normalize_actions = bool(normalize_actions)
        pc = self.setup.plant
        self._p, self._p_lost, self._faults, self._field, self._variant = loop_arrays(self.setup)
        self._path = self.setup.path.packed()
        self._posture = self.setup.posture.packed()
        self._prb = posture_rule_base().arrays
        self._dist = disturbance_rows(pc, self.episode_steps)
        bound = self.tau_max if not self.normalize_actions else 1.0
        self.action_space = spaces.Box(-bound, bound, shape=(2,), dtype=np.float64)
        hi = [V_BOUND, OMEGA_BOUND, V_BOUND, OMEGA_BOUND, ERROR_BOUND, ERROR_BOUND]
        if self._variant == TYRE:
            hi += [WHEEL_BOUND, WHEEL_BOUND]
        self.observation_space = spaces.Box(-np.array(hi), np.array(hi), dtype=np.float64)
        self.action_bound = bound
        self.observation_bound = np.array(hi)
        self._obs = np.zeros(len(hi))
        self._s = initial_plant_state(None, pc)
        self._k = 0
        self._ended = False
        self._trail: list[tuple[float, float, float]] = []

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at rest at the path's start pose (the CLI's initial state: the origin)."""
        super().reset(seed=seed)
        self._s = initial_plant_state(None, self.setup.plant)
        self._k = 0
        self._ended = False
        self._trail = [(self._s[0], self._s[1], self._s[2])]
        track_observe(self._s, 0.0, self._path, self._posture, self._prb, self._variant, self._obs)
        return self._observation(), {"step": 0, "distance": 0.0}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold the torques of ``action`` over one sampling interval (module docstring)."""
        if self._ended:
            raise AntislipInputError("the episode has ended (terminated or truncated): reset()")
        tl, tr = action_torques(action, self.action_bound, self.tau_max, self.normalize_actions)
        k = self._k
        hv, hw = (self._dist[k, 0], self._dist[k, 1]) if self._dist.shape[0] else (0.0, 0.0)
        pc = self.setup.plant
        reward, bad, d, tl, tr = track_step(
            self._s, tl, tr, k * pc.T, (k + 1) * pc.T,
            self._faults, self._p,
            self._p_lost, hv, hw, self._variant, self._field, pc.T, pc.substeps, self._path,
            self._posture, self._prb, self.setup.sigma_v, self.setup.sigma_omega, self.w_dist,
            self._obs,
        )  # fmt: skip
        self._k = k + 1
        if self.render_mode is not None:
            self._trail.append((self._s[0], self._s[1], self._s[2]))
        truncated = self._k >= self.episode_steps and not bad
        reward = float(reward) if np.isfinite(reward) else -1e6
        info = {"step": self._k, "distance": float(d), "tau_l": tl, "tau_r": tr}
        self._ended = bool(bad) or truncated
        return self._observation(), reward, bool(bad), truncated, info

    def render(self) -> np.ndarray | None:
        """The robot, its trail and the reference path over the surface map (``rgb_array``)."""
        if self.render_mode is None:
            return None
        from antislip.envs.render import render_robot

        return render_robot(
            self.setup.plant.road, self._trail, self.setup.plant.params.b, path=self.setup.path
        )

    @property
    def state(self) -> np.ndarray:
        """The whole plant state now (a copy)."""
        return self._s.copy()

    def _observation(self) -> np.ndarray:
        hi = self.observation_bound
        return np.clip(np.nan_to_num(self._obs, nan=0.0), -hi, hi)


__all__ = ["ERROR_BOUND", "TrackEnv"]
