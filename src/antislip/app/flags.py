"""The flags of the ``antislip`` commands: the argument parser and each flag's scenario key.

Every scenario flag defaults to ``None`` (not given), so a flag left out never overrides a
scenario file or a default; its help text shows the default the scenario takes, read from
the records (the declared keys of [`antislip.config.plant_keys`][] and the ``*Spec``
records of [`antislip.config.records`][], whose flags come from the declarations too, and
[`DHPSettings`][antislip.control.dhp_controller.DHPSettings]), so no default is written
twice. `SCENARIO_KEYS` maps each command's flags to the scenario key paths they set.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from antislip.app.commands import COMMANDS, top_parser
from antislip.app.exits import EXIT_DIVERGED, EXIT_USAGE
from antislip.app.log_command import add_log_parser
from antislip.app.long_runs import add_long_run_args
from antislip.app.robot_commands import add_robot_parsers
from antislip.app.schema import (
    DEFAULT_OUTPUT,
    DEFAULT_PRETRAIN_STEPS,
    DEFAULT_ROAD,
    ControllerSpec,
    RoadSpec,
    Scenario,
    field_default,
)
from antislip.app.sweep_flags import add_dask_arg, add_sweep_parser
from antislip.config.keys import add_key_flags, flag_dest, float_list, key_flags, show_value
from antislip.config.records import keyed_record
from antislip.control.dhp_controller import DHPSettings
from antislip.control.dhp_settings import DEPLOY_PRETRAIN_STEPS
from antislip.control.registry import REGISTRY
from antislip.model.params import VehicleParams

#: The example scenario ``antislip run --help`` names (a test checks that it exists).
RUN_EXAMPLE = "examples/sim1_learning.toml"


def _float_triple(text: str) -> tuple[float, float, float]:
    a, b, c = float_list(3)(text)
    return a, b, c


#: Options whose value is a comma-separated list that may start with a minus sign.
_LIST_OPTIONS = ("--torque", "--start", "--disturbance")


def join_negative_lists(argv: Sequence[str]) -> list[str]:
    """Turn ``--torque -1,2`` into ``--torque=-1,2`` (argparse takes "-1,2" for an option)."""
    out: list[str] = []
    it = iter(argv)
    for a in it:
        if a in _LIST_OPTIONS:
            nxt = next(it, None)
            if nxt is None:
                out.append(a)
            elif nxt.startswith("-") and (nxt[1:2].isdigit() or nxt[1:2] == "."):
                out.append(f"{a}={nxt}")
            else:
                out.extend([a, nxt])
        else:
            out.append(a)
    return out


# --- defaults, as the records hold them ----------------------------------------------------


def _default(cls: type, name: str) -> str:
    """``default X``: the default of field ``name`` of the record ``cls``, for a help text."""
    return f"default {show_value(field_default(cls, name))}"


#: The help text of ``--preset``.
PRESET_HELP = (
    "adaptive critic: paper (Section 3 as printed) or deploy (beyond the paper: error "
    "inputs, normalised steps, a guard; docs/adaptive-critic.md) (default paper)"
)


def _dhp(name: str) -> str:
    return f"default {show_value(getattr(DHPSettings(), name))}"


# --- the flags of each command, as scenario key paths -------------------------------------

#: Each command's flags (argparse dests) as scenario key paths, besides the flags of its
#: declared keys (`DECLARED_FLAGS`).
_OTHER_KEYS: dict[str, dict[str, str]] = {
    "simulate": {
        "road": "road.name", "smoothing": "road.smoothing",
        "friction": "vehicle.wheel_friction", "out": "output.folder",
    },
    "learn": {
        "seed": "seed", "alpha": "controller.dhp.alpha",
        "eta": "controller.dhp.eta", "gamma": "controller.dhp.gamma",
        "copy_period": "controller.dhp.copy_period", "model": "controller.dhp.model",
        "preset": "controller.dhp.preset", "out": "output.folder",
    },
    "track": {
        "controller": "controller.name", "weights": "controller.weights",
        "pretrain_steps": "controller.pretrain_steps", "seed": "seed",
        "preset": "controller.dhp.preset",
        "road": "road.name", "smoothing": "road.smoothing",
        "friction": "vehicle.wheel_friction", "out": "output.folder",
    },
    "reproduce": {"out": "output.folder", "seed": "seed", "weights": "controller.weights"},
    "montecarlo": {"out": "output.folder", "seed": "seed"},
}  # fmt: skip

#: Each command's tables whose declared keys ([`antislip.config.keys.key`][]) give it
#: flags: (table, which fields, as `antislip.config.keys.key_flags` takes them; None: all).
DECLARED_FLAGS: dict[str, tuple[tuple[str, Mapping[str, str | None] | None], ...]] = {
    "simulate": (("plant", {**dict.fromkeys(("variant", "T", "substeps", "disturbance")),
                            "disturbance_seed": "--seed"}), ("simulate", None)),
    "learn": (("plant", dict.fromkeys(("variant", "T", "substeps"))), ("learn", None)),
    "track": (("plant", None), ("track", None)),
    "reproduce": (("reproduce", None),),
    "montecarlo": (("montecarlo", None),),
}  # fmt: skip


def _add_declared(p: argparse.ArgumentParser, command: str) -> None:
    """The flags of ``command``'s declared keys (`DECLARED_FLAGS`)."""
    for table, only in DECLARED_FLAGS[command]:
        add_key_flags(p, table, keyed_record(table), only)


