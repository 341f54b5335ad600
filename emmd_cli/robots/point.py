"""Point robot: the state is the position itself (g = identity), A agents of T steps.

Decision variables z are the positions X (A, T, d) flattened, in the solver's
*internal* coordinates (domain units divided by a length scale), so every
quantity here is dimensionless. Constraints are scaled by the step bound l:

- step:   (|x_{t+1} - x_t|^2 - l^2) / l^2 <= 0      (inequality, per agent and step)
- bounds: (lo - x) / l <= 0 and (x - hi) / l <= 0    (inequality, per coordinate)
- start:  (x_0 - start) / l = 0, end: (x_{T-1} - end) / l = 0   (equalities)

- room:   (margin - r(x_t + u_k (x_{t+1} - x_t))) / l <= 0 at the 9 parameters u_k = k / 8 of every
  segment (inequality): r is the signed room of :class:`emmd_cli.geometry.airspace.Airspace` in internal
  units (positive outside the keep-out zones and inside the fence). r is 1-Lipschitz and the points are at
  most l / 8 apart, so a margin of l / 16 keeps each whole segment clear (:mod:`emmd_cli.robots.room`).

Running cost: ``smoothness * sum_t |x_{t+1} - x_t|^2``. Implements :class:`emmd_cli.robots.Robot`
(no rotations, nothing to re-centre, freeze or finish).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from emmd_cli.geometry import detour
from emmd_cli.robots.room import ROOM_POINTS, add_room_gradient, room_on_segments
from emmd_cli.solver.blocks import Part
from emmd_cli.solver.problem import no_constraint


@dataclass(frozen=True)
class PointRobot:
    """Constraint data in internal coordinates (see module docstring)."""

    agents: int
    horizon: int
    dim: int
    step: float                      # l, the step bound
    start: np.ndarray | None = None  # (A, d)
    end: np.ndarray | None = None    # (A, d)
    lo: np.ndarray | None = None     # (d,)
    hi: np.ndarray | None = None
    smoothness: float = 0.0
    projection_rounds: int = 1
    room: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None  # internal X -> (r, grad)
    room_margin: float = 0.0         # the room kept at each point (internal length; l / 16 keeps segments clear)
    crossings: Callable[[np.ndarray], int] | None = None  # paths (A, T, d) -> segments through zones

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.agents, self.horizon, self.dim)

    def states(self, z: np.ndarray) -> np.ndarray:
        return z.reshape(self.shape)

    def poses(self, z: np.ndarray) -> tuple[np.ndarray, None]:
        """All agents' points (A T, d) in one time average; no rotations."""
        return z.reshape(-1, self.dim), None

    def chain(self, z: np.ndarray, gP: np.ndarray, gD=None) -> np.ndarray:
        return np.asarray(gP).ravel()

    def recentre(self, z: np.ndarray) -> np.ndarray:
        return z

    def reroute(self, z: np.ndarray) -> np.ndarray:
        """z with every stretch that enters a zone or leaves the fence replaced by a detour that keeps the
        room margin (:func:`emmd_cli.geometry.detour.clear_stretches`, its widest lattice the bounds): for
        the initial tour and for the restoration, where a segment across a wall has no gradient that leads
        around its end."""
        if self.room is None:
            return z
        m = self.room_margin

        def distance(X):
            return self.room(X)[0]

        box = None if self.lo is None else (self.lo, self.hi)
        paths = [detour.clear_stretches(P, lambda P: ~detour.clear_segments(P[:-1], P[1:], distance, m),
                                        lambda P: distance(P) >= detour.ANCHOR_CLEARANCE * m, distance, m,
                                        self.step, box)
                 for P in self.states(z)]
        return np.stack(paths).ravel()

    def freeze(self, z) -> None:
        return None

    def through_zones(self, z: np.ndarray) -> int:
        """How many of the paths' chords enter a zone or leave the fence (``crossings``; 0 without it)."""
        return 0 if self.crossings is None else self.crossings(self.poses(z)[0].reshape(self.agents, self.horizon, -1))

    def finish(self, z: np.ndarray) -> np.ndarray:
        return z

    def running_cost(self, z: np.ndarray) -> tuple[float, np.ndarray]:
        X = self.states(z)
        D = np.diff(X, axis=1)
        grad = np.zeros(self.shape)
        grad[:, 1:] += 2.0 * self.smoothness * D
        grad[:, :-1] -= 2.0 * self.smoothness * D
        return self.smoothness * float(np.sum(D * D)), grad.ravel()

    def layout(self) -> tuple[list[Part], list[Part]]:
        """The parts of :meth:`equality` and :meth:`inequality` (:mod:`emmd_cli.solver.blocks`)."""
        A, T, d = self.shape
        fixed = [Part(name, (A, d), ("agent", "coord")) for name, x in (("start", self.start), ("end", self.end))
                 if x is not None]
        ineq = [Part("step", (A, T - 1), ("agent", "step"))]
        if self.lo is not None:
            ineq += [Part(name, (A, T, d), ("agent", "step", "coord")) for name in ("bounds_lo", "bounds_hi")]
        if self.room is not None:
            ineq.append(Part("room", (A, T - 1, ROOM_POINTS), ("agent", "step", "point")))
        return fixed, ineq

    def equality(self, z: np.ndarray):
        X = self.states(z)
        parts, ends = [], []
        if self.start is not None:
            parts.append(((X[:, 0] - self.start) / self.step).ravel())
            ends.append(0)
        if self.end is not None:
            parts.append(((X[:, -1] - self.end) / self.step).ravel())
            ends.append(-1)
        if not parts:
            return no_constraint(z)
        size = self.agents * self.dim

        def vjp(v):
            out = np.zeros(self.shape)
            for i, t in enumerate(ends):
                out[:, t] += v[i * size:(i + 1) * size].reshape(self.agents, self.dim) / self.step
            return out.ravel()

        return np.concatenate(parts), vjp

    def inequality(self, z: np.ndarray):
        X = self.states(z)
        D = np.diff(X, axis=1)
        l2 = self.step**2
        parts = [((np.sum(D * D, axis=2) - l2) / l2).ravel()]
        nstep = self.agents * (self.horizon - 1)
        nb = X.size if self.lo is not None else 0
        if self.lo is not None:
            parts += [((self.lo - X) / self.step).ravel(), ((X - self.hi) / self.step).ravel()]
        if self.room is not None:
            r, gr = room_on_segments(self.room, X)
            parts.append(((self.room_margin - r) / self.step).ravel())

        def vjp(v):
            vs = v[:nstep].reshape(self.agents, self.horizon - 1, 1)
            gD = 2.0 * D * vs / l2
            out = np.zeros(self.shape)
            out[:, 1:] += gD
            out[:, :-1] -= gD
            if nb:
                out += (v[nstep + nb:nstep + 2 * nb] - v[nstep:nstep + nb]).reshape(self.shape) / self.step
            if self.room is not None:
                add_room_gradient(out, (-v[nstep + 2 * nb:] / self.step).reshape(r.shape)[..., None] * gr)
            return out.ravel()

        return np.concatenate(parts), vjp

    def violation(self, z: np.ndarray) -> float:
        """Largest violation in units of the step bound (steps: |dx| / l - 1)."""
        X = self.states(z)
        v = [np.max(np.linalg.norm(np.diff(X, axis=1), axis=2)) / self.step - 1.0 if self.horizon > 1 else 0.0]
        if self.start is not None:
            v.append(np.max(np.linalg.norm(X[:, 0] - self.start, axis=1)) / self.step)
        if self.end is not None:
            v.append(np.max(np.linalg.norm(X[:, -1] - self.end, axis=1)) / self.step)
        if self.lo is not None:
            v.append(np.max(np.maximum(self.lo - X, X - self.hi)) / self.step)
        if self.room is not None:
            v.append(np.max(self.room_margin - room_on_segments(self.room, X)[0]) / self.step)
        return float(max(0.0, *v))
