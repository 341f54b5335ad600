"""The Panda: a wrist camera's poses through forward kinematics, optimized in joint space.

Targets as for drones (:mod:`.camera`); the kernel's gradient reaches the joints
through the geometric Jacobian (:mod:`emmd_cli.robots.panda`). Lengths in metres in
the robot's base frame (the object is placed by ``robot.object_pose``).

Starts (``--restarts K``, default ``RESTARTS``): the first holds the arm at its start
configuration, many bandwidths from the object, so a first stage with a wide kernel pulls
it in (K = 1 is that single solve); the others are sweeps (:func:`_sweep`): joint paths
from the start configuration through viewpoints around the object that the arm reaches
(damped least squares toward spread target poses, within the velocity limits), one per
tour seed. Which local minimum a single start ends in hinges on the seed (seen shares
0.33-1.0 on the bunny). The starts are solved by successive halving (all K for a share of
max_iter, the better half on from where they stopped, ..., the last for the most) and the last
standing is kept if the exact verdict after projection and restoration finds it feasible, else the next
(:func:`emmd_cli.solver.restarts.solve_each`). The joint space is stiff: the line search's
backtracking fallback (``SolverSettings.backtrack``, on for every robot) keeps it moving.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from emmd_cli import defaults

from emmd_cli.geometry import lie

from emmd_cli.solver import restarts
from emmd_cli.errors import InputError
from emmd_cli.initial import open_tour, spread_points
from emmd_cli.kernels.kinematics import forward
from emmd_cli.kernels.warmup import warm_up
from emmd_cli.solver.optimize import Stage, emmd_cost
from emmd_cli.pipelines import camera
from emmd_cli.pipelines.point import airspace_metrics
from emmd_cli.pipelines.report import solver_metrics
from emmd_cli.pipelines.types import PandaOptions, Plan, PlanProblem
from emmd_cli.solver.restoration import restore
from emmd_cli.robots.panda import Q_MAX, Q_MIN, READY, PandaRobot
from emmd_cli.robots.room import ROOM_MARGIN
from emmd_cli.trajectory import Trajectory
from emmd_cli.solver.verdict import check_finite, check_fixed, check_joints

MAX_CAMERA_OFFSET = 1.0  # metres from the flange: beyond, no camera pose of the arm is near the object
REACH = 1.1  # metres from the shoulder (0, 0, 0.333): beyond this no camera pose is reachable
SHOULDER = np.array([0.0, 0.0, 0.333])
WIDE_SHARE = 0.3  # share of the iterations at the wide bandwidth
RESTARTS = 4      # default starts: the held start configuration and three sweeps
LOOK_ITERATIONS = 40   # damped least-squares steps that turn the arm toward each viewpoint of a sweep
LOOK_DAMPING = 0.05    # metres: the damping of those steps
LOOK_ROTATION = 0.1    # metres of position error that one radian of viewing-direction error weighs
LOOK_STEP = 0.3        # radians: the largest joint change of one such step
LOOK_TOL = 1e-3        # radians: a step this small ends them
LOOK_MISS = 0.25       # a viewpoint counts as reached within this share of the stand-off ...
LOOK_ANGLE = 0.5       # ... and this many radians of the viewing direction
LOOK_MARGIN = 0.05     # radians kept from the joint limits by the sweeps
SWEEP_BUDGET = 0.9     # share of the horizon's joint-velocity budget a sweep uses


def _look(q: np.ndarray, target: np.ndarray, view: np.ndarray, tool: np.ndarray, lo, hi):
    """Joint angles near ``q`` whose camera sits at ``target`` (metres) looking along ``view``: damped
    least squares on the position error and the angle between the optical axis and ``view``.
    Returns the angles, the position error (metres) and the angle error (radians) left."""
    q = q.copy()
    vx, vy, vz = (float(c) for c in view)
    err, damping = np.empty(6), LOOK_DAMPING ** 2 * np.eye(6)
    for _ in range(LOOK_ITERATIONS):
        P, R, J = forward(q, tool)
        ax, ay, az = R[0, :, 2].tolist()  # the optical axis; err[3:] is LOOK_ROTATION (axis x view)
        err[:3] = target - P[0]
        err[3:] = (LOOK_ROTATION * (ay * vz - az * vy), LOOK_ROTATION * (az * vx - ax * vz),
                   LOOK_ROTATION * (ax * vy - ay * vx))
        Jw = J[0]
        Jw[3:] *= LOOK_ROTATION
        dq = Jw.T @ np.linalg.solve(Jw @ Jw.T + damping, err)
        size = float(np.max(np.abs(dq)))
        q = np.clip(q + dq * min(1.0, LOOK_STEP / max(size, 1e-300)), lo, hi)
        if size < LOOK_TOL:
            break
    P, R, _ = forward(q, tool)
    return q, float(np.linalg.norm(target - P[0])), float(np.arccos(np.clip(R[0][:, 2] @ view, -1.0, 1.0)))


def _spread_from(points: np.ndarray, cand: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The candidates ``cand`` (indices into points) in farthest-point order from a random one."""
    P = points[cand]
    order = [int(rng.integers(len(cand)))]
    d2 = np.sum((P - P[order[0]]) ** 2, axis=1)
    for _ in range(len(cand) - 1):
        order.append(int(np.argmax(d2)))
        d2 = np.minimum(d2, np.sum((P - P[order[-1]]) ** 2, axis=1))
    return cand[np.array(order)]


