"""Compiled per-step kernels of the Gymnasium environments: the loop's own plant step.

An environment step is step 4 of the closed loop (:mod:`antislip.loops.kernel`) with the
torques given by the agent instead of a velocity controller: the torques pass the actuator
faults and the plant advances by T with them held, through the same compiled
:func:`antislip.loops.step.apply_torques` (and so :func:`~antislip.model.integrate.plant_step`)
the CLI runs. Nothing here integrates the physics a second time; these kernels only read the
state after the step into an observation and a reward, in one compiled call per step (or, in
:func:`vector_step`, one call for N robots with ``prange``).

The reward is minus the utility U(t) of eq. (22) at the new state, against the commands in
force there (the commands the new observation shows), so it is a function of the returned
observation alone; :func:`track_step` adds the squared distance to the path.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from antislip.control.dhp import utility
from antislip.control.fuzzy import RuleBaseArrays
from antislip.control.posture import posture_command
from antislip.loops.step import apply_torques, distance_to_path
from antislip.model.integrate import state_diverged, state_size_code
from antislip.model.tyre import I_WL, I_WR

#: Observation entries of Velocity-v0: v [m/s], omega [rad/s], v_d, omega_d; then, under
#: ``tyre``, the wheel spin speeds phi_dot_l, phi_dot_r [rad/s].
O_V, O_OMEGA, O_VD, O_WD, O_WL, O_WR = range(6)
#: Track-v0 adds the posture controller's position error (e_x, e_y) [m] after the commands.
O_EX, O_EY = 4, 5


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
def plant_env_step(
    s: np.ndarray, tl: float, tr: float, t: float, faults: np.ndarray, p: np.ndarray,
    p_lost: np.ndarray, hv: float, hw: float, variant: int, field: np.ndarray, T: float,
    substeps: int,
) -> tuple[float, float, float, float, bool]:  # fmt: skip
    """Apply the torques over [t, t + T) (the loop's step 4) and test the new state.

    Returns the torques the plant received, the grips (rho_l, rho_r) at t and whether the
    new state has left the physical regime (:func:`~antislip.model.integrate.state_diverged`).
    """
    tl, tr, rl, rr = apply_torques(
        s, t, tl, tr, faults, p, p_lost, hv, hw, variant, field, T, substeps
    )
    return tl, tr, rl, rr, state_diverged(s, variant)


@njit(cache=True)
def velocity_step(
    s: np.ndarray, tl: float, tr: float, t: float, faults: np.ndarray, p: np.ndarray,
    p_lost: np.ndarray, hv: float, hw: float, variant: int, field: np.ndarray, T: float,
    substeps: int, vd: float, wd: float, sigma_v: float, sigma_w: float, obs: np.ndarray,
) -> tuple[float, bool, float, float]:  # fmt: skip
    """One Velocity-v0 step: plant step, observation at the new state, reward -U, eq. (22).

    ``vd``, ``wd`` are the commands at t + T. Returns (reward, diverged, tau_l, tau_r), the
    torques as the plant received them.
    """
    tl, tr, _, _, bad = plant_env_step(
        s, tl, tr, t, faults, p, p_lost, hv, hw, variant, field, T, substeps
    )
    observe(s, vd, wd, variant, obs)
    return -utility(s[3], s[4], vd, wd, sigma_v, sigma_w), bad, tl, tr


@njit(cache=True)
def track_observe(
    s: np.ndarray, t: float, path: np.ndarray, posture: np.ndarray, prb: RuleBaseArrays,
    variant: int, obs: np.ndarray,
) -> tuple[float, float]:  # fmt: skip
    """Track-v0's observation at state ``s``, time ``t``: the posture controller's commands.

    Writes (v, omega, v_d, omega_d, e_x, e_y[, phi_dot_l, phi_dot_r]) into ``obs`` with the
    commands of :func:`~antislip.control.posture.posture_command` (the loop's step 1);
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
    s: np.ndarray, tl: float, tr: float, t: float, t_next: float, faults: np.ndarray, p: np.ndarray,
    p_lost: np.ndarray, hv: float, hw: float, variant: int, field: np.ndarray, T: float,
    substeps: int, path: np.ndarray, posture: np.ndarray, prb: RuleBaseArrays,
    sigma_v: float, sigma_w: float, w_dist: float, obs: np.ndarray,
) -> tuple[float, bool, float, float, float]:  # fmt: skip
    """One Track-v0 step: plant step, posture commands at ``t_next`` (= (k + 1) T), reward.

    ``t_next`` is given, not ``t + T``: the loop computes the time of step k as ``k T``, and
    the two differ in the last bit.

    The reward is ``-(U + w_dist d^2)``: U of eq. (22) at the new state against the posture
    controller's new commands, and d [m] the distance from the axle centre to the
    (extended) path. Returns (reward, diverged, d, tau_l, tau_r).
    """
    tl, tr, _, _, bad = plant_env_step(
        s, tl, tr, t, faults, p, p_lost, hv, hw, variant, field, T, substeps
    )
    vd, wd = track_observe(s, t_next, path, posture, prb, variant, obs)
    d = distance_to_path(s[0], s[1], path)
    u = utility(s[3], s[4], vd, wd, sigma_v, sigma_w)
    return -(u + w_dist * d * d), bad, d, tl, tr


@njit(cache=True)
def robot_step(
    i: int, states: np.ndarray, torques: np.ndarray, steps: np.ndarray, commands: np.ndarray,
    dist: np.ndarray, faults: np.ndarray, p: np.ndarray, p_lost: np.ndarray, variant: int,
    field: np.ndarray, T: float, substeps: int, sigma_v: float, sigma_w: float,
    obs: np.ndarray, rewards: np.ndarray, diverged: np.ndarray,
) -> None:  # fmt: skip
    """Step robot i of a vector environment, exactly as :func:`velocity_step` steps one."""
    k = steps[i]
    hv = dist[i, k, 0] if dist.shape[1] > 0 else 0.0
    hw = dist[i, k, 1] if dist.shape[1] > 0 else 0.0
    r, bad, _, _ = velocity_step(
        states[i], torques[i, 0], torques[i, 1], k * T, faults, p, p_lost, hv, hw,
        variant, field, T, substeps, commands[i, k + 1, 0], commands[i, k + 1, 1],
        sigma_v, sigma_w, obs[i],
    )  # fmt: skip
    rewards[i] = r
    diverged[i] = bad
    steps[i] = k + 1


@njit(cache=True, parallel=True)
def vector_step(
    states: np.ndarray, torques: np.ndarray, steps: np.ndarray, commands: np.ndarray,
    dist: np.ndarray, faults: np.ndarray, p: np.ndarray, p_lost: np.ndarray, variant: int,
    field: np.ndarray, T: float, substeps: int, sigma_v: float, sigma_w: float,
    active: np.ndarray, obs: np.ndarray, rewards: np.ndarray, diverged: np.ndarray,
) -> None:  # fmt: skip
    """Step N Velocity-v0 robots at once over the cores (``prange``), each by :func:`robot_step`.

    Robot i is at step ``steps[i]`` (advanced here) with state ``states[i]``, commands
    ``commands[i, k]`` and disturbance ``dist[i, k]`` (0 columns: none); ``torques[i]`` are
    its (tau_l, tau_r) [N m]; a robot with ``active[i]`` false is left as it is (it is being
    reset). The robots share the plant (parameters, road, variant) and nothing mutable.
    """
    for i in prange(states.shape[0]):
        if active[i]:
            robot_step(
                i, states, torques, steps, commands, dist, faults, p, p_lost, variant, field,
                T, substeps, sigma_v, sigma_w, obs, rewards, diverged,
            )  # fmt: skip


@njit(cache=True)
def vector_step_serial(
    states: np.ndarray, torques: np.ndarray, steps: np.ndarray, commands: np.ndarray,
    dist: np.ndarray, faults: np.ndarray, p: np.ndarray, p_lost: np.ndarray, variant: int,
    field: np.ndarray, T: float, substeps: int, sigma_v: float, sigma_w: float,
    active: np.ndarray, obs: np.ndarray, rewards: np.ndarray, diverged: np.ndarray,
) -> None:  # fmt: skip
    """:func:`vector_step` on one core: for a few robots, starting the threads costs more."""
    for i in range(states.shape[0]):
        if active[i]:
            robot_step(
                i, states, torques, steps, commands, dist, faults, p, p_lost, variant, field,
                T, substeps, sigma_v, sigma_w, obs, rewards, diverged,
            )  # fmt: skip


__all__ = [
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
