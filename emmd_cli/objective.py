"""The E-MMD objective: value and gradient through the Numba kernel sums.

    E(x)  = 1/N^2 sum_a sum_b k(x_a, x_b) - 2/N sum_a sum_j p_j k(x_a, w_j)
    MMD^2 = E(x) + sum_j sum_j' p_j p_j' k(w_j, w_j')

x are the N = agents * horizon trajectory points (one shared time average),
w_j the samples with weights p_j (sum 1). sigma is the RBF bandwidth, a length.

Every objective offers ``value_grad_poses(P, R) -> (E, dE/dP, dE/dD)``, the form the
solver loop (:func:`emmd_cli.solver.optimize.emmd_cost`) uses for every robot: P the positions,
R the rotations (None for points), D body rotation increments (R -> R Exp(D); None
for points), and ``mmd2_poses(P, R)``.
"""

from __future__ import annotations

import time
from functools import cached_property

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.kernels import cells, pose, rbf, se3
from emmd_cli.kernels.common import CUTOFF_SIGMAS, as_points3, default_blocks, row_sum, sample_blocks

E3 = np.array([0.0, 0.0, 1.0])


FIRST_ROWS = 1024        # rows of the first kernel call of a timed evaluation (smaller problems: one call)
CALL_SECONDS = 0.25      # then each call gets as many rows as take about this long
EVALUATIONS_AT_LEAST = 60  # a solve's time limit must leave room for this many objective evaluations


class EvaluationTooLong(InputError):
    """One evaluation of the objective took more than 1/EVALUATIONS_AT_LEAST of the solve's time limit (exit
    2: the problem is too large for the limit; a solve needs hundreds of evaluations)."""


def by_rows(run, n: int, time_limit: float | None, what: str, work=None) -> None:
    """``run(a0, a1)`` over consecutive row ranges covering 0..n-1; with a ``time_limit`` (seconds of the
    whole solve) the clock is read between calls, and past time_limit / EVALUATIONS_AT_LEAST
    :class:`EvaluationTooLong` is raised: a solve that cannot evaluate its objective that many times
    within its limit would stop before it got anywhere (20,000 agents on the bunny: minutes per
    evaluation). Without a limit, or for n <= FIRST_ROWS, one call. ``work``: a callable giving each row's
    relative cost (N,) (pairs it visits), so calls take about CALL_SECONDS even where rows differ a
    thousandfold; else rows are taken as equal. The ranges do not change the result (every row is
    computed alone, its sums in a fixed order)."""
    if time_limit is None or n <= FIRST_ROWS:
        run(0, n)
        return
    start, budget = time.monotonic(), time_limit / EVALUATIONS_AT_LEAST
    done = np.concatenate([[0.0], np.cumsum(np.ones(n) if work is None else np.asarray(work(), dtype=float) + 1.0)])
    a0, a1 = 0, FIRST_ROWS
    while a0 < n:
        t = time.monotonic()
        run(a0, a1)
        now = time.monotonic()
        if a1 < n and now - start > budget:
            raise EvaluationTooLong(
                f"one evaluation of the objective ({what}) takes more than {budget:.3g} s ({100 * a1 / n:.2g} % "
                f"done after {now - start:.3g} s), and the time limit of {time_limit:g} s needs room for "
                f"{EVALUATIONS_AT_LEAST} of them: lower --agents, --horizon or --samples, or raise --time-limit")
        rate = (done[a1] - done[a0]) / max(now - t, 1e-6)  # work per second in the last call
        target = done[a1] + min(2.0 * (done[a1] - done[a0]), rate * CALL_SECONDS)
        a0, a1 = a1, int(min(n, max(a1 + 1, np.searchsorted(done, target, side="right") - 1)))


def _nd_self_args(X: np.ndarray, sigma: float) -> tuple:
    """The arguments after the points that make :func:`rbf.cross_rows_nd` the self term of X (N, d),
    contiguous float64: X itself as the samples, one block, unit weights."""
    return (np.ascontiguousarray(X.T), np.ones(len(X)), X.min(axis=0)[:, None], X.max(axis=0)[:, None],
            np.array([0, len(X)]), sigma)


