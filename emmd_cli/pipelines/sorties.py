"""Sorties: a mission split into flights that each start and end at home and fit a flight-time budget.

Sortie k flies from home straight to waypoint ``first``, the plan from ``first`` to ``last``, and straight
back home; consecutive sorties share their end waypoint (sortie k + 1 starts where sortie k turned back), so
every leg of the plan is flown once. A transit is flown at the vehicle's top speed (horizontal speed and
climb rate, whichever takes longer) and resampled at the plan's time step, so a sortie's duration is a whole
number of steps; its velocity changes where it meets the plan are not acceleration-limited (an autopilot's
waypoint controller rounds them). A transit is allowed only when its straight segment is clear: at least
the clearance from the mesh (exact segment-to-triangle distances) and clear of every keep-out zone and
inside the fence (exact segment tests). The split minimizes the total transit time over all valid splits
by dynamic programming over the turn-back waypoints (O(T^2)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.solver.verdict import check_airspace, check_clearance, judge


@dataclass(frozen=True)
class Sortie:
    """Waypoints ``first``..``last`` of the plan, ``steps_out`` and ``steps_back`` transit steps of dt seconds."""

    first: int
    last: int
    steps_out: int
    steps_back: int

    def duration(self, dt: float) -> float:
        return (self.steps_out + self.last - self.first + self.steps_back) * dt

    def transit_seconds(self, dt: float) -> float:
        return (self.steps_out + self.steps_back) * dt


def transit(A: np.ndarray, B: np.ndarray, steps: int) -> np.ndarray:
    """The ``steps - 1`` points strictly between A and B on the straight segment, evenly in time."""
    u = np.arange(1, steps)[:, None] / steps
    return A + u * (B - A)


def transit_steps(home: np.ndarray, P: np.ndarray, dt: float, speed: float, climb: float | None) -> np.ndarray:
    """Whole steps (T,) a straight flight between home and each waypoint takes at top speed (at least 1)."""
    D = np.abs(P - home)
    seconds = np.linalg.norm(D[:, :2], axis=1) / speed if P.shape[1] == 3 else np.linalg.norm(D, axis=1) / speed
    if P.shape[1] == 3 and climb is not None:
        seconds = np.maximum(seconds, D[:, 2] / climb)
    return np.maximum(1, np.ceil(seconds / dt - 1e-9)).astype(int)


def split(P: np.ndarray, dt: float, budget: float, steps: np.ndarray, reachable: np.ndarray) -> list[Sortie]:
    """The split of waypoints P (T, d) into sorties of at most ``budget`` seconds with the least total transit
    time; ``steps`` (T,) the transit steps to each waypoint, ``reachable`` (T,) whose transit is clear.
    InputError when no split fits (naming the least budget that would)."""
    out = _split(len(P), int(math.floor(budget / dt + 1e-9)), steps, reachable)
    if out is None:
        lo, hi = 1, 2 * int(steps.max()) + len(P)
        if _split(len(P), hi, steps, reachable) is None:
            raise InputError("no split into sorties fits any budget: the start or the end of the plan cannot be "
                             "reached from home along a clear straight line; move --home")
        while lo < hi:  # the least whole number of steps that fits
            mid = (lo + hi) // 2
            lo, hi = (lo, mid) if _split(len(P), mid, steps, reachable) is not None else (mid + 1, hi)
        raise InputError(f"no split into sorties of at most {budget:g} s fits: the least budget that does is "
                         f"{lo * dt:g} s (transits straight from and to home at top speed, clear of the structure "
                         "and the zones); raise --max-flight-time or move --home")
    return out


def _split(T: int, limit: int, steps: np.ndarray, reachable: np.ndarray) -> list[Sortie] | None:
    """The least-transit split into sorties of at most ``limit`` steps, or None."""
    cost = np.where(reachable, steps, np.iinfo(np.int64).max // 4).astype(np.int64)
    best = np.full(T, np.iinfo(np.int64).max // 2, dtype=np.int64)
    prev = np.full(T, -1)
    best[0] = 0
    for j in range(1, T):
        i = np.arange(j)
        fits = cost[i] + (j - i) + cost[j] <= limit
        total = np.where(fits & (best[i] < np.iinfo(np.int64).max // 2), best[i] + cost[i] + cost[j],
                         np.iinfo(np.int64).max // 2)
        k = int(np.argmin(total))
        if total[k] < np.iinfo(np.int64).max // 2:
            best[j], prev[j] = total[k], k
    if prev[T - 1] < 0:
        return None
    cuts, j = [], T - 1
    while j > 0:
        cuts.append((int(prev[j]), j))
        j = int(prev[j])
    return [Sortie(i, j, int(steps[i]), int(steps[j])) for i, j in reversed(cuts)]


def clear_transits(home: np.ndarray, P: np.ndarray, query=None, clearance: float = 0.0, airspace=None) -> np.ndarray:
    """Whether the straight segment from home to each waypoint keeps the clearance from the mesh of ``query``
    and is clear of the zones and inside the fence (exact)."""
    A = np.broadcast_to(home, P.shape).copy()
    ok = np.ones(len(P), dtype=bool)
    if query is not None and clearance > 0:
        ok &= query.segments(A, P)[0] >= clearance
    if airspace is not None:
        for _, hit in airspace.breaches(A, P):
            ok &= ~hit
    return ok


def check_home(home: np.ndarray, dim: int, query=None, clearance: float = 0.0, airspace=None) -> None:
    """Home must be a point of the plan's dimension, clear of the mesh by the clearance, out of every zone
    and inside the fence (InputError otherwise)."""
    if home.shape != (dim,) or not np.all(np.isfinite(home)):
        raise InputError(f"--home takes {dim} finite coordinates X,Y{',Z' if dim == 3 else ''}, got {home.tolist()}")
    if query is not None and clearance > 0:
        d = float(query.signed(home[None])[0][0])
        if d < clearance:
            raise InputError(f"--home {home.tolist()} is {d:.4g} from the surface, closer than the clearance {clearance:g}")
    if airspace is not None and not airspace.allowed(home[None])[0]:
        raise InputError(f"--home {home.tolist()} lies inside a keep-out zone or outside the geofence")


def sortie_trajectory(traj, home: np.ndarray, s: Sortie):
    """The trajectory of one sortie of a one-agent trajectory: the transit out, the plan's waypoints
    first..last, the transit back; orientations, gimbal angles and headings held from the nearest plan
    waypoint over a transit, velocities the transit's own (constant)."""
    dt = traj.dt
    X = traj.positions[0]
    a, b = X[s.first], X[s.last]
    out, back = transit(home, a, s.steps_out), transit(b, home, s.steps_back)
    P = np.vstack([home[None], out, X[s.first:s.last + 1], back, home[None]])
    n0, n1 = 1 + len(out), 1 + len(back)
    k = slice(s.first, s.last + 1)

    def held(values):  # (T, ...) per-step values of the plan, held over the transits
        v = values[k]
        return np.concatenate([np.repeat(v[:1], n0, axis=0), v, np.repeat(v[-1:], n1, axis=0)])

    states = P if traj.kind == "point" else np.concatenate([P, held(traj.quaternions[0])], axis=1)
    if traj.kind == "panda":
        raise InputError("a Panda does not fly sorties")
    extra = {}
    if traj.velocities is not None:
        v_out, v_back = (a - home) / (s.steps_out * dt), (home - b) / (s.steps_back * dt)
        extra["velocities"] = np.concatenate([np.repeat(v_out[None], n0, axis=0), traj.velocities[0][k],
                                              np.repeat(v_back[None], n1, axis=0)])[None]
    if traj.headings is not None:
        extra["headings"] = held(traj.headings[0])[None]
    if traj.gimbal is not None:
        extra["gimbal"] = held(traj.gimbal[0])[None]
    return replace(traj, states=states[None], **{"velocities": None, "headings": None, "gimbal": None, **extra})


