"""Double integrator: position and velocity, a constant acceleration over each time step of dt seconds.

Decision variables are the control points C (A, T + 1, d) of a uniform quadratic B-spline in time
(knots dt apart), in the solver's internal coordinates (lengths divided by a length scale). At knot k
(k = 0..T-1, time k dt):

    position p_k = (c_k + c_{k+1}) / 2,  velocity v_k = (c_{k+1} - c_k) / dt,

and on [k dt, (k + 1) dt] the acceleration is the constant a_k = (c_{k+2} - 2 c_{k+1} + c_k) / dt^2:
exactly the zero-order-hold discretization p_{k+1} = p_k + v_k dt + a_k dt^2 / 2, v_{k+1} = v_k + a_k dt.
The speed is linear in time within a step, so |v_k| <= vmax at the knots bounds it at every instant;
each piece of the curve lies in the convex hull of its three control points, so bounds on C keep the
whole curve in the box. Constraints, scaled by their bounds (l = vmax dt, alpha = amax dt^2, internal):

- speed:  (|c_{k+1} - c_k|^2 - l^2) / l^2 <= 0                       (T per agent)
- accel:  (|c_{k+2} - 2 c_{k+1} + c_k|^2 - alpha^2) / alpha^2 <= 0   (T - 1 per agent)
- bounds: (lo - c) / l <= 0 and (c - hi) / l <= 0
- start at rest: c_0 = c_1 = start, held fixed (those variables never move: an equality there fought the
  acceleration bound and the objective's pull, and stalled); end at rest: (c_T - c_{T-1}) / l = 0 unless
  ``end_free``; end position: (p_{T-1} - end) / l = 0.

- room (zones, fence): the room at ROOM_POINTS points of each step's piece of curve at least l / 16: the
  speed is at most vmax, so the points are at most l / 8 apart along the curve and the Lipschitz bound
  keeps the whole curve clear (as :class:`emmd_cli.robots.point.PointRobot` does for segments).

Running cost: ``smoothness * sum_k |c_{k+1} - c_k|^2``. Implements :class:`emmd_cli.robots.Robot`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from emmd_cli.geometry import polyline
from emmd_cli.geometry.spline import curve_points, curve_weights
from emmd_cli.robots.room import ROOM_POINTS, ROOM_U
from emmd_cli.solver.blocks import Part
from emmd_cli.solver.problem import no_constraint


def knots(C: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (A, T, d) at the knots of control points C (A, T + 1, d)."""
    return 0.5 * (C[:, :-1] + C[:, 1:]), np.diff(C, axis=1) / dt


def control_points(P: np.ndarray, v0: np.ndarray | None = None) -> np.ndarray:
    """Control points (A, T + 1, d) whose knots are as near the positions P (A, T, d) as a least-squares
    fit gives (at rest at the start when ``v0`` is None): for a plan's initial guess."""
    A, T, d = P.shape
    M = np.zeros((T + 1, T + 1))
    M[np.arange(T), np.arange(T)] = 0.5
    M[np.arange(T), np.arange(1, T + 1)] = 0.5
    M[T, 0], M[T, 1] = -1.0, 1.0  # the start velocity row
    rhs = np.concatenate([P, np.zeros((A, 1, d)) if v0 is None else v0[:, None]], axis=1)
    return np.einsum("ij,ajk->aik", np.linalg.pinv(M), rhs)


def timed_length(steps: int, speed: float, accel: float, start_at_rest: bool, end_at_rest: bool) -> float:
    """The longest straight path :func:`timed` flies in ``steps`` steps (a trapezoidal profile at most ``speed``
    per step, accel / sqrt(2) per step^2 along it, from and to rest where asked): what a tour may be long."""
    ramps, a = int(start_at_rest) + int(end_at_rest), accel / np.sqrt(2.0)
    v = speed if ramps == 0 else min(speed, a * steps / ramps)
    return v * steps - ramps * v * v / (2.0 * a)


def timed_step(step: float, steps: int, speed: float, accel: float, start_at_rest: bool, end_at_rest: bool) -> float:
    """The step bound to size an initial tour by (:func:`emmd_cli.initial.initial_paths` fills 0.9 x ``step`` x
    ``steps``) so that :func:`timed` can fly it: at most ``step``, less where the rests and accelerations cost
    length."""
    cap = timed_length(steps, speed, accel, start_at_rest, end_at_rest)
    return min(step, cap / (0.9 * steps)) if cap > 0 else step


