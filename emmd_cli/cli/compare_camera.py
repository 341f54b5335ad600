"""``emmd compare --robot drone``: camera methods on one drone task, scored by one sensor model.

Methods: ``emmd`` (the drone planner, :func:`emmd_cli.planner.solve`) and ``hedac-camera``
(:mod:`emmd_cli.baselines.hedac_camera`); point-robot methods are skipped. Every method's camera
positions (domain units) and view directions are scored the same way: the seen shares of area and
of utility with ray-cast occlusion by the mesh and without (:func:`emmd_cli.geometry.sensor.camera_metrics`,
range 2 x stand-off), the pose-kernel MMD² against the target poses at the task's bandwidth, length,
and the drone's exact verdict (step and turn bounds, clearance at waypoints and along segments).
Seconds are each method's own compute after the shared problem is built (the planner's solve
with restarts and restoration; HEDAC's grid, factorizations and tuning sweep).
"""

from __future__ import annotations

import numpy as np

from emmd_cli.geometry import lie
from emmd_cli.baselines import get
from emmd_cli.baselines.hedac_camera import run_problem
from emmd_cli.cli.comparison import Comparison
from emmd_cli.errors import InputError
from emmd_cli.pipelines import camera
from emmd_cli.pipelines.problem import build_problem
from emmd_cli.planner import solve
from emmd_cli.solver.verdict import check_steps, check_turns

CAMERA_METHODS = ("emmd", "hedac-camera")


def emmd_poses(problem) -> tuple[np.ndarray, np.ndarray, float]:
    """The drone planner's camera positions (T, 3), rotations (T, 3, 3) and solve seconds."""
    plan = solve(problem)
    return plan.trajectory.positions[0], plan.trajectory.rotations()[0], float(plan.metrics["solve_seconds"])


def hedac_poses(problem) -> tuple[np.ndarray, np.ndarray, float]:
    """HEDAC-camera's positions, rotations along its views (no roll: a gimbal's smallest turns), seconds."""
    res = run_problem(problem)
    return res.paths[0], lie.frames_along(np.asarray(res.info["views"], dtype=float)), float(res.seconds)


POSES = {"emmd": emmd_poses, "hedac-camera": hedac_poses}


def camera_score(problem, fr, P: np.ndarray, R: np.ndarray, seconds: float) -> dict:
    """Seen shares (occluded and not), pose-kernel MMD², length, the exact verdict, seconds."""
    seen = camera.seen_scores(problem, P, R)[0]
    verdict = camera.verdict(problem, fr, P, [check_steps(P, problem.step), check_turns(R, problem.camera.turn)])
    scores = camera.scores(problem, fr, P, R)
    return {**seen, "mmd2": scores["mmd2"], "length": scores["length"], "max_step": scores["max_step"],
            "feasible": verdict.feasible, "violations": len(verdict.violations),
            "min_clearance": verdict.min_clearance, "seconds": seconds}


def compare_cameras(req, methods: list[str], progress=None) -> Comparison:
    """A :class:`emmd_cli.cli.comparison.Comparison` of a drone task: each method's scores or {"skipped": reason}."""
    if req.robot != "drone":
        raise InputError(f"emmd compare takes --robot point or drone, not {req.robot}")
    for name in methods:
        get(name)  # unknown names fail before any work
    problem = build_problem(req)
    fr = camera.frame(problem)
    out, paths = {}, {}
    for name in methods:
        if name not in POSES:
            out[name] = {"skipped": f"a point-robot method; the camera methods are {', '.join(CAMERA_METHODS)}"}
            continue
        if progress:
            progress(name)
        P, R, seconds = POSES[name](problem)
        out[name] = camera_score(problem, fr, P, R, seconds)
        paths[name] = P[None]
    task = {"horizon": problem.horizon, "samples": int(len(problem.targets)), "sigma": problem.sigma,
            "step": problem.step, "standoff": problem.standoff, "turn": problem.camera.turn,
            "clearance": problem.camera.clearance, "input": problem.domain.source}
    return Comparison(methods=out, task=task, paths=paths, problem=problem)
