"""Compiled per-step kernels of the Gymnasium environments: the loop's own plant step.

An environment step is step 4 of the closed loop ([`antislip.loops.kernel`][]) with the
torques given by the agent instead of a velocity controller: the torques pass the actuator
faults and the plant advances by T with them held, through the same compiled
[`antislip.loops.step.apply_torques`][] (and so [`plant_step`][antislip.model.integrate.plant_step])
the CLI runs. Nothing here integrates the physics a second time; these kernels only read the
state after the step into an observation and a reward, in one compiled call per step (or, in
[`vector_step`][], one call for N robots with ``prange``).

The reward is minus the utility U(t) of eq. (22) at the new state, against the commands in
force there (the commands the new observation shows), so it is a function of the returned
observation alone; [`track_step`][] adds the squared distance to the path.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from antislip.control.dhp import utility
from antislip.control.fuzzy import RuleBaseArrays
from antislip.control.posture import posture_command
from antislip.loops.kernel import PlantArgs
from antislip.loops.step import apply_torques, distance_to_path
from antislip.model.integrate import state_diverged, state_size_code
from antislip.model.tyre import I_WL, I_WR

#: Observation entries of Velocity-v0: v [m/s], omega [rad/s], v_d, omega_d; then, under
#: ``tyre``, the wheel spin speeds phi_dot_l, phi_dot_r [rad/s].
O_V, O_OMEGA, O_VD, O_WD, O_WL, O_WR = range(6)
#: Track-v0 adds the posture controller's position error (e_x, e_y) [m] after the commands.
O_EX, O_EY = 4, 5


class EnvArgs(NamedTuple):
    """What an environment's step reads besides the state: the plant (the loop's
    [`PlantArgs`][antislip.loops.kernel.PlantArgs]), the packed faults and the utility weights
    of eq. (22)."""

    plant: PlantArgs
    faults: np.ndarray
    sigma_v: float
    sigma_w: float


class TrackArgs(NamedTuple):
    """Track-v0's step: [`EnvArgs`][], the path and posture controller, the distance weight."""

    env: EnvArgs
    path: np.ndarray
    posture: np.ndarray
    posture_rule_base: RuleBaseArrays
    w_dist: float


class Robots(NamedTuple):
    """The N robots of a vector environment (row i: robot i; see [`vector_step`][])."""

    states: np.ndarray
    torques: np.ndarray
    steps: np.ndarray
    commands: np.ndarray
    disturbance: np.ndarray
    active: np.ndarray
    obs: np.ndarray
    rewards: np.ndarray
    diverged: np.ndarray


@njit(cache=True)
def observe(s: np.ndarray, vd: float, wd: float, variant: int, obs: np.ndarray) -> None:
    """Write (v, omega, v_d, omega_d[, phi_dot_l, phi_dot_r]) of state ``s`` into ``obs``."""
    obs[O_V] = s[3]
    obs[O_OMEGA] = s[4]
    obs[O_VD] = vd
    obs[O_WD] = wd
    if obs.shape[0] > 4 and state_size_code(variant) > 5:
        obs[O_WL] = s[I_WL]
        obs[O_WR] = s[I_WR]


