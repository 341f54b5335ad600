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

from emmd_cli import defaults

from emmd_cli.solver import restarts
from emmd_cli.errors import InputError, positive
from emmd_cli.geometry.airspace import Airspace
from emmd_cli.geometry.zones import lowest_on_segments
from emmd_cli.initial import initial_paths
from emmd_cli.kernels.warmup import warm_up
from emmd_cli.metrics import trajectory_metrics
from emmd_cli.objective import EMMD
from emmd_cli.solver.optimize import OptimizeResult, Stage, emmd_cost
from emmd_cli.pipelines.report import solver_metrics
from emmd_cli.pipelines.types import MotionOptions, Plan, PlanProblem
from emmd_cli.solver.restoration import restore
from emmd_cli.robots.double_integrator import DoubleIntegratorRobot, control_points, knots
from emmd_cli.robots.point import PointRobot
from emmd_cli.trajectory import Trajectory
from emmd_cli.solver.verdict import (Verdict, check_accelerations, check_airspace, check_box, check_finite, check_fixed,
                                    check_speeds, check_steps, judge)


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
    start = per_agent(spec.robot.start, problem.agents, dim, "start")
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


MOTION_KEYS = ("max_speed", "max_accel")


def _motion(problem: PlanProblem, spec, req) -> PlanProblem:
    """The double integrator when asked for: max speed (default: the step bound per dt), max
    acceleration (default: full speed in ACCEL_STEPS steps); its step bound is max_speed x dt."""
    dynamics = req.dynamics or spec.robot.dynamics or "kinematic"
    if dynamics == "kinematic":
        given = [k for k in MOTION_KEYS if getattr(req, k) is not None or getattr(spec.robot, k) is not None]
        given += ["end_free"] if spec.robot.end_free is not None else []
        if given:
            raise InputError(f"{', '.join(given)} {'needs' if len(given) == 1 else 'need'} the double integrator: "
                             "add --dynamics double-integrator")
        return problem
    if dynamics != "double-integrator":
        raise InputError(f"--dynamics must be kinematic or double-integrator, not '{dynamics}'")
    dt = problem.dt
    speed = positive("max-speed", req.max_speed) or spec.robot.max_speed or problem.step / dt
    accel = positive("max-accel", req.max_accel) or spec.robot.max_accel or speed / (defaults.ACCEL_STEPS * dt)
    extent = problem.domain.extent
    for name, length in (("max-speed", speed * dt), ("max-accel", accel * dt * dt)):
        if not (np.isfinite(length) and length >= LENGTH_RANGE[0] * extent):
            raise InputError(f"--{name} x --dt{'^2' if name == 'max-accel' else ''} is {length:.3g}, under "
                             f"{LENGTH_RANGE[0]:g} x the domain's extent {extent:.3g}: the robot cannot move")
    speed = min(speed, LENGTH_RANGE[1] * extent / dt)
    accel = min(accel, LENGTH_RANGE[1] * extent / (dt * dt))
    return replace(problem, step=float(speed * dt),
                   motion=MotionOptions(float(speed), float(accel), bool(spec.robot.end_free)))


LENGTH_RANGE = (1e-12, 1e6)  # a double integrator's lengths per step, relative to the extent


@dataclass(frozen=True)
class PointSetup:
    """A point robot in internal coordinates (x - centre) / scale, with its initial tour z0."""

    robot: PointRobot | DoubleIntegratorRobot
    z0: np.ndarray
    centre: np.ndarray
    scale: float
    internal_targets: np.ndarray

    def to_domain(self, z: np.ndarray) -> np.ndarray:
        """(A, T, d) positions in domain units."""
        P, _ = self.robot.poses(z)
        return P.reshape(self.robot.agents, self.robot.horizon, -1) * self.scale + self.centre

    def velocities(self, z: np.ndarray) -> np.ndarray | None:
        """(A, T, d) velocities in domain units per second, or None (kinematic)."""
        if not isinstance(self.robot, DoubleIntegratorRobot):
            return None
        return knots(self.robot.controls(z), self.robot.dt)[1] * self.scale