class _ScenarioKeys(Mapping[str, dict[str, str]]):
    """Command -> {flag dest: key path}: the flags above, and those of the command's declared
    keys, read from the records when asked (a key declared later shows)."""

    def __getitem__(self, command: str) -> dict[str, str]:
        keyed = {}
        for table, only in DECLARED_FLAGS[command]:
            for name, flag in key_flags(keyed_record(table), only).items():
                keyed[flag_dest(flag)] = f"{table}.{name}"
        return {**_OTHER_KEYS[command], **keyed}

    def __iter__(self) -> Iterator[str]:
        return iter(_OTHER_KEYS)

    def __len__(self) -> int:
        return len(_OTHER_KEYS)


#: Each command's flags (argparse dests) as scenario key paths: a flag given (not None) is
#: laid over the scenario file of ``--scenario``, or over the defaults.
SCENARIO_KEYS: Mapping[str, dict[str, str]] = _ScenarioKeys()
#: Flags whose value is a comma-separated list of names.
NAME_LISTS = ("variants", "controllers")


# --- the parser -----------------------------------------------------------------------------


def _add_road_args(p: argparse.ArgumentParser, kind: str) -> None:
    """The flags of the ground and the wheels (the plant's own come from its declared keys)."""
    p.add_argument(
        "--road",
        help=f"road1, road2, road3, constant:RHO or surface:NAME (default {DEFAULT_ROAD[kind]})",
    )
    p.add_argument(
        "--smoothing",
        type=float,
        help=f"zone-edge blend width [m] ({_default(RoadSpec, 'smoothing')}: hard edges)",
    )
    p.add_argument(
        "--friction",
        type=float,
        help=f"viscous wheel friction [N m s/rad] ({_default(VehicleParams, 'wheel_friction')})",
    )


def _add_scenario_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", metavar="FILE", help="scenario file; flags given override it")


def _out_help(kind: str) -> str:
    return f"output folder (default {DEFAULT_OUTPUT[kind]})"


def _add_simulate(sub: Any) -> None:
    sim = sub.add_parser("simulate", help=COMMANDS["simulate"])
    _add_road_args(sim, "simulate")
    _add_declared(sim, "simulate")
    sim.add_argument("--out", help=_out_help("simulate"))
    _add_scenario_arg(sim)


def _add_learn(sub: Any) -> None:
    lrn = sub.add_parser("learn", help=COMMANDS["learn"])
    lrn.add_argument(
        "--seed", type=int, help=f"seed of the initial weights ({_default(Scenario, 'seed')})"
    )
    lrn.add_argument("--alpha", type=float, help=f"action learning rate ({_dhp('alpha')})")
    lrn.add_argument("--eta", type=float, help=f"verification learning rate ({_dhp('eta')})")
    lrn.add_argument("--gamma", type=float, help=f"discount factor in (0, 1] ({_dhp('gamma')})")
    lrn.add_argument("--copy-period", type=int, help=f"critic copy period ({_dhp('copy_period')})")
    lrn.add_argument("--model", help=f"vehicle model: fixed or rls ({_dhp('model')})")
    lrn.add_argument("--preset", help=PRESET_HELP)
    _add_declared(lrn, "learn")
    lrn.add_argument("--out", help=_out_help("learn"))
    _add_scenario_arg(lrn)
    add_long_run_args(lrn)


def _controller_help() -> str:
    """``--controller``'s help: the default, and which controllers are for another plant or
    told the truth (the registry's entries say)."""
    text = f"velocity controller ({_default(ControllerSpec, 'name')}"
    for plant in dict.fromkeys(e.plant for e in REGISTRY if e.plant is not None):
        names = [e.name for e in REGISTRY if e.plant == plant]
        text += (
            f"; {' and '.join(names)} {'are' if len(names) > 1 else 'is'} for the {plant} variant"
        )
    bounds = [e.name for e in REGISTRY if e.upper_bound]
    if bounds:
        text += f", the {' and the '.join(bounds)} told the true grip"
    return text + ")"


