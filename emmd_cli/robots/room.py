"""The room constraint that robots share: keep-out zones and the fence along whole segments.

``room(X) -> (r, grad)`` is the signed room of :class:`emmd_cli.geometry.airspace.Airspace` in the robot's
internal units (positive outside the zones and inside the fence; 1-Lipschitz). It is taken at ROOM_POINTS
points u_k = k / 8 of every segment; the points are at most l / 8 apart on a segment no longer than the
step bound l, so keeping ROOM_MARGIN steps of room at each (l / 16 and a little) keeps the whole segment
clear.
"""

from __future__ import annotations

import numpy as np

ROOM_POINTS = 9
ROOM_U = np.linspace(0.0, 1.0, ROOM_POINTS)
ROOM_MARGIN = 1.0 / 16 + 2e-3  # room kept at the points of a segment, in step bounds
BARRIER_DEPTH = 0.5            # a segment deeper than this many room margins in a zone counts for the zone barrier


def room_on_segments(room, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The room (..., T - 1, K) at the ROOM_POINTS points of every segment of the paths X (..., T, d), and its
    gradient there (..., T - 1, K, d)."""
    on = X[..., :-1, None, :] + ROOM_U[:, None] * np.diff(X, axis=-2)[..., None, :]
    r, g = room(on.reshape(-1, X.shape[-1]))
    return r.reshape(on.shape[:-1]), g.reshape(on.shape)


def add_room_gradient(out: np.ndarray, g: np.ndarray) -> None:
    """Add gradients g (..., T - 1, K, d) taken at the segments' points to their end points in out (..., T, d)."""
    out[..., :-1, :] += np.einsum("...kd,k->...d", g, 1.0 - ROOM_U)
    out[..., 1:, :] += np.einsum("...kd,k->...d", g, ROOM_U)
