"""The double integrator end to end: speed and acceleration bounds hold from the written CSV alone (first
and second differences of the positions, and the velocity columns), rests hold, time is in seconds, and
bad dynamics options exit 2."""

import io

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.io import read_trajectory, trajectory_csv
from emmd_cli.planner import PlanRequest, plan
from emmd_cli.robots.double_integrator import control_points, knots

DT, SPEED, ACCEL = 0.1, 0.5, 3.0


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    p = tmp_path_factory.mktemp("di") / "spec.yaml"
    p.write_text(yaml.safe_dump({"domain": {"box": {"lo": [0, 0], "hi": [1, 1]}},
                                 "utility": [{"type": "gaussian", "center": [0.3, 0.3], "sigma": 0.1},
                                             {"type": "gaussian", "center": [0.75, 0.7], "sigma": 0.08}],
                                 "robot": {"start": [0.1, 0.1]}}))
    return str(p)


@pytest.fixture(scope="module")
def di_plan(spec):
    return plan(PlanRequest(spec=spec, horizon=60, samples=800, max_iter=200, dt=DT, dynamics="double-integrator",
                            max_speed=SPEED, max_accel=ACCEL))


def test_bounds_hold_from_the_csv(di_plan):
    assert di_plan.feasible, di_plan.metrics["verdict"]
    data = np.loadtxt(io.StringIO(trajectory_csv(di_plan.trajectory)), delimiter=",", skiprows=1)
    t, P, V = data[:, 0], data[:, 1:3], data[:, 3:5]
    np.testing.assert_allclose(t, np.arange(60) * DT, rtol=0, atol=1e-9)
    assert np.linalg.norm(np.diff(P, axis=0), axis=1).max() / DT <= SPEED * (1 + 1e-6)
    assert np.linalg.norm(np.diff(P, n=2, axis=0), axis=1).max() / DT**2 <= ACCEL * (1 + 1e-6)
    assert np.linalg.norm(V, axis=1).max() <= SPEED * (1 + 1e-6)
    assert np.linalg.norm(np.diff(V, axis=0), axis=1).max() / DT <= ACCEL * (1 + 1e-6)
    # positions and velocities are one zero-order-hold trajectory: p[k+1] = p[k] + dt (v[k] + v[k+1]) / 2
    np.testing.assert_allclose(np.diff(P, axis=0), DT * 0.5 * (V[:-1] + V[1:]), atol=1e-8)


def test_rest_at_start_and_end(di_plan):
    P, V = di_plan.trajectory.states[0], di_plan.trajectory.velocities[0]
    np.testing.assert_allclose(P[0], [0.1, 0.1], atol=1e-12)
    assert np.abs(V[0]).max() <= 1e-12 and np.abs(V[-1]).max() <= 1e-12
    assert di_plan.metrics["dt"] == DT and di_plan.metrics["duration_s"] == pytest.approx(59 * DT)


def test_the_plan_moves_and_covers(di_plan):
    assert di_plan.metrics["coverage"] > 0.3
    assert di_plan.metrics["max_speed"] > 0.5 * SPEED


def test_knots_are_the_zero_order_hold_discretization(rng):
    C = rng.normal(size=(2, 8, 3))
    dt = 0.3
    P, V = knots(C, dt)
    A = np.diff(C, n=2, axis=1) / dt**2
    np.testing.assert_allclose(P[:, 1:], P[:, :-1] + V[:, :-1] * dt + 0.5 * A * dt**2, atol=1e-12)
    np.testing.assert_allclose(V[:, 1:], V[:, :-1] + A * dt, atol=1e-12)


def test_control_points_fit_positions_at_rest(rng):
    P = np.cumsum(rng.normal(size=(1, 10, 2)), axis=1)
    C = control_points(P)
    Pk, Vk = knots(C, 1.0)
    assert np.abs(Vk[:, 0]).max() < 1e-9 and C.shape == (1, 11, 2)


def test_csv_round_trip_keeps_dt(di_plan, tmp_path):
    out = tmp_path / "p.csv"
    out.write_text(trajectory_csv(di_plan.trajectory))
    traj, _ = read_trajectory(str(out))
    assert traj.dt == pytest.approx(DT)
    np.testing.assert_allclose(traj.states, di_plan.trajectory.states, rtol=1e-9)


@pytest.mark.parametrize("args,needle", [
    (["--max-speed", "1"], "double-integrator"),
    (["--max-accel", "1"], "double-integrator"),
    (["--dynamics", "double-integrator", "--dt", "0"], "dt"),
    (["--dynamics", "double-integrator", "--max-speed", "-1"], "max-speed"),
    (["--dynamics", "double-integrator", "--max-accel", "1e-300"], "cannot move"),
    (["--dynamics", "bogus"], "dynamics"),
    (["--dynamics", "double-integrator", "--robot", "drone", "bunny"], "point robot"),
])
def test_bad_dynamics_options_exit_2(spec, tmp_path, args, needle):
    out = tmp_path / "out.csv"
    r = CliRunner().invoke(app, ["plan", "--spec", spec, "-T", "10", "-q", "-o", str(out), *args])
    assert r.exit_code == 2, r.output
    assert needle in r.output and "Traceback" not in r.output
    assert not out.exists()


@pytest.mark.heavy  # 19 s: make test-heavy
def test_zones_keep_the_whole_curve_clear():
    """The double integrator in the yard: the curve between the knots (rebuilt from the CSV's positions and
    velocities) stays out of every zone and inside the fence by shapely, on 64 points per step."""
    import shapely

    from emmd_cli.spec import load_spec

    p = plan(PlanRequest(spec="obstacles_2d", horizon=150, samples=800, max_iter=400, dynamics="double-integrator",
                         max_speed=1.0, max_accel=0.5))
    assert p.feasible, p.metrics["verdict"]
    data = np.loadtxt(io.StringIO(trajectory_csv(p.trajectory)), delimiter=",", skiprows=1)
    P, V = data[:, 1:3], data[:, 3:5]
    C = np.vstack([P[:1] - 0.5 * V[:1], P + 0.5 * V])  # dt = 1
    u = np.linspace(0, 1, 64)[:, None]
    spec = load_spec("obstacles_2d")
    zones = [shapely.box(*z.box.lo, *z.box.hi) if z.box is not None else shapely.Polygon(z.prism.polygon)
             for z in spec.keep_out]
    fence = shapely.Polygon(spec.geofence.polygon)
    for k in range(len(P) - 1):
        pts = 0.5 * (1 - u) ** 2 * C[k] + 0.5 * (1 + 2 * u - 2 * u * u) * C[k + 1] + 0.5 * u * u * C[k + 2]
        line = shapely.LineString(pts)
        assert all(line.intersection(z).length == 0 for z in zones) and fence.covers(line), k
    assert np.linalg.norm(np.diff(V, axis=0), axis=1).max() <= 0.5 * (1 + 1e-6)
