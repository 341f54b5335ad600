"""The camera robots' replanning loops (drone, multirotor): windows from the last executed state, each exactly
feasible (steps, turns, clearance to the triangles along the chords; the multirotor's seams within its bounds),
the MMD^2 of everything executed, bad messages."""

import json

import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.errors import InputError
from emmd_cli.geometry.lie import matrix_from_quat
from emmd_cli.geometry.proximity import point_mesh_distance
from emmd_cli.pipelines.replan_camera import DroneReplanner
from emmd_cli.planner import PlanRequest, build_problem


@pytest.fixture(scope="module")
def problem():
    return build_problem(PlanRequest(input="bunny", robot="drone", horizon=11, samples=400, max_iter=100,
                                     compress=False))


def _angle(qa, qb):
    Ra, Rb = matrix_from_quat(qa), matrix_from_quat(qb)
    return float(np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1, 1)))


def test_windows_start_at_the_last_pose_and_keep_every_bound(problem):
    r = DroneReplanner(problem, 10, iterations=20)
    w = r.message({"executed": []})
    assert len(w["window"]) == 11 and w["feasible"]  # from a free start: where to begin, then 10 poses
    flown = np.asarray(w["window"][:4])
    mesh = trimesh.load(problem.domain.source)
    for _ in range(2):
        w = r.message({"executed": flown[-3:].tolist()})
        X = np.asarray(w["window"])
        assert X.shape == (10, 7) and w["feasible"]
        path = np.vstack([flown[-1:], X])
        steps = np.linalg.norm(np.diff(path[:, :3], axis=0), axis=1)
        assert steps.max() <= problem.step * (1 + problem.solver.tol)
        assert max(_angle(a, b) for a, b in zip(path[:-1, 3:], path[1:, 3:])) <= problem.camera.turn * (1 + 1e-3)
        u = np.linspace(0, 1, 9)[:, None, None]
        on = (path[None, :-1, :3] + u * np.diff(path[:, :3], axis=0)[None]).reshape(-1, 3)
        assert point_mesh_distance(on, mesh.vertices, mesh.faces).min() >= problem.camera.clearance * (1 - 1e-3)
        whole = np.vstack([r.history, X])
        score = r._scorer.mmd2_poses(whole[:, :3], matrix_from_quat(whole[:, 3:]))
        assert w["mmd2"] == pytest.approx(score, rel=1e-12)
        flown = np.vstack([flown, X[:3]])


@pytest.mark.parametrize("msg,needle", [({"executed": [[0, 0, 0]]}, "7 numbers"),
                                        ({"executed": [[0, 0, 0, 0, 0, 0, 0]]}, "quaternion"),
                                        ({"samples": [[0, 0, 0]]}, "unknown keys"),
                                        ({"executed": [[0, 0, 0, 1, 0, 0, float("nan")]]}, "finite")])
def test_bad_messages(problem, msg, needle):
    r = DroneReplanner(problem, 10, iterations=5)
    with pytest.raises(InputError, match=needle):
        r.message(msg)


