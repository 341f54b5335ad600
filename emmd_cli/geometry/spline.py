"""The uniform quadratic B-spline in time of a double integrator (:mod:`emmd_cli.robots.double_integrator`):
control points C (A, T + 1, d); step k's piece, for u in [0, 1], is
((1 - u)^2 c_k + (1 + 2u - 2u^2) c_{k+1} + u^2 c_{k+2}) / 2, from knot k to knot k + 1.
"""

from __future__ import annotations

import numpy as np


def curve_weights(u: np.ndarray) -> np.ndarray:
    """Weights (len(u), 3) of control points c_k, c_{k+1}, c_{k+2} at fraction u of step k's piece."""
    return np.stack([0.5 * (1 - u) ** 2, 0.5 * (1 + 2 * u - 2 * u * u), 0.5 * u * u], axis=1)


def from_knots(P: np.ndarray, V: np.ndarray, dt: float) -> np.ndarray:
    """The control points (..., T + 1, d) of knot positions P and velocities V (..., T, d) dt seconds apart:
    c_k = p_k - v_k dt / 2, c_{k+1} = p_k + v_k dt / 2."""
    return np.concatenate([P[..., :1, :] - 0.5 * dt * V[..., :1, :], P + 0.5 * dt * V], axis=-2)


def curve_points(C: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Points (A, T - 1, len(u), d) of every step's piece of the curve of control points C (A, T + 1, d)."""
    B = curve_weights(u)
    return (B[None, None, :, 0, None] * C[:, :-2, None] + B[None, None, :, 1, None] * C[:, 1:-1, None]
            + B[None, None, :, 2, None] * C[:, 2:, None])
