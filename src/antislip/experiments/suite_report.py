"""What a suite run writes: ``leaderboard.csv``, ``SUITE.md`` and its figures.

``leaderboard.csv`` has one row per scenario x controller x figure: the scenario's tags,
mean, std, min, max over the seeds that finished, the seeds run, how many diverged, whether
the figure decides the scenario's verdict, the controller's mean rank in the scenario's
deciding tag (on the deciding rows), its worst stress cell (under ``--stress``) and its rank
among the fielded controllers. ``SUITE.md`` has per scenario a table of the main figures
(mean +- std), the ranks by the deciding figure, one line of verdict, the mean rank per tag
(`suite_verdicts`), the stress cells, and per baseline where it
does worst against the oracle and the measured reason. Every sentence in it is computed from
the figures.
"""

from __future__ import annotations

import csv
import io as _stdio
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from antislip.experiments.suite import START_JITTER, TAG_BESIDE, TAG_METRIC, SuiteResult
from antislip.experiments.suite_metrics import METRICS, SLIP_BAND, SPIN_SLIP
from antislip.experiments.suite_verdicts import scenario_ranks, tag_ranks, tag_table

#: The figures shown in SUITE.md's tables (all are in leaderboard.csv).
SHOWN = (
    "max_cross_track", "max_cross_track_low_grip", "stop_overshoot", "time_over_slip_opt",
    "time_spinning", "peak_slip", "progress_time", "rms_v_error", "energy", "max_path_distance",
)  # fmt: skip
#: The figure the targets of :data:`TARGETED` were stated on (docs/adaptive-critic.md).
TARGET_METRIC = "max_path_distance"


def leaderboard_rows(result: SuiteResult) -> list[dict[str, object]]:
    """One row per scenario x controller x metric (see the module docstring)."""
    from antislip.experiments.suite_stress import cell_label

    mean, std, div, rank = result.mean(), result.std(), result.diverged(), result.ranks()
    by_tag = tag_ranks(result)
    rows: list[dict[str, object]] = []
    for i, sc in enumerate(result.scenarios):
        tags = result.tags_of(i)
        for j, ctl in enumerate(result.controllers):
            for m, name in enumerate(result.metrics):
                col = result.values[i, j, :, m]
                fin = col[np.isfinite(col)]
                decides = name == result.decisive(i)
                worst: object = ""
                at = ""
                if result.stress is not None:
                    w, c = result.stress.worst(m)
                    if c[i, j] >= 0:
                        worst, at = float(w[i, j]), cell_label(result.stress.cells[c[i, j]])
                tag_rank = by_tag[tags[0]][0][j] if decides else float("nan")
                # a figure that does not apply to any run here (no low grip) ranks nobody
                applies = bool(np.isfinite(mean[i, :, m]).any() or div[i].any())
                nan = float("nan")
                rows.append({
                    "scenario": sc, "controller": ctl, "metric": name,
                    "unit": METRICS[name][0], "mean": float(mean[i, j, m]),
                    "std": float(std[i, j, m]),
                    "min": float(fin.min()) if fin.size else float("nan"),
                    "max": float(fin.max()) if fin.size else float("nan"),
                    "seeds": result.seeds, "diverged": int(div[i, j]), "tags": ";".join(tags),
                    "decides": decides,
                    "tag_mean_rank": float(tag_rank), "worst_cell": at,
                    "worst_cell_mean": worst, "rank": float(rank[i, j, m]) if applies else nan,
                })  # fmt: skip
    return rows


def _csv_cell(key: str, v: object) -> object:
    if key in ("rank", "tag_mean_rank") and isinstance(v, float) and not np.isfinite(v):
        return ""  # not ranked (told the grip: the oracle), or not the deciding figure
    return f"{v:.6g}" if isinstance(v, float) else v


def leaderboard_csv(result: SuiteResult) -> str:
    """The leaderboard as CSV text; the rank of an entry that is not ranked is an empty cell."""
    rows = leaderboard_rows(result)
    buf = _stdio.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _csv_cell(k, v) for k, v in r.items()})
    return buf.getvalue()


def _fmt(mean: float, std: float) -> str:
    if not np.isfinite(mean):
        return "—"
    return f"{mean:.3g} ± {std:.2g}"


