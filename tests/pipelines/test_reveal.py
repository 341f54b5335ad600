"""A world learned as it is seen: hidden utility terms (reveal_radius) left out of the known utility until an
executed state comes within their radius; the replanner then weights them, the clairvoyant plan knew them."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.pipelines.replan import Replanner
from emmd_cli.planner import PlanRequest, build_problem
from emmd_cli.spec import Spec, load_spec
from emmd_cli.utility import hidden, importance_weights, revealed_by

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "hidden_hotspot.yaml"
CENTRE, SIGMA = np.array([0.78, 0.74]), 0.07


def _spec(tmp_path, radius):
    text = EXAMPLE.read_text().replace("reveal_radius: 0.15", f"reveal_radius: {radius}")
    path = tmp_path / f"hidden{radius}.yaml"
    path.write_text(text)
    return str(path)


def test_revealed_by_is_the_distance_to_the_centre_or_the_box(tmp_path):
    box = Spec.model_validate({"utility": [{"type": "region", "lo": [0.0, 0.0], "hi": [0.2, 0.2],
                                            "reveal_radius": 0.1}]}).utility
    terms = load_spec(_spec(tmp_path, 0.15)).utility + box
    assert hidden(terms) == (1, 2)
    rng = np.random.default_rng(0)
    X = rng.random((200, 2))
    d_centre = np.linalg.norm(X - CENTRE, axis=1)
    d_box = np.linalg.norm(np.maximum(np.maximum(-X, X - 0.2), 0.0), axis=1)  # brute distance to [0, 0.2]^2
    for x, dc, db in zip(X, d_centre, d_box):
        expect = {j for j, hit in ((1, dc <= 0.15), (2, db <= 0.1)) if hit}
        assert revealed_by(terms, x[None], 0.0) == expect
    assert revealed_by(terms, np.zeros((0, 2)), 0.0) == frozenset()


def test_unknown_terms_are_left_out_and_nothing_known_is_uniform(tmp_path):
    terms = load_spec(_spec(tmp_path, 0.15)).utility
    X = np.random.default_rng(1).random((500, 2))
    known = importance_weights(terms, X, None, {}, known=frozenset())
    assert np.allclose(known, 1.0 / 500)  # the background only: uniform
    full = importance_weights(terms, X, None, {})
    assert np.allclose(importance_weights(terms, X, None, {}, known={1}), full)
    near = np.linalg.norm(X - CENTRE, axis=1) < 2 * SIGMA
    assert full[near].mean() > 5 * full[~near].mean()
    alone = [terms[1]]  # a hidden term and nothing else: uniform until it is seen
    assert np.allclose(importance_weights(alone, X, None, {}, known=()), 1.0 / 500)


def test_the_replanner_finds_the_hot_spot_and_then_covers_it(tmp_path):
    """From the corner, windows of 20 over a uniform box until a state passes within the radius; after that the
    share of steps near the hot spot is well above what the blind loop (a radius nothing reaches) spends."""
    shares = {}
    for radius in (0.15, 1e-9):
        problem = build_problem(PlanRequest(spec=_spec(tmp_path, radius), horizon=21, samples=600, compress=False))
        r = Replanner(problem, 20, iterations=20)
        flown, window = [], r.plan()
        while len(flown) < 200:
            take = window.states[:10]
            flown.extend(take)
            r.execute(take)
            window = r.plan()
            assert window.feasible
        X = np.asarray(flown)
        near = np.linalg.norm(X - CENTRE, axis=1) < 2 * SIGMA
        if radius == 0.15:
            assert [j for j, _ in r.revealed] == [1] and r.known == {1}
            step = r.revealed[0][1]
            assert np.linalg.norm(X[:step] - CENTRE, axis=1).min() <= 0.15 < np.linalg.norm(X[:step - 10] - CENTRE,
                                                                                            axis=1).min()
            shares["seen"] = near[step + 20:].mean()
        else:
            assert r.revealed == [] and r.known == frozenset()
            shares["blind"] = near[20:].mean()
    assert shares["seen"] > 2.5 * shares["blind"], shares


def test_serve_names_what_was_revealed_and_simulate_lists_it(tmp_path):
    problem = build_problem(PlanRequest(spec=str(EXAMPLE), horizon=11, samples=300, compress=False))
    r = Replanner(problem, 10, iterations=10)
    answer = r.message({"executed": [[0.5, 0.5]]})
    assert "revealed" not in answer
    answer = r.message({"executed": [[0.7, 0.7]]})
    assert answer["revealed"] == [1] and answer["feasible"]
    out = tmp_path / "online.csv"
    res = CliRunner().invoke(app, ["replan", "--spec", str(EXAMPLE), "--simulate", "60", "--execute", "10",
                                   "--window", "20", "--samples", "300", "--iterations", "10", "-o", str(out),
                                   "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert all(set(item) == {"term", "step"} for item in summary["revealed"])


@pytest.mark.parametrize("term,needle", [
    ("{type: cone, direction: [0, 0, 1], half_angle: 0.5, reveal_radius: 0.1}", "reveal_radius"),
    ("{type: gaussian, center: [0.5, 0.5], sigma: 0.1, reveal_radius: -1}", "reveal_radius"),
    ("{type: region, lo: [0, 0], hi: [1, 1], reveal_radius: 0}", "reveal_radius"),
])
def test_bad_reveal_terms(tmp_path, term, needle):
    spec = tmp_path / "bad.yaml"
    spec.write_text(f"domain: {{box: {{lo: [0, 0], hi: [1, 1]}}}}\nutility:\n  - {term}\n")
    res = CliRunner().invoke(app, ["replan", "--spec", str(spec), "--simulate", "5", "-o", str(tmp_path / "o.csv")])
    assert res.exit_code == 2 and needle in res.output


def test_zones_keep_a_changing_world_out_as_well(tmp_path):
    """A keep-out box masks the moving and the hidden terms' weights, not only the weights at t = 0."""
    spec = tmp_path / "zoned.yaml"
    spec.write_text("domain: {box: {lo: [0, 0], hi: [1, 1]}}\nutility:\n  - {type: uniform, weight: 0.1}\n"
                    "  - {type: gaussian, sigma: 0.1, path: [[0.2, 0.5], [0.8, 0.5]], speed: 0.01}\n"
                    "  - {type: gaussian, center: [0.5, 0.5], sigma: 0.1, reveal_radius: 0.1}\n"
                    "keep_out:\n  - box: {lo: [0.4, 0.4], hi: [0.6, 0.6]}\n")
    problem = build_problem(PlanRequest(spec=str(spec), horizon=11, samples=500, compress=False))
    inside = np.all((problem.targets > 0.4) & (problem.targets < 0.6), axis=1)
    assert inside.any()
    for w in (problem.weights, problem.samples.weights_at(30.0), problem.samples.reveals.weights(30.0, {2})):
        assert np.all(w[inside] == 0.0) and w.sum() == pytest.approx(1.0)
