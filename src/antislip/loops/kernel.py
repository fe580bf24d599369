"""The one closed-loop kernel: every learning run, tracking run and batch member runs here.

A run is a sequence of sampling instants (:func:`run_loop`). At each instant t_k = k T:

1. the commands (v_d, omega_d) come from a given sequence (Simulation 1, a design step,
   a user's CSV) or from the fuzzy posture controller following a path (Section 4);
2. the row k of the log is written (state k, commands, rho at the wheels, reference);
3. the velocity controller sees the measured (v + n_v, omega + n_omega) and commands
   torques (:func:`antislip.loops.step.velocity_command`);
4. the torques pass the actuator faults, the plant advances by T with them held
   (:func:`antislip.loops.step.apply_torques`), and the summary is updated;
5. the run stops at the first step whose state (or DHP weight) has blown up.

Steps 1-2 are :func:`instant_commands` and steps 4-5 :func:`instant_advance`, so a
velocity controller written in Python (which cannot run inside the kernel) goes through
the same two compiled halves with its own step in between
(:func:`antislip.loops.runner.closed_loop`). :func:`batch_kernel` runs many rows of
packed runs over the cores with ``prange``, each through :func:`run_loop`, so a batch
member and a single run are the same code by construction.

The arguments come bundled in named tuples (:class:`PlantArgs`, :class:`ControllerArgs`,
:class:`CommandArgs`, :class:`FaultArgs`, :class:`Outputs`); optional per-step inputs
(noise, disturbance, log, weight log, reference) are arrays with 0 rows when absent.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from antislip.control.dhp import N_DIAG, S_WA, S_WV
from antislip.control.fuzzy import RuleBaseArrays
from antislip.control.networks import N_WEIGHTS
from antislip.control.path import reference_at_time
from antislip.control.posture import posture_command
from antislip.loops.log import (
    C_EX,
    C_EY,
    C_OMEGA,
    C_RL,
    C_RR,
    C_T,
    C_THETA,
    C_TL,
    C_TR,
    C_U,
    C_V,
    C_VD,
    C_WD,
    C_X,
    C_XREF,
    C_Y,
    C_YREF,
    N_LOG,
    S_MAX_DEV,
    S_MAX_DIST,
    S_MAX_TAU,
    S_MAX_V,
    S_MAX_W,
    S_N_ERR,
    S_SETTLED,
    S_SSE_V,
    S_SSE_V1000,
    S_SSE_W,
    S_SSE_W1000,
    S_STATUS,
    S_STEPS,
    S_X_END,
    S_Y_END,
)  # fmt: skip
from antislip.loops.step import (
    STATUS_OK,
    VC_DHP,
    apply_torques,
    distance_to_path,
    diverged,
    plant_params_at,
    velocity_command,
)
from antislip.model.integrate import anti_slip_factors

#: The action weights' settling step (``experiments.learning.weights_settled_step``): the
#: first step after which no weight moves more than SETTLE_TOL in any SETTLE_WINDOW steps.
SETTLE_WINDOW = 500
SETTLE_TOL = 0.05
#: The first-1000-steps error window of Simulation 1's metrics.
EARLY_STEPS = 1000


class PlantArgs(NamedTuple):
    """The plant: packed vehicle parameters (before / after a grip loss), road, variant."""

    params: np.ndarray
    params_lost: np.ndarray
    field: np.ndarray
    variant: int
    T: float
    substeps: int


class ControllerArgs(NamedTuple):
    """A compiled velocity controller: dispatch code, parameters, state (changed in place)."""

    code: int
    params: np.ndarray
    state: np.ndarray
    rule_base: RuleBaseArrays
    learn: bool


class CommandArgs(NamedTuple):
    """Where (v_d, omega_d) come from: ``commands[k]``, or the posture controller on a path."""

    commands: np.ndarray
    follow_path: bool
    path: np.ndarray
    posture: np.ndarray
    posture_rule_base: RuleBaseArrays


class FaultArgs(NamedTuple):
    """Packed actuator/grip faults, per-step measurement noise and disturbance (0 rows: none)."""

    packed: np.ndarray
    noise: np.ndarray
    disturbance: np.ndarray


class Outputs(NamedTuple):
    """What a run writes: log rows, weight log, summary; and what the summary compares with.

    ``weights`` gets the action and verification weights every ``decimation`` absolute
    steps; ``err_from`` is the first absolute step of the summary's error window;
    ``reference`` an (m, 2) trajectory for the time-aligned distance; ``settle`` asks for
    the settling step of the action weights (sampled every ``decimation`` steps).
    """

    log: np.ndarray
    weights: np.ndarray
    decimation: int
    summary: np.ndarray
    reference: np.ndarray
    err_from: int
    settle: bool


@njit(cache=True)
def start_summary(summary: np.ndarray, cmd: CommandArgs, out: Outputs) -> None:
    """Reset a run's summary before its first step."""
    summary[:] = 0.0
    summary[S_STATUS] = STATUS_OK
    summary[S_SETTLED] = np.nan
    summary[S_MAX_DIST] = np.nan if out.reference.shape[0] == 0 else 0.0
    summary[S_MAX_DEV] = 0.0 if cmd.follow_path else np.nan


