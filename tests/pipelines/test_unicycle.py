"""The unicycle end to end on the yard example: every step an arc within the speed, turn-rate and radius
bounds, recomputed from the CSV's positions and headings alone, and every arc clear of the zones and
inside the fence by shapely (GEOS) on a dense polyline of the arc; bad options exit 2."""

import io

import numpy as np
import pytest
import shapely
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.io import trajectory_csv
from emmd_cli.planner import PlanRequest, plan
from emmd_cli.spec import load_spec

SPEC = "obstacles_2d"
SPEED, RADIUS, RATE = 1.0, 1.5, 0.8


def arc_points(p, th0, th1, n=64):
    """Points of the circular arc that leaves p at heading th0 and turns to th1 over the step, with the
    chord length of the step: built from the circle, not from the planner's code."""
    return lambda chord: _arc(p, th0, th1, chord, n)


def _arc(p, th0, th1, chord, n):
    D = th1 - th0
    u = np.linspace(0, 1, n)[:, None]
    if abs(D) < 1e-9:
        return p + u * chord * np.array([np.cos(th0), np.sin(th0)])
    R = chord / (2 * np.sin(abs(D) / 2))
    centre = p + R * np.sign(D) * np.array([-np.sin(th0), np.cos(th0)])
    ang = th0 - np.sign(D) * np.pi / 2 + u[:, 0] * D
    return centre + R * np.stack([np.cos(ang), np.sin(ang)], axis=1)


@pytest.fixture(scope="module")
def uni():
    return plan(PlanRequest(spec=SPEC, horizon=150, samples=800, max_iter=600, dynamics="unicycle", max_speed=SPEED,
                            min_turn_radius=RADIUS, max_turn_rate=RATE))


def test_every_step_is_an_arc_within_its_bounds(uni):
    assert uni.feasible, uni.metrics["verdict"]
    data = np.loadtxt(io.StringIO(trajectory_csv(uni.trajectory)), delimiter=",", skiprows=1)
    P, th = data[:, 1:3], data[:, 3]
    C, D = np.diff(P, axis=0), np.diff(th)
    phi = 0.5 * (th[:-1] + th[1:])
    assert np.abs(C[:, 0] * np.sin(phi) - C[:, 1] * np.cos(phi)).max() <= 1e-3 * SPEED  # chords along the mean
    assert np.min(C[:, 0] * np.cos(phi) + C[:, 1] * np.sin(phi)) >= -1e-9                # forward only
    chord = np.linalg.norm(C, axis=1)
    s = np.where(np.abs(D) > 1e-9, chord * (np.abs(D) / 2) / np.sin(np.maximum(np.abs(D), 1e-12) / 2), chord)
    assert s.max() <= SPEED * (1 + 1e-3)
    assert np.abs(D).max() <= RATE * (1 + 1e-3)
    turning = np.abs(D) > 1e-6
    assert np.min(s[turning] / np.abs(D[turning])) >= RADIUS * (1 - 1e-3)
    np.testing.assert_allclose(P[0], load_spec(SPEC).robot.start, atol=1e-5)


def test_every_arc_keeps_out_by_shapely(uni):
    spec = load_spec(SPEC)
    P, th = uni.trajectory.states[0], uni.trajectory.headings[0]
    zones = [shapely.box(z.box.lo[0], z.box.lo[1], z.box.hi[0], z.box.hi[1]) if z.box is not None
             else shapely.Polygon(z.prism.polygon) for z in spec.keep_out]
    fence = shapely.Polygon(spec.geofence.polygon)
    for k in range(len(P) - 1):
        pts = _arc(P[k], th[k], th[k + 1], np.linalg.norm(P[k + 1] - P[k]), 64)
        np.testing.assert_allclose(pts[-1], P[k + 1], atol=1e-3)  # the arc reaches the next waypoint
        line = shapely.LineString(pts)
        assert all(line.intersection(z).length == 0 for z in zones), k
        assert fence.covers(line), k


@pytest.mark.parametrize("args,needle", [
    (["--dynamics", "unicycle", "--min-turn-radius", "-1"], "min-turn-radius"),
    (["--dynamics", "unicycle", "--max-turn-rate", "0"], "max-turn-rate"),
    (["--max-turn-rate", "1"], "dynamics unicycle"),
    (["--dynamics", "double-integrator", "--min-turn-radius", "1", "--spec", "mixture_box"], "dynamics unicycle"),
])
def test_bad_unicycle_options_exit_2(tmp_path, args, needle):
    out = tmp_path / "o.csv"
    r = CliRunner().invoke(app, ["plan", "--spec", SPEC, "-T", "10", "-q", "-o", str(out), *args])
    assert r.exit_code == 2, r.output
    assert needle in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_the_unicycle_drives_in_the_plane(tmp_path):
    r = CliRunner().invoke(app, ["plan", "bunny", "--dynamics", "unicycle", "-T", "10", "-q",
                                 "-o", str(tmp_path / "o.csv")])
    assert r.exit_code == 2 and "plane" in r.output