def _verdict(result: SuiteResult, i: int) -> str:
    mean = result.mean()
    div = result.diverged()
    primary = result.decisive(i)
    m = result.metrics.index(primary)
    rank = scenario_ranks(result, i)
    fielded = [j for j in range(len(result.controllers)) if np.isfinite(rank[j])]
    if not fielded:
        return "no fielded controller"
    if not np.isfinite(mean[i, :, m]).any() and not div[i].any():
        return (f"no verdict: its deciding figure {primary} applies to none of its runs (a "
                f"`{result.tags_of(i)[0]}` scenario where no wheel met low grip?).")  # fmt: skip
    best = min(fielded, key=lambda j: rank[j])
    worst = max(fielded, key=lambda j: (rank[j], j))
    name = result.controllers
    unit = METRICS[primary][0]
    firsts = [name[j] for j in fielded if rank[j] == 1]
    who = firsts[0] if len(firsts) == 1 else f"{', '.join(firsts[:-1])} and {firsts[-1]}"
    text = f"{who} {'is' if len(firsts) == 1 else 'are'} best ({primary} "
    text += f"{mean[i, best, m]:.3g} {unit}{', tied' if len(firsts) > 1 else ''})"
    if rank[worst] != 1:
        if div[i, worst] > 0:
            text += f", {name[worst]} worst (diverged in {div[i, worst]} of {result.seeds} seeds)"
        else:
            text += f", {name[worst]} worst ({mean[i, worst, m]:.3g} {unit})"
    bounds = [j for j, e in enumerate(result.entries) if e.upper_bound]
    for j in bounds:
        text += f"; the {name[j]} (told the grip, not ranked) reaches {mean[i, j, m]:.3g} {unit}"
        beat = [name[k] for k in fielded if div[i, k] == 0 and mean[i, k, m] < mean[i, j, m]]
        if beat:
            text += f", beaten by {', '.join(beat)} (a bound on its own PI loop, not on every"
            text += " controller)"
    failed = [name[j] for j in fielded if div[i, j] > 0]
    if failed:
        text += f"; diverged: {', '.join(failed)}"
    for extra in TAG_BESIDE[result.tags_of(i)[0]]:
        e = result.metrics.index(extra)
        text += f"; beside it, {extra}: " + ", ".join(
            f"{name[j]} {mean[i, j, e]:.3g}" for j in range(len(name))
        )
    slip = result.metric("peak_slip")[i]
    if np.all(np.isfinite(slip)) and float(np.max(slip)) <= SLIP_BAND:
        text += (
            f"; no wheel of any run passed |slip| {SLIP_BAND:g} (largest "
            f"{float(np.max(slip)):.3g}): slip does not matter in this scenario"
        )
    return text + "."


def _why(result: SuiteResult, i: int, j: int) -> str:
    mean = result.mean()
    fig = dict(zip(result.metrics, mean[i, j], strict=True))
    reasons = []
    if fig["time_spinning"] > 0.0:
        reasons.append(
            f"its wheels spin (|slip| > {SPIN_SLIP}) for {fig['time_spinning']:.2f} s, "
            f"peak slip {fig['peak_slip']:.2f}"
        )
    if fig["recovery_time"] > 1.0:
        reasons.append(f"it takes {fig['recovery_time']:.2f} s to recover after a surface change")
    if fig["end_error"] > 0.1:
        reasons.append(f"it ends {fig['end_error']:.2f} m from the end of the path")
    if not reasons:
        reasons.append(f"RMS velocity error {fig['rms_v_error']:.3f} m/s")
    return "; ".join(reasons)


