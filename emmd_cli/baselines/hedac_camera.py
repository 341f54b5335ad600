"""HEDAC for camera inspection of a structure by a UAV, with the drone's camera model.

Lengths are in the mesh's units, angles in radians, densities per sample (the samples are
area-uniform, so a sample's share is its share of the surface) and per voxel in 3-D.

The published method (Ivic, Crnkovic, Grbcic & Matlekovic, "Multi-UAV trajectory planning for 3D
visual inspection of complex structures", Automation in Construction 2023, arXiv 2204.10070) is
HEDAC (:mod:`emmd_cli.baselines.hedac`) in the 3-D space around the structure: a target density in
the volume, a potential from ``(beta - alpha Laplacian) u = s`` on a 3-D grid of the free space,
UAVs moving at constant speed along ``grad u``, collisions avoided with the distance field, and the
camera turned along the gradient of the distance to the structure (towards its nearest point). Its
coverage is a footprint in the volume, which the authors name as a limitation (volume coverage
only approximates what the camera sees of the surface). What this module does:

- coverage on the surface, from the camera: at each step the drone's camera model
  (:func:`emmd_cli.geometry.sensor.camera_seen`: range ``DEFAULT_RANGE_FACTOR x standoff``, half field of
  view ``DEFAULT_HALF_FOV``, incidence up to ``DEFAULT_MAX_INCIDENCE``, and ray-cast occlusion by the
  mesh) gives the surface samples in the image; the footprint
  ``phi`` weighs each by the cosine of its incidence and has unit mass; the coverage is the
  normalized time average ``c = sum_tau phi_tau / (number of frames that saw anything)``, unit mass
  (the paper's ``1 / t`` average, without the frames that saw nothing);
- target ``m``: the samples' utility weights (unit mass); source ``s = max(m - c, 0)^2`` per
  sample, normalized (the published form);
- field in 3-D, as published: each sample's source is put at its viewpoint (the sample pushed
  ``standoff`` along its normal, where the drone's targets are), spread by a Gaussian of std
  ``blur`` on a grid of about VOXELS cubic cells over the bounding box padded by the range, and
  ``(beta I + alpha L) u = s`` is solved on the free cells (L the 7-point graph Laplacian divided
  by the cell size squared, links between free cells only: zero flux, Neumann, at the walls of
  the free space); the cell gradients are central differences (one-sided next to a wall), and
  the UAV's is their trilinear blend over the free cells around it;
- free space, the band: points at distance between ``inner = clearance + CHECK / 2`` (CHECK =
  CHECK_FRACTION x clearance; clearance by default the drone's, half the stand-off) and the camera
  range from the structure (exact distances; the cells inside the bodies are excluded by winding
  numbers); beyond the range the camera sees nothing;
- motion at constant speed, the paper's wall correction made exact: the direction ``grad u /
  |grad u|``, with its component out of the band removed at a wall (renormalized), one step of
  ``task.step``; a point that leaves the band is pushed back along the distance gradient and the
  step recut to ``|q[t+1] - q[t]| <= task.step``; the step is accepted when points CHECK apart
  along the segment are all at least ``inner`` from the mesh, which keeps the whole segment at
  least the clearance away (the distance is 1-Lipschitz); else it is halved, then random
  directions are tried, and the UAV hovers for that step when nothing fits;
- camera direction: the paper's (towards the nearest surface point) is one candidate, with the
  previous direction, the directions to the AIM_CANDIDATES visible samples of highest source and
  to their source-weighted mean; each is turned from the previous view by at most the turn bound
  (the drone's, ``defaults.MAX_TURN`` radians per step, unless given) and the one whose image
  holds the most source is taken (ours: the paper aims at the nearest surface, having no target
  on the surface);
- tuning, a sweep: ``sqrt(alpha / beta)`` in LENGTH_SWEEP x D (D the largest side of the mesh's
  bounding box; beta = 1, only the ratio matters) times ``blur`` in BLUR_SWEEP x ``task.sigma``;
  the run with the highest seen utility share (the same camera model, on the task's own samples)
  is kept; ``Result.info["sweep"]`` lists every run (values, share, seconds) and
  ``Result.seconds`` includes the whole sweep and all set-up (distances, Laplacian,
  factorizations).

Differences from the paper besides the coverage: one UAV (the paper flies several), no
second-order dynamics or smoothing of the path, a fixed step per time step (the step bound).

Result: ``paths`` (1, T, 3) camera positions; ``info["views"]`` (T lists of 3) unit view
directions, so the plan can be scored like the drone's (``camera_metrics(surface, normals,
weights, paths[0], views, range)``). :func:`run_problem` runs it on a drone ``PlanProblem``.
One UAV (the paper flies several).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from scipy.ndimage import gaussian_filter
from scipy.sparse.linalg import splu

from emmd_cli import defaults
from emmd_cli.baselines import NotApplicable, Result, Task, unit_or_random
from emmd_cli.baselines.hedac import BETA, alpha_of, source_density, sweep
from emmd_cli.geometry.sensor import (DEFAULT_HALF_FOV, DEFAULT_MAX_INCIDENCE, DEFAULT_RANGE_FACTOR, camera_metrics,
                                      camera_seen)
from emmd_cli.geometry.proximity import MeshQuery
from emmd_cli.geometry.visibility import as_occluder

LENGTH_SWEEP = (0.05, 0.1, 0.2, 0.4, 0.8)  # sqrt(alpha / beta) tried, as fractions of the mesh's largest side D
BLUR_SWEEP = (0.5, 1.0)  # std of the source's spread on the grid tried, as multiples of task.sigma
VOXELS = 60_000     # cells of the 3-D grid over the padded bounding box (the cell size follows)
MIN_BAND_CELLS = 4  # and at least this many cells across the band between clearance and range
AIM_CANDIDATES = 12  # visible samples of highest source whose directions are tried as views
PULLBACK = 1e-6     # relative margin inside the band when a step is pushed back into it
CHECK_FRACTION = 0.2  # segments are checked at points this x clearance apart; the band starts CHECK / 2 out
WALL = 0.02         # within this share of a wall of the band, a direction that leaves it is made tangential


class Camera:
    """The drone's camera model on the surface samples (surface points S, unit normals N)."""

    def __init__(self, surface: np.ndarray, normals: np.ndarray, max_range: float, mesh=None,
                 half_fov: float = DEFAULT_HALF_FOV, max_incidence: float = DEFAULT_MAX_INCIDENCE):
        self.S, self.N = np.asarray(surface, dtype=float), np.asarray(normals, dtype=float)
        self.range, self.half_fov = float(max_range), float(half_fov)
        # the sensor's keywords for camera_seen; ray casts through the mesh (None: no occlusion)
        self.extra = {"half_fov": self.half_fov, "max_incidence": float(max_incidence), "mesh": as_occluder(mesh)}

    def visible(self, q: np.ndarray) -> np.ndarray:
        """Boolean (M,): in range, facing q and not occluded: what a camera at q could see, any direction
        (two opposite cameras at q with cones a little wider than half the sphere)."""
        return camera_seen(self.S, self.N, np.stack([q, q]), np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]),
                           self.range, **{**self.extra, "half_fov": 0.5 * np.pi + 0.01})

    def seen(self, positions: np.ndarray, views: np.ndarray) -> np.ndarray:
        """Boolean (M,): seen by some camera of the trajectory (the metric's own call)."""
        return camera_seen(self.S, self.N, positions, views, self.range, **self.extra)

    def metrics(self, weights, positions, views) -> dict:
        return camera_metrics(self.S, self.N, weights, positions, views, self.range, **self.extra)


