"""ROS 1 and ROS 2 bags as robot logs: a [`RobotLog`][] from a robot's own recording.

A bag (ROS 1 ``.bag``, or a ROS 2 bag folder of ``.db3`` or ``.mcap`` storage) is read with
``rosbags`` (pure Python, no ROS installation; the optional extra ``antislip[ros]``):

* the odometry topic (``nav_msgs/Odometry``, default ``/odom``) gives ``v`` and ``omega`` from
  ``twist.twist.linear.x`` and ``twist.twist.angular.z``;
* the joint-state topic (``sensor_msgs/JointState``, default ``/joint_states``) gives each
  driven wheel's ``velocity`` (``wheel_l``, ``wheel_r``) and ``effort`` (``tau_l``, ``tau_r``,
  or motor currents turned into torques with a torque constant); the two joints are named, or
  guessed as the one joint whose name holds ``left`` (``right``), narrowed to names that also
  hold ``wheel``;
* a command topic (``geometry_msgs/Twist`` or ``TwistStamped``, default ``/cmd_vel`` when the
  bag has it) gives ``v_d`` and ``omega_d``.

Times are the messages' header stamps (the bag's receive time for a message without one).
The log's instants are the odometry stamps, or a uniform grid of a given interval ``dt``
over the span every topic covers. The joint states (and, on a uniform grid, the odometry)
are interpolated linearly onto those instants; commands are held (the last command holds
until the next). An instant that falls in a gap of a topic (an interval longer than
`GAP_FACTOR` of that topic's median interval) or next to a message without the reading is a
dropout: NaN, never filled, and a torque there holds the previous instant's value as a
drive holds its last command. Every such choice is reported in the notes
[`read_bag`][] returns.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from antislip.errors import AntislipInputError
from antislip.experiments.robot_log import GAP_FACTOR, RobotLog, read_log_csv

#: What a ROS bag reader needs, and how to get it.
INSTALL_HINT = "reading a ROS bag needs the rosbags package: pip install 'antislip[ros]'"
ODOMETRY = "nav_msgs/msg/Odometry"
JOINT_STATE = "sensor_msgs/msg/JointState"
TWISTS = ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped")
#: Largest mapping file [bytes].
MAX_MAPPING_BYTES = 64 * 1024
#: Most messages read from one topic (a day at 100 Hz; each costs some 100 bytes here).
MAX_MESSAGES = 10_000_000


@dataclass(frozen=True)
class BagMapping:
    """Which topics and joints of a bag are the log's columns (docs/robot-logs.md, Bags).

    Parameters
    ----------
    odom_topic : str
        ``nav_msgs/Odometry`` topic: ``v`` [m/s] and ``omega`` [rad/s].
    joint_topic : str
        ``sensor_msgs/JointState`` topic: wheel speeds [rad/s] and efforts [N m].
    left_joint, right_joint : str, optional
        The driven wheels' joint names; guessed from names holding left / right when None.
    cmd_topic : str, optional
        ``geometry_msgs/Twist`` (or ``TwistStamped``) commands: ``v_d``, ``omega_d``; the
        default ``/cmd_vel`` is read only where the bag has it, "" reads none.
    dt : float, optional
        Sampling interval of the log [s]; None: the odometry stamps.
    """

    odom_topic: str = "/odom"
    joint_topic: str = "/joint_states"
    left_joint: str | None = None
    right_joint: str | None = None
    cmd_topic: str = "/cmd_vel"
    dt: float | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "dt":
                if value is not None and (
                    isinstance(value, bool)
                    or not isinstance(value, (int, float))
                    or not (1e-6 <= value <= 10.0)
                ):
                    raise AntislipInputError(f"mapping dt = {value!r}: a number of s in [1e-6, 10]")
            elif not (value is None or isinstance(value, str)) or value == "" and f.name in (
                "odom_topic", "joint_topic", "left_joint", "right_joint"
            ):  # fmt: skip
                raise AntislipInputError(f"mapping {f.name} = {value!r}: a non-empty name")


def load_mapping(path: str | os.PathLike[str]) -> BagMapping:
    """Read a mapping file: TOML whose keys are [`BagMapping`][]'s fields (all optional)."""
    from antislip.safe_files import read_regular_file

    name = os.fspath(path)
    try:
        data = tomllib.loads(read_regular_file(path, limit=MAX_MAPPING_BYTES, what="mapping")
                             .decode("utf-8"))  # fmt: skip
    except AntislipInputError as exc:
        raise AntislipInputError(f"{name}: {exc}") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise AntislipInputError(f"{name}: not a TOML file ({exc})") from None
    keys = [f.name for f in fields(BagMapping)]
    for key in data:
        if key not in keys:
            raise AntislipInputError(f"{name}: unknown key {key[:40]!r}; keys: {', '.join(keys)}")
    try:
        return BagMapping(**data)
    except AntislipInputError as exc:
        raise AntislipInputError(f"{name}: {exc}") from None


