"""Summaries and figures of a Monte Carlo study: statistics per metric, a table, the plots.

Kept apart from the studies themselves ([`antislip.experiments.montecarlo`][]), which run
the batch engine; [`stats`][] is the one distribution summary every study file
(``summary.json`` of ``antislip montecarlo`` and ``antislip sweep``) writes.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np


class Study(Protocol):
    """What a summary reads of a study (a `StudyResult`)."""

    @property
    def study(self) -> str: ...

    @property
    def records(self) -> tuple[Any, ...]: ...

    @property
    def config(self) -> dict[str, Any]: ...

    def column(self, name: str, **where: Any) -> np.ndarray: ...


def stats(x: np.ndarray) -> dict[str, Any]:
    """Count, missing count, mean, min, 5/50/95th percentiles and max of the finite values."""
    f = x[np.isfinite(x)]
    if f.size == 0:
        return {"n": 0, "n_missing": int(x.size)}
    q = np.percentile(f, [5, 50, 95])
    return {
        "n": int(f.size),
        "n_missing": int(x.size - f.size),
        "mean": float(f.mean()),
        "min": float(f.min()),
        "p5": float(q[0]),
        "median": float(q[1]),
        "p95": float(q[2]),
        "max": float(f.max()),
    }


SIM1_METRICS = ("rms_v_error", "rms_omega_error", "weights_settled_step")
SIM2_METRICS = ("max_distance", "max_path_deviation", "rms_v_error", "rms_omega_error")
#: The metrics of a Sim2Record, in its field order.
SIM2_RECORDED = (*SIM2_METRICS, "max_abs_torque")
UNITS = {
    "rms_v_error": "m/s",
    "rms_omega_error": "rad/s",
    "weights_settled_step": "step",
    "max_distance": "m",
    "max_path_deviation": "m",
}


def summarize(result: Study) -> dict[str, Any]:
    """Success / divergence counts and distribution statistics of every metric, per group."""
    if result.study == "sim1":
        recs = result.records
        return {
            "runs": len(recs),
            "success_rate": float(np.mean([r.success for r in recs])) if recs else None,
            "diverged": int(sum(r.status != "ok" for r in recs)),
            "not_settled": int(sum(r.weights_settled_step is None for r in recs)),
            "metrics": {m: stats(result.column(m)) for m in SIM1_METRICS},
        }
    groups: dict[str, Any] = {}
    for v in result.config["variants"]:
        for c in result.config["controllers"]:
            group = [r for r in result.records if r.variant == v and r.controller == c]
            groups[f"{v}/{c}"] = {
                "runs": len(group),
                "diverged": int(sum(r.status != "ok" for r in group)),
                "metrics": {
                    m: stats(result.column(m, variant=v, controller=c)) for m in SIM2_METRICS
                },
            }
    return {"roads": result.config["runs"], "groups": groups}


def summary_table(result: Study, summary: dict[str, Any] | None = None) -> str:
    """The summary as a plain-text table for the terminal."""
    s = summary or summarize(result)

    def row(label: str, st: dict[str, Any]) -> str:
        if st["n"] == 0:
            return f"{label:<34} {'n/a':>10}"
        return (
            f"{label:<34} {st['median']:>10.4g} {st['p5']:>10.4g} {st['p95']:>10.4g}"
            f" {st['max']:>10.4g} {st['n_missing']:>6}"
        )

    head = f"{'metric':<34} {'median':>10} {'p5':>10} {'p95':>10} {'max':>10} {'n/a':>6}"
    if result.study == "sim1":
        lines = [
            f"Simulation 1, {s['runs']} seeds: success {100 * s['success_rate']:.1f} %,"
            f" diverged {s['diverged']}, weights not settled {s['not_settled']}",
            head,
        ]
        lines += [f"{row(f'{m} [{UNITS[m]}]', st)}" for m, st in s["metrics"].items()]
        return "\n".join(lines)
    lines = [f"Simulation 2, {s['roads']} random roads", head]
    for g, gs in s["groups"].items():
        lines.append(f"-- {g}: {gs['runs']} runs, diverged {gs['diverged']}")
        lines += [f"{row(f'  {m} [{UNITS[m]}]', st)}" for m, st in gs["metrics"].items()]
    return "\n".join(lines)


def figures(result: Study) -> dict[str, Any]:
    """One figure a metric, by file name: histogram (Simulation 1) or box plots per
    controller (Simulation 2); [`antislip.writers.study_files`][] saves them."""
    from antislip.experiments import plotting

    figs: dict[str, Any] = {}
    if result.study == "sim1":
        for m in SIM1_METRICS:
            figs[f"sim1_{m}.png"] = plotting.plot_distribution(
                {"dhp": result.column(m)}, f"{m} [{UNITS[m]}]", kind="hist",
                title=f"Simulation 1 over {len(result.records)} seeds: {m}",
            )  # fmt: skip
        return figs
    for v in result.config["variants"]:
        for m in SIM2_METRICS:
            groups = {
                c: result.column(m, variant=v, controller=c) for c in result.config["controllers"]
            }
            figs[f"sim2_{m}_{v}.png"] = plotting.plot_distribution(
                groups, f"{m} [{UNITS[m]}]",
                title=f"Simulation 2, {result.config['runs']} random roads, {v} variant: {m}",
            )  # fmt: skip
    return figs


__all__ = [
    "SIM1_METRICS", "SIM2_METRICS", "SIM2_RECORDED", "UNITS", "Study", "figures", "stats",
    "summarize", "summary_table",
]  # fmt: skip
