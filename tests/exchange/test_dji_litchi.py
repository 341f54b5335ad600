"""DJI WPML (KMZ), Google Earth KML and Litchi CSV exports: structure, and values read back through the
georeference to the mission's positions, headings and gimbal pitches."""

import csv
import io
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from emmd_cli.errors import InputError
from emmd_cli.exchange import dji, litchi
from emmd_cli.exchange.georef import LocalTangent, compass_heading
from emmd_cli.exchange.mission import Mission

NS = {"kml": dji.KML_NS, "wpml": dji.WPML_NS}
GEOREF = LocalTangent(47.4, 8.5, 400.0)


def helix(T=20, speed=None) -> Mission:
    """A camera circling (20 m radius, climbing 5 to 25 m) and looking at a point 30 m east, 40 m north."""
    centre = np.array([30.0, 40.0, 0.0])
    a = np.linspace(0.0, 2 * np.pi, T, endpoint=False)
    P = centre + np.column_stack([20 * np.cos(a), 20 * np.sin(a), np.linspace(5.0, 25.0, T)])
    view = centre - P
    yaw = np.arctan2(view[:, 1], view[:, 0])
    pitch = np.arctan2(view[:, 2], np.hypot(view[:, 0], view[:, 1]))
    speeds = np.linspace(2.0, 12.0, T) if speed is None else np.asarray(speed, float)
    return Mission(kind="drone", t=np.arange(T) * 2.0, positions=P, speeds=speeds,
                   quaternions=np.tile([1.0, 0.0, 0.0, 0.0], (T, 1)), yaw=yaw, pitch=pitch, home=np.zeros(3))


def point_mission(T=12) -> Mission:
    """A point robot zig-zagging at 10 m, no camera (yaw the direction of travel)."""
    P = np.column_stack([np.arange(T) * 5.0, (np.arange(T) % 2) * 8.0, np.full(T, 10.0)])
    D = np.diff(P[:, :2], axis=0)
    yaw = np.arctan2(D[:, 1], D[:, 0])
    return Mission(kind="point", t=np.arange(T) * 1.0, positions=P, speeds=np.full(T, 3.0),
                   yaw=np.concatenate([yaw, yaw[-1:]]), home=np.array([0.0, 0.0, 0.0]))


def signed(yaw):
    return (compass_heading(yaw) + 180.0) % 360.0 - 180.0


def kmz_files(data: bytes) -> dict:
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        return {name: z.read(name) for name in z.namelist()}


def waylines(data: bytes) -> ET.Element:
    return ET.fromstring(kmz_files(data)["wpmz/waylines.wpml"])


def text(el, path):
    return el.find(path, NS).text


# ----------------------------------------------------------------------------------------------- DJI KMZ


@pytest.mark.parametrize("mission", [helix(), point_mission()], ids=["helix", "point"])
def test_kmz_holds_template_and_waylines_that_parse(mission):
    files = kmz_files(dji.kmz_bytes(mission, GEOREF))
    assert sorted(files) == ["wpmz/template.kml", "wpmz/waylines.wpml"]
    for data in files.values():
        root = ET.fromstring(data)
        assert root.tag == f"{{{dji.KML_NS}}}kml"
        assert root.find("kml:Document/wpml:missionConfig", NS) is not None
    etree = pytest.importorskip("lxml.etree")
    for data in files.values():
        etree.fromstring(data)


