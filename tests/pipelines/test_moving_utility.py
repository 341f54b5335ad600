"""A utility that moves: the centre along its path, the time-binned objective against a direct NumPy sum and
its finite differences, a clairvoyant plan and a replanned loop that follow the hot spot, bad specs."""

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.errors import InputError
from emmd_cli.objective import EMMD, TimeVaryingEMMD
from emmd_cli.planner import PlanRequest, plan
from emmd_cli.spec import load_spec
from emmd_cli.utility import centre_at

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "drifting_hotspot.yaml"


def test_centre_moves_along_the_path_and_stops():
    path = [[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]]
    assert np.allclose(centre_at(path, 0.5, 0.0), [0, 0])
    assert np.allclose(centre_at(path, 0.5, 1.0), [0.5, 0])
    assert np.allclose(centre_at(path, 0.5, 4.0), [1.0, 1.0])
    assert np.allclose(centre_at(path, 0.5, 100.0), [1.0, 2.0])


def test_time_binned_objective_is_the_direct_sum():
    rng = np.random.default_rng(0)
    W, X, s = rng.random((200, 2)), rng.random((30, 2)), 0.2
    P = rng.random((3, 200))
    P /= P.sum(axis=1, keepdims=True)
    bins = np.repeat(np.arange(3), 10)
    obj = TimeVaryingEMMD(W, P, bins, s)

    def direct(X):
        k = lambda A, B: np.exp(-0.5 * np.sum((A[:, None] - B[None]) ** 2, axis=2) / s ** 2)  # noqa: E731
        n = len(X)
        return k(X, X).sum() / n ** 2 - 2.0 / n * sum((k(X[bins == b], W) @ P[b]).sum() for b in range(3))

    e, g = obj.value_grad(X)
    assert e == pytest.approx(direct(X), rel=1e-12)
    eps, fd = 1e-6, np.zeros_like(X)
    for i in range(len(X)):
        for k in range(2):
            E = np.zeros_like(X)
            E[i, k] = eps
            fd[i, k] = (direct(X + E) - direct(X - E)) / (2 * eps)
    assert np.allclose(g, fd, atol=1e-8)
    same = TimeVaryingEMMD(W, np.tile(P[:1], (3, 1)), bins, s)  # one utility for all: the plain E-MMD
    assert same.value_grad(X)[0] == pytest.approx(EMMD(W, P[0], s).value_grad(X)[0], rel=1e-12)


def _hot_spot_x(t):
    return 0.15 + min(0.00175 * t, 0.7)


def test_clairvoyant_plan_follows_the_hot_spot():
    res = plan(PlanRequest(spec=str(EXAMPLE), horizon=200, samples=800))
    X = res.trajectory.states[0]
    assert res.metrics["feasible"] and res.metrics["mmd2_windowed"] > 0
    for a in range(0, 200, 50):
        assert abs(X[a:a + 50, 0].mean() - _hot_spot_x(a + 25)) < 0.1


@pytest.mark.heavy
def test_replanned_loop_follows_the_hot_spot(tmp_path):
    out = tmp_path / "online.csv"
    r = CliRunner().invoke(app, ["replan", "--spec", EXAMPLE, "--simulate", "150", "--execute", "10", "-W", "30",
                                 "-M", "600", "--iterations", "20", "-o", out, "--json"])
    assert r.exit_code == 0, r.output
    X = np.loadtxt(out, delimiter=",", skiprows=1)[:, 1:3]
    for a in range(0, 150, 50):
        assert abs(X[a:a + 50, 0].mean() - _hot_spot_x(a + 25)) < 0.12


@pytest.mark.parametrize("term,needle", [("{type: gaussian, sigma: 0.1, path: [[0, 0], [1, 1]]}", "both path and speed"),
                                         ("{type: gaussian, sigma: 0.1, speed: 1}", "both path and speed"),
                                         ("{type: gaussian, sigma: 0.1}", "center"),
                                         ("{type: gaussian, sigma: 0.1, path: [[0, 0]], speed: 1}", "path")])
def test_bad_moving_terms(tmp_path, term, needle):
    f = tmp_path / "s.yaml"
    f.write_text(f"domain: {{box: {{lo: [0, 0], hi: [1, 1]}}}}\nutility:\n  - {term}\n")
    with pytest.raises(InputError, match=needle):
        load_spec(str(f))
