"""Drones: camera poses around a surface (see :mod:`emmd_cli.robots.drone` and :mod:`.camera`).

Targets are occlusion-aware (:mod:`emmd_cli.geometry.viewpoints`): a sample whose normal viewpoint is
inside the structure, closer than the clearance or blocked from the sample gets a tilted
viewpoint at the stand-off that sees it, looking at it, or zero weight when none does (the
metrics count them: ``targets_reoriented``, ``targets_hidden``; ``mmd2`` stays against the
normal target poses of every sample, ``mmd2_viewpoints`` is against the targets planned for).
The initial tour runs through spread targets with chords that avoid the structure;
initial orientations look at the nearest target, turned by at most 0.9 x the turn
bound per step. Lengths in the mesh's units, angles in radians.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

from emmd_cli.geometry import lie

from emmd_cli.solver import restarts
from emmd_cli.errors import InputError
from emmd_cli.initial import initial_paths
from emmd_cli.kernels.warmup import warm_up
from emmd_cli.solver.optimize import emmd_cost
from emmd_cli.pipelines import camera
from emmd_cli.pipelines.report import separation_metrics, solver_metrics
from emmd_cli.pipelines.types import Plan, PlanProblem
from emmd_cli.solver.restoration import restore
from emmd_cli.robots.drone import DroneRobot
from emmd_cli.robots.fleet import FleetRobot
from emmd_cli.robots.room import ROOM_MARGIN
from emmd_cli.trajectory import Trajectory
from emmd_cli.solver.verdict import check_fixed, check_separation, check_steps, check_turns, merge

check_request = camera.check_request  # what a camera robot needs of the request (fleets of any size)


def build(problem: PlanProblem, spec, req) -> PlanProblem:
    """Camera options and the start pose (x, y, z or x, y, z, qw, qx, qy, qz; a fleet's one x, y, z per
    agent)."""
    start_value, start_rotation = spec.robot.start, None
    try:
        shape = None if start_value is None else np.asarray(start_value, dtype=float).shape
    except ValueError:
        raise InputError("robot.start: a drone starts at x, y, z or x, y, z, qw, qx, qy, qz, not rows of "
                         "different lengths") from None
    if shape == (7,):
        if problem.agents != 1:
            raise InputError("robot.start: a fleet starts at one x, y, z per agent (a start rotation is for one)")
        q = np.asarray(start_value[3:], dtype=float)
        if np.linalg.norm(q) == 0:
            raise InputError("robot.start: the quaternion qw,qx,qy,qz must be non-zero")
        start_rotation, start_value = lie.matrix_from_quat(q), start_value[:3]
    start = camera.fleet_starts(start_value, problem.agents)
    if spec.robot.end is not None:
        raise InputError("robot.end: a drone plan has no fixed end pose")
    cam = camera.options(problem, spec, req, start_rotation)
    camera.check_apart(start, cam.min_separation)
    return replace(problem, start=start, camera=cam)


def limit_turns(R: np.ndarray, turn: float) -> np.ndarray:
    """Rotations turned toward the given ones by at most ``turn`` radians per step (geodesically)."""
    out = R.copy()
    for t in range(1, len(R)):
        rel = lie.so3_log(out[t - 1].T @ R[t])
        angle = np.linalg.norm(rel)
        if angle > turn:
            out[t] = out[t - 1] @ lie.so3_exp(rel * (turn / angle))
    return out


def initial_poses(problem: PlanProblem, fr: camera.CameraFrame, targets: np.ndarray, views: np.ndarray,
                  weights: np.ndarray, starts, seed: int, moving=None, roadmap=None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every agent's initial positions (T, 3) and rotations (T, 3, 3), internal units, from tour seed ``seed``
    (spread targets shared out among the agents), through the ``targets`` (internal units) looking along
    ``views``, detoured round the structure (:func:`camera.clear_tours`; ``roadmap()``: the roadmap to tour on
    where a detour does not fit); in a moving world (``moving(t)``: the targets' weights at t seconds)
    :func:`camera.following`."""
    rng = np.random.default_rng(seed + 1)
    if moving is None:
        step = problem.step / fr.scale
        retour = None if roadmap is None else (
            lambda: camera.roadmap_tours(problem, fr, roadmap(), targets, weights, problem.agents, step, seed, starts))
        paths = camera.clear_tours(initial_paths(targets, weights, problem.agents, problem.horizon, step, rng, starts,
                                                 blocked=camera.chord_blocker(fr)), fr, step, retour,
                                   camera.room(problem, fr))
    else:
        paths = camera.following(problem, targets, moving, problem.agents, starts, rng)
    usable = np.flatnonzero(weights > 0)
    tree = cKDTree(targets[usable])
    out = []
    for P0 in paths:
        R0 = lie.camera_rotation_looking(views[usable[tree.query(P0)[1]]])
        if problem.camera.start_rotation is not None:
            R0[0] = problem.camera.start_rotation
        out.append((P0, limit_turns(R0, 0.9 * problem.camera.turn)))
    return out