@njit(cache=True)
def clipped_observation(obs: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A copy of ``obs`` (one robot's, or one row per robot) with NaN as 0 and every entry
    clipped into ``[-hi, hi]`` along its last axis (infinities to the bounds):
    ``np.clip(np.nan_to_num(obs, nan=0.0), -hi, hi)`` in one compiled call."""
    big = np.finfo(np.float64).max  # where nan_to_num puts an infinity
    flat = np.ascontiguousarray(obs).reshape(-1)
    out = np.empty_like(flat)
    n = hi.shape[0]
    for i in range(flat.shape[0]):
        x = flat[i]
        if np.isnan(x):
            x = 0.0
        elif np.isinf(x):
            x = big if x > 0.0 else -big
        h = hi[i % n]
        out[i] = min(max(x, -h), h)
    return out.reshape(obs.shape)


@njit(cache=True)
def plant_env_step(
    s: np.ndarray, torques: tuple[float, float], t: float, load: tuple[float, float],
    plant: PlantArgs, faults: np.ndarray,
) -> tuple[float, float, float, float, bool]:  # fmt: skip
    """Apply ``torques`` (tau_l, tau_r) [N m] over [t, t + T) with the disturbance ``load``
    (h_v [N], h_omega [N m]) held (the loop's step 4), and test the new state.

    Returns the torques the plant received, the grips (rho_l, rho_r) at t and whether the
    new state has left the physical regime (`state_diverged`).
    """
    tl, tr, rl, rr = apply_torques(
        s, t, torques[0], torques[1], faults, plant.params, plant.params_lost, load[0], load[1],
        plant.variant, plant.field, plant.T, plant.substeps,
    )  # fmt: skip
    return tl, tr, rl, rr, state_diverged(s, plant.variant)


@njit(cache=True)
def velocity_step(
    s: np.ndarray, torques: tuple[float, float], t: float, load: tuple[float, float],
    command: tuple[float, float], env: EnvArgs, obs: np.ndarray,
) -> tuple[float, bool, float, float]:  # fmt: skip
    """One Velocity-v0 step: plant step, observation at the new state, reward -U, eq. (22).

    ``command`` is (v_d, omega_d) at t + T. Returns (reward, diverged, tau_l, tau_r), the
    torques as the plant received them.
    """
    tl, tr, _, _, bad = plant_env_step(s, torques, t, load, env.plant, env.faults)
    vd, wd = command
    observe(s, vd, wd, env.plant.variant, obs)
    return -utility(s[3], s[4], vd, wd, env.sigma_v, env.sigma_w), bad, tl, tr


@njit(cache=True)
def track_observe(
    s: np.ndarray, t: float, path: np.ndarray, posture: np.ndarray, prb: RuleBaseArrays,
    variant: int, obs: np.ndarray,
) -> tuple[float, float]:  # fmt: skip
    """Track-v0's observation at state ``s``, time ``t``: the posture controller's commands.

    Writes (v, omega, v_d, omega_d, e_x, e_y[, phi_dot_l, phi_dot_r]) into ``obs`` with the
    commands of [`posture_command`][antislip.control.posture.posture_command] (the loop's step 1);
    returns them.
    """
    vd, wd, ex, ey = posture_command(s[0], s[1], s[2], t, path, posture, prb)
    obs[O_V] = s[3]
    obs[O_OMEGA] = s[4]
    obs[O_VD] = vd
    obs[O_WD] = wd
    obs[O_EX] = ex
    obs[O_EY] = ey
    if obs.shape[0] > 6 and state_size_code(variant) > 5:
        obs[6] = s[I_WL]
        obs[7] = s[I_WR]
    return vd, wd


@njit(cache=True)
def track_step(
    s: np.ndarray, torques: tuple[float, float], t: float, t_next: float,
    load: tuple[float, float], task: TrackArgs, obs: np.ndarray,
) -> tuple[float, bool, float, float, float]:  # fmt: skip
    """One Track-v0 step: plant step, posture commands at ``t_next`` (= (k + 1) T), reward.

    ``t_next`` is given, not ``t + T``: the loop computes the time of step k as ``k T``, and
    the two differ in the last bit.

    The reward is ``-(U + w_dist d^2)``: U of eq. (22) at the new state against the posture
    controller's new commands, and d [m] the distance from the axle centre to the
    (extended) path. Returns (reward, diverged, d, tau_l, tau_r).
    """
    env = task.env
    tl, tr, _, _, bad = plant_env_step(s, torques, t, load, env.plant, env.faults)
    path = task.path
    vd, wd = track_observe(
        s, t_next, path, task.posture, task.posture_rule_base, env.plant.variant, obs
    )
    d = distance_to_path(s[0], s[1], path)
    u = utility(s[3], s[4], vd, wd, env.sigma_v, env.sigma_w)
    return -(u + task.w_dist * d * d), bad, d, tl, tr


@njit(cache=True)
def robot_step(i: int, robots: Robots, env: EnvArgs) -> None:
    """Step robot i of a vector environment, exactly as [`velocity_step`][] steps one."""
    k = robots.steps[i]
    dist, commands = robots.disturbance, robots.commands
    hv = dist[i, k, 0] if dist.shape[1] > 0 else 0.0
    hw = dist[i, k, 1] if dist.shape[1] > 0 else 0.0
    r, bad, _, _ = velocity_step(
        robots.states[i], (robots.torques[i, 0], robots.torques[i, 1]), k * env.plant.T,
        (hv, hw), (commands[i, k + 1, 0], commands[i, k + 1, 1]), env, robots.obs[i],
    )  # fmt: skip
    robots.rewards[i] = r
    robots.diverged[i] = bad
    robots.steps[i] = k + 1


@njit(cache=True, parallel=True)
def vector_step(robots: Robots, env: EnvArgs) -> None:
    """Step N Velocity-v0 robots at once over the cores (``prange``), each by [`robot_step`][].

    Robot i is at step ``steps[i]`` (advanced here) with state ``states[i]``, commands
    ``commands[i, k]`` and disturbance ``disturbance[i, k]`` (0 columns: none);
    ``torques[i]`` are its (tau_l, tau_r) [N m]; a robot with ``active[i]`` false is left as
    it is (it is being reset). The robots share the plant (parameters, road, variant) and
    nothing mutable. numba's parallel loop takes arrays, not tuples of them, from outside,
    so the bundles are unpacked here and built again inside the loop.
    """
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = robots
    plant, faults, sv, sw = env
    q0, q1, q2, q3, q4, q5 = plant
    for i in prange(r0.shape[0]):
        if r5[i]:
            robot_step(
                i, Robots(r0, r1, r2, r3, r4, r5, r6, r7, r8),
                EnvArgs(PlantArgs(q0, q1, q2, q3, q4, q5), faults, sv, sw),
            )  # fmt: skip


@njit(cache=True)
def vector_step_serial(robots: Robots, env: EnvArgs) -> None:
    """[`vector_step`][] on one core: for a few robots, starting the threads costs more."""
    for i in range(robots.states.shape[0]):
        if robots.active[i]:
            robot_step(i, robots, env)


__all__ = [
    "clipped_observation",
    "EnvArgs",
    "Robots",
    "TrackArgs",
    "O_EX",
    "O_EY",
    "O_OMEGA",
    "O_V",
    "O_VD",
    "O_WD",
    "O_WL",
    "O_WR",
    "observe",
    "plant_env_step",
    "robot_step",
    "track_observe",
    "track_step",
    "vector_step",
    "vector_step_serial",
    "velocity_step",
]
