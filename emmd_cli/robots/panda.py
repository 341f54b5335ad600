"""Franka Emika Panda with a wrist camera: joint angles q_t (7 per step), g = the camera pose by FK.

Decision variables are the joint angles (radians). The camera pose is the flange pose
times a fixed tool transform (see :mod:`kernels.kinematics`); positions enter the
objective in the solver's internal units ((x - centre) / scale). Constraints:
- joint limits:     (q - q_max) / range <= 0, (q_min - q) / range <= 0
- joint velocities: (+-(q_{t+1} - q_t) - v_max dt) / (v_max dt) <= 0 (linear)
- joint accelerations: (+-(q_{t+1} - 2 q_t + q_{t-1}) - a_max dt^2) / (a_max dt^2) <= 0 (linear; Franka's
  limits, A_MAX)
- clearance:        (c - d(x)) / c <= 0 at every camera position and one point per step (see the drone)
- room:             keep-out zones and fence at 9 points of every segment between camera positions at least
                    ``room_margin`` (in units of ``room_scale``), as for the drone
A given start configuration is held fixed; an end configuration is an equality. With ``before`` (the joint
angles one step before the start: a resumed plan's last flown step) the first acceleration
q_1 - 2 q_0 + before is bounded too, so the motion continues across the seam.
Running cost: ``smoothness * sum |q_{t+1} - 2 q_t + q_{t-1}|^2`` (joint accelerations).
After the final projection :meth:`PandaRobot.finish` enforces the joint and velocity limits exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from emmd_cli.geometry.clearance import clearance_points, waypoint_gradient
from emmd_cli.kernels.kinematics import forward
from emmd_cli.robots.arm_links import skeleton
from emmd_cli.robots import acceleration_cost, clearance_parts
from emmd_cli.robots.room import ROOM_POINTS, add_room_gradient, room_on_segments
from emmd_cli.solver.blocks import Part
from emmd_cli.solver.problem import no_constraint

Q_MIN = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
Q_MAX = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
V_MAX = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])      # rad/s
A_MAX = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])          # rad/s^2 (Franka's joint-space limits)
READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])


@dataclass
class PandaRobot:
    horizon: int
    dt: float
    tool: np.ndarray                   # 4 x 4 camera frame in the flange frame (metres)
    centre: np.ndarray                 # base-frame point that maps to internal 0
    scale: float                       # metres per internal unit
    start: np.ndarray = field(default_factory=lambda: READY.copy())
    end: np.ndarray | None = None
    clearance: float | None = None     # internal units
    surface: object = None             # emmd_cli.geometry.clearance.SurfaceDistance or ExactSurface (internal units)
    segment_u: np.ndarray | None = None  # where on each segment clearance is taken (None: midpoints)
    smoothness: float = 1e-3
    q_min: np.ndarray = field(default_factory=lambda: Q_MIN.copy())
    q_max: np.ndarray = field(default_factory=lambda: Q_MAX.copy())
    projection_rounds: int = 1
    room: object = None                # keep-out zones and fence: internal X -> (r, grad), or None
    room_margin: float = 0.0           # internal units
    room_scale: float = 1.0            # the internal length the room constraint is scaled by
    base: np.ndarray | None = None     # 4 x 4 pose of the arm's base in the world (metres); None: the world
    before: np.ndarray | None = None   # (7,) joint angles one step before the start (a resumed plan), or None

    def __post_init__(self):
        self.vstep = V_MAX * self.dt
        self.astep = A_MAX * self.dt * self.dt
        self.range = self.q_max - self.q_min
        mask = np.ones((self.horizon, 7))
        mask[0] = 0.0
        self._mask = mask.ravel()
        self._fk_key = None

    def joints(self, z):
        return z.reshape(self.horizon, 7)

    def with_before(self, Q: np.ndarray) -> np.ndarray:
        """The joint angles Q (T, 7) with the step before the start first, when there is one (its second
        differences are every acceleration the bounds hold)."""
        return Q if self.before is None else np.vstack([self.before, Q])

    def _kinematics(self, z):
        """Camera positions (internal units), rotations and Jacobians (J_v in internal units per radian),
        cached for the last z (the cost and its chain rule ask for the same z)."""
        key = z.tobytes()
        if key != self._fk_key:
            P, R, J = forward(self.joints(z), self.tool)
            J = J.copy()
            if self.base is not None:  # the base's pose: positions, rotations and both Jacobian halves turned
                Rb, tb = self.base[:3, :3], self.base[:3, 3]
                P, R = P @ Rb.T + tb, Rb @ R
                J = np.concatenate([Rb @ J[:, :3], Rb @ J[:, 3:]], axis=1)
            J[:, :3] /= self.scale
            self._fk_key, self._fk = key, ((P - self.centre) / self.scale, R, J)
        return self._fk

    def links(self, Q: np.ndarray, jacobian: bool = True):
        """The arm's skeleton (:mod:`emmd_cli.robots.arm_links`) at joint angles Q (n, 7): points (n, K, 3) in
        internal units of the world and their Jacobians (n, K, 3, 7) per radian (None without ``jacobian``)."""
        X, J = skeleton(Q, self.tool, with_jacobian=jacobian, base=self.base)
        return (X - self.centre) / self.scale, None if J is None else J / self.scale

    def poses(self, z):
        """Camera positions (T, 3) in internal units and rotations (T, 3, 3)."""
        P, R, _ = self._kinematics(z)
        return P, R

    def chain(self, z, gP, gD):
        """Joint gradient from gradients in camera positions and body rotation increments (None: none)."""
        _, R, J = self._kinematics(z)
        g = np.einsum("tki,tk->ti", J[:, :3], gP)
        if gD is not None:
            gw = np.einsum("tij,tj->ti", R, gD)                   # world angular gradient
            g = g + np.einsum("tki,tk->ti", J[:, 3:], gw)
        return g.ravel() * self._mask

    def recentre(self, z):
        return z

    def running_cost(self, z):
        acc, g = acceleration_cost(self.joints(z))
        return self.smoothness * acc, self.smoothness * g.ravel() * self._mask

    def equality(self, z):
        if self.end is None:
            return no_constraint(z)
        Q = self.joints(z)

        def vjp(v):
            g = np.zeros_like(Q)
            g[-1] = v / self.range
            return g.ravel() * self._mask

        return (Q[-1] - self.end) / self.range, vjp

    def layout(self) -> tuple[list[Part], list[Part]]:
        """The parts of :meth:`equality` and :meth:`inequality` (:mod:`emmd_cli.solver.blocks`)."""
        T = self.horizon
        eq = [] if self.end is None else [Part("end", (7,), ("joint",))]
        accels = T - 1 if self.before is not None else T - 2
        shapes = (("joint_hi", T), ("joint_lo", T), ("velocity_hi", T - 1), ("velocity_lo", T - 1),
                  ("accel_hi", accels), ("accel_lo", accels))
        ineq = [Part(name, (n, 7), ("step", "joint")) for name, n in shapes]
        if self.clearance is not None:
            ineq += clearance_parts(T)
        if self.room is not None:
            ineq.append(Part("room", (T - 1, ROOM_POINTS), ("step", "point")))
        return eq, ineq

    def inequality(self, z):
        Q = self.joints(z)
        T = self.horizon
        D, D2 = np.diff(Q, axis=0), np.diff(self.with_before(Q), n=2, axis=0)
        parts = [((Q - self.q_max) / self.range).ravel(), ((self.q_min - Q) / self.range).ravel(),
                 ((D - self.vstep) / self.vstep).ravel(), ((-D - self.vstep) / self.vstep).ravel(),
                 ((D2 - self.astep) / self.astep).ravel(), ((-D2 - self.astep) / self.astep).ravel()]
        nc = 0
        if self.clearance is not None:
            d, dgrad = self.surface(clearance_points(self.poses(z)[0], self.segment_u))
            parts.append((self.clearance - d) / self.clearance)
            nc = len(d)
        if self.room is not None:
            r, gr = room_on_segments(self.room, self.poses(z)[0])
            parts.append(((self.room_margin - r) / self.room_scale).ravel())
        n = T * 7
        m = (T - 1) * 7
        k = 2 * n + 2 * m
        a = D2.size

        def vjp(v):
            g = (v[:n] - v[n:2 * n]).reshape(T, 7) / self.range
            gv = (v[2 * n:2 * n + m] - v[2 * n + m:k]).reshape(T - 1, 7) / self.vstep
            g[1:] += gv
            g[:-1] -= gv
            ga = (v[k:k + a] - v[k + a:k + 2 * a]).reshape(-1, 7) / self.astep
            if self.before is not None:  # the first row's q_{-1} is the fixed step before
                g[1] += ga[0]
                g[0] -= 2.0 * ga[0]
                ga = ga[1:]
            g[2:] += ga
            g[1:-1] -= 2.0 * ga
            g[:-2] += ga
            out = g.ravel() * self._mask
            gP = np.zeros((T, 3))
            if self.clearance is not None:
                gc = -dgrad * (v[k + 2 * a:k + 2 * a + nc] / self.clearance)[:, None]
                gP += waypoint_gradient(gc, T, self.segment_u)
            if self.room is not None:
                add_room_gradient(gP, (-v[k + 2 * a + nc:] / self.room_scale).reshape(r.shape)[..., None] * gr)
            if nc or self.room is not None:
                out = out + self.chain(z, gP, None)
            return out

        return np.concatenate(parts), vjp

    def freeze(self, z):
        if self.surface is not None:
            self.surface.freeze(None if z is None else clearance_points(self.poses(z)[0], self.segment_u))

    def violation(self, z) -> float:
        Q = self.joints(z)
        D = np.diff(Q, axis=0)
        v = [np.max((Q - self.q_max) / self.range), np.max((self.q_min - Q) / self.range),
             np.max(np.abs(D) / self.vstep - 1.0),
             np.max(np.abs(np.diff(self.with_before(Q), n=2, axis=0)) / self.astep - 1.0, initial=-1.0)]
        if self.clearance is not None:
            d, _ = self.surface(clearance_points(self.poses(z)[0], self.segment_u))
            v.append(np.max(1.0 - d / self.clearance))
        if self.end is not None:
            v.append(np.max(np.abs(Q[-1] - self.end) / self.range))
        if self.room is not None:
            v.append(np.max(self.room_margin - room_on_segments(self.room, self.poses(z)[0])[0]) / self.room_scale)
        return float(max(0.0, *v))

    def finish(self, z):
        """Exact joint and velocity limits: a forward pass that clips each step, then each angle.

        Clipping q_t into [q_min, q_max] cannot lengthen the step from q_{t-1}, which is
        already inside, so both limits then hold exactly.
        """
        Q = self.joints(z).copy()
        Q[0] = np.clip(Q[0], self.q_min, self.q_max)
        for t in range(1, self.horizon):
            step = np.clip(Q[t] - Q[t - 1], -self.vstep, self.vstep)
            Q[t] = np.clip(Q[t - 1] + step, self.q_min, self.q_max)
        return Q.ravel()
