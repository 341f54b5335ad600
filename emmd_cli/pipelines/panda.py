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
from itertools import combinations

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
from emmd_cli.robots.arm_links import closest_links, reach_after, skeleton
from emmd_cli.robots.fleet import ArmFleet
from emmd_cli.robots.panda import Q_MAX, Q_MIN, READY, PandaRobot
from emmd_cli.robots.room import ROOM_MARGIN
from emmd_cli.trajectory import Trajectory
from emmd_cli.solver.verdict import (Verdict, check_arm_separation, check_finite, check_fixed, check_joints,
                                     merge)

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
ARM_SEPARATION = 0.2   # metres between two arms' skeletons by default: about two links' radii
SEPARATION_MARGIN = 0.05  # the solver keeps this share more than the separation (the verdict decides exactly)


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
    start_p = robot.poses(np.tile(robot.start, T))[0][0]
    P = fr.targets[order]
    idx = order[open_tour(P, int(np.argmin(np.sum((P - start_p) ** 2, axis=1))), blocked)]
    nodes, q = [], robot.start
    for j in idx:  # viewpoints the arm reaches (from the last one reached), in its base's frame
        target, view = problem.targets[j], fr.views[j]
        if robot.base is not None:
            target, view = robot.base[:3, :3].T @ (target - robot.base[:3, 3]), robot.base[:3, :3].T @ view
        q_j, miss, angle = _look(q, target, view, arm.tool, lo, hi)
        if miss <= LOOK_MISS * problem.standoff and angle <= LOOK_ANGLE:
            nodes.append((rank[j], q_j))
            q = q_j
    budget = SWEEP_BUDGET * (T - 1)
    while True:
        end = [] if arm.joint_end is None else [arm.joint_end]
        path = np.array([robot.start] + [q for _, q in nodes] + end)
        s = np.concatenate([[0.0], np.cumsum(np.max(np.abs(np.diff(path, axis=0)) / robot.vstep, axis=1))])
        if s[-1] <= budget or len(nodes) <= 1:
            break
        del nodes[max(range(len(nodes)), key=lambda i: nodes[i][0])]  # the least spread viewpoint
    if len(path) == 1:
        return np.tile(robot.start, (T, 1))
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

check_request = camera.check_request  # what a camera robot needs of the request (fleets of any size)


def _pose(value, what: str) -> np.ndarray:
    """A 4 x 4 pose from x, y, z, qw, qx, qy, qz (metres; the quaternion normalized)."""
    v = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(v)) or np.linalg.norm(v[3:]) < 1e-12:
        raise InputError(f"{what}: give x, y, z, qw, qx, qy, qz with a non-zero quaternion, finite")
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = lie.matrix_from_quat(v[3:] / np.linalg.norm(v[3:])), v[:3]
    return out


def _fleet(problem: PlanProblem, spec, req, tool: np.ndarray, cam):
    """A fleet's bases (A, 4, 4), joint starts (A, 7) and camera options with its separation (default
    ARM_SEPARATION); every two arms' skeletons at the starts at least that apart (else InputError)."""
    A, r = problem.agents, spec.robot
    if r.bases is None or len(r.bases) != A:
        raise InputError(f"a fleet of {A} arms needs robot.bases: one base pose x, y, z, qw, qx, qy, qz per arm "
                         "(in the frame robot.object_pose places the object in)")
    if r.end is not None:
        raise InputError("robot.end: a fleet of arms has no fixed end configuration")
    bases = np.stack([_pose(b, f"robot.bases[{i}]") for i, b in enumerate(r.bases)])
    rows = r.start if r.start is not None and np.ndim(r.start) == 2 else [r.start] * A
    if len(rows) != A:
        raise InputError(f"robot.start: give 7 joint angles for every arm, or one row per arm ({A})")
    starts = np.stack([_joints(q, "start", READY) for q in rows])
    given = req.min_separation is not None or r.min_separation is not None
    cam = replace(cam, min_separation=cam.min_separation if given else ARM_SEPARATION)
    world = [skeleton(q[None], tool, with_jacobian=False, base=b)[0] for q, b in zip(starts, bases)]
    for a, b in combinations(range(A), 2):
        gap = float(closest_links(world[a], world[b])[0][0])
        if gap < cam.min_separation:
            raise InputError(f"robot.start: arms {a} and {b} start {gap:.4g} m apart (their links), closer than "
                             f"--min-separation {cam.min_separation:g}; move the bases or the starts")
    return bases, starts, cam


