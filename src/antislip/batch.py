"""Many independent closed-loop learning runs in one compiled call, spread over the cores.

Each run gets its own plant state, controller state and config row; runs share nothing
mutable, so every run is bit-identical to the same run done alone with
:func:`antislip.learn.run_learning`, whatever the thread count. Only per-run summaries are
kept (memory is O(runs), not O(runs x steps)).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit, prange

from antislip import _validate
from antislip.controller import DHPSettings, initial_state
from antislip.dhp import N_DIAG, N_STATE, dhp_step
from antislip.integrate import plant_step
from antislip.learn import (
    SETTLE_FROM,
    STATUS_OK,
    SUCCESS_RMS,
    _finite_bounded,
    simulation1_commands,
)
from antislip.plant import PlantConfig

# Summary columns.
B_STATUS, B_SSE_V, B_SSE_W, B_SSE_V1000, B_SSE_W1000, B_MAX_V, B_MAX_W, B_STEPS = range(8)
N_SUMMARY = 8


@njit(cache=True)
def _one_run(
    s: np.ndarray,
    st: np.ndarray,
    cfg: np.ndarray,
    commands: np.ndarray,
    p: np.ndarray,
    variant: int,
    field_arrays: Any,
    T: float,
    substeps: int,
    out: np.ndarray,
) -> None:
    diag = np.zeros(N_DIAG)
    zero = 0.0
    out[:] = 0.0
    out[B_STATUS] = STATUS_OK
    n = commands.shape[0]
    for k in range(n):
        v = s[3]
        w = s[4]
        ev = v - commands[k, 0]
        ew = w - commands[k, 1]
        if k >= SETTLE_FROM:
            out[B_SSE_V] += ev * ev
            out[B_SSE_W] += ew * ew
            out[B_MAX_V] = max(out[B_MAX_V], abs(ev))
            out[B_MAX_W] = max(out[B_MAX_W], abs(ew))
        if k < 1000:
            out[B_SSE_V1000] += ev * ev
            out[B_SSE_W1000] += ew * ew
        out[B_STEPS] = k + 1
        tl, tr = dhp_step(st, cfg, v, w, commands[k, 0], commands[k, 1], True, diag)
        plant_step(s, tl, tr, zero, zero, p, variant, field_arrays, T, substeps)
        if not _finite_bounded(s, st):
            out[B_STATUS] = k
            return


@njit(cache=True, parallel=True)
def batch_learning(
    states: np.ndarray,
    ctrl_states: np.ndarray,
    cfgs: np.ndarray,
    commands: np.ndarray,
    p: np.ndarray,
    variant: int,
    field_arrays: Any,
    T: float,
    substeps: int,
) -> np.ndarray:
    """Run ``len(states)`` independent learning runs (rows) in parallel; returns summaries."""
    n = states.shape[0]
    out = np.zeros((n, N_SUMMARY))
    for i in prange(n):
        _one_run(
            states[i],
            ctrl_states[i],
            cfgs[i],
            commands,
            p,
            variant,
            field_arrays,
            T,
            substeps,
            out[i],
        )
    return out


@dataclass(frozen=True)
class BatchSummary:
    """Per-run summaries of a batch of Simulation-1 runs."""

    seeds: np.ndarray
    status: np.ndarray  # -1 ok, else the diverged step
    rms_v_error: np.ndarray
    rms_omega_error: np.ndarray
    rms_v_error_first_1000: np.ndarray
    rms_omega_error_first_1000: np.ndarray

    @property
    def success(self) -> np.ndarray:
        """Success of each run (status ok and both RMS errors after step 3000 <= 0.02)."""
        return (
            (self.status == STATUS_OK)
            & (self.rms_v_error <= SUCCESS_RMS)
            & (self.rms_omega_error <= SUCCESS_RMS)
        )


def simulation1_batch(
    seeds: list[int] | np.ndarray,
    settings: DHPSettings | list[DHPSettings] | None = None,
    steps: int = 10_000,
    plant: PlantConfig | None = None,
) -> BatchSummary:
    """Simulation 1 for many seeds (and optionally one settings record per seed) at once."""
    pc = plant or PlantConfig()
    seeds_arr = np.asarray(seeds, dtype=np.int64)
    n = seeds_arr.size
    if isinstance(settings, list):
        if len(settings) != n:
            raise ValueError(f"{len(settings)} settings for {n} seeds; give one per seed")
        sets = settings
    else:
        sets = [settings or DHPSettings()] * n
    steps = _validate.positive_int("steps", steps)
    ctrl = np.empty((n, N_STATE))
    cfgs = np.empty((n, sets[0].packed().size)) if n else np.empty((0, 10))
    for i in range(n):
        ctrl[i] = initial_state(sets[i], pc.params, pc.T, int(seeds_arr[i]))
        cfgs[i] = sets[i].packed()
    states = np.zeros((n, 5))
    cmd = simulation1_commands(steps, pc.T)
    out = batch_learning(
        states,
        ctrl,
        cfgs,
        cmd,
        pc.params.packed(),
        pc.variant_code,
        pc.road.arrays,
        pc.T,
        pc.substeps,
    )
    after = np.maximum(out[:, B_STEPS] - SETTLE_FROM, 0)
    first = np.minimum(out[:, B_STEPS], 1000)
    with np.errstate(invalid="ignore", divide="ignore"):
        rv = np.where(after > 0, np.sqrt(out[:, B_SSE_V] / np.maximum(after, 1)), np.nan)
        rw = np.where(after > 0, np.sqrt(out[:, B_SSE_W] / np.maximum(after, 1)), np.nan)
    return BatchSummary(
        seeds=seeds_arr,
        status=out[:, B_STATUS].astype(np.int64),
        rms_v_error=rv,
        rms_omega_error=rw,
        rms_v_error_first_1000=np.sqrt(out[:, B_SSE_V1000] / np.maximum(first, 1)),
        rms_omega_error_first_1000=np.sqrt(out[:, B_SSE_W1000] / np.maximum(first, 1)),
    )
