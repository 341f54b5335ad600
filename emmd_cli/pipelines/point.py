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
from emmd_cli.errors import InputError
from emmd_cli.initial import initial_paths
from emmd_cli.kernels.warmup import warm_up
from emmd_cli.metrics import trajectory_metrics
from emmd_cli.objective import EMMD
from emmd_cli.solver.optimize import OptimizeResult, Stage, emmd_cost
from emmd_cli.pipelines.report import solver_metrics
from emmd_cli.pipelines.types import Plan, PlanProblem
from emmd_cli.solver.restoration import restore
from emmd_cli.robots.point import PointRobot
from emmd_cli.trajectory import Trajectory
from emmd_cli.solver.verdict import Verdict, check_box, check_finite, check_fixed, check_steps, judge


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
    """Start and end positions per agent from the spec, checked against the bounds."""
    dim = problem.domain.dim
    start = per_agent(spec.robot.start, problem.agents, dim, "start")
    end = per_agent(spec.robot.end, problem.agents, dim, "end")
    if problem.bounds is not None:
        lo, hi = problem.bounds
        for what, pts in (("start", start), ("end", end)):
            if pts is not None and (np.any(pts < lo - 1e-12) or np.any(pts > hi + 1e-12)):
                raise InputError(f"robot.{what} lies outside the robot bounds")
    if start is not None and end is not None:
        reach = (problem.horizon - 1) * problem.step
        gap = np.linalg.norm(end - start, axis=1)
        if np.any(gap > reach * (1 + problem.solver.tol)):
            a = int(np.argmax(gap))
            raise InputError(f"robot.end is {gap[a]:.4g} from robot.start{f' (agent {a})' if len(gap) > 1 else ''}, "
                             f"more than the horizon can reach: {problem.horizon - 1} steps of at most "
                             f"{problem.step:.4g} = {reach:.4g}; raise --horizon or --max-step")
    return replace(problem, start=start, end=end)


@dataclass(frozen=True)
class PointSetup:
    """A point robot in internal coordinates (x - centre) / scale, with its initial tour z0."""

    robot: PointRobot
    z0: np.ndarray
    centre: np.ndarray
    scale: float
    internal_targets: np.ndarray

    def to_domain(self, z: np.ndarray) -> np.ndarray:
        """(A, T, d) positions in domain units."""
        return self.robot.states(z) * self.scale + self.centre


def setup(targets, weights, sigma: float, step: float, horizon: int, agents: int = 1, start=None, end=None,
          bounds=None, smoothness: float = defaults.SMOOTHNESS, seed: int = 0) -> PointSetup:
    """The planner's point-robot set-up, shared with the baselines that optimize another metric:
    internal frame (centre = sample mean, scale = sigma), constraints, initial tour (seed + 1)."""
    targets = np.asarray(targets, dtype=float)
    centre, scale = targets.mean(axis=0), float(sigma)

    def internal(x):
        return None if x is None else (np.asarray(x, dtype=float) - centre) / scale

    lo, hi = (internal(bounds[0]), internal(bounds[1])) if bounds is not None else (None, None)
    robot = PointRobot(agents=agents, horizon=horizon, dim=targets.shape[1], step=step / scale,
                       start=internal(start), end=internal(end), lo=lo, hi=hi, smoothness=smoothness)
    W = internal(targets)
    X0 = initial_paths(W, np.asarray(weights, dtype=float), agents, horizon, robot.step,
                       np.random.default_rng(seed + 1), robot.start, robot.end)
    if lo is not None:
        X0 = np.clip(X0, lo, hi)
    return PointSetup(robot=robot, z0=X0.ravel(), centre=centre, scale=scale, internal_targets=W)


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


def point_verdict(problem: PlanProblem, paths: np.ndarray) -> Verdict:
    """The exact verdict of paths (A, T, d) in domain units: steps, bounds, start and end."""
    checks = [check_finite(paths)]
    for a, P in enumerate(paths):
        checks.append(check_steps(P, problem.step, a))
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
                   problem.start, problem.end, problem.bounds, s.smoothness, seed)

        def cost_for(f):
            return emmd_cost(ps.robot, EMMD(ps.internal_targets, weights, f, time_limit=s.time_limit), n)

        return restarts.Start(ps.robot, cost_for, ps.z0, ps)

    if (problem.horizon - 1) * problem.step < STILL * problem.sigma:
        paths = standing_still(problem)
        res = restarts.RestartsResult(None, OptimizeResult(paths.ravel(), 0.0, 0, 0, "standing still"), 0, [], [])
        verdict, rounds = point_verdict(problem, paths), 0
    else:
        res = restarts.run(prepare, s, stages, progress, log)
        ps = res.start.context
        z, verdict, rounds = restore(ps.robot, res.outcome.z, lambda z: point_verdict(problem, ps.to_domain(z)),
                                     tol=s.tol)
        paths = ps.to_domain(z)
        if not verdict.feasible and problem.end is None:
            paths = contracted(problem, paths)
            verdict = point_verdict(problem, paths)
    seconds = time.perf_counter() - t0
    metrics = trajectory_metrics(problem.targets, problem.weights, paths, problem.sigma,
                                 compressed=problem.compressed)
    metrics.update(solver_metrics(problem, res, verdict, rounds, seconds))
    return Plan(trajectory=Trajectory("point", paths), problem=problem, metrics=metrics, config=problem.config())