def vehicle_speeds(problem) -> tuple[float, float | None]:
    """The top horizontal speed and climb rate (length/s; None: as fast as horizontally) a transit flies at."""
    if problem.gimbal is not None:
        return problem.gimbal.max_speed, problem.gimbal.max_climb_rate
    if problem.motion is not None:
        return problem.motion.max_speed, None
    return problem.step / problem.dt, None


def with_sorties(plan):
    """The plan with its sorties (``problem.sorties``: budget seconds and home): the split, each sortie's
    exact verdict (transits included) and the index in the metrics."""
    from emmd_cli.geometry.proximity import MeshQuery

    prob = plan.problem
    budget, home = prob.sorties
    traj = plan.trajectory
    P = traj.positions[0]
    camera = prob.camera is not None and prob.domain.mesh is not None
    query = MeshQuery(*prob.domain.mesh) if camera else None
    clearance = prob.camera.clearance if camera else 0.0
    check_home(home, P.shape[1], query, clearance, prob.airspace)
    speed, climb = vehicle_speeds(prob)
    steps = transit_steps(home, P, traj.dt, speed, climb)
    sorties = split(P, traj.dt, budget, steps, clear_transits(home, P, query, clearance, prob.airspace))
    index = []
    for n, s in enumerate(sorties):
        X = sortie_trajectory(traj, home, s).positions[0]
        checks = []
        if query is not None and clearance > 0:
            checks.append(check_clearance(X, query, clearance)[0])
        if prob.airspace is not None:
            checks.append(check_airspace(X, prob.airspace, prob.step))
        verdict = judge(checks, prob.solver.tol)
        index.append({"sortie": n, "first": s.first, "last": s.last, "duration_s": s.duration(traj.dt),
                      "transit_s": s.transit_seconds(traj.dt), "feasible": verdict.feasible})
    metrics = {**plan.metrics, "sorties": index, "transit_seconds": float(sum(r["transit_s"] for r in index)),
               "max_flight_time": budget, "home": home.tolist()}
    if not all(r["feasible"] for r in index):
        metrics["feasible"] = False
    return replace(plan, metrics=metrics, sorties=tuple(sorties))
