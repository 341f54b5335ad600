"""MAVLink missions and GeoJSON: pymavlink's own waypoint loader reads the .waypoints file, the .plan holds
every key and command number of QGroundControl's documented schema and reads back through our reader,
GeoJSON follows RFC 7946's coordinate order; the georeference round-trips through pyproj to 1 mm at 10 km."""

import json
import math

import numpy as np
import pytest

from emmd_cli.errors import InputError
from emmd_cli.exchange import qgc
from emmd_cli.exchange.geojson import geojson_text
from emmd_cli.exchange.georef import LocalTangent, Projected, compass_heading, enu_yaw, parse_origin
from emmd_cli.exchange.mission import Mission
from emmd_cli.exchange.readers import read_mission

ORIGIN = LocalTangent(47.4, 8.5, 400.0)


def helix(n=20, camera=True):
    a = np.linspace(0, 3 * np.pi, n)
    P = np.stack([30 * np.cos(a), 30 * np.sin(a), 20 + np.linspace(0, 30, n)], axis=1)
    t = np.arange(n) * 2.0
    legs = np.linalg.norm(np.diff(P, axis=0), axis=1) / 2.0
    yaw = np.arctan2(-P[:, 1], -P[:, 0])  # looking at the axis
    return Mission(kind="multirotor" if camera else "point", t=t, positions=P, speeds=np.concatenate([legs[:1], legs]),
                   yaw=yaw, pitch=np.full(n, -0.3) if camera else None,
                   quaternions=np.tile([1.0, 0, 0, 0], (n, 1)) if camera else None,
                   fence={"polygon": [[-50, -50], [50, -50], [50, 50], [-50, 50]], "z": [5, 100]},
                   zones=({"cylinder": {"center": [0.0, 0.0], "radius": 5.0, "z": [0, 60]}},
                          {"box": {"lo": [40, 40, 0], "hi": [45, 45, 10]}}))


def test_waypoints_read_by_pymavlink(tmp_path):
    from pymavlink import mavwp

    m = helix()
    f = tmp_path / "m.waypoints"
    f.write_text(qgc.waypoints_text(m, ORIGIN))
    loader = mavwp.MAVWPLoader()
    n = loader.load(str(f))
    items = [loader.wp(i) for i in range(n)]
    assert n == 1 + 1 + len(m.t) * 3 + sum(1 for i in items if i.command == qgc.DO_CHANGE_SPEED)
    nav = [w for w in items[1:] if w.command == qgc.NAV_WAYPOINT]
    assert len(nav) == len(m.t)
    lat, lon, h = ORIGIN.to_geodetic(m.positions)
    _, _, h_home = ORIGIN.to_geodetic(m.home[None])
    assert np.allclose([w.x for w in nav], lat, atol=1e-9) and np.allclose([w.y for w in nav], lon, atol=1e-9)
    assert np.allclose([w.z for w in nav], h - h_home[0], atol=1e-6)  # relative to home
    assert all(w.frame == qgc.FRAME_GLOBAL_RELATIVE_ALT for w in nav)
    assert np.allclose([w.param4 for w in nav], compass_heading(m.yaw), atol=1e-9)
    gimbal = [w for w in items if w.command == qgc.DO_GIMBAL_MANAGER_PITCHYAW]
    assert len(gimbal) == len(m.t) and np.allclose([w.param1 for w in gimbal], np.degrees(-0.3))
    assert sum(w.command == qgc.IMAGE_START_CAPTURE for w in items) == len(m.t)


REQUIRED_TOP = {"fileType", "geoFence", "groundStation", "mission", "rallyPoints", "version"}
REQUIRED_MISSION = {"cruiseSpeed", "firmwareType", "hoverSpeed", "items", "plannedHomePosition", "vehicleType", "version"}
REQUIRED_ITEM = {"autoContinue", "command", "doJumpId", "frame", "params", "type"}
KNOWN_COMMANDS = {16: "MAV_CMD_NAV_WAYPOINT", 22: "MAV_CMD_NAV_TAKEOFF", 178: "MAV_CMD_DO_CHANGE_SPEED",
                  1000: "MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW", 2000: "MAV_CMD_IMAGE_START_CAPTURE"}