def _sorted_cells(X3: np.ndarray, sigma: float):
    """The cell grid of the self term over X3 (N, 3) and the points (3, N) in its sorted order."""
    g = cells.grid(X3, CUTOFF_SIGMAS * sigma)
    return g, np.ascontiguousarray(X3[g.order].T)


def self_sum_grad(X: np.ndarray, sigma: float) -> tuple[float, np.ndarray]:
    """S = sum_a sum_b k(x_a, x_b) (diagonal included) and dS/dX for points X (N, d), by the kernels of
    :class:`EMMD`'s self term (the cell-list kernel in 2-D and 3-D, the generic one otherwise)."""
    d = X.shape[1]
    if d > 3:
        X = np.ascontiguousarray(X, dtype=np.float64)
        rows, grad = rbf.cross_rows_nd(X, *_nd_self_args(X, sigma))
        return float(rows.sum()), 2.0 * grad  # each row's own derivative: the pair counts twice in S
    g, Xs = _sorted_cells(as_points3(X), sigma)
    S, g_sorted = rbf.self_sum_grad(Xs, g.cell, g.starts, g.dims, sigma)
    grad = np.empty_like(g_sorted)
    grad[g.order] = g_sorted
    return S, grad[:, :d]


SKIP_MIN_EXTENT = 10.0  # block skipping pays off when the samples span >= 10 bandwidths
SKIP_BLOCKS = ((10_000, 256), (None, 1024))  # samples per skip block: up to 10,000 samples, then beyond


def block_size(W3: np.ndarray, sigma: float) -> int:
    """Samples per skip block: blocks of 256 (1,024 from 10,000 samples) for domains many bandwidths wide,
    else one block.

    The inner loop over a block's samples vectorizes; a block's bounding box lets far blocks be skipped. Blocks
    of 16 (the earlier choice) skip more but leave loops too short to vectorize: measured on the 2-core AMD EPYC
    (T = 100 trajectory points, cross sums with gradients), 256 and 1,024 were 1.2-3.6x faster than 16 for the
    pose kernel on the turbine, the bunny and a 445-piece structure at 2,000, 20,000 and 100,000 samples, and for
    the RBF kernel on two box domains at 2,000 and 20,000 samples.
    """
    span = float(np.max(np.ptp(W3, axis=0))) if len(W3) else 0.0
    if span < SKIP_MIN_EXTENT * sigma:
        return max(1, len(W3))
    return next(block for limit, block in SKIP_BLOCKS if limit is None or len(W3) < limit)