@pytest.mark.parametrize("mode", ["relative", "amsl"])
def test_waylines_round_trip_positions_headings_and_pitches(mode):
    m = helix()
    root = waylines(dji.kmz_bytes(m, GEOREF, altitude_mode=mode))
    folder = root.find("kml:Document/kml:Folder", NS)
    expected_mode = "relativeToStartPoint" if mode == "relative" else "WGS84"
    assert text(folder, "wpml:executeHeightMode") == expected_mode
    marks = folder.findall("kml:Placemark", NS)
    assert len(marks) == len(m.positions)
    assert [int(text(p, "wpml:index")) for p in marks] == list(range(len(marks)))

    lon, lat = np.array([[float(v) for v in text(p, "kml:Point/kml:coordinates").split(",")] for p in marks]).T
    heights = np.array([float(text(p, "wpml:executeHeight")) for p in marks])
    h_home = GEOREF.to_geodetic(m.home[None])[2][0]
    h = heights + h_home if mode == "relative" else heights
    back = GEOREF.from_geodetic(lat, lon, h)
    assert np.abs(back - m.positions).max() < 1e-3

    headings = np.array([float(text(p, "wpml:waypointHeadingParam/wpml:waypointHeadingAngle")) for p in marks])
    assert np.all((headings >= -180) & (headings <= 180))
    assert np.abs(headings - signed(m.yaw)).max() < 1e-6
    assert {text(p, "wpml:waypointHeadingParam/wpml:waypointHeadingMode") for p in marks} == {"smoothTransition"}
    assert {text(p, "wpml:waypointTurnParam/wpml:waypointTurnMode") for p in marks} == {
        "toPointAndStopWithDiscontinuityCurvature"}

    pitches = [float(text(p, ".//wpml:action[wpml:actionActuatorFunc='gimbalRotate']//wpml:gimbalPitchRotateAngle"))
               for p in marks]
    np.testing.assert_allclose(pitches, np.degrees(m.pitch), rtol=0, atol=1e-8)
    for p in marks:  # the gimbal turns, then the photo
        funcs = [a.text for a in p.findall("wpml:actionGroup/wpml:action/wpml:actionActuatorFunc", NS)]
        assert funcs == ["gimbalRotate", "takePhoto"]
        assert text(p, "wpml:actionGroup/wpml:actionTrigger/wpml:actionTriggerType") == "reachPoint"
        assert text(p, ".//wpml:gimbalRotateMode") == "absoluteAngle"


def test_template_holds_the_same_waypoints():
    m = helix()
    root = ET.fromstring(kmz_files(dji.kmz_bytes(m, GEOREF))["wpmz/template.kml"])
    folder = root.find("kml:Document/kml:Folder", NS)
    assert text(folder, "wpml:templateType") == "waypoint"
    marks = folder.findall("kml:Placemark", NS)
    assert [int(text(p, "wpml:index")) for p in marks] == list(range(len(m.positions)))
    wl = waylines(dji.kmz_bytes(m, GEOREF)).findall("kml:Document/kml:Folder/kml:Placemark", NS)
    assert [text(p, "kml:Point/kml:coordinates") for p in marks] == [text(p, "kml:Point/kml:coordinates") for p in wl]


def test_point_mission_has_no_camera_actions():
    m = point_mission()
    data = dji.kmz_bytes(m, GEOREF)
    root = waylines(data)
    assert len(root.findall(".//kml:Placemark", NS)) == len(m.positions)
    assert root.findall(".//wpml:actionGroup", NS) == []
    assert b"takePhoto" not in kmz_files(data)["wpmz/template.kml"]
    headings = [float(a.text) for a in root.findall(".//wpml:waypointHeadingAngle", NS)]
    assert np.abs(np.array(headings) - signed(m.yaw)).max() < 1e-6


def test_camera_mission_takes_a_photo_at_every_waypoint():
    m = helix()
    root = waylines(dji.kmz_bytes(m, GEOREF))
    funcs = [a.text for a in root.findall(".//wpml:actionActuatorFunc", NS)]
    assert funcs.count("takePhoto") == len(m.positions)
    assert funcs.count("gimbalRotate") == len(m.positions)


def test_kmz_is_deterministic():
    assert dji.kmz_bytes(helix(), GEOREF) == dji.kmz_bytes(helix(), GEOREF)
    assert dji.kmz_bytes(point_mission(), GEOREF) == dji.kmz_bytes(point_mission(), GEOREF)
    with zipfile.ZipFile(io.BytesIO(dji.kmz_bytes(helix(), GEOREF))) as z:
        assert {i.date_time for i in z.infolist()} == {dji.ZIP_TIME}


