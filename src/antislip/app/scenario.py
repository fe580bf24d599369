"""Scenario files: one TOML file describes a whole run, and every result folder holds one.

A scenario names the kind of run (``simulate``: open-loop torques; ``learn``: Simulation-1
style velocity commands for the adaptive critic; ``track``: the left-turn path tracking of
Section 4; ``reproduce``: the paper reproduction) and everything it needs: the robot
(Table 1 by default), the slip variant, the road, the sampling interval, the disturbance,
the velocity controller and its settings, seeds, lengths and the output folder.

:func:`load_scenario` reads and validates a file (with overrides) into a frozen
:class:`Scenario` with every default filled in; :meth:`Scenario.to_toml` writes it back (the
*resolved* scenario); :func:`antislip.app.runner.run_scenario` runs it and writes the results
and the resolved scenario, ``scenario.toml``, into the output folder, so
``antislip run DIR/scenario.toml`` repeats the run bit for bit. Files the scenario refers
to (initial weights, command or torque CSVs) are copied beside it, so a result folder is
self-contained.

Every problem with a file ends in one ``ValueError`` line naming the key path (for example
``vehicle.m_c``), the value found and what is allowed; unknown keys get a "did you mean"
suggestion.
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import math
import os
import re
import tomllib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from antislip.control.baselines import FuzzyVelocityParams, PIParams
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.control.gains import DESIGNED_FUZZY, DESIGNED_PI
from antislip.control.path import PathParams
from antislip.control.posture import PostureParams
from antislip.errors import AntislipInputError
from antislip.loops.faults import NO_FAULTS, WHEELS, Faults
from antislip.model.params import VARIANTS, VehicleParams
from antislip.model.plant import PlantConfig
from antislip.model.roads import ROAD_ZONE_VALUES, AntiSlipField, Polygon, Rectangle, parse_road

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
TOP_KEYS = ("kind", "seed", *ALL_SECTIONS)
DEFAULT_OUTPUT = {
    "simulate": "out/simulate",
    "learn": "out/learn",
    "track": "out/track",
    "reproduce": "report",
    "montecarlo": "out/montecarlo",
}
DEFAULT_ROAD = {"simulate": "road1", "learn": "constant:1.0", "track": "road1"}
CONTROLLER_NAMES = {"learn": ("dhp",), "track": ("fuzzy", "pi", "dhp")}
CONTROLLER_KEYS = {
    "learn": ("name", "weights", "dhp"),
    "track": ("name", "weights", "pretrain_steps", "dhp", "pi", "fuzzy"),
    "reproduce": ("weights", "dhp"),
}
SIMULATION1_COMMANDS = "simulation1"
#: Upper bound on the sampling steps of one run (the logs hold about 130 bytes a step).
MAX_STEPS = 10_000_000
MAX_SUBSTEPS = 1000
MAX_ZONES = 1000
#: Names of the files a result folder gets beside the results.
SCENARIO_FILE = "scenario.toml"
COPIED_NAMES = {
    "weights": "initial_weights.npz",
    "commands": "commands.csv",
    "torque_csv": "torques.csv",
}

_MISSING = object()


# --- validation helpers -----------------------------------------------------------------------


def _show(value: object) -> str:
    """A value as one short line for an error message."""
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        return "an array of tables"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _bad(key: str, value: object, allowed: str) -> ValueError:
    return ValueError(f"{key} = {_show(value)}: {allowed}")


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _float(
    key: str,
    value: object,
    *,
    lo: float | None = None,
    lo_open: bool = True,
    hi: float | None = None,
    allow_inf: bool = False,
) -> float:
    """A number as float: finite (or +-inf with ``allow_inf``) and inside the given bounds."""
    if lo is None:
        what = "a finite number" if not allow_inf else "a number (inf allowed, not nan)"
    else:
        what = f"a number {'>' if lo_open else '>='} {lo:g}"
        if hi is not None:
            what = f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
    if not _is_number(value):
        raise _bad(key, value, f"must be {what}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except OverflowError:
        raise _bad(key, value, f"must be {what}") from None
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise _bad(key, value, f"must be {what}")
    if lo is not None and (x <= lo if lo_open else x < lo):
        raise _bad(key, value, f"must be {what}")
    if hi is not None and x > hi:
        raise _bad(key, value, f"must be {what}")
    return x


def _int(key: str, value: object, lo: int = 0, hi: int | None = None) -> int:
    """An integer in [lo, hi]."""
    what = f"must be an integer >= {lo}" + ("" if hi is None else f" and <= {hi}")
    if isinstance(value, bool) or not isinstance(value, int):
        raise _bad(key, value, what)
    if value < lo or (hi is not None and value > hi):
        raise _bad(key, value, what)
    return value


def _str(key: str, value: object, choices: Iterable[str] | None = None) -> str:
    """A non-empty string, one of ``choices`` if given."""
    opts = tuple(choices) if choices is not None else None
    if not isinstance(value, str) or not value:
        need = f"one of {', '.join(map(repr, opts))}" if opts else "a non-empty string"
        raise _bad(key, value, f"must be {need}")
    if opts is not None and value not in opts:
        hint = _suggest(value, opts)
        raise _bad(key, value, f"allowed: {', '.join(map(repr, opts))}{hint}")
    return value


def _floats(key: str, value: object, n: int) -> tuple[float, ...]:
    """A list of ``n`` finite numbers."""
    if not isinstance(value, list) or len(value) != n:
        raise _bad(key, value, f"must be a list of {n} finite numbers")
    return tuple(_float(f"{key}[{i}]", v) for i, v in enumerate(value))


def _suggest(word: str, options: Iterable[str]) -> str:
    match = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


class _Table:
    """One TOML table being read: unknown keys are refused up front, by name."""

    def __init__(self, data: object, path: str, allowed: Iterable[str]) -> None:
        if not isinstance(data, dict):
            raise _bad(path, data, "must be a table")
        self.data: dict[str, Any] = data
        self.path = path
        allowed = tuple(allowed)
        for k in data:
            if k not in allowed:
                raise AntislipInputError(
                    f"unknown key {self.key(k)}{_suggest(k, allowed)}; "
                    f"allowed in {self.path or 'the top level'}: {', '.join(allowed)}"
                )

    def key(self, k: str) -> str:
        return f"{self.path}.{k}" if self.path else k

    def has(self, k: str) -> bool:
        return k in self.data

    def get(self, k: str, conv: Callable[[str, Any], Any], default: Any = _MISSING) -> Any:
        if k not in self.data:
            if default is _MISSING:
                need = f"one of {', '.join(map(repr, KINDS))}" if k == "kind" else "a value"
                raise AntislipInputError(f"{self.key(k)} is missing; it is required ({need})")
            return default
        return conv(self.key(k), self.data[k])

    def sub(self, k: str, allowed: Iterable[str]) -> _Table:
        return _Table(self.data.get(k, {}), self.key(k), allowed)


def _record(table: _Table, cls: type, default: Any, convs: Mapping[str, Callable]) -> Any:
    """Build the frozen record ``cls`` from a table: defaults from ``default``, then checks."""
    names = [f.name for f in fields(cls) if f.name in convs]
    vals = {n: table.get(n, convs[n], getattr(default, n)) for n in names}
    try:
        return dataclasses.replace(default, **vals)
    except ValueError as exc:
        # The records' own messages start with the field name: put the table in front.
        msg = str(exc)
        head = msg.split(" ", 1)[0]
        if head in names:
            raise AntislipInputError(f"{table.path}.{msg}") from None
        raise AntislipInputError(f"{table.path}: {msg}") from None


def _num(key: str, value: object) -> float:
    return _float(key, value)


def _path_in(base: Path, key: str, value: object) -> str:
    text = _str(key, value)
    return str((base / text).resolve()) if not os.path.isabs(text) else text


# --- the record ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class RoadSpec:
    """The road of a scenario: a base field (built-in or constant) with user zones over it.

    Parameters
    ----------
    name : str
        ``road1``, ``road2``, ``road3`` (Section 4), ``constant:RHO`` or ``zones`` (the
        user's zones on a plain ground of factor ``default``).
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
        )

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name}
        if self.name == "zones":
            out["default"] = self.default
        out["smoothing"] = self.smoothing
        out["rectangles"] = [
            {"x_min": z.x_min, "x_max": z.x_max, "y_min": z.y_min, "y_max": z.y_max, "rho": z.rho}
            for z in self.rectangles
        ]
        out["polygons"] = [
            {"vertices": [list(v) for v in p.vertices], "rho": p.rho} for p in self.polygons
        ]
        return out


