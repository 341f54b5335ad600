"""The gimballed multirotor end to end: a plan on the wind turbine with the example's zones, its CSV checked
by readers we did not write (trimesh's exact point-to-mesh distance, shapely for the fence), the camera
with no roll and its pitch in the gimbal's range, the bounds from the CSV's own columns; read back and
evaluated; and the inputs it refuses."""

import csv
import json

import numpy as np
import pytest
import shapely
import trimesh
import yaml

from pathlib import Path

from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.geometry import gimbal
from emmd_cli.io import read_trajectory
from emmd_cli.pipelines.multirotor import initial_angles
from emmd_cli.pipelines.types import GimbalOptions

ROOT = Path(__file__).resolve().parents[2]
TURBINE = ROOT / "sample_meshes" / "wind_turbine.stl"
SPEC = ROOT / "examples" / "turbine_zones.yaml"


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def ok(r):
    assert r.exit_code == 0, r.output
    return r


def bad(r, code, needles):
    assert r.exit_code == code, r.output
    assert "Traceback" not in r.output and any(n in r.output for n in needles), r.output


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    out = tmp_path_factory.mktemp("multirotor") / "m.csv"
    r = ok(run("plan", str(TURBINE), "--robot", "multirotor", "--spec", str(SPEC), "--horizon", "30",
               "--samples", "500", "--dt", "0.5", "--gimbal-pitch", "-80,20", "--json", "-q", "-o", str(out)))
    return json.loads(r.stdout), out


def _table(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def _rotations(q):
    w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], axis=1)


def test_plan_is_feasible_and_its_csv_has_the_documented_columns(plan):
    m, out = plan
    assert m["feasible"] is True and m["robot"] == "multirotor", m["violations"]
    header, data = _table(out)
    assert header == ["t", "x", "y", "z", "qw", "qx", "qy", "qz", "yaw", "gimbal_pitch", "vx", "vy", "vz"]
    assert np.allclose(data[:, 0], 0.5 * np.arange(30))
    assert m["dt"] == 0.5 and m["duration_s"] == pytest.approx(14.5)


def test_camera_has_no_roll_and_points_where_the_gimbal_can(plan):
    m, out = plan
    header, data = _table(out)
    col = {k: data[:, i] for i, k in enumerate(header)}
    R = _rotations(np.stack([col[k] for k in ("qw", "qx", "qy", "qz")], axis=1))
    assert np.max(np.abs(R[:, 2, 0])) < 1e-9                     # the image x axis is level
    pitch = np.arcsin(np.clip(R[:, 2, 2], -1, 1))
    assert np.all(pitch >= np.radians(-80) - 1e-9) and np.all(pitch <= np.radians(20) + 1e-9)
    assert np.allclose(pitch, col["gimbal_pitch"], atol=1e-7)
    heading = np.arctan2(R[:, 1, 2], R[:, 0, 2])
    assert np.allclose(gimbal.wrap(heading - col["yaw"]), 0.0, atol=1e-7)
    assert np.all(np.abs(np.diff(np.unwrap(col["yaw"]))) <= m["max_yaw_rate_bound"] * 0.5 * (1 + 1e-6))


def test_speeds_and_accelerations_from_the_csv_hold_their_bounds(plan):
    m, out = plan
    header, data = _table(out)
    col = {k: data[:, i] for i, k in enumerate(header)}
    V = np.stack([col["vx"], col["vy"], col["vz"]], axis=1)
    P = np.stack([col["x"], col["y"], col["z"]], axis=1)
    tol = 1 + 1e-6
    assert np.max(np.linalg.norm(V[:, :2], axis=1)) <= m["max_speed_bound"] * tol
    assert np.max(np.abs(V[:, 2])) <= m["max_climb_rate_bound"] * tol
    assert np.max(np.linalg.norm(np.diff(V, axis=0), axis=1)) / 0.5 <= m["max_accel_bound"] * tol
    assert np.max(np.linalg.norm(np.diff(P[:, :2], axis=0), axis=1)) / 0.5 <= m["max_speed_bound"] * tol
    assert np.allclose(np.diff(P, axis=0), 0.25 * (V[:-1] + V[1:]), atol=1e-6)  # the double integrator's knots
    assert np.allclose(V[0], 0.0) and np.allclose(V[-1], 0.0)                   # hovering at both ends


def test_chords_and_curve_clear_of_the_mesh_and_the_zones(plan):
    """Points every 1/100 of each step on the chords and on the curve p + v s + a s^2 / 2: trimesh's exact
    distance to the turbine at least the clearance, none inside the cylinder or outside the fence."""
    m, out = plan
    header, data = _table(out)
    col = {k: data[:, i] for i, k in enumerate(header)}
    P = np.stack([col["x"], col["y"], col["z"]], axis=1)
    V = np.stack([col["vx"], col["vy"], col["vz"]], axis=1)
    dt = 0.5
    s = np.linspace(0.0, dt, 101)[:, None, None]
    A = np.diff(V, axis=0) / dt
    X = np.concatenate([P[None, :-1] + V[None, :-1] * s + 0.5 * A[None] * s * s,
                        P[None, :-1] + (s / dt) * np.diff(P, axis=0)[None]]).reshape(-1, 3)
    mesh = trimesh.load(TURBINE, force="mesh")
    _, dist, _ = trimesh.proximity.closest_point(mesh, X)
    assert dist.min() >= m["clearance_bound"] * (1 - 1e-9)
    spec = yaml.safe_load(SPEC.read_text())
    cyl = spec["keep_out"][0]["cylinder"]
    inside = (np.linalg.norm(X[:, :2] - cyl["center"], axis=1) < cyl["radius"]) & (X[:, 2] > cyl["z"][0]) & \
             (X[:, 2] < cyl["z"][1])
    assert not inside.any()
    z0, z1 = spec["geofence"]["z"]
    assert shapely.contains_xy(shapely.Polygon(spec["geofence"]["polygon"]), X[:, 0], X[:, 1]).all()
    assert X[:, 2].min() >= z0 and X[:, 2].max() <= z1


