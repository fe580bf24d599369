"""The scenario record: what a run is made of, every default filled in.

A scenario names the kind of run (``simulate``: open-loop torques; ``learn``: Simulation-1
style velocity commands for the adaptive critic; ``track``: the left-turn path tracking of
Section 4; ``reproduce``: the paper reproduction; ``montecarlo``: a Monte Carlo study) and
everything it needs: the robot (Table 1 by default), the slip variant, the road, the sampling
interval, the disturbance, the velocity controller and its settings, seeds, lengths and the
output folder.

This module holds the frozen records ([`Scenario`][] and its ``*Spec`` parts), the
constants of the file format (the kinds, the tables each kind reads, the limits) and the
defaults. [`antislip.config.loading`][] reads a file into a [`Scenario`][];
[`Scenario.to_toml`][] writes it back with [`antislip.config.toml_text`][].
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import MISSING, dataclass, field, fields
from typing import Any

from antislip.config.checks import bad, to_floats
from antislip.config.keys import key, write_keys
from antislip.config.plant_keys import OutputSpec, PlantSpec
from antislip.control.baselines import FuzzyVelocityParams, PIParams
from antislip.control.dhp_controller import DHPSettings
from antislip.control.gains import DESIGNED_FUZZY, DESIGNED_PI
from antislip.control.path import PathParams
from antislip.control.posture import PostureParams
from antislip.control.registry import REGISTRY, BuildContext, VelocityControllerSpec
from antislip.limits import MAX_EXTRA_TIME, MAX_STEPS, MAX_SUBSTEPS, MAX_ZONES
from antislip.loops.faults import NO_FAULTS, Faults
from antislip.model.params import VehicleParams
from antislip.model.plant import PlantConfig
from antislip.model.roads import AntiSlipField, Polygon, Rectangle, parse_road
from antislip.model.surfaces import SURFACES, Surface
from antislip.names import CONTROLLERS, STUDIES
from antislip.names import VARIANTS as NAMED_VARIANTS

#: The kinds of run a scenario file describes (``kind = "learn"``).
KINDS = ("simulate", "learn", "track", "reproduce", "montecarlo")
#: The tables each kind reads; any other known table is an error for that kind.
SECTIONS: dict[str, tuple[str, ...]] = {
    "simulate": ("output", "vehicle", "plant", "road", "simulate"),
    "learn": ("output", "vehicle", "plant", "road", "controller", "learn", "faults"),
    "track": (
        "output",
        "vehicle",
        "plant",
        "road",
        "path",
        "posture",
        "controller",
        "track",
        "faults",
    ),
    "reproduce": ("output", "vehicle", "controller", "reproduce"),
    "montecarlo": ("output", "montecarlo"),
}
ALL_SECTIONS: tuple[str, ...] = ("output", "vehicle", "plant", "road", "simulate", "learn")
ALL_SECTIONS += ("track", "path", "posture", "controller", "reproduce", "faults", "montecarlo")
#: ``tags`` (kind ``track`` only): what a benchmark-suite scenario tests (``slip``, ``stop``,
#: ``no-slip``), which decides the figure it is ranked by (docs/suite.md).
SCENARIO_TAGS = ("slip", "stop", "no-slip")
TOP_KEYS = ("kind", "seed", "tags", *ALL_SECTIONS)
DEFAULT_OUTPUT = {
    "simulate": "out/simulate",
    "learn": "out/learn",
    "track": "out/track",
    "reproduce": "report",
    "montecarlo": "out/montecarlo",
}
DEFAULT_ROAD = {"simulate": "road1", "learn": "constant:1.0", "track": "road1"}


def controller_names(kind: str) -> tuple[str, ...]:
    """The velocity controllers a scenario of ``kind`` may name (the registered ones)."""
    return REGISTRY.learning_names() if kind == "learn" else REGISTRY.names()


def controller_keys(kind: str) -> tuple[str, ...]:
    """The keys of a ``kind`` scenario's ``[controller]`` table (every registered table's
    for ``track``)."""
    if kind == "track":
        return ("name", "weights", "pretrain_steps", *(t.name for t in REGISTRY.tables()))
    return ("name", "weights", "dhp") if kind == "learn" else ("weights", "dhp")


#: The built-in controllers' names and keys by kind (:func:`controller_names`,
#: :func:`controller_keys` see a controller registered later too).
CONTROLLER_NAMES = {k: controller_names(k) for k in ("learn", "track")}
CONTROLLER_KEYS = {k: controller_keys(k) for k in ("learn", "track", "reproduce")}
SIMULATION1_COMMANDS = "simulation1"
#: Simulation 1 steps a ``track`` run pretrains the adaptive critic with (no weights given).
DEFAULT_PRETRAIN_STEPS = 10_000
#: Names of the files a result folder gets beside the results.
SCENARIO_FILE = "scenario.toml"
COPIED_NAMES = {
    "weights": "initial_weights.npz",
    "commands": "commands.csv",
    "torque_csv": "torques.csv",
}


def field_default(cls: type, name: str) -> Any:
    """The default value of field ``name`` of the dataclass ``cls``.

    Parameters
    ----------
    cls : type
        A dataclass (a record such as [`PlantConfig`][] or a ``*Spec``).
    name : str
        One of its fields.

    Returns
    -------
    Any
        The field's default, or a fresh value of its ``default_factory``.

    Raises
    ------
    KeyError
        If ``cls`` has no such field or the field has no default.
    """
    for f in fields(cls):
        if f.name == name:
            if f.default is not MISSING:
                return f.default
            if f.default_factory is not MISSING:
                return f.default_factory()
            break
    raise KeyError(f"{cls.__name__}.{name} has no default")


# --- the record ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class RoadSpec:
    """The road of a scenario: a base field (built-in or constant) with user zones over it.

    Parameters
    ----------
    name : str
        ``road1``, ``road2``, ``road3`` (Section 4), ``constant:RHO``, ``surface:NAME``
        (one tyre surface everywhere) or ``zones`` (the user's zones on a plain ground of
        factor ``default``). Zones give ``rho``, ``surface`` or both.
    default : float
        Anti-slip factor where no zone applies; only used with ``name = "zones"``.
    smoothing : float
        Width [m] of the blend at rectangle edges (0: hard boundaries).
    rectangles, polygons : tuple
        User zones, laid over the base in order (rectangles first; the last one wins).
    """

    name: str
    default: float = 1.0
    smoothing: float = 0.0
    rectangles: tuple[Rectangle, ...] = ()
    polygons: tuple[Polygon, ...] = ()

    def field(self) -> AntiSlipField:
        """The anti-slip field rho(x, y)."""
        if self.name == "zones":
            base = AntiSlipField(default=self.default, smoothing=self.smoothing, name="zones")
        else:
            base = parse_road(self.name, smoothing=self.smoothing)
        if not (self.rectangles or self.polygons):
            return base
        n = len(self.rectangles) + len(self.polygons)
        return AntiSlipField(
            default=base.default,
            rectangles=base.rectangles + self.rectangles,
            polygons=self.polygons,
            smoothing=self.smoothing,
            name=base.name if self.name == "zones" else f"{base.name} + {n} zones",
            surface=base.surface,
        )

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name}
        if self.name == "zones":
            out["default"] = self.default
        out["smoothing"] = self.smoothing
        out["rectangles"] = [
            {"x_min": z.x_min, "x_max": z.x_max, "y_min": z.y_min, "y_max": z.y_max, "rho": z.rho}
            | surface_entry(z.surface)
            for z in self.rectangles
        ]
        out["polygons"] = [
            {"vertices": [list(v) for v in p.vertices], "rho": p.rho} | surface_entry(p.surface)
            for p in self.polygons
        ]
        return out


def surface_entry(surface: Surface | None) -> dict[str, str]:
    """A zone's ``surface`` key as a scenario file writes it (none when the zone has none)."""
    if surface is None:
        return {}
    if SURFACES.get(surface.name) == surface:
        return {"surface": surface.name}
    return {"surface": f"{surface.c1!r},{surface.c2!r},{surface.c3!r},{surface.k_y!r}"}


