"""What the single-robot environments share: the plant, the action scaling, the episode.

[`PlantEnv`][] holds a resolved [`EnvSetup`][antislip.envs.setup.EnvSetup], the bundle the
compiled step reads ([`env_args`][antislip.envs.setup.env_args]), the seeded disturbance of an
episode, the action space (normalised or in N m) and the observation bounds, and the
bookkeeping of an episode (plant state, step, end, trail for rendering). Velocity-v0
([`antislip.envs.velocity`][]) and Track-v0 ([`antislip.envs.track`][]) add their
observation and reward; each ``step`` is ``_begin_step`` -> its compiled kernel ->
``_end_step``.

Precision at the boundary: the observation and action spaces are float32 by default, the
convention of Gymnasium and Stable-Baselines3 (their policies compute in float32);
``dtype=np.float64`` gives float64 spaces. Inside, the plant, the reward and the state stay
float64 whatever the spaces' dtype: an observation is the float64 observation clipped into
its bounds and then rounded to the space's dtype ([`observation_array`][]), and an action of
any real dtype is converted to float64 before it is clipped and scaled (a float32 action
is exact in float64, so the torques a policy asks for reach the plant unchanged).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from antislip import _validate
from antislip.envs.env_steps import clipped_observation
from antislip.envs.setup import (
    EnvSetup,
    action_torques,
    checked_render_mode,
    disturbance_rows,
    env_args,
)
from antislip.errors import AntislipInputError
from antislip.loops.runspec import initial_plant_state

#: Longest episode [sampling intervals] (``docs/limits.md``): an episode's commands and
#: disturbance are held in memory, 32 bytes a step and robot (320 MB at this bound).
MAX_EPISODE_STEPS = 10**7
#: The reward an episode step gets when its own is not finite (the state has blown up).
BLOWN_UP_REWARD = -1e6
#: The dtypes the observation and action spaces may have (float32 by default).
SPACE_DTYPES = ("float32", "float64")


def space_dtype(dtype: Any) -> type[np.floating[Any]]:
    """``dtype`` (``np.float32``, ``"float64"``, ...) as the numpy scalar type of the spaces;
    anything but float32 or float64 is refused in one line."""
    try:
        dt = None if dtype is None or isinstance(dtype, bool) else np.dtype(dtype)
    except TypeError:
        dt = None
    if dt is None or dt.name not in SPACE_DTYPES:
        raise AntislipInputError(f"dtype = {dtype!r}; allowed: {', '.join(SPACE_DTYPES)}")
    return np.float32 if dt.name == "float32" else np.float64


def observation_array(obs: np.ndarray, bound: np.ndarray, dtype: type) -> np.ndarray:
    """The float64 observation ``obs`` as the space holds it: nan as 0, clipped into
    [-bound, bound] in float64 (one compiled call, the same bits as numpy's clip), then rounded
    to ``dtype`` (the bounds are exact in float32). ``obs`` is one robot's or one row per robot."""
    return clipped_observation(obs, bound).astype(dtype, copy=False)


class PlantEnv(gym.Env[np.ndarray, np.ndarray]):
    """Base of the single-robot environments (see the module docstring); not registered."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def _init_plant(
        self,
        setup: EnvSetup,
        episode_steps: int,
        tau_max: float | None,
        normalize_actions: bool,
        render_mode: str | None,
        observation_bound: Sequence[float] | np.ndarray,
        dtype: Any = np.float32,
    ) -> None:
        """Fill in what both environments hold, from the resolved ``setup``; ``dtype`` is the
        spaces' (module docstring)."""
        self.setup = setup
        self.episode_steps = episode_steps
        self.tau_max = _validate.positive("tau_max", setup.tau_max if tau_max is None else tau_max)
        self.render_mode = checked_render_mode(render_mode)
        self.normalize_actions = bool(normalize_actions)
        self.env_args = env_args(setup)
        self._variant = self.env_args.plant.variant
        self._dist = disturbance_rows(setup.plant, episode_steps)
        self.dtype = space_dtype(dtype)
        bound = self.tau_max if not self.normalize_actions else 1.0
        # The bounds rounded to the spaces' dtype first (a torque bound of 12.3 N m is not a
        # float32); the clipping inside uses the float64 bounds.
        a_hi = np.full(2, bound, dtype=self.dtype)
        self.action_space = spaces.Box(-a_hi, a_hi, dtype=self.dtype)
        hi = np.array(observation_bound, dtype=np.float64)
        o_hi = hi.astype(self.dtype)
        self.observation_space = spaces.Box(-o_hi, o_hi, dtype=self.dtype)
        self.action_bound = bound
        self.observation_bound = hi
        self._obs = np.zeros(hi.size)
        self._s = initial_plant_state(None, setup.plant)
        self._k = 0
        self._ended = False
        self._trail: list[tuple[float, float, float]] = []

    def _start_episode(self) -> None:
        """At rest at the origin, step 0, the trail at the start pose."""
        self._s = initial_plant_state(None, self.setup.plant)
        self._k = 0
        self._ended = False
        self._trail = [(self._s[0], self._s[1], self._s[2])]

    def torques(self, action: Any) -> tuple[float, float]:
        """The (tau_l, tau_r) [N m] an action asks for, clipped into the action space."""
        return action_torques(action, self.action_bound, self.tau_max, self.normalize_actions)

    def _begin_step(self, action: Any) -> tuple[tuple[float, float], int, tuple[float, float]]:
        """(torques, step k, disturbance (h_v, h_omega) held over it) for ``action``."""
        if self._ended:
            raise AntislipInputError("the episode has ended (terminated or truncated): reset()")
        torques = self.torques(action)
        k = self._k
        load = (self._dist[k, 0], self._dist[k, 1]) if self._dist.shape[0] else (0.0, 0.0)
        return torques, k, load

    def _end_step(self, reward: float, bad: bool) -> tuple[float, bool, bool]:
        """Advance the step count; (reward, terminated, truncated) as the API returns them."""
        self._k += 1
        if self.render_mode is not None:
            self._trail.append((self._s[0], self._s[1], self._s[2]))
        truncated = self._k >= self.episode_steps and not bad
        self._ended = bool(bad) or truncated
        return (float(reward) if np.isfinite(reward) else BLOWN_UP_REWARD), bool(bad), truncated

    def _render_extras(self) -> dict[str, Any]:
        """Further keyword arguments of [`render_robot`][antislip.envs.render.render_robot]."""
        return {}

    def render(self) -> np.ndarray | None:
        """The robot and its trail over the surface map, (H, W, 3) uint8 (``rgb_array``)."""
        if self.render_mode is None:
            return None
        from antislip.envs.render import render_robot

        pc = self.setup.plant
        return render_robot(pc.road, self._trail, pc.params.b, **self._render_extras())

    @property
    def state(self) -> np.ndarray:
        """The whole plant state now (a copy; `state_size` entries)."""
        return self._s.copy()

    def _observation(self) -> np.ndarray:
        return observation_array(self._obs, self.observation_bound, self.dtype)


__all__ = [
    "BLOWN_UP_REWARD",
    "MAX_EPISODE_STEPS",
    "SPACE_DTYPES",
    "PlantEnv",
    "observation_array",
    "space_dtype",
]
