"""``emmd evaluate``: metrics of a trajectory file against samples (a file, or INPUT sampled as plan does)."""

from __future__ import annotations

import numpy as np

from emmd_cli.errors import InputError


def evaluate_trajectory(trajectory: str, input: str | None = None, samples_file: str | None = None,
                        spec: str | None = None, count: int | None = None, standoff: float | None = None,
                        bandwidth: float | None = None, radius: float | None = None,
                        seed: int | None = None) -> dict:
    """Metrics dict (see :mod:`emmd_cli.metrics`) plus the bandwidth and sample count used."""
    from emmd_cli.initial import auto_bandwidth
    from emmd_cli.io import read_trajectory
    from emmd_cli.metrics import trajectory_metrics
    from emmd_cli.planner import PlanRequest, build_samples

    paths, stored_bw = read_trajectory(trajectory)
    poses = paths.shape[2] == 7
    robot = "drone" if poses else "point"
    if samples_file is not None:
        ss = build_samples(PlanRequest(input=samples_file, standoff=None if poses else 0.0, robot=robot))
    else:
        ss = build_samples(PlanRequest(input=input, spec=spec, samples=count, standoff=standoff, seed=seed,
                                       robot=robot))
    if poses:
        return camera_evaluation(paths, ss, bandwidth or stored_bw)
    if ss.targets.shape[1] != paths.shape[2]:
        raise InputError(f"the trajectory is {paths.shape[2]}-D but the samples are {ss.targets.shape[1]}-D")
    sigma = bandwidth or stored_bw
    if sigma is None:
        sigma = auto_bandwidth(ss.targets, ss.weights, paths.shape[0] * paths.shape[1], np.random.default_rng(0))
    m = trajectory_metrics(ss.targets, ss.weights, paths, sigma, radius)
    m.update({"bandwidth": float(sigma), "samples": int(len(ss.targets)),
              "horizon": int(paths.shape[1]), "agents": int(paths.shape[0])})
    return m


def camera_evaluation(paths: np.ndarray, ss, sigma: float | None) -> dict:
    """Drone trajectories: seen share of the surface (sensor model of :mod:`emmd_cli.metrics`),
    pose-kernel MMD^2 against the target poses, length, largest step and turn, clearance."""
    from emmd_cli.initial import auto_bandwidth
    from emmd_cli.lie import matrix_from_quat, so3_log
    from emmd_cli.metrics import DEFAULT_RANGE_FACTOR, camera_metrics, path_length
    from emmd_cli.objective import PoseEMMD
    from emmd_cli.planner import DEFAULT_ROTATION_BANDWIDTH
    from emmd_cli.proximity import point_mesh_distance

    dom = ss.domain
    if dom.normals is None or dom.dim != 3 or ss.standoff <= 0:
        raise InputError("camera poses are scored against a 3-D surface with normals and a positive stand-off")
    if paths.shape[0] != 1:
        raise InputError("camera trajectories have one agent")
    P, R = paths[0, :, :3], matrix_from_quat(paths[0, :, 3:])
    if sigma is None:
        sigma = auto_bandwidth(ss.targets, ss.weights, len(P), np.random.default_rng(0))
    obj = PoseEMMD(ss.targets, -dom.normals, ss.weights, sigma, DEFAULT_ROTATION_BANDWIDTH)
    m = camera_metrics(dom.surface, dom.normals, ss.weights, P, R[:, :, 2], DEFAULT_RANGE_FACTOR * ss.standoff)
    turns = np.linalg.norm(so3_log(np.einsum("tji,tjk->tik", R[:-1], R[1:])), axis=1) if len(P) > 1 else [0.0]
    m.update({
        "mmd2": float(obj.mmd2(P, R[:, :, 2])), "coverage": m["seen_area_share"], "length": path_length(P[None]),
        "max_step": float(np.max(np.linalg.norm(np.diff(P, axis=0), axis=1))) if len(P) > 1 else 0.0,
        "max_turn": float(np.max(turns)), "bandwidth": float(sigma), "rotation_bandwidth": DEFAULT_ROTATION_BANDWIDTH,
        "standoff": ss.standoff, "samples": int(len(ss.targets)), "horizon": int(len(P)), "agents": 1,
    })
    if dom.mesh is not None:
        m["min_clearance"] = float(point_mesh_distance(P, *dom.mesh).min())
    return m