@dataclass(frozen=True)
class SimulateSpec:
    """Open-loop torques: exactly one of ``torque``, ``torque_steps``, ``torque_csv``."""

    torque: tuple[float, float] | None = key(
        (2.0, 2.0), kind="floats", n=2, help="constant torques", unit="N m", flag="--torque",
        metavar="TAU_L,TAU_R",
    )  # fmt: skip
    torque_steps: str | None = key(
        None, kind="str", help="stepped torques, e.g. '0:2,2;3:4,1'", flag="--steps",
        metavar="T:TL,TR;...", default_text="",
    )  # fmt: skip
    torque_csv: str | None = key(
        None, kind="path", help="CSV with header t,tau_l,tau_r (held until the next row)",
        flag="--torque-csv", metavar="FILE", default_text="",
    )  # fmt: skip
    duration: float = key(8.0, kind="float", lo=0.0, help="simulated time", unit="s",
                          flag="--duration")  # fmt: skip
    start: tuple[float, float, float] = key(
        (0.0, 0.0, 0.0), kind="floats", n=3, help="initial pose", unit="m, m, rad",
        flag="--start", metavar="X,Y,THETA",
    )  # fmt: skip


@dataclass(frozen=True)
class LearnSpec:
    """Velocity commands for the adaptive critic: Simulation 1's, or a CSV held piecewise."""

    steps: int = key(10_000, kind="int", lo=1, hi=MAX_STEPS, help="sampling steps",
                     flag="--steps")  # fmt: skip
    decimation: int = key(10, kind="int", lo=1, help="log weights every N steps",
                          flag="--decimation")  # fmt: skip
    commands: str = key(SIMULATION1_COMMANDS, kind="path", words=(SIMULATION1_COMMANDS,))


