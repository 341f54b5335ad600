"""Receding-horizon replanning: the incremental history sums give the MMD^2 of the whole average (against a
direct computation), each window starts a step from the last executed state, bad messages get an error
object and the loop goes on, --simulate writes the executed trajectory."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.errors import InputError
from emmd_cli.metrics import mmd2
from emmd_cli.pipelines.replan import Replanner, shifted, shifted_multipliers, within_steps
from emmd_cli.robots.point import PointRobot
from emmd_cli.solver.lagrangian import Multipliers
from emmd_cli.planner import PlanRequest, build_problem


@pytest.fixture(scope="module")
def problem():
    return build_problem(PlanRequest(input="bunny", horizon=21, samples=400, compress=False))


def test_windows_continue_and_report_the_whole_average(problem):
    r = Replanner(problem, 20, iterations=15)
    w = r.message({"executed": []})
    assert len(w["window"]) == 21 and w["feasible"]  # from a free start: where to begin, then 20 states
    flown = np.asarray(w["window"][:5])
    for _ in range(3):
        w = r.message({"executed": flown[-5:].tolist()})
        assert len(w["window"]) == 20 and w["feasible"]
        first = np.asarray(w["window"][0])
        assert np.linalg.norm(first - flown[-1]) <= problem.step * (1 + problem.solver.tol)  # the verdict's tolerance
        whole = np.vstack([r.history, np.asarray(w["window"])])
        assert w["mmd2"] == pytest.approx(mmd2(problem.targets, problem.weights, whole[None], problem.sigma)[0],
                                          rel=1e-9, abs=1e-12)
        flown = np.vstack([flown, np.asarray(w["window"][:5])])


def test_within_steps_holds_the_bounds_exactly():
    rng = np.random.default_rng(3)
    Z = np.cumsum(rng.normal(scale=0.6, size=(40, 3)), axis=0)
    robot = PointRobot(agents=1, horizon=40, dim=3, step=0.5, start=Z[:1] + 0.01, lo=np.full(3, -2.0), hi=np.full(3, 2.0))
    R = within_steps(Z, robot)
    assert np.array_equal(R[0], robot.start[0])
    assert np.linalg.norm(np.diff(R, axis=0), axis=1).max() <= 0.5 and R.min() >= -2.0 and R.max() <= 2.0
    assert robot.violation(R.ravel()) <= 0.0
    short = PointRobot(agents=1, horizon=40, dim=3, step=10.0, start=Z[:1])
    assert np.allclose(within_steps(Z, short), Z)  # nothing to repair: unchanged


def test_a_shifted_window_keeps_its_steps_and_its_multipliers_aligned():
    rng = np.random.default_rng(4)
    Z = np.cumsum(rng.normal(scale=0.1, size=(11, 2)), axis=0)
    for k in (1, 4, 8, 10):  # the tail turns back (and forth, when it is longer than what is left)
        S = shifted(Z, k, Z[k])
        assert S.shape == Z.shape
        assert np.linalg.norm(np.diff(S, axis=0), axis=1).max() <= np.linalg.norm(np.diff(Z, axis=0), axis=1).max() + 1e-12
        if k < 10:
            assert np.array_equal(S[:11 - k], Z[k:])
    robot = PointRobot(agents=1, horizon=11, dim=2, step=1.0, lo=np.zeros(2), hi=np.ones(2))
    mu = np.arange(10 + 2 * 22, dtype=float)
    m = shifted_multipliers(Multipliers(lam=np.ones(2), mu=mu, rho=7.0), 3, robot)
    assert np.array_equal(m.mu[:7], mu[3:10]) and not m.mu[7:10].any()  # the steps' block
    assert np.array_equal(m.mu[10:10 + 16], mu[10 + 6:10 + 22]) and not m.mu[26:32].any()  # states of the lower bound
    assert m.rho == 7.0 and np.array_equal(m.lam, np.ones(2))


def test_new_samples_replace_the_world(problem):
    r = Replanner(problem, 20, iterations=10)
    r.message({"executed": []})
    S = problem.targets[:100]
    w = r.message({"executed": [], "samples": S.tolist(), "weights": np.ones(100).tolist()})
    whole = np.vstack([r.history, np.asarray(w["window"])]) if len(r.history) else np.asarray(w["window"])
    assert w["mmd2"] == pytest.approx(mmd2(S, np.full(100, 0.01), whole[None], problem.sigma)[0], rel=1e-9)


@pytest.mark.parametrize("msg,needle", [([1, 2], "JSON object"), ({"executed": [[1, 2]]}, "3 numbers"),
                                        ({"bogus": 1}, "unknown"), ({"deadline_ms": -1}, "deadline"),
                                        ({"executed": [[float("inf"), 0, 0]]}, "finite"),
                                        ({"samples": [[0, 0, 0]], "weights": [-1]}, "non-negative")])
def test_bad_messages(problem, msg, needle):
    with pytest.raises(InputError, match=needle):
        Replanner(problem, 20, iterations=5).message(msg)


def test_serve_answers_every_line_and_survives_errors():
    lines = '{"executed": []}\nnot json\n{"executed": [[1, 2]]}\n\n{"executed": []}\n'
    r = CliRunner().invoke(app, ["replan", "bunny", "--serve", "-W", "10", "-M", "300", "--iterations", "5"], input=lines)
    assert r.exit_code == 0, r.output
    answers = [json.loads(x) for x in r.stdout.splitlines()]
    assert len(answers) == 4 and "window" in answers[0] and "error" in answers[1] and "error" in answers[2]
    assert "window" in answers[3]


def test_simulate_writes_the_executed_trajectory(tmp_path):
    out = tmp_path / "sim.csv"
    r = CliRunner().invoke(app, ["replan", "bunny", "--simulate", "30", "--execute", "5", "-W", "10", "-M", "300",
                                 "--iterations", "5", "-o", str(out), "--json"])
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    X = np.loadtxt(out, delimiter=",", skiprows=1)
    assert len(X) == 30 and m["windows"] == 6 and m["all_feasible"]
    step = np.linalg.norm(np.diff(X[:, 1:], axis=0), axis=1)
    assert m["steps"] == 30 and np.all(np.isfinite(step))


@pytest.mark.parametrize("args,needle", [([], "--serve or --simulate"), (["--simulate", "10"], "-o"),
                                         (["--serve", "--simulate", "5"], "--serve or --simulate")])
def test_replan_refusals(tmp_path, args, needle):
    r = CliRunner().invoke(app, ["replan", "bunny", *args])
    assert r.exit_code == 2 and needle in r.output