def test_simulate_writes_a_drone_trajectory(tmp_path):
    out = tmp_path / "online.csv"
    res = CliRunner().invoke(app, ["replan", "bunny", "--robot", "drone", "--simulate", "20", "--execute", "10",
                                   "--window", "10", "--samples", "400", "--iterations", "20", "-o", str(out),
                                   "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["windows"] == 2 and summary["all_feasible"]
    e = CliRunner().invoke(app, ["evaluate", str(out), "bunny", "--count", "400", "--json"])
    m = json.loads(e.stdout)
    assert m["robot"] == "drone" and m["horizon"] == 20 and 0 < m["seen_area_share"] <= 1


def test_refusals(tmp_path):
    res = CliRunner().invoke(app, ["replan", "bunny", "--robot", "rover", "--simulate", "5", "-o",
                                   str(tmp_path / "o.csv")])
    assert res.exit_code == 2 and "point, drone, multirotor, panda" in res.output
    se3 = build_problem(PlanRequest(input="bunny", robot="drone", kernel="se3", horizon=11, samples=200,
                                    compress=False))
    with pytest.raises(InputError, match="pose kernel"):
        DroneReplanner(se3, 10)


def test_a_hidden_hot_spot_joins_the_drones_world_when_a_camera_passes(tmp_path, problem):
    """A gaussian on the bunny with reveal_radius: left out of the viewpoints' weights until an executed
    camera position comes within the radius, then weighted (and named in the answer)."""
    centre = problem.targets[int(np.argmax(problem.targets[:, 1]))]  # the top of the bunny (its stand-off)
    spec = tmp_path / "hidden.yaml"
    spec.write_text("utility:\n  - {type: uniform, weight: 0.05}\n"
                    f"  - {{type: gaussian, center: {centre.tolist()}, sigma: 0.02, weight: 1.0, reveal_radius: 0.03}}\n")
    hidden = build_problem(PlanRequest(input="bunny", spec=str(spec), robot="drone", horizon=11, samples=400,
                                       max_iter=100, compress=False))
    r = DroneReplanner(hidden, 10, iterations=10)
    before = r.flight.weights.copy()
    usable = r.flight.seen_from.usable
    assert np.allclose(before[usable], before[usable][0])  # nothing known: uniform over what can be seen
    far = centre + np.array([0.0, -0.15, 0.0])
    answer = r.message({"executed": [[*far, 1, 0, 0, 0]]})
    assert "revealed" not in answer and r.known == frozenset()
    answer = r.message({"executed": [[*(centre + [0.0, 0.01, 0.0]), 1, 0, 0, 0]]})
    assert answer["revealed"] == [1] and r.known == {1}
    near = np.linalg.norm(hidden.targets - centre, axis=1) < 0.02
    assert r.flight.weights[near & usable].mean() > 5 * r.flight.weights[~near & usable].mean()


def test_a_multirotors_windows_continue_its_state_within_every_bound():
    """The multirotor's loop: states x,y,z,qw,qx,qy,qz,yaw,gimbal_pitch,vx,vy,vz; each window starts from the
    last executed position, angles and velocity, so speed, acceleration and rates hold across every seam."""
    from emmd_cli.pipelines.replan_camera import MultirotorReplanner

    problem = build_problem(PlanRequest(input="wind_turbine", robot="multirotor", horizon=11, samples=400,
                                        max_iter=100, compress=False))
    g, dt = problem.gimbal, problem.dt
    r = MultirotorReplanner(problem, 10, iterations=20)
    w = r.message({"executed": []})
    assert len(w["window"]) == 11 and w["feasible"]
    flown = np.asarray(w["window"][:4])
    for _ in range(2):
        w = r.message({"executed": flown[-3:].tolist()})
        X = np.asarray(w["window"])
        assert X.shape == (10, 12) and w["feasible"]
        seam = np.vstack([flown[-1:], X])
        V = seam[:, 9:12]
        assert np.linalg.norm(V[:, :2], axis=1).max() <= g.max_speed * (1 + 1e-3)
        assert np.abs(V[:, 2]).max() <= g.max_climb_rate * (1 + 1e-3)
        assert np.linalg.norm(np.diff(V, axis=0), axis=1).max() / dt <= g.max_accel * (1 + 1e-3)
        assert np.abs(np.diff(np.unwrap(seam[:, 7]))).max() / dt <= g.max_yaw_rate * (1 + 1e-3)
        assert np.abs(np.diff(seam[:, 8])).max() / dt <= g.max_pitch_rate * (1 + 1e-3)
        flown = np.vstack([flown, X[:3]])
    with pytest.raises(InputError, match="beyond --max-speed"):
        r.message({"executed": [[*flown[-1, :9], 10 * g.max_speed, 0, 0]]})
