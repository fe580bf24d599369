"""ROS bags as robot logs: bags written with rosbags' own writers from a simulated run.

The run is the compiled tyre plant's (``synthetic_log``, noise off) at 200 Hz. The bag holds
its odometry at the even samples (100 Hz) and its joint states at the odd ones, half an
odometry period later (100 Hz), so every wheel speed and torque on the log's instants (the
odometry stamps) is a linear interpolation between two joint-state messages: it must equal
the mean of its neighbours, and be off the run's own value by no more than that
interpolation's error, half the second difference of the run's series.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from antislip.app.cli import main  # noqa: E402
from antislip.errors import AntislipInputError  # noqa: E402
from antislip.experiments.log_plant import synthetic_log  # noqa: E402
from antislip.experiments.robot_bag import BagMapping, read_bag, read_robot_log  # noqa: E402
from antislip.experiments.robot_log import RobotLog, read_log_csv  # noqa: E402
from antislip.model.params import VehicleParams  # noqa: E402
from antislip.model.surfaces import DRY  # noqa: E402

KINDS = ("ros1", "sqlite3", "mcap")
#: The bag's clock: Unix time [ns] of the run's start (a float of seconds would lose 0.2 us).
EPOCH = 1_766_000_000 * 10**9
JOINTS = ["caster_joint", "wheel_left_joint", "wheel_right_joint"]


@pytest.fixture(scope="module")
def run() -> RobotLog:
    rng = np.random.default_rng(3)
    return synthetic_log(VehicleParams(), [DRY], [1.2], rng, noise=(0.0, 0.0, 0.0), T=0.005)


def _msgs(store: Any, store_name: str, run: RobotLog, k: int, joints: list[str]) -> tuple[Any, Any]:
    T = store.types
    ns = round(float(run.t[k]) * 1e9) + EPOCH

    def header() -> Any:
        stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        seq = {"seq": k} if "ros1" in store_name else {}
        return T["std_msgs/msg/Header"](stamp=stamp, frame_id="odom", **seq)

    vec = T["geometry_msgs/msg/Vector3"]
    twist = T["geometry_msgs/msg/Twist"](
        linear=vec(x=float(run.v[k]), y=0.0, z=0.0),
        angular=vec(x=0.0, y=0.0, z=float(run.omega[k])),
    )
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    odom = T["nav_msgs/msg/Odometry"](
        header=header(), child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
    )  # fmt: skip
    by = {
        "caster_joint": (0.0, 0.0),
        "wheel_left_joint": (run.wheel_l[k], run.tau_l[k]),
        "wheel_right_joint": (run.wheel_r[k], run.tau_r[k]),
    }
    js = T["sensor_msgs/msg/JointState"](
        header=header(), name=joints,
        position=np.zeros(len(joints)),
        velocity=np.array([by.get(j, (0.0, 0.0))[0] for j in joints], dtype=np.float64),
        effort=np.array([by.get(j, (0.0, 0.0))[1] for j in joints], dtype=np.float64),
    )  # fmt: skip
    return odom, js


def write_bag(
    tmp_path: Path, kind: str, run: RobotLog, *, joints: list[str] = JOINTS,
    odom_topic: str = "/odom", skip: range = range(0), swap: int | None = None,
    cmd: bool = False, drop_right: int | None = None,
) -> Path:  # fmt: skip
    """The run as a bag of ``kind``; joint-state samples in ``skip`` are not written.

    The joint-state message of sample ``drop_right`` leaves the right wheel out. With ``cmd``,
    the run's commands go on ``/cmd_vel`` (``geometry_msgs/Twist``, no header: timed by the
    bag) at every 10th sample.
    """
    ros1 = kind == "ros1"
    name = Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE
    store = get_typestore(name)
    path = tmp_path / ("run.bag" if ros1 else f"run_{kind}")
    if ros1:
        writer: Any = Writer1(path)
    else:
        plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    order = list(range(len(run)))
    if swap is not None:
        order[swap], order[swap + 2] = order[swap + 2], order[swap]
    with writer:
        c_odom = writer.add_connection(odom_topic, "nav_msgs/msg/Odometry", typestore=store)
        c_js = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        c_cmd = writer.add_connection("/cmd_vel", "geometry_msgs/msg/Twist", typestore=store)
        vec = store.types["geometry_msgs/msg/Vector3"]
        for i, k in enumerate(order):
            names = [j for j in joints if k != drop_right or "right" not in j]
            odom, js = _msgs(store, name.value, run, k, names)
            ns = EPOCH + i * 5_000_000
            if k % 2 == 0:
                writer.write(c_odom, ns, serialize(odom, "nav_msgs/msg/Odometry"))
            elif k not in skip:
                writer.write(c_js, ns, serialize(js, "sensor_msgs/msg/JointState"))
            if cmd and k % 10 == 0:
                assert run.v_d is not None and run.omega_d is not None
                twist = store.types["geometry_msgs/msg/Twist"](
                    linear=vec(x=float(run.v_d[k]), y=0.0, z=0.0),
                    angular=vec(x=0.0, y=0.0, z=float(run.omega_d[k])),
                )
                writer.write(c_cmd, ns, serialize(twist, "geometry_msgs/msg/Twist"))
    return path


@pytest.mark.parametrize("kind", KINDS)
def test_a_bag_gives_back_the_run_within_the_interpolation_error(
    tmp_path: Path, kind: str, run: RobotLog
) -> None:
    log, notes = read_bag(write_bag(tmp_path, kind, run))
    even = np.arange(2, len(run) - 1, 2)  # odometry instants inside the joint states' span
    assert len(log) == even.size
    np.testing.assert_allclose(log.t, run.t[even] - run.t[2], atol=1e-9)  # t = 0: the first
    np.testing.assert_array_equal(log.v, run.v[even])
    np.testing.assert_array_equal(log.omega, run.omega[even])
    for got, true in ((log.wheel_l, run.wheel_l), (log.wheel_r, run.wheel_r),
                      (log.tau_l, run.tau_l), (log.tau_r, run.tau_r)):  # fmt: skip
        mid = 0.5 * (true[even - 1] + true[even + 1])
        np.testing.assert_allclose(got, mid, rtol=1e-9, atol=1e-9)
        bound = 0.5 * np.abs(true[even - 1] - 2.0 * true[even] + true[even + 1])
        assert np.all(np.abs(got - true[even]) <= bound + 1e-9)
    assert "joints: left 'wheel_left_joint', right 'wheel_right_joint' of /joint_states" in notes
    assert "t = 0 s at the stamp 1766000000.010000000 s" in notes


def test_convert_writes_the_csv_log_and_a_gap_is_left_empty(
    tmp_path: Path, run: RobotLog, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = write_bag(tmp_path, "sqlite3", run, skip=range(101, 141))  # 0.2 s of joint states
    out = tmp_path / "log.csv"
    assert main(["log", "convert", str(bag), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "fall in gaps" in text
    log = read_log_csv(out)
    inside = (log.t > run.t[101] - run.t[2]) & (log.t < run.t[139] - run.t[2])
    assert inside.sum() == 19
    assert np.all(np.isnan(log.wheel_l[inside])) and np.all(np.isnan(log.wheel_r[inside]))
    assert np.all(np.isfinite(log.v))
    held = np.flatnonzero(inside)
    assert np.all(log.tau_l[held] == log.tau_l[held[0] - 1])
    again, _ = read_robot_log(bag)
    np.testing.assert_array_equal(again.t, log.t)


def test_a_uniform_interval_interpolates_the_odometry(tmp_path: Path, run: RobotLog) -> None:
    log, notes = read_bag(write_bag(tmp_path, "mcap", run), BagMapping(dt=0.02))
    assert np.allclose(np.diff(log.t), 0.02)
    assert any("every 0.02 s" in n for n in notes)


def _fails(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    return err


def test_a_bag_without_the_topics_a_wheel_or_increasing_stamps_is_one_line(
    tmp_path: Path, run: RobotLog, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "x.csv")
    (tmp_path / "a").mkdir()
    bag = write_bag(tmp_path / "a", "ros1", run, odom_topic="/wheel_odom")
    err = _fails(["log", "convert", str(bag), "--out", out], capsys)
    assert "no topic /odom" in err and "/wheel_odom (nav_msgs/msg/Odometry)" in err
    log, _ = read_bag(bag, BagMapping(odom_topic="/wheel_odom"))  # the flag's fix works
    assert len(log) > 10
    (tmp_path / "b").mkdir()
    bag = write_bag(tmp_path / "b", "sqlite3", run, joints=["caster_joint", "wheel_left_joint"])
    err = _fails(["log", "convert", str(bag), "--out", out], capsys)
    assert "no joint whose name holds 'right'" in err and "--right-joint" in err
    (tmp_path / "c").mkdir()
    bag = write_bag(tmp_path / "c", "mcap", run, swap=51)
    err = _fails(["log", "convert", str(bag), "--out", out], capsys)
    assert "stamps must increase" in err and "/joint_states" in err
    (tmp_path / "d").mkdir()
    four = ["front_left_wheel", "rear_left_wheel", "wheel_right_joint"]
    bag = write_bag(tmp_path / "d", "ros1", run, joints=four)
    with pytest.raises(AntislipInputError, match="2 joints .front_left_wheel, rear_left_wheel"):
        read_bag(bag)


def test_a_mapping_file_sets_the_joints_and_a_wrong_key_is_one_line(
    tmp_path: Path, run: RobotLog, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = write_bag(tmp_path, "ros1", run)
    mapping = tmp_path / "map.toml"
    mapping.write_text('left_joint = "wheel_right_joint"\nright_joint = "wheel_left_joint"\n')
    out = tmp_path / "swapped.csv"
    assert main(["log", "convert", str(bag), "--mapping", str(mapping), "--out", str(out)]) == 0
    swapped = read_log_csv(out)
    plain, _ = read_bag(bag)
    np.testing.assert_array_equal(swapped.wheel_l, plain.wheel_r)
    mapping.write_text('left_jiont = "wheel_left_joint"\n')
    err = _fails(["log", "convert", str(bag), "--mapping", str(mapping), "--out", str(out)], capsys)
    assert "unknown key 'left_jiont'" in err and "left_joint" in err
    mapping.write_text("left_joint = 3\n")
    err = _fails(["log", "convert", str(bag), "--mapping", str(mapping), "--out", str(out)], capsys)
    assert "left_joint = 3: a non-empty name" in err


def test_replay_takes_a_bag_and_its_commands(
    tmp_path: Path, run: RobotLog, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = write_bag(tmp_path, "mcap", run, cmd=True)
    log, notes = read_bag(bag)
    assert log.v_d is not None and run.v_d is not None
    even = np.arange(2, len(run) - 1, 2)
    np.testing.assert_array_equal(log.v_d, run.v_d[even - even % 10])  # held from the last
    assert any("/cmd_vel, held" in n for n in notes)
    scenario = tmp_path / "robot.toml"
    scenario.write_text('kind = "simulate"\n[plant]\nvariant = "tyre"\n')
    rep = tmp_path / "rep"
    argv = ["replay", str(bag), "--scenario", str(scenario), "--controller", "pi", "--out"]
    assert main([*argv, str(rep)]) == 0
    assert "/cmd_vel, held" in capsys.readouterr().out
    assert (rep / "replay.json").is_file()


def test_a_message_without_a_wheel_leaves_its_instants_empty(tmp_path: Path, run: RobotLog) -> None:
    log, notes = read_bag(write_bag(tmp_path, "ros1", run, drop_right=51))
    rows = np.flatnonzero(np.isnan(log.wheel_r))
    np.testing.assert_allclose(log.t[rows], run.t[[50, 52]] - run.t[2], atol=1e-9)  # its neighbours
    assert np.all(np.isfinite(log.wheel_l))
    assert np.all(log.tau_r[rows] == log.tau_r[rows[0] - 1])  # the drive's last torque holds
    assert "wheel_r: 2 of 119 instants empty (dropouts)" in notes
    assert "tau_r: held over 2 instants without an effort" in notes


def test_without_rosbags_a_bag_is_the_install_hint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = tmp_path / "run.bag"
    bag.write_bytes(b"#ROSBAG V2.0\n")
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)  # import fails
    err = _fails(["log", "convert", str(bag), "--out", str(tmp_path / "x.csv")], capsys)
    assert err.endswith("pip install 'antislip[ros]'")


def test_a_csv_log_refuses_bag_flags(tmp_path: Path, run: RobotLog) -> None:
    path = tmp_path / "log.csv"
    path.write_text(run.to_csv())
    assert len(read_robot_log(path)[0]) == len(run)
    with pytest.raises(AntislipInputError, match="applies to bags, not CSV"):
        read_robot_log(path, BagMapping(dt=0.01))


def test_a_topic_over_the_message_limit_is_one_line(
    tmp_path: Path, run: RobotLog, monkeypatch: pytest.MonkeyPatch
) -> None:
    from antislip.experiments import robot_bag

    bag = write_bag(tmp_path, "sqlite3", run)
    monkeypatch.setattr(robot_bag, "MAX_MESSAGES", 100)
    with pytest.raises(AntislipInputError, match="topic /odom has over 100 messages"):
        read_bag(bag)
