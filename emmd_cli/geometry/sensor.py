"""The camera sensor model: which surface samples a camera sees, and the seen shares it reports.

A sample is seen when some camera has it within range, inside its cone of view, faces it, and (given the
mesh) no triangle blocks the segment between them (:mod:`emmd_cli.geometry.visibility`). Lengths in the
mesh's units, angles in radians; ``views`` are the cameras' unit optical axes (body z).
"""

from __future__ import annotations

import numpy as np

from emmd_cli.geometry.visibility import as_occluder

DEFAULT_HALF_FOV = 0.6          # radians (about a 69 degree field of view)
DEFAULT_MAX_INCIDENCE = 1.3     # radians (75 degrees) between the surface normal and the view ray
DEFAULT_RANGE_FACTOR = 2.0      # range = 2 x stand-off


def _candidates(S, Nrm, positions, views, max_range, cos_fov, cos_inc):
    """(m, T) pairs that pass the cheap tests (range, cone, facing), and the distances (m, T)."""
    ray = S[:, None, :] - positions[None]            # camera -> sample
    dist = np.linalg.norm(ray, axis=2)
    unit = ray / np.maximum(dist, 1e-300)[..., None]
    in_fov = np.einsum("mtk,tk->mt", unit, views) >= cos_fov
    facing = -np.einsum("mtk,mk->mt", unit, Nrm) >= cos_inc
    return (dist <= max_range) & in_fov & facing, dist


def _unblocked(occ, S, Nrm, positions, ok, dist) -> np.ndarray:
    """Boolean (m,): some candidate camera of each sample has a clear line of sight. Nearest
    candidates first, 1, 2, 4, ... more per round, and a sample leaves once one is clear, so the
    rays cast are at most the candidate pairs and usually far fewer."""
    seen = np.zeros(len(S), dtype=bool)
    counts = ok.sum(axis=1)
    alive = np.flatnonzero(counts)
    if len(alive) == 0:
        return seen
    order = np.argsort(np.where(ok[alive], dist[alive], np.inf), axis=1, kind="stable")
    cnt = counts[alive]
    rows = np.arange(len(alive))
    start, k = 0, 1
    while len(rows):
        take = np.minimum(cnt[rows] - start, k)            # >= 1 for every row still here
        r = np.repeat(rows, take)
        c = order[r, start + (np.arange(len(r)) - np.repeat(np.cumsum(take) - take, take))]
        s = alive[r]
        vis = occ.visible_from_surface(S[s], Nrm[s], positions[c])
        hit = np.zeros(len(alive), dtype=bool)
        hit[r[vis]] = True
        seen[alive[hit]] = True
        start += k
        k *= 2
        rows = rows[~hit[rows] & (cnt[rows] > start)]
    return seen


def camera_visibility(surface: np.ndarray, normals: np.ndarray, positions: np.ndarray, views: np.ndarray,
                      max_range: float, half_fov: float = DEFAULT_HALF_FOV,
                      max_incidence: float = DEFAULT_MAX_INCIDENCE, mesh=None, engine: str = "auto",
                      chunk: int = 4096) -> tuple[np.ndarray, np.ndarray | None]:
    """Boolean (M,) seen without occlusion, and seen with it (None without ``mesh``): see :func:`camera_seen`."""
    surface, normals = np.asarray(surface, dtype=float), np.asarray(normals, dtype=float)
    positions, views = np.asarray(positions, dtype=float), np.asarray(views, dtype=float)
    occ = as_occluder(mesh, engine)
    free = np.zeros(len(surface), dtype=bool)
    seen = None if occ is None else np.zeros(len(surface), dtype=bool)
    cos_fov, cos_inc = np.cos(half_fov), np.cos(max_incidence)
    for i in range(0, len(surface), chunk):
        S, Nrm = surface[i:i + chunk], normals[i:i + chunk]
        ok, dist = _candidates(S, Nrm, positions, views, max_range, cos_fov, cos_inc)
        free[i:i + chunk] = ok.any(axis=1)
        if occ is not None:
            seen[i:i + chunk] = _unblocked(occ, S, Nrm, positions, ok, dist)
    return free, seen


def camera_seen(surface: np.ndarray, normals: np.ndarray, positions: np.ndarray, views: np.ndarray,
                max_range: float, half_fov: float = DEFAULT_HALF_FOV,
                max_incidence: float = DEFAULT_MAX_INCIDENCE, chunk: int = 4096, mesh=None,
                engine: str = "auto") -> np.ndarray:
    """Boolean (M,): a surface sample is seen when some camera has it within ``max_range``, inside its
    cone of half-angle ``half_fov`` about the view direction, faces it (the angle between the
    sample's normal and the ray back to the camera is at most ``max_incidence``) and, given
    ``mesh = (vertices, faces)`` (or an :class:`emmd_cli.geometry.visibility.Occluder`, built once for many
    calls), nothing of the mesh blocks the segment from the sample (moved 1e-6 x the mesh extent off
    the surface along its normal) to that camera: occlusion, by the ray engine ``engine`` of
    :mod:`emmd_cli.geometry.visibility`. Without ``mesh``, no occlusion."""
    free, seen = camera_visibility(surface, normals, positions, views, max_range, half_fov, max_incidence,
                                   mesh=mesh, engine=engine, chunk=chunk)
    return free if seen is None else seen


def camera_metrics(surface, normals, weights, positions, views, max_range: float, mesh=None, **kw) -> dict:
    """Seen share of surface area (samples are area-uniform) and of utility, with the sensor model used.
    Given ``mesh = (vertices, faces)`` the shares count occlusion and the ``*_unoccluded`` ones do
    not (the same without a mesh, and then ``sensor.occlusion`` is False)."""
    free, seen = camera_visibility(surface, normals, positions, views, max_range, mesh=mesh, **kw)
    return seen_shares(free, seen, weights, sensor_model(max_range, kw.get("half_fov", DEFAULT_HALF_FOV),
                                                         kw.get("max_incidence", DEFAULT_MAX_INCIDENCE),
                                                         seen is not None))


def seen_shares(free: np.ndarray, seen: np.ndarray | None, weights: np.ndarray, sensor: dict) -> dict:
    """The seen shares of area and utility of :func:`camera_visibility`'s masks (``seen`` None: no
    occlusion, the unoccluded mask counts), and the ``sensor`` model behind them."""
    seen = free if seen is None else seen
    weights = np.asarray(weights, dtype=float)

    def utility(mask):
        return float(weights[mask].sum() / weights.sum())

    return {"seen_area_share": float(seen.mean()), "seen_utility_share": utility(seen),
            "seen_area_share_unoccluded": float(free.mean()), "seen_utility_share_unoccluded": utility(free),
            "sensor": sensor}


def sensor_model(max_range: float, half_fov: float = DEFAULT_HALF_FOV, max_incidence: float = DEFAULT_MAX_INCIDENCE,
                 occlusion: bool = False) -> dict:
    """The camera model behind a seen share, as the metrics report it."""
    return {"range": float(max_range), "half_fov": float(half_fov), "max_incidence": float(max_incidence),
            "occlusion": bool(occlusion)}
