"""Metrics of the paper's comparisons (Sections 4.2 and 4.3).

All functions take plain arrays or tracking [`RunResult`][antislip.result.RunResult] records and
return JSON-ready values (``None`` where a quantity does not exist, never NaN).
"""

from __future__ import annotations

from itertools import combinations
from typing import Any

import numpy as np
from scipy.spatial.distance import directed_hausdorff

from antislip.control.path import QUARTER_TURN, PathParams, distances_to_path
from antislip.errors import AntislipInputError
from antislip.experiments.tracking import path_deviation
from antislip.loops.stream import rms_from_sums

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
    """Root mean square, or None for an empty array
    ([`rms_from_sums`][antislip.loops.stream.rms_from_sums] of the squares' sum)."""
    return float(rms_from_sums(np.sum(np.square(x)), np.size(x))) if np.size(x) else None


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
        out.append(_segment_record(rl, rr, t0, t1, ev, ew, i0, i1))
    return out


def _segment_record(
    rl: float, rr: float, t0: float, t1: float, ev: np.ndarray, ew: np.ndarray, i0: int, i1: int
) -> dict[str, Any]:
    """The figures of one segment (rows ``i0:i1``) of the error series ``ev``, ``ew``."""
    start = np.abs(ev[i0 : min(i1, i0 + START_WINDOW)])
    peak = int(np.argmax(start)) if start.size else 0
    return {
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


def tracking_summary(result: Any) -> dict[str, Any]:
    """Whole-run RMS velocity errors, distances to the path and torque use of a tracking run.

    ``max_path_deviation`` is measured to the path extended past its ends (the posture
    controller's view); ``max_distance_to_path`` and ``rms_distance_to_path`` to the path
    itself, and ``end_error`` from the final position to the path's end point.
    """
    d = distance_to_bounded_path(result.x, result.y, _path_of(result))
    return {
        "rms_v_error": rms(result.v - result.v_d),
        "rms_omega_error": rms(result.omega - result.omega_d),
        "max_path_deviation": float(np.max(path_deviation(result))),
        "max_distance_to_path": _finite(np.max(d)),
        "rms_distance_to_path": _finite(rms(d) if d.size else np.nan),
        "end_error": end_error(result),
        "final_position": [float(result.x[-1]), float(result.y[-1])],
        "max_abs_torque": float(np.max(np.abs(np.concatenate([result.tau_l, result.tau_r])))),
    }


# --- distances to the bounded path ---------------------------------------------------------


def _path_of(result: Any) -> PathParams:
    return PathParams(**result.settings["path"])


def path_end(path: PathParams) -> tuple[float, float]:
    """The end point (x, y) [m] of the path (``(l1 + radius, radius + l2)`` for the paper's)."""
    if path.turn == QUARTER_TURN:  # in closed form, as the report has always written it
        return path.l1 + path.radius, path.radius + path.l2
    return path.end


def distance_to_bounded_path(x: Any, y: Any, path: PathParams) -> np.ndarray:
    """Distance [m] from each point (x, y) to the reference path itself, ends included.

    Unlike the extended distance the posture controller chases (the straights continued
    without end), a robot that stops 0.9 m past the end point is 0.9 m away here
    ([`antislip.control.path.distance_to_path`][] with ``extended=False``). Huge
    coordinates give huge (or infinite) distances, never a warning.
    """
    px = np.ascontiguousarray(np.asarray(x, dtype=float).ravel())
    py = np.ascontiguousarray(np.asarray(y, dtype=float).ravel())
    return distances_to_path(px, py, path.packed(), False).reshape(np.shape(x))


def path_arc_length(x: Any, y: Any, path: PathParams) -> np.ndarray:
    """Arc length [m] of the nearest point of the extended path to each point (x, y).

    Negative before the start, above ``path.length`` past the end (along the extended final
    straight), so a robot that coasts past the end point shows up beyond the path's length.
    For the paper's quarter turn only (the reproduction's figures).
    """
    if path.turn != QUARTER_TURN:
        raise AntislipInputError(f"path_arc_length needs the quarter turn; got turn = {path.turn}")
    px = np.asarray(x, dtype=float)
    py = np.asarray(y, dtype=float)
    l1, rad = path.l1, path.radius
    arc = 0.5 * np.pi * rad
    with np.errstate(over="ignore", invalid="ignore"):
        d1 = np.hypot(px - np.minimum(px, l1), py)
        s1 = np.minimum(px, l1)
        dx, dy = px - l1, py - rad
        on_arc = (dx >= 0.0) & (dy <= 0.0)
        d2 = np.where(on_arc, np.abs(np.hypot(dx, dy) - rad), np.inf)
        s2 = l1 + rad * np.arctan2(np.maximum(dx, 0.0), np.maximum(-dy, 0.0))
        d3 = np.hypot(px - (l1 + rad), py - np.maximum(py, rad))
        s3 = l1 + arc + (np.maximum(py, rad) - rad)
        best = np.argmin(np.stack([d1, d2, d3]), axis=0)
        return np.choose(best, [s1, s2, s3])


def end_error(result: Any) -> float | None:
    """Distance [m] from a tracking run's final position to the path's end point."""
    if result.x.size == 0:
        return None
    xe, ye = path_end(_path_of(result))
    with np.errstate(over="ignore"):
        return _finite(np.hypot(result.x[-1] - xe, result.y[-1] - ye))


def deviation_from(result: Any, baseline: Any) -> np.ndarray:
    """Distance [m] between two runs' positions at each common sampling instant."""
    n = min(result.x.size, baseline.x.size)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.hypot(result.x[:n] - baseline.x[:n], result.y[:n] - baseline.y[:n])


def _finite(x: Any) -> float | None:
    """A JSON-ready float: None for NaN or infinity."""
    v = float(x)
    return v if np.isfinite(v) else None


def slip_segment_metrics(
    result: Any, baseline: Any, min_duration: float = MIN_SEGMENT
) -> list[dict[str, Any]]:
    """Per segment of ``result``: the part of its errors that slip causes.

    ``baseline`` is the same controller's run on road 1 (no slip); both follow the same
    time-parametrised reference, so at each sampling instant the difference of the velocity
    errors, ``(v - v_d) - (v_1 - v_d1)`` and likewise for omega, is the error slip adds.
    A start-of-segment peak that road 1 shows just as large (the start of the turn, the stop)
    cancels here. Fields as in [`segment_metrics`][], computed on those differences, plus
    the largest distance from the road-1 run within the segment.
    """
    T = float(result.config["T"])
    n = min(result.time.size, baseline.time.size)
    dv = (result.v - result.v_d)[:n] - (baseline.v - baseline.v_d)[:n]
    dw = (result.omega - result.omega_d)[:n] - (baseline.omega - baseline.omega_d)[:n]
    dev = deviation_from(result, baseline)
    out = []
    for rl, rr, t0, t1 in result.segments(min_duration):
        i0 = min(int(round(t0 / T)), n)
        i1 = min(int(round(t1 / T)), n)
        rec = _segment_record(rl, rr, t0, t1, dv, dw, i0, i1)
        rec["max_deviation_from_road1"] = _finite(np.max(dev[i0:i1])) if i1 > i0 else None
        out.append(rec)
    return out