def test_plan_matches_the_documented_schema():
    from pymavlink.dialects.v20 import common

    m = helix()
    plan = json.loads(qgc.plan_text(m, ORIGIN))
    assert REQUIRED_TOP <= set(plan) and plan["fileType"] == "Plan" and plan["version"] == 1
    mission = plan["mission"]
    assert REQUIRED_MISSION <= set(mission) and mission["version"] == 2
    assert len(mission["plannedHomePosition"]) == 3
    for i, item in enumerate(mission["items"], start=1):
        assert REQUIRED_ITEM <= set(item) and item["type"] == "SimpleItem" and item["doJumpId"] == i
        assert len(item["params"]) == 7
        assert getattr(common, KNOWN_COMMANDS[item["command"]]) == item["command"]  # pymavlink's numbering
        if item["command"] in (16, 22):
            assert {"Altitude", "AltitudeMode", "AMSLAltAboveTerrain"} <= set(item)
    fence = plan["geoFence"]
    assert fence["version"] == 2 and len(fence["circles"]) == 1 and len(fence["polygons"]) == 2
    assert [p["inclusion"] for p in fence["polygons"]] == [True, False] and fence["circles"][0]["inclusion"] is False
    assert fence["circles"][0]["circle"]["radius"] == 5.0


@pytest.mark.parametrize("suffix", [".plan", ".waypoints"])
@pytest.mark.parametrize("mode", ["relative", "amsl"])
def test_round_trip_through_our_reader(tmp_path, suffix, mode):
    m = helix()
    f = tmp_path / f"m{suffix}"
    f.write_text((qgc.plan_text if suffix == ".plan" else qgc.waypoints_text)(m, ORIGIN, mode))
    traj = read_mission(str(f), ORIGIN)
    assert traj.kind == "multirotor" and traj.dt == pytest.approx(2.0, rel=1e-9)
    assert np.allclose(traj.positions[0], m.positions, atol=1e-6)
    assert np.allclose(traj.gimbal[0, :, 1], -0.3) and np.allclose(np.cos(traj.gimbal[0, :, 0] - m.yaw), 1.0)


def test_reader_refuses_bad_missions(tmp_path):
    for name, text in (("a.plan", "{"), ("b.plan", json.dumps({"fileType": "Other", "mission": {"items": [],
                                                                "plannedHomePosition": [0, 0, 0]}})),
                       ("c.waypoints", "hello\n"), ("d.waypoints", "QGC WPL 110\n0\t1\t0\t16\n")):
        f = tmp_path / name
        f.write_text(text)
        with pytest.raises(InputError):
            read_mission(str(f), ORIGIN)
    with pytest.raises(InputError, match="origin"):
        read_mission(str(tmp_path / "a.plan"), None)


def test_geojson_coordinates_are_lon_lat():
    m = helix(camera=False)
    doc = json.loads(geojson_text(m, ORIGIN))
    path = doc["features"][0]
    assert path["geometry"]["type"] == "LineString"
    lat, lon, _ = ORIGIN.to_geodetic(m.positions)
    coords = np.array(path["geometry"]["coordinates"])
    assert np.allclose(coords[:, 0], lon) and np.allclose(coords[:, 1], lat)
    points = [f for f in doc["features"] if f["geometry"]["type"] == "Point"]
    assert len(points) == len(m.t) and "gimbal_pitch" not in points[0]["properties"]
    polygons = [f for f in doc["features"] if f["geometry"]["type"] == "Polygon"]
    assert [f["properties"]["role"] for f in polygons] == ["geofence", "keep_out", "keep_out"]
    for f in polygons:  # closed, counter-clockwise exterior rings
        ring = np.array(f["geometry"]["coordinates"][0])
        assert np.allclose(ring[0], ring[-1])
        assert np.sum(ring[:-1, 0] * ring[1:, 1] - ring[1:, 0] * ring[:-1, 1]) > 0


