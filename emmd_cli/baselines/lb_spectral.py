"""Laplace-Beltrami spectral ergodic metric on meshes, and a baseline that minimizes it.

Basis: the K lowest eigenpairs of the generalized problem L phi = lambda M phi. L and
M are the ``robust_laplacian`` (intrinsic Delaunay cotan) stiffness and lumped mass
matrices of the mesh. Eigenvalues are in 1 / length^2 (domain units) and sorted
ascending. The first is ~0 and its eigenvector is constant and positive. The vectors
are M-orthonormal (Phi^T M Phi = I).

Metric (spectral multiscale coverage on a surface):

    phi_k = sum_j w_j f_k(s_j)           target coefficients (samples s_j, weights w_j)
    c_k   = mean_t f_k(x_t)              trajectory coefficients (all agents and times)
    E     = sum_k (1 + lambda_k)^(-s) (c_k - phi_k)^2,   s = (d + 1) / 2 = 1.5 (d = 2)

Scoring (:func:`spectral_metric`, used for every method on meshes) evaluates f_k at
a 3-D point x as follows. x is projected to its closest point p on the mesh, and f_k
is interpolated barycentrically on the face that holds p (piecewise linear, exact at
the vertices). Samples and paths pushed off the surface by ``task.standoff`` are moved
back to the surface by this projection, so the normals are not used. The closest face
is searched among the faces around the :data:`VERTEX_CANDIDATES` nearest vertices and
the :data:`FACE_CANDIDATES` faces with the nearest centroids (cKDTrees). That is exact
on reasonable meshes (it matched a brute-force search on the bunny). On meshes with
very uneven triangle sizes it may miss the closest face.

Optimizing (:func:`run`): the barycentric values have kinks at every edge, and the
strong-Wolfe line search of the NCG solver fails on them. So the baseline minimizes a
smooth stand-in: the same metric with f_k interpolated by tapered Gaussian weights
of the k = :data:`NEIGHBOURS` nearest vertices v_1..v_{k+1}, with
h = :data:`WIDTH_FACTOR` x the median edge length:

    g_i = exp(-|x - v_i|^2 / (2 h^2)),   w_i = g_i - g_{k+1}   (i <= k),
    f(x) = sum_i w_i f(v_i) / sum_i w_i.

Subtracting g_{k+1} makes the weight of a vertex 0 at the moment it leaves the
neighbour set, so f is continuous and the gradient exists almost everywhere. On a flat
patch, a stand-off along the normal scales every g_i by the same factor, and that
factor cancels in f. The cost is

    T E_smooth(x) / E_smooth(x0) + SURFACE_WEIGHT sum_t ((dist_t - standoff) / sigma)^2
    + smoothness sum_t |dx_t|^2   (internal coordinates, as the planner)

subject to the step bound. The surface term uses the exact distance to the mesh. It
keeps the path on the stand-off shell. Without it, points would sink into the object,
where either interpolation still credits them with coverage of the surface nearby.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass

import numpy as np
import robust_laplacian
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
import trimesh
from scipy.spatial import cKDTree

from emmd_cli import defaults
from emmd_cli.baselines import NotApplicable, Result, Task
from emmd_cli.solver.optimize import optimize
from emmd_cli.pipelines import point
from emmd_cli.solver.settings import SolverSettings
from emmd_cli.geometry.proximity import closest_on_triangles

DEFAULT_K = 120          # eigenpairs (fewer if the mesh has fewer vertices)
SURFACE_DIM = 2          # s = (SURFACE_DIM + 1) / 2 = 1.5 by default
VERTEX_CANDIDATES = 4    # closest-face search: faces around this many nearest vertices ...
FACE_CANDIDATES = 8      # ... and this many faces with the nearest centroids
CHUNK = 4096             # points per chunk in the closest-face search
NEIGHBOURS = 16          # vertices in the smooth interpolation (one more sets the taper)
WIDTH_FACTOR = 0.5       # its Gaussian width h = WIDTH_FACTOR x median edge length
SURFACE_WEIGHT = 1.0     # weight of ((distance - standoff) / sigma)^2 per path point
MAX_ITER = 300           # NCG iterations of the AL solver
TOL = 1e-3               # feasibility: steps <= step (1 + TOL)
_CACHE: dict = {}        # bases, keyed by the mesh bytes and K
_CACHE_SIZE = 4
_TARGETS: dict = {}      # scoring target coefficients, keyed by basis and sample bytes
_TARGETS_SIZE = 8


@dataclass(frozen=True)
class Basis:
    """Eigenpairs of a mesh and what the interpolations need.

    values (K,) in 1 / length^2, ascending; vectors (n, K), M-orthonormal; mass:
    (n, n) sparse lumped mass matrix (areas, length^2); vertices (n, 3); faces
    (m, 3); vertex_faces (n, v) faces around each vertex, padded with -1;
    vertex_tree / centroid_tree: cKDTrees over the vertices and the face centroids;
    width: h of the smooth interpolation (length); key: identifies mesh and K;
    seconds: wall-clock time it took to build (charged to every run that uses it, cached or not).
    """

    values: np.ndarray
    vectors: np.ndarray
    mass: scipy.sparse.spmatrix
    vertices: np.ndarray
    faces: np.ndarray
    vertex_faces: np.ndarray
    vertex_tree: cKDTree
    centroid_tree: cKDTree
    width: float
    key: tuple
    seconds: float = 0.0

    @property
    def K(self) -> int:
        return int(len(self.values))


def _digest(*arrays: np.ndarray) -> tuple:
    """A key for arrays by content: (sha1, shape) per array."""
    out = []
    for a in arrays:
        a = np.ascontiguousarray(a)
        out.append((hashlib.sha1(a.tobytes()).hexdigest(), a.shape, str(a.dtype)))
    return tuple(out)


def _eigenpairs(L, M, K: int) -> tuple[np.ndarray, np.ndarray]:
    """K lowest eigenpairs of L phi = lambda M phi, not yet normalized.

    Shift-invert eigsh just below 0. ARPACK gets a fixed start vector, so that the basis
    chosen inside a degenerate eigenspace is the same on every run. Dense if K is too
    close to the vertex count for ARPACK.
    """
    n = L.shape[0]
    if K >= n - 1:
        lam, Phi = scipy.linalg.eigh(L.toarray(), M.toarray())
        return lam[:K], Phi[:, :K]
    v0 = np.random.default_rng(0).random(n)
    return scipy.sparse.linalg.eigsh(L, k=K, M=M, sigma=-1e-8, which="LM", v0=v0)


def _rayleigh_ritz(L, M, Phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Re-solve within span(Phi): ascending values, vectors M-orthonormal to rounding."""
    A = Phi.T @ (L @ Phi)
    G = Phi.T @ (M @ Phi)
    lam, Q = scipy.linalg.eigh(0.5 * (A + A.T), 0.5 * (G + G.T))
    return lam, Phi @ Q