def failures(result: SuiteResult) -> list[str]:
    """Per fielded controller: its scenario furthest from the oracle (or the best), and why."""
    mean = result.mean()
    div = result.diverged()
    bounds = [j for j, e in enumerate(result.entries) if e.upper_bound]
    lines = []
    for j, e in enumerate(result.entries):
        if e.upper_bound:
            continue
        gaps = []
        for i in range(len(result.scenarios)):
            m = result.metrics.index(result.decisive(i))
            if div[i, j] > 0:
                gaps.append((np.inf, i))
                continue
            ref = [mean[i, b, m] for b in bounds if np.isfinite(mean[i, b, m])]
            others = [
                mean[i, k, m] for k in range(len(result.controllers)) if np.isfinite(mean[i, k, m])
            ]
            base = min(ref) if ref else min(others, default=np.nan)
            gap = mean[i, j, m] - base
            gaps.append((gap if np.isfinite(gap) else -np.inf, i))
        gap, i = max(gaps)
        sc = result.scenarios[i]
        if gap == -np.inf:  # no scenario where its deciding figure applies
            lines.append(f"- **{e.name}**: no scenario's deciding figure applies to its runs.")
            continue
        if not np.isfinite(gap):
            lines.append(
                f"- **{e.name}** diverges on `{sc}` in {div[i, j]} of {result.seeds} seeds."
            )
            continue
        against = "the oracle" if bounds else "the best controller"
        primary = result.decisive(i)
        m = result.metrics.index(primary)
        lines.append(
            f"- **{e.name}** does worst on `{sc}`: {primary} "
            f"{mean[i, j, m]:.3g} {METRICS[primary][0]}, {gap:.3g} more than {against}; "
            f"{_why(result, i, j)}."
        )
    return lines


def suite_markdown(
    result: SuiteResult, command: str = "antislip suite", notes: Sequence[str] = ()
) -> str:
    """SUITE.md: the procedure, per-scenario tables with ranks and verdicts, the failures."""
    mean, std, div = result.mean(), result.std(), result.diverged()
    out = [
        "# Benchmark suite",
        "",
        f"Made by `{command}`: {len(result.scenarios)} scenarios x {len(result.controllers)} "
        f"controllers x {result.seeds} seeds. A seed draws the sensor noise (standard "
        f"deviations {result.noise[0]:g} m/s on v, {result.noise[1]:g} rad/s on omega, "
        f"{result.noise[2]:g} rad/s on "
        f"each wheel encoder) and, from the second seed on, a start offset ({START_JITTER[0]:g} m "
        f"along and {START_JITTER[1]:g} m across the path, {START_JITTER[2]:g} rad of heading); "
        "the same draws for every controller. Figures are means ± standard deviations over the "
        "seeds that finished; rank 1 is best (lower is better for every figure); the oracle is "
        "not ranked (its rank in `leaderboard.csv` is an empty cell). Every controller was "
        "designed or pretrained on the suite's plant "
        "(`tyre` variant, dry surface):",
        "",
    ]
    for e in result.entries:
        tag = " (told the true grip: not a controller a robot could field)" if e.upper_bound else ""
        out.append(f"- **{e.name}**{tag}: {e.procedure}")
    out += [f"- {n}" for n in notes]
    out.append("")
    head = "| controller | " + " | ".join(f"{m} [{METRICS[m][0]}]" for m in SHOWN)
    head += " | rank | diverged |"
    sep = "|---" * (len(SHOWN) + 3) + "|"
    for i, sc in enumerate(result.scenarios):
        shared = scenario_ranks(result, i)
        out += [f"## `{sc}`", ""]
        if result.descriptions and result.descriptions[i]:
            out += [result.descriptions[i], ""]
        out += [f"Tags: {', '.join(result.tags_of(i))}; decided by `{result.decisive(i)}`.", ""]
        out += [head, sep]
        for j, ctl in enumerate(result.controllers):
            cells = [
                _fmt(mean[i, j, result.metrics.index(m)], std[i, j, result.metrics.index(m)])
                for m in SHOWN
            ]
            r = shared[j]
            rk = "bound" if result.entries[j].upper_bound else f"{int(r)}"
            out.append(f"| {ctl} | " + " | ".join(cells) + f" | {rk} | {int(div[i, j])} |")
        out += ["", f"Verdict: {_verdict(result, i)}", ""]
    out += ["## Mean rank per tag", "", *_tag_text(result), "", *tag_table(result), ""]
    if result.stress is not None:
        out += ["## Stress cells", "", *stress_lines(result), ""]
    out += ["## Aggregate rank", "", *aggregate(result), ""]
    if TARGETED in result.controllers:
        out += [f"## The targets of `{TARGETED}`", "", *targets(result), ""]
    out += ["## Where each controller does worst", "", *failures(result), ""]
    return "\n".join(out)