@njit(cache=True)
def instant_commands(
    k: int, t: float, s: np.ndarray, plant: PlantArgs, cmd: CommandArgs, flt: FaultArgs,
    out: Outputs,
) -> tuple[float, float]:  # fmt: skip
    """Steps 1-2 of an instant: the commands (v_d, omega_d) at t and row k of the log."""
    if cmd.follow_path:
        vd, wd, ex, ey = posture_command(
            s[0], s[1], s[2], t, cmd.path, cmd.posture, cmd.posture_rule_base
        )
    else:
        vd = cmd.commands[k, 0]
        wd = cmd.commands[k, 1]
        ex = 0.0
        ey = 0.0
    log = out.log
    if log.shape[0] > 0:
        pk = plant_params_at(t, flt.packed, plant.params, plant.params_lost)
        rl, rr, _, _ = anti_slip_factors(s[0], s[1], s[2], s[3], s[4], pk, plant.field)
        if cmd.follow_path:
            xr, yr, _, _, _ = reference_at_time(t, cmd.path)
        else:
            xr, yr = 0.0, 0.0
        log[k, C_T] = t
        log[k, C_X] = s[0]
        log[k, C_Y] = s[1]
        log[k, C_THETA] = s[2]
        log[k, C_V] = s[3]
        log[k, C_OMEGA] = s[4]
        log[k, C_VD] = vd
        log[k, C_WD] = wd
        log[k, C_TL] = 0.0
        log[k, C_TR] = 0.0
        log[k, C_RL] = rl
        log[k, C_RR] = rr
        log[k, C_XREF] = xr
        log[k, C_YREF] = yr
        log[k, C_EX] = ex
        log[k, C_EY] = ey
        log[k, C_U] = 0.0
    return vd, wd


@njit(cache=True)
def measured(k: int, s: np.ndarray, flt: FaultArgs) -> tuple[float, float]:
    """(v, omega) as the velocity controller measures them at step k (true + noise)."""
    if flt.noise.shape[0] > 0:
        return s[3] + flt.noise[k, 0], s[4] + flt.noise[k, 1]
    return s[3] + 0.0, s[4] + 0.0


