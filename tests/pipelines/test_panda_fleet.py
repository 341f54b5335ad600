"""Two Pandas that share a workspace: one time average, each arm on its base, every two links kept
--min-separation apart along every joint step (checked here by an independent chain of 4 x 4 DH matrices
sampled along the motion), refusals for bases missing or starts too close."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.geometry.lie import matrix_from_quat
from emmd_cli.robots.panda import Q_MAX, Q_MIN, V_MAX

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "panda_pair.yaml"
DH = [(0, 0.333, 0), (0, 0, -np.pi / 2), (0, 0.316, np.pi / 2), (0.0825, 0, np.pi / 2),
      (-0.0825, 0.384, -np.pi / 2), (0, 0, np.pi / 2), (0.088, 0, np.pi / 2)]


def _link_points(q, base, offset, per_link=12):
    """Points along the links of one arm at joints q (world, metres): 4 x 4 products of Franka's modified DH
    table from the base pose, the frame origins joined by straight pieces, then the flange and the camera."""
    T, joints = base.copy(), [base[:3, 3].copy()]
    for (a, d, al), qi in zip(DH, q):
        ca, sa, ct, st = np.cos(al), np.sin(al), np.cos(qi), np.sin(qi)
        T = T @ np.array([[1, 0, 0, a], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1]])
        joints.append(T[:3, 3].copy())
        T = T @ np.array([[ct, -st, 0, 0], [st, ct, 0, 0], [0, 0, 1, d], [0, 0, 0, 1]])
        joints.append(T[:3, 3].copy())
    T = T @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.107], [0, 0, 0, 1]])
    joints += [T[:3, 3].copy(), (T @ np.append(offset, 1.0))[:3]]
    J = np.array(joints)
    u = np.linspace(0.0, 1.0, per_link)[:, None, None]
    return (J[None, :-1] + u * np.diff(J, axis=0)[None]).reshape(-1, 3)


def _base(v):
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = matrix_from_quat(np.asarray(v[3:], float)), v[:3]
    return out


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.mark.heavy
def test_two_arms_keep_their_links_apart_along_every_step(tmp_path):
    out = tmp_path / "pair.csv"
    r = run("plan", "--spec", EXAMPLE, "--robot", "panda", "--agents", "2", "-T", "15", "-M", "300", "--json", "-q",
            "-o", out)
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    assert m["feasible"] and m["min_separation_bound"] == 0.2 and m["min_separation"] >= 0.2
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    spec = yaml.safe_load(EXAMPLE.read_text())
    bases = [_base(b) for b in spec["robot"]["bases"]]
    offset = np.asarray(spec["robot"]["camera_offset"])
    Q = [data[data[:, 0] == a][:, 2:9] for a in (0, 1)]
    for q in Q:
        assert q.shape == (15, 7) and np.all(q >= Q_MIN - 1e-9) and np.all(q <= Q_MAX + 1e-9)
        assert np.all(np.abs(np.diff(q, axis=0)) <= V_MAX * 0.1 + 1e-9)
    least = np.inf
    for t in range(14):  # 20 configurations along every joint step, both arms moving linearly in joint space
        for f in np.linspace(0.0, 1.0, 20):
            A = _link_points(Q[0][t] + f * (Q[0][t + 1] - Q[0][t]), bases[0], offset)
            B = _link_points(Q[1][t] + f * (Q[1][t + 1] - Q[1][t]), bases[1], offset)
            least = min(least, float(np.min(np.linalg.norm(A[:, None] - B[None], axis=2))))
    assert least >= 0.2 * (1 - 1e-3), least
    assert 0 < m["seen_area_share"] <= 1


@pytest.mark.parametrize("robot_yaml,agents,needle", [
    ("{dt: 0.1}", 2, "robot.bases"),
    ("{dt: 0.1, bases: [[0, 0, 0, 1, 0, 0, 0]]}", 2, "robot.bases"),
    ("{dt: 0.1, bases: [[0, 0, 0, 1, 0, 0, 0], [0.15, 0, 0, 1, 0, 0, 0]]}", 2, "closer than --min-separation"),
    ("{dt: 0.1, bases: [[0, 0, 0, 1, 0, 0, 0], [1.1, 0, 0, 0, 0, 0, 0]]}", 2, "non-zero quaternion"),
    ("{dt: 0.1, bases: [[0, 0, 0, 1, 0, 0, 0]]}", 1, "fleet"),
])
def test_fleet_refusals(tmp_path, robot_yaml, agents, needle):
    spec = yaml.safe_load(EXAMPLE.read_text())
    spec["domain"]["mesh"] = str(EXAMPLE.parent / spec["domain"]["mesh"])
    spec["robot"] = {**yaml.safe_load(robot_yaml), "object_pose": spec["robot"]["object_pose"]}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(spec))
    r = run("plan", "--spec", path, "--robot", "panda", "--agents", agents, "-T", "5", "-M", "100", "-o",
            tmp_path / "o.csv")
    assert r.exit_code == 2 and needle in r.output and "Traceback" not in r.output, r.output