def setup(targets, weights, sigma: float, step: float, horizon: int, agents: int = 1, start=None, end=None,
          bounds=None, smoothness: float = defaults.SMOOTHNESS, seed: int = 0,
          motion: MotionOptions | None = None, dt: float = 1.0, airspace: Airspace | None = None) -> PointSetup:
    """The planner's point-robot set-up, shared with the baselines that optimize another metric:
    internal frame (centre = sample mean, scale = sigma), constraints, initial tour (seed + 1); a
    double integrator when ``motion`` is given (its bounds MOTION_MARGIN inside the stated ones)."""
    targets = np.asarray(targets, dtype=float)
    centre, scale = targets.mean(axis=0), float(sigma)

    def internal(x):
        return None if x is None else (np.asarray(x, dtype=float) - centre) / scale

    lo, hi = (internal(bounds[0]), internal(bounds[1])) if bounds is not None else (None, None)
    room = None
    if airspace is not None:
        def room(X):
            r, g = airspace.room(X * scale + centre)
            return r / scale, g

    robot = PointRobot(agents=agents, horizon=horizon, dim=targets.shape[1], step=step / scale,
                       start=internal(start), end=internal(end), lo=lo, hi=hi, smoothness=smoothness,
                       room=room, room_margin=ROOM_MARGIN * step / scale)
    W = internal(targets)
    X0 = initial_paths(W, np.asarray(weights, dtype=float), agents, horizon, robot.step,
                       np.random.default_rng(seed + 1), robot.start, robot.end)
    if lo is not None:
        X0 = np.clip(X0, lo, hi)
    if room is not None:  # a tour through the samples may cross a zone: start from one that goes around
        X0 = robot.states(robot.reroute(X0.ravel()))
    if motion is None:
        return PointSetup(robot=robot, z0=X0.ravel(), centre=centre, scale=scale, internal_targets=W)
    keep = 1.0 - MOTION_MARGIN
    di = DoubleIntegratorRobot(agents=agents, horizon=horizon, dim=robot.dim, dt=dt, step=keep * robot.step,
                               accel=keep * motion.max_accel * dt * dt / scale, start=robot.start, end=robot.end,
                               end_free=motion.end_free, lo=lo, hi=hi, smoothness=smoothness)
    C0 = control_points(X0)
    if lo is not None:
        C0 = np.clip(C0, lo, hi)
    return PointSetup(robot=di, z0=C0.ravel(), centre=centre, scale=scale, internal_targets=W)


# a double integrator plans 0.2 % inside its speed and acceleration bounds, so that the solver's
# tolerance (1e-3 relative) leaves the stated bounds unbroken
MOTION_MARGIN = 2e-3
ROOM_MARGIN = 1.0 / 16 + 2e-3  # room kept at the points of a segment, in steps (PointRobot: l / 16 keeps it clear)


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


def point_verdict(problem: PlanProblem, paths: np.ndarray, velocities: np.ndarray | None = None) -> Verdict:
    """The exact verdict of paths (A, T, d) in domain units: steps, bounds, start and end; with the
    double integrator's knot velocities (A, T, d), speed, acceleration and rest at the start and end."""
    checks = [check_finite(paths)]
    m = problem.motion
    if m is not None and velocities is not None:
        checks.append(check_finite(velocities))
        for a, V in enumerate(velocities):
            checks += [check_speeds(V, m.max_speed, a), check_accelerations(V, problem.dt, m.max_accel, a)]
            rest = [0] if problem.start is not None else []
            for t in rest + ([] if m.end_free else [len(V) - 1]):
                checks.append(check_fixed("at rest", V[t] * problem.dt, np.zeros_like(V[t]), problem.step, t, a))
    for a, P in enumerate(paths):
        checks.append(check_steps(P, problem.step, a))
        if problem.airspace is not None:
            checks.append(check_airspace(P, problem.airspace, problem.step, a))
        if problem.bounds is not None:
            checks.append(check_box(P, *problem.bounds, a))
        for name, fixed, t in (("start", problem.start, 0), ("end", problem.end, len(P) - 1)):
            if fixed is not None:
                checks.append(check_fixed(name, P[t], fixed[a], problem.step, t, a))
    return judge(checks, problem.solver.tol)


