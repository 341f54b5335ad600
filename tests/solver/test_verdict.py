"""The exact verdict names every kind of violation; the restoration repairs what the solver left;
impossible set-ups are refused before solving."""

import numpy as np
import pytest
import trimesh
import yaml

from emmd_cli.geometry import lie
from emmd_cli.geometry.clearance import ExactSurface
from emmd_cli.errors import InputError
from emmd_cli.planner import PlanRequest, build_problem
from emmd_cli.geometry.proximity import MeshQuery
from emmd_cli.solver.restoration import restore
from emmd_cli.robots.drone import DroneRobot
from emmd_cli.robots.point import PointRobot
from emmd_cli.solver.verdict import (check_box, check_clearance, check_finite, check_fixed, check_joints, check_steps,
                              check_turns, judge)

TOL = 1e-3
BOX = trimesh.creation.box(extents=(2, 2, 2))  # the cube [-1, 1]^3


def kinds(verdict):
    return {(v.constraint, v.step, v.where) for v in verdict.violations}


def test_a_clean_path_is_feasible_and_reports_its_margins():
    P = np.array([[3.0, -3, 0], [3, -2, 0], [3, -1, 0], [3, 0, 0]])
    recs, low = check_clearance(P, MeshQuery(BOX.vertices, BOX.faces), 1.5)
    v = judge([check_steps(P, 1.0), recs], TOL, low)
    assert v.feasible and v.violations == () and low == pytest.approx(2.0)
    assert v.worst == pytest.approx(0.0, abs=1e-12)  # the steps sit exactly at their bound


def test_each_kind_of_violation_is_named_with_its_step_and_amount():
    q = MeshQuery(BOX.vertices, BOX.faces)
    # both waypoints 1.3 from the cube, but the straight flight between them passes 0.3 / sqrt(2) from an edge
    P = np.array([[2.3, 0, 0], [0, 2.3, 0]])
    recs, low = check_clearance(P, q, 0.5)
    v = judge([recs], TOL, low)
    assert ("clearance", 0, "segment") in kinds(v) and not any(x.where == "waypoint" for x in v.violations)
    assert low == pytest.approx(0.3 / np.sqrt(2), rel=1e-9)
    seg = next(x for x in v.violations if x.where == "segment")
    assert seg.amount == pytest.approx(1 - low / 0.5) and "segment 0-1" in seg.describe()

    inside = np.array([[3.0, 0, 0], [0.5, 0, 0]])
    recs, low = check_clearance(inside, q, 0.5)
    v = judge([recs], TOL, low)
    assert ("inside", 1, "waypoint") in kinds(v) and low == pytest.approx(-0.5)

    P = np.array([[0.0, 0], [1, 0], [3.5, 0]])
    assert {(x.constraint, x.step) for x in judge([check_steps(P, 2.0)], TOL).violations} == {("step", 1)}
    assert judge([check_steps(P, 2.0)], TOL).violations[0].amount == pytest.approx(0.25)
    assert {x.constraint for x in judge([check_box(P, np.zeros(2), np.full(2, 3.0))], TOL).violations} == {"bounds"}
    assert judge([check_fixed("start", P[0], np.array([0.1, 0]), 1.0, 0)], TOL).violations[0].amount == \
        pytest.approx(0.1)

    R = np.stack([np.eye(3), lie.so3_exp(np.array([0, 0, 0.2])), lie.so3_exp(np.array([0, 0, 0.9]))])
    turns = judge([check_turns(R, 0.5)], TOL).violations
    assert [(x.constraint, x.step) for x in turns] == [("turn", 1)] and turns[0].amount == pytest.approx(0.4)

    Q = np.zeros((3, 7))
    Q[1, 0] = 0.3   # a joint step of 0.3 rad against 0.2
    Q[2, 3] = 5.0   # far beyond joint 4's upper limit
    v = judge([check_joints(Q, np.full(7, -3.0), np.full(7, 3.0), np.full(7, 0.2))], TOL)
    assert {"joint_limit", "velocity"} <= {x.constraint for x in v.violations}

    bad = np.array([[[0.0, 0], [np.nan, 1]]])
    assert [x.constraint for x in judge([check_finite(bad)], TOL).violations] == ["finite"]


def test_violations_within_the_tolerance_pass_but_count_in_the_worst():
    P = np.array([[0.0, 0], [1.0005, 0]])
    v = judge([check_steps(P, 1.0)], TOL)
    assert v.feasible and v.worst == pytest.approx(5e-4)
    assert not judge([check_steps(np.array([[0.0, 0], [1.002, 0]]), 1.0)], TOL).feasible


