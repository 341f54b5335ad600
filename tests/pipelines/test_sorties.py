"""The sortie split against brute force over every split of small plans; transits resampled at top speed;
a blocked straight transit replaced by a detour that the exact tests pass."""

import itertools

import numpy as np
import pytest

from emmd_cli.errors import InputError
from emmd_cli.geometry.airspace import Airspace
from emmd_cli.geometry.zones import Box
from emmd_cli.pipelines.sorties import UNREACHABLE, Transits, flight_seconds, resample, split


def brute_force(T, limit, steps):
    """The least total transit over every choice of turn-back waypoints (each sortie first..last)."""
    best = None
    for k in range(T - 1):
        for cuts in itertools.combinations(range(1, T - 1), k):
            ends = [0, *cuts, T - 1]
            pairs = list(zip(ends[:-1], ends[1:]))
            if all(steps[i] < UNREACHABLE and steps[j] < UNREACHABLE and steps[i] + (j - i) + steps[j] <= limit
                   for i, j in pairs):
                total = sum(steps[i] + steps[j] for i, j in pairs)
                best = total if best is None else min(best, total)
    return best


@pytest.mark.parametrize("seed", range(12))
def test_split_is_the_least_transit_split(seed):
    rng = np.random.default_rng(seed)
    T = int(rng.integers(3, 10))
    steps = rng.integers(1, 6, size=T)
    steps[rng.random(T) < 0.2] = UNREACHABLE
    steps[[0, -1]] = rng.integers(1, 6, size=2)
    limit = int(rng.integers(4, 16))
    want = brute_force(T, limit, steps)
    if want is None:
        with pytest.raises(InputError, match="least budget|move --home"):
            split(T, 1.0, limit, steps)
        return
    pairs = split(T, 1.0, limit, steps)
    assert pairs[0][0] == 0 and pairs[-1][1] == T - 1 and all(a[1] == b[0] for a, b in zip(pairs, pairs[1:]))
    assert all(steps[i] + (j - i) + steps[j] <= limit for i, j in pairs)
    assert sum(steps[i] + steps[j] for i, j in pairs) == want


def test_resample_keeps_speed_and_climb():
    path = np.array([[0.0, 0.0, 0.0], [30.0, 0.0, 0.0], [30.0, 0.0, 40.0]])
    speed, climb, dt = 10.0, 4.0, 1.0
    total = flight_seconds(path, speed, climb).sum()
    assert total == pytest.approx(3.0 + 10.0)
    steps = int(np.ceil(total / dt))
    X = np.vstack([path[:1], resample(path, steps, speed, climb), path[-1:]])
    D = np.diff(X, axis=0)
    assert len(D) == steps
    assert np.all(np.linalg.norm(D[:, :2], axis=1) <= speed * dt * (1 + 1e-12))
    assert np.all(np.abs(D[:, 2]) <= climb * dt * (1 + 1e-12))


def test_a_blocked_transit_goes_around():
    wall = Airspace(zones=(Box(np.array([4.0, -5.0]), np.array([6.0, 5.0])),))
    t = Transits(np.array([0.0, 0.0]), airspace=wall, margin=0.2)
    path = t.path(np.array([10.0, 0.0]))
    assert path is not None and len(path) > 2 and t.clear(path)
    assert not t.clear(np.array([[0.0, 0.0], [10.0, 0.0]]))
    assert t.path(np.array([2.0, 1.0])).shape == (2, 2)  # in sight: straight
