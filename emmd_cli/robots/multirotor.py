"""Gimballed multirotor: a double-integrator position, body yaw and gimbal pitch (no camera roll).

Decision variables, in the solver's internal units (lengths divided by the position bandwidth, angles
in radians): the control points C (T + 1, 3) of the position's uniform quadratic B-spline in time (as
:mod:`emmd_cli.robots.double_integrator`: knot k at time k dt is p_k = (c_k + c_{k+1}) / 2 with velocity
(c_{k+1} - c_k) / dt, and a constant acceleration (c_{k+2} - 2 c_{k+1} + c_k) / dt^2 over each step),
then the yaw psi (T,) and the gimbal pitch theta (T,) at the knots. The camera rotation is
:func:`emmd_cli.geometry.gimbal.camera_rotation` (psi, theta): its image x axis is always horizontal.

Constraints, scaled to be dimensionless (l = horizontal speed x dt, lz = climb rate x dt,
alpha = acceleration x dt^2, internal; byaw, bpitch radians per step):

- speed:  (|D_xy|^2 - l^2) / l^2 <= 0 and (D_z^2 - lz^2) / lz^2 <= 0 for D = c_{k+1} - c_k (T each);
  the velocity is linear in time within a step, so the bounds hold at every instant
- accel:  (|c_{k+2} - 2 c_{k+1} + c_k|^2 - alpha^2) / alpha^2 <= 0                   (T - 1)
- yaw and pitch rates: (dpsi^2 - byaw^2) / byaw^2 <= 0, (dtheta^2 - bpitch^2) / bpitch^2 <= 0 (T - 1 each)
- gimbal range: (lo - theta) / bpitch <= 0 and (theta - hi) / bpitch <= 0           (T each)
- clearance: (c + alpha / 8 - d(x)) / c <= 0 at every knot and one point of each chord between knots
  (``segment_u``): each step's piece of curve lies within |a| dt^2 / 8 <= alpha / 8 of its chord, so
  the chord (what a waypoint autopilot flies) and the curve both keep the clearance
- room: keep-out zones and fence at ROOM_POINTS points of each piece of curve at least ``room_margin``
- rest: (c_1 - c_0) / l = 0 (a fixed start holds c_0 and c_1 exactly: at rest, or at its
  ``start_velocity``) and (c_T - c_{T-1}) / l = 0 unless ``end_free`` (equalities).

A given start position (and start yaw and pitch) is held fixed: those variables never move.
Running cost: ``smoothness * (sum |c_{k+1} - c_k|^2 + sum dpsi^2 + sum dtheta^2)``.
Implements :class:`emmd_cli.robots.Robot`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from emmd_cli.geometry import gimbal
from emmd_cli.geometry.clearance import clearance_points, waypoint_gradient
from emmd_cli.geometry.spline import curve_points, curve_weights
from emmd_cli.robots import clearance_parts
from emmd_cli.robots.room import ROOM_POINTS, ROOM_U
from emmd_cli.solver.blocks import Part
from emmd_cli.solver.problem import no_constraint


def _bounded(D: np.ndarray, bound: float):
    """(D^2 - b^2) / b^2 for values D (n,), and the gradient map v -> dD."""
    b2 = bound * bound
    return (D * D - b2) / b2, lambda v: 2.0 * D * v / b2


@dataclass
class MultirotorRobot:
    horizon: int
    dt: float                         # seconds per step
    step: float                       # l: horizontal speed x dt, internal
    climb: float                      # lz: climb rate x dt, internal
    accel: float                      # alpha: acceleration x dt^2, internal
    yaw_step: float                   # radians per step
    pitch_step: float                 # radians per step
    pitch_range: tuple[float, float]  # radians
    start: np.ndarray | None = None   # (3,) internal, held fixed (at rest, or at ``start_velocity``)
    start_velocity: np.ndarray | None = None  # (3,) internal units per second at a fixed start (None: at rest)
    start_angles: np.ndarray | None = None  # (yaw, pitch) radians, held fixed
    end_free: bool = False
    clearance: float | None = None
    surface: object = None            # emmd_cli.geometry.clearance.SurfaceDistance or ExactSurface (internal units)
    segment_u: np.ndarray | None = None
    room: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None  # internal X -> (r, grad)
    room_margin: float = 0.0
    crossings: Callable[[np.ndarray], int] | None = None  # knot paths (A, T, 3) -> chords deep in a zone
    smoothness: float = 1e-3
    projection_rounds: int = 3
    _mask: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        T = self.horizon
        mask = np.ones(3 * (T + 1) + 2 * T)
        if self.start is not None:
            mask[:6] = 0.0
        if self.start_angles is not None:
            mask[3 * (T + 1)] = mask[3 * (T + 1) + T] = 0.0
        self._mask = mask

    @property
    def start_points(self) -> tuple[np.ndarray, np.ndarray]:
        """The two fixed control points of a fixed start: c_0, c_1 = start -+ v dt / 2 (v its velocity, 0 at
        rest), so the first knot is the start and its velocity v."""
        half = np.zeros(3) if self.start_velocity is None else 0.5 * self.dt * np.asarray(self.start_velocity)
        return self.start - half, self.start + half

    @property
    def sag(self) -> float:
        """The most a piece of curve strays from its chord (internal units)."""
        return self.accel / 8.0

    # --- variables -------------------------------------------------------------------------------
    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        T = self.horizon
        n = 3 * (T + 1)
        return z[:n].reshape(T + 1, 3), z[n:n + T], z[n + T:]

    def pack(self, C: np.ndarray, yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
        return np.concatenate([np.ravel(C), yaw, pitch])

    def knots(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Knot positions (T, 3) and velocities (T, 3), internal units per second."""
        C = self.split(z)[0]
        return 0.5 * (C[:-1] + C[1:]), np.diff(C, axis=0) / self.dt

    def poses(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Knot positions (T, 3) and camera rotations (T, 3, 3); the camera looks along R[:, :, 2]."""
        C, yaw, pitch = self.split(z)
        return 0.5 * (C[:-1] + C[1:]), gimbal.camera_rotation(yaw, pitch)

    def chain(self, z, gP, gD):
        """Gradient in z from gradients in knot positions and in body rotation increments d (R Exp(d))."""
        C, yaw, pitch = self.split(z)
        gC = np.zeros_like(C)
        gC[:-1] += 0.5 * gP
        gC[1:] += 0.5 * gP
        if gD is None:
            gyaw, gpitch = np.zeros_like(yaw), np.zeros_like(pitch)
        else:
            about_z, _ = gimbal.body_axes(gimbal.camera_rotation(yaw, pitch))
            gyaw, gpitch = np.sum(gD * about_z, axis=1), gD[:, 0]
        return self.pack(gC, gyaw, gpitch) * self._mask

    def recentre(self, z: np.ndarray) -> np.ndarray:
        return z

    def finish(self, z: np.ndarray) -> np.ndarray:
        """The rests and the gimbal range made exact (the solver meets constraints to its tolerance)."""
        C, yaw, pitch = self.split(z)
        C, pitch = C.copy(), np.clip(pitch, *self.pitch_range)
        if self.start is not None:
            C[0], C[1] = self.start_points
        else:
            C[0] = C[1] = 0.5 * (C[0] + C[1])
        if not self.end_free:
            C[-2] = C[-1] = 0.5 * (C[-2] + C[-1])
        return self.pack(C, yaw, pitch)

    def through_zones(self, z: np.ndarray) -> int:
        """How many chords between knots come deep into a zone (``crossings``; 0 without it)."""
        return 0 if self.crossings is None else self.crossings(self.knots(z)[0][None])

    def freeze(self, z: np.ndarray | None) -> None:
        """Linearize the clearance distance at ``z`` (None restores it), as the drone does."""
        if self.surface is not None:
            self.surface.freeze(None if z is None else clearance_points(self.knots(z)[0], self.segment_u))

    # --- cost ------------------------------------------------------------------------------------
    def running_cost(self, z):
        C, yaw, pitch = self.split(z)
        D, dy, dp = np.diff(C, axis=0), np.diff(yaw), np.diff(pitch)
        s = self.smoothness
        gC, gy, gp = np.zeros_like(C), np.zeros_like(yaw), np.zeros_like(pitch)
        gC[1:] += 2 * s * D
        gC[:-1] -= 2 * s * D
        gy[1:] += 2 * s * dy
        gy[:-1] -= 2 * s * dy
        gp[1:] += 2 * s * dp
        gp[:-1] -= 2 * s * dp
        value = s * float(np.sum(D * D) + np.sum(dy * dy) + np.sum(dp * dp))
        return value, self.pack(gC, gy, gp) * self._mask

    # --- constraints -----------------------------------------------------------------------------
    def _room(self, C: np.ndarray):
        on = curve_points(C[None], ROOM_U)[0]  # (T - 1, K, 3)
        r, g = self.room(on.reshape(-1, 3))
        return r.reshape(on.shape[:-1]), g.reshape(on.shape)

    def equality(self, z):
        C = self.split(z)[0]
        rows = []  # (value (3,), index of the later control point): c_j - c_{j-1}
        if self.start is None:
            rows.append((C[1] - C[0], 1))
        if not self.end_free:
            rows.append((C[-1] - C[-2], self.horizon))
        if not rows:
            return no_constraint(z)
        values = np.stack([r for r, _ in rows]) / self.step

        def vjp(v):
            gC = np.zeros_like(C)
            for (_, j), vj in zip(rows, v.reshape(values.shape)):
                gC[j] += vj / self.step
                gC[j - 1] -= vj / self.step
            return self.pack(gC, np.zeros(self.horizon), np.zeros(self.horizon)) * self._mask

        return values.ravel(), vjp

    def layout(self) -> tuple[list[Part], list[Part]]:
        """The parts of :meth:`equality` and :meth:`inequality` (:mod:`emmd_cli.solver.blocks`)."""
        T = self.horizon
        eq = [Part(name, (3,), ("coord",)) for name, on in (("rest_start", self.start is None),
                                                             ("rest_end", not self.end_free)) if on]
        ineq = [Part(name, (n,), ("step",)) for name, n in (("speed", T), ("climb", T), ("accel", T - 1),
                                                             ("yaw_rate", T - 1), ("pitch_rate", T - 1),
                                                             ("gimbal_lo", T), ("gimbal_hi", T))]
        if self.clearance is not None:
            ineq += clearance_parts(T)
        if self.room is not None:
            ineq.append(Part("room", (T - 1, ROOM_POINTS), ("step", "point")))
        return eq, ineq

    def inequality(self, z):
        C, yaw, pitch = self.split(z)
        T = self.horizon
        D, D2 = np.diff(C, axis=0), np.diff(C, n=2, axis=0)
        lo, hi = self.pitch_range
        h2 = self.step ** 2
        parts = [(np.sum(D[:, :2] ** 2, axis=1) - h2) / h2]
        vert, g_vert = _bounded(D[:, 2], self.climb)
        a2 = self.accel ** 2
        yaw_rate, g_yaw = _bounded(np.diff(yaw), self.yaw_step)
        pitch_rate, g_pitch = _bounded(np.diff(pitch), self.pitch_step)
        parts += [vert, (np.sum(D2 * D2, axis=1) - a2) / a2, yaw_rate, pitch_rate,
                  (lo - pitch) / self.pitch_step, (pitch - hi) / self.pitch_step]
        P = 0.5 * (C[:-1] + C[1:])
        nc = 0
        if self.clearance is not None:
            d, dgrad = self.surface(clearance_points(P, self.segment_u))
            parts.append((self.clearance + self.sag - d) / self.clearance)
            nc = len(d)
        if self.room is not None:
            r, gr = self._room(C)
            parts.append(((self.room_margin - r) / self.step).ravel())
        sizes = [T, T, T - 1, T - 1, T - 1, T, T, nc]
        cuts = np.cumsum(sizes)

        def vjp(v):
            vh, vv, va, vy, vp, vlo, vhi, vc = np.split(v[:cuts[-1]], cuts[:-1])
            gC, gy, gp = np.zeros_like(C), np.zeros(T), np.zeros(T)
            gD = np.zeros_like(D)
            gD[:, :2] = 2.0 * D[:, :2] * (vh / h2)[:, None]
            gD[:, 2] = g_vert(vv)
            gC[1:] += gD
            gC[:-1] -= gD
            gA = 2.0 * D2 * (va / a2)[:, None]
            gC[2:] += gA
            gC[1:-1] -= 2.0 * gA
            gC[:-2] += gA
            dy, dp = g_yaw(vy), g_pitch(vp)
            gy[1:] += dy
            gy[:-1] -= dy
            gp[1:] += dp
            gp[:-1] -= dp
            gp += (vhi - vlo) / self.pitch_step
            if nc:
                gP = -waypoint_gradient(dgrad * (vc / self.clearance)[:, None], T, self.segment_u)
                gC[:-1] += 0.5 * gP
                gC[1:] += 0.5 * gP
            if self.room is not None:
                g = (-v[cuts[-1]:] / self.step).reshape(r.shape)[..., None] * gr  # (T - 1, K, 3)
                B = curve_weights(ROOM_U)
                for j in range(3):
                    gC[j:T - 1 + j] += np.einsum("tkd,k->td", g, B[:, j])
            return self.pack(gC, gy, gp) * self._mask

        return np.concatenate(parts), vjp

    def violation(self, z) -> float:
        """Largest violation relative to its bound (speeds, acceleration, rates, the pitch range in units of
        a pitch step, clearance in its own units, rests and zones in units of the step)."""
        C, yaw, pitch = self.split(z)
        D = np.diff(C, axis=0)
        lo, hi = self.pitch_range
        v = [np.max(np.linalg.norm(D[:, :2], axis=1)) / self.step - 1.0, np.max(np.abs(D[:, 2])) / self.climb - 1.0,
             np.max(np.linalg.norm(np.diff(C, n=2, axis=0), axis=1), initial=0.0) / self.accel - 1.0,
             np.max(np.abs(np.diff(yaw))) / self.yaw_step - 1.0, np.max(np.abs(np.diff(pitch))) / self.pitch_step - 1.0,
             np.max(np.maximum(lo - pitch, pitch - hi)) / self.pitch_step]
        if self.start is None:
            v.append(np.linalg.norm(C[1] - C[0]) / self.step)
        if not self.end_free:
            v.append(np.linalg.norm(C[-1] - C[-2]) / self.step)
        if self.clearance is not None:
            d, _ = self.surface(clearance_points(0.5 * (C[:-1] + C[1:]), self.segment_u))
            v.append(np.max(1.0 - (d - self.sag) / self.clearance))
        if self.room is not None:
            v.append(np.max(self.room_margin - self._room(C)[0]) / self.step)
        return float(max(0.0, *v))
