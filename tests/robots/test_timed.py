"""The double integrator's initial timing along a tour: its rests, speed and acceleration bounds holding,
corners taken slowly, and the cut or the fixed end."""

import numpy as np
import pytest

from emmd_cli.geometry import polyline
from emmd_cli.robots.double_integrator import timed, timed_length


def _bent(length, corner):
    """A path of the given length: straight, or with a right-angle corner halfway."""
    P = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 0.5]]) if corner else np.array([[0.0, 0.0], [1.0, 0.0]])
    return polyline.resample(P * (length / polyline.length(P)), 50)


def _accelerations(X):
    return np.linalg.norm(np.diff(X, n=2, axis=0), axis=1)


@pytest.mark.parametrize("corner", [False, True])
@pytest.mark.parametrize("start, end", [(True, True), (True, False), (False, True), (False, False)])
@pytest.mark.parametrize("length", [2.0, 20.0, 1e3])
def test_timed_keeps_rests_and_bounds(corner, start, end, length):
    speed, accel = 0.6, 0.05
    P = _bent(length, corner)[None]
    T = P.shape[1]
    X = timed(P, speed, accel, start, end, keep_end=False)[0]
    v = np.linalg.norm(np.diff(X, axis=0), axis=1)
    assert np.all(v <= speed * (1 + 1e-6))
    assert np.all(_accelerations(X) <= 1.3 * accel)  # the profile's bound, sampled at whole steps
    if start:
        assert v[0] <= accel
    if end and length <= 2.0:  # the whole path fits: it ends at rest at its end
        assert v[-1] <= accel and np.allclose(X[-1], P[0, -1])
    assert np.allclose(X[0], P[0, 0])
    if not corner:  # a straight path covers what the trapezoid covers, or all of it
        cover = min(length, timed_length(T - 1, speed, accel, start, end))
        assert polyline.length(X) == pytest.approx(cover, rel=0.05)


def test_a_corner_is_taken_slowly():
    speed, accel = 0.6, 0.05
    X = timed(_bent(20.0, True)[None], speed, accel, True, True, keep_end=False)[0]
    v = np.linalg.norm(np.diff(X, axis=0), axis=1)
    at_corner = np.argmin(np.linalg.norm(X - [10.0, 0.0], axis=1))
    assert v[at_corner] < 0.5 * v.max()


def test_a_fixed_end_is_reached_even_when_the_path_is_too_long():
    P = _bent(100.0, True)[None]
    X = timed(P, 0.5, 0.05, True, True, keep_end=True)[0]
    assert np.allclose(X[-1], P[0, -1]) and np.allclose(X[0], P[0, 0])
    assert np.linalg.norm(X[1] - X[0]) < np.linalg.norm(X[len(X) // 4] - X[len(X) // 4 - 1])  # from rest
