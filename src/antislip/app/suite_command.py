"""The benchmark suite's named scenarios, as scenario files ``antislip run`` accepts.

Each scenario is a ``track`` scenario on the ``tyre`` plant. Its file is the definition:
[`scenario_text`][] writes it (``examples/suite/NAME.toml`` are these files, and a test
keeps them current), [`load_suite`][] reads the files back through the same loader as
``antislip run``, so a suite run and ``antislip run examples/suite/NAME.toml`` see the same
scenario. The ``[controller]`` table of a file is what ``antislip run`` drives; the suite
replaces it by each of its controllers. Each file's top-level ``tags`` say what it tests
(``slip``, ``stop``, ``no-slip``: the figure it is ranked by). Users' own ``track`` files run
beside the built-in ones ([`user_scenario`][]).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from antislip import _validate, io
from antislip.app.inputs import read_scenario_file
from antislip.app.resolve import load_scenario
from antislip.app.schema import Scenario
from antislip.app.toml_writer import dumps_toml
from antislip.control.path import path_point
from antislip.errors import AntislipInputError
from antislip.experiments.suite import (
    NOISE,
    SUITE_CHUNK,
    SuiteResult,
    SuiteScenario,
    run_suite,
    seed_draws,
)
from antislip.experiments.suite_design import (
    SUITE_CONTROLLERS,
    design_baselines,
    stored_designs,
    suite_entries,
)
from antislip.experiments.tracking import TrackingConfig
from antislip.loops.faults import NO_FAULTS
from antislip.writers.study_files import write_suite_files

_INF = math.inf
_STRAIGHT = {"l2": 0.0, "turn": 0.0}


def _track(
    tags: list[str], path: dict[str, float], road: dict[str, Any], **extra: Any
) -> dict[str, Any]:
    # The posture controller may command up to 0.5 m/s above the cruise, as it does on the
    # paper's path (v_ref = 1, v_max = 1.5), so that it can make up a lag.
    posture = {"v_max": max(1.5, path["v_ref"] + 0.5)}
    out: dict[str, Any] = {
        "kind": "track",
        "seed": 0,
        "tags": tags,
        "plant": {"variant": "tyre"},
        "road": road,
        "path": path,
        "posture": posture,
        "track": {"extra_time": 2.0},
        "controller": {"name": "pi"},
    }
    out.update(extra)
    return out


def _band(surface: str, **bounds: float) -> dict[str, Any]:
    box = {"x_min": -_INF, "x_max": _INF, "y_min": -_INF, "y_max": _INF}
    box.update(bounds)
    return {**box, "surface": surface}


#: Name -> (one line: what it asks of a controller, the scenario's tables).
SCENARIOS: dict[str, tuple[str, dict[str, Any]]] = {
    "mu-jump": (
        "Straight cruise at 1.5 m/s on dry asphalt across a 6 m band of ice (x = 10..16 m) "
        "and back onto dry asphalt; stop at x = 30 m.",
        _track(
            ["slip"],
            {"l1": 30.0, **_STRAIGHT, "v_ref": 1.5, "ramp_time": 2.0},
            {"name": "surface:dry", "rectangles": [_band("ice", x_min=10.0, x_max=16.0)]},
        ),
    ),
    "split-mu": (
        "From rest to 1.5 m/s along a straight with the left wheel on ice (y >= 0) and the "
        "right on dry asphalt; stop at x = 15 m.",
        _track(
            ["slip"],
            {"l1": 15.0, **_STRAIGHT, "v_ref": 1.5, "ramp_time": 1.5},
            {"name": "surface:dry", "rectangles": [_band("ice", y_min=0.0)]},
        ),
    ),
    "ice-turn": (
        "The paper's left turn (Section 4) with its quarter circle on ice (x >= 4 m, y < 5 m), "
        "dry asphalt elsewhere.",
        _track(
            ["slip"],
            {"l1": 4.0, "radius": 5.0, "l2": 6.0, "v_ref": 1.0, "ramp_time": 2.0},
            {"name": "surface:dry", "rectangles": [_band("ice", x_min=4.0, y_max=5.0)]},
        ),
    ),
    "wet-stop": (
        "Cruise at 2 m/s on dry asphalt, then stop at a line (x = 14 m) on wet asphalt "
        "(x >= 8 m) within a 1 s stop ramp.",
        _track(
            ["stop"],
            {"l1": 14.0, **_STRAIGHT, "v_ref": 2.0, "ramp_time": 1.0},
            {"name": "surface:dry", "rectangles": [_band("wet", x_min=8.0)]},
        ),
    ),
    "heavy-snow": (
        "The paper's left turn on snow carrying a 250 kg payload at the centre of mass "
        "(m_c = 360 kg instead of 110 kg).",
        _track(
            ["slip"],
            {"l1": 4.0, "radius": 5.0, "l2": 6.0, "v_ref": 1.0, "ramp_time": 2.0},
            {"name": "surface:snow"},
            vehicle={"m_c": 360.0},
        ),
    ),
}
for _n in (1, 2, 3):
    SCENARIOS[f"paper-road{_n}"] = (
        f"The paper's road {_n} and left turn (Section 4) under the tyre model: zones of rho = 1 "
        "are dry asphalt, zones of rho = 0.6 wet asphalt.",
        _track(
            ["no-slip"],
            {"l1": 4.0, "radius": 5.0, "l2": 6.0, "v_ref": 1.0, "ramp_time": 2.0},
            {"name": f"road{_n}"},
        ),
    )

#: The scenario names, in the suite's order.
SCENARIO_NAMES: tuple[str, ...] = tuple(SCENARIOS)


def _member_tables(seed: int) -> dict[str, Any]:
    # What the suite adds to a scenario for its first seed, so that the file run alone is
    # that member (but for the start offset, which a track file cannot hold): the suite's PI
    # (designed on the tyre plant) and seed 0's sensor noise.
    pi = {k: v for k, v in stored_designs().pi.to_dict().items() if k != "T"}
    _, noise_seed = seed_draws(seed, 1)[0]
    faults = dict(zip(("noise_v", "noise_omega", "noise_wheel"), NOISE, strict=True))
    return {"controller": {"name": "pi", "pi": pi}, "faults": {**faults, "noise_seed": noise_seed}}


def scenario_text(name: str, seed: int = 0) -> str:
    """The scenario file of suite scenario ``name`` (its first member for suite seed ``seed``)."""
    if name not in SCENARIOS:
        raise AntislipInputError(
            f"unknown suite scenario {name!r}; allowed: {', '.join(SCENARIO_NAMES)}"
        )
    description, tables = SCENARIOS[name]
    raw = {**tables, **_member_tables(seed)}
    raw["output"] = {"folder": f"out/suite/{name}"}
    head = (
        f"# Benchmark suite scenario `{name}`: {description}\n"
        "# Written by `antislip suite`. `antislip run` on this file drives the suite's PI\n"
        "# (designed on the tyre plant) with the sensor noise of the suite's first seed; the\n"
        "# suite also offsets the start pose per seed and drives every other controller.\n"
    )
    return head + dumps_toml(raw)


def write_scenarios(
    folder: Path, names: Sequence[str] = SCENARIO_NAMES, seed: int = 0
) -> list[Path]:
    """Write the scenario files of ``names`` into ``folder`` (created if needed)."""
    folder.mkdir(parents=True, exist_ok=True)
    return [io.write_text(folder / f"{n}.toml", scenario_text(n, seed)) for n in names]


def suite_scenario(
    name: str,
    scenario: Scenario,
    noise: tuple[float, float, float] | None = None,
    description: str | None = None,
) -> SuiteScenario:
    """The suite's record of a loaded ``track`` scenario (``noise``: its own sensor noise)."""
    if scenario.path is None or scenario.posture is None:
        raise AntislipInputError(f"suite scenario {name!r} is not a track scenario")
    if description is None:
        description = SCENARIOS[name][0] if name in SCENARIOS else ""
    return SuiteScenario(
        name=name,
        description=description,
        tracking=TrackingConfig(
            plant=scenario.plant_config(),
            path=scenario.path,
            posture=scenario.posture,
            extra_time=scenario.extra_time,
        ),
        tags=scenario.tags,
        noise=noise,
        faults=scenario.faults if noise is not None else NO_FAULTS,
    )


