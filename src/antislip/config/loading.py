"""Resolving a scenario: the raw tables of a file, with overrides, into a checked [`Scenario`][].

`load_scenario` reads a file (`read_scenario_file`), lays
the overrides over it and validates every table into a frozen
[`Scenario`][antislip.config.records.Scenario] with every default filled in; the defaults are the
records' own ([`PlantConfig`][antislip.model.plant.PlantConfig], the ``*Spec`` records,
[`DHPSettings`][antislip.control.dhp_controller.DHPSettings], ...). Files the scenario names
(weights, command and torque CSVs) are read now, so a bad one fails before a run starts.

Every problem ends in one `AntislipInputError` line naming the file,
the key path (for example ``vehicle.m_c``), the value found and what is allowed; unknown keys
get a "did you mean" suggestion.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from antislip._validate import RHO_MIN
from antislip.config.checks import (
    Table,
    all_numbers,
    bad,
    field_names,
    path_in,
    record,
    suggest,
    to_float,
    to_int,
    to_names,
    to_str,
    to_vertices,
)
from antislip.config.dhp_keys import dhp_settings, weights_file
from antislip.config.keys import converters, keys_of, read_keys
from antislip.config.plant_keys import PlantSpec
from antislip.config.reading import apply_overrides, read_command_csv, read_scenario_file
from antislip.config.records import (
    ALL_SECTIONS,
    DEFAULT_OUTPUT,
    DEFAULT_PRETRAIN_STEPS,
    DEFAULT_ROAD,
    KINDS,
    MAX_STEPS,
    MAX_ZONES,
    SCENARIO_TAGS,
    SECTIONS,
    SIMULATION1_COMMANDS,
    TOP_KEYS,
    ControllerSpec,
    LearnSpec,
    MonteCarloSpec,
    RoadSpec,
    Scenario,
    SimulateSpec,
    controller_keys,
    controller_names,
    field_default,
    keyed_record,
)
from antislip.control.dhp_controller import DHPSettings
from antislip.control.dhp_settings import DEPLOY_PRETRAIN_STEPS
from antislip.control.path import PathParams
from antislip.control.posture import PostureParams
from antislip.control.registry import REGISTRY, ParamTable
from antislip.errors import AntislipInputError
from antislip.model.params import VehicleParams
from antislip.model.plant import PlantConfig
from antislip.model.roads import ROAD_ZONE_VALUES, Polygon, Rectangle
from antislip.model.surfaces import parse_surface_key


def load_scenario(
    path: str | os.PathLike[str] | None = None, overrides: Mapping[str, Any] | None = None
) -> Scenario:
    """Read, override and validate a scenario; ``path = None`` starts from an empty file.

    ``overrides`` maps dotted key paths (``"plant.T"``) to values, applied before validation.
    Relative paths inside the file are relative to the file's folder; relative paths in
    ``overrides`` are relative to the working directory.

    Parameters
    ----------
    path : str or path-like, optional
        The scenario file (TOML).
    overrides : Mapping, optional
        Dotted key path -> value, laid over the file
        ([`apply_overrides`][antislip.config.reading.apply_overrides]).

    Returns
    -------
    Scenario
        The resolved scenario, every default filled in.

    Raises
    ------
    AntislipInputError
        One line naming the file, the key path, the value found and what is allowed.
    """
    where = f"{os.fspath(path)}: " if path is not None else ""
    try:
        raw = read_scenario_file(path) if path is not None else {}
        if isinstance(raw.get("road"), str):  # shorthand: road = "road2"
            raw["road"] = {"name": raw["road"]}
        apply_overrides(raw, overrides or {})
        base = Path(path).resolve().parent if path is not None else Path.cwd()
        return _resolve(raw, base, os.fspath(path) if path is not None else None)
    except AntislipInputError as exc:
        raise AntislipInputError(f"{where}{exc}") from None


def _resolve(raw: dict[str, Any], base: Path, source: str | None) -> Scenario:
    """The scenario of the raw tables ``raw``; relative paths are taken from ``base``."""
    top = Table(raw, "", TOP_KEYS)
    need = f"one of {', '.join(map(repr, KINDS))}"
    kind = top.get("kind", lambda k, v: to_str(k, v, KINDS), need=need)
    for sec in ALL_SECTIONS:
        if sec in raw and sec not in SECTIONS[kind]:
            users = [k for k in KINDS if sec in SECTIONS[k]]
            raise AntislipInputError(
                f"[{sec}] is not used by kind = {kind!r} (it belongs to kind "
                f"{' or '.join(map(repr, users))}); remove it"
            )
    seed = top.get("seed", lambda k, v: to_int(k, v, 0), field_default(Scenario, "seed"))
    out_cls = keyed_record("output")
    out_t = top.sub("output", keys_of(out_cls))
    output = out_t.get("folder", converters(out_cls, base)["folder"], DEFAULT_OUTPUT[kind])
    veh_t = top.sub("vehicle", field_names(VehicleParams))
    vehicle = record(veh_t, VehicleParams, VehicleParams(), all_numbers(VehicleParams))
    scn: dict[str, Any] = {"kind": kind, "seed": seed, "output": output, "vehicle": vehicle}
    if "tags" in raw:
        if kind != "track":
            raise AntislipInputError(f"tags belong to kind = 'track', not {kind!r}; remove them")
        scn["tags"] = to_names("tags", raw["tags"], SCENARIO_TAGS)
    if "plant" in SECTIONS[kind]:
        plc = keyed_record("plant")
        scn["plant"] = plc(**read_keys(top.sub("plant", keys_of(plc)), plc, plc(), base))
        scn["road"] = _road(top, DEFAULT_ROAD[kind])
    T = scn["plant"].T if "plant" in scn else PlantSpec().T
    if kind == "simulate":
        sim = keyed_record("simulate")
        scn["simulate"] = _simulate(top.sub("simulate", keys_of(sim)), base, T, sim)
    if kind == "learn":
        lrn = keyed_record("learn")
        scn["learn"] = _learn(top.sub("learn", _learn_keys(lrn)), base, T, lrn)
    if kind == "track":
        scn["path"] = record(
            top.sub("path", field_names(PathParams)),
            PathParams,
            PathParams(),
            all_numbers(PathParams),
        )
        scn["posture"] = record(
            top.sub("posture", field_names(PostureParams)),
            PostureParams,
            PostureParams(),
            all_numbers(PostureParams),
        )
        trk = keyed_record("track")
        scn["track"] = trk(**read_keys(top.sub("track", keys_of(trk)), trk, trk(), base))
        n = math.ceil((scn["path"].duration + scn["track"].extra_time) / T)
        if n > MAX_STEPS:
            raise AntislipInputError(
                f"path and track.extra_time take {n} steps of plant.T = {T:g} s; "
                f"at most {MAX_STEPS}"
            )
    if "controller" in SECTIONS[kind]:
        variant = scn["plant"].variant if "plant" in scn else ""
        scn["controller"] = _controller(top, kind, base, vehicle, T, variant)
    if "faults" in SECTIONS[kind]:
        flc = keyed_record("faults")
        scn["faults"] = record(top.sub("faults", keys_of(flc)), flc, flc(), converters(flc, base))
    if kind == "reproduce":
        cls = keyed_record("reproduce")
        rep = top.sub("reproduce", keys_of(cls))
        scn["reproduce"] = cls(**read_keys(rep, cls, cls(), base))
    if kind == "montecarlo":
        mc = keyed_record("montecarlo")
        scn["montecarlo"] = _montecarlo(top.sub("montecarlo", keys_of(mc)), base, mc)
    return Scenario(**scn, source=source)


def _montecarlo(t: Table, base: Path, cls: type) -> MonteCarloSpec:
    d = cls()
    rho = t.get("rho_range", keys_of(cls)["rho_range"].converter(base), d.rho_range)
    if rho[1] > 1.0:
        raise bad(t.key("rho_range"), list(rho), "must lie in (0, 1]")
    # Monte Carlo studies run the Table-1 robot at T = 0.01 s (PlantConfig's defaults).
    plant = PlantConfig()
    weights = weights_file(t, base, plant.params, plant.T)
    values = read_keys(t, cls, d, base, skip=("rho_range", "weights"))
    return cls(**values, rho_range=rho, weights=weights)


def _road(top: Table, default_name: str) -> RoadSpec:
    t = top.sub("road", ("name", "default", "smoothing", "rectangles", "polygons"))

    def name_conv(k: str, v: object) -> str:
        builtin = (*ROAD_ZONE_VALUES, "zones")
        allowed = f"allowed: {', '.join(map(repr, builtin))}, 'surface:NAME' or 'constant:RHO'"
        allowed += f" with RHO in [{RHO_MIN:g}, 1]"
        if not isinstance(v, str):
            raise bad(k, v, allowed)
        if v.startswith("surface:") and parse_surface_key(k, v):
            return v
        if v.startswith("constant:"):
            try:
                rho = float(v.split(":", 1)[1])
            except ValueError:
                raise bad(k, v, allowed) from None
            if not RHO_MIN <= rho <= 1.0:  # also refuses nan
                raise bad(k, v, allowed)
            return f"constant:{rho!r}"
        if v not in builtin:
            raise bad(k, v, allowed + suggest(v, builtin))
        return v

    name = t.get("name", name_conv, default_name)
    if t.has("default") and name != "zones":
        raise bad("road.default", t.data["default"], 'only used with road.name = "zones"')
    default = t.get(
        "default", lambda k, v: to_float(k, v, lo=0.0, hi=1.0), field_default(RoadSpec, "default")
    )
    smoothing = t.get(
        "smoothing",
        lambda k, v: to_float(k, v, lo=0.0, lo_open=False),
        field_default(RoadSpec, "smoothing"),
    )
    rects: list[Rectangle] = []
    polys: list[Polygon] = []
    for kind, out in (("rectangles", rects), ("polygons", polys)):
        items = t.data.get(kind, [])
        if not isinstance(items, list) or not all(isinstance(x, dict) for x in items):
            raise bad(f"road.{kind}", items, f"must be an array of tables ([[road.{kind}]])")
        if len(items) > MAX_ZONES:
            raise bad(f"road.{kind}", f"{len(items)} zones", f"at most {MAX_ZONES}")
        for i, item in enumerate(items):
            key = f"road.{kind}[{i}]"
            if kind == "rectangles":
                z = Table(item, key, ("x_min", "x_max", "y_min", "y_max", "rho", "surface"))
                b = {
                    n: z.get(n, lambda k, v: to_float(k, v, allow_inf=True))
                    for n in ("x_min", "x_max", "y_min", "y_max")
                }
                srf = z.get("surface", parse_surface_key, None)
                rho = z.get("rho", lambda k, v: to_float(k, v, lo=0.0, hi=1.0), None)
                if not (b["x_min"] < b["x_max"] and b["y_min"] < b["y_max"]):
                    raise bad(key, item, "needs x_min < x_max and y_min < y_max")
                out.append(Rectangle(rho=rho, surface=srf, **b))  # type: ignore[arg-type]
            else:
                z = Table(item, key, ("vertices", "rho", "surface"))
                verts = z.get("vertices", to_vertices)
                srf = z.get("surface", parse_surface_key, None)
                rho = z.get("rho", lambda k, v: to_float(k, v, lo=0.0, hi=1.0), None)
                out.append(Polygon(vertices=verts, rho=rho, surface=srf))  # type: ignore[arg-type]
    if smoothing > 0.0 and polys:
        raise bad("road.smoothing", smoothing, "must be 0 when the road has polygons")
    spec = RoadSpec(name, default, smoothing, tuple(rects), tuple(polys))
    try:
        spec.field()  # the field's own checks (rho >= 0.01) now, before any run or pretraining
    except AntislipInputError as exc:
        key = "road.default" if name == "zones" else "road.name"
        raise bad(key, default if name == "zones" else name, str(exc)) from None
    return spec


def _simulate(t: Table, base: Path, T: float, cls: type) -> SimulateSpec:
    from antislip.model import plant

    d = cls()
    keys = keys_of(cls)
    given = [k for k in ("torque", "torque_steps", "torque_csv") if t.has(k)]
    if len(given) > 1:
        raise AntislipInputError(
            f"simulate.{given[0]} and simulate.{given[1]}: give only one of simulate.torque, "
            "simulate.torque_steps and simulate.torque_csv"
        )
    torque = t.get("torque", keys["torque"].converter(base), None)
    steps = t.get("torque_steps", keys["torque_steps"].converter(base), None)
    if steps is not None:
        try:
            plant.stepped_torques(plant.parse_steps(steps), 1, T)
        except AntislipInputError as exc:
            raise bad("simulate.torque_steps", steps, str(exc)) from None
    csv_path = t.get("torque_csv", keys["torque_csv"].converter(base), None)
    if csv_path is not None:
        try:
            plant.stepped_torques(plant.read_torque_csv(csv_path), 1, T)
        except AntislipInputError as exc:
            raise bad("simulate.torque_csv", t.data["torque_csv"], str(exc)) from None
    if not given:
        torque = d.torque
    values = read_keys(t, cls, d, base, skip=("torque", "torque_steps", "torque_csv"))
    if values["duration"] / T > MAX_STEPS:
        raise bad("simulate.duration", values["duration"], f"at most {MAX_STEPS} steps of plant.T")
    return cls(torque, steps, csv_path, **values)


def _learn_keys(cls: type) -> list[str]:
    """The keys of ``[learn]``: the record's, and ``duration`` (steps in seconds) after
    ``steps``."""
    names = list(keys_of(cls))
    return [*names[:1], "duration", *names[1:]]


def _learn(t: Table, base: Path, T: float, cls: type) -> LearnSpec:
    d = cls()
    if t.has("steps") and t.has("duration"):
        raise AntislipInputError("learn.steps and learn.duration: give only one of them")
    steps = t.get("steps", keys_of(cls)["steps"].converter(base), None)
    if steps is None:
        duration = t.get("duration", lambda k, v: to_float(k, v, lo=0.0), None)
        if duration is not None:
            if duration / T > MAX_STEPS:
                raise bad("learn.duration", duration, f"at most {MAX_STEPS} steps of plant.T")
            steps = max(1, round(duration / T))
        else:
            steps = d.steps
    values = read_keys(t, cls, d, base, skip=("steps", "commands"))
    commands = t.get("commands", to_str, d.commands)
    if commands != SIMULATION1_COMMANDS:
        commands = path_in(base, "learn.commands", commands)
        try:
            read_command_csv(commands)
        except AntislipInputError as exc:
            raise bad("learn.commands", t.data["commands"], str(exc)) from None
    return cls(steps=steps, commands=commands, **values)


def _controller(
    top: Table, kind: str, base: Path, vehicle: VehicleParams, T: float, variant: str
) -> ControllerSpec:
    t = top.sub("controller", controller_keys(kind))
    default_name = field_default(ControllerSpec, "name")
    name = (
        t.get("name", lambda k, v: to_str(k, v, controller_names(kind)), default_name)
        if kind != "reproduce"
        else default_name
    )
    dhp = dhp_settings(t.sub("dhp", field_names(DHPSettings)), variant)
    # The baselines' defaults are the designs for the plant they drive (traction control and
    # the oracle exist for the tyre plant): docs/baselines.md.
    entry = REGISTRY.get(name)
    if variant:  # a kind with a plant: a controller meant for one variant refuses the others
        entry.check_variant(variant)
    design = entry.design_variant(variant)
    tables: dict[str, Any] = {}
    for table in REGISTRY.tables():  # every kind: absent tables give the designs
        if not table.own_rules:
            tables[table.name] = _table_record(t, table, design, T)
    weights = weights_file(t, base, vehicle, T, dhp)
    if name != "dhp" and t.has("dhp") and dhp.preset != "paper":
        raise AntislipInputError(
            f"controller.dhp.preset = {dhp.preset!r} (--preset) sets the adaptive critic; this "
            f"scenario's controller is {name!r}"
        )
    steps = DEPLOY_PRETRAIN_STEPS if dhp.preset == "deploy" else DEFAULT_PRETRAIN_STEPS
    pre_default = steps if weights is None else 0
    pretrain = t.get("pretrain_steps", lambda k, v: to_int(k, v, 0, MAX_STEPS), pre_default)
    if pretrain > 0 and weights is not None:
        raise AntislipInputError("controller.pretrain_steps and controller.weights: give only one")
    d = ControllerSpec()
    pi, fuzzy = tables.pop("pi", d.pi), tables.pop("fuzzy", d.fuzzy)
    extra = tuple(tables.items())
    return ControllerSpec(name, weights, pretrain if kind == "track" else 0, dhp, pi, fuzzy, extra)


def _table_record(t: Table, table: ParamTable, design: str, T: float) -> Any:
    """The record of the ``[controller.NAME]`` table ``table``: its designed defaults for a
    plant of ``design``, the plant's own keys (``T``) from the plant, each other field a
    finite number."""
    plant = {"T": T}
    default = dataclasses.replace(table.default(design), **{k: plant[k] for k in table.plant_keys})
    names = [n for n in field_names(table.record) if n not in table.plant_keys]
    return record(t.sub(table.name, names), table.record, default, all_numbers(table.record))


__all__ = ["load_scenario"]