def kernels(problem: PlanProblem) -> tuple[str | None, ...]:
    """The kernel families :func:`solve` runs (:func:`emmd_cli.kernels.warmup.warm_up` names)."""
    cam = problem.camera
    return "pose", "tours", "segments", "softmin", "se3" if cam.kernel == "se3" and cam.sigma_roll is not None else None, \
        "polygon" if problem.airspace is not None else None


def solve(problem: PlanProblem, progress=None, log=None) -> Plan:
    """AL-NCG over positions and rotation increments of one drone, or of a fleet (A agents in one time average,
    ``min_separation`` apart along every step, each with its own start); the exact verdict of every agent and
    of the separation; seen share and exact clearance in the metrics."""
    cam = problem.camera
    warm_up(*kernels(problem))
    A, T = problem.agents, problem.horizon
    t0 = time.perf_counter()
    fl = camera.flight(problem)
    fr, targets, views, starts = fl.frame, fl.targets, fl.seen_from.views, fl.starts
    H = problem.history  # --flown: the poses flown before the fixed start (h, 7), or None
    tour_weights, obj = camera.goal(problem, fl, H)

    shared = {}  # the roadmap round the structure, built when a start needs it

    def roadmap():
        if "roadmap" not in shared:
            shared["roadmap"] = camera.camera_roadmap(fr, camera.room(problem, fr), ROOM_MARGIN * problem.step / fr.scale)
        return shared["roadmap"]

    def prepare(seed):
        robots, z0 = [], []
        for a, (P0, R0) in enumerate(initial_poses(problem, fr, targets, views, tour_weights, starts, seed,
                                                   camera.moving_weights(problem, fl), roadmap)):
            robots.append(DroneRobot(horizon=T, step=problem.step / fr.scale, turn=cam.turn, Rbar=R0,
                                     fixed_position=None if starts is None else starts[a],
                                     fixed_rotation=cam.start_rotation is not None, clearance=fr.clearance,
                                     surface=fr.surface.copy(), smooth_p=problem.solver.smoothness,
                                     smooth_r=problem.solver.smoothness, room=camera.room(problem, fr),
                                     room_margin=ROOM_MARGIN * problem.step / fr.scale,
                                     crossings=camera.crossings(problem, fr, ROOM_MARGIN * problem.step / fr.scale)))
            z0.append(robots[-1].pack(P0, np.zeros_like(P0)))
        if A == 1:
            return restarts.Start(robots[0], lambda f: emmd_cost(robots[0], obj, T), z0[0])
        fleet = FleetRobot(robots, cam.min_separation / fr.scale)
        return restarts.Start(fleet, lambda f: emmd_cost(fleet, obj, A * T), fleet.pack(z0))

    res = restarts.run(prepare, problem.solver, progress=progress, log=log)
    robot = res.start.robot
    agents = [robot] if A == 1 else robot.agents
    parts = (lambda z: [z]) if A == 1 else robot.split

    def poses(z):
        """Every agent's positions (A, T, 3) in domain units and rotations (A, T, 3, 3)."""
        out = [r.poses(za) for r, za in zip(agents, parts(z))]
        return np.stack([p for p, _ in out]) * fr.scale + fr.centre, np.stack([R for _, R in out])

    def verdict_of(z):
        P, R = poses(z)
        verdicts = []
        for a in range(A):
            checks = [check_steps(P[a], problem.step, a), check_turns(R[a], cam.turn)]
            if problem.start is not None:
                checks.append(check_fixed("start", P[a, 0], problem.start[a], problem.step, 0, a))
            verdicts.append(camera.verdict(problem, fr, P[a], checks))
        if A == 1:
            return verdicts[0]
        return merge(verdicts, check_separation(list(P), cam.min_separation), problem.solver.tol)

    def segment_u(z):
        return np.concatenate([fr.segment_u(r.poses(za)[0]) for r, za in zip(agents, parts(z))])

    z, verdict, rounds = restore(robot, res.outcome.z, verdict_of, fr.exact(), segment_u, problem.solver.tol)
    seconds = time.perf_counter() - t0

    P, R = poses(z)
    turns = np.linalg.norm(lie.so3_log(np.einsum("atji,atjk->atik", R[:, :-1], R[:, 1:])), axis=2)
    states = np.concatenate([P, lie.quat_from_matrix(R.reshape(-1, 3, 3)).reshape(A, T, 4)], axis=2)
    scored = (P, R) if H is None else camera.flown_poses(H, P[0], R[0])  # with --flown: all that was flown
    metrics = {**camera.flight_metrics(problem, fl, *scored),
               "max_turn": float(turns.max()), "max_turn_bound": cam.turn,
               **solver_metrics(problem, res, verdict, rounds, seconds)}
    if A > 1:
        metrics.update(separation_metrics(P, cam.min_separation))
    if H is not None:  # the new steps after the last flown pose (the plan's fixed first)
        metrics.update(history_steps=len(H) + 1, new_steps=T - 1)
        return Plan(trajectory=Trajectory("drone", states[:, 1:], dt=problem.dt, t0=(len(H) + 1) * problem.dt),
                    problem=problem, metrics=metrics, config=problem.config())
    return Plan(trajectory=Trajectory("drone", states, dt=problem.dt), problem=problem, metrics=metrics,
                config=problem.config())
