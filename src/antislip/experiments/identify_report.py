"""What ``antislip identify`` writes: identified.json, robot.toml and the fit report's figures.

``robot.toml`` is a scenario file (kind ``simulate``, the ``tyre`` plant) of the identified
robot on the surface of the log's longest segment, written by the scenario layer's own
writer ([`antislip.config.records.Scenario.to_toml`][]), so every command that takes
``--scenario`` reads it; the other surfaces are listed in its header, each as the
``road.name`` that selects it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from antislip.config.loading import load_scenario
from antislip.config.records import Scenario
from antislip.experiments.identify import FITTED, HOLDOUT, WINDOW, Identified
from antislip.experiments.log_plant import OUTPUTS
from antislip.model.surfaces import Surface

_UNITS = {"v": "m/s", "omega": "rad/s", "wheel_l": "rad/s", "wheel_r": "rad/s"}


def surface_road(surface: Surface) -> str:
    """The ``road.name`` of a uniform road of ``surface``: ``surface:c1,c2,c3``."""
    return f"surface:{surface.c1!r},{surface.c2!r},{surface.c3!r}"


def main_surface(result: Identified) -> str:
    """The label of the surface the log spends longest on."""
    spans: dict[str, float] = {}
    for s in result.segments:
        spans[s.label] = spans.get(s.label, 0.0) + (s.stop - s.start)
    return max(spans, key=lambda k: spans[k])


def robot_scenario(result: Identified, T: float) -> Scenario:
    """The identified robot as a checked scenario (``tyre`` plant, the main surface)."""
    v = result.vehicle
    over: dict[str, Any] = {"kind": "simulate", "plant.variant": "tyre", "plant.T": T}
    for key, value in v.to_dict().items():
        over[f"vehicle.{key}"] = value
    for key in FITTED + ("rotor_inertia",):
        over[f"vehicle.{key}"] = float(getattr(v, key))
    over["road.name"] = surface_road(result.surfaces[main_surface(result)])
    return load_scenario(None, over)


def robot_toml(result: Identified, T: float, source: str) -> str:
    """The text of robot.toml: a header naming the log and every surface, then the scenario."""
    head = [
        f"# The robot identified from {source} by antislip identify.",
        "# Surfaces found (set road.name to drive on another):",
    ]
    for label, s in result.surfaces.items():
        head.append(f'#   {label}: mu_peak {s.peak_friction:.4g}, road.name = "{surface_road(s)}"')
    return "\n".join(head) + "\n" + robot_scenario(result, T).to_toml()


def identified_json(result: Identified, source: str) -> dict[str, Any]:
    """identified.json: every figure under its scenario key, with its standard error."""
    vehicle: dict[str, Any] = {}
    surfaces: dict[str, Any] = {}
    for key, est in result.estimates.items():
        table, _, rest = key.partition(".")
        if table == "vehicle":
            vehicle[rest] = est
        else:
            label, _, name = rest.rpartition(".")
            surfaces.setdefault(label, {"road_name": surface_road(result.surfaces[label])})
            surfaces[label][name] = est
    segs = [{"surface": s.label, "start": s.start, "stop": s.stop} for s in result.segments]
    fit = {k: v for k, v in result.fit.items() if k not in ("residuals", "residual_times")}
    v = result.vehicle
    return {
        "log": source,
        "variant": "tyre",
        "vehicle": vehicle,
        "derived": {"m": v.m, "I": v.I, "wheel_inertia": v.wheel_inertia},
        "surfaces": surfaces,
        "segments": segs,
        "noise": dict(zip(OUTPUTS, result.noise, strict=True)),
        "fit": fit,
        "holdout_share": HOLDOUT,
        "validation": [
            {k: x[k] for k in ("start", "stop", "surface", "rms_error", "rms_over_noise")}
            for x in result.validation
        ],
    }


def residual_figure(result: Identified) -> Figure:
    """The fit's residuals (simulated minus logged) of each output against time."""
    fig = Figure(figsize=(9.0, 7.0), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    res = result.fit["residuals"]
    t = result.fit["residual_times"].ravel()
    for i, (ax, name) in enumerate(zip(axes, OUTPUTS, strict=True)):
        ax.plot(t, res[:, :, i].ravel(), ".", ms=1.5)
        ax.axhline(2.0 * result.noise[i], color="k", lw=0.6, ls="--")
        ax.axhline(-2.0 * result.noise[i], color="k", lw=0.6, ls="--")
        ax.set_ylabel(f"{name} [{_UNITS[name]}]")
    axes[0].set_title(f"fit residuals over {WINDOW}-sample windows (dashed: twice the log's noise)")
    axes[-1].set_xlabel("t [s]")
    return fig


def validation_figure(result: Identified) -> Figure:
    """Predicted against logged on each held-out stretch."""
    n = max(len(result.validation), 1)
    fig = Figure(figsize=(9.0, 2.0 + 2.2 * n), layout="constrained")
    axes = np.atleast_2d(fig.subplots(n, 2, squeeze=False))
    for row, val in zip(axes, result.validation, strict=False):
        for ax, (i, name) in zip(row, ((0, "v"), (2, "wheel_l")), strict=True):
            ax.plot(val["time"], val["logged"][:, i], lw=0.6, label="logged")
            ax.plot(val["time"], val["predicted"][:, i], lw=0.9, label="identified plant")
            rms = val["rms_over_noise"][name]
            ax.set_title(f"{val['surface']}: {name}, RMS error {rms:.2f} x noise", fontsize=9)
            ax.set_ylabel(f"{name} [{_UNITS[name]}]")
        row[0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    return fig


def surface_figure(result: Identified) -> Figure:
    """The identified friction curve of each surface."""
    fig = Figure(figsize=(6.0, 4.0), layout="constrained")
    ax = fig.subplots()
    s = np.linspace(0.0, 1.0, 400)
    for label, surf in result.surfaces.items():
        ax.plot(s, [surf.mu(x) for x in s], label=f"{label} (mu_peak {surf.peak_friction:.3g})")
    ax.set_xlabel("slip ratio")
    ax.set_ylabel("friction coefficient mu")
    ax.legend(fontsize=8)
    return fig


__all__ = [
    "identified_json",
    "main_surface",
    "residual_figure",
    "robot_scenario",
    "robot_toml",
    "surface_figure",
    "surface_road",
    "validation_figure",
]
