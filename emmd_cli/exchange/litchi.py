"""Litchi waypoint missions (the CSV Litchi Mission Hub imports) of a :class:`Mission`.

Conventions: positions go through the georeference to WGS84 latitude and longitude (degrees); altitudes
are metres above the take-off point (the planned start, ``mission.home``); headings are compass degrees
(0 north, clockwise, [0, 360)) of the mission's ENU yaws (counter-clockwise from east); the gimbal pitch
is the camera's elevation in degrees, positive up, -90 straight down (Litchi's sign as well).
"""

from __future__ import annotations

import csv
import io

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.exchange.dji import check_altitude_mode, format_number, geodetic_waypoints
from emmd_cli.exchange.georef import compass_heading
from emmd_cli.exchange.mission import Mission

ACTIONS = 15  # action slots a waypoint
HEADER = ("latitude,longitude,altitude(m),heading(deg),curvesize(m),rotationdir,gimbalmode,gimbalpitchangle,"
          + ",".join(f"actiontype{k},actionparam{k}" for k in range(1, ACTIONS + 1))
          + ",altitudemode,speed(m/s),poi_latitude,poi_longitude,poi_altitude(m),poi_altitudemode,"
          "photo_timeinterval,photo_distinterval").split(",")
MAX_WAYPOINTS = 99  # Litchi's limit a mission
SPEED_RANGE = (0.0, 15.0)  # m/s; 0 means "the mission's cruise speed" to Litchi
GIMBAL_RANGE = (-90.0, 30.0)  # degrees: Litchi's gimbal pitch range
NO_ACTION, TAKE_PHOTO = -1, 1  # action types
GIMBAL_OFF, GIMBAL_INTERPOLATE = 0, 2  # gimbal modes (1 would point at the POI)
ABOVE_TAKEOFF = 0  # altitude mode (1: above ground)


def litchi_csv(mission: Mission, georef, altitude_mode: str = "relative") -> str:
    """Litchi's mission CSV: its header, then one row a waypoint.

    Each row: latitude, longitude (degrees, 10 decimals), altitude (metres above take-off, ``altitudemode``
    0), heading (compass degrees, 0 when the mission has no yaw), no curve (0: straight legs, stop at
    the point), rotation direction 0; for a camera mission (pitch not None) the gimbal interpolated
    (``gimbalmode`` 2) to the pitch in degrees, clamped to Litchi's -90..30, and a photo on arrival
    (action 1, parameter 0), else the gimbal left alone (mode 0, pitch 0); unused actions -1 (parameter 0);
    the speed into the waypoint clamped to Litchi's 0..15 m/s (0 flies at the mission's cruise speed);
    no point of interest (0s) and no interval photos (-1).

    ``altitude_mode``: Litchi only has altitudes above take-off and above ground, so ``relative`` is the
    one it can fly; ``amsl`` is refused (InputError). More than 99 waypoints (Litchi's limit) is refused
    too: split the plan into sorties (``emmd export --split``).
    """
    check_altitude_mode(altitude_mode)
    if altitude_mode == "amsl":
        raise InputError("Litchi has no AMSL altitudes, only above take-off and above ground: export with "
                         "--altitude-mode relative (heights above the planned start)")
    T = len(mission.positions)
    if T > MAX_WAYPOINTS:
        raise InputError(f"this mission has {T} waypoints and Litchi takes at most {MAX_WAYPOINTS}: split it "
                         "into sorties with `emmd export --split`")
    lat, lon, alt, _ = geodetic_waypoints(mission, georef, altitude_mode)
    headings = np.zeros(T) if mission.yaw is None else compass_heading(mission.yaw)
    speeds = np.clip(np.asarray(mission.speeds, dtype=float), *SPEED_RANGE)
    camera = mission.pitch is not None
    pitches = np.clip(np.degrees(mission.pitch), *GIMBAL_RANGE) if camera else np.zeros(T)

    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(HEADER)
    for i in range(T):
        actions = [TAKE_PHOTO, 0] if camera else [NO_ACTION, 0]
        actions += [NO_ACTION, 0] * (ACTIONS - 1)
        writer.writerow([f"{lat[i]:.10f}", f"{lon[i]:.10f}", format_number(alt[i], 4),
                         format_number(headings[i], 6), 0, 0, GIMBAL_INTERPOLATE if camera else GIMBAL_OFF,
                         format_number(pitches[i], 6), *actions, ABOVE_TAKEOFF, format_number(speeds[i], 3),
                         0, 0, 0, 0, -1, -1])
    return out.getvalue()
