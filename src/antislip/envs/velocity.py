"""``antislip/Velocity-v0``: the velocity loop of Simulation 1 as a Gymnasium environment.

The agent is the velocity controller. It observes the measured velocities and the
commands, (v [m/s], omega [rad/s], v_d, omega_d), and under ``tyre`` also the wheel spin
speeds (phi_dot_l, phi_dot_r) [rad/s], and chooses the two wheel torques. The robot starts
at rest at the origin; an episode is ``episode_steps`` sampling intervals of T (1,000 steps
of 0.01 s = 10 s by default) and ends early (``terminated``) if the state leaves the
physical regime ([`state_diverged`][antislip.model.integrate.state_diverged]).

Action scaling: with ``normalize_actions`` (the default, as Stable-Baselines3 prefers) the
action space is [-1, 1]^2 and the torques are ``tau_max * a``; otherwise the action space
is [-tau_max, tau_max]^2 [N m]. Actions outside the space are clipped into it. Both spaces
are float32 (``dtype=np.float64`` for float64); the plant steps in float64 and the
observation is rounded to the space's dtype on the way out.

Reward: ``-U`` of eq. (22) at the new state against the commands in force there,
U = sigma_v (v - v_d)^2 + sigma_omega (omega - omega_d)^2 (sigma = 0.25 each, or the
scenario's ``controller.dhp`` weights).

Command schedules (``schedule``): ``"simulation1"``, the commands of Simulation 1
([`simulation1_commands`][antislip.experiments.learning.simulation1_commands]) from absolute step
``start_step``; ``"random"``, a random excitation drawn at each reset from the
environment's generator: piecewise-linear between levels, uniform in
[-v_amp, v_amp] x [-omega_amp, omega_amp], every ``hold`` seconds, from (0, 0) at t = 0;
``"scenario"`` (the default), the scenario's ``learn.commands`` (Simulation 1, or its CSV
held piecewise constant, as ``antislip learn`` reads it). A ``commands`` array (m, 2),
m >= ``episode_steps``, replaces the schedule (the last row is held past its end).

The plant steps through the loop's own compiled step ([`antislip.envs.env_steps`][]): an
episode with the torques of a CLI run replayed gives that run's states bit for bit.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from antislip import _validate
from antislip.config.reading import read_command_csv
from antislip.config.records import SIMULATION1_COMMANDS
from antislip.envs.base import MAX_EPISODE_STEPS, PlantEnv
from antislip.envs.env_steps import observe, velocity_step
from antislip.envs.setup import EnvSetup, env_setup
from antislip.errors import AntislipInputError
from antislip.experiments.learning import simulation1_commands
from antislip.model.integrate import OMEGA_BOUND, TYRE, V_BOUND, WHEEL_BOUND
from antislip.model.plant import stepped_torques

SCHEDULES = ("scenario", "simulation1", "random")
#: Longest hold of the random schedule [s] (``docs/limits.md``).
MAX_HOLD = 1e9
#: Default episode length [sampling intervals] (10 s at T = 0.01 s).
EPISODE_STEPS = 1000


def observation_bounds(n_extra: int, variant: int, command_bound: float = V_BOUND) -> np.ndarray:
    """Upper bounds of the observation: the model's divergence bounds (lower = minus these)."""
    hi = [V_BOUND, OMEGA_BOUND, command_bound, command_bound, *([command_bound] * n_extra)]
    if variant == TYRE:
        hi += [WHEEL_BOUND, WHEEL_BOUND]
    return np.array(hi)


def random_excitation(
    rng: np.random.Generator, n: int, T: float, hold: float, v_amp: float, omega_amp: float
) -> np.ndarray:
    """An (n, 2) random command schedule: linear between uniform levels every ``hold`` s.

    The first level is (0, 0), so a robot at rest starts on its command.
    """
    knots = int(np.ceil(n * T / hold)) + 2
    levels = rng.uniform(-1.0, 1.0, size=(knots, 2)) * np.array([v_amp, omega_amp])
    levels[0] = 0.0
    t = np.arange(n) * T
    tk = np.arange(knots) * hold
    return np.stack([np.interp(t, tk, levels[:, 0]), np.interp(t, tk, levels[:, 1])], axis=1)


