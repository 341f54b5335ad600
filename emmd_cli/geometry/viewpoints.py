"""Occlusion-aware camera targets: a viewpoint for each surface sample from which it can be seen.

A camera robot's target for surface sample s (unit outward normal n, stand-off d) is the viewpoint
s + d n looking along -n. On lattices (trusses, frames) that viewpoint is often useless: it lies
inside another member or closer than the clearance to one (no camera may go there), or another
member blocks the segment from it to s (a camera there would not see s). :func:`viewpoints` keeps
the normal viewpoint where it is usable and sees s, and otherwise tries candidate viewpoints
s + d u at the same stand-off, u tilted from n by each of TILTS (radians) at AZIMUTHS evenly spaced
azimuths about a fixed perpendicular of n (no randomness: the same samples give the same
viewpoints, in any units). A viewpoint is usable when its exact signed distance to the surface
(triangles and winding numbers, :class:`emmd_cli.geometry.proximity.MeshQuery`) is at least the clearance
(so at zero clearance: outside every body), and it sees s when the segment from s (moved off its
own triangle) to it crosses no triangle (:meth:`emmd_cli.geometry.visibility.Occluder.visible_from_surface`).
The smallest tilt with a usable candidate that sees s wins, and among its azimuths the one farthest
from the surface. The target then looks from there at s (view direction -u). Samples that no
candidate sees are hidden: the drone gives them zero weight (:mod:`emmd_cli.pipelines.drone`).

The largest tilt, 0.9 rad, stays below the sensor's largest incidence (``sensor.DEFAULT_MAX_INCIDENCE``,
1.3 rad), so that a camera near the target, not exactly at it, still sees s at an angle it accepts.
Cost: one signed distance and at most one ray per sample and candidate (about 0.1 to 0.4 s for
2,000 samples of the truss bridge). Lengths in domain units, angles in radians. Without a mesh
(samples only) nothing occludes and nothing is inside: only the distances to the samples decide.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emmd_cli.geometry.sensor import DEFAULT_MAX_INCIDENCE
from emmd_cli.geometry.visibility import Occluder

TILTS = (0.3, 0.6, 0.9)  # radians from the normal, tried in this order (all below DEFAULT_MAX_INCIDENCE)
AZIMUTHS = 8             # candidate directions per tilt


@dataclass(frozen=True)
class Viewpoints:
    """Targets (M, 3) and unit view directions (M, 3) in domain units; ``usable`` (M,): the sample has a
    usable visible viewpoint (its target); ``moved`` (M,): that viewpoint is not the normal one;
    ``blocked`` (M,): the normal viewpoint was usable but did not see the sample."""

    targets: np.ndarray
    views: np.ndarray
    usable: np.ndarray
    moved: np.ndarray
    blocked: np.ndarray

    @property
    def hidden(self) -> np.ndarray:
        return ~self.usable

    def report(self) -> dict:
        return {"targets_reoriented": int(self.moved.sum()), "targets_hidden": int(self.hidden.sum()),
                "targets_blocked": int(self.blocked.sum())}


def perpendiculars(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (M, 3) each that complete the unit ``normals`` (M, 3) to a right-handed frame
    (a fixed rule: world x crossed in, or world y near x)."""
    ref = np.where(np.abs(normals[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    e1 = np.cross(normals, ref)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return e1, np.cross(normals, e1)


def viewpoints(surface: np.ndarray, normals: np.ndarray, standoff: float, clearance: float, query,
               occluder: Occluder | None, tol: float = 0.0, tilts=TILTS, azimuths: int = AZIMUTHS,
               admits=None) -> Viewpoints:
    """The target viewpoints of ``surface`` samples (M, 3) with unit ``normals`` (M, 3) at ``standoff``
    (a length), kept at least ``clearance`` (a length) times (1 + ``tol``) from the surface by the exact
    ``query`` (:class:`~emmd_cli.geometry.proximity.MeshQuery` or ``SampleQuery``), seen through ``occluder``
    (None: nothing occludes), and admitted by ``admits(positions, views) -> bool`` (n,) when given (the
    keep-out zones and fence, a gimbal's pitch range). ``tilts`` in radians, each below
    ``DEFAULT_MAX_INCIDENCE``. See the module docstring."""
    if not all(0 < t < DEFAULT_MAX_INCIDENCE for t in tilts):
        raise ValueError(f"tilts must lie in (0, {DEFAULT_MAX_INCIDENCE}) radians, got {tilts}")
    S = np.asarray(surface, dtype=float)
    N = np.asarray(normals, dtype=float)
    floor = clearance * (1.0 + tol)

    def sees(rows, V):
        return np.ones(len(rows), dtype=bool) if occluder is None else occluder.visible_from_surface(S[rows], N[rows], V)

    targets, views = S + standoff * N, -N.copy()
    clear = query.signed(targets)[0] >= floor
    if admits is not None:
        clear &= admits(targets, views)
    ok = clear.copy()
    ok[clear] = sees(np.flatnonzero(clear), targets[clear])
    blocked = clear & ~ok
    moved = np.zeros(len(S), dtype=bool)
    todo = np.flatnonzero(~ok)
    if len(todo):
        e1, e2 = perpendiculars(N[todo])
        phi = 2.0 * np.pi * np.arange(azimuths) / azimuths
        ring = np.cos(phi)[None, :, None] * e1[:, None] + np.sin(phi)[None, :, None] * e2[:, None]  # (k, A, 3)
        left = np.arange(len(todo))          # rows of todo still without a viewpoint
        for tilt in tilts:
            if not len(left):
                break
            U = np.cos(tilt) * N[todo[left], None] + np.sin(tilt) * ring[left]   # (k, A, 3) unit
            V = S[todo[left], None] + standoff * U
            dist = query.signed(V.reshape(-1, 3))[0].reshape(V.shape[:2])
            good = dist >= floor
            if admits is not None:
                good &= admits(V.reshape(-1, 3), -U.reshape(-1, 3)).reshape(good.shape)
            r, a = np.nonzero(good)
            good[r, a] = sees(todo[left[r]], V[r, a])
            found = good.any(axis=1)
            best = np.argmax(np.where(good, dist, -np.inf), axis=1)[found]   # the most room
            rows = todo[left[found]]
            targets[rows] = V[found, best]
            views[rows] = -U[found, best]
            ok[rows] = moved[rows] = True
            left = left[~found]
    return Viewpoints(targets=targets, views=views, usable=ok, moved=moved, blocked=blocked)