def _fix_signs(Phi: np.ndarray) -> np.ndarray:
    """Constant eigenvector positive; each other one with its entry of largest |value| positive."""
    big = Phi[np.argmax(np.abs(Phi), axis=0), np.arange(Phi.shape[1])]
    sign = np.where(big < 0, -1.0, 1.0)
    sign[0] = -1.0 if Phi[:, 0].sum() < 0 else 1.0
    return Phi * sign


def _median_edge(V: np.ndarray, F: np.ndarray) -> float:
    """Median edge length of the mesh (domain units)."""
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    return float(np.median(np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)))


def eigenbasis(vertices: np.ndarray, faces: np.ndarray, K: int = DEFAULT_K) -> Basis:
    """The K lowest Laplace-Beltrami eigenpairs of a triangle mesh (see :class:`Basis`)."""
    t0 = time.perf_counter()
    V = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64)
    L, M = robust_laplacian.mesh_laplacian(V, F)
    K = int(min(K, len(V)))
    lam, Phi = _rayleigh_ritz(L, M, _eigenpairs(L, M, K)[1])
    mesh = trimesh.Trimesh(V, F, process=False)
    return Basis(values=lam, vectors=_fix_signs(Phi), mass=M, vertices=V, faces=F,
                 vertex_faces=np.asarray(mesh.vertex_faces), vertex_tree=cKDTree(V),
                 centroid_tree=cKDTree(V[F].mean(axis=1)), width=WIDTH_FACTOR * _median_edge(V, F),
                 key=_digest(V, F) + (K,), seconds=time.perf_counter() - t0)


