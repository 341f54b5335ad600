"""Receding-horizon replanning: a window of W steps planned again after every batch of executed states.

:class:`Replanner` keeps what has been executed as fixed history in the time average (as ``--flown`` does,
:func:`emmd_cli.pipelines.point.with_history`), plans the next W states from the last executed one, and
warm-starts each window from the previous one shifted by the states executed since (the augmented
Lagrangian's multipliers carried over); the final projection runs only when the window breaks a bound
beyond the tolerance. The kernels stay compiled between windows; the history's constant terms (its self
sum and its cross sum with the samples) are updated incrementally with each executed state (O(M + H) per
state), so the reported MMD^2 of history plus window needs no sum over the whole history again.
New samples or weights (a changed world) rebuild the objective and recompute the history's cross sum; so does
a hidden term of the spec (a ``reveal_radius``), left out of the known utility until an executed state comes
within its radius.
Point robots (kinematic, one agent); lengths in the domain's units, times in seconds.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.objective import EMMD, TimeVaryingEMMD
from emmd_cli.pipelines.point import following, point_verdict, setup, time_bins, with_history
from emmd_cli.pipelines.types import CAMERA_REACH, PlanProblem, reach_of
from emmd_cli.trajectory import Trajectory
from emmd_cli.solver.lagrangian import Multipliers
from emmd_cli.solver.optimize import emmd_cost, optimize, projected

WINDOW_ITER = 40   # NCG iterations per window (warm-started: a window moves little between messages)
MAX_EXECUTED = 10_000    # executed states per message
MAX_HISTORY = 100_000    # executed states over one loop (each window's cost grows with them)
MAX_SAMPLES = 100_000    # samples of a message's new world


def _kernel_sum(A: np.ndarray, B: np.ndarray, wB: np.ndarray, sigma: float) -> float:
    """sum_a sum_b wB_b k(a, b) for the RBF kernel of bandwidth sigma (the objective's parallel kernels)."""
    if not len(A) or not len(B):
        return 0.0
    return EMMD(B, wB, sigma).cross_grad(A)[0]


def retraced(n: int, k: int) -> np.ndarray:
    """Indices (n,) of a window of n states moved on by k < n executed states: its states from k on, then k
    that retrace its last steps backwards (as a path that turns back; back and forth when k is longer than
    what is left)."""
    m = n - 1 - k
    bounce = np.arange(1, k + 1) % (2 * m) if m else np.zeros(k, dtype=int)
    return np.concatenate([np.arange(k, n), n - 1 - np.where(bounce <= m, bounce, 2 * m - bounce)])


def shifted(Z: np.ndarray, k: int, start: np.ndarray) -> np.ndarray:
    """The window Z (n, d) (internal units) moved on by k < n executed states (:func:`retraced`), the new start
    first: the new tail keeps every step within the bound and stays on the domain (repeating the last state
    piles points onto one that repel and break the step bounds; going on straight leaves a surface for where
    no sample pulls)."""
    Z = Z[retraced(len(Z), k)]
    Z[0] = start
    return Z


def within_steps(Z: np.ndarray, robot) -> np.ndarray:
    """Z (n, d) (internal units) with every step longer than the bound shortened to it along its direction and
    the rest of the path carried along (one pass from the first state, the start where it is fixed), then
    clipped into the box bounds (a projection onto a box lengthens no step): the step and box bounds hold
    exactly, the path moves by the sum of the excesses. The replanner's cheap repair of the few per cent a
    warm-started window overshoots."""
    if robot.start is not None:
        Z = np.vstack([robot.start[:1], Z[1:]])
    D = np.diff(Z, axis=0)
    length = np.linalg.norm(D, axis=1, keepdims=True)
    bound = robot.step * (1.0 - 1e-9)
    D = np.where(length > bound, D * (bound / np.maximum(length, 1e-300)), D)
    Z = np.vstack([Z[:1], Z[0] + np.cumsum(D, axis=0)])
    return Z if robot.lo is None else np.clip(Z, robot.lo, robot.hi)


def shifted_multipliers(m: Multipliers, k: int, robot) -> Multipliers:
    """The augmented Lagrangian's multipliers of a window moved on by k states (:func:`shifted`): each
    per-step or per-state block of the point robot's inequalities (steps, the bounds' two sides, the room at
    the segments' points) shifted by k, the new tail's zero; the start's equality multipliers and rho kept."""
    n, d = robot.horizon, robot.dim
    blocks = [(n - 1, 1)] + ([(n, d), (n, d)] if robot.lo is not None else [])
    if robot.room is not None:
        blocks.append((n - 1, (len(m.mu) - sum(r * c for r, c in blocks)) // (n - 1)))
    if m.mu is None or sum(r * c for r, c in blocks) != len(m.mu):
        return Multipliers(lam=m.lam, rho=m.rho)
    parts, at = [], 0
    for rows, cols in blocks:
        block = m.mu[at:at + rows * cols].reshape(rows, cols)
        parts.append(np.vstack([block[k:], np.zeros((min(k, rows), cols))]).ravel())
        at += rows * cols
    return Multipliers(lam=m.lam, mu=np.concatenate(parts), rho=m.rho)


def or_moved_on(z: np.ndarray, verdict, z0: np.ndarray, verdict_of) -> tuple:
    """A window the restoration left infeasible gives way to its warm start, the last window moved on by what
    was executed (its tail retracing its own path), when that one's exact verdict is feasible."""
    if verdict.feasible:
        return z, verdict
    before = verdict_of(z0)
    return (z0, before) if before.feasible else (z, verdict)


def answered(loop, msg: dict) -> dict:
    """A camera robot's loop's ``message``: one JSON message in (``executed`` states, ``deadline_ms``), one
    answer out, with ``revealed``: the spec's hidden terms these states revealed (their indices)."""
    executed, deadline = parsed(msg, loop.width, ("executed", "deadline_ms"), reach_of(loop.problem, CAMERA_REACH),
                                len(loop.history))
    before = len(loop.revealed)
    loop.execute(executed)
    answer = loop.plan(deadline).as_dict()
    if len(loop.revealed) > before:
        answer["revealed"] = [j for j, _ in loop.revealed[before:]]
    return answer

def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def number_rows(value, width: int | None, name: str, limit: int) -> np.ndarray:
    """A message's list of rows of ``width`` numbers (``width`` None: a list of numbers; a real NumPy array of
    that shape too) as floats; InputError for anything else: another shape, more than ``limit`` rows, a value
    that is no number (a boolean, null, a string) or not finite."""
    what = f"a list of states of {width} numbers" if width is not None else "a list of numbers"
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "fiu" or value.ndim != (1 if width is None else 2) or \
                (width is not None and value.size and value.shape[1] != width):
            raise InputError(f"'{name}' must be {what}")
        value = value.tolist()
    rows = value if width is not None else [value]
    if not isinstance(value, list) or (width is not None and not all(isinstance(r, list) and len(r) == width
                                                                       for r in value)):
        raise InputError(f"'{name}' must be {what}")
    if len(value) > limit:
        raise InputError(f"'{name}' holds {len(value)} rows, more than the {limit} a message may hold")
    if not all(_is_number(v) for r in rows for v in r):
        raise InputError(f"'{name}' holds a value that is not a number (true, false, null, a string or a list)")
    try:
        out = np.array(value, dtype=float).reshape(-1, width) if width is not None else np.array(value, float)
    except OverflowError:
        out = np.array([np.inf])
    if not np.all(np.isfinite(out)):
        raise InputError(f"'{name}' must hold finite numbers")
    return out


def parsed(msg, width: int, keys: tuple[str, ...], reach=None,
           executed_so_far: int = 0) -> tuple[np.ndarray, float | None]:
    """A message's executed states (k, width) and its deadline in milliseconds (or None), its keys checked
    against ``keys``, its states against the limits and ``reach`` (lo, hi): the box the robot's first
    coordinates can be in; InputError for anything else."""
    if not isinstance(msg, dict):
        raise InputError("a message is a JSON object")
    unknown = set(msg) - set(keys)
    if unknown:
        raise InputError(f"unknown keys {sorted(unknown)} (known: {', '.join(keys)})")
    executed = number_rows(msg.get("executed", []), width, "executed", MAX_EXECUTED)
    if executed_so_far + len(executed) > MAX_HISTORY:
        raise InputError(f"the loop has executed {executed_so_far} states: {len(executed)} more pass the "
                         f"{MAX_HISTORY} one loop may hold; start a new loop from the last state")
    if reach is not None and len(executed):
        lo, hi = reach
        P = executed[:, :len(lo)]
        bad = np.flatnonzero(np.any((P < lo) | (P > hi), axis=1))
        if len(bad):
            raise InputError(f"executed state {int(bad[0])} lies outside the domain's reach "
                             f"({(np.round(lo, 6) + 0.0).tolist()} to {(np.round(hi, 6) + 0.0).tolist()})")
    deadline = msg.get("deadline_ms")
    if deadline is not None and not (_is_number(deadline) and math.isfinite(deadline) and deadline > 0):
        raise InputError("'deadline_ms' must be a positive number")
    return executed, deadline


@dataclass
class Window:
    """One message's answer: the next states (W, d), the MMD^2 of history plus window, solve milliseconds,
    the exact verdict of the window (steps, bounds, zones; its first step from the last executed state)."""

    states: np.ndarray
    mmd2: float
    solve_ms: float
    feasible: bool

    def as_dict(self) -> dict:
        return {"window": self.states.tolist(), "mmd2": self.mmd2, "solve_ms": self.solve_ms,
                "feasible": self.feasible}


class Replanner:
    """Windows of ``window`` states for a point robot's problem (its samples, bandwidth, step, bounds, zones)."""

    kind = "point"

    def __init__(self, problem: PlanProblem, window: int, iterations: int = WINDOW_ITER):
        if problem.robot != "point" or problem.agents != 1 or problem.motion is not None:
            raise InputError("replanning is built for one kinematic point robot so far")
        if window < 1:
            raise InputError(f"--window must be at least 1, got {window}")
        self.problem, self.window, self.iterations = problem, int(window), int(iterations)
        self.dim = problem.domain.dim
        self.history = np.zeros((0, self.dim))
        self.start = None if problem.start is None else problem.start[0].copy()
        self._z = self._multipliers = None
        self._self_h = 0.0  # sum over history pairs of k (incremental)
        self.weights_at = problem.samples.weights_at  # t -> weights of a moving world, or None
        self.time = None    # seconds of the window's first state, when a message gives it
        self.reveals = problem.samples.reveals  # the spec's terms unknown until seen, or None
        self.known: frozenset[int] = frozenset()  # those revealed so far
        self.revealed: list[tuple[int, int]] = []  # (term, executed states when it was revealed)
        targets, weights = problem.kernel_samples
        if self.reveals is not None:  # the world as known: the hidden terms left out
            if self.weights_at is not None:
                self.weights_at = lambda t: self.reveals.weights(t, self.known)
            weights = self.reveals.weights(0.0, self.known)
        self._set_samples(targets, weights)

    # --- the world -------------------------------------------------------------------------------
    def _set_samples(self, samples: np.ndarray, weights: np.ndarray) -> None:
        samples, weights = np.asarray(samples, float), np.asarray(weights, float)
        if samples.ndim != 2 or samples.shape[1] != self.dim or len(samples) != len(weights) or not len(samples):
            raise InputError(f"samples must be (M, {self.dim}) with M weights, got {samples.shape} and {weights.shape}")
        if not (np.all(np.isfinite(samples)) and np.all(np.isfinite(weights)) and np.all(weights >= 0)
                and weights.sum() > 0):
            raise InputError("samples and weights must be finite, the weights non-negative and not all zero")
        self.samples, self.weights = samples, weights / weights.sum()
        s = self.problem.sigma
        self._sample_self = EMMD(samples, self.weights, s).constant  # sum_ij p_i p_j k(w_i, w_j), once per world
        self._cross_h = _kernel_sum(self.history, samples, self.weights, s)
        self._setup = setup(samples, self.weights, s, self.problem.step, self.window + 1, 1, None, None,
                            self.problem.bounds, self.problem.solver.smoothness, self.problem.solver.seed, None,
                            self.problem.dt, self.problem.airspace)
        if self.weights_at is not None:  # the first window follows the moving utility (as known)
            first = replace(self.problem, horizon=self.window + 1, agents=1,
                            samples=replace(self.problem.samples, weights_at=self.weights_at))
            self._setup = replace(self._setup, z0=following(self._setup, first, self.problem.solver.seed).ravel())

    def execute(self, states: np.ndarray) -> None:
        """Append executed states (k, d) to the history, updating its constant sums incrementally."""
        states = np.asarray(states, dtype=float).reshape(-1, self.dim)
        if not np.all(np.isfinite(states)):
            raise InputError("executed states must be finite")
        s = self.problem.sigma
        if len(states):  # sum over new pairs: 2 k(new, old) + k(new, new), the diagonal once
            if len(self.history):
                self._self_h += 2.0 * _kernel_sum(states, self.history, np.ones(len(self.history)), s)
            self._self_h += _kernel_sum(states, states, np.ones(len(states)), s)
            self._cross_h += _kernel_sum(states, self.samples, self.weights, s)
            self.history = np.vstack([self.history, states])
        if len(states) and self.reveals is not None:  # what these states saw becomes known
            new = self.reveals.by(states, self.now) - self.known
            if new:
                self.known |= new
                self.revealed += [(j, len(self.history)) for j in sorted(new)]
                if self.weights_at is None:
                    self._set_samples(self.samples, self.reveals.weights(self.now, self.known))
        if len(states):
            self.start = states[-1].copy()
            if self._z is not None:  # the previous window shifted by what was executed
                k = min(len(states), self.window)
                start = (self.start - self._setup.centre) / self._setup.scale
                self._z = shifted(self._z.reshape(-1, self.dim), k, start).ravel()
                if self._multipliers is not None:
                    self._multipliers = shifted_multipliers(self._multipliers, k, self._setup.robot)

    # --- a window --------------------------------------------------------------------------------
    def plan(self, deadline_ms: float | None = None) -> Window:
        """The next window from the current start (warm-started), and the MMD^2 of history plus window."""
        t0 = time.perf_counter()
        ps, s = self._setup, self.problem.sigma
        robot = replace(ps.robot, start=None if self.start is None else ((self.start - ps.centre) / ps.scale)[None])
        W, p = ps.internal_targets, self.weights
        n = self.window + 1
        at = self.weights_at
        if at is not None:  # a moving world: each step against the utility of its time; the past, seen under
            bins, P = time_bins(at, 1, n, self.problem.dt, self.now)  # another utility, is no guide
            obj = TimeVaryingEMMD.points(W, P, bins, 1.0)
        else:  # the history but its last state (the window's fixed first) as fixed points of the average
            history = self.history[:-1] if self.start is not None else self.history
            if len(history):
                W, p = with_history(W, p, (history - ps.centre) / ps.scale, n)
            obj = EMMD(W, p, 1.0)
        first = self._z is None  # the first window is planned from scratch: the whole budget
        settings = replace(self.problem.solver, max_iter=self.problem.solver.max_iter if first else self.iterations,
                           deadline=None if deadline_ms is None else time.monotonic() + deadline_ms / 1000.0)
        z0 = self._z if self._z is not None else ps.z0
        if self._z is None and self.start is not None:
            Z = z0.reshape(-1, self.dim).copy()
            Z[0] = (self.start - ps.centre) / ps.scale
            z0 = Z.ravel()
        res = optimize(robot, lambda f: emmd_cost(robot, obj, n), z0, settings, start=self._multipliers, project=False)
        z = res.z
        if robot.violation(z) > settings.tol:  # the cheap repair first, the projection when zones need it
            z = within_steps(z.reshape(-1, self.dim), robot).ravel()
            if robot.violation(z) > settings.tol:
                z = projected(robot, res.z, settings)
        self._z, self._multipliers = z, res.multipliers
        X = z.reshape(-1, self.dim) * ps.scale + ps.centre
        fixed = replace(self.problem, horizon=n, start=None if self.start is None else self.start[None], end=None)
        feasible = point_verdict(fixed, X[None]).feasible
        new = X[1:] if self.start is not None else X  # from a free start the first state is where to begin
        if at is None:
            mmd2 = self._mmd2(X, s)
        else:  # the window against the utility at its middle
            mmd2 = EMMD(self.samples, at(self.now + 0.5 * (n - 1) * self.problem.dt), s).mmd2(X)
        return Window(states=new, mmd2=float(mmd2), solve_ms=1e3 * (time.perf_counter() - t0), feasible=bool(feasible))

    def as_trajectory(self, rows: np.ndarray) -> Trajectory:
        """Executed states (T, d) as a point robot's trajectory."""
        return Trajectory("point", rows[None], self.problem.dt)

    @property
    def now(self) -> float:
        """Seconds at the window's first state: the executed steps so far (the last executed is that state)."""
        if self.time is not None:
            return self.time
        return self.problem.dt * max(0, len(self.history) - (1 if self.start is not None else 0))

    def _mmd2(self, X: np.ndarray, s: float) -> float:
        """MMD^2 of the history (its sums kept incrementally) and the window X together."""
        h = len(self.history)
        window = X[1:] if self.start is not None and h else X
        N = h + len(window)
        ones = np.ones(len(window))
        s_xx = _kernel_sum(window, window, ones, s)
        s_hx = _kernel_sum(window, self.history, np.ones(h), s)
        c_x = _kernel_sum(window, self.samples, self.weights, s)
        return float((self._self_h + 2.0 * s_hx + s_xx) / N ** 2 - 2.0 * (self._cross_h + c_x) / N + self._sample_self)

    def message(self, msg: dict) -> dict:
        """One JSON message in, one answer out (see :mod:`emmd_cli.cli.replan`)."""
        executed, deadline = parsed(msg, self.dim, ("executed", "samples", "weights", "time", "deadline_ms"),
                                    reach_of(self.problem), len(self.history))
        if "weights" in msg and "samples" not in msg:
            raise InputError("'weights' come with the 'samples' they weigh")
        if "samples" in msg:
            samples = number_rows(msg["samples"], self.dim, "samples", MAX_SAMPLES)
            weights = (number_rows(msg["weights"], None, "weights", MAX_SAMPLES) if "weights" in msg
                       else np.ones(len(samples)))
            self.weights_at = self.reveals = None  # the world is what the messages say from now on
            self._set_samples(samples, weights)
        if "time" in msg:
            if not (_is_number(msg["time"]) and np.isfinite(msg["time"])):
                raise InputError("'time' must be a finite number of seconds")
            self.time = float(msg["time"])
        before = len(self.revealed)
        self.execute(executed)
        answer = self.plan(deadline).as_dict()
        if len(self.revealed) > before:  # the spec's hidden terms these states revealed (their indices)
            answer["revealed"] = [j for j, _ in self.revealed[before:]]
        return answer
