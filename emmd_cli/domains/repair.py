"""Meshes as users bring them (triangle soups, open, inverted, duplicated) made fit to plan on.

``repair(V, F) -> (V, F, RepairReport)``:

1. weld: vertices closer than 1e-9 x the extent are merged (STL files and soups store each
   triangle's corners apart); faces that collapse, and repeated faces, are dropped;
2. orient by the inside/outside test, not by the file's winding: faces are first wound
   consistently across manifold edges (libigl's ``bfs_orient``, one patch at a time); then
   each face votes, by its area, how much more inside the side behind it is than the side in
   front (|w|, w the generalized winding number of the rest of the mesh, libigl's fast winding
   number minus the face's own solid angle, at the centre -+ a probe distance), and a patch
   whose votes say "the front is inside" is turned over. Soup faces that share no edge are
   patches of their own and decided alone. Open sheets, outside on both sides, keep their
   winding;
3. count what was found: pieces, boundary edges and the holes they bound.

Lengths in the mesh's units.
"""

from __future__ import annotations

from dataclasses import dataclass

import igl
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from emmd_cli.errors import InputError

WELD_TOL = 1e-9        # vertices closer than this x the extent are one vertex
PROBE = 0.2            # probe distance in front of / behind a face, x its size sqrt(2 area)
ORIENT_MARGIN = 0.1    # mean vote below which a patch keeps its winding (a clear face votes about 0.5)