TIMING_POINTS = 8  # a path is timed on this many points per step bound of its length


def _speeds(limit: np.ndarray, h: float, part: float, start_at_rest: bool, end_at_rest: bool) -> np.ndarray:
    """The fastest speeds at points h apart along a path, each at most its ``limit``, changing by at most
    ``part`` per step^2 along the path (v^2 by 2 part h a point), from and to rest where asked: the forward
    and backward passes, in closed form (v_k^2 = min over j of limit_j^2 + 2 part h |k - j|)."""
    c = np.square(limit)
    if start_at_rest:
        c[0] = 0.0
    if end_at_rest:
        c[-1] = 0.0
    k, rate = np.arange(len(c)), 2.0 * part * h
    c = np.minimum(c, rate * k + np.minimum.accumulate(c - rate * k))
    c = np.minimum(c, np.minimum.accumulate((c + rate * k)[::-1])[::-1] - rate * k)
    return np.sqrt(np.maximum(c, 0.0))


def _duration(v: np.ndarray, h: float) -> np.ndarray:
    """The times (steps) at points h apart flown at the speeds v (constant acceleration between points)."""
    return np.concatenate([[0.0], np.cumsum(2.0 * h / np.maximum(v[:-1] + v[1:], 1e-300))])


def _timing(path: np.ndarray, speed: float, accel: float, start_at_rest: bool, end_at_rest: bool):
    """The path (n, d) resampled TIMING_POINTS points per step bound, its spacing, and the time function
    ``times(m) -> (m,)`` (steps) of its first m points at :func:`timed`'s speeds (ending at rest at point m
    when ``end_at_rest``); None for a path of no length."""
    L = polyline.length(path)
    if L == 0:
        return None
    part = accel / np.sqrt(2.0)
    n = max(3, int(np.ceil(TIMING_POINTS * L / speed)) + 1)
    Q, h = polyline.resample(path, n), L / (n - 1)
    u = np.diff(Q, axis=0)
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    bend = np.arccos(np.clip(np.sum(u[:-1] * u[1:], axis=1), -1.0, 1.0))  # radians at the inner points
    limit = np.full(n, speed)
    limit[1:-1] = np.minimum(speed, np.sqrt(part * h / np.maximum(bend, 1e-12)))

    def times(m):
        return _duration(_speeds(limit[:m].copy(), h, part, start_at_rest, end_at_rest), h)

    return Q, h, times


def flight_steps(P: np.ndarray, speed: float, accel: float, start_at_rest: bool, end_at_rest: bool) -> float:
    """The most steps any of the paths (A, T, d) takes at :func:`timed`'s timing."""
    out = 0.0
    for path in P:
        timing = _timing(path, speed, accel, start_at_rest, end_at_rest)
        out = max(out, 0.0 if timing is None else float(timing[2](len(timing[0]))[-1]))
    return out


def timed(P: np.ndarray, speed: float, accel: float, start_at_rest: bool, end_at_rest: bool,
          keep_end: bool) -> np.ndarray:
    """Paths (A, T, d) moved along themselves to a timing a double integrator can fly: at most ``speed`` per
    step, and along-path and across-path accelerations each at most accel / sqrt(2) per step^2 (so together at
    most ``accel``): from rest at the start (``start_at_rest``) and to rest at the end (``end_at_rest``), slowed
    at every bend to sqrt(accel / sqrt(2) / curvature) (on the path resampled TIMING_POINTS points per step
    bound). A path the timing flies in fewer than T - 1 steps is flown slower, to end at the last step; a longer
    one is cut where the last step reaches (stopping there, when it ends at rest), or, where its end is fixed
    (``keep_end``), flown faster than the bounds (the solver then slows it; :func:`flight_steps` tells the
    caller to tour shorter). An initial guess whose rests and accelerations hold: a tour at full speed turned
    its corners, and stopped at its end, in one step."""
    A, T, _ = P.shape
    if T < 2 or accel <= 0 or speed <= 0:
        return P
    out = P.copy()
    for a in range(A):
        timing = _timing(P[a], speed, accel, start_at_rest, end_at_rest)
        if timing is None:
            continue
        Q, h, times = timing
        n = len(Q)
        t, m = times(n), n
        at = np.linspace(0.0, t[-1], T)
        if t[-1] > T - 1 and not keep_end and not end_at_rest:
            at = np.arange(T, dtype=float)
        elif t[-1] > T - 1 and not keep_end:  # the most of the path that stops in time: bisection on its points
            lo, hi = 2, n
            while hi - lo > 1:
                mid = (lo + hi) // 2
                lo, hi = (mid, hi) if times(mid)[-1] <= T - 1 else (lo, mid)
            m, t = lo, times(lo)
            at = np.linspace(0.0, t[-1], T)
        out[a] = polyline.at_arc(Q[:m], np.interp(at, t, np.arange(m) * h))
    return out


