"""Metrics of a trajectory against weighted samples (also behind ``emmd evaluate``).

- ``mmd2``: MMD^2 = E-MMD + constant, RBF bandwidth ``sigma`` (a length);
- ``emmd``: the E-MMD objective (MMD^2 without the sample-sample constant);
- ``coverage``: weighted share of samples within ``radius`` of the path (distance
  to the polyline of each agent; default radius = sigma);
- ``length``: total path length over all agents; ``max_step``: the longest step;
- ``max_violation``: given by the planner (steps, start, end, bounds, in units of
  the step bound).
Lengths are in domain units.
"""

from __future__ import annotations

import numpy as np

from emmd_cli import polyline
from emmd_cli.objective import EMMD


def max_step(paths: np.ndarray) -> float:
    if paths.shape[1] < 2:
        return 0.0
    return float(np.max(np.linalg.norm(np.diff(paths, axis=1), axis=2)))


def distance_to_paths(samples: np.ndarray, paths: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """Distance (M,) from each sample to the nearest segment of any (A, T, d) path."""
    segs_a = paths[:, :-1].reshape(-1, paths.shape[2])
    segs_b = paths[:, 1:].reshape(-1, paths.shape[2])
    if len(segs_a) == 0:
        segs_a = segs_b = paths.reshape(-1, paths.shape[2])
    ab = segs_b - segs_a
    ab2 = np.maximum(np.sum(ab * ab, axis=1), 1e-300)
    out = np.empty(len(samples))
    for i in range(0, len(samples), chunk):
        S = samples[i:i + chunk]
        ap = S[:, None, :] - segs_a[None]
        t = np.clip(np.sum(ap * ab[None], axis=2) / ab2, 0.0, 1.0)
        d = ap - t[..., None] * ab[None]
        out[i:i + chunk] = np.sqrt(np.min(np.sum(d * d, axis=2), axis=1))
    return out


def coverage(samples: np.ndarray, weights: np.ndarray, paths: np.ndarray, radius: float) -> float:
    """Weighted share of samples within ``radius`` of the paths."""
    return float(np.sum(weights[distance_to_paths(samples, paths) <= radius]) / np.sum(weights))


def mmd2(samples: np.ndarray, weights: np.ndarray, paths: np.ndarray, sigma: float) -> tuple[float, float]:
    """(MMD^2, E-MMD) of the time average of all agents' points."""
    obj = EMMD(samples, weights, sigma)
    X = paths.reshape(-1, paths.shape[2])
    e = obj.value(X)
    return e + obj.constant, e


def trajectory_metrics(samples, weights, paths, sigma: float, radius: float | None = None) -> dict:
    """All metrics as a JSON-ready dict (``radius`` defaults to sigma)."""
    radius = sigma if radius is None else radius
    m2, e = mmd2(samples, weights, paths, sigma)
    return {
        "mmd2": float(m2),
        "emmd": float(e),
        "coverage": coverage(samples, weights, paths, radius),
        "coverage_radius": float(radius),
        "length": polyline.length(paths),
        "max_step": max_step(paths),
    }


# --- cameras (drone) ---------------------------------------------------------------------------------
DEFAULT_HALF_FOV = 0.6          # radians (about a 69 degree field of view)
DEFAULT_MAX_INCIDENCE = 1.3     # radians (75 degrees) between the surface normal and the view ray
DEFAULT_RANGE_FACTOR = 2.0      # range = 2 x stand-off


def camera_seen(surface: np.ndarray, normals: np.ndarray, positions: np.ndarray, views: np.ndarray,
                max_range: float, half_fov: float = DEFAULT_HALF_FOV,
                max_incidence: float = DEFAULT_MAX_INCIDENCE, chunk: int = 4096) -> np.ndarray:
    """Boolean (M,): a surface sample is seen when some camera has it within ``max_range``, inside its
    cone of half-angle ``half_fov`` about the view direction, and faces it (the angle between the
    sample's normal and the ray back to the camera is at most ``max_incidence``). No occlusion."""
    seen = np.zeros(len(surface), dtype=bool)
    cos_fov, cos_inc = np.cos(half_fov), np.cos(max_incidence)
    for i in range(0, len(surface), chunk):
        S, Nrm = surface[i:i + chunk], normals[i:i + chunk]
        ray = S[:, None, :] - positions[None]            # camera -> sample
        dist = np.linalg.norm(ray, axis=2)
        unit = ray / np.maximum(dist, 1e-300)[..., None]
        in_fov = np.einsum("mtk,tk->mt", unit, views) >= cos_fov
        facing = -np.einsum("mtk,mk->mt", unit, Nrm) >= cos_inc
        seen[i:i + chunk] = np.any((dist <= max_range) & in_fov & facing, axis=1)
    return seen


def camera_metrics(surface, normals, weights, positions, views, max_range: float, **kw) -> dict:
    """Seen share of surface area (samples are area-uniform) and of utility, with the sensor model used."""
    seen = camera_seen(surface, normals, positions, views, max_range, **kw)
    return {"seen_area_share": float(seen.mean()), "seen_utility_share": float(weights[seen].sum() / weights.sum()),
            "sensor": {"range": float(max_range), "half_fov": float(kw.get("half_fov", DEFAULT_HALF_FOV)),
                       "max_incidence": float(kw.get("max_incidence", DEFAULT_MAX_INCIDENCE)), "occlusion": False}}