@njit(cache=True)
def instant_advance(
    k: int, kk: int, t: float, s: np.ndarray, x: float, y: float, v: float, w: float,
    vd: float, wd: float, tl_cmd: float, tr_cmd: float, utility: float, plant: PlantArgs,
    code: int, cstate: np.ndarray, cmd: CommandArgs, flt: FaultArgs, out: Outputs,
) -> bool:  # fmt: skip
    """Steps 4-5 of an instant: actuate, advance the plant, log and sum up; True if diverged.

    ``(x, y, v, w)`` is the state of row k (before the step); ``kk`` the absolute step.
    """
    if flt.disturbance.shape[0] > 0:
        hv, hw = flt.disturbance[k, 0], flt.disturbance[k, 1]
    else:
        hv, hw = 0.0, 0.0
    tl, tr = apply_torques(
        s, t, tl_cmd, tr_cmd, flt.packed, plant.params, plant.params_lost, hv, hw,
        plant.variant, plant.field, plant.T, plant.substeps,
    )  # fmt: skip
    sm = out.summary
    ev = v - vd
    ew = w - wd
    if kk >= out.err_from:
        sm[S_SSE_V] += ev * ev
        sm[S_SSE_W] += ew * ew
        sm[S_N_ERR] += 1.0
        sm[S_MAX_V] = max(sm[S_MAX_V], abs(ev))
        sm[S_MAX_W] = max(sm[S_MAX_W], abs(ew))
    if kk < EARLY_STEPS:
        sm[S_SSE_V1000] += ev * ev
        sm[S_SSE_W1000] += ew * ew
    if cmd.follow_path:
        sm[S_MAX_DEV] = max(sm[S_MAX_DEV], distance_to_path(x, y, cmd.path))
    if k < out.reference.shape[0]:
        ref = out.reference
        sm[S_MAX_DIST] = max(sm[S_MAX_DIST], math.hypot(x - ref[k, 0], y - ref[k, 1]))
    sm[S_MAX_TAU] = max(sm[S_MAX_TAU], max(abs(tl), abs(tr)))
    sm[S_X_END] = x
    sm[S_Y_END] = y
    sm[S_STEPS] = k + 1
    if out.log.shape[0] > 0:
        out.log[k, C_TL] = tl
        out.log[k, C_TR] = tr
        out.log[k, C_U] = utility
    dec = out.decimation
    wlog = out.weights
    if wlog.shape[0] > 0 and kk % dec == 0:
        k0 = kk - k
        row = kk // dec - (k0 + dec - 1) // dec
        if 0 <= row < wlog.shape[0]:
            wlog[row, : 2 * N_WEIGHTS] = cstate[S_WA : S_WV + N_WEIGHTS]
    if diverged(s, code, cstate):
        sm[S_STATUS] = kk
        return True
    return False


@njit(cache=True)
def _window_range(ring: np.ndarray, count: int) -> float:
    """Largest (max - min) over the weights of the first ``count`` rows of ``ring``."""
    worst = 0.0
    for j in range(ring.shape[1]):
        lo = ring[0, j]
        hi = lo
        for r in range(1, count):
            w = ring[r, j]
            lo = min(lo, w)
            hi = max(hi, w)
        worst = max(worst, hi - lo)
    return worst


