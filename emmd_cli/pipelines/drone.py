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
from emmd_cli.pipelines.point import per_agent
from emmd_cli.pipelines.report import solver_metrics
from emmd_cli.pipelines.types import Plan, PlanProblem
from emmd_cli.solver.restoration import restore
from emmd_cli.robots.drone import DroneRobot
from emmd_cli.robots.room import ROOM_MARGIN
from emmd_cli.trajectory import Trajectory
from emmd_cli.solver.verdict import check_fixed, check_steps, check_turns

check_request = camera.check_request  # what a camera robot needs of the request


def build(problem: PlanProblem, spec, req) -> PlanProblem:
    """Camera options and the start pose (x, y, z or x, y, z, qw, qx, qy, qz)."""
    start_value, start_rotation = spec.robot.start, None
    try:
        shape = None if start_value is None else np.asarray(start_value, dtype=float).shape
    except ValueError:
        raise InputError("robot.start: a drone starts at x, y, z or x, y, z, qw, qx, qy, qz, not rows of "
                         "different lengths") from None
    if shape == (7,):
        q = np.asarray(start_value[3:], dtype=float)
        if np.linalg.norm(q) == 0:
            raise InputError("robot.start: the quaternion qw,qx,qy,qz must be non-zero")
        start_rotation, start_value = lie.matrix_from_quat(q), start_value[:3]
    start = per_agent(start_value, 1, problem.domain.dim, "start")
    if spec.robot.end is not None:
        raise InputError("robot.end: a drone plan has no fixed end pose")
    return replace(problem, start=start, camera=camera.options(problem, spec, req, start_rotation))


def limit_turns(R: np.ndarray, turn: float) -> np.ndarray:
    """Rotations turned toward the given ones by at most ``turn`` radians per step (geodesically)."""
    out = R.copy()
    for t in range(1, len(R)):
        rel = lie.so3_log(out[t - 1].T @ R[t])
        angle = np.linalg.norm(rel)
        if angle > turn:
            out[t] = out[t - 1] @ lie.so3_exp(rel * (turn / angle))
    return out


def _initial(problem: PlanProblem, fr: camera.CameraFrame, targets: np.ndarray, views: np.ndarray,
             weights: np.ndarray, start_p, seed: int):
    """Initial positions (T, 3) and rotations (T, 3, 3), internal units, from tour seed ``seed``, through
    the ``targets`` (internal units) looking along ``views``."""
    blocked = camera.chord_blocker(fr)
    rng = np.random.default_rng(seed + 1)
    P0 = initial_paths(targets, weights, 1, problem.horizon, problem.step / fr.scale, rng,
                       None if start_p is None else start_p[None], blocked=blocked)[0]
    usable = np.flatnonzero(weights > 0)
    nearest = usable[cKDTree(targets[usable]).query(P0)[1]]
    R0 = lie.camera_rotation_looking(views[nearest])
    if problem.camera.start_rotation is not None:
        R0[0] = problem.camera.start_rotation
    return P0, limit_turns(R0, 0.9 * problem.camera.turn)


def kernels(problem: PlanProblem) -> tuple[str | None, ...]:
    """The kernel families :func:`solve` runs (:func:`emmd_cli.kernels.warmup.warm_up` names)."""
    cam = problem.camera
    return "pose", "tours", "segments", "softmin", "se3" if cam.kernel == "se3" and cam.sigma_roll is not None else None


def solve(problem: PlanProblem, progress=None, log=None) -> Plan:
    """AL-NCG over positions and rotation increments; seen share and exact clearance in the metrics."""
    cam = problem.camera
    warm_up(*kernels(problem))
    T = problem.horizon
    t0 = time.perf_counter()
    fl = camera.flight(problem)
    fr, weights, targets, views, start_p = fl.frame, fl.weights, fl.targets, fl.seen_from.views, fl.start

    def prepare(seed):
        P0, R0 = _initial(problem, fr, targets, views, weights, start_p, seed)
        robot = DroneRobot(horizon=T, step=problem.step / fr.scale, turn=cam.turn, Rbar=R0, fixed_position=start_p,
                           fixed_rotation=cam.start_rotation is not None, clearance=fr.clearance,
                           surface=fr.surface.copy(), smooth_p=problem.solver.smoothness,
                           smooth_r=problem.solver.smoothness, room=camera.room(problem, fr),
                           room_margin=ROOM_MARGIN * problem.step / fr.scale)
        obj = camera.objective(targets, views, weights, 1.0, cam, problem.solver.time_limit)
        return restarts.Start(robot, lambda f: emmd_cost(robot, obj, T), robot.pack(P0, np.zeros_like(P0)))

    res = restarts.run(prepare, problem.solver, progress=progress, log=log)
    robot = res.start.robot

    def verdict_of(z):
        P_int, R = robot.poses(z)
        P = P_int * fr.scale + fr.centre
        checks = [check_steps(P, problem.step), check_turns(R, cam.turn)]
        if problem.start is not None:
            checks.append(check_fixed("start", P[0], problem.start[0], problem.step, 0))
        return camera.verdict(problem, fr, P, checks)

    z, verdict, rounds = restore(robot, res.outcome.z, verdict_of, fr.exact(),
                                 lambda z: fr.segment_u(robot.poses(z)[0]), problem.solver.tol)
    seconds = time.perf_counter() - t0

    P_int, R = robot.poses(z)
    P = P_int * fr.scale + fr.centre
    turns = np.linalg.norm(lie.so3_log(np.einsum("tji,tjk->tik", R[:-1], R[1:])), axis=1)
    metrics = {**camera.flight_metrics(problem, fl, P, R), "max_turn": float(turns.max()), "max_turn_bound": cam.turn,
               **solver_metrics(problem, res, verdict, rounds, seconds)}
    states = np.concatenate([P, lie.quat_from_matrix(R)], axis=1)[None]
    return Plan(trajectory=Trajectory("drone", states, dt=problem.dt), problem=problem, metrics=metrics,
                config=problem.config())
