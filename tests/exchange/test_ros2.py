"""ROS 2 bag export: write_bag's directory read back with rosbags' own reader (poses, stamps, joints, the
metadata), read_bag's arrays, and the refusals (existing target, failures midway, non-bags)."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from emmd_cli.errors import InputError
from emmd_cli.exchange import ros2
from emmd_cli.exchange.mission import Mission

TOL = 1e-9
T = 12


def _times(rng):
    return np.cumsum(rng.uniform(0.05, 2.0, T)) - 0.3  # irregular, not whole nanoseconds; first near 0


def drone(rng) -> Mission:
    q = rng.normal(size=(T, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return Mission(kind="drone", t=_times(rng) + 0.3, positions=rng.uniform(-50, 50, (T, 3)), speeds=np.ones(T),
                   quaternions=q, yaw=rng.uniform(-np.pi, np.pi, T), pitch=rng.uniform(-1.5, 0, T))


def point(rng) -> Mission:
    P = np.column_stack([rng.uniform(-10, 10, (T, 2)), np.zeros(T)])
    return Mission(kind="point", t=np.arange(T) * 0.1, positions=P, speeds=np.ones(T),
                   yaw=rng.uniform(-np.pi, np.pi, T))


def panda(rng) -> Mission:
    q = rng.normal(size=(T, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return Mission(kind="panda", t=np.arange(T) * 0.05, positions=rng.uniform(-0.8, 0.8, (T, 3)),
                   speeds=np.ones(T), quaternions=q, joints=rng.uniform(-2.5, 2.5, (T, 7)),
                   joint_velocities=rng.uniform(-1, 1, (T, 7)))


def expected_xyzw(m: Mission) -> np.ndarray:
    """The orientations a ROS reader should see (x, y, z, w), computed independently of the module."""
    if m.quaternions is not None:
        w, x, y, z = np.asarray(m.quaternions).T
        return np.column_stack([x, y, z, w])
    return np.array([[0.0, 0.0, np.sin(a / 2), np.cos(a / 2)] for a in m.yaw])


def read_raw(directory: Path) -> dict:
    """Every message of the bag, decoded with rosbags' reader: {topic: (msgtype, log time ns, message)}."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    out = {}
    with Reader(directory) as reader:
        for conn, log_time, raw in reader.messages():
            assert conn.topic not in out, f"{conn.topic} holds more than one message"
            out[conn.topic] = (conn.msgtype, log_time, store.deserialize_cdr(raw, conn.msgtype))
    return out


def seconds(stamp) -> float:
    assert 0 <= stamp.nanosec < 10**9
    return stamp.sec + stamp.nanosec * 1e-9


