"""DJI WPML missions (KMZ for DJI Pilot 2 and FlightHub 2) and Google Earth KML of a :class:`Mission`.

Conventions. The mission is in metres, seconds and radians in its local ENU frame (x east, y north,
z up); a georeference (:class:`~emmd_cli.exchange.georef.LocalTangent` or
:class:`~emmd_cli.exchange.georef.Projected`) places it on WGS84. Angles written here are degrees:

- heading: the ENU yaw (counter-clockwise from east) as a compass heading (0 north, clockwise); WPML's
  ``waypointHeadingAngle`` takes it in [-180, 180), Google Earth's ExtendedData in [0, 360);
- gimbal pitch: the camera's elevation, positive up, -90 straight down (DJI's sign as well).

Altitude modes: ``relative`` writes heights above the planned start (h - h_home, h_home the geodetic height
of ``mission.home``; WPML ``relativeToStartPoint``, so take off from the planned start); ``amsl`` writes the
heights h as given (WPML ``WGS84``). DJI reads ``WGS84`` heights as heights above the WGS84 *ellipsoid*,
which differ from heights above mean sea level by the geoid undulation (tens of metres): for an ``amsl``
DJI mission, give the origin's altitude as an ellipsoidal (GNSS) height.
"""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
import zipfile

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.exchange.georef import compass_heading
from emmd_cli.exchange.mission import Mission

KML_NS = "http://www.opengis.net/kml/2.2"
WPML_NS = "http://www.dji.com/wpmz/1.0.2"
ALTITUDE_MODES = ("relative", "amsl")
SPEED_RANGE = (1.0, 15.0)  # m/s: WPML waypointSpeed, autoFlightSpeed and globalTransitionalSpeed
TAKEOFF_RANGE = (1.2, 1500.0)  # m: WPML takeOffSecurityHeight with a remote controller
TAKEOFF_DEFAULT = 1.5  # m: the least take-off security height written when none is given
# the aircraft the mission declares: M30/M30T-class (droneEnumValue 67, sub-type 0: M30), the model of
# DJI's own WPML samples; Pilot 2 on another aircraft asks to convert the route on import
DRONE_ENUM, DRONE_SUB_ENUM = 67, 0
ZIP_TIME = (1980, 1, 1, 0, 0, 0)  # fixed entry timestamps: the same mission gives the same bytes


def format_number(value: float, places: int) -> str:
    """``value`` with at most ``places`` decimals, trailing zeros dropped (``-0`` written ``0``)."""
    text = f"{float(value):.{places}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def check_altitude_mode(altitude_mode: str) -> None:
    """InputError unless ``altitude_mode`` is one of :data:`ALTITUDE_MODES`."""
    if altitude_mode not in ALTITUDE_MODES:
        raise InputError(f"--altitude-mode must be one of {', '.join(ALTITUDE_MODES)}, got {altitude_mode!r}")


def geodetic_waypoints(mission: Mission, georef, altitude_mode: str = "relative"):
    """Latitudes, longitudes (degrees, WGS84) and altitudes (metres) of the waypoints, and their heights
    above the planned start: ``(lat, lon, alt, relative)``, ``alt`` the relative heights (``relative``) or
    the geodetic heights h (``amsl``)."""
    check_altitude_mode(altitude_mode)
    P = np.asarray(mission.positions, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) == 0 or not np.isfinite(P).all():
        raise InputError("a mission needs one or more finite 3-D waypoints")
    lat, lon, h = georef.to_geodetic(P)
    h_home = georef.to_geodetic(np.asarray(mission.home, dtype=float).reshape(1, 3))[2][0]
    relative = h - h_home
    return lat, lon, (relative if altitude_mode == "relative" else h), relative


def signed_heading(yaw: np.ndarray) -> np.ndarray:
    """Compass headings in degrees in [-180, 180) (0 north, clockwise) of ENU yaws (radians)."""
    return np.mod(compass_heading(yaw) + 180.0, 360.0) - 180.0


def _el(parent: ET.Element, tag: str, text=None) -> ET.Element:
    """A child element (``wpml:`` tags are written with their prefix, declared on the root)."""
    child = ET.SubElement(parent, tag)
    if text is not None:
        child.text = str(text)
    return child


