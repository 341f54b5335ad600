"""A small Panda plan: limits hold to 1e-9, the camera keeps its clearance, faces of interest are seen more;
an unreachable object is a clear error."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.planner import PlanRequest, plan
from emmd_cli.robots.panda import Q_MAX, Q_MIN, V_MAX

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "panda_box.yaml"


def test_example_plan_keeps_limits():
    res = plan(PlanRequest(spec=str(EXAMPLE), robot="panda", horizon=40, samples=800, max_iter=80))
    traj = res.trajectory.states[0]
    assert traj.shape == (40, 14)
    Q = traj[:, :7]
    assert np.all(Q >= Q_MIN - 1e-9) and np.all(Q <= Q_MAX + 1e-9)
    assert np.all(np.abs(np.diff(Q, axis=0)) <= V_MAX * 0.1 + 1e-9)
    assert np.allclose(np.linalg.norm(traj[:, 10:], axis=1), 1.0)
    m = res.metrics
    assert m["feasible"] and m["min_clearance"] >= m["clearance_bound"] * (1 - 1e-3)
    assert m["seen_share_of_interest"] > 2 * m["seen_share_elsewhere"]


def test_unreachable_object_is_an_error(tmp_path):
    spec = yaml.safe_load(EXAMPLE.read_text())
    spec["domain"]["mesh"] = str(EXAMPLE.parent / "box_025.stl")
    spec["robot"]["object_pose"] = [3.0, 0, 0.2, 1, 0, 0, 0]
    path = tmp_path / "far.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "p.csv"
    r = CliRunner().invoke(app, ["plan", "--spec", str(path), "--robot", "panda", "--horizon", "10", "-o", str(out)])
    assert r.exit_code == 2
    assert "reach" in r.stderr and "Traceback" not in r.output
    assert not out.exists()


@pytest.mark.parametrize("start,needle", [([0, 0, 0, 0, 0, 0, 0], "joint 4"), ([0, 0, 0], "7 joint angles")])
def test_bad_start_configuration(tmp_path, start, needle):
    spec = yaml.safe_load(EXAMPLE.read_text())
    spec["domain"]["mesh"] = str(EXAMPLE.parent / "box_025.stl")
    spec["robot"]["start"] = start
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(spec))
    r = CliRunner().invoke(app, ["plan", "--spec", str(path), "--robot", "panda", "-o", str(tmp_path / "p.csv")])
    assert r.exit_code == 2 and needle in r.stderr


BUNNY = Path(__file__).resolve().parents[2] / "examples" / "panda_bunny.yaml"


@pytest.mark.heavy
def test_bunny_seen_share_does_not_hinge_on_the_seed():
    """Over 3 seeds of a small bunny inspection the default starts (the held start pose and sweeps
    around the object, the best feasible kept) are all feasible and see nearly everything: a bounded
    spread. The single start from the start pose before the sweeps saw 0.43, 0.62 and 0.58 here (the
    last two infeasible)."""
    runs = [plan(PlanRequest(spec=str(BUNNY), robot="panda", seed=seed, horizon=50, samples=400,
                             max_iter=160)).metrics for seed in range(3)]
    shares = [m["seen_area_share"] for m in runs]
    assert all(m["feasible"] for m in runs) and all(m["restarts"] == 4 for m in runs), runs
    assert min(shares) >= 0.95 and max(shares) - min(shares) <= 0.05, shares


ZONE = {"lo": [0.2, 0.12, 0.0], "hi": [0.9, 0.6, 0.7]}  # beside the box, over its +y face (base frame, metres)


def _zone_points(traj):
    """Points every 1/200 of each camera segment that lie strictly inside ZONE (a plain inequality test)."""
    P = traj[:, 7:10]
    u = np.linspace(0.0, 1.0, 201)[:, None, None]
    X = (P[None, :-1] + u * np.diff(P, axis=0)[None]).reshape(-1, 3)
    return int(np.all((X > ZONE["lo"]) & (X < ZONE["hi"]), axis=1).sum())


def test_keep_out_box_beside_the_object(tmp_path):
    """The camera path stays out of a box beside the object, checked along every segment; the same plan
    without the zone flies through it (so the check can fail)."""
    spec = yaml.safe_load(EXAMPLE.read_text())
    spec["domain"]["mesh"] = str(EXAMPLE.parent / "box_025.stl")
    free = tmp_path / "free.yaml"
    free.write_text(yaml.safe_dump(spec))
    zoned = tmp_path / "zoned.yaml"
    zoned.write_text(yaml.safe_dump({**spec, "keep_out": [{"box": ZONE}]}))
    runs = {name: plan(PlanRequest(spec=str(p), robot="panda", horizon=40, samples=800, max_iter=80))
            for name, p in (("free", free), ("zoned", zoned))}
    assert _zone_points(runs["free"].trajectory.states[0]) > 0
    m = runs["zoned"].metrics
    assert m["feasible"] and m["min_room"] > 0 and m["samples_excluded"] > 0
    assert _zone_points(runs["zoned"].trajectory.states[0]) == 0