def _bounded(D: np.ndarray, bound: float):
    """(|D|^2 - b^2) / b^2 over the last axis of D, and the gradient map v -> dD."""
    b2 = bound * bound
    return ((np.sum(D * D, axis=-1) - b2) / b2).ravel(), lambda v: 2.0 * D * v.reshape(D.shape[:-1])[..., None] / b2


@dataclass(frozen=True)
class DoubleIntegratorRobot:
    """Constraint data in internal coordinates (see the module docstring)."""

    agents: int
    horizon: int
    dim: int
    dt: float                        # seconds per step
    step: float                      # l = vmax dt, internal
    accel: float                     # alpha = amax dt^2, internal
    start: np.ndarray | None = None  # (A, d)
    end: np.ndarray | None = None    # (A, d)
    end_free: bool = False
    lo: np.ndarray | None = None     # (d,)
    hi: np.ndarray | None = None
    smoothness: float = 0.0
    projection_rounds: int = 1
    room: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None  # internal X -> (r, grad)
    room_margin: float = 0.0
    crossings: Callable[[np.ndarray], int] | None = None  # knot paths (A, T, d) -> chords through zones

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.agents, self.horizon + 1, self.dim)

    def _room(self, C: np.ndarray):
        on = curve_points(C, ROOM_U)
        r, g = self.room(on.reshape(-1, self.dim))
        return r.reshape(on.shape[:-1]), g.reshape(on.shape)

    def controls(self, z: np.ndarray) -> np.ndarray:
        return z.reshape(self.shape)

    def states(self, z: np.ndarray) -> np.ndarray:
        """Knot positions and velocities side by side (A, T, 2 d), internal units per second."""
        return np.concatenate(knots(self.controls(z), self.dt), axis=2)

    def poses(self, z: np.ndarray) -> tuple[np.ndarray, None]:
        """All agents' knot positions (A T, d) in one time average; no rotations."""
        return knots(self.controls(z), self.dt)[0].reshape(-1, self.dim), None

    def _held(self, g: np.ndarray) -> np.ndarray:
        """A gradient (A, T + 1, d) with the fixed start's control points held (zero), flattened."""
        if self.start is not None:
            g = g.copy()
            g[:, :2] = 0.0
        return g.ravel()

    def chain(self, z: np.ndarray, gP: np.ndarray, gD=None) -> np.ndarray:
        g = np.asarray(gP).reshape(self.agents, self.horizon, self.dim)
        out = np.zeros(self.shape)
        out[:, :-1] += 0.5 * g
        out[:, 1:] += 0.5 * g
        return self._held(out)

    def recentre(self, z: np.ndarray) -> np.ndarray:
        return z

    def freeze(self, z) -> None:
        return None

    def through_zones(self, z: np.ndarray) -> int:
        """How many of the paths' chords enter a zone or leave the fence (``crossings``; 0 without it)."""
        return 0 if self.crossings is None else self.crossings(self.poses(z)[0].reshape(self.agents, self.horizon, -1))

    def finish(self, z: np.ndarray) -> np.ndarray:
        """The rests and the end position made exact (the solver meets equalities to its tolerance)."""
        C = self.controls(z).copy()
        if self.start is not None:
            C[:, 0] = C[:, 1] = self.start
        if not self.end_free:
            C[:, -2] = C[:, -1] = self.end if self.end is not None else 0.5 * (C[:, -2] + C[:, -1])
        elif self.end is not None:
            C[:, -2:] += (self.end - 0.5 * (C[:, -2] + C[:, -1]))[:, None]
        return C.ravel()

    def running_cost(self, z: np.ndarray) -> tuple[float, np.ndarray]:
        D = np.diff(self.controls(z), axis=1)
        grad = np.zeros(self.shape)
        grad[:, 1:] += 2.0 * self.smoothness * D
        grad[:, :-1] -= 2.0 * self.smoothness * D
        return self.smoothness * float(np.sum(D * D)), self._held(grad)

    def _fixed(self, C: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Equality rows as (value (A, d), weights (T + 1,) of the control points it is linear in)."""
        T, rows = self.horizon, []
        if self.end is not None:
            w = np.zeros(T + 1)
            w[T - 1] = w[T] = 0.5
            rows.append((0.5 * (C[:, T - 1] + C[:, T]) - self.end, w))
        if not self.end_free:
            w = np.zeros(T + 1)
            w[T], w[T - 1] = 1.0, -1.0
            rows.append((C[:, T] - C[:, T - 1], w))
        return rows

    def layout(self) -> tuple[list[Part], list[Part]]:
        """The parts of :meth:`equality` (the rows of :meth:`_fixed`) and :meth:`inequality`."""
        A, n, d = self.shape
        T = self.horizon
        names = (["end"] if self.end is not None else []) + (["rest_end"] if not self.end_free else [])
        eq = [Part(name, (A, d), ("agent", "coord"), (("row", k),)) for k, name in enumerate(names)]
        ineq = [Part("speed", (A, T), ("agent", "step")), Part("accel", (A, T - 1), ("agent", "step"))]
        if self.lo is not None:
            ineq += [Part(name, (A, n, d), ("agent", "control", "coord")) for name in ("bounds_lo", "bounds_hi")]
        if self.room is not None:
            ineq.append(Part("room", (A, T - 1, ROOM_POINTS), ("agent", "step", "point")))
        return eq, ineq

    def equality(self, z: np.ndarray):
        rows = self._fixed(self.controls(z))
        if not rows:
            return no_constraint(z)
        W = np.stack([w for _, w in rows]) / self.step       # (n, T + 1)
        values = np.stack([r for r, _ in rows]) / self.step  # (n, A, d)

        def vjp(v):
            return self._held(np.einsum("nk,nad->akd", W, v.reshape(values.shape)))

        return values.ravel(), vjp

    def inequality(self, z: np.ndarray):
        C = self.controls(z)
        D, D2 = np.diff(C, axis=1), np.diff(C, n=2, axis=1)
        speed, g_speed = _bounded(D, self.step)
        accel, g_accel = _bounded(D2, self.accel)
        parts = [speed, accel]
        ns, na = speed.size, accel.size
        nb = C.size if self.lo is not None else 0
        if nb:
            parts += [((self.lo - C) / self.step).ravel(), ((C - self.hi) / self.step).ravel()]
        if self.room is not None:
            r, gr = self._room(C)
            parts.append(((self.room_margin - r) / self.step).ravel())

        def vjp(v):
            out = np.zeros(self.shape)
            gD = g_speed(v[:ns])
            out[:, 1:] += gD
            out[:, :-1] -= gD
            gA = g_accel(v[ns:ns + na])
            out[:, 2:] += gA
            out[:, 1:-1] -= 2.0 * gA
            out[:, :-2] += gA
            if nb:
                k = ns + na
                out += (v[k + nb:k + 2 * nb] - v[k:k + nb]).reshape(self.shape) / self.step
            if self.room is not None:
                g = (-v[ns + na + 2 * nb:] / self.step).reshape(r.shape)[..., None] * gr  # (A, T - 1, K, d)
                B = curve_weights(ROOM_U)
                for j in range(3):
                    out[:, j:self.horizon - 1 + j] += np.einsum("atkd,k->atd", g, B[:, j])
            return self._held(out)

        return np.concatenate(parts), vjp

    def violation(self, z: np.ndarray) -> float:
        """Largest violation relative to its bound (speed |v| / vmax - 1, acceleration |a| / amax - 1,
        positions in units of the step vmax dt)."""
        C = self.controls(z)
        v = [np.max(np.linalg.norm(np.diff(C, axis=1), axis=2)) / self.step - 1.0]
        if self.horizon > 1:
            v.append(np.max(np.linalg.norm(np.diff(C, n=2, axis=1), axis=2)) / self.accel - 1.0)
        v += [np.max(np.linalg.norm(r, axis=1)) / self.step for r, _ in self._fixed(C)]
        if self.start is not None:
            v.append(np.max(np.linalg.norm(C[:, :2] - self.start[:, None], axis=2)) / self.step)
        if self.lo is not None:
            v.append(np.max(np.maximum(self.lo - C, C - self.hi)) / self.step)
        if self.room is not None:
            v.append(np.max(self.room_margin - self._room(C)[0]) / self.step)
        return float(max(0.0, *v))