_NOISE_KEYS = ("noise_v", "noise_omega", "noise_wheel")


def user_scenario(path: Path, suite_noise: tuple[float, float, float] = NOISE) -> SuiteScenario:
    """A user's ``track`` scenario file as a suite scenario named after the file's stem.

    Its ``[faults]`` noise values replace the suite's default noise for it (a key it leaves
    out keeps the suite's value); its other faults run too; the noise seed is the suite's
    per seed. It must be a ``tyre`` run (the suite's controllers are designed on that
    plant, and its figures read the surface's peak friction). Bad input: one line.
    """
    scn = load_scenario(path)
    where = f"{path}: "
    if scn.kind != "track":
        raise AntislipInputError(f"{where}a suite scenario is kind = 'track', not {scn.kind!r}")
    if scn.variant != "tyre":
        raise AntislipInputError(
            f"{where}plant.variant = {scn.variant!r}: the suite runs the 'tyre' plant only"
        )
    given = read_scenario_file(path).get("faults", {})
    given = given if isinstance(given, dict) else {}
    noise = tuple(
        float(getattr(scn.faults, k)) if k in given else suite_noise[n]
        for n, k in enumerate(_NOISE_KEYS)
    )
    return suite_scenario(path.stem, scn, (noise[0], noise[1], noise[2]), f"user file {path.name}")