@dataclass(frozen=True)
class SimulateSpec:
    """Open-loop torques: exactly one of ``torque``, ``torque_steps``, ``torque_csv``."""

    torque: tuple[float, float] | None = (2.0, 2.0)
    torque_steps: str | None = None
    torque_csv: str | None = None
    duration: float = 8.0
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class LearnSpec:
    """Velocity commands for the adaptive critic: Simulation 1's, or a CSV held piecewise."""

    steps: int = 10_000
    decimation: int = 10
    commands: str = SIMULATION1_COMMANDS


@dataclass(frozen=True)
class ControllerSpec:
    """The velocity controller and its settings (only ``name``'s settings are used)."""

    name: str = "dhp"
    weights: str | None = None
    pretrain_steps: int = 0
    dhp: DHPSettings = field(default_factory=DHPSettings)
    pi: PIParams = DESIGNED_PI
    fuzzy: FuzzyVelocityParams = DESIGNED_FUZZY


@dataclass(frozen=True)
class ReproduceSpec:
    """What the paper reproduction runs (``experiments.reproduce.ReproduceConfig``)."""

    sim1_steps: int = 10_000
    variants: tuple[str, ...] = ("paper", "traction")
    controllers: tuple[str, ...] = ("fuzzy", "pi", "dhp")