def _document(namespaces: dict) -> tuple[ET.Element, ET.Element]:
    root = ET.Element("kml", {("xmlns" if not p else f"xmlns:{p}"): ns for p, ns in namespaces.items()})
    return root, _el(root, "Document")


def _serialise(root: ET.Element) -> bytes:
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def _mission_config(doc: ET.Element, takeoff: float, transit: float) -> None:
    config = _el(doc, "wpml:missionConfig")
    _el(config, "wpml:flyToWaylineMode", "safely")
    _el(config, "wpml:finishAction", "goHome")
    _el(config, "wpml:exitOnRCLost", "executeLostAction")
    _el(config, "wpml:executeRCLostAction", "goBack")
    _el(config, "wpml:takeOffSecurityHeight", format_number(takeoff, 3))
    _el(config, "wpml:globalTransitionalSpeed", format_number(transit, 3))
    drone = _el(config, "wpml:droneInfo")
    _el(drone, "wpml:droneEnumValue", DRONE_ENUM)  # M30-class (67/0), see DRONE_ENUM
    _el(drone, "wpml:droneSubEnumValue", DRONE_SUB_ENUM)


def _heading_param(parent: ET.Element, tag: str, heading) -> None:
    param = _el(parent, tag)
    _el(param, "wpml:waypointHeadingMode", "followWayline" if heading is None else "smoothTransition")
    _el(param, "wpml:waypointHeadingAngle", "0" if heading is None else format_number(heading, 9))
    _el(param, "wpml:waypointPoiPoint", "0.000000,0.000000,0.000000")
    _el(param, "wpml:waypointHeadingPathMode", "followBadArc")  # the shorter way round


def _turn_param(parent: ET.Element) -> None:
    param = _el(parent, "wpml:waypointTurnParam")
    _el(param, "wpml:waypointTurnMode", "toPointAndStopWithDiscontinuityCurvature")
    _el(param, "wpml:waypointTurnDampingDist", "0")


def _camera_actions(parent: ET.Element, index: int, pitch_deg: float) -> None:
    """On reaching waypoint ``index``: turn the gimbal to ``pitch_deg`` (absolute), then take a photo."""
    group = _el(parent, "wpml:actionGroup")
    _el(group, "wpml:actionGroupId", index)
    _el(group, "wpml:actionGroupStartIndex", index)
    _el(group, "wpml:actionGroupEndIndex", index)
    _el(group, "wpml:actionGroupMode", "sequence")
    _el(_el(group, "wpml:actionTrigger"), "wpml:actionTriggerType", "reachPoint")
    rotate = _el(group, "wpml:action")
    _el(rotate, "wpml:actionId", 0)
    _el(rotate, "wpml:actionActuatorFunc", "gimbalRotate")
    p = _el(rotate, "wpml:actionActuatorFuncParam")
    for tag, value in (("gimbalHeadingYawBase", "aircraft"), ("gimbalRotateMode", "absoluteAngle"),
                       ("gimbalPitchRotateEnable", 1), ("gimbalPitchRotateAngle", format_number(pitch_deg, 9)),
                       ("gimbalRollRotateEnable", 0), ("gimbalRollRotateAngle", 0),
                       ("gimbalYawRotateEnable", 0), ("gimbalYawRotateAngle", 0),
                       ("gimbalRotateTimeEnable", 0), ("gimbalRotateTime", 0), ("payloadPositionIndex", 0)):
        _el(p, f"wpml:{tag}", value)
    photo = _el(group, "wpml:action")
    _el(photo, "wpml:actionId", 1)
    _el(photo, "wpml:actionActuatorFunc", "takePhoto")
    p = _el(photo, "wpml:actionActuatorFuncParam")
    _el(p, "wpml:payloadPositionIndex", 0)
    _el(p, "wpml:useGlobalPayloadLensIndex", 0)