def build(problem: PlanProblem, spec, req) -> PlanProblem:
    """Start / end joint angles (start: the ready pose by default), time step and camera offset; a fleet's
    bases and starts."""
    tool = np.eye(4)
    tool[:3, 3] = spec.robot.camera_offset if spec.robot.camera_offset is not None else defaults.CAMERA_OFFSET
    if not np.all(np.isfinite(tool[:3, 3])) or np.linalg.norm(tool[:3, 3]) > MAX_CAMERA_OFFSET:
        raise InputError(f"robot.camera_offset {tool[:3, 3].tolist()} is out of range: the camera sits at most "
                         f"{MAX_CAMERA_OFFSET:g} m from the flange")
    cam = camera.options(problem, spec, req)
    dt = float(req.dt or spec.robot.dt or defaults.DT)
    if problem.agents > 1:
        bases, starts, cam = _fleet(problem, spec, req, tool, cam)
        arm = PandaOptions(dt=dt, joint_start=starts[0], joint_end=None, tool=tool, bases=bases, joint_starts=starts)
    else:
        if spec.robot.bases is not None:
            raise InputError("robot.bases places the arms of a fleet (--agents N); one arm's base is the frame")
        arm = PandaOptions(dt=dt, joint_start=_joints(spec.robot.start, "start", READY),
                           joint_end=_joints(spec.robot.end, "end", None), tool=tool)
    given = req.restarts is not None or spec.solver.restarts is not None
    settings = replace(problem.solver, restarts=problem.solver.restarts if given else RESTARTS)
    return replace(problem, camera=cam, panda=arm, solver=settings, dt=arm.dt)


def kernels(problem: PlanProblem) -> tuple[str | None, ...]:
    """The kernel families :func:`solve` runs (:func:`emmd_cli.kernels.warmup.warm_up` names)."""
    cam = problem.camera
    return "pose", "kinematics", "segments", "softmin", "se3" if cam.kernel == "se3" and cam.sigma_roll is not None else None, \
        "polygon" if problem.airspace is not None else None


def solve(problem: PlanProblem, progress=None, log=None) -> Plan:
    """The starts (the held start pose: a wide-kernel stage, then the requested bandwidth; the sweeps:
    the requested bandwidth), the best feasible kept after restoration; exact joint limits; seen share of
    the faces of interest."""
    warm_up(*kernels(problem))
    t0 = time.perf_counter()
    fr = camera.frame(problem)
    arm = problem.panda
    reachable = reachable_targets(problem)
    usable = camera.usable_targets(problem, fr, reachable, "reachable target pose")
    weights = np.where(usable, problem.weights, 0.0)
    prepare, stages = _starts(problem, fr, weights / weights.sum(), usable)
    kept, (z, verdict, rounds) = restarts.solve_each(prepare, problem.solver, stages, _finisher(problem, fr),
                                                     progress, log)
    seconds = time.perf_counter() - t0
    metrics = {"unreachable_targets": int((~reachable).sum()),
               **solver_metrics(problem, kept, verdict, rounds, seconds)}
    robot = kept.start.robot
    if arm.bases is None:
        return _score(problem, fr, [robot], [z], metrics)
    links = [skeleton(r.joints(za), arm.tool, with_jacobian=False, base=r.base)[0]
             for r, za in zip(robot.agents, robot.split(z))]
    metrics.update(min_separation=float(min(closest_links(links[a], links[b])[0].min()
                                            for a, b in combinations(range(len(links)), 2))),
                   min_separation_bound=problem.camera.min_separation)
    return _score(problem, fr, robot.agents, robot.split(z), metrics)


def reachable_targets(problem: PlanProblem) -> np.ndarray:
    """Boolean (M,): the target poses within REACH of an arm's shoulder, outside the keep-out zones and inside
    the fence; InputError when none is within reach."""
    arm = problem.panda
    shoulders = SHOULDER[None] if arm.bases is None else arm.bases[:, :3, :3] @ SHOULDER + arm.bases[:, :3, 3]
    reachable = np.any(np.linalg.norm(problem.targets[:, None] - shoulders[None], axis=2) <= REACH, axis=1)
    if not reachable.any():
        raise InputError(f"the object lies out of the arm's reach (every target is more than {REACH} m from "
                         "the shoulder); move it closer with robot.object_pose")
    if problem.airspace is not None:  # no target whose viewpoint lies in a zone or outside the fence
        reachable &= problem.airspace.allowed(problem.targets)
    return reachable


