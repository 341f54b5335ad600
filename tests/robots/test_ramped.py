"""The double integrator's initial timing: a trapezoidal profile along the tour, its rests and bounds holding."""

import numpy as np
import pytest

from emmd_cli.geometry import polyline
from emmd_cli.robots.double_integrator import ramp_length, ramped


def _zigzag(n=40, length=30.0):
    x = np.linspace(0.0, 1.0, n)
    P = np.c_[x, 0.1 * np.sin(3 * x)]
    return P * (length / polyline.length(P))


@pytest.mark.parametrize("start, end", [(True, True), (True, False), (False, True), (False, False)])
@pytest.mark.parametrize("length", [5.0, 30.0, 1e3])
def test_ramped_keeps_rests_and_bounds(start, end, length):
    T, speed, accel = 60, 0.6, 0.05
    P = polyline.resample(_zigzag(length=length), T)[None]
    X = ramped(P, speed, accel, start, end, keep_end=False)[0]
    v = np.linalg.norm(np.diff(X, axis=0), axis=1)
    a = np.linalg.norm(np.diff(X, n=2, axis=0), axis=1)
    assert np.all(v <= speed * (1 + 1e-6))
    assert np.all(a <= 2 * accel + 1e-9)  # chords of a curved path: the profile's along-path rate, bent
    covered = min(polyline.length(P[0]), ramp_length(T - 1, speed, accel, int(start) + int(end)))
    assert polyline.length(X) == pytest.approx(covered, rel=0.02)
    if start:
        assert v[0] <= 0.5 * accel + 1e-9
    if end:
        assert v[-1] <= 0.5 * accel + 1e-9
    assert np.allclose(X[0], P[0, 0])


def test_ramped_reaches_a_fixed_end_even_when_too_long():
    T, P = 30, polyline.resample(_zigzag(length=100.0), 30)[None]
    X = ramped(P, 0.5, 0.05, True, True, keep_end=True)[0]
    assert np.allclose(X[-1], P[0, -1]) and np.allclose(X[0], P[0, 0])
    assert np.linalg.norm(X[1] - X[0]) < np.linalg.norm(X[T // 2] - X[T // 2 - 1])  # still from rest