class EMMD:
    """E-MMD against fixed weighted samples with an RBF kernel of bandwidth ``sigma``.

    Dimensions 2 and 3 use the 3-D kernels (2-D padded with z = 0) and a cell grid over the
    trajectory for its self term; any other dimension the generic kernel :func:`rbf.cross_rows_nd`.
    ``block``: samples per skip block (default :func:`block_size`).
    """

    def __init__(self, samples: np.ndarray, weights: np.ndarray, sigma: float, block: int | None = None,
                 time_limit: float | None = None):
        self.dim = samples.shape[1]
        self.time_limit = time_limit
        self.sigma = float(sigma)
        self._flat = self.dim <= 3
        W = as_points3(samples) if self._flat else np.ascontiguousarray(samples, dtype=np.float64)
        if block is None:
            block = block_size(W, sigma) if self._flat else len(W)
        order, blo, bhi, bstart = sample_blocks(W, block)
        self.Wt = np.ascontiguousarray(W[order].T)
        self.p = np.ascontiguousarray(np.asarray(weights, dtype=np.float64)[order])
        self._tree = (blo, bhi, bstart)

    def value_grad(self, X: np.ndarray) -> tuple[float, np.ndarray]:
        """E(x) and dE/dx for points X (N, dim)."""
        n = len(X)
        what = f"{n} points, {len(self.p)} samples"
        if not self._flat:
            X = np.ascontiguousarray(X, dtype=np.float64)
            self_args = _nd_self_args(X, self.sigma)
            rs, gs, rc, gc = np.zeros(n), np.zeros((n, self.dim)), np.zeros(n), np.zeros((n, self.dim))

            def run(a0, a1):
                rs[a0:a1], gs[a0:a1] = rbf.cross_rows_nd(X[a0:a1], *self_args)
                rc[a0:a1], gc[a0:a1] = rbf.cross_rows_nd(X[a0:a1], self.Wt, self.p, *self._tree, self.sigma)

            by_rows(run, n, self.time_limit, what)
            return rs.sum() / n**2 - 2.0 * rc.sum() / n, 2.0 * gs / n**2 - 2.0 * gc / n
        X3 = as_points3(X)
        g, Xs = _sorted_cells(X3, self.sigma)
        rs, gs_sorted, rc, gc = np.zeros(n), np.zeros((n, 3)), np.zeros(n), np.zeros((n, 3))

        def run(a0, a1):
            rbf.self_rows_grad(Xs, g.cell, g.starts, g.dims, self.sigma, a0, a1, rs, gs_sorted)
            rc[a0:a1], gc[a0:a1] = rbf.cross_rows_grad(X3[a0:a1], self.Wt, self.p, *self._tree, self.sigma)

        by_rows(run, n, self.time_limit, what, lambda: cells.neighbour_counts(g))
        grad = -2.0 * gc / n
        grad[g.order] += gs_sorted / n**2
        return row_sum(rs) / n**2 - 2.0 * row_sum(rc) / n, grad[:, : self.dim]

    def value_grad_poses(self, P: np.ndarray, R=None) -> tuple[float, np.ndarray, None]:
        e, g = self.value_grad(P)
        return e, g, None

    def cross_grad(self, X: np.ndarray) -> tuple[float, np.ndarray]:
        """sum_x sum_j p_j k(x, w_j) over points X (n, dim) and its gradient (n, dim)."""
        n = len(X)
        rc, gc = np.zeros(n), np.zeros((n, self.dim))
        if not n:
            return 0.0, gc
        if not self._flat:
            Xc = np.ascontiguousarray(X, dtype=np.float64)

            def run(a0, a1):
                rc[a0:a1], gc[a0:a1] = rbf.cross_rows_nd(Xc[a0:a1], self.Wt, self.p, *self._tree, self.sigma)
        else:
            X3 = as_points3(X)
            g3 = np.zeros((n, 3))

            def run(a0, a1):
                rc[a0:a1], g3[a0:a1] = rbf.cross_rows_grad(X3[a0:a1], self.Wt, self.p, *self._tree, self.sigma)

        by_rows(run, n, self.time_limit, f"{n} points, {len(self.p)} samples")
        return float(rc.sum()), (gc if not self._flat else g3[:, : self.dim])

    def cross_grad_poses(self, P: np.ndarray, R=None) -> tuple[float, np.ndarray, None]:
        return (*self.cross_grad(P), None)

    def mmd2_poses(self, P: np.ndarray, R=None) -> float:
        return self.mmd2(P)

    def value(self, X: np.ndarray) -> float:
        """E(x) (the gradient is computed and dropped: one kernel to keep, little extra work)."""
        return self.value_grad(X)[0]

    @cached_property
    def constant(self) -> float:
        """sum_j sum_j' p_j p_j' k(w_j, w_j') (computed once, O(M) memory)."""
        if not self._flat:
            rows, _ = rbf.cross_rows_nd(np.ascontiguousarray(self.Wt.T), self.Wt, self.p, *self._tree, self.sigma)
            return float(self.p @ rows)
        return float(rbf.sample_sum(self.Wt, self.p, *self._tree, self.sigma))

    def mmd2(self, X: np.ndarray) -> float:
        """MMD^2 between the time average of X and the weighted samples (>= 0 up to rounding)."""
        return self.value(X) + self.constant


