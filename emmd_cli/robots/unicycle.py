"""Unicycle (a 2-D ground robot): state (x, y, heading), controls (speed, turn rate) held constant over each
time step of dt seconds, so every step is a circular arc (or a straight line).

Decision variables z are per agent the positions X (T, 2), in the solver's internal units, and the headings
theta (T,) in radians: (A, T, 3). For step k, with chord c = x_{k+1} - x_k, turn D = theta_{k+1} - theta_k and
mean heading phi = (theta_k + theta_{k+1}) / 2 (n = (cos phi, sin phi), n_perp = (-sin phi, cos phi)), the arc
of constant speed and turn rate that leaves x_k at theta_k and reaches x_{k+1} at theta_{k+1} exists exactly
when the chord lies along the mean heading; its length is s = |c| g(D), g(D) = (D / 2) / sin(D / 2); its
radius s / |D|; it strays at most |c| tan(|D| / 4) / 2 (its sagitta) from the chord. Constraints, scaled
(l = vmax dt internal, w = omega_max dt):

- on the arc:      (c . n_perp) / l = 0                       (equality)
- forward:         -(c . n) / l <= 0                          (unless reverse is allowed)
- speed:           (|c|^2 g(D)^2 - l^2) / l^2 <= 0
- turn rate:       (D^2 - w^2) / w^2 <= 0
- turn radius:     (r sqrt(D^2 + RADIUS_SMOOTHING^2) - |c| g(D)) / l <= 0   (r the least radius, internal; when
                   given): linear in the arc length, so that a robot turning at (nearly) no speed is pushed to
                   speed up as much as to turn less (the squared form's gradient in the speed vanishes there);
                   conservative by r RADIUS_SMOOTHING / l at most, and the verdict's measure (in step bounds)
- room (zones, fence and box): the room at 9 points of each chord at least l / 16 plus the sagitta bound
  (the Lipschitz bound then keeps the whole arc clear), as :class:`emmd_cli.robots.point.PointRobot` does
- start: (x_0 - start) / l = 0 (and the heading, when given); end: (x_{T-1} - end) / l = 0 when given.

Running cost: ``smoothness * sum_k (|c_k|^2 + D_k^2)``. Implements :class:`emmd_cli.robots.Robot`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from emmd_cli.geometry.arcs import arc_factor, sagitta_grad
from emmd_cli.robots.room import ROOM_POINTS, add_room_gradient, room_on_segments
from emmd_cli.solver.blocks import Part

RADIUS_SMOOTHING = 1e-9  # radians: |D| is smoothed as sqrt(D^2 + this^2) in the turn-radius constraint


@dataclass(frozen=True)
class UnicycleRobot:
    """Constraint data in internal coordinates (see the module docstring)."""

    agents: int
    horizon: int
    step: float                      # l = vmax dt, internal
    turn: float                      # w = omega_max dt, radians per step
    radius: float = 0.0              # least turn radius, internal (0: none)
    reverse: bool = False
    start: np.ndarray | None = None  # (A, 2)
    start_heading: np.ndarray | None = None  # (A,) radians
    end: np.ndarray | None = None    # (A, 2)
    room: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None  # internal X -> (r, grad)
    room_margin: float = 0.0
    smoothness: float = 0.0
    projection_rounds: int = 1
    dim: int = 2
    crossings: Callable[[np.ndarray], int] | None = None  # paths (A, T, 2) -> chords through zones

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.agents, self.horizon, 3)

    def states(self, z: np.ndarray) -> np.ndarray:
        return z.reshape(self.shape)

    def poses(self, z: np.ndarray) -> tuple[np.ndarray, None]:
        return self.states(z)[..., :2].reshape(-1, 2), None

    def chain(self, z: np.ndarray, gP: np.ndarray, gD=None) -> np.ndarray:
        out = np.zeros(self.shape)
        out[..., :2] = np.asarray(gP).reshape(self.agents, self.horizon, 2)
        return out.ravel()

    def recentre(self, z):
        return z

    def freeze(self, z) -> None:
        return None

    def through_zones(self, z: np.ndarray) -> int:
        """How many of the paths' chords enter a zone or leave the fence (``crossings``; 0 without it)."""
        return 0 if self.crossings is None else self.crossings(self.poses(z)[0].reshape(self.agents, self.horizon, -1))

    def finish(self, z):
        """The start and the end made exact (the solver meets equalities to its tolerance)."""
        S = self.states(z).copy()
        if self.start is not None:
            S[:, 0, :2] = self.start
        if self.end is not None:
            S[:, -1, :2] = self.end
        if self.start_heading is not None:
            S[:, 0, 2] = self.start_heading
        return S.ravel()

    def _parts(self, z):
        S = self.states(z)
        X, th = S[..., :2], S[..., 2]
        C, D = np.diff(X, axis=1), np.diff(th, axis=1)
        phi = 0.5 * (th[:, :-1] + th[:, 1:])
        return X, C, D, np.stack([np.cos(phi), np.sin(phi)], axis=-1)

    def running_cost(self, z):
        _, C, D, _ = self._parts(z)
        g = np.zeros(self.shape)
        g[:, 1:, :2] += 2 * self.smoothness * C
        g[:, :-1, :2] -= 2 * self.smoothness * C
        g[:, 1:, 2] += 2 * self.smoothness * D
        g[:, :-1, 2] -= 2 * self.smoothness * D
        return self.smoothness * float(np.sum(C * C) + np.sum(D * D)), g.ravel()

    def layout(self) -> tuple[list[Part], list[Part]]:
        """The parts of :meth:`equality` and :meth:`inequality` (:mod:`emmd_cli.solver.blocks`)."""
        A, T = self.agents, self.horizon
        steps = (A, T - 1)
        eq = [Part("on_arc", steps, ("agent", "step"))]
        if self.start is not None:
            eq.append(Part("start", (A, 2), ("agent", "coord")))
        if self.start_heading is not None:
            eq.append(Part("start_heading", (A,), ("agent",)))
        if self.end is not None:
            eq.append(Part("end", (A, 2), ("agent", "coord")))
        names = ["speed", "turn_rate"] + (["turn_radius"] if self.radius > 0 else []) \
            + ([] if self.reverse else ["forward"])
        ineq = [Part(name, steps, ("agent", "step")) for name in names]
        if self.room is not None:
            ineq.append(Part("room", (A, T - 1, ROOM_POINTS), ("agent", "step", "point")))
        return eq, ineq

    def equality(self, z):
        X, C, D, n = self._parts(z)
        perp = np.stack([-n[..., 1], n[..., 0]], axis=-1)
        lateral = np.sum(C * perp, axis=-1) / self.step
        parts = [lateral.ravel()]
        if self.start is not None:
            parts.append(((X[:, 0] - self.start) / self.step).ravel())
        if self.start_heading is not None:
            parts.append(self.states(z)[:, 0, 2] - self.start_heading)
        if self.end is not None:
            parts.append(((X[:, -1] - self.end) / self.step).ravel())
        m = lateral.size

        def vjp(v):
            out = np.zeros(self.shape)
            vl = v[:m].reshape(lateral.shape)[..., None] / self.step
            out[:, 1:, :2] += vl * perp
            out[:, :-1, :2] -= vl * perp
            dphi = -np.sum(C * n, axis=-1) * vl[..., 0]  # d(c . n_perp)/dphi = -c . n
            out[:, 1:, 2] += 0.5 * dphi
            out[:, :-1, 2] += 0.5 * dphi
            k = m
            if self.start is not None:
                out[:, 0, :2] += v[k:k + 2 * self.agents].reshape(self.agents, 2) / self.step
                k += 2 * self.agents
            if self.start_heading is not None:
                out[:, 0, 2] += v[k:k + self.agents]
                k += self.agents
            if self.end is not None:
                out[:, -1, :2] += v[k:k + 2 * self.agents].reshape(self.agents, 2) / self.step
            return out.ravel()

        return np.concatenate(parts), vjp

    def inequality(self, z):
        X, C, D, n = self._parts(z)
        l2, w2 = self.step ** 2, self.turn ** 2
        g, dg = arc_factor(D)
        c2 = np.sum(C * C, axis=-1)
        s2 = c2 * g * g
        parts = [((s2 - l2) / l2).ravel(), ((D * D - w2) / w2).ravel()]
        if self.radius > 0:
            chord = np.sqrt(c2)
            turn = np.sqrt(D * D + RADIUS_SMOOTHING ** 2)
            parts.append(((self.radius * turn - chord * g) / self.step).ravel())
        if not self.reverse:
            parts.append((-np.sum(C * n, axis=-1) / self.step).ravel())
        if self.room is not None:
            r, gr = room_on_segments(self.room, X)
            h, h_c, h_D = sagitta_grad(C, D)
            parts.append(((self.room_margin + h[..., None] - r) / self.step).ravel())
        sizes = [p.size for p in parts]

        def vjp(v):
            out = np.zeros(self.shape)
            gC = np.zeros_like(C)
            gD = np.zeros_like(D)
            pieces = iter(np.split(v, np.cumsum(sizes)[:-1]))
            vs = next(pieces).reshape(D.shape) / l2                      # speed
            gC += (2 * g * g * vs)[..., None] * C
            gD += c2 * 2 * g * dg * vs
            gD += 2 * D * next(pieces).reshape(D.shape) / w2              # turn rate
            if self.radius > 0:
                vr = next(pieces).reshape(D.shape) / self.step
                gC -= (g * vr / np.where(chord > 0, chord, 1.0))[..., None] * C
                gD += (self.radius * D / turn - chord * dg) * vr
            if not self.reverse:
                vf = next(pieces).reshape(D.shape) / self.step
                gC -= vf[..., None] * n
                dphi = -np.sum(C * np.stack([-n[..., 1], n[..., 0]], axis=-1), axis=-1) * vf
                out[:, 1:, 2] += 0.5 * dphi
                out[:, :-1, 2] += 0.5 * dphi
            if self.room is not None:
                vr = next(pieces).reshape(r.shape) / self.step
                add_room_gradient(out[..., :2], -vr[..., None] * gr)  # from each chord point to its ends
                total = vr.sum(axis=-1)
                gC += total[..., None] * h_c
                gD += total * h_D
            out[:, 1:, :2] += gC
            out[:, :-1, :2] -= gC
            out[:, 1:, 2] += gD
            out[:, :-1, 2] -= gD
            return out.ravel()

        return np.concatenate(parts), vjp

    def violation(self, z) -> float:
        ineq, _ = self.inequality(z)
        eq, _ = self.equality(z)
        return float(max(0.0, np.max(ineq, initial=0.0), np.max(np.abs(eq), initial=0.0)))