def _placemark(folder: ET.Element, i: int, lon: float, lat: float, speed: float, heading, pitch_deg,
               heights: dict) -> ET.Element:
    """A waypoint: its point, index, heights (``heights``: tag -> metres), speed, heading, turn and camera
    actions, in the order of DJI's samples."""
    mark = _el(folder, "Placemark")
    _el(_el(mark, "Point"), "coordinates", f"{lon:.10f},{lat:.10f}")
    _el(mark, "wpml:index", i)
    for tag, value in heights.items():
        _el(mark, tag, format_number(value, 4))
    _el(mark, "wpml:waypointSpeed", format_number(speed, 3))
    _heading_param(mark, "wpml:waypointHeadingParam", heading)
    _turn_param(mark)
    _el(mark, "wpml:useStraightLine", 1)
    if pitch_deg is not None:
        _camera_actions(mark, i, pitch_deg)
    return mark


def kmz_bytes(mission: Mission, georef, altitude_mode: str = "relative", takeoff_height: float | None = None) -> bytes:
    """A DJI WPML mission (the KMZ DJI Pilot 2 and FlightHub 2 import): a zip of ``wpmz/template.kml`` (the
    editable waypoint template) and ``wpmz/waylines.wpml`` (the route the aircraft executes).

    One Placemark a waypoint: its longitude and latitude (degrees, 10 decimals), height (metres, see the
    module's altitude modes), heading (compass degrees in [-180, 180), turned to smoothly between
    waypoints), a stop at the point (no corner cutting) on straight legs, and for a camera mission (pitch
    not None) a gimbal turn to its pitch (degrees, positive up) and a photo on arrival.

    Speeds: ``waypointSpeed`` is the speed of the leg *out of* the waypoint, to the next one (DJI's WPML
    reference: "the speed from the current waypoint to the next"; the last waypoint repeats its leg in), the
    mission's 3-D leg speed, as the aircraft flies the straight leg; the global speeds are its largest,
    each *clamped to DJI's 1..15 m/s* (a slower or faster plan flies at the bound). ``takeoff_height``:
    the take-off security height (metres above the start; default the larger of 1.5 m and the first
    waypoint's height above the start), clamped to DJI's 1.2..1500 m. The mission declares an M30-class
    aircraft (droneEnumValue 67/0). The zip's timestamps are fixed: the same mission gives the same bytes.
    """
    lat, lon, alt, relative = geodetic_waypoints(mission, georef, altitude_mode)
    T = len(lat)
    if T < 2:
        raise InputError(f"a DJI wayline needs at least two waypoints, this mission has {T}")
    legs_out = np.append(mission.speeds[1:], mission.speeds[-1:])  # speeds[k]: the leg into k
    speeds = np.clip(np.asarray(legs_out, dtype=float), *SPEED_RANGE)
    top = float(np.clip(np.max(mission.speeds), *SPEED_RANGE))
    takeoff = max(TAKEOFF_DEFAULT, float(relative[0])) if takeoff_height is None else float(takeoff_height)
    if not np.isfinite(takeoff):
        raise InputError(f"the take-off security height must be a finite number of metres, got {takeoff_height}")
    takeoff = float(np.clip(takeoff, *TAKEOFF_RANGE))
    headings = None if mission.yaw is None else signed_heading(mission.yaw)
    pitches = None if mission.pitch is None else np.degrees(mission.pitch)

    def waypoint(folder, i, heights):
        return _placemark(folder, i, lon[i], lat[i], speeds[i], None if headings is None else headings[i],
                          None if pitches is None else pitches[i], heights)

    # waylines.wpml: what the aircraft flies
    root, doc = _document({"": KML_NS, "wpml": WPML_NS})
    _mission_config(doc, takeoff, top)
    folder = _el(doc, "Folder")
    _el(folder, "wpml:templateId", 0)
    _el(folder, "wpml:executeHeightMode", "relativeToStartPoint" if altitude_mode == "relative" else "WGS84")
    _el(folder, "wpml:waylineId", 0)
    _el(folder, "wpml:autoFlightSpeed", format_number(top, 3))
    for i in range(T):
        waypoint(folder, i, {"wpml:executeHeight": alt[i]})
    waylines = _serialise(root)

    # template.kml: the same route as a waypoint template (what Pilot 2 shows and edits)
    root, doc = _document({"": KML_NS, "wpml": WPML_NS})
    _el(doc, "wpml:author", "emmd")
    _mission_config(doc, takeoff, top)
    folder = _el(doc, "Folder")
    _el(folder, "wpml:templateType", "waypoint")
    _el(folder, "wpml:templateId", 0)
    frame = _el(folder, "wpml:waylineCoordinateSysParam")
    _el(frame, "wpml:coordinateMode", "WGS84")
    # the template's only absolute mode is EGM96 (geoid): the amsl heights are written as given
    _el(frame, "wpml:heightMode", "relativeToStartPoint" if altitude_mode == "relative" else "EGM96")
    _el(folder, "wpml:autoFlightSpeed", format_number(top, 3))
    _el(folder, "wpml:globalHeight", format_number(alt[0], 4))
    _el(folder, "wpml:caliFlightEnable", 0)
    _el(folder, "wpml:gimbalPitchMode", "manual" if pitches is None else "usePointSetting")
    _heading_param(folder, "wpml:globalWaypointHeadingParam", None if headings is None else headings[0])
    _el(folder, "wpml:globalWaypointTurnMode", "toPointAndStopWithDiscontinuityCurvature")
    _el(folder, "wpml:globalUseStraightLine", 1)
    for i in range(T):
        mark = waypoint(folder, i, {"wpml:ellipsoidHeight": alt[i], "wpml:height": alt[i]})
        for tag in ("useGlobalHeight", "useGlobalSpeed", "useGlobalHeadingParam", "useGlobalTurnParam"):
            _el(mark, f"wpml:{tag}", 0)
        if pitches is not None:
            _el(mark, "wpml:gimbalPitchAngle", format_number(pitches[i], 9))
    template = _serialise(root)

    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, data in (("wpmz/template.kml", template), ("wpmz/waylines.wpml", waylines)):
            entry = zipfile.ZipInfo(name, date_time=ZIP_TIME)
            entry.compress_type = zipfile.ZIP_DEFLATED
            entry.create_system = 3  # Unix, on every platform (the default depends on the one writing)
            entry.external_attr = 0o644 << 16
            archive.writestr(entry, data)
    return buffer.getvalue()