@njit(cache=True)
def run_loop(
    s: np.ndarray, k0: int, n: int, plant: PlantArgs, ctrl: ControllerArgs, cmd: CommandArgs,
    flt: FaultArgs, out: Outputs,
) -> int:  # fmt: skip
    """Run ``n`` instants from absolute step ``k0``; ``s`` and the controller state in place.

    Returns STATUS_OK or the absolute step at which the run diverged (the rows up to and
    including it are logged). The summary is reset first.
    """
    start_summary(out.summary, cmd, out)
    diag = np.zeros(N_DIAG)
    settle = out.settle and ctrl.code == VC_DHP
    dec = out.decimation
    # Settling of the action weights, on line: a ring of the last `rows + 1` samples; a
    # window is judged when its last sample arrives (as weights_settled_step on a log).
    rows = max(1, SETTLE_WINDOW // dec)
    ring = np.empty((rows + 1 if settle else 1, N_WEIGHTS))
    n_logged = 0
    last_bad = -1
    status = STATUS_OK
    for k in range(n):
        kk = k0 + k
        t = kk * plant.T
        x, y, v, w = s[0], s[1], s[3], s[4]
        vd, wd = instant_commands(k, t, s, plant, cmd, flt, out)
        vm, wm = measured(k, s, flt)
        tl, tr = velocity_command(
            ctrl.code, vm, wm, vd, wd, ctrl.state, ctrl.params, ctrl.rule_base, ctrl.learn, diag
        )
        stop = instant_advance(
            k, kk, t, s, x, y, v, w, vd, wd, tl, tr, diag[0], plant, ctrl.code, ctrl.state,
            cmd, flt, out,
        )  # fmt: skip
        if settle and kk % dec == 0:
            ring[n_logged % (rows + 1)] = ctrl.state[S_WA : S_WA + N_WEIGHTS]
            if n_logged >= rows and _window_range(ring, rows + 1) > SETTLE_TOL:
                last_bad = n_logged - rows
            n_logged += 1
        if stop:
            status = kk
            break
    if settle:
        sm = out.summary
        if n_logged == 0:
            sm[S_SETTLED] = -1.0
        elif n_logged <= rows:  # shorter than one window: judged by its whole range
            sm[S_SETTLED] = -1.0 if _window_range(ring, n_logged) > SETTLE_TOL else 0.0
        else:
            first_quiet = last_bad + 1
            sm[S_SETTLED] = -1.0 if first_quiet >= n_logged - rows else first_quiet * dec
    return status


@njit(cache=True, parallel=True)
def batch_kernel(
    n_steps: np.ndarray, codes: np.ndarray, variants: np.ndarray, substeps: np.ndarray,
    T: np.ndarray, cmd_index: np.ndarray, log_index: np.ndarray, ref_index: np.ndarray,
    ref_len: np.ndarray, settle: np.ndarray, err_from: np.ndarray, follow_path: np.ndarray,
    states: np.ndarray, cstates: np.ndarray, cparams: np.ndarray, vrb: RuleBaseArrays,
    vparams: np.ndarray, vparams_lost: np.ndarray, fields: np.ndarray, faults: np.ndarray,
    commands: np.ndarray, path: np.ndarray, posture: np.ndarray, prb: RuleBaseArrays,
    refs: np.ndarray, logs: np.ndarray, decimation: int, summaries: np.ndarray,
) -> None:  # fmt: skip
    """Run row i of a packed batch for every i in parallel, each through :func:`run_loop`.

    ``commands[cmd_index[i]]``, ``refs[ref_index[i], :ref_len[i]]`` and
    ``logs[log_index[i]]`` belong to run i (index -1: none). Runs share nothing mutable.
    """
    no_rows = np.zeros((0, 2))
    no_log = np.zeros((0, N_LOG))
    no_weights = np.zeros((0, 2 * N_WEIGHTS))
    for i in prange(codes.shape[0]):
        plant = PlantArgs(vparams[i], vparams_lost[i], fields[i], variants[i], T[i], substeps[i])
        ctrl = ControllerArgs(codes[i], cparams[i], cstates[i], vrb, True)
        c = cmd_index[i]
        cmd = CommandArgs(commands[c] if c >= 0 else no_rows, follow_path[i], path, posture, prb)
        flt = FaultArgs(faults[i], no_rows, no_rows)
        r = ref_index[i]
        g = log_index[i]
        out = Outputs(
            logs[g, : n_steps[i]] if g >= 0 else no_log,
            no_weights,
            decimation,
            summaries[i],
            refs[r, : ref_len[i]] if r >= 0 else no_rows,
            err_from[i],
            settle[i],
        )
        run_loop(states[i], 0, n_steps[i], plant, ctrl, cmd, flt, out)


__all__ = [
    "CommandArgs",
    "ControllerArgs",
    "FaultArgs",
    "Outputs",
    "PlantArgs",
    "batch_kernel",
    "instant_advance",
    "instant_commands",
    "measured",
    "run_loop",
]
