"""The drone pipeline: camera poses around a surface with the pose kernel (see :mod:`emmd_cli.robots.drone`).

Target poses: surface sample s with outward normal n and stand-off d gives the
position s + d n and the viewing direction -n. The solver works in internal units
(lengths / sigma_p), so plans do not depend on the units of the mesh. Targets whose
pose lies closer than the clearance to the surface (concave corners, joints between
bodies) get zero weight: no camera may go there.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from emmd_cli import lie
from emmd_cli.errors import InputError

PROJECTION_ROUNDS = 3
CLEARANCE_SAMPLES = 20_000  # dense surface samples (at least) for the clearance k-d tree


def _clearance_points(prob, rng) -> tuple[np.ndarray, np.ndarray]:
    """Dense surface samples and their normals for the clearance query."""
    dom = prob.domain
    if dom.draw is None:
        return dom.surface, prob.normals
    pts, nrm, _ = dom.draw(max(CLEARANCE_SAMPLES, len(dom.surface)), rng)
    return pts, (-nrm if prob.flipped else nrm)


@dataclass(frozen=True)
class CameraFrame:
    """The shared set-up of camera robots, in internal units ((x - centre) / scale, scale = sigma_p)."""

    centre: np.ndarray
    scale: float
    targets: np.ndarray        # (M, 3) target positions
    views: np.ndarray          # (M, 3) target viewing directions (-normals)
    surface: object            # SurfaceDistance over dense surface samples


def camera_frame(prob) -> CameraFrame:
    from emmd_cli.clearance import SurfaceDistance

    dense, dense_normals = _clearance_points(prob, np.random.default_rng(prob.settings["seed"] + 2))
    centre, scale = prob.targets.mean(axis=0), prob.sigma
    return CameraFrame(centre=centre, scale=scale, targets=(prob.targets - centre) / scale, views=-prob.normals,
                       surface=SurfaceDistance((dense - centre) / scale, dense_normals))


def _limit_turns(R: np.ndarray, turn: float) -> np.ndarray:
    """Rotations turned toward the given ones by at most ``turn`` radians per step (geodesically)."""
    out = R.copy()
    for t in range(1, len(R)):
        rel = lie.so3_log(out[t - 1].T @ R[t])
        angle = np.linalg.norm(rel)
        if angle > turn:
            out[t] = out[t - 1] @ lie.so3_exp(rel * (turn / angle))
    return out


def solve_drone(prob, progress=None):
    from scipy.spatial import cKDTree

    from emmd_cli import solver
    from emmd_cli.initial import initial_paths
    from emmd_cli.metrics import DEFAULT_RANGE_FACTOR, camera_metrics, path_length
    from emmd_cli.objective import PoseEMMD, SE3EMMD
    from emmd_cli.planner import Plan
    from emmd_cli.projection import project_linearized
    from emmd_cli.proximity import point_mesh_distance
    from emmd_cli.robots.drone import DroneRobot
    from kernels.pose import warm_up

    warm_up()
    if prob.kernel == "se3":
        from kernels.se3 import warm_up as warm_up_se3

        warm_up_se3()
    s = prob.settings
    rng = np.random.default_rng(s["seed"] + 1)
    T = prob.horizon
    t0 = time.perf_counter()
    frame = camera_frame(prob)
    centre, scale, W, V, surface = frame.centre, frame.scale, frame.targets, frame.views, frame.surface
    weights = prob.weights
    if prob.clearance > 0:  # targets in concave corners cannot be reached within the clearance
        blocked = surface.unsigned(W) < prob.clearance / scale
        if blocked.all():
            raise InputError("every target pose is closer than the clearance to the surface; lower --clearance")
        weights = np.where(blocked, 0.0, weights)
        weights = weights / weights.sum()
    start_p = None if prob.start is None else (prob.start[0, :3] - centre) / scale
    R_start = prob.start_rotation
    blocked = None
    if prob.clearance > 0:
        c_int = prob.clearance / scale

        def blocked(A, B):  # chords that come closer than the clearance at any eighth point
            out = np.zeros(len(A), dtype=bool)
            for f in np.arange(1, 8) / 8.0:
                out |= surface.unsigned(A + f * (B - A)) < c_int
            return out

    P0 = initial_paths(W, weights, 1, T, prob.step / scale, rng,
                       None if start_p is None else start_p[None], blocked=blocked)[0]
    usable = np.flatnonzero(weights > 0)
    target_tree = cKDTree(W[usable])
    nearest = usable[target_tree.query(P0)[1]]
    R0 = lie.camera_rotation_looking(V[nearest])
    if R_start is not None:
        R0[0] = R_start
    R0 = _limit_turns(R0, 0.9 * prob.turn)
    robot = DroneRobot(horizon=T, step=prob.step / scale, turn=prob.turn, Rbar=R0, fixed_position=start_p,
                       fixed_rotation=R_start is not None,
                       clearance=prob.clearance / scale if prob.clearance > 0 else None,
                       surface=surface,
                       smooth_p=s["smoothness"], smooth_r=s["smoothness"])
    se3 = prob.kernel == "se3"
    RW = lie.camera_rotation_looking(V) if se3 else None
    obj = SE3EMMD(W, RW, weights, 1.0, prob.sigma_r) if se3 else PoseEMMD(W, V, weights, 1.0, prob.sigma_r)
    N2 = float(T * T)

    def cost(z):
        P, R = robot.poses(z)
        r, gr = robot.running_cost(z)
        if se3:
            e, gP, gD = obj.value_grad(P, R)
            return N2 * e + r, N2 * robot._chain(z, gP, gD) + gr
        e, gP, gZ = obj.value_grad(P, R[:, :, 2])
        return N2 * e + r, N2 * robot.objective_chain(z, gP, gZ) + gr

    problem = solver.Problem(cost=cost, equality=robot.equality, inequality=robot.inequality,
                             violation=robot.violation, recentre=robot.recentre)
    z = robot.pack(P0, np.zeros_like(P0))
    cb = (lambda it, f, v: progress(it, s["max_iter"])) if progress else None
    res = solver.run(problem, z, solver.Options(max_iter=s["max_iter"], tol=s["tol"], beta=s["beta"]), callback=cb)
    z = res.z
    z = project_linearized(robot, z, s["tol"], PROJECTION_ROUNDS, after=robot.recentre)
    solve_seconds = time.perf_counter() - t0

    P_int, R = robot.poses(z)
    P = P_int * scale + centre
    quat = lie.quat_from_matrix(R)
    views = R[:, :, 2]
    # metrics score against every requested target, including those the clearance rules out
    pose_obj = (SE3EMMD(prob.targets, RW, prob.weights, prob.sigma, prob.sigma_r) if se3
                else PoseEMMD(prob.targets, V, prob.weights, prob.sigma, prob.sigma_r))
    mmd2 = pose_obj.mmd2(P, R if se3 else views)
    dom = prob.domain
    clear = (point_mesh_distance(P, *dom.mesh) if dom.mesh is not None
             else surface.unsigned(P_int) * scale)
    turns = np.linalg.norm(lie.so3_log(np.einsum("tji,tjk->tik", R[:-1], R[1:])), axis=1)
    viol = robot.violation(z)
    metrics = {
        "mmd2": float(mmd2), "emmd": float(mmd2 - pose_obj.constant),
        "length": path_length(P[None]), "max_step": float(np.max(np.linalg.norm(np.diff(P, axis=0), axis=1))),
        "max_turn": float(turns.max()), "min_clearance": float(clear.min()),
        "max_violation": float(viol), "feasible": bool(viol <= s["tol"]),
        "solve_seconds": solve_seconds, "iterations": res.iterations, "evaluations": res.evaluations,
        "stop_reason": res.stop_reason, "bandwidth": prob.sigma, "rotation_bandwidth": prob.sigma_r,
        "max_step_bound": prob.step, "max_turn_bound": prob.turn, "clearance_bound": prob.clearance,
        "standoff": prob.standoff, "samples": int(len(prob.targets)), "horizon": T, "agents": 1, "robot": "drone",
        "kernel": prob.kernel,
    }
    cam = camera_metrics(dom.surface, dom.normals, prob.weights, P, views, DEFAULT_RANGE_FACTOR * prob.standoff)
    metrics.update(cam)
    metrics["coverage"] = cam["seen_area_share"]
    config = {"input": dom.source, "robot": "drone", "kernel": prob.kernel, "horizon": T, "samples": len(prob.targets),
              "bandwidth": prob.sigma, "rotation_bandwidth": prob.sigma_r, "max_step": prob.step,
              "max_turn": prob.turn, "clearance": prob.clearance, "standoff": prob.standoff,
              "start": None if prob.start is None else prob.start.tolist(), **s}
    return Plan(paths=np.concatenate([P, quat], axis=1)[None], problem=prob, metrics=metrics, config=config)
