"""Boxes of more than three dimensions end to end: spec, plan, CSV/NPZ columns x1..xd, evaluate, preview."""

import json

import numpy as np
import pytest
import yaml

from emmd_cli.pipelines.types import PlanRequest
from emmd_cli.sampling import build_samples

from cli_run import run_recording_warnings


@pytest.mark.parametrize("dim", [5, 12])
def test_plan_and_evaluate_in_d_dimensions(tmp_path, dim):
    spec = tmp_path / "box.yaml"
    spec.write_text(f"domain:\n  box: {{lo: {[0] * dim}, hi: {[1] * dim}}}\n")
    out = tmp_path / "p.csv"
    res = run_recording_warnings("plan", "--spec", spec, "--horizon", "40", "--samples", "500", "--max-iter", "40",
                                 "-o", out, "--json", "--preview", tmp_path / "p.png")
    assert res.exit_code == 0, res.stderr
    m = json.loads(res.stdout)
    assert m["feasible"] and np.isfinite(m["mmd2"]) and m["mmd2"] >= 0
    header = out.read_text().splitlines()[0].split(",")
    assert header == ["t", *(f"x{i}" for i in range(1, dim + 1))]
    P = np.loadtxt(out, delimiter=",", skiprows=1)[:, 1:]
    slack = 1e-3 * m["max_step_bound"]  # the verdict's tolerance: 10^-3 of the step bound
    assert P.shape == (40, dim) and np.all((P >= -slack) & (P <= 1 + slack))  # inside the box bounds
    assert np.max(np.linalg.norm(np.diff(P, axis=0), axis=1)) <= m["max_step_bound"] * (1 + 1e-3)
    assert (tmp_path / "p.png").stat().st_size > 1000
    ev = run_recording_warnings("evaluate", out, "--spec", spec, "--count", "500", "--bandwidth", m["bandwidth"],
                                "--json")
    assert ev.exit_code == 0, ev.stderr
    assert json.loads(ev.stdout)["mmd2"] == pytest.approx(m["mmd2"], rel=1e-9)


def test_box_dimension_limits(tmp_path):
    for dim in (1, 101):
        spec = tmp_path / f"b{dim}.yaml"
        spec.write_text(f"domain:\n  box: {{lo: {[0] * dim}, hi: {[1] * dim}}}\n")
        res = run_recording_warnings("plan", "--spec", spec, "--horizon", "5", "-o", tmp_path / "x.csv")
        assert res.exit_code == 2 and "error:" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.heavy
def test_gaussian_utility_in_d_dimensions(tmp_path):
    """A Gaussian utility centred in a 6-D box: the plan spends its time near the centre; a centre with
    the wrong number of coordinates is a clear error."""
    spec = tmp_path / "g.yaml"
    centre = [0.25] * 6
    spec.write_text(f"domain:\n  box: {{lo: {[0] * 6}, hi: {[1] * 6}}}\n"
                    f"utility:\n  - {{type: gaussian, center: {centre}, sigma: 0.1}}\n")
    out = tmp_path / "g.csv"
    res = run_recording_warnings("plan", "--spec", spec, "--horizon", "30", "--samples", "800", "-o", out, "--json")
    assert res.exit_code == 0, res.stderr
    P = np.loadtxt(out, delimiter=",", skiprows=1)[:, 1:]
    assert np.median(np.linalg.norm(P - centre, axis=1)) < 0.5 * np.median(np.linalg.norm(P - 0.75, axis=1))
    spec.write_text(f"domain:\n  box: {{lo: {[0] * 6}, hi: {[1] * 6}}}\n"
                    "utility:\n  - {type: gaussian, center: [0.2, 0.2, 0.2, 0.2], sigma: 0.1}\n")
    res = run_recording_warnings("plan", "--spec", spec, "--horizon", "5", "-o", out)
    assert res.exit_code == 2 and "4 coordinates but the domain is 6-D" in res.stderr


@pytest.mark.parametrize("dim", [2, 20])
def test_gaussian_utility_samples_represent_it(tmp_path, dim):
    """Box samples of a Gaussian utility are drawn from it (mixed with uniform ones) and reweighted by the
    sampler's density: the weighted samples have the utility's mean and per-component mass, and an
    effective sample size near M, where uniform samples alone would have a handful (20-D)."""
    spec = {"domain": {"box": {"lo": [0] * dim, "hi": [1] * dim}},
            "utility": [{"type": "gaussian", "center": [0.3] * dim, "sigma": 0.08, "weight": 1.0},
                        {"type": "gaussian", "center": [0.7] * dim, "sigma": 0.08, "weight": 3.0}],
            "sampling": {"count": 4000}}
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(spec))
    ss = build_samples(PlanRequest(spec=str(path)))
    X, w = ss.targets, ss.weights
    ess = 1.0 / np.sum(w**2)
    assert ess > 0.5 * len(X)
    near_second = np.linalg.norm(X - 0.7, axis=1) < np.linalg.norm(X - 0.3, axis=1)
    assert w[near_second].sum() == pytest.approx(0.75, abs=0.03)          # the weights 1 : 3
    assert np.sum(w[:, None] * X, axis=0) == pytest.approx(np.full(dim, 0.6), abs=0.02)