@pytest.mark.parametrize("make", [drone, point, panda])
def test_round_trip_through_rosbags(make, rng, tmp_path):
    m = make(rng)
    bag = tmp_path / "flight"
    ros2.write_bag(m, str(bag))

    files = sorted(p.name for p in bag.iterdir())
    assert files == ["flight_0.mcap", "metadata.yaml"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["flight_0.mcap"]
    assert list(tmp_path.iterdir()) == [bag]  # no temporary directory left next to it

    msgs = read_raw(bag)
    topics = {"/emmd/path": "nav_msgs/msg/Path", "/emmd/poses": "geometry_msgs/msg/PoseArray",
              "/emmd/kind": "std_msgs/msg/String"}
    if m.kind == "panda":
        topics["/emmd/joint_trajectory"] = "trajectory_msgs/msg/JointTrajectory"
    assert {topic: msgtype for topic, (msgtype, _, _) in msgs.items()} == topics
    assert msgs["/emmd/kind"][2].data == m.kind

    path, array = msgs["/emmd/path"][2], msgs["/emmd/poses"][2]
    assert path.header.frame_id == array.header.frame_id == "map"
    assert len(path.poses) == len(array.poses) == T
    Q = expected_xyzw(m)
    for k, (stamped, pose) in enumerate(zip(path.poses, array.poses)):
        assert stamped.header.frame_id == "map"
        assert abs(seconds(stamped.header.stamp) - m.t[k]) <= TOL
        for p in (stamped.pose, pose):
            np.testing.assert_allclose([p.position.x, p.position.y, p.position.z], m.positions[k], rtol=0, atol=TOL)
            o = p.orientation
            np.testing.assert_allclose([o.x, o.y, o.z, o.w], Q[k], rtol=0, atol=TOL)

    if m.kind == "panda":
        jt = msgs["/emmd/joint_trajectory"][2]
        assert jt.header.frame_id == "map"
        assert list(jt.joint_names) == [f"panda_joint{i}" for i in range(1, 8)]
        assert len(jt.points) == T
        for k, pt in enumerate(jt.points):
            np.testing.assert_allclose(pt.positions, m.joints[k], rtol=0, atol=TOL)
            np.testing.assert_allclose(pt.velocities, m.joint_velocities[k], rtol=0, atol=TOL)
            assert abs(seconds(pt.time_from_start) - m.t[k]) <= TOL

    back = ros2.read_bag(str(bag))
    assert back["kind"] == m.kind
    np.testing.assert_allclose(back["t"], m.t, rtol=0, atol=TOL)
    np.testing.assert_allclose(back["positions"], m.positions, rtol=0, atol=TOL)
    if m.kind == "point":
        assert back["quaternions"] is None
    else:
        np.testing.assert_allclose(back["quaternions"], m.quaternions, rtol=0, atol=TOL)  # wxyz again
    if m.kind == "panda":
        np.testing.assert_allclose(back["joints"], m.joints, rtol=0, atol=TOL)
    else:
        assert back["joints"] is None


def test_output_is_deterministic(rng, tmp_path):
    m = drone(rng)
    for run in ("a", "b"):
        (tmp_path / run).mkdir()
        ros2.write_bag(m, str(tmp_path / run / "flight"))
    for name in ("flight_0.mcap", "metadata.yaml"):
        assert (tmp_path / "a" / "flight" / name).read_bytes() == (tmp_path / "b" / "flight" / name).read_bytes()
    log_times = [t for _, t, _ in read_raw(tmp_path / "a" / "flight").values()]
    assert log_times == sorted(log_times) and log_times[0] == 0


def test_point_without_yaw_is_identity(tmp_path):
    m = Mission(kind="point", t=np.array([0.0, 1.0]), positions=np.zeros((2, 3)), speeds=np.zeros(2))
    ros2.write_bag(m, str(tmp_path / "bag"))
    for pose in read_raw(tmp_path / "bag")["/emmd/poses"][2].poses:
        o = pose.orientation
        assert (o.x, o.y, o.z, o.w) == (0.0, 0.0, 0.0, 1.0)


def test_existing_directory_is_refused_and_untouched(rng, tmp_path):
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "keep.txt").write_text("mine")
    with pytest.raises(InputError, match="exists already"):
        ros2.write_bag(drone(rng), str(bag))
    assert [p.name for p in bag.iterdir()] == ["keep.txt"] and (bag / "keep.txt").read_text() == "mine"
    assert list(tmp_path.iterdir()) == [bag]


def test_missing_parent_is_refused(rng, tmp_path):
    with pytest.raises(InputError, match="parent"):
        ros2.write_bag(drone(rng), str(tmp_path / "nowhere" / "bag"))
    assert not (tmp_path / "nowhere").exists()


def test_failure_midway_leaves_nothing(rng, tmp_path, monkeypatch):
    def boom(self, connection, timestamp, data):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(Writer, "write", boom)
    with pytest.raises(RuntimeError, match="disk on fire"):
        ros2.write_bag(panda(rng), str(tmp_path / "bag"))
    assert list(tmp_path.iterdir()) == []


def test_write_error_is_input_error_and_leaves_nothing(rng, tmp_path, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(ros2.os, "rename", full)
    with pytest.raises(InputError, match="No space left"):
        ros2.write_bag(drone(rng), str(tmp_path / "bag"))
    assert list(tmp_path.iterdir()) == []


def test_malformed_mission_is_refused_before_writing(rng, tmp_path):
    m = drone(rng)
    bad = Mission(kind="drone", t=m.t, positions=m.positions[:, :2], speeds=m.speeds, quaternions=m.quaternions)
    with pytest.raises(InputError, match="positions"):
        ros2.write_bag(bad, str(tmp_path / "bag"))
    no_joints = Mission(kind="panda", t=m.t, positions=m.positions, speeds=m.speeds, quaternions=m.quaternions)
    with pytest.raises(InputError, match="joints"):
        ros2.write_bag(no_joints, str(tmp_path / "bag"))
    assert list(tmp_path.iterdir()) == []


def _one_line_input_error(directory) -> str:
    with pytest.raises(InputError) as info:
        ros2.read_bag(str(directory))
    message = str(info.value)
    assert str(directory) in message and "\n" not in message
    return message


def test_read_bag_refuses_non_bags(tmp_path):
    _one_line_input_error(tmp_path / "missing")
    empty = tmp_path / "empty"
    empty.mkdir()
    _one_line_input_error(empty)
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "notes.txt").write_text("not a bag\n")
    _one_line_input_error(junk)
    _one_line_input_error(junk / "notes.txt")  # a file, not a directory
    (junk / "metadata.yaml").write_text("rosbag2_bagfile_information: [unterminated\n")
    _one_line_input_error(junk)


def test_read_bag_needs_the_path_topic(tmp_path):
    store = get_typestore(Stores.ROS2_HUMBLE)
    bag = tmp_path / "other"
    with Writer(bag, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        writer.write(conn, 0, store.serialize_cdr(store.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String"))
    assert "/emmd/path" in _one_line_input_error(bag)
