"""MAVLink missions: QGroundControl's ``.plan`` (JSON) and the plain-text ``.waypoints`` (``QGC WPL 110``),
written and read back.

Items, in order, with their MAV_CMD numbers: a take-off (NAV_TAKEOFF, 22) at home to the first waypoint's
altitude; then per waypoint a speed change (DO_CHANGE_SPEED, 178, speed type 1: ground speed, the mean
*horizontal* speed of the leg into it, which is what ArduPilot's WPNAV_SPEED and PX4's cruise speed govern
(the climb is the autopilot's own); set when it differs from the last one set by more than SPEED_STEP, not
for a vertical leg), the waypoint (NAV_WAYPOINT, 16:
hold 0 s, yaw = the compass heading of the camera or of travel, degrees, 0 north, clockwise), and for
camera robots the gimbal (DO_GIMBAL_MANAGER_PITCHYAW, 1000: pitch in degrees, positive up; yaw 0, i.e.
along the vehicle's heading, which the waypoint sets) and one photo (IMAGE_START_CAPTURE, 2000). Frames:
MAV_FRAME_GLOBAL_RELATIVE_ALT (3, altitude above home) or MAV_FRAME_GLOBAL (0, AMSL) for positions by
``altitude_mode``, MAV_FRAME_MISSION (2) for the others. The ``.plan`` adds the geofence (an inclusion
polygon) and the keep-out zones (exclusion polygons, cylinders as circles) from the spec, and the planned
home position (the mission's home). NaN parameters are JSON ``null``, as QGroundControl writes them.
"""

from __future__ import annotations

import json
import math

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.exchange.georef import compass_heading
from emmd_cli.exchange.mission import Mission

NAV_WAYPOINT, NAV_TAKEOFF, DO_CHANGE_SPEED = 16, 22, 178
DO_GIMBAL_MANAGER_PITCHYAW, IMAGE_START_CAPTURE = 1000, 2000
FRAME_GLOBAL, FRAME_MISSION, FRAME_GLOBAL_RELATIVE_ALT = 0, 2, 3
MAV_AUTOPILOT_PX4, MAV_TYPE_QUADROTOR = 12, 2
SPEED_STEP = 0.1    # m/s: a speed change item only when the leg speed changes by more than this
QGC_ALT_RELATIVE, QGC_ALT_AMSL = 1, 2  # QGroundControl's AltitudeMode values
CIRCLE_SIDES = 64   # a zone cylinder in formats without circles


def _geodetic(mission: Mission, georef, altitude_mode: str):
    """Latitudes, longitudes and altitudes of the waypoints and of home (relative to home, or AMSL)."""
    if altitude_mode not in ("relative", "amsl"):
        raise InputError(f"--altitude-mode must be relative or amsl, got {altitude_mode!r}")
    lat, lon, h = georef.to_geodetic(np.vstack([mission.positions, mission.home[None]]))
    alt = h - h[-1] if altitude_mode == "relative" else h
    return (lat[:-1], lon[:-1], alt[:-1]), (float(lat[-1]), float(lon[-1]), float(h[-1]))


def items(mission: Mission, georef, altitude_mode: str = "relative") -> tuple[list[tuple], tuple]:
    """The mission items as (command, frame, params (7,)) and home (lat, lon, AMSL height)."""
    (lat, lon, alt), home = _geodetic(mission, georef, altitude_mode)
    frame = FRAME_GLOBAL_RELATIVE_ALT if altitude_mode == "relative" else FRAME_GLOBAL
    heading = compass_heading(mission.yaw) if mission.yaw is not None else np.full(len(lat), math.nan)
    out = [(NAV_TAKEOFF, frame, (0.0, 0.0, 0.0, math.nan, home[0], home[1], float(alt[0])))]
    speed, ground = None, mission.ground_speeds
    for k in range(len(lat)):
        if ground[k] > 0 and (speed is None or abs(ground[k] - speed) > SPEED_STEP):  # a vertical leg keeps it
            speed = float(ground[k])
            out.append((DO_CHANGE_SPEED, FRAME_MISSION, (1.0, speed, -1.0, 0.0, 0.0, 0.0, 0.0)))
        out.append((NAV_WAYPOINT, frame, (0.0, 0.0, 0.0, float(heading[k]), float(lat[k]), float(lon[k]), float(alt[k]))))
        if mission.pitch is not None:
            out.append((DO_GIMBAL_MANAGER_PITCHYAW, FRAME_MISSION,
                        (float(np.degrees(mission.pitch[k])), 0.0, math.nan, math.nan, 0.0, 0.0, 0.0)))
            out.append((IMAGE_START_CAPTURE, FRAME_MISSION, (0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)))
    return out, home


