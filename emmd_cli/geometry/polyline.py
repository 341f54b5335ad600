"""Polylines: (n, d) arrays of positions (or (A, n, d) for A agents), lengths in their units."""

from __future__ import annotations

import numpy as np


def length(path: np.ndarray) -> float:
    """Total arc length of one polyline (n, d) or of several (..., n, d)."""
    path = np.asarray(path, dtype=float)
    return float(np.sum(np.linalg.norm(np.diff(path, axis=-2), axis=-1)))


def resample(path: np.ndarray, count: int) -> np.ndarray:
    """``count`` points at equal arc length along a polyline (n, d)."""
    return at_arc(path, np.linspace(0.0, _arcs(path)[-1], count))


def truncate(path: np.ndarray, arc: float) -> np.ndarray:
    """The first ``arc`` of arc length of the polyline ``path``.

    The whole path if it is shorter than ``arc``. Only the first point if ``arc`` <= 0.
    """
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if arc >= s[-1]:
        return path.copy()
    if arc <= 0:
        return path[:1].copy()
    k = int(np.searchsorted(s, arc, side="right"))  # s[k-1] <= arc < s[k]
    f = (arc - s[k - 1]) / seg[k - 1]
    end = path[k - 1] + f * (path[k] - path[k - 1])
    return np.vstack([path[:k], end])


def at_arc(path: np.ndarray, arcs: np.ndarray) -> np.ndarray:
    """Points (m, d) of the polyline ``path`` (n, d) at the arc lengths ``arcs`` (m,), clamped to its ends."""
    s = _arcs(path)
    if s[-1] == 0:
        return np.repeat(path[:1], len(arcs), axis=0)
    return np.stack([np.interp(arcs, s, path[:, k]) for k in range(path.shape[1])], axis=1)


def _arcs(path: np.ndarray) -> np.ndarray:
    """The arc length (n,) of a polyline (n, d) at each of its points, from 0."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