@dataclass(frozen=True)
class ControllerSpec:
    """The velocity controller and its settings (only ``name``'s settings are used).

    ``extra`` holds the records of the tables of controllers registered beyond the built-in
    ones ([`antislip.control.registry`][]), as (table name, record) pairs.
    """

    name: str = "dhp"
    weights: str | None = None
    pretrain_steps: int = 0
    dhp: DHPSettings = field(default_factory=DHPSettings)
    pi: PIParams = DESIGNED_PI
    fuzzy: FuzzyVelocityParams = DESIGNED_FUZZY
    extra: tuple[tuple[str, Any], ...] = ()

    def tables(self) -> dict[str, Any]:
        """Table name -> its record, for every table the scenario holds."""
        return {"dhp": self.dhp, "pi": self.pi, "fuzzy": self.fuzzy, **dict(self.extra)}

    def table_dict(self) -> dict[str, Any]:
        """The table ``name`` reads, as a scenario file writes it (none if it reads none)."""
        table = REGISTRY.get(self.name).table
        if table is None:
            return {}
        rec = self.tables()[table.name]
        values = rec.to_dict() if hasattr(rec, "to_dict") else dataclasses.asdict(rec)
        return {table.name: {k: v for k, v in values.items() if k not in table.plant_keys}}


@dataclass(frozen=True)
class ReproduceSpec:
    """What the paper reproduction runs (``experiments.reproduce.ReproduceConfig``)."""

    sim1_steps: int = key(10_000, kind="int", lo=1, hi=MAX_STEPS, help="Simulation 1 length",
                          flag="--sim1-steps")  # fmt: skip
    variants: tuple[str, ...] = key(("paper", "traction"), kind="names", choices=NAMED_VARIANTS,
                                    help="slip variants", flag="--variants")  # fmt: skip
    controllers: tuple[str, ...] = key(("fuzzy", "pi", "dhp"), kind="names", choices=CONTROLLERS)


def _range(key_path: str, value: object) -> tuple[float, float]:
    """[lo, hi] with 0 < lo <= hi."""
    lo, hi = to_floats(key_path, value, 2)
    if not lo > 0.0 or hi < lo:
        raise bad(key_path, value, "must be [lo, hi] with 0 < lo <= hi")
    return lo, hi


