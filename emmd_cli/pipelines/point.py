"""Point robots: A agents of T positions, g = identity (see :mod:`emmd_cli.robots.point`).

The solver works in internal coordinates (x - centre) / sigma with the centre the
samples' mean, so results do not depend on the units of the input. Stages: the
optional coarse-to-fine schedule (spec ``solver.schedule: true``), 2 sigma for 30 %
of the budget, then sigma.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

from emmd_cli import defaults

from emmd_cli.solver import restarts
from emmd_cli.errors import InputError, positive
from emmd_cli.geometry.airspace import Airspace
from emmd_cli.geometry.roadmap import Roadmap
from emmd_cli.geometry.zones import lowest_on_segments
from emmd_cli.initial import initial_paths
from emmd_cli.kernels.warmup import warm_up
from emmd_cli.metrics import trajectory_metrics
from emmd_cli.objective import EMMD, TimeVaryingEMMD, windowed_mmd2
from emmd_cli.solver.optimize import OptimizeResult, Stage, emmd_cost
from emmd_cli.pipelines.report import solver_metrics
from emmd_cli.pipelines.types import MotionOptions, Plan, PlanProblem
from emmd_cli.solver.restoration import restore
from emmd_cli.geometry.spline import curve_points, from_knots
from emmd_cli.robots.double_integrator import (DoubleIntegratorRobot, control_points, flight_steps, knots, timed,
                                             timed_step)
from emmd_cli.robots.point import PointRobot
from emmd_cli.robots.room import BARRIER_DEPTH, ROOM_MARGIN
from emmd_cli.geometry.arcs import arcs
from emmd_cli.robots.unicycle import UnicycleRobot
from emmd_cli.trajectory import Trajectory
from emmd_cli.solver.verdict import (CURVE_POINTS, Verdict, check_accelerations, check_airspace, check_arcs, check_box,
                                    check_curve_room, check_finite, check_fixed, check_speeds, check_steps, judge)


def per_agent(value, agents: int, dim: int, what: str) -> np.ndarray | None:
    """A position for every agent, (A, d): one row repeated, or one row per agent."""
    if value is None:
        return None
    try:
        arr = np.asarray(value, dtype=float)
    except ValueError:
        raise InputError(f"robot.{what}: rows of different lengths") from None
    if arr.ndim == 1:
        arr = np.repeat(arr[None], agents, axis=0)
    if arr.shape != (agents, dim):
        raise InputError(f"robot.{what}: expected {dim} coordinates (or {agents} rows of {dim}), got shape {arr.shape}")
    return arr


def check_request(req, agents: int) -> None:
    """Nothing to refuse before loading: a point robot's options are checked against the domain."""


def build(problem: PlanProblem, spec, req) -> PlanProblem:
    """Start and end positions per agent from the spec, checked against the bounds; the dynamics."""
    problem = _motion(problem, spec, req)
    dim = problem.domain.dim
    start_value = spec.robot.start
    m = problem.motion
    if m is not None and m.kind == "unicycle" and start_value is not None and np.size(start_value) == 3:
        start_value, heading = list(start_value[:2]), float(start_value[2])  # [x, y, heading]
        problem = replace(problem, motion=replace(m, start_heading=heading))
    start = per_agent(start_value, problem.agents, dim, "start")
    end = per_agent(spec.robot.end, problem.agents, dim, "end")
    if problem.bounds is not None:
        lo, hi = problem.bounds
        for what, pts in (("start", start), ("end", end)):
            if pts is not None and (np.any(pts < lo - 1e-12) or np.any(pts > hi + 1e-12)):
                raise InputError(f"robot.{what} lies outside the robot bounds")
    space = problem.airspace
    for what, pts in (("start", start), ("end", end)):
        if space is not None and pts is not None and not space.allowed(pts).all():
            raise InputError(f"robot.{what} lies inside a keep-out zone or outside the geofence")
    if start is not None and end is not None:
        reach = (problem.horizon - 1) * problem.step
        gap = np.linalg.norm(end - start, axis=1)
        if np.any(gap > reach * (1 + problem.solver.tol)):
            a = int(np.argmax(gap))
            raise InputError(f"robot.end is {gap[a]:.4g} from robot.start{f' (agent {a})' if len(gap) > 1 else ''}, "
                             f"more than the horizon can reach: {problem.horizon - 1} steps of at most "
                             f"{problem.step:.4g} = {reach:.4g}; raise --horizon or --max-step")
    return replace(problem, start=start, end=end)