def cached_basis(vertices: np.ndarray, faces: np.ndarray, K: int = DEFAULT_K) -> Basis:
    """:func:`eigenbasis`, memoized on the bytes of the mesh and K (a few meshes are kept)."""
    V = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64)
    key = _digest(V, F) + (int(min(K, len(V))),)
    if key not in _CACHE:
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = eigenbasis(V, F, K)
    return _CACHE[key]


def _candidates(basis: Basis, X: np.ndarray) -> np.ndarray:
    """(N, C) candidate face indices for the closest point of each of X (N, 3)."""
    _, vi = basis.vertex_tree.query(X, k=min(VERTEX_CANDIDATES, len(basis.vertices)))
    _, fi = basis.centroid_tree.query(X, k=min(FACE_CANDIDATES, len(basis.faces)))
    vi, fi = vi.reshape(len(X), -1), fi.reshape(len(X), -1)
    cand = np.concatenate([basis.vertex_faces[vi].reshape(len(X), -1), fi], axis=1)
    return np.where(cand < 0, fi[:, :1], cand)  # padding -> a valid (repeated) face


def closest(basis: Basis, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest mesh points of X (N, 3): points (N, 3), face indices (N,), barycentric coordinates (N, 3)."""
    X = np.asarray(X, dtype=float)
    if len(X) > CHUNK:
        parts = [closest(basis, X[i:i + CHUNK]) for i in range(0, len(X), CHUNK)]
        return tuple(np.concatenate(p) for p in zip(*parts))
    cand = _candidates(basis, X)
    tri = basis.vertices[basis.faces[cand]]                      # (N, C, 3 corners, 3)
    pts = closest_on_triangles(X[:, None, :], tri[..., 0, :], tri[..., 1, :], tri[..., 2, :])
    best = np.argmin(np.sum((pts - X[:, None]) ** 2, axis=2), axis=1)
    rows = np.arange(len(X))
    face, p = cand[rows, best], pts[rows, best]
    bary = trimesh.triangles.points_to_barycentric(basis.vertices[basis.faces[face]], p)
    bary = np.clip(bary, 0.0, None)
    return p, face, bary / bary.sum(axis=1, keepdims=True)


def evaluate(basis: Basis, X: np.ndarray) -> np.ndarray:
    """Eigenfunctions (N, K) at points X (N, 3): barycentric at the closest mesh point (for scoring)."""
    _, face, bary = closest(basis, X)
    return np.einsum("ni,nik->nk", bary, basis.vectors[basis.faces[face]])


def _gaussian_weights(basis: Basis, X: np.ndarray):
    """Tapered Gaussian weights of the nearest vertices of X (N, 3), see the module docstring.

    Returns idx (N, k), w (N, k), dw (N, k, 3) and W (N,) = sum of w. The weights carry a
    common factor per point, exp(d_1^2 / 2h^2), and dw leaves out its derivative. The
    factor cancels in the normalized interpolation, and so does its derivative.
    """
    k = min(NEIGHBOURS, len(basis.vertices) - 1)
    dist, idx = basis.vertex_tree.query(X, k=k + 1)
    h2 = basis.width**2
    g = np.exp(-(dist**2 - dist[:, :1] ** 2) / (2.0 * h2))
    dg = -(X[:, None, :] - basis.vertices[idx]) * (g / h2)[:, :, None]
    w, dw = g[:, :k] - g[:, k:], dg[:, :k] - dg[:, k:]
    W = w.sum(axis=1)
    flat = W <= 1e-300  # all k + 1 vertices equidistant: uniform weights, zero gradient
    w[flat], dw[flat], W[flat] = 1.0, 0.0, float(k)
    return idx[:, :k], w, dw, W


def smooth_evaluate(basis: Basis, X: np.ndarray, grad: bool = False):
    """Eigenfunctions at X (N, 3), Gaussian-interpolated (for optimizing): (N, K), and (N, K, 3) with ``grad``."""
    X = np.asarray(X, dtype=float)
    if not grad and len(X) > CHUNK:
        return np.concatenate([smooth_evaluate(basis, X[i:i + CHUNK]) for i in range(0, len(X), CHUNK)])
    idx, w, dw, W = _gaussian_weights(basis, X)
    vals = basis.vectors[idx]                                          # (N, k, K)
    f = np.einsum("nk,nkj->nj", w, vals) / W[:, None]
    if not grad:
        return f
    df = np.einsum("nkd,nkj->njd", dw, vals - f[:, None, :]) / W[:, None, None]
    return f, df


def exponent(s: float | None) -> float:
    """The Sobolev exponent: s, or (d + 1) / 2 with d = 2 when None."""
    return 0.5 * (SURFACE_DIM + 1) if s is None else float(s)


def target_coefficients(basis: Basis, samples: np.ndarray, weights: np.ndarray, smooth: bool = False) -> np.ndarray:
    """phi_k = sum_j w_j f_k(s_j), with the weights normalized to sum to 1.

    ``smooth`` selects the Gaussian interpolation, which is used for optimizing.
    Scoring coefficients are memoized, because every method is scored against the same
    samples.
    """
    w = np.asarray(weights, dtype=float)
    if smooth:
        return (w / w.sum()) @ smooth_evaluate(basis, samples)
    key = basis.key + _digest(np.asarray(samples, dtype=float), w)
    if key not in _TARGETS:
        if len(_TARGETS) >= _TARGETS_SIZE:
            _TARGETS.pop(next(iter(_TARGETS)))
        _TARGETS[key] = (w / w.sum()) @ evaluate(basis, samples)
    return _TARGETS[key].copy()


def _metric(basis: Basis, f: np.ndarray, phi: np.ndarray, s: float) -> tuple[float, np.ndarray]:
    """E and the weighted residual a_k (c_k - phi_k) for eigenfunction values f (N, K)."""
    r = f.mean(axis=0) - phi
    ar = (1.0 + basis.values) ** (-s) * r
    return float(ar @ r), ar


def _smooth_metric_grad(basis: Basis, X: np.ndarray, phi: np.ndarray, s: float) -> tuple[float, np.ndarray]:
    """Smooth-interpolation E and dE/dX (N, 3) for trajectory points X (N, 3) (phi: smooth too)."""
    f, df = smooth_evaluate(basis, X, grad=True)
    value, ar = _metric(basis, f, phi, s)
    return value, (2.0 / len(X)) * np.einsum("k,nkd->nd", ar, df)


def spectral_metric(paths: np.ndarray, samples: np.ndarray, weights: np.ndarray, vertices: np.ndarray,
                    faces: np.ndarray, K: int = DEFAULT_K, s: float | None = None, basis: Basis | None = None) -> float:
    """The LB spectral ergodic metric of ``paths`` (A, T, 3) or (T, 3) against weighted samples.

    Closest-point barycentric interpolation (see the module docstring). A ``basis``
    from :func:`eigenbasis` skips the eigen-solve. Without one, the basis is computed
    from the mesh with K eigenpairs, or taken from the cache. s defaults to 1.5. The
    value is in 1 / length^2, the square of the eigenfunction units.
    """
    basis = basis or cached_basis(vertices, faces, K)
    X = np.asarray(paths, dtype=float).reshape(-1, np.shape(samples)[1])
    phi = target_coefficients(basis, samples, weights)
    return _metric(basis, evaluate(basis, X), phi, exponent(s))[0]


def _surface_term(X: np.ndarray, p: np.ndarray, standoff: float, scale: float) -> tuple[float, np.ndarray]:
    """sum ((|x - p| - standoff) / scale)^2 and its gradient in X (p: closest mesh points)."""
    diff = X - p
    d = np.linalg.norm(diff, axis=1)
    r = (d - standoff) / scale
    unit = diff / np.maximum(d, 1e-12)[:, None]
    return float(r @ r), (2.0 * r / scale)[:, None] * unit


def _setup(task: Task) -> point.PointSetup:
    """The planner's point-robot set-up: internal frame, constraints and initial tour."""
    return point.setup(task.samples, task.weights, task.sigma, task.step, task.horizon,
                       start=None if task.start is None else np.asarray(task.start, dtype=float).reshape(1, -1),
                       bounds=task.bounds, seed=task.seed)


def initial_path(task: Task) -> np.ndarray:
    """(1, T, 3) initial path in domain units: the planner's initial tour."""
    ps = _setup(task)
    return ps.to_domain(ps.z0)


def _clip_steps(X: np.ndarray, step: float) -> np.ndarray:
    """Greedy fix: walk the path (A, T, d) and shorten every step longer than ``step`` to ``step``.

    The first point stays. Each new point lies between the previous one and its
    original position, so a box that holds the path still holds it.
    """
    Y = X.copy()
    for a in range(Y.shape[0]):
        for t in range(1, Y.shape[1]):
            d = X[a, t] - Y[a, t - 1]
            n = np.linalg.norm(d)
            Y[a, t] = Y[a, t - 1] + (d * (step / n) if n > step else d)
    return Y


def _feasible(robot, z: np.ndarray) -> np.ndarray:
    """Remove violation the planner's projection left: greedy step clipping."""
    if robot.violation(z) > 0.0:
        z = _clip_steps(robot.states(z), robot.step * (1.0 - 1e-12)).ravel()
    return z


def run(task: Task) -> Result:
    """Minimize the LB spectral metric under the step bound (AL-NCG, PointRobot constraints).

    Internal coordinates are (x - sample mean) / sigma, as in the planner. The solver
    starts from the planner's initial tour. The cost is the smooth stand-in of the
    module docstring. The Gaussian-interpolated metric is normalized by its value on
    the initial path. Needs task.mesh. info: K, s, metric and initial_metric (the
    scoring metric, closest-point barycentric, of the result and of the initial path),
    basis_seconds (the eigenbasis build, included in the seconds even when cached), iterations, stop_reason, max_violation (in step units),
    interpolation.
    """
    if task.mesh is None:
        raise NotApplicable("lb-spectral needs a mesh domain")
    t0 = time.perf_counter()
    V, F = task.mesh
    basis = cached_basis(V, F, DEFAULT_K)
    t0 = time.perf_counter()  # the basis is charged at its build time, whether it came from the cache or not
    s = exponent(None)
    phi = target_coefficients(basis, task.samples, task.weights, smooth=True)
    ps = _setup(task)
    robot, centre, scale = ps.robot, ps.centre, ps.scale
    X0 = ps.to_domain(ps.z0)
    e0, _ = _smooth_metric_grad(basis, X0.reshape(-1, task.dim), phi, s)
    c = task.horizon / max(e0, 1e-300)

    def cost(z):
        X = z.reshape(-1, task.dim) * scale + centre
        e, ge = _smooth_metric_grad(basis, X, phi, s)
        q, gq = _surface_term(X, closest(basis, X)[0], task.standoff, scale)
        r, gr = robot.running_cost(z)
        return c * e + SURFACE_WEIGHT * q + r, scale * (c * ge + SURFACE_WEIGHT * gq).ravel() + gr

    settings = SolverSettings(max_iter=MAX_ITER, tol=TOL, smoothness=defaults.SMOOTHNESS, beta=defaults.BETA,
                              schedule=False, seed=task.seed)
    res = optimize(robot, lambda factor: cost, ps.z0, settings)
    z = _feasible(robot, res.z)
    paths = ps.to_domain(z)
    seconds = time.perf_counter() - t0 + basis.seconds
    score = lambda P: spectral_metric(P, task.samples, task.weights, V, F, basis=basis)  # noqa: E731
    info = {"K": basis.K, "s": s, "metric": score(paths), "initial_metric": score(X0),
            "basis_seconds": basis.seconds, "iterations": res.iterations, "stop_reason": res.stop_reason,
            "max_violation": float(robot.violation(z)),
            "interpolation": "closest-point barycentric (metric); tapered Gaussian (optimized)"}
    return Result(paths=paths, seconds=seconds, info=info)