def kml_text(mission: Mission, georef, altitude_mode: str = "relative") -> str:
    """A Google Earth KML of the mission: the path as a LineString (``lon,lat,alt``) and one Point
    Placemark a waypoint, named by its index (0..), with ExtendedData ``t`` (s), ``speed`` (m/s),
    ``heading`` (compass degrees, [0, 360)) and ``gimbal_pitch`` (degrees, positive up) when known.

    Altitudes: ``relative`` writes heights above the start as ``relativeToGround`` (Google Earth measures
    them from the terrain under each point, so the picture is exact over ground level with the start);
    ``amsl`` writes the heights h as ``absolute``."""
    lat, lon, alt, _ = geodetic_waypoints(mission, georef, altitude_mode)
    mode = "relativeToGround" if altitude_mode == "relative" else "absolute"
    headings = None if mission.yaw is None else compass_heading(mission.yaw)
    pitches = None if mission.pitch is None else np.degrees(mission.pitch)
    coords = [f"{lon[i]:.10f},{lat[i]:.10f},{format_number(alt[i], 4)}" for i in range(len(lat))]

    root, doc = _document({"": KML_NS})
    _el(doc, "name", f"emmd {mission.kind} mission")
    path = _el(doc, "Placemark")
    _el(path, "name", "path")
    line = _el(path, "LineString")
    _el(line, "altitudeMode", mode)
    _el(line, "coordinates", " ".join(coords))
    for i, xyz in enumerate(coords):
        mark = _el(doc, "Placemark")
        _el(mark, "name", i)
        data = _el(mark, "ExtendedData")
        values = {"t": format_number(mission.t[i], 6), "speed": format_number(mission.speeds[i], 6)}
        if headings is not None:
            values["heading"] = format_number(headings[i], 9)
        if pitches is not None:
            values["gimbal_pitch"] = format_number(pitches[i], 9)
        for name, value in values.items():
            _el(ET.SubElement(data, "Data", name=name), "value", value)
        point = _el(mark, "Point")
        _el(point, "altitudeMode", mode)
        _el(point, "coordinates", xyz)
    return _serialise(root).decode("utf-8")