@dataclass(frozen=True)
class MonteCarloSpec:
    """A Monte Carlo study (:func:`~antislip.experiments.montecarlo.run_study`).

    Its ``seed`` is the scenario's top-level one.

    ``steps`` and ``variant`` are for ``study = "sim1"``; the ranges, ``variants``,
    ``controllers``, ``dhp_seed`` and ``weights`` (absolute path or None) for ``"sim2"``.
    """

    study: str = "sim1"
    runs: int = 100
    steps: int = 10_000
    variant: str = "paper"
    rho_range: tuple[float, float] = (0.2, 1.0)
    width_range: tuple[float, float] = (1.0, 4.0)
    variants: tuple[str, ...] = ("paper", "traction")
    controllers: tuple[str, ...] = ("fuzzy", "pi", "dhp")
    dhp_seed: int = 0
    weights: str | None = None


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
    variant: str = "paper"
    T: float = 0.01
    substeps: int = 2
    disturbance: tuple[float, float] = (0.0, 0.0)
    disturbance_seed: int = 0
    road: RoadSpec | None = None
    simulate: SimulateSpec | None = None
    learn: LearnSpec | None = None
    path: PathParams | None = None
    posture: PostureParams | None = None
    extra_time: float = 2.0
    controller: ControllerSpec | None = None
    reproduce: ReproduceSpec | None = None
    faults: Faults = NO_FAULTS
    montecarlo: MonteCarloSpec | None = None
    source: str | None = field(default=None, compare=False)

    # -- what the existing APIs take -----------------------------------------------------------
    def plant_config(self) -> PlantConfig:
        """The simulated robot and its ground."""
        return PlantConfig(
            params=self.vehicle,
            variant=self.variant,
            road=(self.road or RoadSpec("constant:1.0")).field(),
            T=self.T,
            substeps=self.substeps,
            disturbance=self.disturbance,
            seed=self.disturbance_seed,
        )

    def reproduce_config(self) -> Any:
        """The :class:`~antislip.experiments.reproduce.ReproduceConfig` of a reproduce scenario."""
        from antislip.experiments.reproduce import ReproduceConfig

        rep = self.reproduce or ReproduceSpec()
        ctl = self.controller or ControllerSpec()
        return ReproduceConfig(
            seed=self.seed,
            sim1_steps=rep.sim1_steps,
            variants=rep.variants,
            controllers=rep.controllers,
            settings=ctl.dhp,
            params=self.vehicle,
            weights=ctl.weights,
        )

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
        out["output"] = {"folder": self.output}
        if "vehicle" in SECTIONS[self.kind]:
            out["vehicle"] = self.vehicle.to_dict()
        if self.road is not None:
            out["plant"] = {
                "variant": self.variant,
                "T": self.T,
                "substeps": self.substeps,
                "disturbance": list(self.disturbance),
                "disturbance_seed": self.disturbance_seed,
            }
            out["road"] = self.road.to_dict()
        if self.simulate is not None:
            s = self.simulate
            sim: dict[str, Any] = {}
            if s.torque is not None:
                sim["torque"] = list(s.torque)
            if s.torque_steps is not None:
                sim["torque_steps"] = s.torque_steps
            if s.torque_csv is not None:
                sim["torque_csv"] = rel(s.torque_csv)
            sim["duration"] = s.duration
            sim["start"] = list(s.start)
            out["simulate"] = sim
        if self.learn is not None:
            cmd = self.learn.commands
            out["learn"] = {
                "steps": self.learn.steps,
                "decimation": self.learn.decimation,
                "commands": cmd if cmd == SIMULATION1_COMMANDS else rel(cmd),
            }
        if self.path is not None and self.posture is not None:
            out["path"] = self.path.to_dict()
            out["posture"] = dataclasses.asdict(self.posture)
            out["track"] = {"extra_time": self.extra_time}
        if self.controller is not None:
            c = self.controller
            ctl: dict[str, Any] = {}
            if self.kind != "reproduce":
                ctl["name"] = c.name
            if c.name == "dhp" and c.weights is not None:
                ctl["weights"] = rel(c.weights)
            if self.kind == "track" and c.name == "dhp" and c.weights is None:
                ctl["pretrain_steps"] = c.pretrain_steps
            if c.name == "dhp":
                ctl["dhp"] = c.dhp.to_dict()
            elif c.name == "pi":
                ctl["pi"] = {k: v for k, v in c.pi.to_dict().items() if k != "T"}
            else:
                ctl["fuzzy"] = c.fuzzy.to_dict()
            out["controller"] = ctl
        if "faults" in SECTIONS[self.kind]:
            out["faults"] = dataclasses.asdict(self.faults)
        if self.montecarlo is not None:
            mc = {k: v for k, v in dataclasses.asdict(self.montecarlo).items() if v is not None}
            if self.montecarlo.weights is not None:
                mc["weights"] = rel(self.montecarlo.weights)
            out["montecarlo"] = {k: list(v) if isinstance(v, tuple) else v for k, v in mc.items()}
        if self.reproduce is not None:
            out["reproduce"] = {
                "sim1_steps": self.reproduce.sim1_steps,
                "variants": list(self.reproduce.variants),
                "controllers": list(self.reproduce.controllers),
            }
        return out

    def to_toml(self, relative_to: str | os.PathLike[str] | None = None) -> str:
        """The resolved scenario as TOML text (read back by :func:`load_scenario` exactly)."""
        head = f"# antislip scenario, resolved: every default filled in ({self.kind} run)\n"
        return head + dumps_toml(self.to_dict(relative_to))