def kernels(problem: PlanProblem) -> tuple[str, ...]:
    """The kernel families :func:`solve` runs (:func:`emmd_cli.kernels.warmup.warm_up` names)."""
    return ("rbf", "tours")


def solve(problem: PlanProblem, progress=None, log=None) -> Plan:
    """Initial tour, then AL-NCG on N^2 E-MMD + smoothness; metrics in domain units."""
    warm_up(*kernels(problem))  # JIT load is start-up, not solving
    t0 = time.perf_counter()
    s = problem.solver
    n = problem.agents * problem.horizon
    stages = ((Stage(defaults.COARSE_FACTOR, defaults.COARSE_SHARE), Stage(1.0, 1.0 - defaults.COARSE_SHARE))
              if s.schedule else (Stage(),))

    targets, weights = problem.kernel_samples

    def prepare(seed):
        ps = setup(targets, weights, problem.sigma, problem.step, problem.horizon, problem.agents,
                   problem.start, problem.end, problem.bounds, s.smoothness, seed, problem.motion, problem.dt,
                   problem.airspace)

        def cost_for(f):
            return emmd_cost(ps.robot, EMMD(ps.internal_targets, weights, f, time_limit=s.time_limit), n)

        return restarts.Start(ps.robot, cost_for, ps.z0, ps)

    velocities = None
    if _reach(problem) < STILL * problem.sigma:
        paths = standing_still(problem)
        velocities = None if problem.motion is None else np.zeros_like(paths)
        res = restarts.RestartsResult(None, OptimizeResult(paths.ravel(), 0.0, 0, 0, "standing still"), 0, [], [])
        verdict, rounds = point_verdict(problem, paths, velocities), 0
    else:
        res = restarts.run(prepare, s, stages, progress, log)
        ps = res.start.context
        z, verdict, rounds = restore(ps.robot, res.outcome.z,
                                     lambda z: point_verdict(problem, ps.to_domain(z), ps.velocities(z)), tol=s.tol)
        paths, velocities = ps.to_domain(z), ps.velocities(z)
        if not verdict.feasible and problem.end is None and problem.motion is None:
            paths = contracted(problem, paths)
            verdict = point_verdict(problem, paths)
    seconds = time.perf_counter() - t0
    metrics = trajectory_metrics(problem.targets, problem.weights, paths, problem.sigma,
                                 compressed=problem.compressed)
    metrics.update(solver_metrics(problem, res, verdict, rounds, seconds))
    if problem.motion is not None:
        metrics.update(motion_metrics(velocities, problem.dt))
    if problem.airspace is not None:
        metrics.update(airspace_metrics(problem.airspace, paths), samples_excluded=problem.samples_excluded)
    return Plan(trajectory=Trajectory("point", paths, problem.dt, velocities), problem=problem, metrics=metrics,
                config=problem.config())


def _reach(problem: PlanProblem) -> float:
    """How far a path can go over the horizon: T - 1 steps, and for a double integrator no farther than
    accelerating for half the time and braking for the other half."""
    reach = (problem.horizon - 1) * problem.step
    if problem.motion is not None:
        reach = min(reach, problem.motion.max_accel * ((problem.horizon - 1) * problem.dt) ** 2 / 4)
    return reach


def motion_metrics(velocities: np.ndarray, dt: float) -> dict:
    """Largest knot speed (length/s) and step acceleration (length/s^2) over every agent."""
    return {"max_speed": float(np.max(np.linalg.norm(velocities, axis=2))),
            "max_accel": float(np.max(np.linalg.norm(np.diff(velocities, axis=1), axis=2) / dt, initial=0.0))}


def airspace_metrics(space: Airspace, paths: np.ndarray) -> dict:
    """The nearest approach of the paths to the zones and the fence (the smallest room along every
    segment, in domain units; negative: inside a zone or outside the fence)."""
    d = paths.shape[2]
    r, _, _ = lowest_on_segments(space.room, paths[:, :-1].reshape(-1, d), paths[:, 1:].reshape(-1, d))
    return {"min_room": float(r.min())}