class TimeVaryingEMMD:
    """E-MMD against a utility that changes with time: each point x_t against the weights of its time,

        E(x) = 1/N^2 sum_t sum_t' k(x_t, x_t') - 2/N sum_b sum_{t in b} sum_j p_j(b) k(x_t, w_j),

    with the time steps grouped into bins b (``bins`` (N,) the bin of each point). ``self_term``: an
    objective whose cross term is zero (one sample of weight 0), giving the self term; ``crosses``: one
    objective per bin (its weights p(b)), each giving ``cross_grad_poses`` over that bin's points. Points
    (:meth:`points`) and camera poses alike; the plain E-MMD when every bin has the same weights."""

    def __init__(self, self_term, crosses: list, bins: np.ndarray):
        self._self, self._bins, self.bins = self_term, list(crosses), np.asarray(bins)

    @classmethod
    def points(cls, samples: np.ndarray, weights: np.ndarray, bins: np.ndarray, sigma: float,
               time_limit: float | None = None) -> "TimeVaryingEMMD":
        """Points against samples (M, d) with each bin's weights (B, M) (each summing to 1), bandwidth sigma."""
        return cls(EMMD(samples[:1], np.zeros(1), sigma, time_limit=time_limit),
                   [EMMD(samples, w, sigma, time_limit=time_limit) for w in np.asarray(weights, float)], bins)

    def value_grad_poses(self, P: np.ndarray, R=None) -> tuple[float, np.ndarray, np.ndarray | None]:
        n = len(P)
        e, gP, gD = self._self.value_grad_poses(P, R)  # its cross term is 0 (a zero weight)
        for b, obj in enumerate(self._bins):
            rows = np.flatnonzero(self.bins == b)
            if not len(rows):
                continue
            c, gp, gd = obj.cross_grad_poses(P[rows], None if R is None else R[rows])
            e -= 2.0 * c / n
            gP[rows] -= 2.0 * gp / n
            if gD is not None:
                gD[rows] -= 2.0 * gd / n
        return e, gP, gD


def windowed_mmd2(objective_at, paths: np.ndarray, dt: float, rotations: np.ndarray | None = None,
                  window: int = 50, t0: float = 0.0) -> float:
    """The mean over consecutive windows of ``window`` steps of each window's MMD^2 (all agents' points
    ``paths`` (A, T, d), with their ``rotations`` (A, T, 3, 3) for camera poses) against the utility at the
    window's middle time: ``objective_at(t)`` (t in seconds) gives that objective."""
    T = paths.shape[1]
    values = []
    for a in range(0, T, window):
        b = min(T, a + window)
        obj = objective_at(t0 + 0.5 * (a + b - 1) * dt)
        R = None if rotations is None else rotations[:, a:b].reshape(-1, 3, 3)
        values.append(obj.mmd2_poses(paths[:, a:b].reshape(-1, paths.shape[2]), R))
    return float(np.mean(values))


