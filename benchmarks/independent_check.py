"""An independent, brute-force, exact checker of planned trajectories.

This module deliberately shares NO code with the planner (it imports nothing from ``emmd_cli``): it uses
only numpy and re-implements the geometry from first principles, so that a bug in the planner's own
proximity / kinematics code cannot hide itself in the benchmark numbers.

Units: positions and distances are in the units of the mesh / trajectory (metres for the benchmark
scenes), angles in radians, ``dt`` in seconds, joint speeds in rad/s.

Geometry
--------
- :func:`point_triangle_distance`: exact point-triangle distance (interior region by the plane, else the
  three edges), robust to degenerate (zero-area) triangles.
- :func:`segment_triangle_distance`: exact segment-triangle distance: 0 when the segment pierces the
  triangle (Moller-Trumbore with the segment parameter in [0, 1]), else the min over the two endpoints
  to the triangle and the three edges to the segment (exact segment-segment distance).
- :func:`segments_mesh_distance`: per segment, the min over all triangles of a mesh (chunked brute force,
  with an optional exact bounding-ball pruning that never changes the result).
- :func:`winding_number`: generalized winding number (van Oosterom-Strackee solid angles).

Checkers
--------
:func:`check_drone`, :func:`check_point`, :func:`check_panda` return a dict with ``feasible`` and a list
of ``violations``: dicts with ``constraint``, ``step`` (index), ``amount`` (relative excess), ``value`` and
``bound``. :func:`read_plan_csv` reads the planner's CSV output.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

__all__ = [
    "point_triangle_distance", "segment_triangle_distance", "segments_mesh_distance", "winding_number",
    "quat_to_rot", "turn_angles", "check_drone", "check_point", "check_panda", "read_plan_csv",
]

_DEFAULT_CHUNK = 1 << 18  # number of (segment, triangle) pairs evaluated at once (~ a few hundred MB peak)


# ---------------------------------------------------------------------------------------------- helpers

def _dot(a, b):
    return np.sum(a * b, axis=-1)


def _norm(a):
    return np.sqrt(_dot(a, a))


def _point_segment_distance(P, A, B):
    """Exact distance from points P to segments [A, B] (broadcast over leading axes, last axis = 3).
    A zero-length segment gives the point-point distance."""
    d = B - A
    dd = _dot(d, d)
    t = np.where(dd > 0, _dot(P - A, d) / np.where(dd > 0, dd, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    return _norm(P - (A + t[..., None] * d))


def _segment_segment_distance(P0, P1, Q0, Q1):
    """Exact distance between segments [P0, P1] and [Q0, Q1] (broadcast, last axis = 3).

    The squared distance is a convex function of the two segment parameters on the unit square, so its
    minimum is either the unconstrained stationary point (non-parallel lines, both parameters in [0, 1])
    or on the boundary of the square, i.e. an endpoint of one segment against the other segment. We take
    the min of the four endpoint-to-segment distances and of the distance between the (clipped) closest
    points of the two lines. Each candidate is the distance between actual points of the two segments, so
    the min never underestimates; parallel, near-parallel and zero-length segments are all handled
    because the boundary candidates alone are exact for them.
    """
    d1 = P1 - P0
    d2 = Q1 - Q0
    r = P0 - Q0
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    b = _dot(d1, d2)
    c = _dot(d1, r)
    f = _dot(d2, r)
    denom = a * e - b * b
    ok = denom > 1e-14 * a * e
    safe = np.where(ok, denom, 1.0)
    s = np.clip(np.where(ok, (b * f - c * e) / safe, 0.0), 0.0, 1.0)
    t = np.clip(np.where(ok, (a * f - b * c) / safe, 0.0), 0.0, 1.0)
    interior = _norm(r + s[..., None] * d1 - t[..., None] * d2)
    return np.minimum.reduce([
        interior,
        _point_segment_distance(P0, Q0, Q1),
        _point_segment_distance(P1, Q0, Q1),
        _point_segment_distance(Q0, P0, P1),
        _point_segment_distance(Q1, P0, P1),
    ])


# ---------------------------------------------------------------------------------------------- geometry

def point_triangle_distance(P, A, B, C):
    """Exact Euclidean distance from points ``P`` to triangles ``(A, B, C)``.

    All arguments are arrays of shape ``(..., 3)`` that broadcast against each other (e.g. ``P`` of shape
    ``(n, 1, 3)`` and the vertices of shape ``(1, m, 3)`` give an ``(n, m)`` matrix). Returns the distances
    (same length unit as the inputs), shape = the broadcast leading shape.

    Method: the closest point of a triangle is either in its interior -- then it is the orthogonal
    projection of ``P`` on the plane and that projection lies inside the triangle (tested with the signs of
    the three edge cross products against the normal) -- or on its boundary, i.e. on one of the three edges
    (exact point-segment distances). Degenerate (zero-area) triangles are exactly the union of their edges,
    so for them only the edge distances are used.
    """
    P, A, B, C = (np.asarray(x, dtype=float) for x in (P, A, B, C))
    e0, e1, e2 = B - A, C - B, A - C
    n = np.cross(e0, C - A)
    nn = _dot(n, n)
    scale = np.maximum.reduce([_dot(e0, e0), _dot(e1, e1), _dot(e2, e2)])
    good = nn > 1e-16 * scale * scale  # |n| > 1e-8 * longest edge^2
    inside = good & (_dot(np.cross(e0, P - A), n) >= 0) & (_dot(np.cross(e1, P - B), n) >= 0) \
        & (_dot(np.cross(e2, P - C), n) >= 0)
    plane = np.abs(_dot(P - A, n)) / np.sqrt(np.where(good, nn, 1.0))
    edges = np.minimum.reduce([_point_segment_distance(P, A, B), _point_segment_distance(P, B, C),
                               _point_segment_distance(P, C, A)])
    return np.where(inside, np.minimum(plane, edges), edges)


def _segment_hits_triangle(S0, S1, A, B, C, eps=1e-12):
    """Moller-Trumbore: does the segment [S0, S1] cross the triangle (non-coplanar case)? Coplanar or
    degenerate configurations return False; they are covered exactly by the edge/endpoint distances."""
    d = S1 - S0
    e1 = B - A
    e2 = C - A
    h = np.cross(d, e2)
    det = _dot(e1, h)
    scale = _norm(d) * _norm(e1) * _norm(e2)
    ok = np.abs(det) > 1e-12 * scale
    inv = 1.0 / np.where(ok, det, 1.0)
    s = S0 - A
    u = _dot(s, h) * inv
    q = np.cross(s, e1)
    v = _dot(d, q) * inv
    t = _dot(e2, q) * inv
    return ok & (u >= -eps) & (v >= -eps) & (u + v <= 1 + eps) & (t >= -eps) & (t <= 1 + eps)


def segment_triangle_distance(S0, S1, A, B, C):
    """Exact Euclidean distance between segments ``[S0, S1]`` and triangles ``(A, B, C)``.

    Arguments: arrays ``(..., 3)`` broadcasting against each other. Returns the distances (input length
    unit), shape = broadcast leading shape. 0 when the segment intersects the triangle; otherwise the min
    of the two endpoints to the triangle and of the three triangle edges to the segment -- for two disjoint
    convex sets a closest pair always involves a boundary feature of one of them. Zero-length segments
    (a point) and degenerate triangles are handled exactly.
    """
    S0, S1, A, B, C = (np.asarray(x, dtype=float) for x in (S0, S1, A, B, C))
    dist = np.minimum.reduce([
        point_triangle_distance(S0, A, B, C),
        point_triangle_distance(S1, A, B, C),
        _segment_segment_distance(S0, S1, A, B),
        _segment_segment_distance(S0, S1, B, C),
        _segment_segment_distance(S0, S1, C, A),
    ])
    return np.where(_segment_hits_triangle(S0, S1, A, B, C), 0.0, dist)


def _mesh_arrays(V, F):
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
        raise ValueError("V must be (n, 3) and F (m, 3)")
    return V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]


def segments_mesh_distance(S0, S1, V, F, chunk=_DEFAULT_CHUNK, prune=True):
    """Exact distance from each segment ``[S0[i], S1[i]]`` to a triangle mesh (min over all triangles).

    ``S0``, ``S1``: ``(n, 3)`` segment endpoints (pass ``S1 = S0`` for points); ``V`` ``(nv, 3)`` vertices,
    ``F`` ``(nf, 3)`` vertex indices. ``chunk``: number of (segment, triangle) pairs evaluated at once.
    ``prune``: skip the exact test of pairs that provably cannot beat the current best -- each triangle
    lies in the ball of centre ``c`` (its centroid) and radius ``R``, so ``dist >= dist(segment, c) - R`` --
    the result is the same as ``prune=False`` (brute force over every pair). Returns ``(n,)`` distances
    (input length unit); ``inf`` for an empty mesh.
    """
    S0 = np.asarray(S0, dtype=float).reshape(-1, 3)
    S1 = np.asarray(S1, dtype=float).reshape(-1, 3)
    A, B, C = _mesh_arrays(V, F)
    n, m = len(S0), len(A)
    out = np.full(n, np.inf)
    if n == 0 or m == 0:
        return out
    centre = (A + B + C) / 3.0
    radius = np.maximum.reduce([_norm(A - centre), _norm(B - centre), _norm(C - centre)])
    seg_block = max(1, min(n, chunk))
    tri_block = max(1, chunk // seg_block)
    for i0 in range(0, n, seg_block):
        s0, s1 = S0[i0:i0 + seg_block], S1[i0:i0 + seg_block]
        best = out[i0:i0 + seg_block]
        for j0 in range(0, m, tri_block):
            sl = slice(j0, j0 + tri_block)
            a, b, c = A[sl], B[sl], C[sl]
            if not prune:
                d = segment_triangle_distance(s0[:, None], s1[:, None], a[None], b[None], c[None])
                np.minimum(best, d.min(axis=1), out=best)
                continue
            to_centre = _point_segment_distance(centre[sl][None], s0[:, None], s1[:, None])
            # an upper bound: the distance to a vertex (a point of the mesh)
            upper = _point_segment_distance(a[None], s0[:, None], s1[:, None]).min(axis=1)
            np.minimum(best, upper, out=best)
            lower = to_centre - radius[sl][None]
            slack = 1e-9 * (1.0 + best[:, None] + radius[sl][None])
            ii, jj = np.nonzero(lower <= best[:, None] + slack)
            if len(ii):
                d = segment_triangle_distance(s0[ii], s1[ii], a[jj], b[jj], c[jj])
                np.minimum.at(best, ii, d)
    return out


def winding_number(Q, V, F, chunk=_DEFAULT_CHUNK):
    """Generalized winding number of query points ``Q`` ``(n, 3)`` with respect to the mesh ``(V, F)``.

    The sum over triangles of their signed solid angle seen from the point (van Oosterom & Strackee 1983:
    ``tan(omega/2) = a.(b x c) / (|a||b||c| + (a.b)|c| + (b.c)|a| + (c.a)|b|)`` with ``a, b, c`` the vertices
    relative to the point), divided by 4 pi. For a closed, outward-oriented mesh it is 1 inside and 0 outside
    (-1 inside for inward orientation); a point is inside when ``w > 0.5``. Returns ``(n,)``, dimensionless.
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, 3)
    A, B, C = _mesh_arrays(V, F)
    n, m = len(Q), len(A)
    out = np.zeros(n)
    if n == 0 or m == 0:
        return out
    q_block = max(1, min(n, chunk))
    tri_block = max(1, chunk // q_block)
    for i0 in range(0, n, q_block):
        q = Q[i0:i0 + q_block, None]
        acc = np.zeros(len(q))
        for j0 in range(0, m, tri_block):
            a = A[None, j0:j0 + tri_block] - q
            b = B[None, j0:j0 + tri_block] - q
            c = C[None, j0:j0 + tri_block] - q
            la, lb, lc = _norm(a), _norm(b), _norm(c)
            num = _dot(a, np.cross(b, c))
            den = la * lb * lc + _dot(a, b) * lc + _dot(b, c) * la + _dot(c, a) * lb
            acc += (2.0 * np.arctan2(num, den)).sum(axis=1)
        out[i0:i0 + q_block] = acc / (4.0 * np.pi)
    return out


# ---------------------------------------------------------------------------------------------- rotations

def quat_to_rot(q):
    """Rotation matrices ``(..., 3, 3)`` of quaternions ``(..., 4)`` ordered ``w, x, y, z`` (normalized
    first)."""
    q = np.asarray(q, dtype=float)
    q = q / _norm(q)[..., None]
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def turn_angles(quats):
    """Rotation angle (rad, in [0, pi]) of ``R_t^T R_{t+1}`` for consecutive quaternions ``(T, 4)`` (w
    first) -> ``(T-1,)``. Equal to ``2 arccos(|<q_t, q_{t+1}>|)`` (sign of q irrelevant), computed as
    ``2 atan2(|vec(r)|, |w(r)|)`` of the relative quaternion ``r = conj(q_t) q_{t+1}``, which stays
    accurate for small angles."""
    q = np.asarray(quats, dtype=float)
    q = q / _norm(q)[:, None]
    p, r = q[:-1], q[1:]
    w = _dot(p, r)
    vec = p[:, :1] * r[:, 1:] - r[:, :1] * p[:, 1:] - np.cross(p[:, 1:], r[:, 1:])
    return 2.0 * np.arctan2(_norm(vec), np.abs(w))


# ---------------------------------------------------------------------------------------------- checkers

def _violation(constraint, step, value, bound, amount, **extra):
    return {"constraint": constraint, "step": int(step), "amount": float(amount), "value": float(value),
            "bound": float(bound), **extra}


def _rel_excess(value, bound):
    return value / bound - 1.0 if bound > 0 else float("inf")


def check_drone(states, V, F, max_step, max_turn, clearance, start=None, tol=1e-3, chunk=_DEFAULT_CHUNK):
    """Check a camera-drone trajectory against its motion and clearance constraints, exactly.

    ``states``: ``(T, 7)`` rows ``x, y, z, qw, qx, qy, qz`` (position in mesh units, unit quaternion w
    first giving the camera rotation R). ``V, F``: the obstacle mesh. ``max_step``: bound on
    ``|p_{t+1} - p_t|`` (length unit); ``max_turn``: bound on the angle of ``R_t^T R_{t+1}`` (rad);
    ``clearance``: minimum distance to the surface (length unit); ``start``: optional required start
    position (3,) (or a pose (7,), position used). ``tol``: relative tolerance.

    Checks: steps ``<= max_step (1 + tol)``; turns ``<= max_turn (1 + tol)``; ``||q| - 1| < 1e-6``; every
    waypoint and every whole segment ``[p_t, p_{t+1}]`` at exact distance ``>= clearance (1 - tol)`` from
    the triangles; no waypoint inside the body (winding number > 0.5); start within ``tol * max_step``.

    Returns a dict: ``feasible`` (bool), ``violations`` (list of dicts ``constraint`` in {'finite', 'step',
    'turn', 'quaternion', 'clearance', 'inside', 'start'}, ``step`` (waypoint or segment index t for the
    segment t -> t+1), ``amount`` (relative: ``value/bound - 1`` for step/turn/start, ``1 - d/c`` for
    clearance, ``1 + d/c`` for a waypoint at depth d inside, ``||q|-1|`` for quaternion), ``value``,
    ``bound``; clearance ones also carry ``where`` in {'waypoint', 'segment'}), ``min_clearance`` (exact min
    over the segments, = over the waypoint for T = 1), ``min_waypoint_clearance``, ``max_step``,
    ``max_turn`` (observed maxima), ``inside_waypoints`` (count), ``steps`` (T).
    """
    X = np.asarray(states, dtype=float)
    if X.ndim != 2 or X.shape[1] != 7:
        raise ValueError(f"drone states must be (T, 7), got {X.shape}")
    T = len(X)
    viol = []
    if not np.all(np.isfinite(X)):
        bad = np.nonzero(~np.all(np.isfinite(X), axis=1))[0]
        viol += [_violation("finite", t, np.nan, 0.0, np.inf) for t in bad]
        return {"feasible": False, "violations": viol, "min_clearance": float("nan"),
                "min_waypoint_clearance": float("nan"), "max_step": float("nan"), "max_turn": float("nan"),
                "inside_waypoints": 0, "steps": T}
    p, q = X[:, :3], X[:, 3:]

    steps = _norm(np.diff(p, axis=0))
    for t in np.nonzero(steps > max_step * (1 + tol))[0]:
        viol.append(_violation("step", t, steps[t], max_step, _rel_excess(steps[t], max_step)))

    qn = _norm(q)
    for t in np.nonzero(np.abs(qn - 1.0) >= 1e-6)[0]:
        viol.append(_violation("quaternion", t, qn[t], 1.0, abs(qn[t] - 1.0)))
    turns = turn_angles(q) if T > 1 else np.zeros(0)
    for t in np.nonzero(turns > max_turn * (1 + tol))[0]:
        viol.append(_violation("turn", t, turns[t], max_turn, _rel_excess(turns[t], max_turn)))

    wp = segments_mesh_distance(p, p, V, F, chunk=chunk)
    seg = segments_mesh_distance(p[:-1], p[1:], V, F, chunk=chunk) if T > 1 else wp.copy()
    wind = winding_number(p, V, F, chunk=chunk)
    inside = wind > 0.5
    limit = clearance * (1 - tol)
    for t in np.nonzero(inside)[0]:
        amount = 1.0 + wp[t] / clearance if clearance > 0 else wp[t]
        viol.append(_violation("inside", t, -wp[t], clearance, amount, winding=float(wind[t])))
    for t in np.nonzero(wp < limit)[0]:
        viol.append(_violation("clearance", t, wp[t], clearance, 1.0 - wp[t] / clearance, where="waypoint"))
    if T > 1:
        for t in np.nonzero(seg < limit)[0]:
            viol.append(_violation("clearance", t, seg[t], clearance, 1.0 - seg[t] / clearance, where="segment"))

    if start is not None:
        s = np.asarray(start, dtype=float).ravel()[:3]
        off = float(_norm(p[0] - s))
        bound = tol * max_step
        if off > bound:
            viol.append(_violation("start", 0, off, bound, _rel_excess(off, bound)))

    return {"feasible": not viol, "violations": viol, "min_clearance": float(seg.min()),
            "min_waypoint_clearance": float(wp.min()), "max_step": float(steps.max()) if T > 1 else 0.0,
            "max_turn": float(turns.max()) if T > 1 else 0.0, "inside_waypoints": int(inside.sum()),
            "steps": T}


def check_point(states, max_step, lo=None, hi=None, tol=1e-3):
    """Check a point-robot trajectory ``states`` ``(T, d)`` (any length unit).

    Steps: ``|p_{t+1} - p_t| <= max_step (1 + tol)`` (Euclidean). Box: ``lo - tol*span <= p <= hi +
    tol*span`` per coordinate (``lo``, ``hi`` scalars or ``(d,)``; ``span = hi - lo`` when both are given,
    else 1). Returns ``feasible``, ``violations`` (``constraint`` 'finite' | 'step' | 'box'; box ones carry
    ``axis``, ``amount`` = excess / span), ``max_step`` (observed), ``max_box_excess`` (largest excess
    outside the box, 0 when inside), ``steps``.
    """
    X = np.asarray(states, dtype=float)
    if X.ndim != 2:
        raise ValueError(f"point states must be (T, d), got {X.shape}")
    T, d = X.shape
    viol = []
    if not np.all(np.isfinite(X)):
        bad = np.nonzero(~np.all(np.isfinite(X), axis=1))[0]
        return {"feasible": False, "violations": [_violation("finite", t, np.nan, 0.0, np.inf) for t in bad],
                "max_step": float("nan"), "max_box_excess": float("nan"), "steps": T}
    steps = _norm(np.diff(X, axis=0))
    for t in np.nonzero(steps > max_step * (1 + tol))[0]:
        viol.append(_violation("step", t, steps[t], max_step, _rel_excess(steps[t], max_step)))
    lo_a = np.broadcast_to(np.asarray(-np.inf if lo is None else lo, dtype=float), (d,))
    hi_a = np.broadcast_to(np.asarray(np.inf if hi is None else hi, dtype=float), (d,))
    span = np.where(np.isfinite(hi_a - lo_a), hi_a - lo_a, 1.0)
    span = np.where(span > 0, span, 1.0)
    excess = np.maximum(lo_a - X, X - hi_a)  # > 0 outside
    worst = 0.0
    for t, k in zip(*np.nonzero(excess > tol * span)):
        bound = lo_a[k] if X[t, k] < lo_a[k] else hi_a[k]
        viol.append(_violation("box", t, X[t, k], bound, excess[t, k] / span[k], axis=int(k)))
    if X.size:
        worst = float(max(0.0, np.max(excess)))
    return {"feasible": not viol, "violations": viol, "max_step": float(steps.max()) if T > 1 else 0.0,
            "max_box_excess": worst, "steps": T}


def check_panda(q, dt, v_max, q_min, q_max, tol=1e-3):
    """Check a Panda joint trajectory ``q`` ``(T, 7)`` (rad).

    Joint limits: ``q_min - tol*span <= q <= q_max + tol*span`` (``span = q_max - q_min``, rad); speed:
    ``|q_{t+1, j} - q_{t, j}| <= v_max_j dt (1 + tol)`` per joint (``v_max`` rad/s, scalar or ``(7,)``;
    ``dt`` s). Returns ``feasible``, ``violations`` (``constraint`` 'finite' | 'velocity' | 'joint_limit',
    with ``joint`` (0-based); velocity ``amount`` = ``|dq| / (v_max dt) - 1``, joint-limit ``amount`` =
    excess / span), ``max_velocity_ratio`` (max ``|dq| / (v_max dt)``), ``max_limit_excess`` (rad, 0 when
    within the limits), ``steps``.
    """
    Q = np.asarray(q, dtype=float)
    if Q.ndim != 2:
        raise ValueError(f"joint trajectory must be (T, n_joints), got {Q.shape}")
    T, n = Q.shape
    if not np.all(np.isfinite(Q)):
        bad = np.nonzero(~np.all(np.isfinite(Q), axis=1))[0]
        return {"feasible": False, "violations": [_violation("finite", t, np.nan, 0.0, np.inf) for t in bad],
                "max_velocity_ratio": float("nan"), "max_limit_excess": float("nan"), "steps": T}
    vmax = np.broadcast_to(np.asarray(v_max, dtype=float), (n,))
    lo = np.broadcast_to(np.asarray(q_min, dtype=float), (n,))
    hi = np.broadcast_to(np.asarray(q_max, dtype=float), (n,))
    viol = []
    dq = np.abs(np.diff(Q, axis=0))
    bound = vmax * dt
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(bound > 0, dq / np.where(bound > 0, bound, 1.0), np.where(dq > 0, np.inf, 0.0))
    for t, j in zip(*np.nonzero(dq > bound * (1 + tol))):
        viol.append(_violation("velocity", t, dq[t, j], bound[j], ratio[t, j] - 1.0, joint=int(j)))
    span = np.where(hi - lo > 0, hi - lo, 1.0)
    excess = np.maximum(lo - Q, Q - hi)
    for t, j in zip(*np.nonzero(excess > tol * span)):
        b = lo[j] if Q[t, j] < lo[j] else hi[j]
        viol.append(_violation("joint_limit", t, Q[t, j], b, excess[t, j] / span[j], joint=int(j)))
    return {"feasible": not viol, "violations": viol,
            "max_velocity_ratio": float(ratio.max()) if ratio.size else 0.0,
            "max_limit_excess": float(max(0.0, excess.max())) if excess.size else 0.0, "steps": T}


# ---------------------------------------------------------------------------------------------- input

def read_plan_csv(path):
    """Read a trajectory CSV written by the planner.

    Format: blank lines and lines starting with ``#`` are ignored; the first other line is the header
    (``t`` then the state columns: drone ``t,x,y,z,qw,qx,qy,qz``; panda ``t,q1..q7,x,y,z,qw,qx,qy,qz``;
    point ``t,x,y[,z]``; optionally an ``agent`` column first), then one row per step.

    Returns ``(names, states)``: the state column names (header order, lower case, without ``t`` and
    ``agent``) and a float array ``(T, len(names))``; with an ``agent`` column, ``(A, T, len(names))``
    grouped by agent (sorted agent ids, rows ordered by ``t``).
    """
    text = Path(path).read_text(encoding="utf-8-sig")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ValueError(f"{path}: no header")
    header = [h.strip().strip('"').strip("'").lower() for h in lines[0].split(",")]
    if not header or header[0] not in ("t", "agent"):
        raise ValueError(f"{path}: header must start with 't' (or 'agent'), got {header[:2]}")
    body = "\n".join(lines[1:])
    data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, dtype=float) if body else \
        np.zeros((0, len(header)))
    if data.shape[1] != len(header):
        raise ValueError(f"{path}: {data.shape[1]} values per row but {len(header)} header names")
    keep = [i for i, h in enumerate(header) if h not in ("t", "agent")]
    names = [header[i] for i in keep]
    states = data[:, keep]
    if "agent" not in header:
        if "t" in header:
            states = states[np.argsort(data[:, header.index("t")], kind="stable")]
        return names, states
    agent = data[:, header.index("agent")]
    order_t = data[:, header.index("t")] if "t" in header else np.arange(len(data), dtype=float)
    groups = []
    for a in np.unique(agent):
        sel = agent == a
        groups.append(states[sel][np.argsort(order_t[sel], kind="stable")])
    if len({len(g) for g in groups}) != 1:
        raise ValueError(f"{path}: agents have different numbers of steps")
    return names, np.stack(groups)
