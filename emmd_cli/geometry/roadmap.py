"""A roadmap of the free space among obstacles: where the initial tours of robots among zones run.

:class:`Roadmap`: a lattice over a box (2-D or 3-D, at most MAX_NODES points), free where the signed distance
to the obstacles is at least the clearance plus half a lattice diagonal, so that every edge between two
free neighbours keeps the clearance (the distance is 1-Lipschitz). Shortest paths on it are geodesics of the
free space, up to the lattice's resolution (:func:`emmd_cli.initial.initial_paths` orders its tours by them).
Lengths in the units of the points.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

MAX_NODES = 20_000  # lattice points at most (the spacing grows to fit): K sources cost K x this in memory
CROWDING = 2.0      # an edge nearer the obstacles than ``prefer`` costs up to (1 + this) x its length


class Roadmap:
    """Free lattice points G (n, d) of the box [lo, hi] and their graph; ``distance(X) -> (m,)`` a signed
    distance to the obstacles (positive outside), ``clearance`` the distance to keep, ``prefer`` the distance
    paths keep where they can: an edge whose nearer end is at d < prefer costs its length times
    1 + CROWDING (1 - d / prefer)."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, distance, clearance: float, spacing: float,
                 prefer: float = 0.0):
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        d = len(lo)
        h = max(spacing, float(np.prod(hi - lo) / MAX_NODES) ** (1.0 / d))
        dims = np.maximum(np.floor((hi - lo) / h).astype(int) + 1, 2)
        axes = [np.linspace(lo[k], hi[k], dims[k]) for k in range(d)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)
        steps = (hi - lo) / (dims - 1)
        room = distance(grid)
        free = room >= clearance + 0.5 * float(np.linalg.norm(steps))
        index = np.full(len(grid), -1)
        index[free] = np.arange(int(free.sum()))
        self.points, self.spacing, self.clearance = grid[free], float(steps.max()), clearance
        rows, cols, lengths = [], [], []
        cube = np.arange(len(grid)).reshape(tuple(dims))
        for off in itertools.product((-1, 0, 1), repeat=d):
            if off <= (0,) * d:  # each undirected edge once
                continue
            src = cube[tuple(slice(max(0, -o), n - max(0, o)) for o, n in zip(off, dims))].ravel()
            dst = cube[tuple(slice(max(0, o), n - max(0, -o)) for o, n in zip(off, dims))].ravel()
            keep = free[src] & free[dst]
            rows.append(index[src[keep]])
            cols.append(index[dst[keep]])
            near = np.minimum(room[src[keep]], room[dst[keep]])
            crowded = 1.0 + CROWDING * np.clip(1.0 - near / prefer, 0.0, 1.0) if prefer > 0 else 1.0
            lengths.append(np.full(len(near), float(np.linalg.norm(np.asarray(off) * steps))) * crowded)
        n = len(self.points)
        self.graph = coo_matrix((np.concatenate(lengths), (np.concatenate(rows), np.concatenate(cols))),
                                shape=(n, n)).tocsr()
        self.tree = cKDTree(self.points) if n else None

    def snap(self, X: np.ndarray) -> np.ndarray:
        """The nearest free lattice point of each point X (m, d), -1 where none lies within two spacings."""
        if self.tree is None:
            return np.full(len(X), -1)
        dist, idx = self.tree.query(X)
        return np.where(dist <= 2.0 * self.spacing, idx, -1)

    def shortest(self, sources: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Geodesic distances (k, n) from the lattice points ``sources`` (k,) and the predecessors (k, n) (the
        distances count crowded edges longer, see the class)."""
        return dijkstra(self.graph, directed=False, indices=sources, return_predecessors=True)

    def path(self, predecessors: np.ndarray, target: int) -> np.ndarray:
        """The lattice points (m, d) of the shortest path that ``predecessors`` (one source's row) holds to
        ``target``, from the source."""
        nodes = [target]
        while predecessors[nodes[-1]] >= 0:
            nodes.append(int(predecessors[nodes[-1]]))
        return self.points[nodes[::-1]]