def load_suite(folder: Path, names: Sequence[str] = SCENARIO_NAMES) -> list[SuiteScenario]:
    """Read the scenario files of ``names`` from ``folder`` as ``antislip run`` would."""
    return [suite_scenario(n, load_scenario(folder / f"{n}.toml")) for n in names]


__all__ = [
    "SCENARIOS",
    "SCENARIO_NAMES",
    "load_suite",
    "name_list",
    "path_points",
    "suite_command",
    "scenario_text",
    "suite_scenario",
    "user_scenario",
    "write_scenarios",
]


# -- the command ------------------------------------------------------------------------------


def _grip_map(sc: SuiteScenario, n: int = 120) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The peak friction coefficient on a grid around the scenario's path (for its figure)."""
    pts = path_points(sc)
    lo = pts.min(axis=0) - 1.5
    hi = pts.max(axis=0) + 1.5
    xs = np.linspace(lo[0], hi[0], n)
    ys = np.linspace(lo[1], hi[1], n)
    from antislip.experiments.suite_plots import grip_grid  # matplotlib: not for --help

    return xs, ys, grip_grid(xs, ys, sc.tracking.plant.road.arrays)


def path_points(sc: SuiteScenario) -> np.ndarray:
    """(x, y) of the reference path of a scenario, 400 points from start to end."""
    pa = sc.tracking.path.packed()
    s = np.linspace(0.0, sc.tracking.path.length, 400)
    return np.array([path_point(v, pa)[:2] for v in s])


def name_list(text: str | None, flag: str) -> list[str] | None:
    """``--controllers`` / ``--scenarios`` as names: None (not given) is all of them; an
    empty list, an empty name or a name given twice is refused in one line (an empty list is
    not "all", and a name twice would run it twice)."""
    if text is None:
        return None
    names = [n.strip() for n in text.split(",")]
    if not text.strip() or any(not n for n in names):
        raise AntislipInputError(
            f"{flag} {text!r}: give comma-separated names (leave the flag out for all)"
        )
    twice = [n for i, n in enumerate(names) if n in names[:i]]
    if twice:
        raise AntislipInputError(f"{flag} {text!r}: {twice[0]!r} is given twice")
    return names


