"""Resuming from a flown trajectory (--flown): the history enters the time average exactly (against a plain
NumPy sum), the new steps continue from the last flown state, and the reported MMD^2 is of both."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.objective import EMMD
from emmd_cli.pipelines.point import uncovered, with_history


def _rbf(A, B, s):
    return np.exp(-0.5 * np.sum((A[:, None] - B[None]) ** 2, axis=2) / s ** 2)


def test_history_objective_is_the_whole_average():
    """E_N of history + new points equals (n / N)^2 E_n with the augmented samples, up to a constant: the
    same differences and gradients (finite differences of the direct NumPy sum)."""
    rng = np.random.default_rng(0)
    W, H, X, s = rng.normal(size=(200, 3)), rng.normal(size=(30, 3)), rng.normal(size=(20, 3)), 0.6
    p = rng.random(200)
    p /= p.sum()

    def whole(X):
        Y = np.vstack([H, X])
        N = len(Y)
        return _rbf(Y, Y, s).sum() / N ** 2 - 2.0 / N * (_rbf(Y, W, s) @ p).sum()

    n, N = len(X), len(X) + len(H)
    obj = EMMD(*with_history(W, p, H, n), s)
    e0, g = obj.value_grad(X)
    D = 0.05 * rng.normal(size=X.shape)
    assert (n / N) ** 2 * (obj.value_grad(X + D)[0] - e0) == pytest.approx(whole(X + D) - whole(X), rel=1e-9)
    eps, fd = 1e-6, np.zeros_like(X)
    for i in range(n):
        for k in range(3):
            E = np.zeros_like(X)
            E[i, k] = eps
            fd[i, k] = (whole(X + E) - whole(X - E)) / (2 * eps)
    assert np.allclose((n / N) ** 2 * g, fd, atol=1e-8)


def test_uncovered_weights():
    rng = np.random.default_rng(1)
    W = rng.random((400, 2))
    p = np.full(400, 1 / 400)
    H = rng.random((50, 2)) * 0.5  # the lower-left quarter flown
    left = uncovered(W, p, H, 0.05, 50)
    assert left.sum() == pytest.approx(1.0) and np.all(left >= 0)
    assert left[np.all(W > 0.6, axis=1)].mean() > 2 * left[np.all(W < 0.4, axis=1)].mean()


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_resume_continues_the_flown_trajectory(tmp_path):
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    assert run("plan", "bunny", "-T", "30", "-M", "500", "-q", "-o", first).exit_code == 0
    r = run("plan", "bunny", "-T", "30", "-M", "500", "--flown", first, "--json", "-q", "-o", second)
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    assert m["feasible"] and m["history_steps"] == 30 and m["new_steps"] == 30
    a = np.loadtxt(first, delimiter=",", skiprows=1)
    b = np.loadtxt(second, delimiter=",", skiprows=1)
    assert len(b) == 30 and np.allclose(b[:, 0], 30 + np.arange(30))  # t continues
    assert np.linalg.norm(b[0, 1:] - a[-1, 1:]) <= m["max_step_bound"] * (1 + 1e-6)
    both = tmp_path / "ab.csv"
    both.write_text(first.read_text() + "".join(second.read_text().splitlines(True)[1:]))
    e = json.loads(run("evaluate", both, "bunny", "--count", "500", "--bandwidth", m["bandwidth"], "--json").stdout)
    assert e["mmd2"] == pytest.approx(m["mmd2"], rel=1e-4)  # the CSV holds 10 digits


@pytest.mark.parametrize("extra,needle", [(["--robot", "drone"], "point robot"),
                                          (["--dynamics", "unicycle"], "kinematic"),
                                          (["--flown-missing"], "not found")])
def test_resume_refusals(tmp_path, extra, needle):
    flown = tmp_path / "a.csv"
    flown.write_text("t,x,y,z\n0,0,0,0\n1,0.01,0,0\n")
    args = ["--flown", tmp_path / "none.csv"] if extra == ["--flown-missing"] else ["--flown", flown, *extra]
    r = run("plan", "bunny", "-T", "10", "-M", "200", "-q", "-o", tmp_path / "b.csv", *args)
    assert r.exit_code == 2 and needle in r.output and "Traceback" not in r.output, r.output


def test_resume_refuses_another_dimension(tmp_path):
    flown = tmp_path / "a.csv"
    flown.write_text("t,x,y\n0,0,0\n1,0.01,0\n")
    r = run("plan", "bunny", "-T", "10", "-M", "200", "-q", "-o", tmp_path / "b.csv", "--flown", flown)
    assert r.exit_code == 2 and "2-D" in r.output
