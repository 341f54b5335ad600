"""``emmd evaluate``: metrics of a trajectory file against samples (a file, or INPUT sampled as plan does).

Point trajectories get :func:`emmd_cli.metrics.trajectory_metrics` (against the samples compressed
as ``emmd plan`` compresses them, 50,000 or more: MMD^2 with its reported bound); camera trajectories
(drone, panda) the camera scores of :func:`camera_evaluation`, and a panda's joints
their limit margin. Every trajectory gets :func:`motion_report` (time, speed, acceleration, keep-out).
"""

from __future__ import annotations

import numpy as np

from emmd_cli import defaults

from emmd_cli.geometry import gimbal, polyline
from emmd_cli.geometry.zones import lowest_on_segments
from emmd_cli.geometry.airspace import from_spec
from emmd_cli.compress import compress
from emmd_cli.errors import InputError
from emmd_cli.initial import auto_bandwidth
from emmd_cli.exchange.readers import load_trajectory
from emmd_cli.geometry.lie import so3_log
from emmd_cli.metrics import max_step, trajectory_metrics
from emmd_cli.geometry.sensor import DEFAULT_RANGE_FACTOR, camera_metrics
from emmd_cli.objective import PoseEMMD
from emmd_cli.pipelines.point import airspace_metrics
from emmd_cli.pipelines.types import PlanRequest
from emmd_cli.geometry.proximity import MeshQuery
from emmd_cli.solver.verdict import check_clearance
from emmd_cli.robots.panda import Q_MAX, Q_MIN
from emmd_cli.pipelines.problem import check_memory
from emmd_cli.sampling import SampleSet, build_samples
from emmd_cli.spec import load_spec
from emmd_cli.trajectory import Trajectory


def evaluate_trajectory(trajectory: str, input: str | None = None, samples_file: str | None = None,
                        spec: str | None = None, count: int | None = None, standoff: float | None = None,
                        bandwidth: float | None = None, radius: float | None = None,
                        seed: int | None = None, occlusion: bool = True, georef=None) -> dict:
    """Metrics dict (see :mod:`emmd_cli.metrics`) plus the bandwidth and sample count used; ``occlusion``
    (camera trajectories on a mesh) lets the mesh hide what lies behind it.
    ``trajectory`` ``-`` reads a trajectory CSV from standard input."""
    traj, stored_bw = load_trajectory(trajectory, georef)
    robot = traj.kind
    A, T, d = traj.states.shape
    check_memory(T, A, count or defaults.SAMPLES, d)  # before any sample is drawn
    if samples_file is not None:
        ss = build_samples(PlanRequest(input=samples_file, standoff=None if traj.is_camera else 0.0, robot=robot))
    else:
        ss = build_samples(PlanRequest(input=input, spec=spec, samples=count, standoff=standoff, seed=seed,
                                       robot=robot))
    sigma = bandwidth or stored_bw
    motion = motion_report(traj, load_spec(spec))
    if traj.is_camera:
        m = camera_evaluation(traj, ss, sigma, occlusion)
        if traj.kind == "panda":
            Q = traj.joints[0]
            m["joint_limit_margin"] = float(min(np.min(Q - Q_MIN), np.min(Q_MAX - Q)))
        m["max_turn_rate"] = m["max_turn"] / traj.dt
        return {**m, **motion}
    paths = traj.states
    if ss.targets.shape[1] != paths.shape[2]:
        raise InputError(f"the trajectory is {paths.shape[2]}-D but the samples are {ss.targets.shape[1]}-D")
    if sigma is None:
        sigma = auto_bandwidth(ss.targets, ss.weights, paths.shape[0] * paths.shape[1], np.random.default_rng(0))
    m = trajectory_metrics(ss.targets, ss.weights, paths, sigma, radius,
                           compressed=compress(ss.targets, ss.weights, sigma))  # as plan does: no O(M^2) sums
    m.update({"bandwidth": float(sigma), "samples": int(len(ss.targets)),
              "horizon": traj.horizon, "agents": traj.agents, "robot": traj.kind, **motion})
    return m


