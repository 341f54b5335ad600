"""Keep-out zones and a geofence for the point robot: a wall between two hot spots that a plan without it
cuts through; every segment checked by shapely (GEOS), a reader we did not write; bad zones exit 2."""

import numpy as np
import pytest
import shapely
import yaml
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.planner import PlanRequest, plan

WALL = [[0.45, 0.1], [0.55, 0.1], [0.55, 0.9], [0.45, 0.9]]
ROOF = [[0.3, 0.9], [0.7, 0.9], [0.5, 1.0]]
FENCE = [[0.02, 0.02], [0.98, 0.02], [0.98, 0.98], [0.6, 0.98], [0.5, 0.6], [0.4, 0.98], [0.02, 0.98]]  # non-convex
BASE = {"domain": {"box": {"lo": [0, 0], "hi": [1, 1]}},
        "utility": [{"type": "gaussian", "center": [0.2, 0.5], "sigma": 0.08},
                    {"type": "gaussian", "center": [0.8, 0.5], "sigma": 0.08}]}


def _spec(tmp_path, extra, name="spec.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump({**BASE, **extra}))
    return str(p)


def _segments(P):
    return [shapely.LineString([a, b]) for a, b in zip(P[:-1], P[1:])]


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("zones")
    free = plan(PlanRequest(spec=_spec(tmp, {}, "free.yaml"), horizon=80, samples=1000, max_iter=200))
    zoned = plan(PlanRequest(spec=_spec(tmp, {"keep_out": [{"box": {"lo": [0.45, 0.1], "hi": [0.55, 0.9]}},
                                                           {"prism": {"polygon": ROOF}}],
                                              "geofence": {"polygon": FENCE}}, "zoned.yaml"),
                             horizon=80, samples=1000, max_iter=200))
    return free, zoned


def test_without_the_wall_the_plan_cuts_through_it(plans):
    free, _ = plans
    wall = shapely.Polygon(WALL)
    assert any(s.intersection(wall).length > 0 for s in _segments(free.trajectory.states[0]))


def test_with_the_wall_every_segment_keeps_out_by_shapely(plans):
    _, zoned = plans
    assert zoned.feasible, zoned.metrics["verdict"]
    P = zoned.trajectory.states[0]
    for zone in (shapely.Polygon(WALL), shapely.Polygon(ROOF)):
        assert all(s.intersection(zone).length == 0 for s in _segments(P))
    fence = shapely.Polygon(FENCE)
    assert all(fence.covers(s) for s in _segments(P))
    assert zoned.metrics["min_room"] >= 0
    assert zoned.metrics["samples_excluded"] > 0
    inside = np.array([shapely.Polygon(WALL).contains(shapely.Point(x)) for x in zoned.problem.targets])
    assert inside.any() and np.all(zoned.problem.weights[inside] == 0)


def test_the_wall_costs_little_coverage(plans):
    free, zoned = plans
    assert zoned.metrics["coverage"] >= 0.8 * free.metrics["coverage"]


@pytest.mark.parametrize("extra,needle", [
    ({"keep_out": [{"prism": {"polygon": [[0, 0], [1, 1], [1, 0], [0, 1]]}}]}, "crosses itself"),
    ({"keep_out": [{"cylinder": {"center": [0.5, 0.5], "radius": 0.1, "z": [0, 1]}}]}, "3-D"),
    ({"keep_out": [{"prism": {"polygon": ROOF, "z": [0, 1]}}]}, "no z"),
    ({"keep_out": [{"box": {"lo": [0, 0, 0], "hi": [1, 1, 1]}}]}, "coordinates"),
    ({"keep_out": [{"box": {"lo": [0.4, 0.4], "hi": [0.6, 0.6]}, "prism": {"polygon": ROOF}}]}, "exactly one"),
    ({"keep_out": [{"sphere": {"r": 1}}]}, "unknown key"),
    ({"geofence": {"polygon": [[2, 2], [3, 2], [3, 3]]}}, "exclude every sample"),
    ({"keep_out": [{"box": {"lo": [0.0, 0.0], "hi": [0.3, 0.3]}}], "robot": {"start": [0.1, 0.1]}}, "robot.start"),
])
def test_bad_zones_exit_2(tmp_path, extra, needle):
    out = tmp_path / "out.csv"
    r = CliRunner().invoke(app, ["plan", "--spec", _spec(tmp_path, extra), "-T", "10", "-q", "-o", str(out)])
    assert r.exit_code == 2, r.output
    assert needle in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_evaluate_reports_breaches_and_motion(plans, tmp_path):
    from emmd_cli.cli.evaluate import evaluate_trajectory
    from emmd_cli.io import trajectory_csv

    free, zoned = plans
    spec = _spec(tmp_path, {"keep_out": [{"box": {"lo": [0.45, 0.1], "hi": [0.55, 0.9]}}],
                            "robot": {"max_speed": 1.0}})
    for p, crosses in ((free, True), (zoned, False)):
        f = tmp_path / "p.csv"
        f.write_text(trajectory_csv(p.trajectory))
        m = evaluate_trajectory(str(f), spec=spec)
        assert (m["breaches"]["keep_out[0]"] > 0) == crosses
        assert (m["min_room"] < 0) == crosses
        steps = np.linalg.norm(np.diff(p.trajectory.states[0], axis=0), axis=1)
        assert m["max_speed"] == pytest.approx(steps.max()) and m["max_speed_bound"] == 1.0
        assert m["dt"] == 1.0 and m["duration_s"] == 79


def test_a_mesh_zone_in_3d_is_kept_by_exact_triangle_distances(tmp_path):
    """A cube mesh grown by a clearance between two hot spots in a 3-D box: every segment stays at least the
    clearance from the cube's triangles by benchmarks/independent_check.py (brute force, no planner code)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "independent_check.py"
    spec_ = importlib.util.spec_from_file_location("independent_check", path)
    ic = importlib.util.module_from_spec(spec_)
    spec_.loader.exec_module(ic)
    V = np.array([[x, y, z] for x in (0.4, 0.6) for y in (0.0, 1.0) for z in (0.0, 1.0)], float)
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],
                  [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    obj = tmp_path / "slab.obj"
    obj.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in V) + "".join(f"f {a+1} {b+1} {c+1}\n" for a, b, c in F))
    spec = _spec(tmp_path, {"domain": {"box": {"lo": [0, 0, 0], "hi": [1, 1, 1.5]}},
                            "utility": [{"type": "gaussian", "center": [0.2, 0.5, 0.5], "sigma": 0.08},
                                        {"type": "gaussian", "center": [0.8, 0.5, 0.5], "sigma": 0.08}],
                            "keep_out": [{"mesh": {"file": "slab.obj", "clearance": 0.03}}]})
    p = plan(PlanRequest(spec=spec, horizon=80, samples=1000, max_iter=300))
    assert p.feasible, p.metrics["verdict"]
    P = p.trajectory.states[0]
    d = ic.segments_mesh_distance(P[:-1], P[1:], V, F)
    assert d.min() >= 0.03 * (1 - 1e-9)
    assert not np.any(ic.winding_number(P, V, F) > 0.5)
    crosses = P[:, 0] > 0.6
    assert crosses.any() and (~crosses).any()  # it visits both hot spots: over or around the slab


@pytest.mark.parametrize("extra,needle", [
    ({"keep_out": [{"mesh": {"file": "missing.stl"}}]}, "missing.stl"),
    ({"keep_out": [{"mesh": {"file": "cloud.csv"}}]}, "surface mesh"),
])
def test_bad_mesh_zones_exit_2(tmp_path, extra, needle):
    (tmp_path / "cloud.csv").write_text("x,y,z\n0,0,0\n1,0,0\n0,1,0\n0,0,1\n")
    spec = _spec(tmp_path, {"domain": {"box": {"lo": [0, 0, 0], "hi": [1, 1, 1]}}, "utility": [], **extra})
    out = tmp_path / "out.csv"
    r = CliRunner().invoke(app, ["plan", "--spec", spec, "-T", "10", "-q", "-o", str(out)])
    assert r.exit_code == 2, r.output
    assert needle in r.output and "Traceback" not in r.output and not out.exists()


def test_the_drone_keeps_out_of_a_cylinder_and_above_an_altitude_floor(tmp_path):
    """The drone around the bundled wind turbine with a keep-out cylinder round the tower base and a
    geofence with an altitude floor: feasible, and every segment clear by dense sampling (the plan keeps a
    sixteenth of a step of room, so 400 points per segment see any breach)."""
    spec = _spec(tmp_path, {"keep_out": [{"cylinder": {"center": [3.75, 0], "radius": 10, "z": [-10, 30]}}],
                            "geofence": {"polygon": [[-60, -80], [80, -80], [80, 80], [-60, 80]], "z": [8, 190]}},
                 "turbine.yaml")
    spec_data = yaml.safe_load(open(spec))
    spec_data.pop("domain"), spec_data.pop("utility")
    open(spec, "w").write(yaml.safe_dump(spec_data))
    p = plan(PlanRequest(input="wind_turbine", spec=spec, robot="drone", horizon=40, samples=2000, max_iter=200))
    assert p.feasible, p.metrics["verdict"]
    P = p.trajectory.positions[0]
    u = np.linspace(0, 1, 400)[:, None]
    for a, b in zip(P[:-1], P[1:]):
        X = a + u * (b - a)
        in_cylinder = (np.linalg.norm(X[:, :2] - [3.75, 0], axis=1) < 10) & (X[:, 2] < 30)
        assert not in_cylinder.any()
        assert X[:, 2].min() >= 8 and X[:, 2].max() <= 190
        assert shapely.Polygon([[-60, -80], [80, -80], [80, 80], [-60, 80]]).covers(shapely.LineString(X[:, :2]))
    assert p.metrics["min_room"] >= 0 and p.metrics["samples_excluded"] > 0
