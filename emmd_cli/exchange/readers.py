"""Missions read back as trajectories: ``.plan``, ``.waypoints`` and ROS 2 bag directories, so that a mission
edited in another tool can be checked against the spec again (``emmd evaluate``, ``emmd render``).

Geodetic formats need the georeference the mission was exported with (``--origin`` or ``--crs``). The time
step is the median of the legs' times (length over the speed set for them): exactly dt for a mission
emmd exported. A mission with gimbal commands reads as a multirotor (camera yaw from the waypoint
headings, pitch from the gimbal), one without as a 3-D point path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.exchange import qgc
from emmd_cli.exchange.georef import LocalTangent, enu_yaw, need
from emmd_cli.exchange.ros2 import read_bag
from emmd_cli.io import read_trajectory
from emmd_cli.text import input_file, read_text
from emmd_cli.geometry import gimbal, lie
from emmd_cli.trajectory import Trajectory

SUFFIXES = (".plan", ".waypoints", ".ulg")
ULOG_TOPIC = "vehicle_local_position"  # PX4's EKF position: x north, y east, z down (NED), metres
PLANAR_Z = 1e-6  # metres: a point mission whose every altitude is within this of 0 reads as 2-D


def load_trajectory(path: str, georef=None, dt: float = 1.0) -> tuple[Trajectory, float | None]:
    """Any trajectory emmd reads: a mission or flight log (:func:`read_mission`) or a plan's CSV or NPZ
    (:func:`emmd_cli.io.read_trajectory`, with its stored bandwidth)."""
    if path != "-" and is_mission(path):
        if not Path(path).exists():
            raise InputError(f"{path}: not found")
        return read_mission(path, georef, dt), None
    return read_trajectory(path)


def is_mission(path: str) -> bool:
    """Whether ``path`` names a mission format these readers take (a suffix, or a bag directory)."""
    p = Path(path)
    return p.suffix.lower() in SUFFIXES or (p.is_dir() and (p / "metadata.yaml").exists())


def read_mission(path: str, georef=None, dt: float = 1.0) -> Trajectory:
    """The trajectory of a ``.plan``, ``.waypoints``, PX4 ``.ulg`` or ROS 2 bag (``georef``: a
    :mod:`emmd_cli.exchange.georef` frame, needed by the geodetic formats; ``dt``: the step a flight log
    is resampled at)."""
    p = Path(path)
    if p.is_dir():
        return _bag_trajectory(read_bag(path))
    if p.suffix.lower() == ".ulg":
        return read_ulog(path, georef, dt)
    if georef is None:
        raise InputError(f"{path}: a geodetic mission needs the frame it was exported with: give --origin "
                         "LAT,LON,ALT or --crs EPSG:CODE")
    text = read_text(path)
    reader = qgc.read_plan if p.suffix.lower() == ".plan" else qgc.read_waypoints
    wp, home = reader(path, text)
    h = wp["alt"] + home[2] if wp["relative"] else wp["alt"]
    P = georef.from_geodetic(wp["lat"], wp["lon"], h)
    legs = np.linalg.norm(np.diff(P[:, :2], axis=0), axis=1)  # the speed items are ground (horizontal) speeds
    speed = wp["speed"][1:]
    ok = (legs > 0) & np.isfinite(speed) & (speed > 0)
    dt = float(np.median(legs[ok] / speed[ok])) if ok.any() else 1.0
    pitch = wp["pitch"]
    if np.isfinite(pitch).any():
        pitch = np.radians(np.where(np.isfinite(pitch), pitch, pitch[np.isfinite(pitch)][0]))
        yaw = enu_yaw(np.nan_to_num(wp["heading"]))
        R = gimbal.camera_rotation(yaw, pitch)
        states = np.concatenate([P, lie.quat_from_matrix(R)], axis=1)[None]
        return Trajectory("multirotor", states, dt, gimbal=np.stack([yaw, pitch], axis=1)[None])
    return Trajectory("point", _planar(P)[None], dt)


def _planar(P: np.ndarray) -> np.ndarray:
    """A point path flown at z = 0 (a 2-D plan's mission) as 2-D positions, else as given."""
    return P[:, :2] if np.max(np.abs(P[:, 2])) < PLANAR_Z else P


def read_ulog(path: str, georef=None, dt: float = 1.0) -> Trajectory:
    """The vehicle's local position in a PX4 flight log (``vehicle_local_position``, read by pyulog), resampled
    every ``dt`` seconds from its first sample (linear interpolation), as a 3-D point path in ENU metres (x
    east, y north, z up: the log's NED turned). With ``georef`` the positions go through the geodetic
    coordinates of the EKF's origin (``ref_lat``, ``ref_lon``, ``ref_alt``) into that frame; without it they
    stay relative to the EKF's origin."""
    pyulog = need("pyulog")
    input_file(path, "flight log")  # pyulog opens it by name: a regular file within the size limit
    try:
        log = pyulog.ULog(path, [ULOG_TOPIC])
        data = log.get_dataset(ULOG_TOPIC).data
    except (IndexError, KeyError, ValueError, OSError, pyulog.core.ULogException) as err:
        raise InputError(f"{path}: not a PX4 log with {ULOG_TOPIC} ({type(err).__name__}: {err})") from None
    t = np.asarray(data["timestamp"], float) * 1e-6
    ned = np.stack([np.asarray(data[k], float) for k in ("x", "y", "z")], axis=1)
    ok = np.all(np.isfinite(ned), axis=1)
    t, ned = t[ok], ned[ok]
    if len(t) < 2 or not np.all(np.diff(t) > 0):
        raise InputError(f"{path}: {ULOG_TOPIC} needs at least two finite samples in increasing time")
    grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1)
    P = np.stack([np.interp(grid, t, ned[:, 1]), np.interp(grid, t, ned[:, 0]), -np.interp(grid, t, ned[:, 2])], axis=1)
    if georef is not None:
        ref = [float(np.asarray(data[k], float)[ok][0]) for k in ("ref_lat", "ref_lon", "ref_alt")]
        if not np.all(np.isfinite(ref)):
            raise InputError(f"{path}: the log's EKF origin is not set (ref_lat, ref_lon, ref_alt), so --origin "
                             "cannot place it")
        P = georef.from_geodetic(*LocalTangent(*ref).to_geodetic(P))
    return Trajectory("point", P[None], dt)


def _bag_trajectory(bag: dict) -> Trajectory:
    t = np.asarray(bag["t"], float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    if not dt > 0:
        raise InputError("the bag's poses are not in increasing time")
    kind = bag["kind"]
    P = np.asarray(bag["positions"], float)
    if kind == "panda" and bag.get("joints") is not None:
        states = np.concatenate([bag["joints"], P, bag["quaternions"]], axis=1)
    elif kind in ("drone", "multirotor") and bag.get("quaternions") is not None:
        states = np.concatenate([P, bag["quaternions"]], axis=1)
    else:
        kind, states = "point", _planar(P)
    return Trajectory(kind, states[None], dt).normalized()