def test_read_back_and_evaluated(plan):
    m, out = plan
    traj, _ = read_trajectory(str(out))
    assert traj.kind == "multirotor" and traj.dt == 0.5
    r = ok(run("evaluate", str(out), str(TURBINE), "--spec", str(SPEC), "--count", "300", "--json"))
    e = json.loads(r.stdout)
    lo, hi = e["gimbal_pitch_range"]
    assert np.radians(-80) - 1e-9 <= lo <= hi <= np.radians(20) + 1e-9
    assert e["max_roll"] < 1e-9 and e["max_yaw_rate"] <= m["max_yaw_rate_bound"] * (1 + 1e-6)
    assert e["breaches"] == {"keep_out[0]": 0, "geofence": 0}
    assert e["nearest_approach"]["keep_out[0]"] > 0 and e["nearest_approach"]["geofence"] > 0


def test_initial_angles_respect_the_range_and_rates():
    g = GimbalOptions(max_speed=1.0, max_climb_rate=1.0, max_accel=1.0, max_yaw_rate=0.2, max_pitch_rate=0.1,
                      pitch_range=(-1.0, 0.3))
    rng = np.random.default_rng(0)
    yaw, pitch = initial_angles(rng.normal(size=(50, 3)), g, 2.0)
    assert np.all(np.abs(np.diff(yaw)) <= 0.9 * 0.4 + 1e-12) and np.all(np.abs(np.diff(pitch)) <= 0.9 * 0.2 + 1e-12)
    assert pitch.min() >= -1.0 and pitch.max() <= 0.3


@pytest.mark.parametrize("args,needle", [
    (["--max-turn", "0.3"], "max-yaw-rate"),
    (["--dynamics", "unicycle"], "dynamics"),
    (["--gimbal-pitch", "30,-30"], "gimbal-pitch"),
])
def test_refused_options(tmp_path, args, needle):
    out = tmp_path / "o.csv"
    bad(run("plan", str(TURBINE), "--robot", "multirotor", "--horizon", "10", "--samples", "200", *args,
            "-o", str(out)), 2, [needle])
    assert not out.exists()


@pytest.mark.parametrize("robot_yaml,needle", [
    ("start: [0, -70, 5]", "geofence"),                    # below the altitude floor
    ("start: [0, -70, 100, 0, 1.2]", "gimbal"),            # a start pitch above the range
    ("start: [0, -70, 100]\n  end: [0, -70, 90]", "end"),
])
def test_refused_starts(tmp_path, robot_yaml, needle):
    spec = yaml.safe_load(SPEC.read_text())
    text = yaml.safe_dump({k: v for k, v in spec.items()}) + f"robot:\n  {robot_yaml}\n"
    f = tmp_path / "s.yaml"
    f.write_text(text)
    bad(run("plan", "--spec", str(f), "--robot", "multirotor", "--horizon", "10", "--samples", "200",
            "-o", str(tmp_path / "o.csv")), 2, [needle])


@pytest.mark.heavy  # 22 s: make test-heavy
def test_a_fleet_keeps_apart_along_every_step(tmp_path):
    """Two multirotors in one time average: an agent column, each agent's own start, and every pair at least
    --min-separation apart over every step (closest approach of the chords, recomputed here by sampling)."""
    out = tmp_path / "fleet.csv"
    r = ok(run("plan", str(TURBINE), "--robot", "multirotor", "--agents", "2", "--horizon", "15", "--samples", "300",
               "--min-separation", "20", "--json", "-q", "-o", str(out)))
    m = json.loads(r.stdout)
    assert m["feasible"] and m["min_separation"] >= 20 * (1 - 1e-3) and m["min_separation_bound"] == 20
    header, data = _table(out)
    assert header[0] == "agent" and set(data[:, 0]) == {0, 1}
    P = [data[data[:, 0] == a][:, 2:5] for a in (0, 1)]
    u = np.linspace(0, 1, 101)[:, None, None]
    A = P[0][None, :-1] + u * np.diff(P[0], axis=0)[None]
    B = P[1][None, :-1] + u * np.diff(P[1], axis=0)[None]
    assert np.linalg.norm(A - B, axis=2).min() >= 20 * (1 - 1e-3)


def test_closest_approach_is_exact():
    from emmd_cli.robots.fleet import closest_approach

    rng = np.random.default_rng(0)
    A, B = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    dist, D, _ = closest_approach(A, B)
    u = np.linspace(0, 1, 20001)[:, None, None]
    brute = np.linalg.norm((A[:-1] - B[:-1])[None] + u * (np.diff(A, axis=0) - np.diff(B, axis=0))[None], axis=2)
    assert np.allclose(dist, brute.min(axis=0), atol=1e-6) and np.all(dist <= brute.min(axis=0) + 1e-12)
