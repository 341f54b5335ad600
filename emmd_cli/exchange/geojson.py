"""GeoJSON (RFC 7946): the path as a LineString, each waypoint as a Point, the fence and zones as Polygons.

Coordinates are [longitude, latitude, altitude] in WGS84 degrees (the order RFC 7946 requires), the
altitude relative to home or AMSL by ``altitude_mode``. Point properties: ``index``, ``t`` (seconds),
``speed`` (m/s, the leg into the waypoint), ``heading`` (compass degrees, 0 north, clockwise), ``gimbal_pitch``
(degrees, positive up) for camera robots. Polygons carry ``role``: ``geofence`` or ``keep_out``.
"""

from __future__ import annotations

import json

import numpy as np

from emmd_cli.exchange.georef import compass_heading
from emmd_cli.exchange.mission import Mission
from emmd_cli.exchange.qgc import _geodetic, zone_outline


def geojson_text(mission: Mission, georef, altitude_mode: str = "relative") -> str:
    (lat, lon, alt), _ = _geodetic(mission, georef, altitude_mode)
    coords = [[float(a), float(b), float(c)] for a, b, c in zip(lon, lat, alt)]
    features = [{"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords},
                 "properties": {"role": "path", "kind": mission.kind, "altitude_mode": altitude_mode,
                                "duration_s": mission.duration}}]
    heading = None if mission.yaw is None else compass_heading(mission.yaw)
    for k, c in enumerate(coords):
        props = {"index": k, "t": float(mission.t[k]), "speed": float(mission.speeds[k])}
        if heading is not None:
            props["heading"] = float(heading[k])
        if mission.pitch is not None:
            props["gimbal_pitch"] = float(np.degrees(mission.pitch[k]))
        features.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": c}, "properties": props})
    rings = ([("geofence", np.asarray(mission.fence["polygon"], float))] if mission.fence is not None else [])
    rings += [("keep_out", zone_outline(z)) for z in mission.zones]
    for role, ring in rings:
        x, y = ring[:, 0], ring[:, 1]
        if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0:  # RFC 7946: exterior rings counter-clockwise
            ring = ring[::-1]
        la, lo, _ = georef.to_geodetic(np.column_stack([ring, np.zeros(len(ring))]))
        closed = [[float(b), float(a)] for a, b in zip(la, lo)]
        features.append({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [closed + closed[:1]]},
                         "properties": {"role": role}})
    return json.dumps({"type": "FeatureCollection", "features": features}, indent=1, allow_nan=False) + "\n"