class Space:
    """The free space around the structure on a voxel grid, with its Laplacian and factorizations.

    Cells (i, j, k) have centres ``lo + (index + 1/2) h``; a cell is free when its centre is at
    signed distance in [clearance, far] from the mesh.
    """

    def __init__(self, query: MeshQuery, clearance: float, far: float, voxels: int | None = None):
        voxels = VOXELS if voxels is None else voxels
        V = query.V
        pad = far + 1e-9 * max(1.0, float(np.max(np.abs(V))))
        lo, hi = V.min(axis=0) - pad, V.max(axis=0) + pad
        h = min(float(np.cbrt(np.prod(hi - lo) / voxels)), (far - clearance) / MIN_BAND_CELLS)
        self.shape = tuple(int(n) for n in np.maximum(np.ceil((hi - lo) / h), 1))
        self.lo, self.h = lo, h
        axes = [lo[a] + (np.arange(self.shape[a]) + 0.5) * h for a in range(3)]
        C = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        d, _ = query.signed(C)
        self.free = ((d >= clearance) & (d <= far)).reshape(self.shape)
        if not self.free.any():
            raise NotApplicable("hedac-camera: no free space between the clearance and the camera range")
        self.index = np.full(self.shape, -1, dtype=np.int64)
        self.index[self.free] = np.arange(int(self.free.sum()))
        self.L = self._laplacian()
        self._solvers = {}

    def _laplacian(self) -> sp.csr_matrix:
        """7-point graph Laplacian of the free cells (links between free neighbours only), / h^2, PSD."""
        rows, cols = [], []
        for a in range(3):
            lo_sl = [slice(None)] * 3
            hi_sl = [slice(None)] * 3
            lo_sl[a], hi_sl[a] = slice(0, -1), slice(1, None)
            i, j = self.index[tuple(lo_sl)], self.index[tuple(hi_sl)]
            both = (i >= 0) & (j >= 0)
            rows.append(i[both])
            cols.append(j[both])
        r, c = np.concatenate(rows), np.concatenate(cols)
        n = int(self.free.sum())
        W = sp.csr_matrix((np.ones(len(r)), (r, c)), shape=(n, n))
        W = W + W.T
        return (sp.diags(np.asarray(W.sum(axis=1)).ravel()) - W).tocsr() / self.h**2

    def solver(self, alpha: float, beta: float = BETA):
        """``solve(s) -> u`` on the free cells for (beta I + alpha L) u = s (factorized once per alpha)."""
        if (alpha, beta) not in self._solvers:
            A = (beta * sp.identity(self.L.shape[0]) + alpha * self.L).tocsc()
            self._solvers[alpha, beta] = splu(A).solve
        return self._solvers[alpha, beta]

    def splat(self, points: np.ndarray, values: np.ndarray, blur: float) -> np.ndarray:
        """Values at points spread trilinearly on the cells, blurred by a Gaussian of std ``blur``, kept on
        the free cells and scaled to unit sum: a vector over the free cells."""
        grid = np.zeros(self.shape)
        f = np.clip((points - self.lo) / self.h - 0.5, 0, np.array(self.shape) - 1)
        i0 = np.minimum(f.astype(np.int64), np.maximum(np.array(self.shape) - 2, 0))
        t = f - i0
        for corner in np.ndindex(2, 2, 2):
            c = np.asarray(corner)
            w = np.prod(np.where(c == 1, t, 1 - t), axis=1)
            idx = np.minimum(i0 + c, np.array(self.shape) - 1)
            np.add.at(grid, tuple(idx.T), w * values)
        if blur > 0:
            grid = gaussian_filter(grid, blur / self.h, mode="constant")
        s = grid[self.free]
        total = s.sum()
        return s / total if total > 0 else np.full(len(s), 1.0 / len(s))

    def gradients(self, u: np.ndarray) -> np.ndarray:
        """Per-cell gradient (nx, ny, nz, 3) of u (on the free cells): central differences between free
        neighbours, one-sided where one neighbour is blocked, zero where both are (NaN on blocked cells)."""
        U = np.full(self.shape, np.nan)
        U[self.free] = u
        G = np.full(self.shape + (3,), np.nan)
        for a in range(3):
            P = np.pad(U, [(1, 1) if b == a else (0, 0) for b in range(3)], constant_values=np.nan)
            sl = [slice(None)] * 3
            sl[a] = slice(2, None)
            fwd = P[tuple(sl)]
            sl[a] = slice(0, -2)
            bwd = P[tuple(sl)]
            both = np.isfinite(fwd) & np.isfinite(bwd)
            g = np.where(both, (fwd - bwd) / (2 * self.h), 0.0)
            g = np.where(np.isfinite(fwd) & ~both, (fwd - U) / self.h, g)
            g = np.where(np.isfinite(bwd) & ~both, (U - bwd) / self.h, g)
            G[..., a] = np.where(self.free, g, np.nan)
        return G

    def gradient_at(self, G: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Trilinear interpolation of the cell gradients at x over the free cells among the 8 around it."""
        n = np.array(self.shape)
        f = np.clip((x - self.lo) / self.h - 0.5, 0, n - 1)
        i0 = np.minimum(f.astype(np.int64), np.maximum(n - 2, 0))
        t = f - i0
        acc, wsum = np.zeros(3), 0.0
        for corner in np.ndindex(2, 2, 2):
            c = np.asarray(corner)
            idx = tuple(np.minimum(i0 + c, n - 1))
            if not self.free[idx]:
                continue
            w = float(np.prod(np.where(c == 1, t, 1 - t)))
            acc += w * G[idx]
            wsum += w
        return acc / wsum if wsum > 0 else acc


def turn_towards(v: np.ndarray, target: np.ndarray, turn: float) -> np.ndarray:
    """The unit vector turned from unit v towards unit target by at most ``turn`` radians (geodesic)."""
    c = float(np.clip(v @ target, -1.0, 1.0))
    angle = np.arccos(c)
    if angle <= turn:
        return target
    axis = target - c * v
    norm = np.linalg.norm(axis)
    if norm < 1e-12:  # opposite: any perpendicular
        axis = np.cross(v, [1.0, 0.0, 0.0] if abs(v[0]) < 0.9 else [0.0, 1.0, 0.0])
        norm = np.linalg.norm(axis)
    axis /= norm
    out = np.cos(turn) * v + np.sin(turn) * axis
    return out / np.linalg.norm(out)


class Setup:
    """What every run of the sweep shares: the camera, the exact distances, the free space."""

    def __init__(self, task: Task, clearance: float | None = None, turn: float | None = None,
                 surface: np.ndarray | None = None, occlusion: bool = True):
        if task.mesh is None or task.normals is None or task.dim != 3 or not task.standoff > 0:
            raise NotApplicable("hedac-camera needs a mesh with normals and a positive stand-off")
        self.task = task
        self.V, self.F = (np.asarray(task.mesh[0], dtype=float), np.asarray(task.mesh[1], dtype=np.int64))
        self.query = MeshQuery(self.V, self.F)
        self.normals = np.asarray(task.normals, dtype=float)
        samples = np.asarray(task.samples, dtype=float)
        self.surface = samples - task.standoff * self.normals if surface is None else np.asarray(surface, float)
        self.viewpoints = samples
        self.weights = np.asarray(task.weights, dtype=float) / np.sum(task.weights)
        self.range = DEFAULT_RANGE_FACTOR * task.standoff
        self.clearance = defaults.CLEARANCE_FRACTION * task.standoff if clearance is None else float(clearance)
        self.check = CHECK_FRACTION * self.clearance if self.clearance > 0 else 0.05 * task.standoff
        self.inner = self.clearance + 0.5 * self.check
        self.turn = defaults.MAX_TURN if turn is None else float(turn)
        self.camera = Camera(self.surface, self.normals, self.range, (self.V, self.F) if occlusion else None)
        self.space = Space(self.query, self.inner, self.range)
        self.extent = float(np.max(np.ptp(self.V, axis=0)))

    def distance(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unsigned distances (n,) of points X (n, 3) to the mesh and unit directions (n, 3) away from it.

        Unsigned is enough on the way: the start is outside and every segment keeps the clearance,
        so no waypoint can be inside a body."""
        d, C = self.query.closest(X)
        with np.errstate(invalid="ignore", divide="ignore"):
            away = np.where(d[:, None] > 0, (np.reshape(X, (-1, 3)) - C) / d[:, None], 0.0)
        return d, away

    def feasible(self, q: np.ndarray, q1: np.ndarray) -> bool:
        """The segment q -> q1 keeps the clearance and q1 is within the range of the mesh.

        Checked at points CHECK apart (both ends included): each must be at least inner =
        clearance + CHECK / 2 from the mesh, so every point between them is at least the clearance
        (the distance is 1-Lipschitz), exactly and without a segment query."""
        n = max(int(np.ceil(np.linalg.norm(q1 - q) / self.check)), 1)
        d, _ = self.distance(q + np.linspace(0.0, 1.0, n + 1)[:, None] * (q1 - q))
        return bool(np.all(d >= self.inner) and d[-1] <= self.range)

    def into_band(self, x: np.ndarray) -> np.ndarray:
        """x moved along the distance gradient to the nearest point of the band [inner, range]."""
        d, away = self.distance(x)
        d, away = float(d[0]), away[0]
        if d < self.inner and d > 0:
            return x + (self.inner * (1 + PULLBACK) - d) * away
        if d > self.range:
            return x - (d - self.range * (1 - PULLBACK)) * away
        return x

    def tangential(self, q: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """The paper's correction at the walls of the band: without the component that leaves it, unit."""
        d, away = self.distance(q)
        d, n = float(d[0]), away[0]
        c = float(direction @ n)
        if (d <= self.inner * (1 + WALL) and c < 0) or (d >= self.range * (1 - WALL) and c > 0):
            t = direction - c * n
            norm = np.linalg.norm(t)
            return t / norm if norm > 1e-9 else direction
        return direction

    def move(self, q: np.ndarray, direction: np.ndarray, rng: np.random.Generator, retries: int = 8) -> np.ndarray:
        """One step from q: task.step along the (wall-corrected) direction, pushed back into the band and
        kept within the step bound; shorter steps, then random directions, if the segment is not clear;
        the UAV hovers when nothing fits."""
        step = self.task.step
        direction = self.tangential(q, direction)
        for attempt in range(retries + 1):
            scale = 1.0
            for _ in range(10):
                q1 = q + scale * step * direction
                for _ in range(3):  # the push back can lengthen the step: along the pushed direction again
                    q1 = self.into_band(q1)
                    moved = np.linalg.norm(q1 - q)
                    if moved <= step:
                        break
                    q1 = q + scale * step * (q1 - q) / moved
                if np.linalg.norm(q1 - q) <= step and self.feasible(q, q1):
                    return q1
                scale *= 0.5
            direction = self.tangential(q, unit_or_random(rng.standard_normal(3), rng))
        return q.copy()

    def start(self) -> np.ndarray:
        """task.start, or the viewpoint of the heaviest sample in the band (the heaviest overall if none)."""
        if self.task.start is not None:
            return np.asarray(self.task.start, dtype=float)
        d, _ = self.query.signed(self.viewpoints)
        ok = (d >= self.inner) & (d <= self.range)
        w = np.where(ok, self.weights, -np.inf) if ok.any() else self.weights
        return self.viewpoints[int(np.argmax(w))].copy()


def footprint_weights(camera: Camera, q: np.ndarray, view: np.ndarray, visible: np.ndarray) -> np.ndarray:
    """The image of a camera at q looking along view: cos(incidence) on the visible samples in its cone, else 0."""
    ray = camera.S - q
    dist = np.maximum(np.linalg.norm(ray, axis=1), 1e-300)
    unit = ray / dist[:, None]
    in_cone = unit @ view >= np.cos(camera.half_fov)
    cos_inc = np.clip(-np.einsum("mk,mk->m", unit, camera.N), 0.0, 1.0)
    return np.where(visible & in_cone, cos_inc, 0.0)


def choose_view(setup: Setup, q: np.ndarray, previous: np.ndarray | None, source: np.ndarray,
                visible: np.ndarray) -> np.ndarray:
    """The candidate view whose image holds the most source, turned from the previous view by at most the bound."""
    c = setup.query.closest(q)[1][0]
    candidates = [unit_or_random(c - q, np.random.default_rng(0))]  # the paper's: the nearest surface point
    if previous is not None:
        candidates.append(previous)
    vis = np.flatnonzero(visible & (source > 0))
    if len(vis):
        top = vis[np.argsort(-source[vis], kind="stable")[:AIM_CANDIDATES]]
        rays = setup.surface[top] - q
        candidates.extend(rays / np.maximum(np.linalg.norm(rays, axis=1, keepdims=True), 1e-300))
        mean = (source[vis, None] * (setup.surface[vis] - q)).sum(axis=0)
        if np.linalg.norm(mean) > 0:
            candidates.append(mean / np.linalg.norm(mean))
    if previous is not None:
        candidates = [turn_towards(previous, v, setup.turn) for v in candidates]
    gains = [float(source @ footprint_weights(setup.camera, q, v, visible)) for v in candidates]
    return candidates[int(np.argmax(gains))]


def camera_path(setup: Setup, length: float, blur: float | None = None) -> tuple[np.ndarray, dict]:
    """(T, 3) positions and, in the info, (T, 3) unit views of one HEDAC-camera run: sqrt(alpha / beta) =
    length, the source spread on the grid by a Gaussian of std ``blur`` (default task.sigma)."""
    task, space, camera = setup.task, setup.space, setup.camera
    alpha, beta = alpha_of(length), BETA
    blur = task.sigma if blur is None else blur
    solve = space.solver(alpha, beta)
    rng = np.random.default_rng(task.seed)
    target = setup.weights
    total, frames = np.zeros_like(target), 0
    q = setup.start()
    path, views = np.empty((task.horizon, 3)), np.empty((task.horizon, 3))
    view, hovered = None, 0
    for t in range(task.horizon):
        source = source_density(target, total / max(frames, 1))  # max(m - c, 0)^2, unit mass
        visible = camera.visible(q)
        view = choose_view(setup, q, view, source, visible)
        path[t], views[t] = q, view
        phi = footprint_weights(camera, q, view, visible)
        if phi.sum() > 0:  # a unit-mass footprint; the coverage is their mean over the frames that saw anything
            total += phi / phi.sum()
            frames += 1
        if t == task.horizon - 1:
            break
        u = solve(space.splat(setup.viewpoints, source_density(target, total / max(frames, 1)), blur))
        g = space.gradient_at(space.gradients(u), q)
        q1 = setup.move(q, unit_or_random(g, rng), rng)
        hovered += int(np.array_equal(q1, q))
        q = q1
    d = setup.query.signed(path)[0]
    return path, {"views": views, "alpha": alpha, "beta": beta, "field_length": length, "blur": blur,
                  "hovered_steps": hovered,
                  "min_distance": float(d.min()), "max_distance": float(d.max()),
                  "median_distance": float(np.median(d))}


def run_setup(setup: Setup) -> Result:
    """The sweep over sqrt(alpha / beta), the run with the highest seen utility share kept."""
    t0 = time.perf_counter()
    weights = setup.weights

    def score(path, info):
        return float(weights[setup.camera.seen(path, info["views"])].sum())

    runs = [({"length_fraction": a, "blur_factor": b},
             lambda a=a, b=b: camera_path(setup, a * setup.extent, b * setup.task.sigma))
            for a in LENGTH_SWEEP for b in BLUR_SWEEP]
    path, info, records = sweep(runs, score, name="seen_utility_share", higher=True)
    seconds = time.perf_counter() - t0
    space = setup.space
    info.update(setup.camera.metrics(weights, path, info["views"]))
    info.update(views=info["views"].tolist(), tuned_by="seen utility share on the task's samples (highest kept)",
                sweep=records, sweep_runs=len(records), clearance=setup.clearance, turn=setup.turn,
                grid=list(space.shape), cell=space.h, free_cells=int(space.free.sum()))
    return Result(paths=path[None], seconds=seconds, info=info)


def run(task: Task, clearance: float | None = None, turn: float | None = None) -> Result:
    """HEDAC-camera on a mesh task (NotApplicable otherwise); seconds include every set-up and the sweep."""
    t0 = time.perf_counter()
    setup = Setup(task, clearance, turn)
    res = run_setup(setup)
    res.seconds = time.perf_counter() - t0
    res.info["sweep_seconds"] = res.seconds
    return res


def run_problem(problem) -> Result:
    """HEDAC-camera on a drone ``PlanProblem`` (emmd_cli.pipelines): its samples, stand-off, step bound,
    seed, start, clearance and turn bound; the seen shares in the info are those of the drone's metrics."""
    dom = problem.domain
    cam = problem.camera
    task = Task(samples=problem.targets, weights=problem.weights, horizon=problem.horizon, step=problem.step,
                sigma=problem.sigma, seed=problem.solver.seed, mesh=dom.mesh, standoff=problem.standoff,
                normals=problem.normals, start=None if problem.start is None else problem.start[0])
    t0 = time.perf_counter()
    setup = Setup(task, None if cam is None else cam.clearance, None if cam is None else cam.turn,
                  surface=dom.surface)
    res = run_setup(setup)
    res.seconds = time.perf_counter() - t0
    res.info["sweep_seconds"] = res.seconds
    return res
