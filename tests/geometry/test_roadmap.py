"""Initial tours on a roadmap: as many spread stops as fit the budget, never a path standing still."""

import numpy as np
import pytest

from emmd_cli.geometry import polyline
from emmd_cli.geometry.roadmap import Roadmap
from emmd_cli.initial import initial_paths, most_that_fit, roadmap_paths


@pytest.mark.parametrize("budget, expect", [(37.5, 37), (0.5, 2), (1e9, 90)])
def test_most_that_fit_finds_the_largest_fitting_count(budget, expect):
    seen = []

    def tour_of(k):
        seen.append(k)
        return k, float(k)

    assert most_that_fit(tour_of, 2, 90, budget) == expect
    assert len(seen) <= 9  # bisection, not a scan


def test_roadmap_tour_far_beyond_the_budget_still_moves():
    """A ring of stops whose full tour is ~10x the budget: the old rule shrank k by (budget / length)^2 to one
    stop, a path standing still at one point; now the path runs through as many stops as fit, cut at the
    budget."""
    free = Roadmap(np.zeros(2), np.full(2, 10.0), lambda X: np.full(len(X), 1e9), 0.1, 0.25)
    a = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    ring = 5 + 4 * np.c_[np.cos(a), np.sin(a)]
    budget = 2.5
    paths = roadmap_paths(ring, np.ones(len(ring)), 1, 20, budget, np.random.default_rng(0), None, None, free)
    length = polyline.length(paths[0])
    assert 0.5 * budget < length <= budget + 1e-9
    assert len(np.unique(paths[0].round(6), axis=0)) == 20


def test_a_fleet_tour_far_beyond_the_budget_still_moves_every_agent():
    """Three agents without starts on a ring whose tour is far beyond their budget: the tour kept a stop per
    agent, so each agent stood still at its stop; now each gets two at least."""
    a = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    ring = 5 + 4 * np.c_[np.cos(a), np.sin(a)]
    paths = initial_paths(ring, np.ones(len(ring)), 3, 20, 0.01, np.random.default_rng(0))
    assert all(polyline.length(P) > 0 for P in paths)