def _robot(problem: PlanProblem, fr: camera.CameraFrame, index: int = 0) -> PandaRobot:
    """The arm (a fleet's arm ``index``, on its base) in internal units; the zones' room scaled by the step
    bound (a camera step is seldom longer, so a sixteenth of it at 9 points of a segment keeps the segment
    clear; the verdict decides exactly)."""
    arm = problem.panda
    step = problem.step / fr.scale
    fleet = arm.bases is not None
    return PandaRobot(horizon=problem.horizon, dt=arm.dt, tool=arm.tool, centre=fr.centre, scale=fr.scale,
                      start=arm.joint_starts[index] if fleet else arm.joint_start, end=arm.joint_end,
                      clearance=fr.clearance, surface=fr.surface.copy(), smoothness=problem.solver.smoothness,
                      room=camera.room(problem, fr), room_margin=ROOM_MARGIN * step, room_scale=step,
                      base=arm.bases[index] if fleet else None, before=None if fleet else arm.joint_before)


def _starts(problem: PlanProblem, fr: camera.CameraFrame, weights: np.ndarray, usable: np.ndarray):
    """``prepare(seed) -> Start`` (the first seed holds the arm at its start configuration, the others
    sweep) and the held start's stages (a wide kernel first when the arm starts far from the object);
    ``usable`` (M,): the targets a camera may take."""
    T, A = problem.horizon, problem.agents
    robots = [_robot(problem, fr, a) for a in range(A)]
    still = [np.tile(r.start, T) for r in robots]
    distances = []
    for a, (r, z) in enumerate(zip(robots, still)):
        at = r.poses(z)[0][0]
        camera.check_start(problem, fr, at * fr.scale + fr.centre,
                           "the camera at the start pose" + (f" (arm {a})" if A > 1 else ""))
        distances.append(float(np.linalg.norm(at - fr.targets[weights > 0].mean(axis=0))))
    wide = max(1.0, max(distances) / 3.0)
    stages = (Stage(wide, WIDE_SHARE), Stage(1.0, 1.0 - WIDE_SHARE)) if wide > 1.0 else (Stage(),)
    separation = 0.0 if A == 1 else problem.camera.min_separation / fr.scale

    goals = {f: camera.target_goal(problem, fr, fr.targets, fr.views, weights, usable, problem.history, factor=f)
             for f in {1.0, *(st.factor for st in stages)}}
    tour, obj = goals[1.0][0], {f: g[1] for f, g in goals.items()}

    def prepare(seed):
        rs = [_robot(problem, fr, a) for a in range(A)]
        held = seed == problem.solver.seed  # the first start: the arms held at their start configurations
        z0 = [z if held else _sweep(problem, fr, tour, r, seed + 7919 * a).ravel()
              for a, (r, z) in enumerate(zip(rs, still))]
        own = stages if held else (Stage(),)  # a sweep starts at the object: no wide stage
        r = rs[0] if A == 1 else ArmFleet(rs, separation, margin=SEPARATION_MARGIN * separation)
        return restarts.Start(r, lambda f: emmd_cost(r, obj[f], A * T), z0[0] if A == 1 else r.pack(z0), stages=own)

    return prepare, stages


def _finisher(problem: PlanProblem, fr: camera.CameraFrame):
    """``finish(start, z) -> (z, verdict, rounds)``: :func:`restored` for the start's robot."""
    return lambda start, z: restored(problem, fr, start.robot, z)


def restored(problem: PlanProblem, fr: camera.CameraFrame, robot, z: np.ndarray):
    """(z, verdict, rounds): the restoration of one arm or an ArmFleet's variables z against the exact verdict
    (:func:`verdict_of`)."""
    arms = [robot] if problem.agents == 1 else robot.agents
    parts = (lambda z: [z]) if problem.agents == 1 else robot.split

    def segment_u(z):
        return np.concatenate([fr.segment_u(r.poses(za)[0]) for r, za in zip(arms, parts(z))])

    return restore(robot, z, lambda z: verdict_of(problem, fr, robot, z), fr.exact(), segment_u, problem.solver.tol)