@dataclass(frozen=True)
class MonteCarloSpec:
    """A Monte Carlo study ([`run_montecarlo`][antislip.experiments.montecarlo.run_montecarlo]).

    Its ``seed`` is the scenario's top-level one.

    ``steps`` and ``variant`` are for ``study = "sim1"``; the ranges, ``variants``,
    ``controllers``, ``dhp_seed`` and ``weights`` (absolute path or None) for ``"sim2"``.
    """

    study: str = key("sim1", kind="str", choices=STUDIES,
                     help="sim1 (seeds) or sim2 (random roads)", flag="--study")  # fmt: skip
    runs: int = key(100, kind="int", lo=1, hi=1_000_000, help="seeds or roads", flag="--runs")
    steps: int = key(10_000, kind="int", lo=1, hi=MAX_STEPS, help="sim1: steps per run",
                     flag="--steps")  # fmt: skip
    variant: str = key("paper", kind="str", choices=NAMED_VARIANTS, help="sim1: slip variant",
                       flag="--variant")  # fmt: skip
    rho_range: tuple[float, float] = key(
        (0.2, 1.0), kind="floats", n=2, conv=_range, flag="--rho-range", metavar="LO,HI",
        help="sim2: range of the random anti-slip factors, in (0, 1]",
    )  # fmt: skip
    width_range: tuple[float, float] = key(
        (1.0, 4.0), kind="floats", n=2, conv=_range, flag="--width-range", metavar="LO,HI",
        help="sim2: range of the inner band widths", unit="m",
    )  # fmt: skip
    variants: tuple[str, ...] = key(("paper", "traction"), kind="names", choices=NAMED_VARIANTS,
                                    help="sim2: slip variants", flag="--variants")  # fmt: skip
    controllers: tuple[str, ...] = key(("fuzzy", "pi", "dhp"), kind="names", choices=CONTROLLERS,
                                       help="sim2: velocity controllers",
                                       flag="--controllers")  # fmt: skip
    dhp_seed: int = key(0, kind="int", help="sim2: Simulation 1 seed for DHP", flag="--dhp-seed")
    weights: str | None = key(None, kind="path", help="sim2: DHP start weights file",
                              flag="--weights", default_text="default: Simulation 1")  # fmt: skip


@dataclass(frozen=True)
class TrackSpec:
    """The ``[track]`` table of a ``track`` scenario (besides the path and the posture)."""

    extra_time: float = key(2.0, kind="float", lo=0.0, lo_open=False, hi=MAX_EXTRA_TIME,
                            unit="s", help="time run on after the path ends",
                            flag="--extra-time")  # fmt: skip


#: The record of each table whose keys are declared with :func:`~antislip.config.keys.key`
#: (or, below this layer, :func:`~antislip._validate.declared`): read, written, flagged and
#: set from the declarations.
KEYED_TABLES: dict[str, type] = {
    "output": OutputSpec,
    "plant": PlantSpec,
    "faults": Faults,
    "simulate": SimulateSpec,
    "learn": LearnSpec,
    "track": TrackSpec,
    "reproduce": ReproduceSpec,
    "montecarlo": MonteCarloSpec,
}


def keyed_record(table: str) -> type:
    """The record of the keyed table ``table`` (`KEYED_TABLES`)."""
    return KEYED_TABLES[table]