def test_mission_config_speeds_and_takeoff_height():
    m = helix(speed=np.linspace(0.2, 30.0, 20))  # below and above DJI's 1..15 m/s
    root = waylines(dji.kmz_bytes(m, GEOREF))
    config = root.find("kml:Document/wpml:missionConfig", NS)
    assert text(config, "wpml:flyToWaylineMode") == "safely"
    assert text(config, "wpml:finishAction") == "goHome"
    assert text(config, "wpml:exitOnRCLost") == "executeLostAction"
    assert text(config, "wpml:executeRCLostAction") == "goBack"
    assert (text(config, "wpml:droneInfo/wpml:droneEnumValue"), text(config, "wpml:droneInfo/wpml:droneSubEnumValue")) == ("67", "0")
    assert float(text(config, "wpml:globalTransitionalSpeed")) == 15.0
    speeds = np.array([float(s.text) for s in root.findall(".//wpml:waypointSpeed", NS)])
    out_of = np.append(m.speeds[1:], m.speeds[-1])  # each waypoint's speed is the leg out of it (m.speeds: into)
    np.testing.assert_allclose(speeds, np.clip(out_of, 1, 15), atol=1e-3)
    # the default take-off height: the first waypoint's height above the start (5 m here)
    assert float(text(config, "wpml:takeOffSecurityHeight")) == pytest.approx(5.0, abs=1e-3)
    low = point_mission()
    low = Mission(kind="point", t=low.t, positions=low.positions * [1, 1, 0.01], speeds=low.speeds, yaw=low.yaw,
                  home=low.home)
    for mission, given, expected in ((low, None, 1.5), (m, 0.5, 1.2), (m, 2000.0, 1500.0), (m, 30.0, 30.0)):
        config = waylines(dji.kmz_bytes(mission, GEOREF, takeoff_height=given)).find(
            "kml:Document/wpml:missionConfig", NS)
        assert float(text(config, "wpml:takeOffSecurityHeight")) == pytest.approx(expected)


def one_waypoint(m):
    return replace(m, t=m.t[:1], positions=m.positions[:1], speeds=m.speeds[:1], yaw=m.yaw[:1], pitch=m.pitch[:1],
                   quaternions=None if m.quaternions is None else m.quaternions[:1])


def test_kmz_refuses_bad_input():
    with pytest.raises(InputError, match="altitude-mode"):
        dji.kmz_bytes(helix(), GEOREF, altitude_mode="agl")
    with pytest.raises(InputError, match="two waypoints"):
        dji.kmz_bytes(one_waypoint(helix()), GEOREF)


# ------------------------------------------------------------------------------------------ Google Earth KML


@pytest.mark.parametrize("mode, kml_mode", [("relative", "relativeToGround"), ("amsl", "absolute")])
def test_kml_path_and_waypoints(mode, kml_mode):
    m = helix()
    T = len(m.positions)
    root = ET.fromstring(dji.kml_text(m, GEOREF, altitude_mode=mode))
    lines = root.findall(".//kml:LineString", NS)
    assert len(lines) == 1
    assert text(lines[0], "kml:altitudeMode") == kml_mode
    coords = np.array([[float(v) for v in c.split(",")] for c in text(lines[0], "kml:coordinates").split()])
    assert coords.shape == (T, 3)
    h_home = GEOREF.to_geodetic(m.home[None])[2][0]
    h = coords[:, 2] + (h_home if mode == "relative" else 0.0)
    assert np.abs(GEOREF.from_geodetic(coords[:, 1], coords[:, 0], h) - m.positions).max() < 1e-3

    points = [p for p in root.findall(".//kml:Placemark", NS) if p.find("kml:Point", NS) is not None]
    assert [p.find("kml:name", NS).text for p in points] == [str(i) for i in range(T)]
    data = [{d.get("name"): float(d.find("kml:value", NS).text) for d in p.findall(".//kml:Data", NS)} for p in points]
    np.testing.assert_allclose([d["t"] for d in data], m.t, atol=1e-6)
    np.testing.assert_allclose([d["speed"] for d in data], m.speeds, atol=1e-6)
    np.testing.assert_allclose([d["heading"] for d in data], compass_heading(m.yaw), atol=1e-6)
    np.testing.assert_allclose([d["gimbal_pitch"] for d in data], np.degrees(m.pitch), atol=1e-6)


