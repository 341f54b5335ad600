"""A mission as a ROS 2 bag: the directory ``ros2 bag record -o DIR`` makes (``metadata.yaml`` and one MCAP
file, ``DIR/<name>_0.mcap``), written and read without a ROS install through ``rosbags``.

Frames: every header's ``frame_id`` is ``map``, the mission's local ENU frame (x east, y north, z up), in
metres; times in seconds, angles in radians. Quaternions: ROS stores them x, y, z, w; the mission (and
:func:`read_bag`) stores them w, x, y, z. A camera robot's pose orientation is the camera's quaternion; a
point robot's is the rotation about z by its yaw (counter-clockwise from east), the identity without one.

Topics (one message each, CDR, types of ROS 2 Humble and later):

- ``/emmd/path``: ``nav_msgs/msg/Path``, one ``geometry_msgs/msg/PoseStamped`` per waypoint, its stamp the
  waypoint's time from the start (a start time of 0: stamps are relative, and the bag is deterministic);
- ``/emmd/poses``: ``geometry_msgs/msg/PoseArray``, the same poses;
- ``/emmd/joint_trajectory`` (panda only): ``trajectory_msgs/msg/JointTrajectory``, joints ``panda_joint1``
  .. ``panda_joint7``, one point per waypoint (radians, rad/s, ``time_from_start`` the waypoint's time);
- ``/emmd/kind``: ``std_msgs/msg/String``, the mission's kind (point, drone, multirotor, panda).

The messages are logged at 0, 1, 2, 3 ns of bag time, in that order, so the same mission gives the same bytes.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.exchange.georef import need
from emmd_cli.exchange.mission import Mission

FRAME_ID = "map"
PATH_TOPIC, POSES_TOPIC, JOINTS_TOPIC, KIND_TOPIC = "/emmd/path", "/emmd/poses", "/emmd/joint_trajectory", "/emmd/kind"
TYPES = {PATH_TOPIC: "nav_msgs/msg/Path", POSES_TOPIC: "geometry_msgs/msg/PoseArray",
         JOINTS_TOPIC: "trajectory_msgs/msg/JointTrajectory", KIND_TOPIC: "std_msgs/msg/String"}
PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
KINDS = ("point", "drone", "multirotor", "panda")
BAG_VERSION = 8  # metadata.yaml version 8 (Iron's; rosbags writes 8 or 9): QoS profiles as a YAML string, as Humble has them
_NS = 10**9


def write_bag(mission: Mission, directory: str) -> None:
    """Write ``mission`` as a new ROS 2 bag directory (MCAP storage), as described in the module docstring.

    Atomic: the bag is written in a temporary directory next to ``directory`` and renamed into place; on any
    failure nothing is left behind. InputError when ``directory`` exists already (``ros2 bag record`` refuses
    too), when its parent does not exist, or when the mission cannot be written (shapes, non-finite values).
    """
    rosbag2 = need("rosbags.rosbag2")
    store = _typestore()
    target = Path(directory)
    if target.exists() or target.is_symlink():
        raise InputError(f"{directory}: exists already; a ROS 2 bag is written to a new directory")
    if not target.parent.is_dir():
        raise InputError(f"{directory}: its parent directory {str(target.parent)!r} does not exist")
    messages = _messages(mission, store)  # built (and checked) before anything touches the disk
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    except OSError as err:
        raise InputError(f"{directory}: cannot write there ({err.strerror or err})") from None
    try:
        bag = tmp / f"{target.name}_0"  # rosbags names the MCAP file after its directory: <name>_0.mcap
        with rosbag2.Writer(bag, version=BAG_VERSION, storage_plugin=rosbag2.StoragePlugin.MCAP) as writer:
            for log_time, (topic, message) in enumerate(messages):
                connection = writer.add_connection(topic, TYPES[topic], typestore=store)
                writer.write(connection, log_time, store.serialize_cdr(message, TYPES[topic]))
        if target.exists() or target.is_symlink():  # created while we wrote: do not replace it
            raise InputError(f"{directory}: exists already; a ROS 2 bag is written to a new directory")
        os.rename(bag, target)
    except (OSError, rosbag2.WriterError) as err:
        raise InputError(f"{directory}: cannot write the ROS 2 bag ({_one_line(err)})") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def read_bag(directory: str) -> dict:
    """A bag written by :func:`write_bag`: ``kind`` (str), ``t`` (T,) seconds (the path's stamps),
    ``positions`` (T, 3) metres, ``quaternions`` (T, 4) wxyz (None for a point robot) and ``joints``
    (T, 7) radians (None unless a panda). InputError, one line naming ``directory``, when it cannot be read."""
    rosbag2 = need("rosbags.rosbag2")
    store = _typestore()
    if not Path(directory).is_dir():
        why = "a file, not a bag directory" if Path(directory).exists() else "no such directory"
        raise InputError(f"{directory}: not a ROS 2 bag ({why})")
    found = {}
    try:
        with rosbag2.Reader(Path(directory)) as reader:
            for connection, _, raw in reader.messages():
                topic = connection.topic
                if topic in TYPES and topic not in found:
                    if connection.msgtype != TYPES[topic]:
                        raise InputError(f"{directory}: {topic} holds {connection.msgtype}, not {TYPES[topic]}")
                    found[topic] = store.deserialize_cdr(raw, connection.msgtype)
    except InputError:
        raise
    except Exception as err:  # any reader failure (no metadata, not a bag, corrupt data) is the user's input
        raise InputError(f"{directory}: not a readable ROS 2 bag ({_one_line(err)})") from None
    for topic in (PATH_TOPIC, KIND_TOPIC):
        if topic not in found:
            raise InputError(f"{directory}: holds no {topic} ({TYPES[topic]}): not a bag written by emmd")
    kind, poses = found[KIND_TOPIC].data, found[PATH_TOPIC].poses
    if kind not in KINDS:
        raise InputError(f"{directory}: {KIND_TOPIC} is {kind!r}, not one of {', '.join(KINDS)}")
    if not poses:
        raise InputError(f"{directory}: {PATH_TOPIC} holds no poses")
    t = np.array([p.header.stamp.sec + p.header.stamp.nanosec / _NS for p in poses])
    positions = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in poses])
    quaternions = None if kind == "point" else np.array(
        [[p.pose.orientation.w, p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z] for p in poses])
    joints = None
    if kind == "panda":
        points = found[JOINTS_TOPIC].points if JOINTS_TOPIC in found else []
        if len(points) != len(poses) or any(len(p.positions) != 7 for p in points):
            raise InputError(f"{directory}: a panda's bag needs {JOINTS_TOPIC} with 7 joints at each of the "
                             f"{len(poses)} poses")
        joints = np.array([p.positions for p in points], dtype=float)
    return {"kind": kind, "t": t, "positions": positions, "quaternions": quaternions, "joints": joints}


def _typestore():
    typesys = need("rosbags.typesys")
    return typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)


def _messages(m: Mission, store) -> list[tuple[str, object]]:
    """(topic, message) of the mission, in logging order; InputError when the mission is malformed."""
    t, P, Q = _checked(m)
    ty = store.types
    Time, Duration = ty["builtin_interfaces/msg/Time"], ty["builtin_interfaces/msg/Duration"]
    Header = ty["std_msgs/msg/Header"]
    Pose, Point = ty["geometry_msgs/msg/Pose"], ty["geometry_msgs/msg/Point"]
    Quaternion = ty["geometry_msgs/msg/Quaternion"]
    start = Header(stamp=Time(sec=0, nanosec=0), frame_id=FRAME_ID)
    poses = [Pose(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                  orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))
             for p, q in zip(P, Q)]
    stamped = [ty["geometry_msgs/msg/PoseStamped"](header=Header(stamp=_stamp(Time, tk), frame_id=FRAME_ID),
                                                   pose=pose) for tk, pose in zip(t, poses)]
    out = [(PATH_TOPIC, ty[TYPES[PATH_TOPIC]](header=start, poses=stamped)),
           (POSES_TOPIC, ty[TYPES[POSES_TOPIC]](header=start, poses=poses))]
    if m.kind == "panda":
        J = np.asarray(m.joints, dtype=float)
        V = None if m.joint_velocities is None else np.asarray(m.joint_velocities, dtype=float)
        empty = np.zeros(0)
        points = [ty["trajectory_msgs/msg/JointTrajectoryPoint"](
            positions=J[k].copy(), velocities=empty if V is None else V[k].copy(), accelerations=empty,
            effort=empty, time_from_start=_stamp(Duration, t[k])) for k in range(len(t))]
        out.append((JOINTS_TOPIC, ty[TYPES[JOINTS_TOPIC]](header=start, joint_names=list(PANDA_JOINTS), points=points)))
    out.append((KIND_TOPIC, ty[TYPES[KIND_TOPIC]](data=m.kind)))
    return out


def _checked(m: Mission) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mission's times (T,), positions (T, 3) and ROS orientations (T, 4) xyzw, checked."""
    if m.kind not in KINDS:
        raise InputError(f"a ROS 2 bag holds a mission of kind {', '.join(KINDS)}, not {m.kind!r}")
    t, P = np.asarray(m.t, dtype=float), np.asarray(m.positions, dtype=float)
    T = len(t)
    if T == 0:
        raise InputError("an empty mission (no waypoints) cannot be written as a ROS 2 bag")
    arrays = {"t": (t, (T,)), "positions": (P, (T, 3))}
    if m.quaternions is not None:
        arrays["quaternions"] = (np.asarray(m.quaternions, dtype=float), (T, 4))
    elif m.yaw is not None:
        arrays["yaw"] = (np.asarray(m.yaw, dtype=float), (T,))
    if m.kind == "panda":
        if m.joints is None:
            raise InputError("a panda mission needs its joints to be written as a ROS 2 bag")
        arrays["joints"] = (np.asarray(m.joints, dtype=float), (T, 7))
        if m.joint_velocities is not None:
            arrays["joint_velocities"] = (np.asarray(m.joint_velocities, dtype=float), (T, 7))
    for name, (a, shape) in arrays.items():
        if a.shape != shape or not np.all(np.isfinite(a)):
            raise InputError(f"the mission's {name} must be finite, of shape {shape} for {T} waypoints: got {a.shape}")
    if np.any(np.abs(t) >= 2**31 - 1):
        raise InputError("the mission's times must be under 2^31 s (ROS time stamps hold int32 seconds)")
    if "quaternions" in arrays:
        Q = arrays["quaternions"][0][:, [1, 2, 3, 0]]  # wxyz -> ROS xyzw
    elif "yaw" in arrays:
        half = 0.5 * arrays["yaw"][0]
        Q = np.column_stack([np.zeros(T), np.zeros(T), np.sin(half), np.cos(half)])
    else:
        Q = np.tile([0.0, 0.0, 0.0, 1.0], (T, 1))
    return t, P, Q


def _stamp(cls, seconds: float):
    """A builtin_interfaces Time or Duration (``cls``) of ``seconds``: whole seconds and nanoseconds
    (0 <= nanosec < 1e9), to the nearest nanosecond."""
    sec, nanosec = divmod(int(round(float(seconds) * _NS)), _NS)
    return cls(sec=sec, nanosec=nanosec)


def _one_line(err: BaseException) -> str:
    return " ".join(str(err).split()) or type(err).__name__