MOTION_KEYS = {"double-integrator": ("max_speed", "max_accel", "end_free"),
               "unicycle": ("max_speed", "max_turn_rate", "min_turn_radius", "reverse")}
UNICYCLE_TURN = 0.5 * np.pi  # radians per step a unicycle may turn by default (--max-turn-rate: per second)
MAX_TURN_STEP = 0.9 * np.pi  # and at most (an arc's length formula is singular at a full turn) ...
MIN_TURN_STEP = 1e-9         # ... and at least (its squared bound scales a constraint)


def _motion(problem: PlanProblem, spec, req) -> PlanProblem:
    """The dynamics asked for: a double integrator (max speed, default the step bound per dt; max
    acceleration, default full speed in ACCEL_STEPS steps) or a unicycle (max speed; max turn rate, default
    a quarter turn per step; least turn radius, default none; reverse, default no). The step bound becomes
    max_speed x dt."""
    dynamics = req.dynamics or spec.robot.dynamics or "kinematic"
    if dynamics not in ("kinematic", *MOTION_KEYS):
        raise InputError(f"--dynamics must be kinematic, double-integrator or unicycle, not '{dynamics}'")
    given = [k for keys in MOTION_KEYS.values() for k in keys
             if getattr(req, k, None) is not None or getattr(spec.robot, k) is not None]
    stray = sorted({k for k in given if k not in MOTION_KEYS.get(dynamics, ())})
    if stray:
        need = " or ".join(f"--dynamics {d}" for d, keys in MOTION_KEYS.items() if set(stray) <= set(keys))
        raise InputError(f"{', '.join(stray)} {'needs' if len(stray) == 1 else 'need'} other dynamics: "
                         f"{need or 'see --help'}")
    if dynamics == "kinematic":
        return problem
    dt, extent = problem.dt, problem.domain.extent
    speed = positive("max-speed", req.max_speed) or spec.robot.max_speed or problem.step / dt
    lengths = [("max-speed", speed * dt)]
    if dynamics == "double-integrator":
        accel = positive("max-accel", req.max_accel) or spec.robot.max_accel or speed / (defaults.ACCEL_STEPS * dt)
        lengths.append(("max-accel", accel * dt * dt))
    for name, length in lengths:
        if not (np.isfinite(length) and length >= LENGTH_RANGE[0] * extent):
            raise InputError(f"--{name} x --dt{'^2' if name == 'max-accel' else ''} is {length:.3g}, under "
                             f"{LENGTH_RANGE[0]:g} x the domain's extent {extent:.3g}: the robot cannot move")
    speed = min(speed, LENGTH_RANGE[1] * extent / dt)
    if dynamics == "double-integrator":
        motion = MotionOptions("double-integrator", float(speed), float(min(accel, LENGTH_RANGE[1] * extent / dt**2)),
                               end_free=bool(spec.robot.end_free))
    else:
        if problem.domain.dim != 2:
            raise InputError(f"the unicycle drives in the plane: the domain is {problem.domain.dim}-D")
        rate = positive("max-turn-rate", req.max_turn_rate) or spec.robot.max_turn_rate or UNICYCLE_TURN / dt
        if not rate * dt >= MIN_TURN_STEP:
            raise InputError(f"--max-turn-rate x --dt is {rate * dt:.3g} rad per step, under {MIN_TURN_STEP:g}: the "
                             "unicycle could not turn; raise --max-turn-rate")
        radius = req.min_turn_radius if req.min_turn_radius is not None else (spec.robot.min_turn_radius or 0.0)
        if not (np.isfinite(radius) and 0 <= radius <= LENGTH_RANGE[1] * extent):
            raise InputError(f"--min-turn-radius must be a length from 0 to {LENGTH_RANGE[1]:g} x the extent, "
                             f"got {radius}")
        if radius > 0 and speed * dt / radius < LENGTH_RANGE[0]:
            raise InputError(f"--min-turn-radius {radius:g} is so large against a step of {speed * dt:.3g} that "
                             "the robot cannot turn")
        reverse = req.reverse if req.reverse is not None else bool(spec.robot.reverse)
        motion = MotionOptions("unicycle", float(speed), max_turn_rate=float(min(rate, MAX_TURN_STEP / dt)),
                               min_turn_radius=float(radius), reverse=bool(reverse))
    return replace(problem, step=float(speed * dt), motion=motion)


