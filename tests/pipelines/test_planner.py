"""The planner end to end through the library API: constraints hold, results are deterministic
and do not depend on units."""

import numpy as np
import pytest
import yaml

from emmd_cli.planner import PlanRequest, plan


def _spec(tmp_path, data, name="spec.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return str(p)


def test_box_plan_keeps_bounds_start_and_steps(tmp_path):
    spec = _spec(tmp_path, {"domain": {"box": {"lo": [0, 0], "hi": [2, 1]}},
                            "robot": {"start": [0.1, 0.1], "max_step": 0.08}})
    res = plan(PlanRequest(spec=spec, horizon=60, samples=500, max_iter=150))
    P = res.trajectory.states[0]
    assert res.feasible
    assert np.linalg.norm(P[0] - [0.1, 0.1]) <= 1e-3 * 0.08
    assert np.max(np.linalg.norm(np.diff(P, axis=0), axis=1)) <= 0.08 * (1 + 1e-3)
    assert P.min() >= -1e-3 * 0.08 and P[:, 0].max() <= 2 + 1e-3 * 0.08 and P[:, 1].max() <= 1 + 1e-3 * 0.08


def test_same_seed_same_plan_and_units_do_not_matter(tmp_path):
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(400, 2))
    for name, scale in (("m.csv", 1.0), ("mm.csv", 1000.0)):
        np.savetxt(tmp_path / name, pts * scale, delimiter=",", header="x,y", comments="")
    a = plan(PlanRequest(input=str(tmp_path / "m.csv"), horizon=40, max_iter=80, seed=3, restarts=1))
    b = plan(PlanRequest(input=str(tmp_path / "m.csv"), horizon=40, max_iter=80, seed=3, restarts=1))
    c = plan(PlanRequest(input=str(tmp_path / "mm.csv"), horizon=40, max_iter=80, seed=3, restarts=1))
    assert np.array_equal(a.trajectory.states, b.trajectory.states)
    assert c.problem.sigma == pytest.approx(1000 * a.problem.sigma, rel=1e-9)
    # the same plan up to rounding: x1000 is not exact in binary, and 80 iterations of a non-convex
    # solve amplify the last bits (to about 3e-3 sigma here, against steps of 2 sigma; a line search's
    # accept-or-not at the edge of its conditions differs after 20-40 iterations) ...
    assert np.allclose(c.trajectory.states / 1000.0, a.trajectory.states, atol=1e-2 * a.problem.sigma)
    assert c.metrics["mmd2"] == pytest.approx(a.metrics["mmd2"], rel=1e-3)
    # ... while every step before that is the same step (no unit enters the solver: it works in internal
    # coordinates (x - centre) / sigma)
    a20 = plan(PlanRequest(input=str(tmp_path / "m.csv"), horizon=40, max_iter=20, seed=3, restarts=1))
    c20 = plan(PlanRequest(input=str(tmp_path / "mm.csv"), horizon=40, max_iter=20, seed=3, restarts=1))
    assert np.allclose(c20.trajectory.states / 1000.0, a20.trajectory.states, atol=1e-9 * a.problem.sigma)


def test_optimization_improves_on_the_initial_tour(tmp_path):
    spec = _spec(tmp_path, {"domain": {"box": {"lo": [0, 0], "hi": [1, 1]}},
                            "utility": [{"type": "gaussian", "center": [0.3, 0.3], "sigma": 0.1, "weight": 5}]})
    short = plan(PlanRequest(spec=spec, horizon=50, samples=600, max_iter=1))
    full = plan(PlanRequest(spec=spec, horizon=50, samples=600, max_iter=150))
    assert full.metrics["mmd2"] < 0.7 * short.metrics["mmd2"]


def test_agents_share_one_time_average(tmp_path):
    spec = _spec(tmp_path, {"domain": {"box": {"lo": [0, 0], "hi": [1, 1]}}})
    res = plan(PlanRequest(spec=spec, horizon=30, samples=400, agents=3, max_iter=100))
    assert res.trajectory.states.shape == (3, 30, 2)
    assert res.feasible


def test_the_time_limit_starts_after_the_kernels_are_loaded(tmp_path, monkeypatch):
    """Compiling the kernels into a fresh cache can take minutes on a slow machine; it is start-up, so a
    plan's time limit counts from after it. Here loading the point robot's kernels moves the solver's clock
    (time.monotonic) on by an hour, against a limit of 60 s: the plan still runs its iterations."""
    import time

    import emmd_cli.kernels.warmup as warmup

    spec = _spec(tmp_path, {"domain": {"box": {"lo": [0, 0], "hi": [1, 1]}}})
    request = PlanRequest(spec=spec, horizon=20, samples=200, max_iter=30, time_limit=60.0)
    real, skipped = time.monotonic, [0.0]
    load_rbf = warmup.FAMILIES["rbf"]

    def slow():
        skipped[0] += 3600.0
        load_rbf()

    monkeypatch.setattr(time, "monotonic", lambda: real() + skipped[0])
    monkeypatch.setitem(warmup.FAMILIES, "rbf", slow)
    monkeypatch.setattr(warmup, "_LOADED", set())  # as in a fresh process
    res = plan(request)
    assert skipped[0] == 3600.0  # loaded once: before the clock started, not again inside the pipeline
    assert res.metrics["stop_reason"] != "time limit" and res.metrics["iterations"] > 0