#: The controller the planners set targets for (docs/adaptive-critic.md), the fixed-gain
#: baselines it is held against, and the scenarios with ice or a change of surface.
TARGETED = "dhp-deploy"
FIXED_GAIN = ("pi", "fuzzy", "traction")
SLIPPERY = ("mu-jump", "split-mu", "ice-turn", "wet-stop")
#: The targets: largest path distance at most this share of the best fixed-gain baseline's on
#: SLIPPERY; back in band within this time after a surface change [s] (50 steps at 0.01 s);
#: wheels spinning at most this long [s]; end error on the paper's roads at most [m].
PATH_SHARE, RECOVERY, SPINNING, END_ERROR = 1.0 / 3.0, 0.5, 0.3, 0.05


def targets(result: SuiteResult) -> list[str]:
    """One line per target of `TARGETED`: met or missed, and by how much."""
    mean = result.mean()
    me = result.controllers.index(TARGETED)
    col = {m: result.metrics.index(m) for m in result.metrics}
    agg = aggregate_ranks(result)
    order = sorted((j for j in range(len(agg)) if np.isfinite(agg[j])), key=lambda j: agg[j])
    first = bool(order) and order[0] == me
    lines = [
        f"- First on the aggregate rank: {'met' if first else 'missed'} (mean rank "
        f"{agg[me]:.2f}; best {result.controllers[order[0]]} {agg[order[0]]:.2f})."
        if order and np.isfinite(agg[me])
        else "- First on the aggregate rank: missed (a seed diverged)."
    ]
    fixed = [result.controllers.index(c) for c in FIXED_GAIN if c in result.controllers]
    for sc in (s for s in SLIPPERY if s in result.scenarios):
        i = result.scenarios.index(sc)
        p = col[TARGET_METRIC]
        if not fixed:
            break
        best = min(fixed, key=lambda j: mean[i, j, p])
        share = mean[i, me, p] / mean[i, best, p]
        verdict = "met" if share <= PATH_SHARE else f"missed by {share / PATH_SHARE - 1:.0%}"
        lines.append(
            f"- `{sc}`: largest path distance {mean[i, me, p]:.3g} m, {share:.2f} of the best "
            f"fixed-gain baseline's ({result.controllers[best]}, {mean[i, best, p]:.3g} m); "
            f"target at most {PATH_SHARE:.2f}: {verdict}. Recovery after a surface change "
            f"{mean[i, me, col['recovery_time']]:.3g} s (target {RECOVERY:g} s: "
            f"{'met' if mean[i, me, col['recovery_time']] <= RECOVERY else 'missed'}); wheels "
            f"spinning {mean[i, me, col['time_spinning']]:.3g} s (target {SPINNING:g} s: "
            f"{'met' if mean[i, me, col['time_spinning']] <= SPINNING else 'missed'})."
        )
    paper = [i for i, sc in enumerate(result.scenarios) if sc.startswith("paper-road")]
    if paper:
        worst = max(mean[i, me, col["end_error"]] for i in paper)
        lines.append(
            f"- End error on the paper's roads: at most {worst:.3g} m (target {END_ERROR:g} m: "
            f"{'met' if worst <= END_ERROR else 'missed'})."
        )
    return lines


def _decisive_ranks(result: SuiteResult) -> np.ndarray:
    """Each scenario's ranks by its deciding figure (equal means share a rank):
    (scenarios, controllers)."""
    rows = [scenario_ranks(result, i) for i in range(len(result.scenarios))]
    return np.array(rows).reshape(len(result.scenarios), len(result.controllers))


def aggregate_ranks(result: SuiteResult) -> np.ndarray:
    """Mean over the scenarios of each controller's rank by the scenario's deciding figure
    (nan: unranked)."""
    rank = _decisive_ranks(result)
    out = np.full(len(result.controllers), np.nan)
    for j in range(len(result.controllers)):
        if np.isfinite(rank[:, j]).all():
            out[j] = float(rank[:, j].mean())
    return out


