"""A small drone plan end to end: unit quaternions, bounds kept, clearance kept (exactly), units do not matter."""

import numpy as np
import pytest
import trimesh

from emmd_cli.geometry.lie import matrix_from_quat
from emmd_cli.planner import PlanRequest, plan
from emmd_cli.geometry.proximity import point_mesh_distance


@pytest.fixture(scope="module")
def portal(tmp_path_factory):
    folder = tmp_path_factory.mktemp("portal")
    parts = [trimesh.creation.box(extents=(1, 1, 10)), trimesh.creation.box(extents=(1, 1, 10)),
             trimesh.creation.box(extents=(13, 1, 1.2))]
    parts[0].apply_translation([-6, 0, 5])
    parts[1].apply_translation([6, 0, 5])
    parts[2].apply_translation([0, 0, 10.6])
    mesh = trimesh.util.concatenate(parts)
    out = {}
    for name, scale in (("m", 1.0), ("mm", 1024.0)):  # a power of two: float32 STL rounding scales exactly
        m = mesh.copy()
        m.apply_scale(scale)
        path = folder / f"portal_{name}.stl"
        m.export(str(path))
        out[name] = (str(path), m)
    return out


def _plan(path, scale=1.0, **kw):
    return plan(PlanRequest(input=path, robot="drone", horizon=30, samples=1500, standoff=2.0 * scale,
                            max_step=2.0 * scale, max_turn=0.4, seed=1, max_iter=80, **kw))


def test_drone_plan_keeps_every_bound(portal):
    path, mesh = portal["m"]
    res = _plan(path)
    m = res.metrics
    traj = res.trajectory.states[0]
    assert traj.shape == (30, 7)
    assert np.allclose(np.linalg.norm(traj[:, 3:], axis=1), 1.0, atol=1e-12)
    assert np.all(traj[:, 3] >= 0)
    assert m["feasible"]
    steps = np.linalg.norm(np.diff(traj[:, :3], axis=0), axis=1)
    assert steps.max() <= 2.0 * (1 + 1e-3)
    R = matrix_from_quat(traj[:, 3:])
    cos = (np.einsum("tij,tij->t", R[:-1], R[1:]) - 1) / 2
    assert np.arccos(np.clip(cos, -1, 1)).max() <= 0.4 * (1 + 1e-3)
    clearance = point_mesh_distance(traj[:, :3], mesh.vertices, mesh.faces)
    assert clearance.min() >= m["clearance_bound"] * (1 - 1e-3)
    assert 0 < m["seen_area_share"] <= 1 and m["coverage"] == m["seen_area_share"]
    # occlusion-aware targets (emmd_cli.geometry.viewpoints): the joints' normal viewpoints are within the clearance
    assert m["targets_reoriented"] > 0 and 0 <= m["targets_hidden"] < 1500 and m["viewpoint_seconds"] >= 0


def test_drone_plan_is_unit_free(portal):
    a = _plan(portal["m"][0])
    b = _plan(portal["mm"][0], scale=1024.0)
    assert np.allclose(b.trajectory.states[0, :, :3] / 1024.0, a.trajectory.states[0, :, :3], atol=1e-9)
    assert np.allclose(b.trajectory.states[0, :, 3:], a.trajectory.states[0, :, 3:], atol=1e-9)
    assert b.metrics["seen_area_share"] == pytest.approx(a.metrics["seen_area_share"], abs=1e-9)


def test_start_pose_is_held(portal, tmp_path):
    spec = tmp_path / "s.yaml"
    q = np.array([0.9, 0.1, 0.3, 0.3])
    q /= np.linalg.norm(q)
    spec.write_text(f"robot: {{start: [0, -4, 5, {q[0]}, {q[1]}, {q[2]}, {q[3]}]}}\n")
    res = _plan(portal["m"][0], spec=str(spec))
    assert np.allclose(res.trajectory.states[0, 0, :3], [0, -4, 5])
    assert np.allclose(res.trajectory.states[0, 0, 3:], q, atol=1e-12)


def test_evaluate_scores_camera_poses(portal, tmp_path):
    from typer.testing import CliRunner

    from emmd_cli.cli.app import app

    path, _ = portal["m"]
    out = tmp_path / "p.npz"
    runner = CliRunner()
    r = runner.invoke(app, ["plan", path, "--robot", "drone", "--horizon", "25", "--samples", "800",
                            "--standoff", "2", "--max-iter", "40", "-o", str(out), "--json", "-q"])
    assert r.exit_code == 0, r.output
    import json

    planned = json.loads(r.stdout)
    r = runner.invoke(app, ["evaluate", str(out), path, "--count", "800", "--standoff", "2", "--json"])
    assert r.exit_code == 0, r.output
    got = json.loads(r.stdout)
    assert got["seen_area_share"] == pytest.approx(planned["seen_area_share"])
    assert got["mmd2"] == pytest.approx(planned["mmd2"], rel=1e-9)
    assert got["min_clearance"] == pytest.approx(planned["min_clearance"], rel=1e-9)


def test_a_fleet_of_drones_keeps_apart_and_clear(portal, tmp_path):
    """Two drones from starts 3.5 apart, --min-separation 3: each start held, every step and turn bound kept,
    the clearance held (exact triangle distances at the waypoints and along the chords), and the two at least
    3 apart over every step, both moving linearly (closest approach recomputed here by sampling)."""
    path, mesh = portal["m"]
    spec = tmp_path / "fleet.yaml"
    spec.write_text("robot: {start: [[0, -4, 5], [3.5, -4, 5]]}\n")
    res = _plan(path, spec=str(spec), agents=2, min_separation=3.0)
    m, states = res.metrics, res.trajectory.states
    assert states.shape == (2, 30, 7) and m["feasible"], m["violations"]
    assert np.allclose(states[:, 0, :3], [[0, -4, 5], [3.5, -4, 5]])
    assert m["min_separation_bound"] == 3.0 and m["min_separation"] >= 3.0 * (1 - 1e-3)
    u = np.linspace(0, 1, 101)[:, None, None]
    on = [states[a, None, :-1, :3] + u * np.diff(states[a, :, :3], axis=0)[None] for a in (0, 1)]
    assert np.linalg.norm(on[0] - on[1], axis=2).min() >= 3.0 * (1 - 1e-3)
    for a in (0, 1):
        assert np.linalg.norm(np.diff(states[a, :, :3], axis=0), axis=1).max() <= 2.0 * (1 + 1e-3)
        clearance = point_mesh_distance(on[a].reshape(-1, 3), mesh.vertices, mesh.faces)
        assert clearance.min() >= m["clearance_bound"] * (1 - 1e-3)
    assert 0 < m["seen_area_share"] <= 1


@pytest.mark.parametrize("start,needle", [("[[0, -4, 5], [0, -4, 5]]", "starts of their own"),
                                          ("[[0, -4, 5], [1, -4, 5]]", "closer than --min-separation"),
                                          ("[0, -4, 5, 1, 0, 0, 0]", "one x, y, z per agent")])
def test_fleet_starts_are_refused_when_shared(portal, tmp_path, start, needle):
    from emmd_cli.errors import InputError

    spec = tmp_path / "bad.yaml"
    spec.write_text(f"robot: {{start: {start}}}\n")
    with pytest.raises(InputError, match=needle):
        _plan(portal["m"][0], spec=str(spec), agents=2, min_separation=3.0)
