"""The exact check of a finished plan: every constraint, in the input's units, after the solve.

A plan is ``feasible`` only when every check below passes within the tolerance ``tol``
(relative to the bound: a step may be up to (1 + tol) x the step bound, a camera no
closer than (1 - tol) x the clearance). Each check returns :class:`Violation` records
naming the constraint, the time step and the relative amount:

- ``step`` (|x[t+1] - x[t]| / L - 1), ``turn`` (angle / bound - 1), ``velocity`` (joint
  steps against v_max dt), ``joint_limit`` (excess over the range, exact: no tolerance);
- ``speed`` and ``acceleration`` of a double integrator (|v| / v_max - 1, |dv / dt| / a_max - 1);
- ``keep_out`` and ``geofence``: a segment that enters a zone or leaves the fence, decided exactly (no
  tolerance; the amount is the depth in step bounds);
- ``bounds`` (excess over the box side), ``start`` / ``end`` (distance / step bound);
- ``clearance`` at every waypoint and along every segment (exact segment-to-triangle
  distance, :meth:`emmd_cli.geometry.proximity.MeshQuery.segments`): 1 - d / c; ``inside``: a
  waypoint inside the body (winding number > 1/2): 1 + depth / c;
- ``finite``: NaN or infinite values anywhere.

Angles in radians, lengths in the input's units.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from emmd_cli.geometry import lie
from emmd_cli.geometry.arcs import arcs, sagitta
from emmd_cli.geometry.spline import curve_points, from_knots
from emmd_cli.geometry.zones import lowest_on_segments
from emmd_cli.robots.arm_links import closest_links
from emmd_cli.robots.fleet import closest_approach


def _apart(value: float, bound: float) -> tuple[str, str]:
    """Both numbers with the fewest significant digits (at least 4) that tell them apart."""
    for digits in range(4, 18):
        a, b = f"{value:.{digits}g}", f"{bound:.{digits}g}"
        if a != b:
            return a, b
    return a, b


@dataclass(frozen=True)
class Violation:
    """One broken constraint: ``step`` is the time step (a segment t -> t+1 for steps, turns and
    segment clearances), ``amount`` relative to the bound, ``value`` and ``bound`` in their units."""

    constraint: str
    step: int
    amount: float
    value: float = float("nan")
    bound: float = float("nan")
    agent: int = 0
    where: str = ""     # clearance: "waypoint" or "segment"

    def describe(self) -> str:
        segment = self.where == "segment" or self.constraint in ("step", "turn", "velocity", "keep_out", "geofence")
        at = f"segment {self.step}-{self.step + 1}" if segment else f"step {self.step}"
        who = f"agent {self.agent}, " if self.agent else ""
        value, bound = _apart(self.value, self.bound)
        what = {"clearance": f"clearance {value} < {bound}",
                "bounds": f"{self.value:.4g} outside the bounds",
                "inside": f"inside the body ({self.value:.4g} deep)",
                "keep_out": f"{self.where} entered ({-self.value:.4g} deep)",
                "geofence": f"geofence left ({-self.value:.4g} beyond)",
                "finite": "non-finite value"}.get(self.constraint, f"{self.constraint} {value} > {bound}")
        return f"{what} at {who}{at} (by {self.amount:.3g})"

    def as_dict(self) -> dict:
        out = {"constraint": self.constraint, "step": self.step, "amount": self.amount, "value": self.value,
               "bound": self.bound, "agent": self.agent}
        return {**out, "where": self.where} if self.where else out


@dataclass(frozen=True)
class Verdict:
    """All violations beyond ``tol`` (worst first), the largest relative amount over every check
    (within tolerance or not), and the exact smallest clearance (None without a clearance)."""

    violations: tuple[Violation, ...]
    worst: float
    tol: float
    min_clearance: float | None = None

    @property
    def feasible(self) -> bool:
        return not self.violations

    def message(self, limit: int = 3) -> str:
        shown = "; ".join(v.describe() for v in self.violations[:limit])
        more = f"; and {len(self.violations) - limit} more" if len(self.violations) > limit else ""
        return f"{len(self.violations)} constraint violation{'s' if len(self.violations) != 1 else ''}: {shown}{more}"


EXACT = ("finite", "inside", "joint_limit", "keep_out", "geofence", "gimbal_pitch")  # violations at any amount


def judge(checks: list[list[Violation]], tol: float, min_clearance: float | None = None) -> Verdict:
    """The verdict over the results of the checks below (every record, within tolerance or not)."""
    records = [v for block in checks for v in block]
    beyond = sorted((v for v in records if v.amount > tol or v.constraint in EXACT),
                    key=lambda v: -v.amount)
    worst = max((v.amount for v in records), default=0.0)
    return Verdict(violations=tuple(beyond), worst=float(max(worst, 0.0)), tol=tol, min_clearance=min_clearance)


def _records(name: str, amounts: np.ndarray, values: np.ndarray, bound: float, agent: int = 0,
             where: str = "") -> list[Violation]:
    """Records for the entries with a positive amount, and for the worst entry (to report its margin)."""
    amounts = np.asarray(amounts, dtype=float)
    if amounts.size == 0:
        return []
    keep = sorted(set(np.flatnonzero(amounts > 0).tolist()) | {int(np.argmax(amounts))})
    return [Violation(name, i, float(amounts[i]), float(values[i]), float(bound), agent, where) for i in keep]


def check_finite(states: np.ndarray) -> list[Violation]:
    bad = ~np.all(np.isfinite(np.reshape(states, (*np.shape(states)[:2], -1))), axis=-1)  # (A, T)
    return [Violation("finite", int(t), np.inf, agent=int(a)) for a, t in zip(*np.nonzero(bad))][:10]


def check_steps(P: np.ndarray, bound: float, agent: int = 0) -> list[Violation]:
    """|x[t+1] - x[t]| <= bound for positions P (T, d)."""
    steps = np.linalg.norm(np.diff(P, axis=0), axis=1)
    return _records("step", steps / bound - 1.0, steps, bound, agent)


def check_speeds(V: np.ndarray, bound: float, agent: int = 0, name: str = "speed") -> list[Violation]:
    """|v[t]| <= bound (length/s) for knot velocities V (T, d) of a double integrator: the speed is linear
    in time between knots, so this bounds it at every instant (``name``: the constraint's, e.g. a climb rate)."""
    speed = np.linalg.norm(V, axis=1)
    return _records(name, speed / bound - 1.0, speed, bound, agent)


def check_accelerations(V: np.ndarray, dt: float, bound: float, agent: int = 0) -> list[Violation]:
    """|v[t+1] - v[t]| / dt <= bound (length/s^2): each step's constant acceleration."""
    accel = np.linalg.norm(np.diff(V, axis=0), axis=1) / dt
    return _records("acceleration", accel / bound - 1.0, accel, bound, agent)


def check_airspace(P: np.ndarray, space, scale: float, agent: int = 0) -> list[Violation]:
    """Every segment of the positions P (T, d) outside every keep-out zone and inside the fence, decided
    exactly (:meth:`emmd_cli.geometry.airspace.Airspace.breaches`; no tolerance); the amount is the depth
    (the lowest room along the segment) relative to ``scale`` (the step bound)."""
    A, B = P[:-1], P[1:]
    out = []
    for name, hit in space.breaches(A, B):
        t = np.flatnonzero(hit)
        if len(t):  # the depth (a search along each segment) only where there is a breach
            depth = -lowest_on_segments(space.room, A[t], B[t])[0]
            out += [Violation("keep_out" if name != "geofence" else "geofence", int(k), float(max(d / scale, 1e-12)),
                              float(-d), 0.0, agent, name) for k, d in zip(t, depth)]
    return out


def check_arcs(P: np.ndarray, th: np.ndarray, dt: float, motion, scale: float, room=None,
               agent: int = 0) -> list[Violation]:
    """A unicycle's positions P (T, 2) and headings th (T,): every step an arc (the chord along the mean
    heading, within tolerance in step bounds ``scale``), its speed, turn rate and radius, no reverse unless
    allowed, a fixed start heading, and (``room``: X -> (r, grad), the zones, fence and box) every arc
    certified clear: the lowest room on its chord at least its sagitta (the arc stays that close to the
    chord), so a breach is never missed."""
    C, D = np.diff(P, axis=0), np.diff(th)
    phi = 0.5 * (th[:-1] + th[1:])
    lateral = np.abs(C[:, 0] * -np.sin(phi) + C[:, 1] * np.cos(phi)) / scale
    s, _ = arcs(P, th)
    out = _records("arc", lateral, lateral * scale, 0.0, agent)
    speed = s / dt
    out += _records("speed", speed / motion.max_speed - 1.0, speed, motion.max_speed, agent)
    rate = np.abs(D) / dt
    out += _records("turn_rate", rate / motion.max_turn_rate - 1.0, rate, motion.max_turn_rate, agent)
    if motion.min_turn_radius > 0:
        short = motion.min_turn_radius * np.abs(D) - s  # > 0: tighter than the least radius
        out += _records("turn_radius", short / scale, short, motion.min_turn_radius, agent)
    if not motion.reverse:
        back = -(C[:, 0] * np.cos(phi) + C[:, 1] * np.sin(phi)) / scale
        out += _records("reverse", back, back * scale, 0.0, agent)
    if motion.start_heading is not None:
        out += _records("start_heading", np.array([abs(th[0] - motion.start_heading)]), th[:1], motion.start_heading,
                        agent)
    if room is not None:
        r = lowest_on_segments(room, P[:-1], P[1:])[0]
        short = sagitta(C, D) - r
        out += [Violation("keep_out", int(t), float(max(short[t] / scale, 1e-12)), float(r[t]), 0.0, agent,
                          "arc") for t in np.flatnonzero(short > 0)]
    return out


CURVE_POINTS = 17  # points per step where a double integrator's curve is first tested clear
CURVE_BISECTIONS = 24  # halvings of a span the first test cannot certify, before it counts as touching


def check_curve_room(P: np.ndarray, V: np.ndarray, dt: float, room, scale: float, agent: int = 0) -> list[Violation]:
    """A double integrator's curve (knot positions P (T, d), velocities V (T, d)) kept out of the zones and in
    the fence: its pieces rebuilt from the control points c_k = p_k - v_k dt / 2, c_{k+1} = p_k + v_k dt / 2.
    The room is 1-Lipschitz and the speed linear in time, so along a span of a piece of length at most
    S du (S = dt max(|v_k|, |v_k+1|)) the room is at least (r0 + r1 - S du) / 2 from its ends' rooms: a span
    is certified clear by that bound, and a span it cannot certify is halved (at most CURVE_BISECTIONS times)
    until each half is certified or a point inside a zone is found. A step is a violation by the depth of
    the deepest point found (relative to ``scale``), or, where the bisections ran out (the curve touching a
    zone), by the bound's shortfall, which is below S 2^-24. Never passes a breach; passes every clear curve
    but one that touches a zone to within that."""
    C = from_knots(P, V, dt)[None]
    u = np.linspace(0.0, 1.0, CURVE_POINTS)
    d = P.shape[1]
    r = room(curve_points(C, u)[0].reshape(-1, d))[0].reshape(len(P) - 1, CURVE_POINTS)
    speed = np.linalg.norm(V, axis=1)
    S = dt * np.maximum(speed[:-1], speed[1:])                              # (T - 1,) length per unit u
    deepest = np.minimum(r.min(axis=1), 0.0)
    shortfall = np.zeros(len(P) - 1)
    t, k = np.nonzero(0.5 * (r[:, :-1] + r[:, 1:]) < 0.5 * S[:, None] / (CURVE_POINTS - 1))
    u0, u1 = u[k], u[k + 1]
    r0, r1 = r[t, k], r[t, k + 1]
    ctrl = C[0]  # control points (T + 1, d)
    for _ in range(CURVE_BISECTIONS):
        if not len(t):
            break
        um = 0.5 * (u0 + u1)
        B = np.stack([0.5 * (1 - um) ** 2, 0.5 * (1 + 2 * um - 2 * um * um), 0.5 * um * um], axis=1)
        X = B[:, :1] * ctrl[t] + B[:, 1:2] * ctrl[t + 1] + B[:, 2:] * ctrl[t + 2]
        rm = room(X)[0]
        np.minimum.at(deepest, t, np.minimum(rm, 0.0))
        t, u0, u1, r0, r1 = (np.concatenate([t, t]), np.concatenate([u0, um]), np.concatenate([um, u1]),
                             np.concatenate([r0, rm]), np.concatenate([rm, r1]))
        live = (0.5 * (r0 + r1) < 0.5 * S[t] * (u1 - u0)) & (deepest[t] == 0.0)  # a breach needs no more halving
        t, u0, u1, r0, r1 = t[live], u0[live], u1[live], r0[live], r1[live]
    np.maximum.at(shortfall, t, 0.5 * S[t] * (u1 - u0) - 0.5 * (r0 + r1))
    amount = np.where(deepest < 0, -deepest, shortfall) / scale
    low = np.where(deepest < 0, deepest, r.min(axis=1))
    return [Violation("keep_out", int(i), float(max(amount[i], 1e-12)), float(low[i]), 0.0, agent, "curve")
            for i in np.flatnonzero((deepest < 0) | (shortfall > 0))]


def check_curve_clearance(P: np.ndarray, V: np.ndarray, dt: float, query, clearance: float) -> list[Violation]:
    """A double integrator's curve (knot positions P (T, 3), velocities V (T, 3)) at least ``clearance`` from
    the mesh of ``query``: each step's piece strays at most |a| dt^2 / 8 from its chord (a the step's
    constant acceleration), so the exact distance of the chord less that bound is a lower bound on the
    piece's distance (the amount relative to the clearance; 1-Lipschitz: never passes a breach)."""
    d = query.segments(P[:-1], P[1:])[0]
    low = d - np.linalg.norm(np.diff(V, axis=0), axis=1) * dt / 8.0
    return _records("clearance", 1.0 - low / clearance, low, clearance, where="curve")


def check_rates(name: str, angles: np.ndarray, bound: float) -> list[Violation]:
    """|angle[t+1] - angle[t]| <= bound (radians per step) for unwrapped angles (T,)."""
    change = np.abs(np.diff(angles))
    return _records(name, change / bound - 1.0, change, bound)


def check_range(name: str, angles: np.ndarray, lo: float, hi: float) -> list[Violation]:
    """lo <= angle[t] <= hi (radians), exact (a record for each angle outside; the amount is the excess over
    the range's width)."""
    excess = np.maximum(lo - angles, angles - hi)
    return [Violation(name, int(t), float(excess[t] / (hi - lo)), float(excess[t]), 0.0) for t in np.flatnonzero(excess > 0)]


def check_separation(P: list[np.ndarray], bound: float, V: list[np.ndarray] | None = None,
                     dt: float = 1.0) -> list[Violation]:
    """Every two agents (positions P[a] (T, 3)) at least ``bound`` apart over every step, both moving linearly
    (the closest approach of the chords, exact); with velocities V[a] (a double integrator's curves) less the
    most each curve strays from its chord (|a| dt^2 / 8 each): a lower bound on the curves' separation too.
    Nothing to check for a bound of 0."""
    out = []
    if bound <= 0:
        return out
    for a, b in combinations(range(len(P)), 2):
        low = closest_approach(P[a], P[b])[0]
        if V is not None:
            low = low - (np.linalg.norm(np.diff(V[a], axis=0), axis=1)
                         + np.linalg.norm(np.diff(V[b], axis=0), axis=1)) * dt / 8
        out += _records("separation", 1.0 - low / bound, low, bound, a, f"agents {a} and {b}")
    return out


SEPARATION_RESOLUTION = 0.01  # an arm pair's step is cut until its pieces' motion bound is this share of the bound
MAX_PIECES = 512              # ... into at most this many pieces


def check_arm_separation(Qs: list[np.ndarray], skeletons: list, reach: list[np.ndarray],
                         bound: float) -> list[Violation]:
    """Every two arms' skeletons (``skeletons[a](Q) -> (n, K, 3)`` points in the world, metres, of joint angles
    Q (n, 7); :mod:`emmd_cli.robots.arm_links`) at least ``bound`` apart over every joint step, both moving
    linearly in joint space. Each step is cut into n pieces; at their ends the least segment-to-segment
    distance is exact, and over a piece no skeleton point moves more than sum_j |dq_j| reach[a][j] / n
    (``reach_after``), so within it the distance is at least that at its nearer end less half the two arms'
    bounds: a certified lower bound on the separation along the whole motion. n is chosen so that the pieces'
    bounds are at most SEPARATION_RESOLUTION x ``bound`` (at most MAX_PIECES)."""
    out = []
    if bound <= 0:
        return out
    for a, b in combinations(range(len(Qs)), 2):
        moves = (np.abs(np.diff(Qs[a], axis=0)) @ reach[a]) + (np.abs(np.diff(Qs[b], axis=0)) @ reach[b])  # (T-1,)
        n = int(np.clip(np.ceil(moves.max(initial=0.0) / (SEPARATION_RESOLUTION * bound)), 1, MAX_PIECES))
        u = np.arange(n + 1) / n
        T = len(Qs[a])
        configs = [(Q[:-1, None] + u[None, :, None] * np.diff(Q, axis=0)[:, None]).reshape(-1, 7)
                   for Q in (Qs[a], Qs[b])]
        dist = closest_links(skeletons[a](configs[0]), skeletons[b](configs[1]))[0].reshape(T - 1, n + 1)
        low = np.minimum(dist[:, :-1], dist[:, 1:]).min(axis=1) - 0.5 * moves / n
        out += _records("separation", 1.0 - low / bound, low, bound, a, f"arms {a} and {b}")
    return out


def merge(verdicts: list[Verdict], extra: list[Violation], tol: float) -> Verdict:
    """One verdict of a fleet: every agent's, and ``extra`` records (the separation's)."""
    sep = judge([extra], tol) if extra else None
    records = [v for vd in verdicts for v in vd.violations] + list(sep.violations if sep else ())
    lows = [vd.min_clearance for vd in verdicts if vd.min_clearance is not None]
    return Verdict(violations=tuple(sorted(records, key=lambda v: -v.amount)),
                   worst=max([vd.worst for vd in verdicts] + ([sep.worst] if sep else [])), tol=tol,
                   min_clearance=min(lows) if lows else None)


def check_turns(R: np.ndarray, bound: float) -> list[Violation]:
    """Rotation angle between consecutive rotations R (T, 3, 3) <= bound (radians)."""
    ang = np.linalg.norm(lie.so3_log(np.einsum("tji,tjk->tik", R[:-1], R[1:])), axis=1)
    return _records("turn", ang / bound - 1.0, ang, bound)


def check_box(P: np.ndarray, lo: np.ndarray, hi: np.ndarray, agent: int = 0) -> list[Violation]:
    """lo <= x[t] <= hi: the distance outside the box (value) relative to the box side (amount)."""
    span = np.maximum(np.asarray(hi, float) - np.asarray(lo, float), 1e-300)
    outside = np.maximum(lo - P, P - hi)
    axis = np.argmax(outside / span, axis=1)
    rows = np.arange(len(P))
    return _records("bounds", (outside / span)[rows, axis], outside[rows, axis], 0.0, agent)


def check_fixed(name: str, x: np.ndarray, target: np.ndarray, scale: float, step: int, agent: int = 0):
    """A fixed start or end: |x - target| relative to ``scale`` (the step bound)."""
    gap = float(np.linalg.norm(np.asarray(x, float) - np.asarray(target, float)))
    return [Violation(name, step, gap / scale, gap, 0.0, agent)]


def check_joints(Q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray, vstep: np.ndarray,
                 astep: np.ndarray | None = None, before: np.ndarray | None = None) -> list[Violation]:
    """Joint limits (exact, in radians over the range), joint steps |q[t+1] - q[t]| <= v_max dt and, with
    ``astep``, second differences |q[t+1] - 2 q[t] + q[t-1]| <= a_max dt^2 (ratios to the bounds), with
    ``before`` (the joint angles one step before Q[0]) from the first step on (q[-1] = before)."""
    excess = np.max(np.maximum(q_min - Q, Q - q_max), axis=1)
    limits = [Violation("joint_limit", int(t), float(excess[t] / np.max(q_max - q_min)), float(excess[t]), 0.0)
              for t in np.flatnonzero(excess > 1e-12)]
    ratio = np.max(np.abs(np.diff(Q, axis=0)) / vstep, axis=1)
    out = limits + _records("velocity", ratio - 1.0, ratio, 1.0)
    if before is not None:
        Q = np.vstack([before, Q])
    if astep is not None and len(Q) > 2:
        accel = np.max(np.abs(np.diff(Q, n=2, axis=0)) / astep, axis=1)
        out += _records("joint_acceleration", accel - 1.0, accel, 1.0)
    return out


def check_clearance(P: np.ndarray, query, clearance: float) -> tuple[list[Violation], float]:
    """Exact clearance of waypoints P (T, 3) and of every segment between them to the mesh of
    ``query`` (:class:`emmd_cli.geometry.proximity.MeshQuery`); waypoints inside the body are violations of
    their own. Returns the records and the smallest distance over waypoints and segments (negative:
    a waypoint inside, by its depth)."""
    d_way = query.distance(P)
    inside = query.inside(P)
    # the distance along a segment is 1-Lipschitz, so no point of segment t comes nearer than
    # (d_t + d_t+1 - length) / 2: only segments whose bound lies below the clearance or the nearest
    # waypoint can break the clearance or hold the minimum, and only they are computed exactly
    length = np.linalg.norm(np.diff(P, axis=0), axis=1)
    bound = 0.5 * (d_way[:-1] + d_way[1:] - length)
    d_seg = np.minimum(d_way[:-1], d_way[1:])
    need = np.flatnonzero(bound < max(clearance, float(d_way.min())))
    if need.size:
        d_seg[need] = query.segments(P[need], P[need + 1])[0]
    out = [Violation("inside", int(t), float(1.0 + d_way[t] / clearance), float(d_way[t]), clearance, where="waypoint")
           for t in np.flatnonzero(inside)]
    out += _records("clearance", 1.0 - d_way / clearance, d_way, clearance, where="waypoint")
    out += _records("clearance", 1.0 - d_seg / clearance, d_seg, clearance, where="segment")
    signed = np.where(inside, -d_way, d_way)
    return out, float(min(signed.min(), d_seg.min() if d_seg.size else np.inf))