@dataclass(frozen=True)
class Scenario:
    """A whole run, resolved from a scenario file with every default filled in.

    Tables a kind does not use are ``None`` (``plant``/``road`` for ``reproduce``, and so on).
    Paths (``controller.weights``, ``learn.commands``, ``simulate.torque_csv``) are absolute.
    """

    kind: str
    seed: int = 0
    output: str = "out"
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    plant: PlantSpec = PlantSpec()
    road: RoadSpec | None = None
    simulate: SimulateSpec | None = None
    learn: LearnSpec | None = None
    path: PathParams | None = None
    posture: PostureParams | None = None
    track: TrackSpec | None = None
    controller: ControllerSpec | None = None
    reproduce: ReproduceSpec | None = None
    faults: Faults = NO_FAULTS
    montecarlo: MonteCarloSpec | None = None
    tags: tuple[str, ...] = ()
    source: str | None = field(default=None, compare=False)

    # -- what the existing APIs take -----------------------------------------------------------
    @property
    def variant(self) -> str:
        """``plant.variant``: the slip model."""
        return self.plant.variant

    @property
    def T(self) -> float:  # noqa: N802 (the paper's symbol)
        """``plant.T``: the sampling interval [s]."""
        return self.plant.T

    @property
    def substeps(self) -> int:
        """``plant.substeps``: RK4 sub-steps per interval."""
        return self.plant.substeps

    @property
    def disturbance(self) -> tuple[float, float]:
        """``plant.disturbance``: bounds of the uniform disturbance [N, N m]."""
        return self.plant.disturbance

    @property
    def disturbance_seed(self) -> int:
        """``plant.disturbance_seed``: seed of the disturbance."""
        return self.plant.disturbance_seed

    @property
    def extra_time(self) -> float:
        """``track.extra_time`` [s]: time run on after the path ends."""
        return (self.track or TrackSpec()).extra_time

    def velocity_spec(self, start: Any = None) -> VelocityControllerSpec:
        """The compiled spec of the scenario's velocity controller (``start``: the
        [`DHPController`][antislip.control.dhp_controller.DHPController] a learning one starts from;
        fresh weights from ``seed`` if None)."""
        ctl = self.controller or ControllerSpec()
        context = BuildContext(None, self.vehicle, self.T, self.seed, start)
        return REGISTRY.spec_for(ctl.name, ctl.tables(), context)

    def plant_config(self) -> PlantConfig:
        """The simulated robot and its ground."""
        road = (self.road or RoadSpec("constant:1.0")).field()
        return PlantConfig(params=self.vehicle, road=road, **self.plant.config_values())

    # -- writing ---------------------------------------------------------------------------------
    def to_dict(self, relative_to: str | os.PathLike[str] | None = None) -> dict[str, Any]:
        """The resolved scenario as plain TOML values; paths relative to ``relative_to``."""

        def rel(p: str) -> str:
            if relative_to is None:
                return p
            try:
                return os.path.relpath(p, relative_to)
            except ValueError:  # another drive
                return p

        out: dict[str, Any] = {"kind": self.kind, "seed": self.seed}
        if self.tags:
            out["tags"] = list(self.tags)
        out["output"] = write_keys(OutputSpec(self.output), rel)
        if "vehicle" in SECTIONS[self.kind]:
            out["vehicle"] = self.vehicle.to_dict()
        if self.road is not None:
            out["plant"] = write_keys(self.plant, rel)
            out["road"] = self.road.to_dict()
        if self.simulate is not None:
            out["simulate"] = write_keys(self.simulate, rel)
        if self.learn is not None:
            out["learn"] = write_keys(self.learn, rel)
        if self.path is not None and self.posture is not None:
            out["path"] = self.path.to_dict()
            out["posture"] = dataclasses.asdict(self.posture)
            out["track"] = write_keys(self.track or TrackSpec(), rel)
        if self.controller is not None:
            c = self.controller
            learns = REGISTRY.get(c.name).learns
            ctl: dict[str, Any] = {}
            if self.kind != "reproduce":
                ctl["name"] = c.name
            if learns and c.weights is not None:
                ctl["weights"] = rel(c.weights)
            if self.kind == "track" and learns and c.weights is None:
                ctl["pretrain_steps"] = c.pretrain_steps
            out["controller"] = ctl | c.table_dict()
        if "faults" in SECTIONS[self.kind]:
            out["faults"] = write_keys(self.faults, rel)
        if self.montecarlo is not None:
            out["montecarlo"] = write_keys(self.montecarlo, rel)
        if self.reproduce is not None:
            out["reproduce"] = write_keys(self.reproduce, rel)
        return out

    def to_toml(self, relative_to: str | os.PathLike[str] | None = None) -> str:
        """The resolved scenario as TOML text (read back by [`load_scenario`][] exactly)."""
        from antislip.config.toml_text import dumps_toml

        head = f"# antislip scenario, resolved: every default filled in ({self.kind} run)\n"
        return head + dumps_toml(self.to_dict(relative_to))


__all__ = [
    "SCENARIO_TAGS",
    "ALL_SECTIONS",
    "CONTROLLER_KEYS",
    "CONTROLLER_NAMES",
    "COPIED_NAMES",
    "DEFAULT_OUTPUT",
    "DEFAULT_PRETRAIN_STEPS",
    "DEFAULT_ROAD",
    "KINDS",
    "MAX_EXTRA_TIME",
    "MAX_STEPS",
    "MAX_SUBSTEPS",
    "MAX_ZONES",
    "SCENARIO_FILE",
    "SECTIONS",
    "SIMULATION1_COMMANDS",
    "TOP_KEYS",
    "ControllerSpec",
    "LearnSpec",
    "MonteCarloSpec",
    "ReproduceSpec",
    "RoadSpec",
    "Scenario",
    "SimulateSpec",
    "TrackSpec",
    "controller_keys",
    "controller_names",
    "field_default",
]
