"""Sorties: a mission split into flights that each start and end at home and fit a flight-time budget.

Sortie k flies from home to waypoint ``first``, the plan from ``first`` to ``last``, and back home;
consecutive sorties share their end waypoint (sortie k + 1 starts where sortie k turned back), so every leg
of the plan is flown once. A transit is the straight segment between home and the waypoint when that is
clear, else the shortest clear detour on a lattice of free points (:func:`emmd_cli.geometry.detour.clear_path`,
the search the drone's restoration uses); clear means at least the clearance from the mesh and clear of
every keep-out zone and inside the fence, and each transit is certified by the exact tests (segment-to-
triangle distances, exact zone tests) before it is used. A transit is flown at the vehicle's top speed (on
each of its segments the horizontal speed or the climb rate, whichever takes longer) and resampled at the
plan's time step, so a sortie's duration is a whole number of steps; its velocity changes where it meets the
plan are not acceleration-limited (an autopilot's waypoint controller rounds them). The split minimizes the
total transit time over all valid splits by dynamic programming over the turn-back waypoints (O(T^2)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.geometry.detour import clear_path
from emmd_cli.robots.room import ROOM_MARGIN
from emmd_cli.solver.verdict import check_airspace, check_clearance, judge

UNREACHABLE = np.iinfo(np.int64).max // 4  # transit steps of a waypoint no clear transit reaches


@dataclass(frozen=True)
class Sortie:
    """Waypoints ``first``..``last`` of the plan; ``out`` the transit polyline from home to the first
    waypoint, ``back`` from the last waypoint home ((n, d), ends included); ``steps_out`` and ``steps_back``
    their whole steps of dt seconds."""

    first: int
    last: int
    out: np.ndarray
    back: np.ndarray
    steps_out: int
    steps_back: int

    def duration(self, dt: float) -> float:
        return (self.steps_out + self.last - self.first + self.steps_back) * dt

    def transit_seconds(self, dt: float) -> float:
        return (self.steps_out + self.steps_back) * dt


def flight_seconds(path: np.ndarray, speed: float, climb: float | None) -> np.ndarray:
    """Seconds (n - 1,) each segment of a polyline (n, d) takes at top speed (3-D: the horizontal speed or the
    climb rate, whichever takes longer; ``climb`` None: as fast as horizontally)."""
    D = np.abs(np.diff(path, axis=0))
    if path.shape[1] != 3:
        return np.linalg.norm(D, axis=1) / speed
    seconds = np.linalg.norm(D[:, :2], axis=1) / speed
    return seconds if climb is None else np.maximum(seconds, D[:, 2] / climb)


def resample(path: np.ndarray, steps: int, speed: float, climb: float | None) -> np.ndarray:
    """The ``steps - 1`` points strictly inside the polyline at equal times along it (at top speed)."""
    if len(path) < 2:
        return np.zeros((0, path.shape[1]))
    tau = np.concatenate([[0.0], np.cumsum(flight_seconds(path, speed, climb))])
    if tau[-1] <= 0:
        return np.repeat(path[:1], steps - 1, axis=0)
    t = tau[-1] * np.arange(1, steps) / steps
    k = np.clip(np.searchsorted(tau, t, side="right") - 1, 0, len(path) - 2)
    u = ((t - tau[k]) / np.maximum(tau[k + 1] - tau[k], 1e-300))[:, None]
    return path[k] + u * (path[k + 1] - path[k])


def split(T: int, dt: float, budget: float, steps: np.ndarray) -> list[tuple[int, int]]:
    """The (first, last) waypoints of the split of T waypoints into sorties of at most ``budget`` seconds with
    the least total transit time; ``steps`` (T,) the transit steps to each waypoint (UNREACHABLE: none).
    InputError when no split fits (naming the least budget that would)."""
    out = _split(T, int(math.floor(budget / dt + 1e-9)), steps)
    if out is None:
        lo, hi = 1, 2 * int(steps[steps < UNREACHABLE].max(initial=1)) + T
        if _split(T, hi, steps) is None:
            raise InputError("no split into sorties fits any budget: no clear transit reaches the start or the end "
                             "of the plan from home; move --home")
        while lo < hi:  # the least whole number of steps that fits
            mid = (lo + hi) // 2
            lo, hi = (lo, mid) if _split(T, mid, steps) is not None else (mid + 1, hi)
        raise InputError(f"no split into sorties of at most {budget:g} s fits: the least budget that does is "
                         f"{lo * dt:g} s (transits from and to home at top speed, clear of the structure and the "
                         "zones); raise --max-flight-time or move --home")
    return out


def _split(T: int, limit: int, steps: np.ndarray) -> list[tuple[int, int]] | None:
    """The least-transit split into sorties of at most ``limit`` steps, or None."""
    cost = np.asarray(steps, dtype=np.int64)
    best = np.full(T, UNREACHABLE, dtype=np.int64)
    prev = np.full(T, -1)
    best[0] = 0
    for j in range(1, T):
        i = np.arange(j)
        fits = (cost[i] + (j - i) + cost[j] <= limit) & (best[i] < UNREACHABLE)
        total = np.where(fits, best[i] + cost[i] + cost[j], UNREACHABLE)
        k = int(np.argmin(total))
        if total[k] < UNREACHABLE:
            best[j], prev[j] = total[k], k
    if prev[T - 1] < 0:
        return None
    cuts, j = [], T - 1
    while j > 0:
        cuts.append((int(prev[j]), j))
        j = int(prev[j])
    return cuts[::-1]


class Transits:
    """Clear transits from home to the waypoints of a plan (lengths in the plan's units): ``query`` the exact
    mesh geometry or None, ``clearance`` from it, ``airspace`` the zones and fence or None, ``margin`` the
    length a detour keeps from the zones when there is no mesh clearance."""

    def __init__(self, home: np.ndarray, query=None, clearance: float = 0.0, airspace=None, margin: float = 0.0):
        self.home, self.query, self.airspace = home, query, airspace
        self.clearance = clearance if query is not None and clearance > 0 else 0.0
        self.keep = self.clearance if self.clearance > 0 else margin  # what a detour's lattice keeps

    def clear(self, path: np.ndarray) -> bool:
        """Whether every segment of the polyline keeps the clearance and the zones (exact)."""
        checks = []
        if self.clearance > 0:
            checks.append(check_clearance(path, self.query, self.clearance)[0])
        if self.airspace is not None:
            checks.append(check_airspace(path, self.airspace, 1.0))
        return judge(checks, 0.0).feasible

    def _distance(self, X: np.ndarray) -> np.ndarray:
        """The lattice search's distance: at least ``keep`` exactly where a point is clear of both."""
        d = np.full(len(X), np.inf)
        if self.clearance > 0:
            d = self.query.signed(X)[0]
        if self.airspace is not None:
            d = np.minimum(d, self.airspace.room(X)[0] + self.keep)
        return d

    def path(self, target: np.ndarray) -> np.ndarray | None:
        """The straight transit from home to ``target`` when clear, else the shortest clear detour, else None."""
        straight = np.stack([self.home, target])
        if self.clear(straight):
            return straight
        if self.keep <= 0:
            return None
        detour = clear_path(self.home, target, self._distance, self.keep)
        return detour if detour is not None and self.clear(detour) else None


def check_home(home: np.ndarray, dim: int, transits: Transits) -> None:
    """Home must be a point of the plan's dimension, clear of the mesh by the clearance, out of every zone
    and inside the fence (InputError otherwise)."""
    if home.shape != (dim,) or not np.all(np.isfinite(home)):
        raise InputError(f"--home takes {dim} finite coordinates X,Y{',Z' if dim == 3 else ''}, got {home.tolist()}")
    if transits.clearance > 0:
        d = float(transits.query.signed(home[None])[0][0])
        if d < transits.clearance:
            raise InputError(f"--home {home.tolist()} is {d:.4g} from the surface, closer than the clearance "
                             f"{transits.clearance:g}")
    if transits.airspace is not None and not transits.airspace.allowed(home[None])[0]:
        raise InputError(f"--home {home.tolist()} lies inside a keep-out zone or outside the geofence")


def plan_sorties(P: np.ndarray, dt: float, budget: float, transits: Transits, speed: float,
                 climb: float | None) -> tuple[list[Sortie], np.ndarray]:
    """The sorties of waypoints P (T, d) and the transit steps (T,) to each waypoint (UNREACHABLE: none):
    transits to every waypoint (straight or around), then the split."""
    paths = [transits.path(p) for p in P]
    steps = np.array([UNREACHABLE if q is None else
                      max(1, int(math.ceil(flight_seconds(q, speed, climb).sum() / dt - 1e-9))) for q in paths])
    return [Sortie(i, j, paths[i], paths[j][::-1], int(steps[i]), int(steps[j]))
            for i, j in split(len(P), dt, budget, steps)], steps


def sortie_trajectory(traj, home: np.ndarray, s: Sortie, speed: float, climb: float | None):
    """The trajectory of one sortie of a one-agent trajectory: home, the transit out, the plan's waypoints
    first..last, the transit back, home; orientations, gimbal angles and headings held from the nearest plan
    waypoint over a transit, velocities the transit's own."""
    dt = traj.dt
    X = traj.positions[0]
    out = resample(s.out, s.steps_out, speed, climb)
    back = resample(s.back, s.steps_back, speed, climb)
    P = np.vstack([home[None], out, X[s.first:s.last + 1], back, home[None]])
    n0, n1 = 1 + len(out), 1 + len(back)
    k = slice(s.first, s.last + 1)
    if traj.kind == "panda":
        raise InputError("a Panda does not fly sorties")

    def held(values):  # (T, ...) per-step values of the plan, held over the transits
        v = values[k]
        return np.concatenate([np.repeat(v[:1], n0, axis=0), v, np.repeat(v[-1:], n1, axis=0)])

    states = P if traj.kind == "point" else np.concatenate([P, held(traj.quaternions[0])], axis=1)
    extra = {"velocities": None, "headings": None, "gimbal": None}
    if traj.velocities is not None:
        V = np.diff(P, axis=0) / dt  # the transits' own; the plan's as planned
        V = np.vstack([V[:n0], traj.velocities[0][k], V[-n1:]])
        extra["velocities"] = V[None]
    if traj.headings is not None:
        extra["headings"] = held(traj.headings[0])[None]
    if traj.gimbal is not None:
        extra["gimbal"] = held(traj.gimbal[0])[None]
    return replace(traj, states=states[None], **extra)


def vehicle_speeds(problem) -> tuple[float, float | None]:
    """The top horizontal speed and climb rate (length/s; None: as fast as horizontally) a transit flies at."""
    if problem.gimbal is not None:
        return problem.gimbal.max_speed, problem.gimbal.max_climb_rate
    if problem.motion is not None:
        return problem.motion.max_speed, None
    return problem.step / problem.dt, None


def transits_of(problem, home: np.ndarray) -> Transits:
    """The transits of a problem's vehicle from ``home``: clear of its mesh by the camera clearance (camera
    robots on a mesh) and of its zones."""
    from emmd_cli.geometry.proximity import MeshQuery

    camera = problem.camera is not None and problem.domain.mesh is not None
    return Transits(home, MeshQuery(*problem.domain.mesh) if camera else None,
                    problem.camera.clearance if camera else 0.0, problem.airspace, ROOM_MARGIN * problem.step)


def with_sorties(plan):
    """The plan with its sorties (``problem.sorties``: budget seconds and home, checked when the problem was
    built): the split, each sortie's exact verdict (transits included) and the index in the metrics."""
    prob = plan.problem
    budget, home = prob.sorties
    traj = plan.trajectory
    P = traj.positions[0]
    transits = transits_of(prob, home)
    speed, climb = vehicle_speeds(prob)
    sorties, steps = plan_sorties(P, traj.dt, budget, transits, speed, climb)
    index = []
    for n, s in enumerate(sorties):
        flown = sortie_trajectory(traj, home, s, speed, climb).positions[0]
        index.append({"sortie": n, "first": s.first, "last": s.last, "duration_s": s.duration(traj.dt),
                      "transit_s": s.transit_seconds(traj.dt), "detours": int(len(s.out) > 2) + int(len(s.back) > 2),
                      "feasible": transits.clear(flown)})
    metrics = {**plan.metrics, "sorties": index, "transit_seconds": float(sum(r["transit_s"] for r in index)),
               "max_flight_time": budget, "home": home.tolist(),
               "transit_steps": [None if s == UNREACHABLE else int(s) for s in steps]}
    if not all(r["feasible"] for r in index):
        metrics["feasible"] = False
    return replace(plan, metrics=metrics, sorties=tuple(sorties))
