"""Mesh surfaces (STL, OBJ, PLY, OFF, GLB) through trimesh: loading and area-weighted sampling."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from emmd_cli.errors import InputError

MESH_SUFFIXES = {".stl", ".obj", ".ply", ".off", ".glb", ".gltf"}


def read_geometry(path: str):
    """Load a file with trimesh: a ``Trimesh`` (scenes concatenated) or a ``PointCloud``.

    OBJ materials and textures are skipped (they need Pillow and say nothing about
    the geometry). Raises InputError for unreadable or non-geometry files.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    kwargs = {"skip_materials": True} if suffix == ".obj" else {}
    try:
        if p.stat().st_size == 0:
            raise InputError(f"{path}: the file is empty")
        geom = trimesh.load(str(p), file_type=suffix.lstrip("."), process=False, **kwargs)
    except InputError:
        raise
    except FileNotFoundError:
        raise InputError(f"file not found: {path}") from None
    except PermissionError:
        raise InputError(f"cannot read {path}: permission denied") from None
    except Exception as err:  # trimesh raises many types for malformed files
        raise InputError(f"{path}: not a readable {suffix.lstrip('.').upper()} mesh ({type(err).__name__}: {err})") from None
    if isinstance(geom, trimesh.Scene):
        meshes = [g for g in geom.dump() if isinstance(g, trimesh.Trimesh)] if hasattr(geom, "dump") else []
        if meshes:
            geom = trimesh.util.concatenate(meshes)
        else:
            clouds = [g for g in geom.geometry.values() if isinstance(g, trimesh.PointCloud)]
            if not clouds:
                raise InputError(f"{path}: the file holds no triangles or points")
            geom = clouds[0]
    return geom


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


def check_mesh(mesh, path: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a usable mesh, or InputError (empty, NaN, zero area)."""
    v = np.asarray(mesh.vertices, dtype=float)
    f = np.asarray(mesh.faces, dtype=np.int64)
    if len(v) == 0 or len(f) == 0:
        raise InputError(f"{path}: the mesh has no faces")
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise InputError(f"{path}: the mesh needs 3-D vertices and triangular faces "
                         f"(got vertices {v.shape}, faces {f.shape})")
    if not np.all(np.isfinite(v)):
        raise InputError(f"{path}: the mesh has NaN or infinite vertex coordinates")
    if f.min() < 0 or f.max() >= len(v):
        raise InputError(f"{path}: the mesh has faces that index missing vertices")
    area = face_areas(v, f)
    if not np.isfinite(area.sum()) or area.sum() <= 1e-12 * max(np.ptp(v, axis=0).max(), 1e-300) ** 2:
        raise InputError(f"{path}: the mesh is degenerate (zero surface area)")
    return v, f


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