def aggregate(result: SuiteResult) -> list[str]:
    """The aggregate table: mean rank by the primary figure over the scenarios, and wins."""
    agg = aggregate_ranks(result)
    rank = _decisive_ranks(result)
    lines = [
        f"Mean over the {len(result.scenarios)} scenarios of each fielded controller's rank by "
        "the scenario's deciding figure (1 is best), and the scenarios where it ranks first.",
        "",
        "| controller | mean rank | first in |",
        "|---|---|---|",
    ]
    order = sorted((j for j in range(len(agg)) if np.isfinite(agg[j])), key=lambda j: agg[j])
    for j in order:
        wins = [result.scenarios[i] for i in range(len(result.scenarios)) if rank[i, j] == 1]
        lines.append(f"| {result.controllers[j]} | {agg[j]:.2f} | {', '.join(wins) or 'none'} |")
    return lines


def suite_figures(
    result: SuiteResult,
    grip_map: Callable[[str], Any] | None = None,
    path_xy: Callable[[str], Any] | None = None,
) -> dict[str, Any]:
    """The suite's figures by file name: each controller's stress figure (a stress run),
    then each scenario's; ``grip_map(name)`` and ``path_xy(name)`` give a scenario's map
    shading and reference path ([`antislip.writers.study_files`][] saves them)."""
    from antislip.experiments.suite_plots import scenario_figure

    figs: dict[str, Any] = {}
    if result.stress is not None:
        from antislip.experiments.suite_plots import stress_figure

        for ctl in result.controllers:
            figs[f"stress_{ctl}.png"] = stress_figure(result, ctl)
    for sc in result.scenarios:
        figs[f"suite_{sc}.png"] = scenario_figure(
            result,
            sc,
            grip_map(sc) if grip_map is not None else None,
            path_xy(sc) if path_xy is not None else None,
        )
    return figs


def _tag_text(result: SuiteResult) -> list[str]:
    return [
        "Each scenario is ranked within its tags by the tag's figure: "
        + "; ".join(f"`{t}` by `{m}`" for t, m in TAG_METRIC.items())
        + ". Means are compared to 1 mm (0.01 s for a time), and equal means share a rank"
        ". A slip verdict is decided where grip is low: `max_cross_track_low_grip` counts "
        "only the rows while a driven wheel is on ground of peak friction under 0.5 and for "
        "3 s after, so the final stop on dry ground and the start offset cannot decide it "
        "(`time_over_slip_opt` is reported beside it). A stop is judged by how far the robot "
        "runs past the end of its path; a scenario without low grip by its cross-track error "
        "after the start transient. Mean rank: over the tag's scenarios (1 is best)."
    ]


def stress_lines(result: SuiteResult) -> list[str]:
    """Per fielded controller and scenario: the worst stress cell of the deciding figure."""
    from antislip.experiments.suite_stress import STRESS_AXES, cell_label

    st = result.stress
    assert st is not None
    labels = [cell_label(c) for c in st.cells]
    lines = [
        f"{len(st.cells)} cells, one axis at a time (the unit cell and each multiplier other "
        "than 1 with the other axes at 1): "
        + ", ".join(f"`{x}`" for x in labels)
        + ". "
        + "; ".join(f"{a}: {STRESS_AXES[a]}" for a in st.axes())
        + ". A cell with a diverged seed counts as infinite. Figures: `stress_CONTROLLER.png`.",
        "",
        "| controller | scenario | deciding figure | unit cell | worst cell | worst cell mean |",
        "|---|---|---|---|---|---|",
    ]
    mean = result.mean()
    for j, ctl in enumerate(result.controllers):
        for i, sc in enumerate(result.scenarios):
            m = result.metrics.index(result.decisive(i))
            w, at = st.worst(m)
            cell = labels[at[i, j]] if at[i, j] >= 0 else "—"
            lines.append(f"| {ctl} | {sc} | {result.decisive(i)} | {mean[i, j, m]:.3g} | "
                         f"{cell} | {w[i, j]:.3g} |")  # fmt: skip
    return lines


__all__ = [
    "TARGET_METRIC",
    "leaderboard_rows",
    "stress_lines",
    "SHOWN",
    "aggregate",
    "aggregate_ranks",
    "targets",
    "failures",
    "leaderboard_csv",
    "suite_markdown",
    "suite_figures",
]