def test_local_tangent_round_trip_to_a_millimetre_at_10_km():
    """10 km out in every direction and 500 m up: ENU -> geodetic -> ENU within 1 mm, and the geodetic
    point's distance from the origin (pyproj's geodesic on WGS84) matches the horizontal offset."""
    import pyproj

    a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    P = np.stack([1e4 * np.cos(a), 1e4 * np.sin(a), np.full(16, 500.0)], axis=1)
    lat, lon, h = ORIGIN.to_geodetic(P)
    back = ORIGIN.from_geodetic(lat, lon, h)
    assert np.max(np.linalg.norm(back - P, axis=1)) < 1e-3
    _, _, dist = pyproj.Geod(ellps="WGS84").inv(np.full(16, 8.5), np.full(16, 47.4), lon, lat)
    assert np.allclose(dist, 1e4, rtol=2e-3)  # the tangent plane's curvature and the height, not the frame
    east = ORIGIN.to_geodetic(np.array([[1e4, 0.0, 0.0]]))
    assert east[1][0] > 8.5 and abs(east[0][0] - 47.4) < 1e-3  # x is east


def test_projected_crs_round_trip():
    utm = Projected("EPSG:32632")  # UTM 32N, Zurich
    P = np.array([[465000.0, 5250000.0, 420.0], [475000.0, 5260000.0, 500.0]])
    lat, lon, h = utm.to_geodetic(P)
    assert 47 < lat.min() < lat.max() < 48 and 8 < lon.min() < lon.max() < 9
    assert np.allclose(utm.from_geodetic(lat, lon, h), P, atol=1e-3)
    with pytest.raises(InputError):
        Projected("EPSG:4326").to_geodetic(P)  # geographic, not projected
    with pytest.raises(InputError):
        Projected("EPSG:999999").to_geodetic(P)


def test_headings_and_origins():
    assert compass_heading(np.array([0.0, np.pi / 2, np.pi, -np.pi / 2])).tolist() == [90.0, 0.0, 270.0, 180.0]
    y = np.linspace(-3, 3, 13)
    assert np.allclose(np.cos(enu_yaw(compass_heading(y)) - y), 1.0)
    for bad in ("1,2", "a,b,c", "91,0,0", "0,181,0", "nan,0,0"):
        with pytest.raises(InputError):
            parse_origin(bad)
    assert math.isclose(parse_origin("47.4,8.5,400").alt, 400.0)


def test_a_fleet_exports_one_mission_per_vehicle(tmp_path):
    """A two-agent plan writes OUT.agent0 and OUT.agent1, each holding its own agent's waypoints."""
    from typer.testing import CliRunner

    from emmd_cli.cli.app import app

    spec = tmp_path / "s.yaml"
    spec.write_text("domain: {box: {lo: [0, 0], hi: [50, 50]}}\n")
    plan = tmp_path / "two.npz"
    run = CliRunner().invoke
    assert run(app, ["plan", "--spec", str(spec), "--agents", "2", "-T", "12", "-M", "300", "-q", "-o", str(plan)]).exit_code == 0
    r = run(app, ["export", str(plan), "-o", str(tmp_path / "two.waypoints"), "--origin", "47.4,8.5,400"])
    assert r.exit_code == 0, r.output
    from emmd_cli.io import read_trajectory

    traj, _ = read_trajectory(str(plan))
    for a in (0, 1):
        back = read_mission(str(tmp_path / f"two.agent{a}.waypoints"), ORIGIN)
        assert np.allclose(back.positions[0], traj.positions[a], atol=1e-6)