def is_bag(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` names a bag: a ``.bag``, ``.db3`` or ``.mcap`` file or a ROS 2 folder."""
    p = Path(path)
    if p.suffix in (".bag", ".db3", ".mcap"):
        return True
    return p.is_dir() and (
        (p / "metadata.yaml").is_file() or any(p.glob("*.db3")) or any(p.glob("*.mcap"))
    )


def read_robot_log(
    path: str | os.PathLike[str],
    mapping: BagMapping | None = None,
    *,
    torque_constant: float | None = None,
) -> tuple[RobotLog, list[str]]:
    """A log from a CSV file or a bag (by its name: see [`is_bag`][]), and the reader's notes."""
    if is_bag(path):
        return read_bag(path, mapping or BagMapping(), torque_constant=torque_constant)
    if mapping is not None and mapping != BagMapping():
        raise AntislipInputError(
            f"{os.fspath(path)}: a topic mapping applies to bags, not CSV logs"
        )
    return read_log_csv(path, torque_constant=torque_constant), []


@dataclass
class _Series:
    """One topic's messages: stamps [ns] and the readings per message (NaN: not given)."""

    topic: str
    t: list[int]
    values: dict[str, list[float]]
    names: list[str]
    bag_time: bool = False


def _stamp(msg: Any, bag_ns: int) -> tuple[int, bool]:
    head = getattr(msg, "header", None)
    if head is not None and (head.stamp.sec or head.stamp.nanosec):
        return int(head.stamp.sec) * 10**9 + int(head.stamp.nanosec), False
    return int(bag_ns), True


def _seconds(ns: int) -> str:
    return f"{ns // 10**9}.{ns % 10**9:09d}"


def _pick(values: Any, k: int) -> float:
    return float(values[k]) if k < len(values) else math.nan


def _read_topics(path: Path, mapping: BagMapping, name: str) -> dict[str, _Series]:
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise AntislipInputError(INSTALL_HINT) from None
    store = get_typestore(Stores.ROS2_HUMBLE)
    want: dict[str, tuple[str, ...]] = {
        mapping.odom_topic: (ODOMETRY,),
        mapping.joint_topic: (JOINT_STATE,),
    }
    if mapping.cmd_topic:
        want[mapping.cmd_topic] = TWISTS
    out: dict[str, _Series] = {}
    try:
        with AnyReader([path], default_typestore=store) as reader:
            types = {c.topic: c.msgtype for c in reader.connections}
            for topic, kinds in want.items():
                if topic in types and types[topic] not in kinds:
                    raise AntislipInputError(
                        f"{name}: topic {topic} holds {types[topic]}, not {' or '.join(kinds)}"
                    )
            for topic in (mapping.odom_topic, mapping.joint_topic):
                if topic not in types:
                    listed = ", ".join(f"{k} ({v})" for k, v in sorted(types.items())) or "none"
                    flag = "odom" if topic == mapping.odom_topic else "joint"
                    raise AntislipInputError(
                        f"{name}: no topic {topic} ({want[topic][0]}); the bag has {listed};"
                        f" name it with --{flag}-topic or {flag}_topic in a mapping file"
                    )
            conns = [c for c in reader.connections if c.topic in want]
            for conn, bag_ns, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                s = out.setdefault(conn.topic, _Series(conn.topic, [], {}, []))
                if len(s.t) >= MAX_MESSAGES:
                    raise AntislipInputError(
                        f"{name}: topic {conn.topic} has over {MAX_MESSAGES} messages; cut the"
                        " bag into drives of its own"
                    )
                t, from_bag = _stamp(msg, bag_ns)
                s.t.append(t)
                s.bag_time |= from_bag
                if conn.msgtype == ODOMETRY:
                    tw = msg.twist.twist  # type: ignore[attr-defined]
                    s.values.setdefault("v", []).append(float(tw.linear.x))
                    s.values.setdefault("omega", []).append(float(tw.angular.z))
                elif conn.msgtype == JOINT_STATE:
                    _joint_readings(s, msg)
                else:
                    tw = getattr(msg, "twist", msg)
                    s.values.setdefault("v_d", []).append(float(tw.linear.x))
                    s.values.setdefault("omega_d", []).append(float(tw.angular.z))
    except AntislipInputError:
        raise
    except Exception as exc:  # rosbags' own errors: a corrupt or unknown file
        raise AntislipInputError(f"{name}: not a readable ROS bag ({exc})") from None
    for s in out.values():
        d = np.diff(np.array(s.t, dtype=np.int64))
        if np.any(d <= 0):
            k = int(np.flatnonzero(d <= 0)[0]) + 1
            raise AntislipInputError(
                f"{name}: topic {s.topic}, message {k + 1}: stamp {_seconds(s.t[k])} s after"
                f" {_seconds(s.t[k - 1])} s; stamps must increase strictly"
            )
    return out


def _joint_readings(s: _Series, msg: Any) -> None:
    n = len(s.t) - 1  # messages before this one
    for j, joint in enumerate(msg.name):
        if joint not in s.names:
            s.names.append(joint)
            s.values[f"{joint}.velocity"] = [math.nan] * n
            s.values[f"{joint}.effort"] = [math.nan] * n
        s.values[f"{joint}.velocity"].append(_pick(msg.velocity, j))
        s.values[f"{joint}.effort"].append(_pick(msg.effort, j))
    for joint in s.names:  # a joint this message leaves out: dropped
        for kind in ("velocity", "effort"):
            column = s.values[f"{joint}.{kind}"]
            if len(column) == n:
                column.append(math.nan)


def _joint(names: list[str], given: str | None, side: str, name: str, topic: str) -> str:
    listed = ", ".join(names) or "none"
    if given is not None:
        if given not in names:
            raise AntislipInputError(f"{name}: {topic} has no joint {given!r}; joints: {listed}")
        return given
    found = [j for j in names if side in j.lower()]
    if len(found) > 1:
        found = [j for j in found if "wheel" in j.lower()] or found
    if len(found) != 1:
        what = "no joint" if not found else f"{len(found)} joints ({', '.join(found)})"
        raise AntislipInputError(
            f"{name}: {topic} has {what} whose name holds {side!r} (joints: {listed}); name the"
            f" {side} wheel with --{side}-joint"
        )
    return found[0]


def _interp(grid: np.ndarray, t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, int]:
    """``y(t)`` linearly at ``grid``; NaN outside ``t``, in a gap, next to a NaN reading."""
    j = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, len(t) - 2)
    t0, t1 = t[j], t[j + 1]
    w = (grid - t0) / (t1 - t0)
    out = np.where(w == 0.0, y[j], np.where(w == 1.0, y[j + 1], (1.0 - w) * y[j] + w * y[j + 1]))
    gap = (t1 - t0) > GAP_FACTOR * float(np.median(np.diff(t)))
    in_gap = gap & (w > 0.0) & (w < 1.0)
    out = np.where(in_gap | (w < 0.0) | (w > 1.0), np.nan, out)
    return out, int(np.count_nonzero(in_gap))


def _hold(grid: np.ndarray, t: np.ndarray, y: np.ndarray) -> np.ndarray:
    j = np.searchsorted(t, grid, side="right") - 1
    return np.where(j >= 0, y[np.maximum(j, 0)], np.nan)


def read_bag(
    path: str | os.PathLike[str],
    mapping: BagMapping | None = None,
    *,
    torque_constant: float | None = None,
) -> tuple[RobotLog, list[str]]:
    """Read a ROS 1 or ROS 2 bag as a robot log (see the module's text for the mapping).

    Parameters
    ----------
    path : str or path-like
        A ROS 1 ``.bag`` file, or a ROS 2 bag folder (or its ``.db3`` / ``.mcap`` file).
    mapping : BagMapping, optional
        Topics, joints and sampling interval (the defaults by default).
    torque_constant : float, optional
        Torque at the wheel per unit of the joints' effort [N m/A] when the efforts are motor
        currents; None: the efforts are torques [N m].

    Returns
    -------
    log : RobotLog
    notes : list of str
        One line per choice the reader made: the instants, the joints, gaps and dropouts.

    Raises
    ------
    AntislipInputError
        One line: no rosbags, an unreadable bag, a missing topic or joint, an ambiguous joint
        guess, stamps that do not increase, too few instants.
    """
    mapping = mapping or BagMapping()
    name = os.fspath(path)
    p = Path(path)
    if p.suffix in (".db3", ".mcap") and p.is_file():
        p = p.parent  # a ROS 2 bag is its folder, with metadata.yaml beside the storage
    if not p.exists():
        raise AntislipInputError(f"{name}: no such bag")
    if torque_constant is not None and not (0.0 < torque_constant <= 1e4):
        raise AntislipInputError(f"torque constant {torque_constant!r} N m/A is outside (0, 1e4]")
    series = _read_topics(p, mapping, name)
    odom, js = series.get(mapping.odom_topic), series.get(mapping.joint_topic)
    for topic, s in ((mapping.odom_topic, odom), (mapping.joint_topic, js)):
        if s is None or len(s.t) < 2:
            raise AntislipInputError(f"{name}: topic {topic} has fewer than 2 messages")
    assert odom is not None and js is not None
    left = _joint(js.names, mapping.left_joint, "left", name, js.topic)
    right = _joint(js.names, mapping.right_joint, "right", name, js.topic)
    if left == right:
        raise AntislipInputError(f"{name}: the left and right wheel are one joint, {left!r}")
    notes = [f"joints: left {left!r}, right {right!r} of {js.topic}"]
    ns_odom, ns_js = np.array(odom.t, dtype=np.int64), np.array(js.t, dtype=np.int64)
    start, stop = max(ns_odom[0], ns_js[0]), min(ns_odom[-1], ns_js[-1])
    inside = ns_odom[(ns_odom >= start) & (ns_odom <= stop)]
    if stop <= start or (mapping.dt is None and inside.size < 2):
        raise AntislipInputError(f"{name}: {odom.topic} and {js.topic} do not overlap in time")
    origin = int(inside[0]) if mapping.dt is None else int(start)

    def rel(ns: np.ndarray) -> np.ndarray:  # seconds after the log's first instant
        return (ns - origin).astype(np.float64) * 1e-9

    t_odom, t_js = rel(ns_odom), rel(ns_js)
    if mapping.dt is None:
        grid = rel(inside)
        notes.append(f"instants: the {odom.topic} stamps within {js.topic}'s span")
    else:
        span = float(rel(np.array([stop]))[0])
        grid = mapping.dt * np.arange(int(math.floor(span / mapping.dt)) + 1)
        notes.append(
            f"instants: every {mapping.dt:g} s over the span of {odom.topic} and {js.topic}"
        )
    notes.append(f"t = 0 s at the stamp {_seconds(origin)} s")
    if grid.size < 2:
        raise AntislipInputError(
            f"{name}: {odom.topic} and {js.topic} overlap for under 2 instants"
        )
    cols: dict[str, Any] = {}
    for key, src, t, y in (
        ("v", odom, t_odom, odom.values["v"]), ("omega", odom, t_odom, odom.values["omega"]),
        ("wheel_l", js, t_js, js.values[f"{left}.velocity"]),
        ("wheel_r", js, t_js, js.values[f"{right}.velocity"]),
        ("tau_l", js, t_js, js.values[f"{left}.effort"]),
        ("tau_r", js, t_js, js.values[f"{right}.effort"]),
    ):  # fmt: skip
        cols[key], gaps = _interp(grid, t, np.array(y))
        if gaps and key in ("v", "wheel_l"):
            notes.append(f"{src.topic}: {gaps} instants fall in gaps (over {GAP_FACTOR:g} median"
                         " intervals): readings left empty, torques held")  # fmt: skip
    for key in ("wheel_l", "wheel_r", "v", "omega"):
        missing = int(np.count_nonzero(np.isnan(cols[key])))
        if missing:
            notes.append(f"{key}: {missing} of {grid.size} instants empty (dropouts)")
    first = int(np.argmax(np.isfinite(cols["tau_l"]) & np.isfinite(cols["tau_r"])))
    if not (np.isfinite(cols["tau_l"][first]) and np.isfinite(cols["tau_r"][first])):
        raise AntislipInputError(f"{name}: {js.topic} gives no effort for {left} and {right}")
    if first:
        notes.append(f"the first {first} instants dropped: no effort yet")
        grid = grid[first:]
        cols = {k: v[first:] for k, v in cols.items()}
    for key in ("tau_l", "tau_r"):
        a = cols[key]
        held = np.isnan(a)
        if held.any():
            notes.append(f"{key}: held over {int(held.sum())} instants without an effort")
            idx = np.where(held, 0, np.arange(a.size))
            a = a[np.maximum.accumulate(idx)]
        cols[key] = a if torque_constant is None else torque_constant * a
    if torque_constant is not None:
        notes.append(f"efforts taken as currents: torque = {torque_constant:g} N m/A x effort")
    cmd = series.get(mapping.cmd_topic) if mapping.cmd_topic else None
    if cmd is not None:
        t_cmd = rel(np.array(cmd.t, dtype=np.int64))
        for key in ("v_d", "omega_d"):
            cols[key] = np.nan_to_num(_hold(grid, t_cmd, np.array(cmd.values[key])), nan=0.0)
        notes.append(f"commands: {cmd.topic}, held between messages (0 before the first)")
    for s in series.values():
        if s.bag_time:
            notes.append(f"{s.topic}: messages without a header stamp timed by the bag")
    log = RobotLog(t=grid, source=name, **cols)
    return log, notes


def with_overrides(mapping: BagMapping, **given: Any) -> BagMapping:
    """``mapping`` with every field in ``given`` that is not None replaced."""
    return replace(mapping, **{k: v for k, v in given.items() if v is not None})


__all__ = [
    "INSTALL_HINT", "BagMapping", "is_bag", "load_mapping", "read_bag", "read_robot_log",
    "with_overrides",
]  # fmt: skip