def _sweep(problem: PlanProblem, fr: camera.CameraFrame, weights: np.ndarray, robot: PandaRobot,
           seed: int) -> np.ndarray:
    """A joint trajectory (T, 7) from the start configuration through viewpoints around the object.

    T / 2 spread target poses (farthest-point order from a random one, from tour seed ``seed``)
    are ordered into a short tour that avoids the object (as the drone's); the arm is turned
    toward each in turn by :func:`_look`, from the last viewpoint reached (so consecutive ones
    stay on one branch of the kinematics), and those it reaches are kept. The joint path
    through them is resampled to T steps at equal joint-velocity ratio; while it needs more
    than ``SWEEP_BUDGET`` of the velocity limits over the horizon, the viewpoint last in the
    farthest-point order is dropped."""
    arm, T = problem.panda, problem.horizon
    lo, hi = robot.q_min + LOOK_MARGIN, robot.q_max - LOOK_MARGIN
    blocked = camera.chord_blocker(fr)
    rng = np.random.default_rng(seed + 1)
    order = _spread_from(fr.targets, spread_points(fr.targets, weights, T, rng), rng)[:max(2, T // 2)]
    rank = np.empty(len(fr.targets), dtype=int)
    rank[order] = np.arange(len(order))  # farthest-point rank: the last are dropped first
    start_p = robot.poses(np.tile(arm.joint_start, T))[0][0]
    P = fr.targets[order]
    idx = order[open_tour(P, int(np.argmin(np.sum((P - start_p) ** 2, axis=1))), blocked)]
    nodes, q = [], arm.joint_start
    for j in idx:  # viewpoints the arm reaches (from the last one reached)
        q_j, miss, angle = _look(q, problem.targets[j], fr.views[j], arm.tool, lo, hi)
        if miss <= LOOK_MISS * problem.standoff and angle <= LOOK_ANGLE:
            nodes.append((rank[j], q_j))
            q = q_j
    budget = SWEEP_BUDGET * (T - 1)
    while True:
        end = [] if arm.joint_end is None else [arm.joint_end]
        path = np.array([arm.joint_start] + [q for _, q in nodes] + end)
        s = np.concatenate([[0.0], np.cumsum(np.max(np.abs(np.diff(path, axis=0)) / robot.vstep, axis=1))])
        if s[-1] <= budget or len(nodes) <= 1:
            break
        del nodes[max(range(len(nodes)), key=lambda i: nodes[i][0])]  # the least spread viewpoint
    if len(path) == 1:
        return np.tile(arm.joint_start, (T, 1))
    t = np.linspace(0.0, min(s[-1], budget), T)  # a single viewpoint too far: as far as the budget goes
    return np.stack([np.interp(t, s, path[:, i]) for i in range(7)], axis=1)


def _joints(value, what: str, default: np.ndarray | None) -> np.ndarray | None:
    if value is None:
        return None if default is None else default.copy()
    try:
        q = np.asarray(value, dtype=float)
    except ValueError:
        raise InputError(f"robot.{what}: a panda needs 7 joint angles (radians), not rows of different lengths") from None
    if q.shape != (7,):
        raise InputError(f"robot.{what}: a panda needs 7 joint angles (radians), got shape {q.shape}")
    if np.any(q < Q_MIN) or np.any(q > Q_MAX):
        bad = int(np.argmax((q < Q_MIN) | (q > Q_MAX)))
        raise InputError(f"robot.{what}: joint {bad + 1} = {q[bad]:g} rad is outside [{Q_MIN[bad]:g}, {Q_MAX[bad]:g}]")
    return q

check_request = camera.check_request  # what a camera robot needs of the request


def build(problem: PlanProblem, spec, req) -> PlanProblem:
    """Start / end joint angles (start: the ready pose by default), time step and camera offset."""
    tool = np.eye(4)
    tool[:3, 3] = spec.robot.camera_offset if spec.robot.camera_offset is not None else defaults.CAMERA_OFFSET
    if not np.all(np.isfinite(tool[:3, 3])) or np.linalg.norm(tool[:3, 3]) > MAX_CAMERA_OFFSET:
        raise InputError(f"robot.camera_offset {tool[:3, 3].tolist()} is out of range: the camera sits at most "
                         f"{MAX_CAMERA_OFFSET:g} m from the flange")
    arm = PandaOptions(dt=float(req.dt or spec.robot.dt or defaults.DT), joint_start=_joints(spec.robot.start, "start", READY),
                       joint_end=_joints(spec.robot.end, "end", None), tool=tool)
    given = req.restarts is not None or spec.solver.restarts is not None
    settings = replace(problem.solver, restarts=problem.solver.restarts if given else RESTARTS)
    return replace(problem, camera=camera.options(problem, spec, req), panda=arm, solver=settings, dt=arm.dt)


def kernels(problem: PlanProblem) -> tuple[str | None, ...]:
    """The kernel families :func:`solve` runs (:func:`emmd_cli.kernels.warmup.warm_up` names)."""
    cam = problem.camera
    return "pose", "kinematics", "segments", "softmin", "se3" if cam.kernel == "se3" and cam.sigma_roll is not None else None


def solve(problem: PlanProblem, progress=None, log=None) -> Plan:
    """The starts (the held start pose: a wide-kernel stage, then the requested bandwidth; the sweeps:
    the requested bandwidth), the best feasible kept after restoration; exact joint limits; seen share of
    the faces of interest."""
    warm_up(*kernels(problem))
    t0 = time.perf_counter()
    fr = camera.frame(problem)
    reachable = np.linalg.norm(problem.targets - SHOULDER, axis=1) <= REACH
    if not reachable.any():
        raise InputError(f"the object lies out of the arm's reach (every target is more than {REACH} m from "
                         "the shoulder); move it closer with robot.object_pose")
    if problem.airspace is not None:  # no target whose viewpoint lies in a zone or outside the fence
        reachable &= problem.airspace.allowed(problem.targets)
    weights = camera.usable_weights(problem, fr, reachable, "reachable target pose")
    prepare, stages = _starts(problem, fr, weights)
    kept, (z, verdict, rounds) = restarts.solve_each(prepare, problem.solver, stages, _finisher(problem, fr),
                                                     progress, log)
    seconds = time.perf_counter() - t0
    metrics = {"unreachable_targets": int((~reachable).sum()),
               **solver_metrics(problem, kept, verdict, rounds, seconds)}
    return _score(problem, fr, kept.start.robot, z, metrics)


def _robot(problem: PlanProblem, fr: camera.CameraFrame) -> PandaRobot:
    """The arm in internal units; the zones' room scaled by the step bound (a camera step is seldom longer,
    so a sixteenth of it at 9 points of a segment keeps the segment clear; the verdict decides exactly)."""
    arm = problem.panda
    step = problem.step / fr.scale
    return PandaRobot(horizon=problem.horizon, dt=arm.dt, tool=arm.tool, centre=fr.centre, scale=fr.scale,
                      start=arm.joint_start, end=arm.joint_end, clearance=fr.clearance, surface=fr.surface.copy(),
                      smoothness=problem.solver.smoothness, room=camera.room(problem, fr),
                      room_margin=ROOM_MARGIN * step, room_scale=step)


def _starts(problem: PlanProblem, fr: camera.CameraFrame, weights: np.ndarray):
    """``prepare(seed) -> Start`` (the first seed holds the arm at its start configuration, the others
    sweep) and the held start's stages (a wide kernel first when the arm starts far from the object)."""
    cam, arm, T = problem.camera, problem.panda, problem.horizon
    robot = _robot(problem, fr)
    z_still = np.tile(arm.joint_start, T)
    camera.check_start(problem, fr, robot.poses(z_still)[0][0] * fr.scale + fr.centre, "the camera at the start pose")
    start_distance = float(np.linalg.norm(robot.poses(z_still)[0][0] - fr.targets[weights > 0].mean(axis=0)))
    wide = max(1.0, start_distance / 3.0)
    stages = (Stage(wide, WIDE_SHARE), Stage(1.0, 1.0 - WIDE_SHARE)) if wide > 1.0 else (Stage(),)

    def prepare(seed):
        r = _robot(problem, fr)
        held = seed == problem.solver.seed  # the first start: the arm held at its start configuration
        z0 = z_still if held else _sweep(problem, fr, weights, r, seed).ravel()
        own = stages if held else (Stage(),)  # a sweep starts at the object: no wide stage
        obj = {f: camera.objective(fr.targets, fr.views, weights, f, cam, problem.solver.time_limit)
               for f in {1.0, *(st.factor for st in own)}}
        return restarts.Start(r, lambda f: emmd_cost(r, obj[f], T), z0, stages=own)

    return prepare, stages


def _finisher(problem: PlanProblem, fr: camera.CameraFrame):
    """``finish(start, z) -> (z, verdict, rounds)``: the restoration against the exact verdict (joint
    limits exactly, joint velocities, start and end, the camera's clearance along every segment)."""
    arm, T = problem.panda, problem.horizon

    def finish(start, z):
        r = start.robot

        def verdict_of(z):
            Q = r.joints(z)
            checks = [check_finite(Q[None]), check_joints(Q, r.q_min, r.q_max, r.vstep, r.astep),
                      check_fixed("start", Q[0], arm.joint_start, float(np.min(r.vstep)), 0)]
            if arm.joint_end is not None:
                checks.append(check_fixed("end", Q[-1], arm.joint_end, float(np.min(r.vstep)), T - 1))
            return camera.verdict(problem, fr, r.poses(z)[0] * fr.scale + fr.centre, checks)

        return restore(r, z, verdict_of, fr.exact(), lambda z: fr.segment_u(r.poses(z)[0]), problem.solver.tol)

    return finish


def _score(problem: PlanProblem, fr: camera.CameraFrame, robot: PandaRobot, z: np.ndarray, metrics: dict) -> Plan:
    """The plan in domain units (joints, then the camera pose) with every metric: the camera robots' scores,
    the seen shares (:func:`emmd_cli.pipelines.camera.seen_scores`, as the drone's), those of the faces of
    interest, and the joint-limit and velocity margins."""
    Q = robot.joints(z)
    P_int, R = robot.poses(z)
    P = P_int * fr.scale + fr.centre
    shares, seen = camera.seen_scores(problem, P, R)
    interest = problem.weights > problem.weights.min() * (1 + 1e-9)
    metrics = {
        **camera.scores(problem, fr, P, R), **shares,
        "seen_share_of_interest": float(seen[interest].mean()) if interest.any() else None,
        "seen_share_elsewhere": float(seen[~interest].mean()) if (~interest).any() and interest.any() else None,
        "joint_limit_margin": float(min(np.min(Q - robot.q_min), np.min(robot.q_max - Q))),
        "max_velocity_ratio": float(np.max(np.abs(np.diff(Q, axis=0)) / robot.vstep)),
        "max_acceleration_ratio": float(np.max(np.abs(np.diff(Q, n=2, axis=0)) / robot.astep, initial=0.0)),
        **metrics,
    }
    if problem.airspace is not None:
        metrics.update(airspace_metrics(problem.airspace, P[None]), samples_excluded=problem.samples_excluded)
    states = np.concatenate([Q, P, lie.quat_from_matrix(R)], axis=1)[None]
    return Plan(trajectory=Trajectory("panda", states, dt=problem.dt), problem=problem, metrics=metrics,
                config=problem.config())
