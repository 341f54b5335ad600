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


@pytest.mark.parametrize("name,iterations", [("box_hotspots.yaml", 30), ("bunny_inspect.yaml", 30),
                                             ("two_agents.yaml", 30), ("obstacles_2d.yaml", 100)])
def test_example_plans(name, iterations):
    """(30 iterations leave the yard's path cut through its wall: the penalty has not grown yet, and 30 steps
    cannot hold the detour around it; exit 3 then, honestly.)"""
    path = next(p for p in EXAMPLES if p.name == name)
    res = plan(PlanRequest(spec=str(path), horizon=30, samples=300, max_iter=iterations))
    assert res.trajectory.states.shape[1] == 30
    assert res.feasible
