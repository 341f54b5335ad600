"""Every shipped example spec is valid; the self-contained ones plan (tiny budgets)."""

from pathlib import Path

import pytest

from emmd_cli.planner import PlanRequest, plan
from emmd_cli.spec import load_spec

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.yaml"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_parses(path):
    spec = load_spec(str(path))
    assert spec.domain is not None


@pytest.mark.parametrize("name", ["box_hotspots.yaml", "bunny_inspect.yaml", "two_agents.yaml", "obstacles_2d.yaml"])
def test_example_plans(name):
    path = next(p for p in EXAMPLES if p.name == name)
    res = plan(PlanRequest(spec=str(path), horizon=30, samples=300, max_iter=30))
    assert res.trajectory.states.shape[1] == 30
    assert res.feasible
