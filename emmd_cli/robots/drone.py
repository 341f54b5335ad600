"""Drone with a camera: full poses (position p_t, rotation R_t) over T steps, g = the camera pose.

Decision variables per step are the position and a local rotation perturbation
phi_t around a reference rotation: R_t = Rbar_t Exp(phi_t). Between outer
iterations of the solver the references are re-centred (Rbar_t <- R_t, phi_t <- 0),
so no parametrization singularity is ever met. All quantities are in the
solver's internal units (lengths divided by the position bandwidth).

Constraints (inequalities, scaled to be dimensionless):
- step:      (|p_{t+1} - p_t|^2 - l^2) / l^2 <= 0
- turn:      (1 + 2 cos(turn) - <R_t, R_{t+1}>_F) / (2 (1 - cos(turn))) <= 0, i.e. the
             rotation angle between consecutive poses is at most ``turn`` radians
- clearance: (c - d(x)) / c <= 0 at every position and one point per step (the midpoint, or
             ``segment_u``), d the smooth signed distance of :mod:`emmd_cli.geometry.clearance` (the exact
             one during the restoration)
- room:      keep-out zones and the fence as for :class:`emmd_cli.robots.point.PointRobot` (``room``)
A given start pose is held fixed (its variables never move). Running cost:
``smooth_p * sum |p_{t+1} - 2 p_t + p_{t-1}|^2 + smooth_r * sum (3 - <R_t, R_{t+1}>_F)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from emmd_cli.geometry import detour, lie
from emmd_cli.geometry.clearance import clearance_points, waypoint_gradient

from emmd_cli.robots import acceleration_cost, clearance_parts
from emmd_cli.robots.room import ROOM_POINTS, add_room_gradient, room_on_segments
from emmd_cli.solver.blocks import Part
from emmd_cli.solver.problem import no_constraint


ESCAPE_DIRECTIONS = 32     # candidate directions of DroneRobot.escape (a Fibonacci sphere) ...
ESCAPE_RADII = 8           # ... at this many radii
ESCAPE_SEGMENT_POINTS = 9  # points per segment where escape looks for a segment too near the surface


def _escape_directions() -> np.ndarray:
    """ESCAPE_DIRECTIONS unit vectors spread evenly over the sphere (Fibonacci lattice)."""
    k = np.arange(ESCAPE_DIRECTIONS) + 0.5
    z = 1.0 - 2.0 * k / ESCAPE_DIRECTIONS
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)



def _vee_skew(W: np.ndarray) -> np.ndarray:
    """(W32 - W23, W13 - W31, W21 - W12): the gradient of <R Exp(d), C> in d at 0, for W = R^T C."""
    return np.stack([W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0], W[..., 1, 0] - W[..., 0, 1]], -1)


@dataclass
class DroneRobot:
    horizon: int
    step: float
    turn: float
    Rbar: np.ndarray                          # (T, 3, 3) reference rotations (re-centred in place)
    fixed_position: np.ndarray | None = None  # start position, held fixed
    fixed_rotation: bool = False              # hold Rbar[0] (the start rotation) fixed
    clearance: float | None = None
    surface: object = None                    # emmd_cli.geometry.clearance.SurfaceDistance or ExactSurface (internal units)
    segment_u: np.ndarray | None = None       # where on each segment clearance is taken (None: midpoints)
    room: object = None                       # keep-out zones and fence: internal X -> (r, grad), or None
    room_margin: float = 0.0                  # the room kept at 9 points of each segment (l / 16 keeps it clear)
    crossings: object = None                  # paths (A, T, 3) -> segments deep in a zone (the zone barrier)
    smooth_p: float = 1e-3
    smooth_r: float = 1e-3
    projection_rounds: int = 3
    _mask: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        T = self.horizon
        mask = np.ones((2, T, 3))
        if self.fixed_position is not None:
            mask[0, 0] = 0.0
        if self.fixed_rotation:
            mask[1, 0] = 0.0
        self._mask = mask.ravel()

    # --- variables -------------------------------------------------------------------------------
    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = z.reshape(2, self.horizon, 3)
        return v[0], v[1]

    def pack(self, P: np.ndarray, Phi: np.ndarray) -> np.ndarray:
        return np.concatenate([P.ravel(), Phi.ravel()])

    def rotations(self, z: np.ndarray) -> np.ndarray:
        _, Phi = self.split(z)
        return self.Rbar @ lie.so3_exp(Phi)

    def poses(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (T, 3) and rotations (T, 3, 3); the camera looks along R[:, :, 2]."""
        return self.split(z)[0], self.rotations(z)

    def recentre(self, z: np.ndarray) -> np.ndarray:
        """Fold phi into the references; the poses (and so every function value) are unchanged."""
        P, _ = self.split(z)
        self.Rbar = self.rotations(z)
        return self.pack(P, np.zeros_like(P))

    def chain(self, z, gP, gD):
        """Gradient in z from gradients in positions and in body rotation increments d (R Exp(d))."""
        _, Phi = self.split(z)
        gPhi = np.einsum("tji,tj->ti", lie.right_jacobian(Phi), gD)
        return self.pack(gP, gPhi) * self._mask

    def finish(self, z: np.ndarray) -> np.ndarray:
        return z

    def escape(self, z: np.ndarray, points_per_segment: int = ESCAPE_SEGMENT_POINTS) -> np.ndarray:
        """z with every position that ends a segment too near the surface (its own position included) moved
        to the nearest of a fixed set of candidates (ESCAPE_DIRECTIONS directions at radii from 1/4 to 8
        clearances, about the position and about the midpoint of its neighbours) whose segments to both
        neighbours clear the surface (ESCAPE_SEGMENT_POINTS points on each, ends included), preferring
        those within a step of both neighbours; a position whose segments are clear already (its neighbour
        moved) or that has no clear candidate stays. For the
        restoration when projection stalls: in a gap narrower than twice the clearance, pushing along the
        distance gradient meets the opposite wall, a search does not (and a candidate beyond a step would
        be pulled back into the wall by the projection that follows)."""
        if self.clearance is None or self.surface is None:
            return z
        P, Phi = self.split(z)
        P = P.copy()
        c = self.clearance
        u = np.linspace(0.0, 1.0, points_per_segment)[None, :, None]

        def clear(A, B):  # (n,) the segments A_i B_i at least c from the surface at every checked point
            on = A[:, None] + u * (B - A)[:, None]
            return self.surface(on.reshape(-1, 3))[0].reshape(len(A), -1).min(axis=1) >= c

        bad = np.zeros(len(P), dtype=bool)
        near = ~clear(P[:-1], P[1:])
        bad[:-1] |= near
        bad[1:] |= near
        if self.fixed_position is not None:
            bad[0] = False
        offsets = (c * np.geomspace(0.25, 8.0, ESCAPE_RADII)[:, None, None] * _escape_directions()[None]).reshape(-1, 3)
        for t in np.flatnonzero(bad):  # in order, so each sees its moved predecessor
            nbs = [nb for nb in (t - 1, t + 1) if 0 <= nb < len(P)]
            centres = [P[t]] + ([0.5 * (P[t - 1] + P[t + 1])] if len(nbs) == 2 else [])
            cand = np.vstack([P[t]] + [ctr + offsets for ctr in centres])  # itself first
            cand = cand[np.argsort(np.sum((cand - P[t]) ** 2, axis=1), kind="stable")]
            ok = np.ones(len(cand), dtype=bool)
            within = np.ones(len(cand), dtype=bool)
            for nb in nbs:
                ok &= clear(cand, np.broadcast_to(P[nb], cand.shape))
                within &= np.sum((cand - P[nb]) ** 2, axis=1) <= self.step ** 2
            if ok[0]:  # its segments are clear now (a neighbour moved): it stays
                continue
            if (ok & within).any():
                P[t] = cand[np.argmax(ok & within)]
            elif ok.any():
                P[t] = cand[np.argmax(ok)]
        return self.pack(P, Phi)

    def reroute(self, z: np.ndarray) -> np.ndarray:
        """z with each stretch of segments too near the surface replaced by the shortest clear detour
        between the nearest waypoints on either side that keep 1.25 clearances
        (:mod:`emmd_cli.geometry.detour`), resampled over as many neighbouring steps as it needs at the
        step bound; rotations stay with their step. For the restoration when a path threads a gap
        narrower than twice the clearance: neither projection nor :meth:`escape` leaves it, the detour
        goes around."""
        if self.clearance is None or self.surface is None:
            return z
        P, Phi = self.split(z)
        return self.pack(detour.around_surface(P, self.surface, self.clearance, self.step, self.segment_u), Phi)

    # --- cost ------------------------------------------------------------------------------------
    def running_cost(self, z):
        P, R = self.poses(z)
        acc, gP = acceleration_cost(P)
        W = np.einsum("tji,tjk->tik", R[:-1], R[1:])  # R_t^T R_{t+1}
        tr = np.trace(W, axis1=1, axis2=2)
        gD = np.zeros_like(P)
        gD[:-1] -= _vee_skew(W)
        gD[1:] -= _vee_skew(np.transpose(W, (0, 2, 1)))
        val = self.smooth_p * acc + self.smooth_r * float(np.sum(3.0 - tr))
        return val, self.chain(z, self.smooth_p * gP, self.smooth_r * gD)

    # --- constraints -----------------------------------------------------------------------------
    def equality(self, z):
        return no_constraint(z)

    def through_zones(self, z: np.ndarray) -> int:
        """How many segments come deep into a zone (``crossings``; 0 without it)."""
        return 0 if self.crossings is None else self.crossings(self.split(z)[0][None])

    def freeze(self, z: np.ndarray | None) -> None:
        """Linearize the clearance distance at ``z`` (None restores it): the final projection moves
        waypoints by a few per cent of a step, where the linear model is accurate and needs no queries."""
        if self.surface is not None:
            self.surface.freeze(None if z is None else clearance_points(self.split(z)[0], self.segment_u))

    def layout(self) -> tuple[list[Part], list[Part]]:
        """No equalities; the parts of :meth:`inequality` (:mod:`emmd_cli.solver.blocks`)."""
        T = self.horizon
        ineq = [Part("step", (T - 1,), ("step",)), Part("turn", (T - 1,), ("step",))]
        if self.clearance is not None:
            ineq += clearance_parts(T)
        if self.room is not None:
            ineq.append(Part("room", (T - 1, ROOM_POINTS), ("step", "point")))
        return [], ineq

    def inequality(self, z):
        P, R = self.poses(z)
        T = self.horizon
        D = P[1:] - P[:-1]
        l2 = self.step**2
        W = np.einsum("tji,tjk->tik", R[:-1], R[1:])
        cth = np.cos(self.turn)
        scale_r = 2.0 * (1.0 - cth)
        parts = [(np.sum(D * D, axis=1) - l2) / l2, (1.0 + 2.0 * cth - np.trace(W, axis1=1, axis2=2)) / scale_r]
        if self.clearance is not None:
            d, dgrad = self.surface(clearance_points(P, self.segment_u))
            parts.append((self.clearance - d) / self.clearance)
        nc = len(parts[-1]) if self.clearance is not None else 0
        if self.room is not None:
            r, gr = room_on_segments(self.room, P)
            parts.append(((self.room_margin - r) / self.step).ravel())

        def vjp(v):
            vs, vr = v[:T - 1], v[T - 1:2 * (T - 1)]
            gP = np.zeros_like(P)
            gD = np.zeros_like(P)
            g = 2.0 * D * (vs / l2)[:, None]
            gP[1:] += g
            gP[:-1] -= g
            gD[:-1] -= _vee_skew(W) * (vr / scale_r)[:, None]
            gD[1:] -= _vee_skew(np.transpose(W, (0, 2, 1))) * (vr / scale_r)[:, None]
            k = 2 * (T - 1)
            if self.clearance is not None:
                gP -= waypoint_gradient(dgrad * (v[k:k + nc] / self.clearance)[:, None], T, self.segment_u)
            if self.room is not None:
                add_room_gradient(gP, (-v[k + nc:] / self.step).reshape(r.shape)[..., None] * gr)
            return self.chain(z, gP, gD)

        return np.concatenate(parts), vjp

    def violation(self, z) -> float:
        """Largest violation: step and clearance in their own units (|dp|/l - 1, 1 - d/c), turns as angle/turn - 1."""
        P, R = self.poses(z)
        v = [np.max(np.linalg.norm(np.diff(P, axis=0), axis=1)) / self.step - 1.0]
        W = np.einsum("tji,tjk->tik", R[:-1], R[1:])
        ang = np.linalg.norm(lie.so3_log(W), axis=1)
        v.append(np.max(ang) / self.turn - 1.0)
        if self.clearance is not None:
            d, _ = self.surface(clearance_points(P, self.segment_u))
            v.append(np.max(1.0 - d / self.clearance))
        if self.fixed_position is not None:
            v.append(np.linalg.norm(P[0] - self.fixed_position) / self.step)
        if self.room is not None:
            v.append(np.max(self.room_margin - room_on_segments(self.room, P)[0]) / self.step)
        return float(max(0.0, *v))