LENGTH_RANGE = (1e-12, 1e6)  # the dynamics' lengths per step, relative to the extent


@dataclass(frozen=True)
class PointSetup:
    """A point robot in internal coordinates (x - centre) / scale, with its initial tour z0."""

    robot: PointRobot | DoubleIntegratorRobot | UnicycleRobot
    z0: np.ndarray
    centre: np.ndarray
    scale: float
    internal_targets: np.ndarray
    roadmap: Roadmap | None = None  # the free space among zones the initial tour ran on (shared by the restarts)

    def to_domain(self, z: np.ndarray) -> np.ndarray:
        """(A, T, d) positions in domain units."""
        P, _ = self.robot.poses(z)
        return P.reshape(self.robot.agents, self.robot.horizon, -1) * self.scale + self.centre

    def velocities(self, z: np.ndarray) -> np.ndarray | None:
        """(A, T, d) velocities in domain units per second, or None (kinematic)."""
        if not isinstance(self.robot, DoubleIntegratorRobot):
            return None
        return knots(self.robot.controls(z), self.robot.dt)[1] * self.scale

    def headings(self, z: np.ndarray) -> np.ndarray | None:
        """(A, T) a unicycle's headings (radians), or None."""
        return self.robot.states(z)[..., 2].copy() if isinstance(self.robot, UnicycleRobot) else None


