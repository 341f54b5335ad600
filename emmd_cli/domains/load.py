"""Turn an INPUT argument (file, bundled mesh name, ``-``) or a spec's domain into a Domain."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from emmd_cli import bundled
from emmd_cli.domains import Domain, cache
from emmd_cli.domains.box import box_domain
from emmd_cli.domains.cache import RepairedMesh
from emmd_cli.domains.repair import repair
from emmd_cli.domains.surface import MESH_SUFFIXES, surface_sampler, vertex_fields
from emmd_cli.domains.sample_files import cloud_domain, read_csv, read_npy, read_npz
from emmd_cli.errors import InputError
from emmd_cli.text import input_file

SAMPLE_SUFFIXES = {".csv", ".npy", ".npz"}


def bundled_meshes() -> dict[str, Path]:
    """Bundled sample meshes by name (file stem, lower case)."""
    return bundled.files("emmd_cli.sample_meshes", MESH_SUFFIXES)


def resolve_input(name: str) -> str:
    """A path for INPUT: an existing file, ``-``, or the name of a bundled sample mesh."""
    if name == "-" or Path(name).exists():
        return name
    bundled = bundled_meshes()
    if name.lower() in bundled:
        return str(bundled[name.lower()])
    hint = f" (bundled meshes: {', '.join(sorted(bundled))})" if bundled else ""
    raise InputError(f"file not found: {name}{hint}")


def load_input(name: str, count: int, rng: np.random.Generator, use_cache: bool = True) -> Domain:
    """Load INPUT; surfaces are sampled with ``count`` area-weighted samples. A mesh comes from the
    repaired-mesh cache (:mod:`emmd_cli.domains.cache`) when it is there, unless ``use_cache`` is False.
    A file must be a regular file within :data:`emmd_cli.text.MAX_INPUT_BYTES` (checked before the cache
    hashes it or a reader opens it: a device or a FIFO would never end)."""
    path = resolve_input(name)
    if path == "-":
        return read_csv("-")
    input_file(path)
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".csv":
        return read_csv(path)
    if suffix == ".npy":
        return read_npy(path)
    if suffix == ".npz":
        return read_npz(path)
    if suffix not in MESH_SUFFIXES:
        known = ", ".join(sorted(s.lstrip(".").upper() for s in MESH_SUFFIXES | SAMPLE_SUFFIXES))
        raise InputError(f"{path}: unknown file type '{suffix or '(none)'}'; expected one of {known}")
    entry = cache.key(path) if use_cache else None
    repaired = cache.load(entry) if entry is not None else None
    if repaired is None:
        # trimesh takes 0.6-1.7 s to import: only a mesh that is not in the cache pays it
        from emmd_cli.domains.mesh import read_geometry

        geom = read_geometry(path)
        if not hasattr(geom, "faces") or len(getattr(geom, "faces", [])) == 0:
            return cloud_domain(geom, path)
        repaired = repair_mesh(geom, path)
        if entry is not None:
            cache.store(entry, repaired)
    return mesh_domain(repaired, path, count, rng)


def repair_mesh(mesh, path: str) -> RepairedMesh:
    """A trimesh mesh checked and repaired (:mod:`emmd_cli.domains.repair`: welded, faces turned outward by
    the inside/outside test); per-vertex fields follow the welded vertices."""
    from emmd_cli.domains.mesh import check_mesh

    v, f = check_mesh(mesh, path)
    fields = vertex_fields(mesh, len(v))
    v, f, report = repair(v, f)
    if fields:  # the welded vertex i came from the first input vertex at its position
        first = _first_sources(np.asarray(mesh.vertices, dtype=float), v)
        fields = {name: vals[first] for name, vals in fields.items()}
    check_mesh(type(mesh)(vertices=v, faces=f, process=False), path)
    return RepairedMesh(v, f, fields, report)


def mesh_domain(mesh: RepairedMesh, path: str, count: int, rng: np.random.Generator) -> Domain:
    """A repaired mesh sampled by area."""
    draw = surface_sampler(mesh.vertices, mesh.faces, mesh.fields)
    surface, normals, sampled = draw(count, rng)
    return Domain(kind="mesh", surface=surface, normals=normals, fields=sampled, draw=draw, source=path,
                  mesh=(mesh.vertices, mesh.faces), repair=mesh.report)


def _first_sources(original: np.ndarray, welded: np.ndarray) -> np.ndarray:
    """Index of the input vertex nearest each welded vertex."""
    return cKDTree(original).query(welded)[1]


def load_domain(name: str | None, spec, count: int, rng: np.random.Generator, use_cache: bool = True) -> Domain:
    """INPUT if given, else the spec's ``domain`` (box, mesh or points: paths relative to the spec, or
    the name of a bundled mesh); ``use_cache``: see :func:`load_input`."""
    if name is not None:
        return load_input(name, count, rng, use_cache)
    d = spec.domain
    if d is None:
        raise InputError("no INPUT given and the spec has no 'domain'")
    if d.box is not None:
        gaussians = [(t.center, t.sigma, t.weight) for t in spec.utility if t.type == "gaussian" and t.path is None]
        return box_domain(d.box.lo, d.box.hi, count, rng, gaussians)
    name = d.mesh or d.points
    path = spec.resolve(name)
    if not Path(path).exists() and name.lower() in bundled_meshes():  # domain: {mesh: bunny}
        path = name
    return load_input(path, count, rng, use_cache)