def verdict_of(problem: PlanProblem, fr: camera.CameraFrame, robot, z: np.ndarray) -> Verdict:
    """The exact verdict of one arm's or an ArmFleet's variables z: joint limits, velocities and accelerations
    (from the step before the start, when resumed), start and end, the camera's clearance along every segment,
    zones; a fleet's separation along every joint step (:func:`emmd_cli.solver.verdict.check_arm_separation`)."""
    arm, T, tol = problem.panda, problem.horizon, problem.solver.tol
    arms = [robot] if problem.agents == 1 else robot.agents
    parts = (lambda z: [z]) if problem.agents == 1 else robot.split
    verdicts = []
    for a, (r, za) in enumerate(zip(arms, parts(z))):
        Q = r.joints(za)
        checks = [check_finite(Q[None]), check_joints(Q, r.q_min, r.q_max, r.vstep, r.astep, r.before),
                  check_fixed("start", Q[0], r.start, float(np.min(r.vstep)), 0, a)]
        if arm.joint_end is not None:
            checks.append(check_fixed("end", Q[-1], arm.joint_end, float(np.min(r.vstep)), T - 1))
        verdicts.append(camera.verdict(problem, fr, r.poses(za)[0] * fr.scale + fr.centre, checks))
    if problem.agents == 1:
        return verdicts[0]
    skeletons = [lambda Q, r=r: skeleton(Q, arm.tool, with_jacobian=False, base=r.base)[0] for r in arms]
    apart = check_arm_separation([r.joints(za) for r, za in zip(arms, parts(z))], skeletons,
                                 [reach_after(arm.tool)] * len(arms), problem.camera.min_separation)
    return merge(verdicts, apart, tol)


def _score(problem: PlanProblem, fr: camera.CameraFrame, robots: list, zs: list, metrics: dict) -> Plan:
    """The plan of every arm in domain units (joints, then the camera pose) with every metric: the camera
    robots' scores, the seen shares of all cameras (:func:`emmd_cli.pipelines.camera.seen_scores`, as the
    drone's), those of the faces of interest, and the joint-limit and velocity margins."""
    Q = np.stack([r.joints(z) for r, z in zip(robots, zs)])
    poses = [r.poses(z) for r, z in zip(robots, zs)]
    P = np.stack([p for p, _ in poses]) * fr.scale + fr.centre
    R = np.stack([r for _, r in poses])
    H = problem.history  # --flown: the flown camera poses before the fixed start (h, 7), or None
    Ps, Rs = (P, R) if H is None else (x[None] for x in camera.flown_poses(H, P[0], R[0]))  # all that was flown
    shares, seen = camera.seen_scores(problem, Ps.reshape(-1, 3), Rs.reshape(-1, 3, 3))
    interest = problem.weights > problem.weights.min() * (1 + 1e-9)
    robot = robots[0]
    metrics = {
        **camera.scores(problem, fr, Ps, Rs), **shares,
        "seen_share_of_interest": float(seen[interest].mean()) if interest.any() else None,
        "seen_share_elsewhere": float(seen[~interest].mean()) if (~interest).any() and interest.any() else None,
        "joint_limit_margin": float(min(np.min(Q - robot.q_min), np.min(robot.q_max - Q))),
        "max_velocity_ratio": float(np.max(np.abs(np.diff(Q, axis=1)) / robot.vstep)),
        "max_acceleration_ratio": float(max(np.max(np.abs(np.diff(r.with_before(Qa), n=2, axis=0)) / r.astep,
                                                   initial=0.0) for r, Qa in zip(robots, Q))),
        **metrics,
    }
    if problem.airspace is not None:
        metrics.update(airspace_metrics(problem.airspace, P), samples_excluded=problem.samples_excluded)
    states = np.concatenate([Q, P, lie.quat_from_matrix(R.reshape(-1, 3, 3)).reshape(*R.shape[:2], 4)], axis=2)
    if H is not None:  # the new steps after the last flown state (the plan's fixed first, at its velocity)
        metrics.update(history_steps=len(H) + 1, new_steps=problem.horizon - 1)
        return Plan(trajectory=Trajectory("panda", states[:, 1:], dt=problem.dt, t0=(len(H) + 1) * problem.dt),
                    problem=problem, metrics=metrics, config=problem.config())
    return Plan(trajectory=Trajectory("panda", states, dt=problem.dt), problem=problem, metrics=metrics,
                config=problem.config())