def setup(targets, weights, sigma: float, step: float, horizon: int, agents: int = 1, start=None, end=None,
          bounds=None, smoothness: float = defaults.SMOOTHNESS, seed: int = 0,
          motion: MotionOptions | None = None, dt: float = 1.0, airspace: Airspace | None = None,
          roadmap: Roadmap | None = None) -> PointSetup:
    """The planner's point-robot set-up, shared with the baselines that optimize another metric:
    internal frame (centre = sample mean, scale = sigma), constraints, initial tour (seed + 1); a
    double integrator when ``motion`` is given (its bounds MOTION_MARGIN inside the stated ones)."""
    targets = np.asarray(targets, dtype=float)
    centre, scale = targets.mean(axis=0), float(sigma)

    def internal(x):
        return None if x is None else (np.asarray(x, dtype=float) - centre) / scale

    lo, hi = (internal(bounds[0]), internal(bounds[1])) if bounds is not None else (None, None)
    room = None if airspace is None else airspace.internal_room(centre, scale)
    unicycle = motion is not None and motion.kind == "unicycle"
    if unicycle and lo is not None:  # the box too, as room: an arc bulges beyond its chord
        room = _with_box(room, lo, hi)

    crossings = (None if airspace is None else
                 airspace.internal_crossings(centre, scale, BARRIER_DEPTH * ROOM_MARGIN * step / scale))
    robot = PointRobot(agents=agents, horizon=horizon, dim=targets.shape[1], step=step / scale,
                       start=internal(start), end=internal(end), lo=lo, hi=hi, smoothness=smoothness,
                       room=room, room_margin=ROOM_MARGIN * step / scale, crossings=crossings)
    W = internal(targets)
    if room is not None and roadmap is None:  # a tour around the zones, on a roadmap of the free space
        roadmap = zone_roadmap(room, W, robot.step, robot.room_margin, None if lo is None else (lo, hi))
    keep = 1.0 - MOTION_MARGIN
    timing = None  # a double integrator's initial timing: (speed, accel, from rest, to rest) per step
    tour_step = robot.step
    if motion is not None and not unicycle:
        timing = (0.9 * keep * robot.step, 0.9 * keep * motion.max_accel * dt * dt / scale, robot.start is not None,
                 not motion.end_free or robot.end is not None)  # an end reached at rest is an end reached
        tour_step = timed_step(robot.step, horizon - 1, *timing)
    for _ in range(TOUR_TRIES):
        X0 = initial_paths(W, np.asarray(weights, dtype=float), agents, horizon, tour_step,
                           np.random.default_rng(seed + 1), robot.start, robot.end, roadmap=roadmap)
        if lo is not None:
            X0 = np.clip(X0, lo, hi)
        if room is not None:  # what the roadmap could not route (a start off it): rerouted at T steps
            X0 = robot.states(robot.reroute(X0.ravel()))
        need = 0.0 if timing is None or robot.end is None else flight_steps(X0, *timing)
        if need <= horizon - 1:
            break
        tour_step *= 0.9 * (horizon - 1) / need  # a tour to a fixed end that its timing cannot fly: a shorter one
    if motion is None:
        return PointSetup(robot=robot, z0=X0.ravel(), centre=centre, scale=scale, internal_targets=W, roadmap=roadmap)
    if unicycle:
        uni = UnicycleRobot(agents=agents, horizon=horizon, step=keep * robot.step,
                            turn=keep * motion.max_turn_rate * dt, radius=motion.min_turn_radius / scale / keep,
                            reverse=motion.reverse, start=robot.start, end=robot.end,
                            start_heading=(None if motion.start_heading is None
                                           else np.full(agents, motion.start_heading)),
                            room=room, room_margin=robot.room_margin, smoothness=smoothness, crossings=crossings)
        return PointSetup(robot=uni, z0=_with_headings(X0, motion.start_heading).ravel(), centre=centre, scale=scale,
                          internal_targets=W, roadmap=roadmap)
    di = DoubleIntegratorRobot(agents=agents, horizon=horizon, dim=robot.dim, dt=dt, step=keep * robot.step,
                               accel=keep * motion.max_accel * dt * dt / scale, start=robot.start, end=robot.end,
                               end_free=motion.end_free, lo=lo, hi=hi, smoothness=smoothness, room=room,
                               room_margin=robot.room_margin, crossings=crossings)
    C0 = control_points(timed(X0, *timing, keep_end=robot.end is not None))
    if lo is not None:
        C0 = np.clip(C0, lo, hi)
    if robot.start is not None:  # held fixed: at rest at the start
        C0[:, 0] = C0[:, 1] = robot.start
    return PointSetup(robot=di, z0=C0.ravel(), centre=centre, scale=scale, internal_targets=W, roadmap=roadmap)


TOUR_CLEARANCE = 0.5  # the initial tour among zones keeps this many step bounds from them where it can (resampling
TOUR_MARGINS = 2.0    # cuts its corners), and at least this many room margins (narrow passages)


def zone_roadmap(room, targets: np.ndarray, step: float, margin: float, box) -> Roadmap:
    """The roadmap the initial tour among zones runs on (internal units): over the box (else the targets'
    bounding box grown by two steps), keeping TOUR_MARGINS margins from the zones and preferring
    TOUR_CLEARANCE steps."""
    lo, hi = box if box is not None else (targets.min(axis=0) - 2 * step, targets.max(axis=0) + 2 * step)
    return Roadmap(lo, hi, lambda X: room(X)[0], TOUR_MARGINS * margin, 0.25 * step, prefer=TOUR_CLEARANCE * step)


def _with_box(room, lo: np.ndarray, hi: np.ndarray):
    """``room`` (None: none) and the room inside the box [lo, hi], whichever is less."""
    def boxed(X):
        inside = np.concatenate([X - lo, hi - X], axis=1)
        k = np.argmin(inside, axis=1)
        r = inside[np.arange(len(X)), k]
        g = np.zeros_like(X)
        d = X.shape[1]
        g[np.arange(len(X)), k % d] = np.where(k < d, 1.0, -1.0)
        if room is None:
            return r, g
        r2, g2 = room(X)
        less = r2 < r
        return np.where(less, r2, r), np.where(less[:, None], g2, g)

    return boxed