class PoseEMMD:
    """E-MMD between camera poses and target poses with the pose kernel of :mod:`kernels.pose`.

    Poses are positions (N, 3) and unit viewing directions (N, 3); targets likewise
    with weights p. ``sigma_p`` is a length, ``sigma_r`` an angle in radians.
    """

    def __init__(self, positions: np.ndarray, directions: np.ndarray, weights: np.ndarray,
                 sigma_p: float, sigma_r: float, time_limit: float | None = None):
        self.time_limit = time_limit
        W3 = np.asarray(positions, dtype=np.float64)
        order, blo, bhi, bstart = sample_blocks(W3, block_size(W3, sigma_p))
        self.Wt = np.ascontiguousarray(W3[order].T)
        self.Vt = np.ascontiguousarray(np.asarray(directions, dtype=np.float64)[order].T)
        self.p = np.ascontiguousarray(np.asarray(weights, dtype=np.float64)[order])
        self._tree = (blo, bhi, bstart)
        self.sigma_p, self.sigma_r = float(sigma_p), float(sigma_r)
        self._blocks = default_blocks()

    def value_grad(self, P: np.ndarray, Z: np.ndarray):
        """E and its gradients with respect to positions and directions, each (N, 3)."""
        n = len(P)
        P = np.ascontiguousarray(P, dtype=np.float64)
        Z = np.ascontiguousarray(Z, dtype=np.float64)
        Pt, Zt = np.ascontiguousarray(P.T), np.ascontiguousarray(Z.T)
        partial, gbuf = pose.self_buffers(n, self._blocks)
        rc, gpc, gzc = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3))

        def run(a0, a1):
            pose.self_rows_grad(Pt, Zt, self._blocks, self.sigma_p, self.sigma_r, a0, a1, partial, gbuf)
            rc[a0:a1], gpc[a0:a1], gzc[a0:a1] = pose.cross_rows_grad(
                P[a0:a1], Z[a0:a1], self.Wt, self.Vt, self.p, *self._tree, self.sigma_p, self.sigma_r)

        by_rows(run, n, self.time_limit, f"{n} poses, {len(self.p)} targets", lambda: n - np.arange(n))
        s, gps, gzs = pose.self_total(partial, gbuf)
        c = row_sum(rc)
        return s / n**2 - 2.0 * c / n, gps / n**2 - 2.0 * gpc / n, gzs / n**2 - 2.0 * gzc / n

    def value_grad_poses(self, P: np.ndarray, R: np.ndarray):
        """E and its gradients in positions and body rotation increments; the view is z = R e3, so
        dE/dD = e3 x (R^T dE/dz)."""
        e, gP, gZ = self.value_grad(P, R[:, :, 2])
        return e, gP, np.cross(E3, np.einsum("tji,tj->ti", R, gZ))

    def cross_grad_poses(self, P: np.ndarray, R: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """sum_t sum_j p_j k(pose_t, target_j) over poses (positions P (n, 3), rotations R (n, 3, 3)) and its
        gradients in positions and body rotation increments."""
        n = len(P)
        P = np.ascontiguousarray(P, dtype=np.float64)
        Z = np.ascontiguousarray(R[:, :, 2], dtype=np.float64)
        rc, gp, gz = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3))

        def run(a0, a1):
            rc[a0:a1], gp[a0:a1], gz[a0:a1] = pose.cross_rows_grad(
                P[a0:a1], Z[a0:a1], self.Wt, self.Vt, self.p, *self._tree, self.sigma_p, self.sigma_r)

        by_rows(run, n, self.time_limit, f"{n} poses, {len(self.p)} targets")
        return row_sum(rc), gp, np.cross(E3, np.einsum("tji,tj->ti", R, gz))

    def mmd2_poses(self, P: np.ndarray, R: np.ndarray) -> float:
        return self.mmd2(P, R[:, :, 2])

    @cached_property
    def constant(self) -> float:
        return float(pose.sample_sum(self.Wt, self.Vt, self.p, *self._tree, self.sigma_p, self.sigma_r))

    def mmd2(self, P: np.ndarray, Z: np.ndarray) -> float:
        return self.value_grad(P, Z)[0] + self.constant


