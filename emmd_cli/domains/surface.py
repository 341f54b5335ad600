"""Triangle surfaces as arrays (no trimesh): the mesh file suffixes, face areas, area-weighted sampling and
the per-vertex fields of a PLY. Lengths in the mesh's units."""

from __future__ import annotations

import numpy as np

MESH_SUFFIXES = {".stl", ".obj", ".ply", ".off", ".glb", ".gltf"}


def vertex_fields(geom, count: int) -> dict[str, np.ndarray]:
    """Scalar per-vertex PLY properties (colour channels, quality, ...) other than positions and normals."""
    raw = (geom.metadata or {}).get("_ply_raw", {}).get("vertex", {}).get("data", {})
    out = {}
    if isinstance(raw, dict):
        for name, vals in raw.items():
            arr = np.asarray(vals)
            if name not in ("x", "y", "z", "nx", "ny", "nz") and arr.size == count and arr.dtype.kind in "fiub":
                out[name] = arr.reshape(-1).astype(float)
    return out


def face_areas(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)


def surface_sampler(v: np.ndarray, f: np.ndarray, vertex_fields: dict[str, np.ndarray] | None = None):
    """``draw(n, rng) -> (points, normals, fields)``: uniform by area.

    Normals are those of the sampled faces; per-vertex fields (PLY vertex
    properties) are interpolated barycentrically.
    """
    vertex_fields = vertex_fields or {}
    area = face_areas(v, f)
    cum = np.cumsum(area)
    cum /= cum[-1]
    cross = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    with np.errstate(invalid="ignore", divide="ignore"):
        fn = np.nan_to_num(cross / np.linalg.norm(cross, axis=1, keepdims=True))

    def draw(n, rng):
        idx = np.minimum(np.searchsorted(cum, rng.random(n), side="right"), len(f) - 1)
        r1 = np.sqrt(rng.random(n))
        r2 = rng.random(n)
        bary = np.stack([1 - r1, r1 * (1 - r2), r1 * r2], axis=1)
        corners = f[idx]
        pts = np.einsum("nk,nkd->nd", bary, v[corners])
        fields = {name: np.einsum("nk,nk->n", bary, vals[corners]) for name, vals in vertex_fields.items()}
        return pts, fn[idx].copy(), fields

    return draw