def _with_headings(X0: np.ndarray, start_heading: float | None) -> np.ndarray:
    """Unicycle states (A, T, 3) from positions: each heading along the next step (the last repeats)."""
    D = np.diff(X0, axis=1)
    th = np.arctan2(D[..., 1], D[..., 0])
    th = np.unwrap(np.concatenate([th, th[:, -1:]], axis=1), axis=1)
    if start_heading is not None:
        th[:, 0] = start_heading
        th = np.unwrap(th, axis=1)
    return np.concatenate([X0, th[..., None]], axis=2)


TOUR_TRIES = 3  # a double integrator's initial tours to a fixed end, each shorter, until its timing fits

# a double integrator plans 0.2 % inside its speed and acceleration bounds, so that the solver's
# tolerance (1e-3 relative) leaves the stated bounds unbroken
MOTION_MARGIN = 2e-3


STILL = 0.1            # a whole path shorter than this x sigma is planned as standing still
DENSITY_CANDIDATES = 2000  # samples tried as the place to stand


def standing_still(problem: PlanProblem) -> np.ndarray:
    """Paths (A, T, d) for a step bound so small that the whole path stays within STILL x sigma: each agent
    stands at its start (moving in equal steps to its end, which the set-up check found reachable), or
    else at the sample of highest kernel density (the point whose T copies have the lowest MMD^2)."""
    A, T, d = problem.agents, problem.horizon, problem.domain.dim
    W, p = problem.kernel_samples
    cand = W[np.linspace(0, len(W) - 1, min(len(W), DENSITY_CANDIDATES)).astype(int)]
    density = np.zeros(len(cand))
    for i in range(0, len(W), 500):
        r2 = np.sum((cand[:, None, :] - W[None, i:i + 500]) ** 2, axis=2)
        density += np.exp(-0.5 * r2 / problem.sigma**2) @ p[i:i + 500]
    best = cand[int(np.argmax(density))]
    if problem.bounds is not None:
        best = np.clip(best, *problem.bounds)
    paths = np.empty((A, T, d))
    for a in range(A):
        first = problem.start[a] if problem.start is not None else (problem.end[a] if problem.end is not None else best)
        last = problem.end[a] if problem.end is not None else first
        paths[a] = first + np.linspace(0.0, 1.0, T)[:, None] * (last - first)
    return paths


def contracted(problem: PlanProblem, paths: np.ndarray) -> np.ndarray:
    """The last resort for steps the solver left too long (tiny step bounds make its constraints badly
    scaled): each path shrunk about its start (its mean without one) until its longest step meets the
    bound, then clipped to the bounds (a projection onto a box never lengthens a step)."""
    out = paths.copy()
    for a, P in enumerate(paths):
        longest = float(np.max(np.linalg.norm(np.diff(P, axis=0), axis=1), initial=0.0))
        if longest > problem.step:
            anchor = problem.start[a] if problem.start is not None else P.mean(axis=0)
            out[a] = anchor + (P - anchor) * (problem.step / longest)
    return np.clip(out, *problem.bounds) if problem.bounds is not None else out


def point_verdict(problem: PlanProblem, paths: np.ndarray, velocities: np.ndarray | None = None,
                  headings: np.ndarray | None = None) -> Verdict:
    """The exact verdict of paths (A, T, d) in domain units: steps, bounds, start and end; with the
    double integrator's knot velocities (A, T, d), speed, acceleration and rest at the start and end; with
    a unicycle's headings (A, T), its arcs (:func:`emmd_cli.solver.verdict.check_arcs`)."""
    checks = [check_finite(paths)]
    m = problem.motion
    if m is not None and headings is not None:
        room = problem.airspace.room if problem.airspace is not None else None
        if problem.bounds is not None:
            room = _with_box(room, *problem.bounds)
        for a, (P, th) in enumerate(zip(paths, headings)):
            checks.append(check_arcs(P, th, problem.dt, m, problem.step, room, a))
    if m is not None and velocities is not None:
        checks.append(check_finite(velocities))
        for a, V in enumerate(velocities):
            checks += [check_speeds(V, m.max_speed, a), check_accelerations(V, problem.dt, m.max_accel, a)]
            rest = [0] if problem.start is not None else []
            for t in rest + ([] if m.end_free else [len(V) - 1]):
                checks.append(check_fixed("at rest", V[t] * problem.dt, np.zeros_like(V[t]), problem.step, t, a))
    for a, P in enumerate(paths):
        checks.append(check_steps(P, problem.step, a))
        if problem.airspace is not None and velocities is not None:  # the curve between the knots
            checks.append(check_curve_room(P, velocities[a], problem.dt, problem.airspace.room, problem.step, a))
        elif problem.airspace is not None and headings is None:      # straight segments (arcs: check_arcs)
            checks.append(check_airspace(P, problem.airspace, problem.step, a))
        if problem.bounds is not None:
            checks.append(check_box(P, *problem.bounds, a))
        for name, fixed, t in (("start", problem.start, 0), ("end", problem.end, len(P) - 1)):
            if fixed is not None:
                checks.append(check_fixed(name, P[t], fixed[a], problem.step, t, a))
    return judge(checks, problem.solver.tol)