# --- a small TOML writer ----------------------------------------------------------------------

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(k: str) -> str:
    return k if _BARE_KEY.match(k) else _toml_str(k)


def _toml_str(s: str) -> str:
    out = ['"']
    for ch in s:
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        # repr round-trips exactly; TOML spells the specials inf, -inf and nan.
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else repr(v))
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def dumps_toml(data: Mapping[str, Any], _prefix: str = "") -> str:
    """Write nested dicts of str, int, float, bool and lists as TOML (the subset used here)."""
    lines: list[str] = []
    for k, v in data.items():
        if not isinstance(v, dict) and not _is_table_array(v):
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    text = "\n".join(lines) + ("\n" if lines else "")
    for k, v in data.items():
        name = f"{_prefix}{_toml_key(k)}"
        if isinstance(v, dict):
            text += f"\n[{name}]\n" + dumps_toml(v, name + ".")
        elif _is_table_array(v):
            for item in v:
                text += f"\n[[{name}]]\n" + dumps_toml(item, name + ".")
    return text


# --- reading -----------------------------------------------------------------------------------

_KEY_PART = re.compile(r"^[A-Za-z0-9_-]+$")


def parse_assignment(text: str) -> tuple[str, Any]:
    """``"key.path=value"`` (the ``--set`` syntax) as (key path, value).

    The value is read as a TOML value (``0.02``, ``true``, ``[1, 2]``, ``"road2"``); anything
    that is not one is taken as a plain string, so ``road.name=road2`` works unquoted.
    """
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key or not all(_KEY_PART.match(p) for p in key.split(".")):
        raise AntislipInputError(f"--set {text!r}: expected KEY.PATH=VALUE, e.g. plant.T=0.02")
    value = value.strip()
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value
    return key, parsed


#: Keys of which a file may give only one; an override of one drops the file's others.
_EXCLUSIVE = (
    ("simulate", ("torque", "torque_steps", "torque_csv")),
    ("learn", ("steps", "duration")),
    ("controller", ("weights", "pretrain_steps")),
)
_PATH_KEYS = ("controller.weights", "learn.commands", "simulate.torque_csv", "montecarlo.weights")


def _apply_overrides(raw: dict[str, Any], overrides: Mapping[str, Any]) -> None:
    for key, value in overrides.items():
        parts = key.split(".")
        if not all(_KEY_PART.match(p) for p in parts):
            raise AntislipInputError(
                f"override {key!r}: not a KEY.PATH of letters, digits, _ and -"
            )
        if key in _PATH_KEYS and isinstance(value, str) and value != SIMULATION1_COMMANDS:
            value = str(Path(value).expanduser().resolve())  # relative to where you are
        for table, group in _EXCLUSIVE:
            if len(parts) == 2 and parts[0] == table and parts[1] in group:
                sec = raw.get(table)
                if isinstance(sec, dict):
                    for other in group:
                        if other != parts[1] and f"{table}.{other}" not in overrides:
                            sec.pop(other, None)
        node = raw
        for i, p in enumerate(parts[:-1]):
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                where = ".".join(parts[: i + 1])
                raise AntislipInputError(f"override {key!r}: {where} = {_show(nxt)} is not a table")
            node = nxt
        node[parts[-1]] = value


