"""A plan as a mission: what every export format writes, in metres, seconds and radians.

Frames: the plan's frame, x east, y north, z up (ENU), scaled to metres by ``--units``; a 2-D plan flies
at z = 0 (relative to home). Angles: ``yaw`` counter-clockwise from east (ENU, radians; exporters convert
to compass headings, 0 north, clockwise, with :func:`emmd_cli.exchange.georef.compass_heading`),
``pitch`` the camera's elevation, positive up (-pi/2 straight down). Times in seconds from the start.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.geometry import gimbal
from emmd_cli.geometry.airspace import from_spec
from emmd_cli.io import read_sorties, read_trajectory
from emmd_cli.pipelines.sorties import sortie_trajectory
from emmd_cli.spec import parse_spec
from emmd_cli.trajectory import Trajectory

UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "ft": 0.3048, "in": 0.0254}  # metres per unit
MAX_SPEED = 1000.0  # m/s: the fastest leg a mission may hold (three times a fast airliner's)
MAX_COORDINATE = 1e8  # metres: the largest coordinate (a projected CRS's northings reach 1e7)


@dataclass(frozen=True)
class Mission:
    """``kind`` (point, drone, multirotor, panda); ``t`` (T,) seconds; ``positions`` (T, 3) metres;
    ``quaternions`` (T, 4) the camera's, wxyz, or None; ``yaw`` and ``pitch`` (T,) radians or None (no
    camera: yaw the direction of travel, pitch None); ``speeds`` (T,) m/s, the mean speed of the leg into
    each waypoint (its length over dt, so a waypoint autopilot keeps the plan's timing; the first: the
    first leg's); ``joints`` and ``joint_velocities`` (T, 7) radians and rad/s of a panda;
    ``zones`` and ``fence`` the spec's keep-out zones and geofence in metres (as :func:`zone_dict` writes
    them); ``home`` (3,) metres: the take-off point, by default on the ground (z = 0) below the planned
    start, so relative altitudes are heights above z = 0."""

    kind: str
    t: np.ndarray
    positions: np.ndarray
    speeds: np.ndarray
    quaternions: np.ndarray | None = None
    yaw: np.ndarray | None = None
    pitch: np.ndarray | None = None
    joints: np.ndarray | None = None
    joint_velocities: np.ndarray | None = None
    zones: tuple = ()
    fence: dict | None = None
    home: np.ndarray = field(default=None)

    def __post_init__(self):
        if self.home is None:
            object.__setattr__(self, "home", np.array([self.positions[0, 0], self.positions[0, 1], 0.0]))

    @property
    def ground_speeds(self) -> np.ndarray:
        """(T,) m/s: the horizontal speed of the leg into each waypoint (the first: the first leg's)."""
        if len(self.t) < 2:
            return np.zeros(len(self.t))
        legs = np.linalg.norm(np.diff(self.positions[:, :2], axis=0), axis=1) / np.diff(self.t)
        return np.concatenate([legs[:1], legs])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


def from_trajectory(traj: Trajectory, config: dict | None = None, units: str = "m") -> Mission:
    """The mission of a one-agent trajectory (``config``: the plan's resolved settings, for its zones)."""
    if traj.agents != 1:
        raise InputError(f"a mission is one vehicle's: this trajectory has {traj.agents} agents")
    if units not in UNITS:
        raise InputError(f"--units must be one of {', '.join(UNITS)}, got {units!r}")
    s = UNITS[units]
    P = np.asarray(traj.positions[0], dtype=float)
    if P.shape[1] not in (2, 3):
        raise InputError(f"a {P.shape[1]}-D trajectory cannot be flown: missions are 2-D or 3-D")
    P = s * (np.column_stack([P, np.zeros(len(P))]) if P.shape[1] == 2 else P)
    T, dt = len(P), traj.dt
    t = np.arange(T) * dt
    legs = np.linalg.norm(np.diff(P, axis=0), axis=1) / dt  # each leg flown in dt seconds
    speeds = np.concatenate([legs[:1], legs]) if T > 1 else np.zeros(1)
    quats = yaw = pitch = joints = qdot = None
    if traj.is_camera:
        quats = traj.quaternions[0]
        R = traj.rotations()[0]
        yaw, pitch = gimbal.yaw_pitch(R[:, :, 2])
        if traj.gimbal is not None:
            yaw, pitch = traj.gimbal[0, :, 0], traj.gimbal[0, :, 1]
    elif traj.headings is not None:
        yaw = gimbal.wrap(traj.headings[0])
    elif T > 1:
        D = np.diff(P[:, :2], axis=0)
        yaw = np.arctan2(D[:, 1], D[:, 0])
        yaw = np.concatenate([yaw, yaw[-1:]])
    if traj.kind == "panda":
        joints = traj.joints[0]
        qdot = np.gradient(joints, dt, axis=0) if T > 1 else np.zeros_like(joints)
    space = _stored_airspace(config, traj.positions.shape[-1])
    zones = tuple(_scaled(z, s) for z in space.get("keep_out", []) if "mesh" not in z)
    fence = None if space.get("geofence") is None else _scaled({"prism": space["geofence"]}, s)["prism"]
    return _checked(Mission(kind=traj.kind, t=t, positions=P, speeds=speeds, quaternions=quats, yaw=yaw,
                            pitch=pitch, joints=joints, joint_velocities=qdot, zones=zones, fence=fence))


def _stored_airspace(config, dim: int) -> dict:
    """A plan's stored zones and fence (``config["airspace"]``), checked as strictly as a spec's (the same
    schema and geometry checks; mesh zones, stored by their clearance only, are left out); InputError naming
    what is wrong."""
    if config is None:
        return {}
    if not isinstance(config, dict):
        raise InputError(f"the plan's stored config is a {type(config).__name__}, not a mapping")
    space = config.get("airspace") or {}
    if not isinstance(space, dict) or set(space) - {"keep_out", "geofence"}:
        raise InputError("the plan's stored airspace must be a mapping of keep_out and geofence")
    keep_out = space.get("keep_out") or []
    if not isinstance(keep_out, list) or not all(isinstance(z, dict) for z in keep_out):
        raise InputError("the plan's stored keep_out must be a list of zones (mappings)")
    shapes = [z for z in keep_out if "mesh" not in z]
    checked = parse_spec({"keep_out": shapes, "geofence": space.get("geofence")}, source="the plan's stored zones")
    from_spec(checked, dim)
    return {"keep_out": shapes, "geofence": space.get("geofence")}


def _checked(m: Mission) -> Mission:
    """``m`` if every value is finite and within its field's range (InputError otherwise): no mission file
    gets an infinite speed, a position at NaN or a gimbal pitched past straight down or up."""
    for name in ("t", "positions", "quaternions", "yaw", "pitch", "joints", "joint_velocities"):
        v = getattr(m, name)
        if v is not None and not np.all(np.isfinite(v)):
            raise InputError(f"the plan's {name.replace('_', ' ')} are not all finite numbers")
    if np.any(np.abs(m.positions) > MAX_COORDINATE):
        raise InputError(f"the plan reaches a coordinate of {float(np.max(np.abs(m.positions))):.4g} m, beyond "
                         f"{MAX_COORDINATE:g} m: is --units right?")
    if np.any(m.speeds > MAX_SPEED):
        raise InputError(f"the plan flies a leg at {float(np.max(m.speeds)):.4g} m/s, faster than {MAX_SPEED:g} m/s: "
                         "is --units right?")
    if m.pitch is not None and np.any(np.abs(m.pitch) > np.pi / 2 + 1e-9):
        raise InputError(f"the plan's gimbal pitch reaches {np.degrees(float(np.max(np.abs(m.pitch)))):.4g} degrees, "
                         "past straight up or down (-90 to 90)")
    return m


def _scaled(zone: dict, s: float) -> dict:
    """A zone dict (``box``, ``cylinder``, ``prism``) with its lengths times s."""
    (kind, z), = zone.items()
    return {kind: {key: None if value is None else (np.asarray(value, float) * s).tolist() for key, value in z.items()}}


def sorties_of(path: str, units: str = "m") -> list[Mission]:
    """The missions of the sorties a plan NPZ was split into (``emmd plan --max-flight-time``), each from
    and to ``--home`` (their take-off point the ground below it, as for a whole plan)."""
    if not path.lower().endswith(".npz"):
        raise InputError(f"{path}: --split needs the plan's NPZ (emmd plan --max-flight-time S --home X,Y,Z "
                         "-o PLAN.npz): a CSV does not hold the split")
    traj, _ = read_trajectory(path)
    sorties, home, speed, climb = read_sorties(path)
    config = stored_config(path)
    return [from_trajectory(sortie_trajectory(traj, home, s, speed, climb), config, units) for s in sorties]


def agent(traj: Trajectory, a: int) -> Trajectory:
    """Agent a of a trajectory, as a one-agent trajectory."""
    k = slice(a, a + 1)
    return replace(traj, states=traj.states[k],
                   **{name: None if getattr(traj, name) is None else getattr(traj, name)[k]
                      for name in ("velocities", "headings", "gimbal")})


def read_plan_npz(path: str, units: str = "m") -> list[Mission]:
    """The missions of a plan NPZ written by ``emmd plan -o PLAN.npz``, one per agent (its zones from the stored
    config), or of its CSV."""
    traj, _ = read_trajectory(path)
    config = stored_config(path) if path.lower().endswith(".npz") else {}
    return [from_trajectory(agent(traj, a), config, units) for a in range(traj.agents)]


def stored_config(path: str):
    """The resolved settings a plan NPZ stores (``config_json``; {} without them), as decoded JSON."""
    with np.load(path, allow_pickle=False) as z:
        if "config_json" not in z.files:
            return {}
        try:
            return json.loads(str(z["config_json"]))
        except (json.JSONDecodeError, RecursionError):
            raise InputError(f"{path}: its config_json is not JSON") from None