def test_restoration_pushes_a_corner_cutting_flight_out_and_keeps_the_steps():
    q = MeshQuery(BOX.vertices, BOX.faces)
    P = np.array([[3.3, 0, 0], [2.3, 0, 0], [0, 2.3, 0], [0, 3.3, 0]])  # segment 1-2 passes 0.21 from an edge
    c, step = 0.5, 3.5
    R = np.tile(np.eye(3), (4, 1, 1))
    robot = DroneRobot(horizon=4, step=step, turn=0.5, Rbar=R, clearance=c, surface=ExactSurface(q, np.zeros(3), 1.0))

    def verdict_of(z):
        Pz, Rz = robot.poses(z)
        recs, low = check_clearance(Pz, q, c)
        return judge([check_steps(Pz, step), check_turns(Rz, 0.5), recs], TOL, low)

    z0 = robot.pack(P, np.zeros_like(P))
    assert not verdict_of(z0).feasible
    z, v, rounds = restore(robot, z0, verdict_of, ExactSurface(q, np.zeros(3), 1.0),
                           lambda z: q.segments(robot.poses(z)[0][:-1], robot.poses(z)[0][1:])[1], TOL)
    assert v.feasible and rounds >= 1 and v.min_clearance >= c * (1 - TOL)
    moved = np.linalg.norm(robot.poses(z)[0] - P, axis=1)
    assert moved.max() < 0.6  # a small repair, not a new plan


def test_restoration_shortens_steps_of_a_point_robot():
    robot = PointRobot(agents=1, horizon=5, dim=2, step=1.0)
    z0 = np.array([[0.0, 0], [1, 0], [2.6, 0], [3, 0], [4, 0]]).ravel()

    def verdict_of(z):
        return judge([check_steps(robot.states(z)[0], 1.0)], TOL)

    z, v, _ = restore(robot, z0, verdict_of, tol=TOL)
    assert not verdict_of(z0).feasible and v.feasible


def _spec(tmp_path, body):
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(body))
    return str(path)


def test_a_start_inside_the_body_is_refused_before_solving(tmp_path):
    from emmd_cli.planner import solve

    mesh = tmp_path / "cube.stl"
    BOX.export(mesh)
    for start, what in (([0.0, 0.0, 0.0], "inside the body"), ([1.05, 0.0, 0.0], "closer than the clearance")):
        prob = build_problem(PlanRequest(input=str(mesh), spec=_spec(tmp_path, {"robot": {"start": start}}),
                                         robot="drone", horizon=10, samples=200, max_iter=5))
        with pytest.raises(InputError, match=what):
            solve(prob)


def test_an_end_the_horizon_cannot_reach_is_refused(tmp_path):
    spec = _spec(tmp_path, {"domain": {"box": {"lo": [0, 0], "hi": [1, 1]}},
                            "robot": {"start": [0, 0], "end": [1, 1], "max_step": 0.05}})
    with pytest.raises(InputError, match="more than the horizon can reach"):
        build_problem(PlanRequest(spec=spec, horizon=10, samples=200))


def test_the_curve_room_check_agrees_with_dense_sampling():
    """A double integrator's curve among polygon zones: the check never passes a curve that dense sampling
    finds inside a zone, and passes every curve whose densely sampled room stays above a small margin (the
    17-point bound alone failed clear curves passing near a zone's vertex)."""
    from emmd_cli.geometry.spline import curve_points, from_knots
    from emmd_cli.geometry.zones import Prism
    from emmd_cli.solver.verdict import check_curve_room

    zones = [Prism(np.array([[0.3, 0.3], [0.5, 0.32], [0.45, 0.5], [0.4, 0.38], [0.32, 0.48]])),
             Prism(np.array([[0.6, 0.6], [0.8, 0.6], [0.8, 0.62], [0.6, 0.62]]))]

    def room(X):
        D = np.stack([z.signed(X)[0] for z in zones], axis=1)
        return D.min(axis=1), None

    rng = np.random.default_rng(4)
    dt, passed_clear, caught = 0.5, 0, 0
    for trial in range(300):
        P = np.cumsum(rng.normal(0, 0.04, (6, 2)), axis=0) + rng.random(2)
        V = rng.normal(0, 0.1, (6, 2))
        dense = room(curve_points(from_knots(P, V, dt)[None], np.linspace(0, 1, 4001))[0].reshape(-1, 2))[0]
        verdict = check_curve_room(P, V, dt, room, 1.0)
        if dense.min() < -1e-9:
            assert verdict, f"trial {trial}: a curve {dense.min():.3g} deep passed"
            caught += 1
        elif dense.min() > 1e-4:
            assert not verdict, f"trial {trial}: a clear curve (room {dense.min():.3g}) failed: {verdict}"
            passed_clear += 1
    assert caught > 20 and passed_clear > 20