def _json_number(v: float):
    return None if math.isnan(v) else v


def plan_text(mission: Mission, georef, altitude_mode: str = "relative") -> str:
    """A QGroundControl plan (JSON text)."""
    listed, home = items(mission, georef, altitude_mode)
    mode = QGC_ALT_RELATIVE if altitude_mode == "relative" else QGC_ALT_AMSL
    simple = []
    for i, (cmd, frame, params) in enumerate(listed, start=1):
        item = {"autoContinue": True, "command": cmd, "doJumpId": i, "frame": frame,
                "params": [_json_number(p) for p in params], "type": "SimpleItem"}
        if frame != FRAME_MISSION:
            item.update(AMSLAltAboveTerrain=None, Altitude=params[6], AltitudeMode=mode)
        simple.append(item)
    fence = {"circles": [], "polygons": [], "version": 2}
    if mission.fence is not None:
        fence["polygons"].append({"inclusion": True, "polygon": _latlon(georef, mission.fence["polygon"]), "version": 1})
    for zone in mission.zones:
        (kind, z), = zone.items()
        if kind == "cylinder":
            (lat,), (lon,), _ = georef.to_geodetic(np.array([[*z["center"], 0.0]]))
            fence["circles"].append({"circle": {"center": [float(lat), float(lon)], "radius": z["radius"]},
                                     "inclusion": False, "version": 1})
        else:
            fence["polygons"].append({"inclusion": False, "polygon": _latlon(georef, zone_outline(zone)), "version": 1})
    speeds = mission.speeds[mission.speeds > 0]
    plan = {
        "fileType": "Plan", "geoFence": fence, "groundStation": "emmd",
        "mission": {"cruiseSpeed": float(speeds.max()) if speeds.size else 0.0, "firmwareType": MAV_AUTOPILOT_PX4,
                    "globalPlanAltitudeMode": mode, "hoverSpeed": float(speeds.max()) if speeds.size else 0.0,
                    "items": simple, "plannedHomePosition": list(home), "vehicleType": MAV_TYPE_QUADROTOR,
                    "version": 2},
        "rallyPoints": {"points": [], "version": 2}, "version": 1,
    }
    return json.dumps(plan, indent=2, allow_nan=False) + "\n"


def waypoints_text(mission: Mission, georef, altitude_mode: str = "relative") -> str:
    """The MAVLink plain-text mission: ``QGC WPL 110``, home first (seq 0, AMSL), tab-separated."""
    listed, home = items(mission, georef, altitude_mode)
    rows = [(0, 1, FRAME_GLOBAL, NAV_WAYPOINT, (0.0, 0.0, 0.0, 0.0, *home))]
    rows += [(i, 0, frame, cmd, params) for i, (cmd, frame, params) in enumerate(listed, start=1)]
    lines = ["QGC WPL 110"]
    for seq, current, frame, cmd, params in rows:
        values = "\t".join("0" if math.isnan(p) else repr(float(p)) for p in params)
        lines.append(f"{seq}\t{current}\t{frame}\t{cmd}\t{values}\t1")
    return "\n".join(lines) + "\n"


def zone_outline(zone: dict) -> np.ndarray:
    """A zone's outline in the x-y plane (n, 2): a box's rectangle, a prism's polygon, a cylinder's
    CIRCLE_SIDES-gon."""
    (kind, z), = zone.items()
    if kind == "box":
        (x0, y0), (x1, y1) = z["lo"][:2], z["hi"][:2]
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
    if kind == "cylinder":
        a = np.linspace(0.0, 2.0 * np.pi, CIRCLE_SIDES, endpoint=False)
        return np.asarray(z["center"], float) + z["radius"] * np.stack([np.cos(a), np.sin(a)], axis=1)
    return np.asarray(z["polygon"], float)


