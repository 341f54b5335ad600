"""Detours around obstacles: clear by a dense exact check, ends and outside waypoints kept, steps bounded."""

import numpy as np
import pytest

from emmd_cli.geometry import detour, polyline

C = 1.0  # the clearance


def two_balls(X):
    """Distance to two balls of radius 2 at x = -2.6 and x = 2.6: a gap of 1.2 < 2 C between them."""
    X = np.atleast_2d(X)
    return np.minimum(np.linalg.norm(X - [-2.6, 0, 0], axis=1), np.linalg.norm(X - [2.6, 0, 0], axis=1)) - 2.0


def dense_min(path, distance, per=400):
    u = np.linspace(0, 1, per)[:, None]
    return min(distance(a + u * (b - a)).min() for a, b in zip(path[:-1], path[1:]))


def test_clear_segments_never_passes_a_segment_that_dips():
    rng = np.random.default_rng(0)
    A, B = rng.uniform(-6, 6, (400, 3)), rng.uniform(-6, 6, (400, 3))
    ok = detour.clear_segments(A, B, two_balls, C)
    assert ok.any() and (~ok).any()
    for a, b in zip(A[ok], B[ok]):
        assert dense_min(np.stack([a, b]), two_balls) >= C - 1e-9


def test_a_path_through_a_narrow_gap_goes_around():
    a, b = np.array([0.0, 0.0, 4.0]), np.array([0.0, 0.0, -4.0])
    assert not detour.clear_segments(a[None], b[None], two_balls, C)[0]
    path = detour.clear_path(a, b, two_balls, C)
    assert path is not None
    np.testing.assert_array_equal(path[0], a)
    np.testing.assert_array_equal(path[-1], b)
    assert dense_min(path, two_balls) >= C
    assert polyline.length(path) > 8.0


def test_a_clear_straight_line_is_kept():
    a, b = np.array([0.0, 5.0, 0.0]), np.array([0.0, 5.0, 3.0])
    np.testing.assert_array_equal(detour.clear_path(a, b, two_balls, C), np.stack([a, b]))


def test_reroute_keeps_the_ends_and_bounds_every_step():
    T, step = 40, 1.0
    P = np.stack([np.zeros(T), np.zeros(T), np.linspace(12, -12, T)], axis=1)  # 0.62 per step, through the gap
    first, last = 14, 25
    path = detour.clear_path(P[first], P[last], two_balls, C)
    out = detour.reroute(P, first, last, path, step)
    assert out is not None
    assert np.linalg.norm(np.diff(out, axis=0), axis=1).max() <= step
    changed = np.flatnonzero(np.any(out != P, axis=1))
    assert changed.min() > 0 and changed.max() < T - 1  # the path's own ends stay
    assert dense_min(out, two_balls) >= C - 0.05  # resampling cuts the detour's corners a little


def test_reroute_refuses_a_detour_the_path_cannot_hold():
    P = np.stack([np.zeros(5), np.zeros(5), np.linspace(4, -4, 5)], axis=1)
    path = detour.clear_path(P[0], P[-1], two_balls, C)
    assert detour.reroute(P, 0, 4, path, 2.0) is None


@pytest.mark.parametrize("where", [[0.0, 0.0, 0.0], [-2.6, 0.0, 0.0]])
def test_no_path_from_inside_the_clearance(where):
    """An end that does not keep the clearance joins no lattice point: no detour."""
    assert detour.clear_path(np.array(where), np.array([0.0, 0.0, -4.0]), two_balls, C) is None
