"""N Velocity-v0 robots stepped in one compiled call: a ``gymnasium.vector.VectorEnv``.

[`VelocityVectorEnv`][] holds the states of N robots on the same plant and road in one
array and steps them all in one compiled call, [`antislip.envs.env_steps.vector_step`][], a
``prange`` loop over the robots (below ``PARALLEL_FROM`` robots the same loop on one core,
`vector_step_serial`), each through the same compiled step as one
[`VelocityEnv`][antislip.envs.velocity.VelocityEnv] (so robot i equals a single environment reset
with robot i's seed, bit for bit: a test checks it). Seeding follows Gymnasium's
``SyncVectorEnv``: ``reset(seed=s)`` seeds robot i with ``s + i``; a list gives one seed a
robot. Autoreset is Gymnasium's default ``NEXT_STEP`` mode: the step after a robot's episode
ended resets it and returns its first observation, with reward 0.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from antislip import _validate
from antislip.envs.base import observation_array
from antislip.envs.env_steps import Robots, observe, vector_step, vector_step_serial
from antislip.envs.setup import action_array
from antislip.envs.velocity import EPISODE_STEPS, VelocityEnv
from antislip.errors import AntislipInputError
from antislip.loops.runner import initial_plant_state

#: From this many robots on, a step runs over the cores (``prange``); below, on one core,
#: where waking the worker threads costs more than the robots' steps (bench/envs.py).
PARALLEL_FROM = 32
#: Most robots in one vector environment (``docs/limits.md``).
MAX_NUM_ENVS = 2**20
#: Memory a robot holds: its commands (16 bytes a step), and its state, observation and
#: step counters [bytes] (the budget check of ``__init__``).
BYTES_PER_ROBOT_STEP = 16
BYTES_PER_ROBOT = 512


class VelocityVectorEnv(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """``num_envs`` Velocity-v0 robots in one compiled call (``gymnasium.make_vec``).

    Parameters
    ----------
    num_envs : int
        Number of robots N.
    scenario, variant, road, overrides, schedule, episode_steps, start_step : optional
        As `VelocityEnv` takes them; every robot gets the same.
    normalize_actions, tau_max, hold, v_amp, omega_amp, commands, dtype : optional
        As [`VelocityEnv`][antislip.envs.velocity.VelocityEnv] takes them (the batched
        spaces are float32 by default; rewards are float64).
    render_mode : None
        Not supported (a vector of robots is not drawn); anything else is refused.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | os.PathLike[str] | None = None,
        *,
        variant: str | None = None,
        road: str | None = None,
        overrides: Mapping[str, Any] | None = None,
        schedule: str = "scenario",
        episode_steps: int = EPISODE_STEPS,
        start_step: int = 0,
        normalize_actions: bool = True,
        tau_max: float | None = None,
        hold: float = 2.0,
        v_amp: float = 1.0,
        omega_amp: float = 1.0,
        commands: np.ndarray | None = None,
        render_mode: str | None = None,
        dtype: Any = np.float32,
    ) -> None:
        if render_mode is not None:
            raise AntislipInputError("VelocityVectorEnv does not render; use VelocityEnv")
        self.num_envs = _validate.integer("num_envs", num_envs, 1, MAX_NUM_ENVS)
        # One single environment holds the resolved setup, spaces and schedule.
        self.template = VelocityEnv(
            scenario, variant=variant, road=road, overrides=overrides, schedule=schedule,
            episode_steps=episode_steps, start_step=start_step,
            normalize_actions=normalize_actions, tau_max=tau_max, hold=hold, v_amp=v_amp,
            omega_amp=omega_amp, commands=commands, dtype=dtype,
        )  # fmt: skip
        t = self.template
        self.setup = t.setup
        self.episode_steps = t.episode_steps
        self.single_observation_space = t.observation_space
        self.single_action_space = t.action_space
        self.observation_space = batch_space(t.observation_space, self.num_envs)
        self.action_space = batch_space(t.action_space, self.num_envs)
        self.render_mode = None
        n, size = self.num_envs, t.state.size
        _validate.check_budget(
            f"VelocityVectorEnv({n}) of {self.episode_steps}-step episodes",
            n * (self.episode_steps + 1) * BYTES_PER_ROBOT_STEP + n * BYTES_PER_ROBOT,
            0.0,
            "give fewer environments or shorter episodes",
        )
        self.states = np.zeros((n, size))
        self._steps = np.zeros(n, dtype=np.int64)
        self._commands = np.zeros((n, self.episode_steps + 1, 2))
        d = t._dist
        self._disturbance = np.broadcast_to(d, (n, *d.shape)) if d.shape[0] else np.zeros((n, 0, 2))
        self._obs = np.zeros((n, t.observation_bound.size))
        self._rewards = np.zeros(n)
        self._diverged = np.zeros(n, dtype=np.bool_)
        self._done = np.zeros(n, dtype=np.bool_)
        self._rngs: list[np.random.Generator] = []

    def _reset_robot(self, i: int) -> None:
        t = self.template
        self.states[i] = initial_plant_state(None, t.setup.plant)
        self._steps[i] = 0
        self._commands[i] = t.schedule.draw(self._rngs[i])
        c = self._commands[i, 0]
        observe(self.states[i], c[0], c[1], t.env_args.plant.variant, self._obs[i])

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every robot; robot i is seeded with ``seed + i`` (or ``seed[i]``)."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise AntislipInputError(
                    f"reset got {len(seeds)} seeds for {self.num_envs} environments"
                )
        if seed is not None or not self._rngs:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        for i in range(self.num_envs):
            self._reset_robot(i)
        self._done[:] = False
        return self._observation(), {}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every robot with its action (N, 2) in one compiled call; autoreset NEXT_STEP."""
        t = self.template
        a = action_array(actions, (self.num_envs, 2), "actions")
        scale = t.tau_max if t.normalize_actions else 1.0
        torques = np.clip(a, -t.action_bound, t.action_bound) * scale
        restart = self._done.copy()
        for i in np.flatnonzero(restart):
            self._reset_robot(int(i))
        kernel = vector_step if self.num_envs >= PARALLEL_FROM else vector_step_serial
        robots = Robots(
            self.states, torques, self._steps, self._commands, self._disturbance, ~restart,
            self._obs, self._rewards, self._diverged,
        )  # fmt: skip
        kernel(robots, t.env_args)
        rewards = np.where(np.isfinite(self._rewards), self._rewards, -1e6)
        terminated = self._diverged & ~restart
        truncated = (self._steps >= self.episode_steps) & ~terminated & ~restart
        rewards[restart] = 0.0
        self._done = terminated | truncated
        return self._observation(), rewards, terminated, truncated, {}

    def _observation(self) -> np.ndarray:
        t = self.template
        return observation_array(self._obs, t.observation_bound, t.dtype)


__all__ = ["MAX_NUM_ENVS", "PARALLEL_FROM", "VelocityVectorEnv"]
