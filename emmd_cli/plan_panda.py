"""The Panda pipeline: a wrist camera's poses through forward kinematics, optimized in joint space.

Targets as for drones (surface point + stand-off along the normal, looking back at
it); the kernel (pose or se3) compares camera poses with target poses, and its
gradient reaches the joints through the geometric Jacobian. Lengths in metres in
the robot's base frame (the object is placed by ``robot.object_pose``).
"""

from __future__ import annotations

import time

import numpy as np

from emmd_cli import lie
from emmd_cli.errors import InputError

REACH = 1.1  # metres from the shoulder (0, 0, 0.333): beyond this no camera pose is reachable
SHOULDER = np.array([0.0, 0.0, 0.333])


WIDE_SHARE = 0.3  # share of the iterations at the wide bandwidth


def _cost(robot, obj, se3: bool, N2: float):
    """N^2 E-MMD of the camera poses plus the running cost, with its joint gradient."""

    def cost(z):
        P, R, J = robot.poses(z)
        r, gr = robot.running_cost(z)
        if se3:
            e, gP, gD = obj.value_grad(P, R)
        else:
            e, gP, gZ = obj.value_grad(P, R[:, :, 2])
            gD = np.cross(np.array([0.0, 0.0, 1.0]), np.einsum("tji,tj->ti", R, gZ))
        return N2 * e + r, N2 * robot.chain(z, gP, gD, R, J) + gr

    return cost


def solve_panda(prob, progress=None):
    from emmd_cli import solver
    from emmd_cli.metrics import DEFAULT_RANGE_FACTOR, camera_seen, path_length
    from emmd_cli.objective import PoseEMMD, SE3EMMD
    from emmd_cli.plan_drone import camera_frame
    from emmd_cli.planner import Plan
    from emmd_cli.projection import project_linearized
    from emmd_cli.proximity import point_mesh_distance
    from emmd_cli.robots.panda import PandaRobot
    from kernels.kinematics import forward
    from kernels.pose import warm_up

    warm_up()
    forward(np.zeros((1, 7)))
    s = prob.settings
    T = prob.horizon
    t0 = time.perf_counter()
    frame = camera_frame(prob)
    centre, scale, W, V, surface = frame.centre, frame.scale, frame.targets, frame.views, frame.surface
    reachable = np.linalg.norm(prob.targets - SHOULDER, axis=1) <= REACH
    if not reachable.any():
        raise InputError(f"the object lies out of the arm's reach (every target is more than {REACH} m from "
                         "the shoulder); move it closer with robot.object_pose")
    usable = reachable & (surface.unsigned(W) >= prob.clearance / scale)
    if not usable.any():
        raise InputError("every reachable target pose is closer than the clearance to the object; lower --clearance")
    weights = np.where(usable, prob.weights, 0.0)
    weights = weights / weights.sum()
    robot = PandaRobot(horizon=T, dt=prob.dt, tool=prob.tool, centre=centre, scale=scale, start=prob.joint_start,
                       end=prob.joint_end, clearance=prob.clearance / scale if prob.clearance > 0 else None,
                       surface=surface, smoothness=s["smoothness"])
    se3 = prob.kernel == "se3"
    RW = lie.camera_rotation_looking(V) if se3 else None
    z = np.tile(prob.joint_start, T)
    # the arm starts many bandwidths from the object: a first stage with a wide kernel pulls it in
    start_distance = float(np.linalg.norm(robot.poses(z)[0][0] - W[weights > 0].mean(axis=0)))
    wide = max(1.0, start_distance / 3.0)
    stages = [(wide, WIDE_SHARE), (1.0, 1.0 - WIDE_SHARE)] if wide > 1.0 else [(1.0, 1.0)]
    N2 = float(T * T)
    cb = (lambda it, f, v: progress(it, s["max_iter"])) if progress else None
    res = None
    for factor, share in stages:
        obj = (SE3EMMD(W, RW, weights, factor, prob.sigma_r) if se3
               else PoseEMMD(W, V, weights, factor, prob.sigma_r))
        problem = solver.Problem(cost=_cost(robot, obj, se3, N2), equality=robot.equality,
                                 inequality=robot.inequality, violation=robot.violation)
        opts = solver.Options(max_iter=max(1, int(share * s["max_iter"])), tol=s["tol"], beta=s["beta"])
        res = solver.run(problem, z, opts, callback=cb, start=None if res is None else res.multipliers)
        z = res.z
    z = project_linearized(robot, z, s["tol"], rounds=1)
    z = robot.enforce_limits(z)
    solve_seconds = time.perf_counter() - t0

    Q = robot.joints(z)
    P_int, R, _ = robot.poses(z)
    P = P_int * scale + centre
    quat = lie.quat_from_matrix(R)
    dom = prob.domain
    pose_obj = (SE3EMMD(prob.targets, RW, prob.weights, prob.sigma, prob.sigma_r) if se3
                else PoseEMMD(prob.targets, V, prob.weights, prob.sigma, prob.sigma_r))
    mmd2 = pose_obj.mmd2(P, R if se3 else R[:, :, 2])
    seen = camera_seen(dom.surface, dom.normals, P, R[:, :, 2], DEFAULT_RANGE_FACTOR * prob.standoff)
    interest = prob.weights > prob.weights.min() * (1 + 1e-9)
    clear = point_mesh_distance(P, *dom.mesh) if dom.mesh is not None else surface.unsigned(P_int) * scale
    viol = robot.violation(z)
    D = np.abs(np.diff(Q, axis=0))
    metrics = {
        "mmd2": float(mmd2), "emmd": float(mmd2 - pose_obj.constant), "coverage": float(seen.mean()),
        "seen_area_share": float(seen.mean()),
        "seen_share_of_interest": float(seen[interest].mean()) if interest.any() else None,
        "seen_share_elsewhere": float(seen[~interest].mean()) if (~interest).any() and interest.any() else None,
        "length": path_length(P[None]), "max_step": float(np.max(np.linalg.norm(np.diff(P, axis=0), axis=1))),
        "joint_limit_margin": float(min(np.min(Q - robot.q_min), np.min(robot.q_max - Q))),
        "max_velocity_ratio": float(np.max(D / robot.vstep)),
        "min_clearance": float(clear.min()), "clearance_bound": prob.clearance,
        "unreachable_targets": int((~reachable).sum()),
        "max_violation": float(viol), "feasible": bool(viol <= s["tol"]),
        "solve_seconds": solve_seconds, "iterations": res.iterations, "evaluations": res.evaluations,
        "stop_reason": res.stop_reason, "bandwidth": prob.sigma, "rotation_bandwidth": prob.sigma_r,
        "dt": prob.dt, "standoff": prob.standoff, "samples": int(len(prob.targets)), "horizon": T, "agents": 1,
        "robot": "panda", "kernel": prob.kernel,
    }
    config = {"input": dom.source, "robot": "panda", "kernel": prob.kernel, "horizon": T, "dt": prob.dt,
              "samples": len(prob.targets), "bandwidth": prob.sigma, "rotation_bandwidth": prob.sigma_r,
              "clearance": prob.clearance, "standoff": prob.standoff, "start": prob.joint_start.tolist(),
              "tool": prob.tool.tolist(), **s}
    return Plan(paths=np.concatenate([Q, P, quat], axis=1)[None], problem=prob, metrics=metrics, config=config)
