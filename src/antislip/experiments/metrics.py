"""Metrics of the paper's comparisons (Sections 4.2 and 4.3).

All functions take plain arrays or tracking :class:`~antislip.result.RunResult` records and
return JSON-ready values (``None`` where a quantity does not exist, never NaN).
"""

from __future__ import annotations

from itertools import combinations
from typing import Any

import numpy as np
from scipy.spatial.distance import directed_hausdorff

from antislip.experiments.tracking import path_deviation

#: Adaptation: |v - v_d| and |omega - omega_d| below these and staying so for ADAPT_HOLD steps.
ADAPT_TOL_V = 0.05
ADAPT_TOL_W = 0.05
ADAPT_HOLD = 50
#: Steps after a segment's start over which its start-of-segment error peak is taken.
START_WINDOW = 200
#: Runs of constant (rho_l, rho_r) shorter than this [s] are a wheel pair straddling an edge
#: (the paper lists five segments on road 2; the straddles last 0.1-0.55 s).
MIN_SEGMENT = 1.0


def rms(x: np.ndarray) -> float | None:
    """Root mean square, or None for an empty array."""
    return float(np.sqrt(np.mean(np.square(x)))) if np.size(x) else None


def time_aligned_distance(a: Any, b: Any) -> float:
    """Largest distance [m] between two runs' positions at the same sampling instant."""
    n = min(a.x.size, b.x.size)
    return float(np.max(np.hypot(a.x[:n] - b.x[:n], a.y[:n] - b.y[:n])))


def hausdorff_distance(a: Any, b: Any) -> float:
    """Hausdorff distance [m] between two paths as point sets (shape, not timing)."""
    pa = np.column_stack([a.x, a.y])
    pb = np.column_stack([b.x, b.y])
    return float(max(directed_hausdorff(pa, pb)[0], directed_hausdorff(pb, pa)[0]))


def max_pairwise_distances(runs: dict[str, Any]) -> dict[str, Any]:
    """Largest time-aligned and Hausdorff distance over all pairs of ``runs`` (by road)."""
    pairs: dict[str, dict[str, float]] = {}
    for ra, rb in combinations(sorted(runs), 2):
        pairs[f"{ra}-{rb}"] = {
            "time_aligned": time_aligned_distance(runs[ra], runs[rb]),
            "hausdorff": hausdorff_distance(runs[ra], runs[rb]),
        }
    return {
        "time_aligned": max(p["time_aligned"] for p in pairs.values()),
        "hausdorff": max(p["hausdorff"] for p in pairs.values()),
        "pairs": pairs,
    }


def adaptation_steps(
    ev: np.ndarray,
    ew: np.ndarray,
    start: int,
    stop: int,
    tol_v: float = ADAPT_TOL_V,
    tol_w: float = ADAPT_TOL_W,
    hold: int = ADAPT_HOLD,
) -> int | None:
    """Steps from ``start`` until both errors are within tolerance and stay so ``hold`` steps.

    Only indices before ``stop`` (the segment's end) count; None if that never happens.
    """
    ok = (np.abs(ev[start:stop]) < tol_v) & (np.abs(ew[start:stop]) < tol_w)
    run = 0
    for i, good in enumerate(ok):
        run = run + 1 if good else 0
        if run >= hold:
            return i - hold + 1
    return None


def segment_metrics(result: Any, min_duration: float = MIN_SEGMENT) -> list[dict[str, Any]]:
    """Per segment of constant (rho_l, rho_r): span, RMS errors and adaptation time."""
    t = result.time
    T = float(result.config["T"])  # not from the log: a diverged run may have one row
    ev = result.v - result.v_d
    ew = result.omega - result.omega_d
    out = []
    for rl, rr, t0, t1 in result.segments(min_duration):
        i0 = int(round(t0 / T))
        i1 = min(int(round(t1 / T)), t.size)
        start = np.abs(ev[i0 : min(i1, i0 + START_WINDOW)])
        peak = int(np.argmax(start)) if start.size else 0
        out.append(
            {
                "rho_l": rl,
                "rho_r": rr,
                "t_start": t0,
                "t_end": t1,
                "rms_v_error": rms(ev[i0:i1]),
                "rms_omega_error": rms(ew[i0:i1]),
                "mean_abs_omega_error_second_half": (
                    float(np.mean(np.abs(ew[(i0 + i1) // 2 : i1]))) if i1 > i0 + 1 else None
                ),
                "adaptation_steps": adaptation_steps(ev, ew, i0, i1),
                "peak_abs_v_error_start": float(start[peak]) if start.size else None,
                # From that peak until both errors are back within tolerance for good.
                "recovery_steps_after_start_peak": adaptation_steps(ev, ew, i0 + peak, i1),
            }
        )
    return out


def tracking_summary(result: Any) -> dict[str, Any]:
    """Whole-run RMS velocity errors, path deviation and torque use of a tracking run."""
    return {
        "rms_v_error": rms(result.v - result.v_d),
        "rms_omega_error": rms(result.omega - result.omega_d),
        "max_path_deviation": float(np.max(path_deviation(result))),
        "final_position": [float(result.x[-1]), float(result.y[-1])],
        "max_abs_torque": float(np.max(np.abs(np.concatenate([result.tau_l, result.tau_r])))),
    }