def kernels(problem: PlanProblem) -> tuple[str, ...]:
    """The kernel families :func:`solve` runs (:func:`emmd_cli.kernels.warmup.warm_up` names)."""
    return ("rbf", "tours") + (("polygon",) if problem.airspace is not None else ())


def solve(problem: PlanProblem, progress=None, log=None) -> Plan:
    """Initial tour, then AL-NCG on N^2 E-MMD + smoothness; metrics in domain units."""
    warm_up(*kernels(problem))  # JIT load is start-up, not solving
    t0 = time.perf_counter()
    s = problem.solver
    n = problem.agents * problem.horizon
    stages = ((Stage(defaults.COARSE_FACTOR, defaults.COARSE_SHARE), Stage(1.0, 1.0 - defaults.COARSE_SHARE))
              if s.schedule else (Stage(),))

    targets, weights = problem.kernel_samples
    tour_weights = weights if problem.history is None else uncovered(targets, weights, problem.history, problem.sigma, n)

    shared = {}  # what every start's set-up shares (the roadmap among zones)

    def prepare(seed):
        ps = setup(targets, tour_weights, problem.sigma, problem.step, problem.horizon, problem.agents,
                   problem.start, problem.end, problem.bounds, s.smoothness, seed, problem.motion, problem.dt,
                   problem.airspace, shared.get("roadmap"))
        shared["roadmap"] = ps.roadmap
        if problem.samples.weights_at is not None and problem.motion is None:
            ps = replace(ps, z0=following(ps, problem, seed).ravel())

        def cost_for(f):
            W, p = ps.internal_targets, weights
            H = None if problem.history is None else (problem.history - ps.centre) / ps.scale
            if problem.samples.weights_at is not None:  # each time step against the utility of its time
                bins, P = time_bins(problem.samples.weights_at, problem.agents, problem.horizon, problem.dt,
                                    start_time(problem))
                if H is not None:
                    W, P = binned_history(W, P, H, n)
                return emmd_cost(ps.robot, TimeVaryingEMMD.points(W, P, bins, f, time_limit=s.time_limit), n)
            if H is not None:
                W, p = with_history(W, p, H, n)
            return emmd_cost(ps.robot, EMMD(W, p, f, time_limit=s.time_limit), n)

        return restarts.Start(ps.robot, cost_for, ps.z0, ps)

    velocities = headings = None
    if _reach(problem) < STILL * problem.sigma:
        paths = standing_still(problem)
        if problem.motion is not None and problem.motion.kind == "unicycle":
            headings = np.full(paths.shape[:2], problem.motion.start_heading or 0.0)
        elif problem.motion is not None:
            velocities = np.zeros_like(paths)
        res = restarts.RestartsResult(None, OptimizeResult(paths.ravel(), 0.0, 0, 0, "standing still"), 0, [], [])
        verdict, rounds = point_verdict(problem, paths, velocities, headings), 0
    else:
        res = restarts.run(prepare, s, stages, progress, log)
        ps = res.start.context
        z, verdict, rounds = restore(ps.robot, res.outcome.z,
                                     lambda z: point_verdict(problem, ps.to_domain(z), ps.velocities(z),
                                                             ps.headings(z)), tol=s.tol)
        paths, velocities, headings = ps.to_domain(z), ps.velocities(z), ps.headings(z)
        if not verdict.feasible and problem.end is None and problem.motion is None:
            paths = contracted(problem, paths)
            verdict = point_verdict(problem, paths)
    seconds = time.perf_counter() - t0
    flown = paths if problem.history is None else np.concatenate([problem.history[None], paths], axis=1)
    metrics = trajectory_metrics(problem.targets, problem.weights, flown, problem.sigma,
                                 compressed=problem.compressed)
    metrics.update(solver_metrics(problem, res, verdict, rounds, seconds))
    at = problem.samples.weights_at
    if at is not None:  # all that was flown against the time-averaged utility, and window by window
        bins, P = time_bins(at, problem.agents, flown.shape[1], problem.dt)
        metrics["mmd2"] = EMMD(problem.targets, P[bins].mean(axis=0), problem.sigma).mmd2(
            flown.reshape(-1, flown.shape[2]))
        metrics["mmd2_windowed"] = windowed_mmd2(lambda t: EMMD(problem.targets, at(t), problem.sigma), flown,
                                                 problem.dt)
    if velocities is not None:
        metrics.update(motion_metrics(velocities, problem.dt))
    if headings is not None:
        metrics.update(arc_metrics(paths, headings, problem.dt))
    if problem.airspace is not None:
        metrics.update(airspace_metrics(problem.airspace, paths, velocities, problem.dt),
                       samples_excluded=problem.samples_excluded)
    if problem.history is not None:  # the new steps after the last flown state (the plan's fixed first)
        h = len(problem.history)
        metrics.update(history_steps=h + 1, new_steps=paths.shape[1] - 1)
        return Plan(trajectory=Trajectory("point", paths[:, 1:], problem.dt, t0=(h + 1) * problem.dt),
                    problem=problem, metrics=metrics, config=problem.config())
    return Plan(trajectory=Trajectory("point", paths, problem.dt, velocities, headings), problem=problem,
                metrics=metrics, config=problem.config())