def _add_track(sub: Any) -> None:
    trk = sub.add_parser("track", help=COMMANDS["track"])
    trk.add_argument("--controller", choices=REGISTRY.names(), help=_controller_help())
    trk.add_argument("--weights", metavar="FILE", help="DHP start weights (from 'antislip learn')")
    trk.add_argument("--preset", help=PRESET_HELP)
    trk.add_argument(
        "--pretrain-steps",
        type=int,
        help="DHP without --weights: steps to pretrain with, of Simulation 1 (default "
        f"{DEFAULT_PRETRAIN_STEPS}) or, with --preset deploy, of the excitation curriculum "
        f"(default {DEPLOY_PRETRAIN_STEPS})",
    )
    trk.add_argument(
        "--seed",
        type=int,
        help=f"seed of the DHP weights and pretraining ({_default(Scenario, 'seed')})",
    )
    _add_road_args(trk, "track")
    _add_declared(trk, "track")
    trk.add_argument("--out", help=_out_help("track"))
    _add_scenario_arg(trk)


def _add_reproduce(sub: Any) -> None:
    rep = sub.add_parser("reproduce", help=COMMANDS["reproduce"])
    rep.add_argument("--out", help=_out_help("reproduce"))
    rep.add_argument("--seed", type=int, help=f"Simulation 1 seed ({_default(Scenario, 'seed')})")
    _add_declared(rep, "reproduce")
    rep.add_argument(
        "--weights", help="start Simulation 2 from this weights file, skip Simulation 1"
    )
    _add_scenario_arg(rep)


def _add_montecarlo(sub: Any) -> None:
    mc = sub.add_parser("montecarlo", help=COMMANDS["montecarlo"])

    mc.add_argument(
        "--seed", type=int, help=f"first seed / road seed ({_default(Scenario, 'seed')})"
    )
    _add_declared(mc, "montecarlo")
    add_dask_arg(mc, threads="numba threads (default: all cores)")
    mc.add_argument("--quiet", action="store_true", help="no progress bar")
    mc.add_argument("--out", help=_out_help("montecarlo"))
    _add_scenario_arg(mc)


def _add_suite(sub: Any) -> None:
    from antislip.app.suite_command import SCENARIO_NAMES
    from antislip.experiments.suite_design import suite_controllers

    st = sub.add_parser("suite", help=COMMANDS["suite"])
    st.add_argument("--out", help="output folder (suite)")
    st.add_argument(
        "--controllers", help=f"comma-separated, from {','.join(suite_controllers())} (all)"
    )
    st.add_argument("--scenarios", help=f"comma-separated, from {','.join(SCENARIO_NAMES)} (all)")
    st.add_argument(
        "--scenario", action="append", metavar="FILE", default=[],
        help="also run this track scenario file (with its tags; repeatable); its name is the "
        "file's stem, which --scenarios may select",
    )  # fmt: skip
    st.add_argument(
        "--stress", nargs="+", metavar="AXIS=M1,M2", default=None,
        help="also run each stress cell, one axis at a time: multipliers on the scenarios' "
        "noise, payload (m_c, I_c), speed (v_ref) or inertia (I_w), e.g. noise=0.5,1,2 "
        "speed=1,1.3,1.6",
    )  # fmt: skip
    st.add_argument("--seeds", type=int, default=20, help="seeds per scenario and controller (20)")
    st.add_argument("--seed", type=int, default=0, help="seed of the seeds' draws (0)")
    st.add_argument(
        "--noise",
        type=_float_triple,
        metavar="V,OMEGA,WHEEL",
        help="sensor-noise standard deviations [m/s, rad/s, rad/s] (0.01,0.01,0.2)",
    )
    st.add_argument(
        "--redesign",
        action="store_true",
        help="rerun every controller's design procedure first (about a minute) instead of "
        "using the stored designs",
    )
    st.add_argument("--no-figures", action="store_true", help="tables only")
    add_dask_arg(st, threads="numba threads (default: all cores; per worker with --dask)")
    st.add_argument("--quiet", action="store_true", help="no progress bar")
    st.add_argument(
        "--write-scenarios",
        metavar="DIR",
        help="only write the suite's scenario files into DIR (as examples/suite holds them)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``antislip`` command.

    Every scenario flag defaults to ``None`` (not given); its help text shows the default the
    scenario takes from the records.
    """
    parser, sub = top_parser()  # the commands' help lines: antislip.app.commands
    _add_simulate(sub)
    _add_learn(sub)
    _add_track(sub)
    _add_reproduce(sub)
    _add_montecarlo(sub)
    _add_suite(sub)
    add_sweep_parser(sub)
    add_robot_parsers(sub)
    add_log_parser(sub)
    run = sub.add_parser("run", help=COMMANDS["run"])
    run.add_argument("file", metavar="FILE", help=f"the scenario file, e.g. {RUN_EXAMPLE}")
    run.add_argument(
        "--set", action="append", metavar="KEY.PATH=VALUE",
        help="override one key of the file, e.g. --set plant.T=0.02 (repeatable)",
    )  # fmt: skip
    from antislip.app.export_command import add_export_parser

    add_export_parser(sub)
    return parser


__all__ = [
    "EXIT_DIVERGED", "EXIT_USAGE", "NAME_LISTS", "RUN_EXAMPLE", "SCENARIO_KEYS", "build_parser",
    "join_negative_lists",
]  # fmt: skip