class SE3EMMD:
    """E-MMD between camera poses and target poses with the SE(3) kernels of :mod:`kernels.se3`.

    Targets: positions (M, 3) and rotations (M, 3, 3). ``sigma_p`` a length, ``sigma_r`` and
    ``sigma_roll`` radians. With a finite ``sigma_roll`` the log-map kernel

        k(A, B) = exp(-1/2 (|rho|^2 / sigma_p^2 + (phi_x^2 + phi_y^2) / sigma_r^2 + phi_z^2 / sigma_roll^2)),
        (rho, phi) = log(A^-1 B);

    with ``sigma_roll`` None (or infinite) the roll about the optical axis is free: the kernel sees
    the positions p and the optical axes z = R e3 only,

        k(A, B) = exp(-|p_a - p_b|^2 / (2 sigma_p^2) - (1 - z_a . z_b) / sigma_r^2),

    so rolling any pose about its own z axis leaves E unchanged and dE/dd_z = 0. That is the kernel of
    :class:`PoseEMMD` on the optical axes, so it is evaluated by it (one implementation, the pose kernel's
    speed); :mod:`emmd_cli.kernels.se3`'s docstring says why this form and not the log map without phi_z.
    """

    def __init__(self, positions, rotations, weights, sigma_p: float, sigma_r: float, sigma_roll: float | None = None,
                 time_limit: float | None = None):
        self.time_limit = time_limit
        self.sigma_p, self.sigma_r = float(sigma_p), float(sigma_r)
        self.inv_roll2 = 0.0 if sigma_roll is None else 1.0 / float(sigma_roll) ** 2
        rotations = np.asarray(rotations, dtype=np.float64)
        self._roll_free = None
        if self.inv_roll2 == 0.0:
            self._roll_free = PoseEMMD(positions, rotations[:, :, 2], weights, sigma_p, sigma_r, time_limit)
            return
        W3 = np.ascontiguousarray(positions, dtype=np.float64)
        order, blo, bhi, bstart = sample_blocks(W3, block_size(W3, sigma_p))
        self.Wp = np.ascontiguousarray(W3[order])
        self.Wr9 = np.ascontiguousarray(rotations[order].reshape(-1, 9))
        self.Wpt, self.Wrt = np.ascontiguousarray(self.Wp.T), np.ascontiguousarray(self.Wr9.T)
        self.p = np.ascontiguousarray(np.asarray(weights, dtype=np.float64)[order])
        self._tree = (blo, bhi, bstart)

    def value_grad(self, P: np.ndarray, R: np.ndarray):
        """E and its gradients (N, 3) in positions and in body rotation increments (R -> R Exp(d))."""
        if self._roll_free is not None:
            return self._roll_free.value_grad_poses(P, R)
        n = len(P)
        P = np.ascontiguousarray(P, dtype=np.float64)
        R9 = np.ascontiguousarray(np.asarray(R, dtype=np.float64).reshape(-1, 9))
        args = (self.sigma_p, self.sigma_r, self.inv_roll2)
        rs, rc = np.zeros(n), np.zeros(n)
        gps, gds, gpc, gdc = (np.zeros((n, 3)) for _ in range(4))

        def run(a0, a1):
            se3.self_rows_grad(P, R9, *args, a0, a1, rs, gps, gds)
            rc[a0:a1], gpc[a0:a1], gdc[a0:a1] = se3.cross_rows_grad(P[a0:a1], R9[a0:a1], self.Wp, self.Wr9, self.Wpt,
                                                                    self.Wrt, self.p,
                                                                    *self._tree, *args)

        by_rows(run, n, self.time_limit, f"{n} poses, {len(self.p)} targets")
        s, c = row_sum(rs), row_sum(rc)
        return s / n**2 - 2.0 * c / n, gps / n**2 - 2.0 * gpc / n, gds / n**2 - 2.0 * gdc / n

    value_grad_poses = value_grad

    def cross_grad_poses(self, P: np.ndarray, R: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """The cross term sum_t sum_j p_j k(pose_t, target_j) and its gradients (positions, body increments)."""
        if self._roll_free is not None:
            return self._roll_free.cross_grad_poses(P, R)
        n = len(P)
        P = np.ascontiguousarray(P, dtype=np.float64)
        R9 = np.ascontiguousarray(np.asarray(R, dtype=np.float64).reshape(-1, 9))
        rc, gp, gd = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3))

        def run(a0, a1):
            rc[a0:a1], gp[a0:a1], gd[a0:a1] = se3.cross_rows_grad(
                P[a0:a1], R9[a0:a1], self.Wp, self.Wr9, self.Wpt, self.Wrt, self.p, *self._tree,
                self.sigma_p, self.sigma_r, self.inv_roll2)

        by_rows(run, n, self.time_limit, f"{n} poses, {len(self.p)} targets")
        return row_sum(rc), gp, gd

    @cached_property
    def constant(self) -> float:
        if self._roll_free is not None:
            return self._roll_free.constant
        return float(se3.sample_sum(self.Wp, self.Wr9, self.p, *self._tree, self.sigma_p, self.sigma_r,
                                    self.inv_roll2))

    def mmd2(self, P: np.ndarray, R: np.ndarray) -> float:
        return self.value_grad(P, R)[0] + self.constant

    mmd2_poses = mmd2