def _latlon(georef, polygon) -> list[list[float]]:
    P = np.column_stack([np.asarray(polygon, float), np.zeros(len(polygon))])
    lat, lon, _ = georef.to_geodetic(P)
    return [[float(a), float(b)] for a, b in zip(lat, lon)]


# ----------------------------------------------------------------------------------------- readers


def waypoints_of_items(rows, source: str) -> dict:
    """From (command, frame, params) rows: the waypoints' lat, lon, altitude (n,), their frame, headings
    (degrees or NaN), gimbal pitch (degrees, NaN where none was set) and leg speeds (m/s)."""
    lat, lon, alt, heading, pitch, speed, frames = [], [], [], [], [], [], set()
    current_speed, current_pitch = math.nan, math.nan
    for cmd, frame, p in rows:
        p = [math.nan if v is None else float(v) for v in p]
        if cmd == DO_CHANGE_SPEED:
            current_speed = p[1]
        elif cmd == DO_GIMBAL_MANAGER_PITCHYAW and pitch:
            pitch[-1] = p[0]
            current_pitch = p[0]
        elif cmd == NAV_WAYPOINT:
            lat.append(p[4]), lon.append(p[5]), alt.append(p[6]), heading.append(p[3])
            speed.append(current_speed), pitch.append(current_pitch)
            frames.add(frame)
    if not lat:
        raise InputError(f"{source}: the mission has no waypoints (MAV_CMD_NAV_WAYPOINT items)")
    if len(frames) != 1 or frames - {FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT}:
        raise InputError(f"{source}: waypoints must all be in frame 0 (AMSL) or all in frame 3 (relative), "
                         f"got {sorted(frames)}")
    out = {k: np.array(v, float) for k, v in (("lat", lat), ("lon", lon), ("alt", alt), ("heading", heading),
                                            ("pitch", pitch), ("speed", speed))}
    if not np.all(np.isfinite(np.stack([out["lat"], out["lon"], out["alt"]]))):
        raise InputError(f"{source}: waypoints with NaN or infinite coordinates")
    out["relative"] = frames == {FRAME_GLOBAL_RELATIVE_ALT}
    return out


def read_plan(path: str, text: str) -> tuple[dict, tuple[float, float, float]]:
    """The waypoints of a ``.plan`` file (see :func:`waypoints_of_items`) and its planned home."""
    try:
        plan = json.loads(text)
        mission = plan["mission"]
        rows = [(int(it["command"]), int(it["frame"]), it["params"]) for it in mission["items"]
                if it.get("type") == "SimpleItem"]
        home = tuple(float(v) for v in mission["plannedHomePosition"][:3])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise InputError(f"{path}: not a QGroundControl plan ({type(err).__name__}: {err})") from None
    if plan.get("fileType") != "Plan":
        raise InputError(f"{path}: not a QGroundControl plan (fileType is {plan.get('fileType')!r}, not 'Plan')")
    return waypoints_of_items(rows, path), home


def read_waypoints(path: str, text: str) -> tuple[dict, tuple[float, float, float]]:
    """The waypoints of a ``QGC WPL 110`` file and its home (the first line, seq 0)."""
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines or not lines[0].startswith("QGC WPL"):
        raise InputError(f"{path}: not a MAVLink plain-text mission (no 'QGC WPL' first line)")
    try:
        fields = [ln.split() for ln in lines[1:]]
        rows = [(int(f[3]), int(f[2]), [float(v) for v in f[4:11]]) for f in fields]
    except (IndexError, ValueError) as err:
        raise InputError(f"{path}: a line is not 12 tab-separated mission fields ({err})") from None
    if not rows:
        raise InputError(f"{path}: the mission has no items")
    home = tuple(rows[0][2][4:7])
    return waypoints_of_items(rows[1:], path), home