def test_kml_of_a_point_mission_has_no_gimbal():
    m = point_mission()
    root = ET.fromstring(dji.kml_text(m, GEOREF))
    names = {d.get("name") for d in root.findall(".//kml:Data", NS)}
    assert names == {"t", "speed", "heading"}
    assert len([p for p in root.findall(".//kml:Placemark", NS) if p.find("kml:Point", NS) is not None]) == len(m.t)


# ------------------------------------------------------------------------------------------------ Litchi CSV

LITCHI_HEADER = ("latitude,longitude,altitude(m),heading(deg),curvesize(m),rotationdir,gimbalmode,gimbalpitchangle,"
                 "actiontype1,actionparam1,actiontype2,actionparam2,actiontype3,actionparam3,actiontype4,actionparam4,"
                 "actiontype5,actionparam5,actiontype6,actionparam6,actiontype7,actionparam7,actiontype8,actionparam8,"
                 "actiontype9,actionparam9,actiontype10,actionparam10,actiontype11,actionparam11,actiontype12,"
                 "actionparam12,actiontype13,actionparam13,actiontype14,actionparam14,actiontype15,actionparam15,"
                 "altitudemode,speed(m/s),poi_latitude,poi_longitude,poi_altitude(m),poi_altitudemode,"
                 "photo_timeinterval,photo_distinterval")


def litchi_rows(text_):
    rows = list(csv.DictReader(io.StringIO(text_)))
    return rows, text_.splitlines()[0]


def test_litchi_camera_mission_round_trips():
    m = helix()
    rows, header = litchi_rows(litchi.litchi_csv(m, GEOREF))
    assert header == LITCHI_HEADER
    assert len(rows) == len(m.positions)
    assert all(len(r) == 46 and None not in r for r in rows)
    col = lambda name: np.array([float(r[name]) for r in rows])  # noqa: E731
    h_home = GEOREF.to_geodetic(m.home[None])[2][0]
    back = GEOREF.from_geodetic(col("latitude"), col("longitude"), col("altitude(m)") + h_home)
    assert np.abs(back - m.positions).max() < 1e-3
    np.testing.assert_allclose(col("heading(deg)"), compass_heading(m.yaw), atol=1e-5)
    np.testing.assert_allclose(col("gimbalpitchangle"), np.degrees(m.pitch), atol=1e-5)
    np.testing.assert_allclose(col("speed(m/s)"), m.speeds, atol=1e-3)
    for r in rows:
        assert (r["curvesize(m)"], r["rotationdir"], r["gimbalmode"], r["altitudemode"]) == ("0", "0", "2", "0")
        assert (r["actiontype1"], r["actionparam1"]) == ("1", "0")
        assert all(r[f"actiontype{k}"] == "-1" for k in range(2, 16))
        assert [r[k] for k in ("poi_latitude", "poi_longitude", "poi_altitude(m)", "poi_altitudemode")] == ["0"] * 4
        assert (r["photo_timeinterval"], r["photo_distinterval"]) == ("-1", "-1")


def test_litchi_point_mission_and_speed_clamp():
    m = point_mission()
    m = Mission(kind="point", t=m.t, positions=m.positions, speeds=np.linspace(0.0, 20.0, len(m.t)), yaw=m.yaw,
                home=m.home)
    rows, header = litchi_rows(litchi.litchi_csv(m, GEOREF))
    assert header == LITCHI_HEADER and len(rows) == len(m.t)
    assert {r["gimbalmode"] for r in rows} == {"0"}
    assert all(r[f"actiontype{k}"] == "-1" for r in rows for k in range(1, 16))
    np.testing.assert_allclose([float(r["speed(m/s)"]) for r in rows], np.clip(m.speeds, 0, 15), atol=1e-3)
    np.testing.assert_allclose([float(r["heading(deg)"]) for r in rows], compass_heading(m.yaw), atol=1e-5)


def test_litchi_refuses_more_than_99_waypoints_and_amsl():
    assert len(list(csv.reader(io.StringIO(litchi.litchi_csv(helix(99), GEOREF))))) == 100
    with pytest.raises(InputError, match=r"100 waypoints.*--split"):
        litchi.litchi_csv(helix(100), GEOREF)
    with pytest.raises(InputError, match="AMSL"):
        litchi.litchi_csv(helix(), GEOREF, altitude_mode="amsl")