def motion_report(traj: Trajectory, spec) -> dict:
    """Time and motion of any trajectory from its states alone, each with the spec's bound when it gives
    one: dt (from the ``t`` column), duration, the largest speed |dx| / dt and acceleration |d^2 x| / dt^2;
    in 3-D the largest climb rate; in 2-D the largest turn rate (heading change between segments / dt) and
    the least turning radius (circumradius of consecutive waypoints); for cameras the gimbal pitch range
    (the optical axis's elevation), the largest yaw rate (its heading's change / dt) and camera roll
    (:func:`emmd_cli.geometry.gimbal.roll`); against the spec's keep-out zones and fence, the smallest room
    along every segment, the nearest approach to each zone and to the fence (negative: inside a zone or
    outside the fence), and how many segments enter a zone or leave the fence (decided exactly)."""
    P, dt, r = traj.positions, traj.dt, spec.robot
    A, T, d = P.shape
    D = np.diff(P, axis=1)
    out = {"dt": dt, "duration_s": (T - 1) * dt,
           "max_speed": float(np.max(np.linalg.norm(D, axis=2), initial=0.0) / dt),
           "max_accel": float(np.max(np.linalg.norm(np.diff(P, n=2, axis=1), axis=2), initial=0.0) / dt ** 2)}
    if d == 3 and T > 1:
        out["max_climb_rate"] = float(np.max(np.abs(D[..., 2])) / dt)
    if d == 2 and T > 2 and not traj.is_camera:
        out.update(turn_report(P, dt))
    if traj.is_camera and T > 0:
        R = traj.rotations()
        yaw, pitch = gimbal.yaw_pitch(R[..., 2])
        out["gimbal_pitch_range"] = [float(pitch.min()), float(pitch.max())]
        out["max_yaw_rate"] = float(np.max(np.abs(gimbal.wrap(np.diff(yaw, axis=1))), initial=0.0) / dt)
        out["max_roll"] = float(np.max(np.abs(gimbal.roll(R))))
    for key in ("max_speed", "max_accel", "max_climb_rate", "max_turn_rate", "min_turn_radius", "max_yaw_rate"):
        if key in out and getattr(r, key) is not None:
            out[f"{key}_bound"] = float(getattr(r, key))
    if "gimbal_pitch_range" in out and r.gimbal_pitch is not None:
        out["gimbal_pitch_bounds"] = [float(np.radians(a)) for a in r.gimbal_pitch]
    space = from_spec(spec, d)
    if space is not None and T > 1:
        A_, B_ = P[:, :-1].reshape(-1, d), P[:, 1:].reshape(-1, d)
        out.update(airspace_metrics(space, P))
        out["nearest_approach"] = {name: float(lowest_on_segments(signed, A_, B_)[0].min())
                                   for name, signed in space.parts()}
        out["breaches"] = {name: int(hit.sum()) for name, hit in space.breaches(A_, B_)}
    return out


def turn_report(P: np.ndarray, dt: float) -> dict:
    """Planar paths (A, T, 2): the largest heading change between consecutive segments per second (radians;
    zero-length segments skipped) and the least circumradius of three consecutive waypoints (a length;
    inf on straight stretches)."""
    rates, radii = [0.0], [np.inf]
    for X in P:
        D = np.diff(X, axis=0)
        keep = np.linalg.norm(D, axis=1) > 0
        X, D = X[np.concatenate([[True], keep])], D[keep]
        if len(D) < 2:
            continue
        th = np.arctan2(D[:, 1], D[:, 0])
        rates.append(float(np.max(np.abs(gimbal.wrap(np.diff(th))))) / dt)
        a, b, c = (np.linalg.norm(X[2:] - X[1:-1], axis=1), np.linalg.norm(X[2:] - X[:-2], axis=1),
                   np.linalg.norm(X[1:-1] - X[:-2], axis=1))
        cross = np.abs(D[:-1, 0] * D[1:, 1] - D[:-1, 1] * D[1:, 0])  # twice the triangle's area
        with np.errstate(divide="ignore"):
            radii.append(float(np.min(np.where(cross > 0, a * b * c / (2.0 * cross), np.inf))))
    return {"max_turn_rate": max(rates), "min_turn_radius": min(radii)}


def camera_evaluation(traj: Trajectory, ss: SampleSet, sigma: float | None, occlusion: bool = True) -> dict:
    """Camera trajectories: seen share of the surface (sensor model of :mod:`emmd_cli.metrics`; with
    ``occlusion`` and a mesh the surface hides itself, and the ``*_unoccluded`` shares ignore that),
    pose-kernel MMD^2 against the target poses, length, largest step and turn, clearance."""
    dom = ss.domain
    if dom.normals is None or dom.dim != 3 or ss.standoff <= 0:
        raise InputError("camera poses are scored against a 3-D surface with normals and a positive stand-off")
    if traj.agents != 1:
        raise InputError("camera trajectories have one agent")
    P, R = traj.positions[0], traj.rotations()[0]
    if sigma is None:
        sigma = auto_bandwidth(ss.targets, ss.weights, len(P), np.random.default_rng(0))
    obj = PoseEMMD(ss.targets, -dom.normals, ss.weights, sigma, defaults.ROTATION_BANDWIDTH)
    m = camera_metrics(dom.surface, dom.normals, ss.weights, P, R[:, :, 2], DEFAULT_RANGE_FACTOR * ss.standoff,
                       mesh=dom.mesh if occlusion else None)
    turns = np.linalg.norm(so3_log(np.einsum("tji,tjk->tik", R[:-1], R[1:])), axis=1) if len(P) > 1 else [0.0]
    m.update({
        "mmd2": float(obj.mmd2_poses(P, R)), "coverage": m["seen_area_share"], "length": polyline.length(P),
        "max_step": max_step(P[None]),
        "max_turn": float(np.max(turns)), "bandwidth": float(sigma),
        "rotation_bandwidth": defaults.ROTATION_BANDWIDTH, "standoff": ss.standoff, "samples": int(len(ss.targets)),
        "horizon": traj.horizon, "agents": 1, "robot": traj.kind,
    })
    if dom.mesh is not None:  # over waypoints and whole segments, negative for a camera inside the body
        m["min_clearance"] = float(check_clearance(P, MeshQuery(*dom.mesh), 1.0)[1])
    return m
