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


def ramp_length(steps: int, speed: float, accel: float, ramps: int) -> float:
    """The longest path a trapezoidal profile covers in ``steps`` steps at most ``speed`` per step and ``accel``
    per step^2, with ``ramps`` (0, 1 or 2) of its ends at rest."""
    v = speed if ramps == 0 else min(speed, accel * steps / ramps)
    return v * steps - ramps * v * v / (2.0 * accel)


def ramped(P: np.ndarray, speed: float, accel: float, start_at_rest: bool, end_at_rest: bool,
           keep_end: bool) -> np.ndarray:
    """Paths (A, T, d) moved along themselves to a trapezoidal timing: from rest at the start (``start_at_rest``),
    at most ``speed`` per step with ``accel`` per step^2, to rest at the end (``end_at_rest``), reaching the
    path's end at the last step. A path longer than the profile covers is cut to what it covers, or, where its
    end is fixed (``keep_end``), timed faster than the bounds (the solver then slows it). An initial guess whose
    rests and accelerations already hold (a path at full speed to the last step had to stop in one)."""
    A, T, _ = P.shape
    tau, ramps = T - 1, int(start_at_rest) + int(end_at_rest)
    if tau <= 0 or accel <= 0:
        return P
    out = np.empty_like(P)
    t = np.arange(T, dtype=float)
    for a in range(A):
        L = polyline.length(P[a])
        cap = ramp_length(tau, speed, accel, ramps)
        v = speed if ramps == 0 else min(speed, accel * tau / ramps)
        path, scale = P[a], 1.0
        if L <= cap:  # the cruise speed that covers L exactly
            root = np.sqrt(max(0.0, tau * tau - 2.0 * ramps * L / accel))
            v = L / tau if ramps == 0 else accel * (tau - root) / ramps
        elif keep_end:
            scale = L / cap
        else:
            path, L = polyline.truncate(P[a], cap), cap
        up = v / accel if start_at_rest else 0.0
        down = v / accel if end_at_rest else 0.0
        s = np.where(t < up, 0.5 * accel * t * t, 0.5 * accel * up * up + v * (t - up))
        if end_at_rest:
            s = np.where(t > tau - down, L / scale - 0.5 * accel * (tau - t) ** 2, s)
        out[a] = polyline.at_arc(path, np.clip(s * scale, 0.0, L))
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