def suite_command(
    out: Path,
    *,
    controllers: Sequence[str] | None = None,
    scenarios: Sequence[str] | None = None,
    seeds: int = 20,
    seed: int = 0,
    noise: tuple[float, float, float] = NOISE,
    figures: bool = True,
    redesign: bool = False,
    threads: int | None = None,
    command: str = "antislip suite",
    say: Callable[[str], None] = lambda _m: None,
    progress: Callable[[int, int], None] | None = None,
    dask: str | None = None,
    chunk: int = SUITE_CHUNK,
    on_chunk: Callable[[int], None] | None = None,
    scenario_files: Sequence[str | Path] = (),
    stress: Mapping[str, Sequence[float]] | None = None,
) -> SuiteResult:
    """Write the scenario files, design the controllers, run the suite, write its report.

    Everything goes into ``out`` at the end (staged, as every result folder): the scenario
    files (``NAME.toml``), ``designs.json``, ``leaderboard.csv``, ``SUITE.md`` and the
    figures ``suite_NAME.png``. The runs go in chunks, here or on Dask (``dask``:
    ``ADDRESS`` or ``local:N``), each kept in ``OUT/chunks`` as it finishes: the same command
    run again after a kill goes on from there and writes the same files.
    ``scenario_files`` are users' own ``track`` files ([`user_scenario`][]), run beside
    the built-in scenarios; ``scenarios`` selects among both (by name, a file's name being its
    stem). ``stress`` (axis -> multipliers) also runs every stress cell
    ([`suite_stress`][antislip.experiments.suite_stress]) and writes ``stress_CONTROLLER.png``.
    """
    from antislip.experiments.chunks import STORE_NAME
    from antislip.experiments.distributed import make_runner, parse_address

    if dask is not None:
        parse_address(dask)  # a bad address is one line before any design or run

    own: dict[str, SuiteScenario] = {}
    files: dict[str, Path] = {}
    for f in scenario_files:
        sc = user_scenario(Path(f), noise)
        files[sc.name] = Path(f)
        if sc.name in SCENARIOS or sc.name in own:
            raise AntislipInputError(
                f"{f}: scenario name {sc.name!r} (the file's stem) is taken; rename the file"
            )
        own[sc.name] = sc
    every = [*SCENARIO_NAMES, *own]
    names = list(every if scenarios is None else scenarios)
    for n in names:
        if n not in every:
            raise AntislipInputError(f"unknown suite scenario {n!r}; allowed: {', '.join(every)}")
    builtin = [n for n in names if n in SCENARIOS]
    chosen = list(SUITE_CONTROLLERS if controllers is None else controllers)
    seeds = _validate.integer("seeds", seeds, 1, 10_000)
    with io.ResultFolder(out) as rf:
        write_scenarios(rf.stage, builtin, seed)
        loaded = dict(zip(builtin, load_suite(rf.stage, builtin), strict=True))
        for n in own:
            if n in names:  # the file as run, beside the built-in ones
                io.write_text(rf.stage / f"{n}.toml", files[n].read_text())
        suite = [loaded[n] if n in loaded else own[n] for n in names]
        designs = design_baselines(progress=say) if redesign else stored_designs()
        entries, notes = suite_entries(designs, chosen, progress=say)
        if not entries:
            raise AntislipInputError("no suite controller is left to run: " + "; ".join(notes))
        say(f"running {len(suite)} scenarios x {len(entries)} controllers x {seeds} seeds")
        with make_runner(dask, threads) as runner:
            result = run_suite(
                suite,
                entries,
                seeds=seeds,
                seed=seed,
                noise=noise,
                threads=threads,
                progress=progress,
                runner=runner,
                store=rf.folder / STORE_NAME,
                chunk=chunk,
                examples=figures,
                on_chunk=on_chunk,
                replace_other=True,  # another suite in OUT is replaced, as it always was
                stress=stress,
            )
        io.write_json(rf.stage / "designs.json", designs.to_dict())
        by_name = {sc.name: sc for sc in suite}
        write_suite_files(
            result,
            rf.stage,
            command=command,
            figures=figures,
            grip_map=lambda n: _grip_map(by_name[n]),
            path_xy=lambda n: path_points(by_name[n]),
            notes=notes,
        )
    return result
