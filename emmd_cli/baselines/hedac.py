"""Heat Equation Driven Area Coverage (Ivic, Crnkovic & Mezic 2017) for a point agent, on a 2-D grid or a mesh.

Lengths are in domain units, densities per cell (grid) or per unit area (mesh), times in steps.

What the published method does, and what this module follows (IEEE Trans. Cybernetics 47(8), 2017):

- coverage density: the normalized time average of the agent's footprints,
  ``c(x, t) = (1 / t) sum_{tau < t} phi(x - x(tau))`` (one agent; the paper's ``1 / (N t)``
  integral), every footprint ``phi`` a Gaussian of unit mass, so ``c`` has unit mass at every
  step, like the target ``m``;
- source: ``s = max(m - c, 0)^2``, normalized to unit mass (the paper's ``s tilde``);
- potential: the stationary screened heat (Helmholtz) equation
  ``(beta - alpha Laplacian) u = s`` with zero-flux (Neumann) boundaries;
- motion: the agent moves at constant speed along ``grad u / |grad u|``, here one step of
  ``task.step`` (the step bound) per time step (explicit Euler of the paper's kinematics).

Only ``alpha / beta`` changes the direction of ``grad u`` (scaling both scales ``u``), so
``beta = 1`` and the length ``sqrt(alpha / beta)`` (how far the source attracts) is tuned
per task, with the footprint's standard deviation: the rule is a small sweep,
``sqrt(alpha / beta)`` in LENGTH_SWEEP x D (D the largest side of the box, or of the mesh's
bounding box) times the footprint in FOOTPRINT_SWEEP x ``task.sigma``; every combination is
run and the trajectory with the lowest MMD^2 against the task's own samples
(:func:`emmd_cli.metrics.mmd2`, bandwidth ``task.sigma``; never the scoring samples) is kept.
``Result.info["sweep"]`` lists every run (values, MMD^2, seconds) and ``Result.seconds``
includes the whole sweep and all set-up (refinement, Laplacian assembly, factorizations).

Where this differs from the paper: the target ``m`` is the weighted samples spread by the
footprint (on the grid a weighted histogram blurred by it), so that target and coverage
have the same scale (a raw histogram of a few hundred samples is spikes that a smooth
coverage never cancels); the paper's ``m`` is a given density. The paper's agents move at a
constant speed v integrated with a fixed time step dt; here ``v dt = task.step``, the step bound
(the grid clips a step to the box). One agent (the paper's ``N`` agents share one coverage).
The tuning sweep is ours (the paper sets its parameters by hand per example). The mesh
version (a surface walker, below) is our adaptation to surfaces, for point robots; Ivic et
al.'s camera-carrying UAV method is :mod:`emmd_cli.baselines.hedac_camera`.

Grid conventions: ``GRID x GRID`` cells over the box (100 x 100), arrays indexed
``[i, j]`` with i along x (dimension 0) and j along y; cell centres
``lo + (index + 1/2) * h``; densities are per cell (they sum to 1). The grid Laplacian is
in physical units (divided by the cell size squared), so alpha does not depend on the
resolution.

Mesh conventions: the mesh is first welded (triangle soups from STL share no vertices)
and subdivided until its edges are at most sigma (same surface; CAD meshes have
triangles spanning whole faces), then ``L, M = robust_laplacian.mesh_laplacian(V, F)`` (L the positive
semi-definite weak cotangent Laplacian, M the lumped mass, vertex areas); densities are
per unit area at the vertices (``sum_i M_ii rho_i = 1``); the system is
``(beta M + alpha L) u = M s``. The agent's state is a point p on the surface: each step
goes ``task.step`` along the tangential part of grad u (area-weighted mean of the face
gradients around p's nearest vertex) and back to the closest surface point (exact, on
the triangles around the nearest vertices). It flies at ``q = p + standoff * n(p)``,
n the blended vertex normal (continuous), with the surface step shortened until
``|q[t+1] - q[t]| <= task.step``. The mesh must be oriented outward (as the domain
loader does); the samples' surface points are ``samples - standoff * normals``.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from scipy.ndimage import gaussian_filter
from scipy.sparse.linalg import splu
from scipy.spatial import cKDTree
from trimesh.remesh import subdivide_to_size

from emmd_cli.baselines import NotApplicable, Result, Task, unit_or_random
from emmd_cli.domains.repair import weld
from emmd_cli.metrics import mmd2
from emmd_cli.geometry.proximity import closest_on_triangles

GRID = 100          # cells per side of the 2-D grid
BETA = 1.0          # screening coefficient (dimensionless); only alpha / beta matters
LENGTH_SWEEP = (0.05, 0.1, 0.2, 0.4)  # sqrt(alpha / beta) tried, as fractions of the domain's largest side D
FOOTPRINT_SWEEP = (1.0, 2.0, 4.0)     # footprint standard deviations tried, as multiples of task.sigma
NEAREST = 16        # vertices whose faces are searched for the closest surface point
MAX_FACES = 100_000  # refinement stops at edges of about the size giving this many faces


def alpha_of(length: float, beta: float = BETA) -> float:
    """alpha such that sqrt(alpha / beta) = length (squared domain units when beta = 1)."""
    return beta * length**2


def source_density(target: np.ndarray, coverage: np.ndarray, mass: np.ndarray | float = 1.0) -> np.ndarray:
    """The published source: max(target - coverage, 0)^2 scaled to unit mass (sum(mass * s) = 1).

    When nothing is left (the coverage matches the target everywhere) the target itself.
    """
    s = np.maximum(target - coverage, 0.0) ** 2
    total = np.sum(mass * s)
    if not total > 0:
        return target / np.sum(mass * target)
    return s / total


class TimeAverage:
    """The normalized time average of unit-mass footprints: after t adds, their sum / t (unit mass)."""

    def __init__(self, shape):
        self.total = np.zeros(shape)
        self.count = 0

    def add(self, footprint: np.ndarray) -> None:
        self.total += footprint
        self.count += 1

    @property
    def density(self) -> np.ndarray:
        return self.total / max(self.count, 1)


def sweep(runs, score, name: str = "mmd2", higher: bool = False) -> tuple[np.ndarray, dict, list[dict]]:
    """Run every ``(params, run)`` pair (``run() -> (path, info)``), score each path (``name``: lower is
    better, or higher with ``higher``) and keep the best (the first on ties): (best path, its params and
    info, every run's record: params, score, seconds)."""
    best, records = None, []
    for params, run in runs:
        t0 = time.perf_counter()
        path, info = run()
        value = float(score(path, info))
        records.append({**params, name: value, "seconds": time.perf_counter() - t0})
        if best is None or (value > best[0] if higher else value < best[0]):
            best = (value, path, {**params, **info, name: value})
    return best[1], best[2], records


def mmd2_score(task: Task):
    """MMD^2 of a (T, d) path against the task's own samples and weights, bandwidth task.sigma."""
    samples, weights = np.asarray(task.samples, dtype=float), np.asarray(task.weights, dtype=float)
    return lambda path, info=None: mmd2(samples, weights, path[None], task.sigma)[0]


# ---------------------------------------------------------------------------- grid


def neumann_laplacian_1d(n: int, h: float) -> sp.csr_matrix:
    """Cell-centred second difference with zero-flux (mirror) ends, divided by h^2."""
    main = np.full(n, -2.0)
    main[[0, -1]] = -1.0
    if n == 1:
        main[0] = 0.0
    return sp.diags([np.ones(n - 1), main, np.ones(n - 1)], [-1, 0, 1], format="csr") / h**2


def grid_laplacian(shape: tuple[int, int], h) -> sp.csr_matrix:
    """5-point Neumann Laplacian on an (nx, ny) grid, cell sizes h = (hx, hy) (or one scalar), row-major."""
    hx, hy = np.broadcast_to(np.asarray(h, dtype=float), (2,))
    nx, ny = shape
    return (sp.kron(neumann_laplacian_1d(nx, hx), sp.identity(ny)) +
            sp.kron(sp.identity(nx), neumann_laplacian_1d(ny, hy))).tocsr()


def grid_solver(shape: tuple[int, int], h, alpha: float, beta: float):
    """``solve(s) -> u`` for (beta I - alpha Lap) u = s on the grid, factorized once (splu)."""
    A = (beta * sp.identity(shape[0] * shape[1]) - alpha * grid_laplacian(shape, h)).tocsc()
    lu = splu(A)
    return lambda s: lu.solve(np.ascontiguousarray(s, dtype=float).ravel()).reshape(shape)


def grid_field(target: np.ndarray, coverage: np.ndarray, alpha: float, beta: float, h) -> np.ndarray:
    """The HEDAC potential u (nx, ny): (beta - alpha Lap) u = source_density(target, coverage)."""
    return grid_solver(target.shape, h, alpha, beta)(source_density(target, coverage))


def cell_centres(lo: np.ndarray, hi: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(xc (nx,), yc (ny,), h (2,)) of an n x n grid over the box."""
    h = (hi - lo) / n
    return lo[0] + (np.arange(n) + 0.5) * h[0], lo[1] + (np.arange(n) + 0.5) * h[1], h


def rasterize(samples: np.ndarray, weights: np.ndarray, lo: np.ndarray, hi: np.ndarray, n: int,
              sigma: float = 0.0) -> np.ndarray:
    """Weighted histogram of the samples on the n x n grid, blurred by a Gaussian of std sigma, summing to 1.

    The blur (mirror boundaries, like the Neumann condition) puts the target at the
    footprint's scale: without it the histogram of a few hundred samples is a set of
    spikes that the smooth coverage never cancels. Samples outside the box are clipped in.
    """
    pts = np.clip(samples, lo, hi)
    H, _, _ = np.histogram2d(pts[:, 0], pts[:, 1], bins=n, range=[[lo[0], hi[0]], [lo[1], hi[1]]], weights=weights)
    if sigma > 0:
        H = gaussian_filter(H, sigma / ((hi - lo) / n), mode="reflect")
    return H / H.sum()


def grid_footprint(x: np.ndarray, xc: np.ndarray, yc: np.ndarray, sigma: float) -> np.ndarray:
    """exp(-|c - x|^2 / (2 sigma^2)) over the cell centres c, summing to 1 (one cell when sigma << cell)."""
    ex = (xc - x[0]) ** 2
    ey = (yc - x[1]) ** 2
    g = np.exp(-(ex - ex.min())[:, None] / (2 * sigma**2)) * np.exp(-(ey - ey.min())[None, :] / (2 * sigma**2))
    return g / g.sum()


def bilinear(F: np.ndarray, x: np.ndarray, lo: np.ndarray, h: np.ndarray) -> float:
    """Bilinear interpolation of cell-centred values F (nx, ny) at x (constant beyond the outer centres)."""
    n = np.array(F.shape)
    f = np.clip((x - lo) / h - 0.5, 0, n - 1)
    i = np.minimum(f.astype(int), np.maximum(n - 2, 0))
    t = f - i
    i1 = np.minimum(i + 1, n - 1)
    return float((1 - t[0]) * (1 - t[1]) * F[i[0], i[1]] + t[0] * (1 - t[1]) * F[i1[0], i[1]] +
                 (1 - t[0]) * t[1] * F[i[0], i1[1]] + t[0] * t[1] * F[i1[0], i1[1]])


class Grid:
    """The box's grid, with its factorizations (one per alpha, made on first use)."""

    def __init__(self, task: Task, n: int = GRID):
        self.lo, self.hi = (np.asarray(b, dtype=float) for b in task.bounds)
        self.n = n
        self.xc, self.yc, self.h = cell_centres(self.lo, self.hi, n)
        self.extent = float(np.max(self.hi - self.lo))
        self._solvers = {}

    def solver(self, alpha: float, beta: float = BETA):
        if (alpha, beta) not in self._solvers:
            self._solvers[alpha, beta] = grid_solver((self.n, self.n), self.h, alpha, beta)
        return self._solvers[alpha, beta]


def grid_path(task: Task, n: int = GRID, length: float | None = None, footprint: float | None = None,
              grid: Grid | None = None) -> tuple[np.ndarray, dict]:
    """(T, 2) HEDAC trajectory on an n x n grid over the box, and the constants used.

    length = sqrt(alpha / beta) (default 0.2 D), footprint = the coverage Gaussian's std
    (default task.sigma; the target is blurred by the same).
    """
    grid = grid or Grid(task, n)
    lo, hi, xc, yc, h = grid.lo, grid.hi, grid.xc, grid.yc, grid.h
    length = 0.2 * grid.extent if length is None else length
    footprint = task.sigma if footprint is None else footprint
    alpha, beta = alpha_of(length), BETA
    solve = grid.solver(alpha, beta)
    target = rasterize(task.samples, task.weights, lo, hi, grid.n, footprint)
    coverage = TimeAverage(target.shape)
    rng = np.random.default_rng(task.seed)
    x = np.clip(np.asarray(task.start, dtype=float), lo, hi) if task.start is not None else (lo + hi) / 2
    path = np.empty((task.horizon, 2))
    path[0] = x
    for t in range(1, task.horizon):
        coverage.add(grid_footprint(x, xc, yc, footprint))
        u = solve(source_density(target, coverage.density))
        gx, gy = np.gradient(u, h[0], h[1]) if min(u.shape) > 1 else (np.zeros_like(u), np.zeros_like(u))
        g = np.array([bilinear(gx, x, lo, h), bilinear(gy, x, lo, h)])
        x = np.clip(x + task.step * unit_or_random(g, rng), lo, hi)
        path[t] = x
    return path, {"grid": [grid.n, grid.n], "alpha": alpha, "beta": beta, "field_length": length, "footprint": footprint}


def grid_runs(task: Task, n: int = GRID):
    """The tuning sweep on the grid: (params, run) for every length x footprint."""
    grid = Grid(task, n)
    for a in LENGTH_SWEEP:
        for f in FOOTPRINT_SWEEP:
            yield ({"length_fraction": a, "footprint_factor": f},
                   lambda a=a, f=f: grid_path(task, n, a * grid.extent, f * task.sigma, grid))


# ---------------------------------------------------------------------------- mesh


def face_normals_areas(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals (F, 3) (zero for degenerate faces) and face areas (F,)."""
    cross = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    norm = np.linalg.norm(cross, axis=1)
    return cross / np.where(norm > 0, norm, 1.0)[:, None], 0.5 * norm


def vertex_normals(V: np.ndarray, F: np.ndarray, normals: np.ndarray, areas: np.ndarray) -> np.ndarray:
    """Unit vertex normals (n, 3): area-weighted sums of the incident face normals (zero if isolated)."""
    acc = np.zeros((len(V), 3))
    for c in range(3):
        np.add.at(acc, F[:, c], normals * areas[:, None])
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    return acc / np.where(norm > 0, norm, 1.0)


def gradient_basis(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(F, 3, 3): row c of face f is grad of the hat function of corner c, N x e_c / (2 A).

    e_c is the edge opposite corner c, oriented with the face (e_0 = v_2 - v_1, ...), so
    the gradient of a piecewise-linear u on face f is sum_c u[F[f, c]] * basis[f, c].
    """
    N, A = face_normals_areas(V, F)
    P = V[F]
    edges = np.stack([P[:, 2] - P[:, 1], P[:, 0] - P[:, 2], P[:, 1] - P[:, 0]], axis=1)
    return np.cross(N[:, None, :], edges) / np.where(A > 0, 2 * A, np.inf)[:, None, None]


def face_gradients(V: np.ndarray, F: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Per-face gradient (F, 3) of the piecewise-linear interpolant of vertex values u (n,)."""
    return np.einsum("fc,fck->fk", u[F], gradient_basis(V, F))


class Surface:
    """A triangle mesh with what the agent needs: k-d tree, incidences, normals, gradients, mass."""

    def __init__(self, V: np.ndarray, F: np.ndarray):
        import robust_laplacian

        self.V = np.asarray(V, dtype=float)
        self.F = np.asarray(F, dtype=np.int64)
        self.tree = cKDTree(self.V)
        self.extent = float(np.max(np.ptp(self.V, axis=0)))
        self.normals, self.areas = face_normals_areas(self.V, self.F)
        self.vertex_normals = vertex_normals(self.V, self.F, self.normals, self.areas)
        self.grad_basis = gradient_basis(self.V, self.F)
        n, nf = len(self.V), len(self.F)
        inc = sp.csr_matrix((np.ones(3 * nf), (self.F.ravel(), np.repeat(np.arange(nf), 3))), shape=(n, nf))
        self.vertex_faces = inc  # row v: the faces around vertex v
        self.L, M = robust_laplacian.mesh_laplacian(self.V, self.F)
        self.mass = np.asarray(M.diagonal(), dtype=float)
        self.M = sp.diags(self.mass)

    def faces_of(self, vertices) -> np.ndarray:
        """Indices of the faces incident to any of the given vertices."""
        rows = self.vertex_faces[np.atleast_1d(vertices)]
        return np.unique(rows.indices)

    def closest_point(self, x: np.ndarray, near_face: int | None = None) -> tuple[np.ndarray, int]:
        """(closest surface point to x, its face).

        Without ``near_face`` all faces are searched (exact). With it (the face of a
        surface point close to x) only the faces around x's NEAREST vertices and around
        ``near_face``'s corners: exact when x is near that face, and never farther than
        it (long thin CAD triangles have no vertex near x).
        """
        if near_face is None:
            faces = np.arange(len(self.F))
        else:
            _, near = self.tree.query(x, k=min(NEAREST, len(self.V)))
            faces = self.faces_of(np.concatenate([np.atleast_1d(near), self.F[near_face]]))
        tri = self.V[self.F[faces]]
        Q = closest_on_triangles(x, tri[:, 0], tri[:, 1], tri[:, 2])
        d = np.linalg.norm(Q - x, axis=1)
        d = np.where(np.isfinite(d), d, np.inf)  # degenerate faces give NaN
        best = int(np.argmin(d))
        if near_face is not None:  # ties (touching parts, edges): the face most like near_face
            tie = np.flatnonzero(d <= d[best] + 1e-9 * self.extent)
            best = int(tie[np.argmax(self.normals[faces[tie]] @ self.normals[near_face])])
        return Q[best], int(faces[best])

    def project(self, X: np.ndarray) -> np.ndarray:
        """Closest surface points (N, 3) of points X (N, 3) near the surface (searched locally)."""
        _, near = self.tree.query(X)
        inc = self.vertex_faces  # a face around each nearest vertex (any face for an unused vertex)
        start = inc.indices[np.minimum(inc.indptr[near], inc.nnz - 1)]
        return np.array([self.closest_point(x, int(f))[0] for x, f in zip(X, start)]).reshape(-1, 3)

    def gradient_at(self, p: np.ndarray, face: int, u: np.ndarray) -> np.ndarray:
        """Area-weighted mean of the face gradients of u over the faces around the corner of p's face nearest p."""
        corners = self.F[face]
        v = corners[np.argmin(np.sum((self.V[corners] - p) ** 2, axis=1))]
        faces = self.faces_of(v)
        g = np.einsum("fc,fck->fk", u[self.F[faces]], self.grad_basis[faces])
        return (self.areas[faces] @ g) / max(self.areas[faces].sum(), 1e-300)

    def footprint(self, p: np.ndarray, sigma: float) -> np.ndarray:
        """Gaussian (std sigma) at the vertices within sigma of p (else the nearest), unit mass sum(M phi) = 1."""
        idx = np.asarray(self.tree.query_ball_point(p, sigma), dtype=np.int64)
        if idx.size == 0:
            idx = np.array([self.tree.query(p)[1]])
        d2 = np.sum((self.V[idx] - p) ** 2, axis=1)
        g = np.exp(-(d2 - d2.min()) / (2 * sigma**2))
        phi = np.zeros(len(self.V))
        phi[idx] = g / np.sum(self.mass[idx] * g)
        return phi

    def target_density(self, surface_points: np.ndarray, weights: np.ndarray, sigma: float) -> np.ndarray:
        """sum_j w_j * footprint(s_j): each sample's weight spread like a coverage footprint, unit mass.

        With sigma below the vertex spacing this is the nearest-vertex density (weights
        summed at the nearest vertex, divided by its area); otherwise the target has the
        footprint's scale, as on the grid, so that the coverage can cancel it.
        """
        D = cKDTree(surface_points).sparse_distance_matrix(self.tree, sigma, output_type="coo_matrix")
        rows, cols = D.row, D.col
        g = np.exp(-D.data**2 / (2 * sigma**2))
        lonely = np.setdiff1d(np.arange(len(surface_points)), rows)  # no vertex within sigma: the nearest one
        if lonely.size:
            rows = np.concatenate([rows, lonely])
            cols = np.concatenate([cols, self.tree.query(surface_points[lonely])[1]])
            g = np.concatenate([g, np.ones(lonely.size)])
        norm = np.bincount(rows, weights=self.mass[cols] * g, minlength=len(surface_points))
        rho = np.bincount(cols, weights=weights[rows] * g / norm[rows], minlength=len(self.V))
        return rho / np.sum(self.mass * rho)


def barycentric(p: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Barycentric coordinates (3,) of a point p of the triangle's plane (clipped to the triangle, sum 1)."""
    v0, v1, v2 = B - A, C - A, p - A
    d00, d01, d11, d20, d21 = v0 @ v0, v0 @ v1, v1 @ v1, v2 @ v0, v2 @ v1
    den = d00 * d11 - d01 * d01
    if den <= 0:
        return np.full(3, 1.0 / 3.0)
    b = (d11 * d20 - d01 * d21) / den
    c = (d00 * d21 - d01 * d20) / den
    lam = np.clip([1.0 - b - c, b, c], 0.0, 1.0)
    return lam / lam.sum()


def blended_normal(surface: "Surface", p: np.ndarray, face: int) -> np.ndarray:
    """Unit normal at surface point p of ``face``: the barycentric blend of its vertex normals.

    Continuous over the surface and equal to the vertex normal at a vertex (the face
    normal where the blend vanishes).
    """
    corners = surface.F[face]
    A, B, C = surface.V[corners]
    n = barycentric(p, A, B, C) @ surface.vertex_normals[corners]
    norm = np.linalg.norm(n)
    return n / norm if norm > 1e-12 else surface.normals[face]


def offset_point(surface: "Surface", p: np.ndarray, face: int, standoff: float) -> np.ndarray:
    """q = p + standoff * blended_normal(p): within ``standoff`` of the surface.

    Exactly ``standoff`` at vertices of convex parts, ``standoff * cos(angle(n, face
    normal))`` inside faces; continuous, so the flying points are too.
    """
    if standoff <= 0:
        return p.copy()
    return p + standoff * blended_normal(surface, p, face)


def surface_step(surface: "Surface", p: np.ndarray, face: int, q: np.ndarray, direction: np.ndarray, step: float,
                 standoff: float, rng: np.random.Generator, retries: int = 8) -> tuple[np.ndarray, int, np.ndarray]:
    """Move the surface point p (on ``face``) along a tangent direction; (p', face', q') with |q' - q| <= step.

    p' is the closest surface point to p + scale * step * direction; scale starts at 1 and
    shrinks (by step / |q' - q|, at most halving, up to 40 times) while the flying point
    moves more than ``step`` (curvature under the stand-off, normal jumps where parts of
    the mesh touch). When the direction never fits, up to ``retries`` random tangent
    directions are tried; then the agent stays put for this step.
    """
    n = blended_normal(surface, p, face)
    for attempt in range(retries + 1):
        scale = 1.0
        for _ in range(40):
            p1, f1 = surface.closest_point(p + scale * step * direction, face)
            q1 = offset_point(surface, p1, f1, standoff)
            moved = np.linalg.norm(q1 - q)
            if moved <= step and (moved > 1e-3 * step or attempt == retries):
                return p1, f1, q1
            if moved <= step:
                break  # no progress: try another direction
            scale *= min(max(step / moved, 0.5), 0.999)
        r = rng.standard_normal(3)
        direction = unit_or_random(r - (r @ n) * n, rng)
    return p, face, q


def refine(V: np.ndarray, F: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Subdivide (same surface, no T-junctions) until every edge is at most sigma.

    The field and the footprints need vertices at the footprint's scale (CAD meshes have
    triangles spanning whole faces); the edge bound is raised to keep about MAX_FACES faces.
    """

    _, areas = face_normals_areas(V, F)
    max_edge = max(sigma, np.sqrt(4 * areas.sum() / (np.sqrt(3) * MAX_FACES)))
    P = V[F]
    longest = np.max(np.linalg.norm(P - np.roll(P, 1, axis=1), axis=2))
    if longest <= max_edge:
        return V, F
    V2, F2 = subdivide_to_size(V, F, max_edge=max_edge, max_iter=30)
    return np.asarray(V2, dtype=float), np.asarray(F2, dtype=np.int64)


def mesh_start(task: Task, surface_points: np.ndarray) -> np.ndarray:
    """task.start, or the surface point of the heaviest sample (the first on ties)."""
    if task.start is not None:
        return np.asarray(task.start, dtype=float)
    return surface_points[int(np.argmax(task.weights))]


class MeshSetup:
    """What every run of the sweep on a mesh shares: the refined surface, the samples' surface
    points, and the factorizations of beta M + alpha L (one per alpha, made on first use)."""

    def __init__(self, task: Task):
        V, F = refine(*weld(np.asarray(task.mesh[0], dtype=float), np.asarray(task.mesh[1], dtype=np.int64)),
                      task.sigma)
        self.surface = Surface(V, F)
        self.extent = self.surface.extent
        samples = np.asarray(task.samples, dtype=float)
        if task.normals is not None:
            self.surface_points = samples - task.standoff * np.asarray(task.normals, dtype=float)
        else:
            self.surface_points = self.surface.project(samples)
        self._solvers = {}

    def solver(self, alpha: float, beta: float = BETA):
        if (alpha, beta) not in self._solvers:
            self._solvers[alpha, beta] = splu((beta * self.surface.M + alpha * self.surface.L).tocsc())
        return self._solvers[alpha, beta]


def mesh_path(task: Task, length: float | None = None, footprint: float | None = None,
              setup: MeshSetup | None = None) -> tuple[np.ndarray, dict]:
    """(T, 3) HEDAC trajectory over the mesh surface, at the stand-off, and the constants used
    (length = sqrt(alpha / beta), default 0.2 D; footprint std, default task.sigma)."""
    setup = setup or MeshSetup(task)
    surface = setup.surface
    length = 0.2 * setup.extent if length is None else length
    footprint = task.sigma if footprint is None else footprint
    alpha, beta = alpha_of(length), BETA
    lu = setup.solver(alpha, beta)
    target = surface.target_density(setup.surface_points, np.asarray(task.weights, dtype=float), footprint)
    coverage = TimeAverage(target.shape)
    rng = np.random.default_rng(task.seed)
    p, face = surface.closest_point(mesh_start(task, setup.surface_points))
    q = offset_point(surface, p, face, task.standoff)
    path = np.empty((task.horizon, 3))
    path[0] = q
    for t in range(1, task.horizon):
        coverage.add(surface.footprint(p, footprint))
        u = lu.solve(surface.mass * source_density(target, coverage.density, surface.mass))
        g = surface.gradient_at(p, face, u)
        n = blended_normal(surface, p, face)  # tilts towards the next face near sharp edges
        tangent = g - (g @ n) * n
        if np.linalg.norm(tangent) <= 1e-300:
            r = rng.standard_normal(3)
            tangent = r - (r @ n) * n
        p, face, q = surface_step(surface, p, face, q, unit_or_random(tangent, rng), task.step, task.standoff, rng)
        path[t] = q
    return path, {"vertices": len(surface.V), "input_vertices": len(task.mesh[0]), "alpha": alpha, "beta": beta,
                  "field_length": length, "footprint": footprint}


def mesh_runs(task: Task):
    """The tuning sweep on a mesh: (params, run) for every length x footprint."""
    setup = MeshSetup(task)
    for a in LENGTH_SWEEP:
        for f in FOOTPRINT_SWEEP:
            yield ({"length_fraction": a, "footprint_factor": f},
                   lambda a=a, f=f: mesh_path(task, a * setup.extent, f * task.sigma, setup))


def run(task: Task) -> Result:
    """HEDAC on a 2-D box (grid) or a mesh, tuned by the sweep (see the module docstring); NotApplicable
    otherwise. seconds: the whole sweep with every set-up."""
    if task.bounds is not None and task.dim == 2:
        runs = grid_runs
    elif task.mesh is not None and task.dim == 3:
        runs = mesh_runs
    else:
        raise NotApplicable("HEDAC needs a 2-D box (bounds) or a mesh")
    t0 = time.perf_counter()
    path, info, records = sweep(runs(task), mmd2_score(task))
    seconds = time.perf_counter() - t0
    info.update(tuned_by="mmd2 on the task's samples (lowest kept)", sweep=records, sweep_runs=len(records),
                sweep_seconds=seconds)
    return Result(paths=path[None], seconds=seconds, info=info)