@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair` changed and found."""

    merged_vertices: int
    dropped_faces: int       # collapsed or repeated
    flipped_faces: int       # turned over to face outward
    faces: int               # after repair
    pieces: int              # connected by shared edges
    boundary_edges: int      # edges of one face only (open meshes)
    holes: int               # closed loops of boundary edges

    @property
    def changed(self) -> bool:
        return bool(self.dropped_faces or self.flipped_faces)  # welding an STL is routine, not news

    def summary(self) -> str:
        parts = []
        if self.merged_vertices:
            parts.append(f"merged {self.merged_vertices} duplicate vertices")
        if self.dropped_faces:
            parts.append(f"dropped {self.dropped_faces} collapsed or repeated faces")
        if self.flipped_faces:
            parts.append(f"flipped {self.flipped_faces} of {self.faces} faces to face outward")
        found = f"{self.pieces} piece{'s' if self.pieces != 1 else ''}"
        found += f", {self.holes} hole{'s' if self.holes != 1 else ''} ({self.boundary_edges} open edges)" \
            if self.boundary_edges else ", no open edges"
        return (("; ".join(parts) + "; ") if parts else "") + found


def _grid_keys(V: np.ndarray, tol: float = WELD_TOL) -> np.ndarray:
    """Integer grid cell of each vertex, cells of ``tol`` x the extent."""
    extent = max(float(np.max(np.ptp(V, axis=0))), 1e-300)
    return np.round((V - V.min(axis=0)) / (tol * extent)).astype(np.int64)


def weld(V: np.ndarray, F: np.ndarray, tol: float = WELD_TOL) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices that round to the same point of a grid of ``tol`` x the extent (so vertices
    about that close; two straddling a cell boundary stay apart), drop collapsed faces and the
    vertices no face uses."""
    _, first, inverse = np.unique(_grid_keys(V, tol), axis=0, return_index=True, return_inverse=True)
    F2 = inverse.reshape(-1)[F]
    keep = (F2[:, 0] != F2[:, 1]) & (F2[:, 1] != F2[:, 2]) & (F2[:, 2] != F2[:, 0])
    F2 = F2[keep]
    used = np.unique(F2)
    remap = np.full(len(first), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return V[first][used], remap[F2]


def _unique_faces(F: np.ndarray) -> np.ndarray:
    """Faces without repeats (the same three vertices in any order), first occurrence kept."""
    _, first = np.unique(np.sort(F, axis=1), axis=0, return_index=True)
    return F[np.sort(first)]


def solid_angle_share(Q: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Winding-number share Omega / (4 pi) of triangle (A, B, C) seen from Q (van Oosterom-Strackee)."""
    a, b, c = A - Q, B - Q, C - Q
    la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
    det = np.einsum("...i,...i->...", a, np.cross(b, c))
    den = la * lb * lc + np.einsum("...i,...i->...", a, b) * lc + np.einsum("...i,...i->...", a, c) * lb \
        + np.einsum("...i,...i->...", b, c) * la
    return np.arctan2(det, den) / (2.0 * np.pi)


def _gaps(V: np.ndarray, F: np.ndarray, centre: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Distance from each face centre along n to the next surface (inf where the ray escapes)."""
    tree = igl.AABB()
    tree.init(V, F)
    lift = 1e-9 * float(np.max(np.ptp(V, axis=0)))
    _, t, _ = tree.intersect_ray_first(V, F, np.ascontiguousarray(centre + lift * n), np.ascontiguousarray(n))
    return np.where(np.isfinite(t), t + lift, np.inf)


def _outward_votes(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per face: area x (|w(back)| - |w(front)|) with w the winding number of the rest of the mesh at
    the centre -+ delta along the face normal, and the area. Positive: the normal points outward.
    |w| and not w, because the field of a body wound inside out is -1 inside: far from every body
    w is 0, so the side nearer 0 is the outside whatever the winding. delta is PROBE x the face's
    size (a signal well above the fast winding number's error), at most half the gap to the next
    surface on either side (thin parts)."""
    tri = V[F]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    n = np.divide(cross, 2.0 * area[:, None], out=np.zeros_like(cross), where=area[:, None] > 0)
    centre = tri.mean(axis=1)
    delta = np.minimum(PROBE * np.sqrt(2.0 * area), 0.5 * np.minimum(_gaps(V, F, centre, n), _gaps(V, F, centre, -n)))
    front, back = centre + delta[:, None] * n, centre - delta[:, None] * n
    w = igl.fast_winding_number(V, F, np.ascontiguousarray(np.vstack([front, back])))
    k = len(F)
    w_front = w[:k] - solid_angle_share(front, tri[:, 0], tri[:, 1], tri[:, 2])
    w_back = w[k:] - solid_angle_share(back, tri[:, 0], tri[:, 1], tri[:, 2])
    return area * (np.abs(w_back) - np.abs(w_front)), area


def _pieces(F: np.ndarray) -> int:
    """Connected pieces: faces joined by edges that exactly two faces share (as trimesh counts bodies:
    bodies that touch along an edge of three or more faces stay apart)."""
    k = len(F)
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, edge_id, counts = np.unique(edges, axis=0, return_inverse=True, return_counts=True)
    edge_id = edge_id.ravel()
    manifold = counts[edge_id] == 2
    rows = np.tile(np.arange(k), 3)[manifold]
    n_edges = len(counts)
    graph = coo_matrix((np.ones(len(rows)), (rows, k + edge_id[manifold])), shape=(k + n_edges, k + n_edges))
    _, labels = connected_components(graph, directed=False)
    return len(np.unique(labels[:k]))


def _boundary(F: np.ndarray) -> tuple[int, int]:
    """Boundary edges (used by one face) and the loops they form (connected groups of them)."""
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    uniq, counts = np.unique(edges, axis=0, return_counts=True)
    open_edges = uniq[counts == 1]
    if len(open_edges) == 0:
        return 0, 0
    verts, local = np.unique(open_edges, return_inverse=True)
    local = local.reshape(-1, 2)
    graph = coo_matrix((np.ones(len(local)), (local[:, 0], local[:, 1])), shape=(len(verts), len(verts)))
    loops, _ = connected_components(graph, directed=False)
    return int(len(open_edges)), int(loops)


def repair(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, RepairReport]:
    """The repaired mesh and what was done (see the module docstring)."""
    V0, F0 = np.asarray(V, dtype=float), np.asarray(F, dtype=np.int64)
    V1, F1 = weld(V0, F0)
    if len(F1) == 0:
        raise InputError("the mesh is degenerate: every face collapses when vertices closer than "
                         f"{WELD_TOL:g} x the extent are merged")
    used = np.unique(F0)
    merged = int(len(used) - len(np.unique(_grid_keys(V0)[used], axis=0)))
    F1 = _unique_faces(F1)
    start = F1.copy()
    F1, patch = igl.bfs_orient(F1)  # consistent winding across manifold edges, one patch at a time
    vote, area = _outward_votes(V1, F1)
    patches = int(patch.max()) + 1
    total = np.bincount(patch, weights=vote, minlength=patches)
    inward = total < -ORIENT_MARGIN * np.bincount(patch, weights=area, minlength=patches)
    F1 = np.where(inward[patch][:, None], F1[:, ::-1], F1)
    count = _pieces(F1)
    flipped = int(np.sum(np.any(F1 != start, axis=1)))
    edges, holes = _boundary(F1)
    report = RepairReport(merged_vertices=merged,
                          dropped_faces=int(len(F0) - len(F1)), flipped_faces=flipped, faces=int(len(F1)),
                          pieces=count, boundary_edges=edges, holes=holes)
    return np.ascontiguousarray(V1), np.ascontiguousarray(F1), report
