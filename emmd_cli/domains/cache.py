"""A content-addressed cache of repaired meshes, so that planning again on the same mesh skips reading,
checking and repairing it (and importing trimesh).

An entry is keyed by the SHA-256 of the file's bytes and of the code that reads and repairs meshes
(:mod:`.mesh`, :mod:`.repair`, :mod:`.surface`, this module): a changed file or a changed repair is a new
key, never a stale entry. It holds the repaired vertices and faces, the per-vertex fields and the
repair report; the samples are drawn from it exactly as from a freshly repaired mesh (the same arrays,
so the same bits). Entries are written to a temporary file and renamed into place (:func:`emmd_cli.io.atomic_write`), so concurrent runs
see a whole entry or none; an entry that does not read back is ignored and written again. The folder is
``$EMMD_CACHE_DIR/meshes``, else ``$XDG_CACHE_HOME/emmd/meshes`` (``~/.cache/emmd/meshes``), else the
system temporary folder; the ``MAX_ENTRIES`` most recently used entries are kept.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from emmd_cli.domains.repair import RepairReport
from emmd_cli.errors import InputError
from emmd_cli.io import atomic_write
from emmd_cli.kernels.cache_dir import writable_cache

MAX_ENTRIES = 64
_CODE = ("mesh.py", "repair.py", "surface.py", "cache.py")


@dataclass(frozen=True)
class RepairedMesh:
    """A mesh as the planner uses it: vertices (n, 3), faces (m, 3), per-vertex fields, the repair report."""

    vertices: np.ndarray
    faces: np.ndarray
    fields: dict
    report: RepairReport


def folder() -> Path | None:
    """The cache folder (created), or None when no candidate is writable."""
    return writable_cache("meshes", in_root="meshes")


def key(path: str) -> str | None:
    """The entry's name for the mesh file at ``path`` (None if it cannot be read: the reader says why)."""
    digest = hashlib.sha256()
    here = Path(__file__).parent
    for name in _CODE:
        digest.update((here / name).read_bytes())
    try:
        with open(path, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                digest.update(chunk)
    except OSError:
        return None
    return digest.hexdigest()


def load(name: str) -> RepairedMesh | None:
    """The entry ``name``, or None (missing, unreadable or malformed)."""
    where = folder()
    if where is None:
        return None
    path = where / f"{name}.npz"
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            v, f = np.array(z["vertices"], dtype=float), np.array(z["faces"], dtype=np.int64)
            fields = {n: np.array(z[f"field_{i}"], dtype=float) for i, n in enumerate(meta["fields"])}
        report = RepairReport(**meta["report"])
        if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or len(f) == 0 \
                or f.min() < 0 or f.max() >= len(v) or any(a.shape != (len(v),) for a in fields.values()):
            return None
        os.utime(path)  # most recently used
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return RepairedMesh(v, f, fields, report)


def store(name: str, mesh: RepairedMesh) -> None:
    """Write the entry atomically (quietly nothing when the folder is not writable), then keep the
    MAX_ENTRIES most recently used."""
    where = folder()
    if where is None:
        return
    meta = {"fields": list(mesh.fields), "report": asdict(mesh.report)}
    arrays = {f"field_{i}": a for i, a in enumerate(mesh.fields.values())}
    try:
        atomic_write(str(where / f"{name}.npz"), lambda fh: np.savez(
            fh, vertices=mesh.vertices, faces=mesh.faces, meta=np.array(json.dumps(meta)), **arrays))
        entries = sorted(where.glob("*.npz"), key=lambda p: p.stat().st_mtime, reverse=True)
        for old in entries[MAX_ENTRIES:]:
            old.unlink(missing_ok=True)
    except (InputError, OSError):  # a cache that cannot be written is no cache, not an error
        pass
