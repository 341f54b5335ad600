"""The Panda's replanning loop: every window within Franka's limits across every seam and clear of the box
(its exact verdict), checked again here from the executed CSV alone (joint steps and second differences, and
the camera positions by an independent chain of 4 x 4 DH matrices); its messages and refusals."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.planner import PlanRequest, build_problem
from emmd_cli.errors import InputError
from emmd_cli.pipelines.replan_panda import PandaReplanner
from emmd_cli.robots.panda import A_MAX, Q_MAX, Q_MIN, READY, V_MAX

BOX = Path(__file__).resolve().parents[2] / "examples" / "panda_box.yaml"
DH = [(0, 0.333, 0), (0, 0, -np.pi / 2), (0, 0.316, np.pi / 2), (0.0825, 0, np.pi / 2),
      (-0.0825, 0.384, -np.pi / 2), (0, 0, np.pi / 2), (0.088, 0, np.pi / 2)]


def _camera(q, offset=(0.0, 0.0, 0.05)):
    """The camera position of joint angles q: Franka's modified DH table, the flange 0.107 m on, the offset."""
    T = np.eye(4)
    for (a, d, al), qi in zip(DH, q):
        ca, sa, ct, st = np.cos(al), np.sin(al), np.cos(qi), np.sin(qi)
        T = T @ np.array([[1, 0, 0, a], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1]])
        T = T @ np.array([[ct, -st, 0, 0], [st, ct, 0, 0], [0, 0, 1, d], [0, 0, 0, 1]])
    T = T @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.107], [0, 0, 0, 1]])
    return (T @ np.append(offset, 1.0))[:3]


def test_the_loop_keeps_frankas_limits_across_every_seam(tmp_path):
    out = tmp_path / "online.csv"
    r = CliRunner().invoke(app, ["replan", "--spec", BOX, "--robot", "panda", "--simulate", "30", "--execute", "5",
                                 "-W", "12", "-M", "600", "-o", out, "--json"])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    assert summary["windows"] == 6 and summary["all_feasible"]
    X = np.loadtxt(out, delimiter=",", skiprows=1)
    assert X.shape == (30, 15) and np.allclose(np.diff(X[:, 0]), 0.1)
    Q = np.vstack([READY, X[:, 1:8]])  # from the ready pose it starts at
    assert np.all(Q >= Q_MIN - 1e-9) and np.all(Q <= Q_MAX + 1e-9)
    assert np.max(np.abs(np.diff(Q, axis=0)) / (V_MAX * 0.1)) <= 1 + 1e-6
    assert np.max(np.abs(np.diff(Q[1:], n=2, axis=0)) / (A_MAX * 0.01)) <= 1 + 1e-3  # every seam included
    cams = np.array([_camera(q) for q in X[:, 1:8]])
    assert np.allclose(cams, X[:, 8:11], atol=1e-8)
    box = np.abs(cams - [0.55, 0.0, 0.2]).max(axis=1)  # the 0.25 m cube: every camera outside it
    assert np.all(box > 0.125)


def test_messages_and_refusals():
    problem = build_problem(PlanRequest(spec=str(BOX), robot="panda", horizon=9, samples=400))
    loop = PandaReplanner(problem, 8)
    first = loop.message({"executed": []})
    assert len(first["window"]) == 8 and len(first["window"][0]) == 14 and first["feasible"]
    second = loop.message({"executed": first["window"][:3]})
    assert second["feasible"] and np.allclose(second["window"][0][:7], first["window"][3][:7], atol=0.3)
    far = list(first["window"][3])
    far[0] = far[0] + 2.0 * V_MAX[0] * 0.1  # farther than a step from the last executed state
    with pytest.raises(InputError, match="velocity limit"):
        loop.message({"executed": [far]})
    out = list(first["window"][3])
    out[3] = 0.5  # joint 4 above its upper limit (-0.0698)
    with pytest.raises(InputError, match="joint limits"):
        loop.message({"executed": [out]})
    with pytest.raises(InputError, match="one arm"):
        PandaReplanner(build_problem(PlanRequest(input="bunny", robot="drone", horizon=9, samples=200,
                                                 compress=False)), 8)