class CommandSchedule:
    """The command schedule of a Velocity-v0 environment (see the module docstring)."""

    def __init__(
        self,
        setup: EnvSetup,
        schedule: str,
        n: int,
        start_step: int,
        hold: float,
        v_amp: float,
        omega_amp: float,
        commands: np.ndarray | None = None,
    ) -> None:
        if schedule not in SCHEDULES:
            raise AntislipInputError(
                f"schedule = {schedule!r} is not allowed; allowed: {', '.join(SCHEDULES)}"
            )
        self.kind = schedule
        self.n = n
        self.T = setup.plant.T
        self.hold = _validate.in_range("hold", hold, 0.0, MAX_HOLD, lo_open=True, unit="s")
        # The random schedule draws a level every `hold` seconds: bound their number as an
        # episode's steps are bounded (a hold of 1e-300 s asked for 1e300 of them).
        if schedule == "random" and n * self.T / self.hold > MAX_EPISODE_STEPS:
            raise AntislipInputError(
                f"hold = {self.hold:g} s draws more than {MAX_EPISODE_STEPS} levels in a "
                f"{n}-step episode; give hold >= {n * self.T / MAX_EPISODE_STEPS:.3g} s"
            )
        self.v_amp = _validate.in_range("v_amp", v_amp, 0.0, V_BOUND, lo_open=False)
        self.omega_amp = _validate.in_range("omega_amp", omega_amp, 0.0, OMEGA_BOUND, lo_open=False)
        self.start_step = _validate.integer("start_step", start_step, 0, 10**9)
        self._fixed: np.ndarray | None = None
        if commands is not None:
            c = _validate.finite_array("commands", commands, (2,))
            if c.ndim != 2 or c.shape[0] < n:
                raise AntislipInputError(
                    f"commands has shape {c.shape}; expected (m, 2) with m >= {n} (episode_steps)"
                )
            self._fixed = np.vstack([c, c[-1:]])[: n + 1]
        elif schedule == "simulation1" or (
            schedule == "scenario" and setup.commands == SIMULATION1_COMMANDS
        ):
            self._fixed = simulation1_commands(n + 1, self.T, self.start_step)
        elif schedule == "scenario":
            rows = read_command_csv(setup.commands)
            self._fixed = stepped_torques(rows, n + 1 + self.start_step, self.T)[self.start_step :]

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """The (n + 1, 2) commands of one episode (a copy), drawn from ``rng`` if random."""
        if self._fixed is not None:
            return self._fixed.copy()
        return random_excitation(rng, self.n + 1, self.T, self.hold, self.v_amp, self.omega_amp)


class VelocityEnv(PlantEnv):
    """Velocity tracking on a chosen road and slip variant (``antislip/Velocity-v0``).

    Parameters
    ----------
    scenario : str or path-like, optional
        A scenario file of kind ``learn`` or ``track``: robot, plant, road, faults and the
        utility weights and torque limit of ``controller.dhp``.
    variant, road : str, optional
        Slip variant and road name laid over the scenario (``"tyre"``, ``"surface:snow"``).
    overrides : Mapping, optional
        Further scenario keys (``{"plant.T": 0.005}``).
    schedule : {"scenario", "simulation1", "random"}
        The command schedule (module docstring).
    episode_steps : int
        Sampling intervals of an episode.
    start_step : int
        First absolute step of a fixed schedule (Simulation 1's commands from there).
    normalize_actions : bool
        Actions in [-1, 1] scaled by ``tau_max`` (True) or torques in [-tau_max, tau_max].
    tau_max : float, optional
        Torque bound [N m]; the scenario's ``controller.dhp.torque_limit`` (30) by default.
    hold, v_amp, omega_amp : float
        The random excitation: seconds between levels and the level bounds [m/s, rad/s].
    commands : numpy.ndarray, optional
        (m, 2) commands (v_d [m/s], omega_d [rad/s]) at steps 0, 1, ...: every episode's.
    render_mode : {"rgb_array"}, optional
        ``render()`` returns the robot over the surface map as an (H, W, 3) uint8 array.
    dtype : {numpy.float32, numpy.float64}
        The observation and action spaces' dtype (float32, Gymnasium's convention); the
        plant and the reward are float64 either way ([`antislip.envs.base`][]).
    """

    def __init__(
        self,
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
        setup = env_setup("learn", scenario, variant, road, overrides)
        n = _validate.integer("episode_steps", episode_steps, 1, MAX_EPISODE_STEPS)
        self.schedule = CommandSchedule(
            setup, schedule, n, start_step, hold, v_amp, omega_amp, commands
        )
        hi = observation_bounds(0, setup.plant.variant_code)
        self._init_plant(setup, n, tau_max, normalize_actions, render_mode, hi, dtype)
        self._commands = np.zeros((self.episode_steps + 1, 2))

    # -- the Gymnasium API ----------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode at rest at the origin; a random schedule is drawn from ``seed``."""
        super().reset(seed=seed)
        self._start_episode()
        self._commands = self.schedule.draw(self.np_random)
        observe(self._s, self._commands[0, 0], self._commands[0, 1], self._variant, self._obs)
        return self._observation(), self._info(np.nan, np.nan)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold the torques of ``action`` over one sampling interval; see the module docstring."""
        torques, k, load = self._begin_step(action)
        command = (self._commands[k + 1, 0], self._commands[k + 1, 1])
        t = k * self.setup.plant.T
        reward, bad, tl, tr = velocity_step(
            self._s, torques, t, load, command, self.env_args, self._obs
        )
        reward, terminated, truncated = self._end_step(reward, bad)
        return self._observation(), reward, terminated, truncated, self._info(tl, tr)

    # -- helpers --------------------------------------------------------------------------------
    @property
    def commands(self) -> np.ndarray:
        """The commands (v_d, omega_d) of this episode at steps 0 .. episode_steps (a copy)."""
        return self._commands.copy()

    def _info(self, tl: float, tr: float) -> dict[str, Any]:
        return {"step": self._k, "tau_l": tl, "tau_r": tr}


__all__ = ["EPISODE_STEPS", "SCHEDULES", "CommandSchedule", "VelocityEnv", "random_excitation"]