def read_scenario_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The raw TOML tables of a scenario file; ``ValueError`` (one line) if unreadable."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise AntislipInputError(f"cannot read scenario file ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise AntislipInputError("not a scenario file: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise AntislipInputError(f"invalid TOML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise AntislipInputError("invalid TOML: nested too deeply") from None


def load_scenario(
    path: str | os.PathLike[str] | None = None, overrides: Mapping[str, Any] | None = None
) -> Scenario:
    """Read, override and validate a scenario; ``path = None`` starts from an empty file.

    ``overrides`` maps dotted key paths (``"plant.T"``) to values, applied before validation.
    Relative paths inside the file are relative to the file's folder; relative paths in
    ``overrides`` are relative to the working directory. Raises ``ValueError`` with one line
    naming the file, the key path, the value found and what is allowed.
    """
    where = f"{os.fspath(path)}: " if path is not None else ""
    try:
        raw = read_scenario_file(path) if path is not None else {}
        if isinstance(raw.get("road"), str):  # shorthand: road = "road2"
            raw["road"] = {"name": raw["road"]}
        _apply_overrides(raw, overrides or {})
        base = Path(path).resolve().parent if path is not None else Path.cwd()
        return _resolve(raw, base, os.fspath(path) if path is not None else None)
    except ValueError as exc:
        raise AntislipInputError(f"{where}{exc}") from None


def _resolve(raw: dict[str, Any], base: Path, source: str | None) -> Scenario:
    top = _Table(raw, "", TOP_KEYS)
    kind = top.get("kind", lambda k, v: _str(k, v, KINDS))
    for sec in ALL_SECTIONS:
        if sec in raw and sec not in SECTIONS[kind]:
            users = [k for k in KINDS if sec in SECTIONS[k]]
            raise AntislipInputError(
                f"[{sec}] is not used by kind = {kind!r} (it belongs to kind "
                f"{' or '.join(map(repr, users))}); remove it"
            )
    seed = top.get("seed", lambda k, v: _int(k, v, 0), 0)
    out_t = top.sub("output", ("folder",))
    output = out_t.get("folder", _str, DEFAULT_OUTPUT[kind])
    veh_t = top.sub("vehicle", [f.name for f in fields(VehicleParams)])
    vehicle = _record(veh_t, VehicleParams, VehicleParams(), _all_num(VehicleParams))
    scn: dict[str, Any] = {"kind": kind, "seed": seed, "output": output, "vehicle": vehicle}
    if "plant" in SECTIONS[kind]:
        pl = top.sub("plant", ("variant", "T", "substeps", "disturbance", "disturbance_seed"))
        scn["variant"] = pl.get("variant", lambda k, v: _str(k, v, VARIANTS), "paper")
        scn["T"] = pl.get("T", lambda k, v: _float(k, v, lo=0.0, hi=1.0), 0.01)
        scn["substeps"] = pl.get("substeps", lambda k, v: _int(k, v, 1, MAX_SUBSTEPS), 2)
        dist = pl.get("disturbance", lambda k, v: _floats(k, v, 2), (0.0, 0.0))
        for i, d in enumerate(dist):
            if d < 0.0:
                raise _bad(f"plant.disturbance[{i}]", d, "must be a number >= 0")
        scn["disturbance"] = dist
        scn["disturbance_seed"] = pl.get("disturbance_seed", lambda k, v: _int(k, v, 0), 0)
        scn["road"] = _road(top, DEFAULT_ROAD[kind])
    T = scn.get("T", 0.01)
    if kind == "simulate":
        scn["simulate"] = _simulate(top.sub("simulate", _SIM_KEYS), base, T)
    if kind == "learn":
        scn["learn"] = _learn(
            top.sub("learn", ("steps", "duration", "decimation", "commands")), base, T
        )
    if kind == "track":
        scn["path"] = _record(
            top.sub("path", _names(PathParams)), PathParams, PathParams(), _all_num(PathParams)
        )
        scn["posture"] = _record(
            top.sub("posture", _names(PostureParams)),
            PostureParams,
            PostureParams(),
            _all_num(PostureParams),
        )
        trk = top.sub("track", ("extra_time",))
        scn["extra_time"] = trk.get(
            "extra_time", lambda k, v: _float(k, v, lo=0.0, lo_open=False), 2.0
        )
        n = math.ceil((scn["path"].duration + scn["extra_time"]) / T)
        if n > MAX_STEPS:
            raise AntislipInputError(
                f"path and track.extra_time take {n} steps of plant.T = {T:g} s; "
                f"at most {MAX_STEPS}"
            )
    if "controller" in SECTIONS[kind]:
        scn["controller"] = _controller(top, kind, base, vehicle, T)
    if "faults" in SECTIONS[kind]:
        scn["faults"] = _record(top.sub("faults", _names(Faults)), Faults, NO_FAULTS, _FAULT_CONVS)
    if kind == "reproduce":
        rep = top.sub("reproduce", ("sim1_steps", "variants", "controllers"))
        from antislip.experiments.reproduce import CONTROLLERS
        from antislip.experiments.reproduce import VARIANTS as REP_VARIANTS

        scn["reproduce"] = ReproduceSpec(
            sim1_steps=rep.get("sim1_steps", lambda k, v: _int(k, v, 1, MAX_STEPS), 10_000),
            variants=rep.get("variants", lambda k, v: _choices(k, v, REP_VARIANTS), REP_VARIANTS),
            controllers=rep.get(
                "controllers", lambda k, v: _choices(k, v, CONTROLLERS), CONTROLLERS
            ),
        )
    if kind == "montecarlo":
        scn["montecarlo"] = _montecarlo(top.sub("montecarlo", _names(MonteCarloSpec)), base)
    return Scenario(**scn, source=source)


def _montecarlo(t: _Table, base: Path) -> MonteCarloSpec:
    from antislip.experiments.montecarlo import CONTROLLERS as MC_CONTROLLERS
    from antislip.experiments.montecarlo import STUDIES

    def rng(k: str, v: object, lo_open: bool) -> tuple[float, float]:
        lo, hi = _floats(k, v, 2)
        if not (lo > 0.0 if lo_open else lo >= 0.0) or hi < lo:
            raise _bad(
                k, v, "must be [lo, hi] with " + ("0 < lo" if lo_open else "0 <= lo") + " <= hi"
            )
        return lo, hi

    d = MonteCarloSpec()
    rho = t.get("rho_range", lambda k, v: rng(k, v, True), d.rho_range)
    if rho[1] > 1.0:
        raise _bad(t.key("rho_range"), list(rho), "must lie in (0, 1]")
    # Monte Carlo studies run the Table-1 robot at T = 0.01 s (PlantConfig's defaults).
    plant = PlantConfig()
    weights = _weights_file(t, base, plant.params, plant.T)
    return MonteCarloSpec(
        study=t.get("study", lambda k, v: _str(k, v, STUDIES), d.study),
        runs=t.get("runs", lambda k, v: _int(k, v, 1, 1_000_000), d.runs),
        steps=t.get("steps", lambda k, v: _int(k, v, 1, MAX_STEPS), d.steps),
        variant=t.get("variant", lambda k, v: _str(k, v, VARIANTS), d.variant),
        rho_range=rho,
        width_range=t.get("width_range", lambda k, v: rng(k, v, True), d.width_range),
        variants=t.get("variants", lambda k, v: _choices(k, v, tuple(VARIANTS)), d.variants),
        controllers=t.get(
            "controllers", lambda k, v: _choices(k, v, MC_CONTROLLERS), d.controllers
        ),
        dhp_seed=t.get("dhp_seed", lambda k, v: _int(k, v, 0), d.dhp_seed),
        weights=weights,
    )


_FAULT_CONVS: dict[str, Callable[[str, Any], Any]] = {
    "noise_v": lambda k, v: _float(k, v, lo=0.0, lo_open=False),
    "noise_omega": lambda k, v: _float(k, v, lo=0.0, lo_open=False),
    "noise_seed": lambda k, v: _int(k, v, 0),
    "torque_saturation": lambda k, v: _float(k, v, lo=0.0, allow_inf=True),
    "weak_wheel": lambda k, v: _str(k, v, WHEELS),
    "weak_factor": lambda k, v: _float(k, v, lo=0.0, hi=1.0),
    "grip_loss_wheel": lambda k, v: _str(k, v, WHEELS),
    "grip_loss_time": lambda k, v: _float(k, v, lo=0.0, lo_open=False),
    "grip_loss_rho": lambda k, v: _float(k, v, lo=0.0, hi=1.0),
}


def _names(cls: type) -> list[str]:
    return [f.name for f in fields(cls)]


def _all_num(cls: type) -> dict[str, Callable[[str, Any], float]]:
    return dict.fromkeys(_names(cls), _num)


def _choices(key: str, value: object, allowed: tuple[str, ...]) -> tuple[str, ...]:
    what = f"must be a non-empty list of distinct names from {', '.join(map(repr, allowed))}"
    if not isinstance(value, list) or not value:
        raise _bad(key, value, what)
    out = tuple(_str(f"{key}[{i}]", v, allowed) for i, v in enumerate(value))
    if len(set(out)) != len(out):
        raise _bad(key, value, what)
    return out


def _road(top: _Table, default_name: str) -> RoadSpec:
    t = top.sub("road", ("name", "default", "smoothing", "rectangles", "polygons"))

    def name_conv(k: str, v: object) -> str:
        builtin = (*ROAD_ZONE_VALUES, "zones")
        allowed = f"allowed: {', '.join(map(repr, builtin))} or 'constant:RHO' with RHO in (0, 1]"
        if not isinstance(v, str):
            raise _bad(k, v, allowed)
        if v.startswith("constant:"):
            try:
                rho = float(v.split(":", 1)[1])
            except ValueError:
                raise _bad(k, v, allowed) from None
            if not 0.0 < rho <= 1.0:  # also refuses nan
                raise _bad(k, v, allowed)
            return f"constant:{rho!r}"
        if v not in builtin:
            raise _bad(k, v, allowed + _suggest(v, builtin))
        return v

    name = t.get("name", name_conv, default_name)
    if t.has("default") and name != "zones":
        raise _bad("road.default", t.data["default"], 'only used with road.name = "zones"')
    default = t.get("default", lambda k, v: _float(k, v, lo=0.0, hi=1.0), 1.0)
    smoothing = t.get("smoothing", lambda k, v: _float(k, v, lo=0.0, lo_open=False), 0.0)
    rects: list[Rectangle] = []
    polys: list[Polygon] = []
    for kind, out in (("rectangles", rects), ("polygons", polys)):
        items = t.data.get(kind, [])
        if not isinstance(items, list) or not all(isinstance(x, dict) for x in items):
            raise _bad(f"road.{kind}", items, f"must be an array of tables ([[road.{kind}]])")
        if len(items) > MAX_ZONES:
            raise _bad(f"road.{kind}", f"{len(items)} zones", f"at most {MAX_ZONES}")
        for i, item in enumerate(items):
            key = f"road.{kind}[{i}]"
            if kind == "rectangles":
                z = _Table(item, key, ("x_min", "x_max", "y_min", "y_max", "rho"))
                b = {
                    n: z.get(n, lambda k, v: _float(k, v, allow_inf=True))
                    for n in ("x_min", "x_max", "y_min", "y_max")
                }
                rho = z.get("rho", lambda k, v: _float(k, v, lo=0.0, hi=1.0))
                if not (b["x_min"] < b["x_max"] and b["y_min"] < b["y_max"]):
                    raise _bad(key, item, "needs x_min < x_max and y_min < y_max")
                out.append(Rectangle(rho=rho, **b))  # type: ignore[arg-type]
            else:
                z = _Table(item, key, ("vertices", "rho"))
                verts = z.get("vertices", _vertices)
                rho = z.get("rho", lambda k, v: _float(k, v, lo=0.0, hi=1.0))
                out.append(Polygon(vertices=verts, rho=rho))  # type: ignore[arg-type]
    if smoothing > 0.0 and polys:
        raise _bad("road.smoothing", smoothing, "must be 0 when the road has polygons")
    return RoadSpec(name, default, smoothing, tuple(rects), tuple(polys))


def _vertices(key: str, value: object) -> tuple[tuple[float, float], ...]:
    what = "must be a list of at least 3 [x, y] points"
    if not isinstance(value, list) or len(value) < 3 or len(value) > 10_000:
        raise _bad(key, value, what)
    pts = []
    for i, pt in enumerate(value):
        x, y = _floats(f"{key}[{i}]", pt, 2)
        pts.append((x, y))
    return tuple(pts)


_SIM_KEYS = ("torque", "torque_steps", "torque_csv", "duration", "start")


def _simulate(t: _Table, base: Path, T: float) -> SimulateSpec:
    from antislip.model import plant

    given = [k for k in ("torque", "torque_steps", "torque_csv") if t.has(k)]
    if len(given) > 1:
        raise AntislipInputError(
            f"simulate.{given[0]} and simulate.{given[1]}: give only one of simulate.torque, "
            "simulate.torque_steps and simulate.torque_csv"
        )
    torque = t.get("torque", lambda k, v: _floats(k, v, 2), None)
    steps = t.get("torque_steps", _str, None)
    if steps is not None:
        try:
            plant.stepped_torques(plant.parse_steps(steps), 1, T)
        except ValueError as exc:
            raise _bad("simulate.torque_steps", steps, str(exc)) from None
    csv_path = t.get("torque_csv", lambda k, v: _path_in(base, k, v), None)
    if csv_path is not None:
        try:
            plant.stepped_torques(plant.read_torque_csv(csv_path), 1, T)
        except ValueError as exc:
            raise _bad("simulate.torque_csv", t.data["torque_csv"], str(exc)) from None
    if not given:
        torque = (2.0, 2.0)
    duration = t.get("duration", lambda k, v: _float(k, v, lo=0.0), 8.0)
    if duration / T > MAX_STEPS:
        raise _bad("simulate.duration", duration, f"at most {MAX_STEPS} steps of plant.T")
    start = t.get("start", lambda k, v: _floats(k, v, 3), (0.0, 0.0, 0.0))
    return SimulateSpec(torque, steps, csv_path, duration, start)


def read_command_csv(path: str | os.PathLike[str]) -> list[tuple[float, float, float]]:
    """Velocity commands from a CSV with the header ``t,v_d,omega_d`` (held until the next row).

    Times [s] must start at t <= 0 and increase; ``ValueError`` names the line otherwise.
    """
    rows: list[tuple[float, float, float]] = []
    try:
        with open(path, newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None or [h.strip() for h in header] != ["t", "v_d", "omega_d"]:
                raise AntislipInputError(
                    f"the first line must be the header t,v_d,omega_d; got {header}"
                )
            for lineno, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue
                try:
                    vals = tuple(float(c) for c in row)
                except ValueError:
                    vals = ()
                if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
                    raise AntislipInputError(
                        f"line {lineno}: {row} is not 3 finite numbers t,v_d,omega_d"
                    )
                if rows and vals[0] <= rows[-1][0]:
                    raise AntislipInputError(
                        f"line {lineno}: times must increase (t = {vals[0]:g})"
                    )
                rows.append((vals[0], vals[1], vals[2]))
    except OSError as exc:
        raise AntislipInputError(f"cannot read the file ({exc.strerror or exc})") from None
    except (UnicodeDecodeError, csv.Error):
        raise AntislipInputError("not a text CSV file") from None
    if not rows:
        raise AntislipInputError("no command rows after the header")
    if rows[0][0] > 0.0:
        raise AntislipInputError(f"the first command starts at t = {rows[0][0]:g}; it must be <= 0")
    return rows


def _learn(t: _Table, base: Path, T: float) -> LearnSpec:
    if t.has("steps") and t.has("duration"):
        raise AntislipInputError("learn.steps and learn.duration: give only one of them")
    steps = t.get("steps", lambda k, v: _int(k, v, 1, MAX_STEPS), None)
    if steps is None:
        duration = t.get("duration", lambda k, v: _float(k, v, lo=0.0), None)
        if duration is not None:
            if duration / T > MAX_STEPS:
                raise _bad("learn.duration", duration, f"at most {MAX_STEPS} steps of plant.T")
            steps = max(1, round(duration / T))
        else:
            steps = 10_000
    decimation = t.get("decimation", lambda k, v: _int(k, v, 1), 10)
    commands = t.get("commands", _str, SIMULATION1_COMMANDS)
    if commands != SIMULATION1_COMMANDS:
        commands = _path_in(base, "learn.commands", commands)
        try:
            read_command_csv(commands)
        except ValueError as exc:
            raise _bad("learn.commands", t.data["commands"], str(exc)) from None
    return LearnSpec(steps, decimation, commands)


_DHP_CONVS: dict[str, Callable[[str, Any], Any]] = {
    **{n: _num for n in _names(DHPSettings)},
    "copy_period": lambda k, v: _int(k, v, 1),
    "model": _str,
}


def _weights_file(t: _Table, base: Path, vehicle: VehicleParams, T: float) -> str | None:
    """The table's ``weights`` path, checked now: readable, same vehicle, same T."""
    weights: str | None = t.get("weights", lambda k, v: _path_in(base, k, v), None)
    if weights is not None:
        try:
            loaded = DHPController.load(weights, params=vehicle)
        except ValueError as exc:
            raise _bad(t.key("weights"), t.data["weights"], str(exc)) from None
        if loaded.T != T:
            raise _bad(
                t.key("weights"),
                t.data["weights"],
                f"learned with T = {loaded.T:g} s; this scenario samples at T = {T:g} s",
            )
    return weights


def _controller(
    top: _Table, kind: str, base: Path, vehicle: VehicleParams, T: float
) -> ControllerSpec:
    t = top.sub("controller", CONTROLLER_KEYS[kind])
    name = (
        t.get("name", lambda k, v: _str(k, v, CONTROLLER_NAMES[kind]), "dhp")
        if kind != "reproduce"
        else "dhp"
    )
    dhp = _record(t.sub("dhp", _names(DHPSettings)), DHPSettings, DHPSettings(), _DHP_CONVS)
    pi_names = [n for n in _names(PIParams) if n != "T"]
    pi = _record(
        t.sub("pi", pi_names), PIParams, dataclasses.replace(DESIGNED_PI, T=T), _all_num(PIParams)
    )
    fuzzy = _record(
        t.sub("fuzzy", _names(FuzzyVelocityParams)),
        FuzzyVelocityParams,
        DESIGNED_FUZZY,
        _all_num(FuzzyVelocityParams),
    )
    weights = _weights_file(t, base, vehicle, T)
    pre_default = 10_000 if weights is None else 0
    pretrain = t.get("pretrain_steps", lambda k, v: _int(k, v, 0, MAX_STEPS), pre_default)
    if pretrain > 0 and weights is not None:
        raise AntislipInputError("controller.pretrain_steps and controller.weights: give only one")
    return ControllerSpec(name, weights, pretrain if kind == "track" else 0, dhp, pi, fuzzy)


__all__ = [
    "KINDS",
    "ControllerSpec",
    "LearnSpec",
    "ReproduceSpec",
    "RoadSpec",
    "Scenario",
    "SimulateSpec",
    "dumps_toml",
    "load_scenario",
    "parse_assignment",
    "read_command_csv",
]
