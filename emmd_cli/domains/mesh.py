"""Mesh files (STL, OBJ, PLY, OFF, GLB) read through trimesh, and the checks a usable mesh passes.

Only a mesh that is not in the repaired-mesh cache (:mod:`emmd_cli.domains.cache`) is read here, so
trimesh (0.6-1.7 s to import) is imported only then."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from emmd_cli.domains.surface import face_areas
from emmd_cli.errors import InputError
from emmd_cli.text import input_file

def read_geometry(path: str):
    """Load a file with trimesh: a ``Trimesh`` (scenes concatenated) or a ``PointCloud``.

    OBJ materials and textures are skipped (they need Pillow and say nothing about
    the geometry). Raises InputError for unreadable or non-geometry files, and before trimesh opens it
    for anything but a regular file within :data:`emmd_cli.text.MAX_INPUT_BYTES`.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    kwargs = {"skip_materials": True} if suffix == ".obj" else {}
    size = input_file(path)
    try:
        if size == 0:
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