def following(ps: PointSetup, problem: PlanProblem, seed: int) -> np.ndarray:
    """An initial path (A, T, d) for a time-varying utility (:func:`drawn_in_time`), the start and end held
    where fixed."""
    X = drawn_in_time(ps.internal_targets, problem.samples.weights_at, problem.agents, problem.horizon, problem.dt,
                      start_time(problem), np.random.default_rng(seed + 1))
    if ps.robot.start is not None:
        X[:, 0] = ps.robot.start
    if ps.robot.end is not None:
        X[:, -1] = ps.robot.end
    return X


def drawn_in_time(targets: np.ndarray, weights_at, agents: int, horizon: int, dt: float, t0: float,
                  rng: np.random.Generator) -> np.ndarray:
    """Paths (A, T, d) whose step t is at a target (M, d) drawn from the utility of its time,
    ``weights_at(t0 + t dt)`` (M,), in time order: a path starts where the utility is when it is there."""
    X = np.empty((agents, horizon, targets.shape[1]))
    for t in range(horizon):
        X[:, t] = targets[rng.choice(len(targets), size=agents, p=weights_at(t0 + t * dt))]
    return X


BIN_STEPS = 10  # a time-varying utility is held for this many steps at a time (its value at their middle)


def time_bins(weights_at, agents: int, horizon: int, dt: float, t0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The bin (A T,) of every agent's time step (agent-major, as robots stack their points) and each bin's
    weights (B, M): the utility at the middle of its BIN_STEPS steps."""
    B = -(-horizon // BIN_STEPS)
    mids = [t0 + dt * 0.5 * (b * BIN_STEPS + min(horizon, (b + 1) * BIN_STEPS) - 1) for b in range(B)]
    return np.tile(np.arange(horizon) // BIN_STEPS, agents), np.stack([weights_at(t) for t in mids])


def uncovered(W: np.ndarray, p: np.ndarray, H: np.ndarray, sigma: float, n: int) -> np.ndarray:
    """Weights (M,) for an initial tour of n new points after the history H (h, d): each sample's weight
    times the share of the utility's kernel density there that the history leaves uncovered,
    max(0, 1 - (1 / N) sum_h k(w, h) / sum_i p_i k(w, w_i)) with N = n + h (normalized; the samples' own
    weights when nothing is left). Kernel sums within 4 sigma (k-d trees)."""
    N = n + len(H)

    def density(points, masses):
        tree, out = cKDTree(points), np.zeros(len(W))
        for i, near in enumerate(tree.query_ball_point(W, 4.0 * sigma)):
            if near:
                out[i] = masses[near] @ np.exp(-0.5 * np.sum((points[near] - W[i]) ** 2, axis=1) / sigma ** 2)
        return out

    share = 1.0 - density(H, np.full(len(H), 1.0 / N)) / np.maximum(density(W, p), 1e-300)
    left = p * np.maximum(share, 0.0)
    return left / left.sum() if left.sum() > 0 else p


def start_time(problem: PlanProblem) -> float:
    """The time (seconds) of the plan's first step: 0, or after the flown history's steps (--flown)."""
    return 0.0 if problem.history is None else len(problem.history) * problem.dt


def binned_history(W: np.ndarray, P: np.ndarray, H: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`with_history` for a time-varying utility: samples W u H and every bin's weights P (B, M) as there
    (the history's terms the same in every bin, so it counts once in the time average)."""
    rows = [with_history(W, p, H, n)[1] for p in P]
    return np.vstack([W, H]), np.stack(rows)


def with_history(W: np.ndarray, p: np.ndarray, H: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Samples and weights whose E-MMD over n new points is, up to a positive factor and a constant, the E-MMD
    of the n points together with the fixed history H (h, d) in one time average against samples W, weights p
    (summing to 1): with N = n + h, E_N = (n / N)^2 E_n(W u H; (N / n) p, -1 / n), the history's self term and
    its cross term with the samples constant."""
    N = n + len(H)
    return np.vstack([W, H]), np.concatenate([p * (N / n), np.full(len(H), -1.0 / n)])


def _reach(problem: PlanProblem) -> float:
    """How far a path can go over the horizon: T - 1 steps, and for a double integrator no farther than
    accelerating for half the time and braking for the other half."""
    reach = (problem.horizon - 1) * problem.step
    if problem.motion is not None and problem.motion.kind == "double-integrator":
        reach = min(reach, problem.motion.max_accel * ((problem.horizon - 1) * problem.dt) ** 2 / 4)
    return reach


def motion_metrics(velocities: np.ndarray, dt: float) -> dict:
    """Largest knot speed (length/s) and step acceleration (length/s^2) over every agent."""
    return {"max_speed": float(np.max(np.linalg.norm(velocities, axis=2))),
            "max_accel": float(np.max(np.linalg.norm(np.diff(velocities, axis=1), axis=2) / dt, initial=0.0))}


def airspace_metrics(space: Airspace, paths: np.ndarray, velocities: np.ndarray | None = None,
                     dt: float = 1.0) -> dict:
    """The nearest approach of the paths to the zones and the fence (the smallest room along every
    segment, or at 17 points of every step of a double integrator's curve; in domain units; negative:
    inside a zone or outside the fence)."""
    d = paths.shape[2]
    if velocities is not None:
        on = curve_points(from_knots(paths, velocities, dt), np.linspace(0.0, 1.0, CURVE_POINTS))
        return {"min_room": float(space.room(on.reshape(-1, d))[0].min())}
    r, _, _ = lowest_on_segments(space.room, paths[:, :-1].reshape(-1, d), paths[:, 1:].reshape(-1, d))
    return {"min_room": float(r.min())}


def arc_metrics(paths: np.ndarray, headings: np.ndarray, dt: float) -> dict:
    """A unicycle's largest arc speed (length/s), turn rate (rad/s) and its least turn radius (a length;
    infinite when it never turns)."""
    s, D = arcs(paths, headings)
    turning = np.abs(D) > 1e-12
    return {"max_speed": float(np.max(s) / dt), "max_turn_rate": float(np.max(np.abs(D)) / dt),
            "min_turn_radius": float(np.min(s[turning] / np.abs(D[turning]))) if turning.any() else float("inf")}
