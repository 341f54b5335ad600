"""``build_problem(request) -> PlanProblem``: everything every robot needs, validated, then the
robot's pipeline adds its own options (``pipeline(robot).build``).

Defaults (:mod:`emmd_cli.defaults`) scale with the domain and never with the seed:
bandwidth ``auto`` is :func:`emmd_cli.initial.auto_bandwidth` of reference samples
(:func:`emmd_cli.sampling.reference`), the step bound 2 x bandwidth, the stand-off a
share of the mesh's extent, the bounds those of a box domain unless the spec gives
``robot.bounds``. Point robots with many samples plan on their compressed summary
(:func:`emmd_cli.compress.compress`) unless the request says ``compress=False``.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace

import numpy as np

from emmd_cli import defaults
from emmd_cli.compress import compress
from emmd_cli.domains.load import load_input
from emmd_cli.errors import InputError, positive
from emmd_cli.exchange.readers import load_trajectory
from emmd_cli.geometry import gimbal
from emmd_cli.geometry.lie import matrix_from_quat
from emmd_cli.geometry.airspace import from_spec
from emmd_cli.initial import auto_bandwidth, moment_bandwidth
from emmd_cli.pipelines import PIPELINES, pipeline
from emmd_cli.pipelines.sorties import check_home, transits_of
from emmd_cli.pipelines.types import CAMERA_REACH, PlanProblem, PlanRequest, reach_of
from emmd_cli.robots.panda import Q_MAX, Q_MIN, V_MAX
from emmd_cli.solver.settings import SolverSettings
from emmd_cli.solver.restarts import default_restarts
from emmd_cli.sampling import REFERENCE_SEED, build_samples, reference
from emmd_cli.spec import load_spec


EXTENTS = (1e-100, 1e100)    # domain extents (and coordinate magnitudes) emmd plans on
BANDWIDTH_RANGE = (1e-9, 1e6)  # a bandwidth relative to the extent
STEP_CAP = 1e6                 # step bounds above this x the extent are this
BYTES_PER_STATE = 8 * 400      # working memory per state coordinate (solver vectors, line searches, restarts)
BYTES_PER_SAMPLE = 8 * 60      # and per sample coordinate (copies, blocks, dense clearance samples)


def check_scale(samples) -> float:
    """The domain's extent, or InputError where coordinates are too small or large to plan on."""
    pts = samples.domain.mesh[0] if samples.domain.mesh is not None else samples.targets
    extent = samples.domain.extent
    size = float(np.max(np.abs(pts)))
    if not (np.isfinite(extent) and np.isfinite(size)):
        raise InputError("the coordinates overflow (over 1e308 after the stand-off): rescale the input")
    if extent <= 0:
        raise InputError("all samples are at the same point: there is nothing to cover")
    if extent < EXTENTS[0] or max(extent, size) > EXTENTS[1]:
        raise InputError(f"the domain spans {extent:.3g} with coordinates up to {size:.3g}; emmd plans extents "
                         f"and coordinates between {EXTENTS[0]:g} and {EXTENTS[1]:g}: rescale the input")
    return extent


def check_memory(horizon: int, agents: int, samples: int, dim: int) -> None:
    """Refuse a problem whose working memory would exceed the memory available now."""
    need = BYTES_PER_STATE * horizon * agents * dim + BYTES_PER_SAMPLE * samples * dim
    try:
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # not on Linux: trust the request
        return
    if need > available:
        raise InputError(f"the problem needs about {need / 2**30:.3g} GiB of memory ({agents} x {horizon} steps, "
                         f"{samples} samples) and {available / 2**30:.3g} GiB is available: lower --horizon, "
                         "--agents or --samples")


def _zone_mesh(path: str) -> tuple[np.ndarray, np.ndarray]:
    """A keep-out zone's mesh, loaded and repaired as an input mesh is (InputError if it is not one)."""
    dom = load_input(path, 1, np.random.default_rng(0))
    if dom.mesh is None:
        raise InputError(f"{path}: a keep_out mesh must be a surface mesh with faces")
    return dom.mesh


def exclude(samples, airspace):
    """The samples with zero weight where the airspace forbids them (inside a keep-out zone, outside the
    fence), and how many those are; InputError when none is left."""
    allowed = airspace.allowed(samples.targets)
    if not np.any(allowed & (samples.weights > 0)):
        raise InputError("the keep-out zones and the geofence exclude every sample: nothing is left to cover")

    def masked(w):
        w = np.where(allowed, w, 0.0)
        return w / w.sum() if w.sum() > 0 else np.where(allowed, 1.0, 0.0) / allowed.sum()

    at, rv = samples.weights_at, samples.reveals  # a world that changes is kept out of the zones as well
    return replace(samples, weights=masked(samples.weights),
                   weights_at=None if at is None else (lambda t: masked(at(t))),
                   reveals=None if rv is None else replace(rv, weights=lambda t, known: masked(rv.weights(t, known)))
                   ), int(np.sum(~allowed))


def build_problem(req: PlanRequest) -> PlanProblem:
    """Load and validate everything; InputError for any bad input."""
    spec = load_spec(req.spec)
    horizon = positive("horizon", req.horizon, True) or spec.horizon or defaults.HORIZON
    if horizon < 2:
        raise InputError("horizon must be at least 2")
    agents = positive("agents", req.agents, True) or spec.robot.agents or 1
    flown, last_velocity = _flown(req, agents)
    if flown is not None:  # the plan holds the last flown state fixed, then the horizon's new steps
        horizon += 1
    seed = req.seed if req.seed is not None else (spec.sampling.seed or 0)
    if req.robot not in PIPELINES:
        raise InputError(f"robot '{req.robot}' is not available (available: {', '.join(PIPELINES)})")
    pipeline(req.robot).check_request(req, agents)
    dynamics = req.dynamics or spec.robot.dynamics
    if req.robot != "point" and dynamics not in (None, "kinematic"):
        raise InputError(f"--dynamics {dynamics} is for the point robot, not --robot {req.robot}")
    check_memory(horizon, agents, req.samples or spec.sampling.count or defaults.SAMPLES, 3)
    t0 = time.perf_counter()
    samples = build_samples(req, spec, np.random.default_rng(seed))
    extent = check_scale(samples)
    airspace = from_spec(spec, samples.domain.dim, _zone_mesh)
    excluded = 0
    if airspace is not None:
        samples, excluded = exclude(samples, airspace)
    t_load = time.perf_counter()
    check_memory(horizon, agents, len(samples.targets), samples.domain.dim)
    history = None
    if flown is not None:
        width = samples.domain.dim + (4 if req.robot in CAMERA_FLOWN else 0)  # poses: x, y, z, qw, qx, qy, qz
        if req.robot != "panda" and flown.shape[1] != width:
            raise InputError(f"--flown: the flown trajectory is {flown.shape[1] - width + samples.domain.dim}-D but "
                             f"the domain is {samples.domain.dim}-D")
        history = flown[:-1, -7:] if req.robot == "panda" else flown[:-1]  # a Panda's: its camera poses
    # a resumed plan's automatic bandwidth is that of its new steps: planned at the bandwidth of the whole
    # average, its landscape holds poorer optima (benchmarks/online.py: 1.2-1.9 x the MMD^2 on the bunny)
    sigma = _bandwidth(req, spec, samples, extent, agents * horizon)
    step = positive("max-step", req.max_step) or spec.robot.max_step or defaults.STEP_FACTOR * sigma
    step = min(step, STEP_CAP * extent)  # a longer step bound binds nothing (and would overflow when squared)
    compressed = (compress(samples.targets, samples.weights, sigma)
                  if req.compress and req.robot == "point" and samples.weights_at is None else None)
    if samples.weights_at is not None and req.robot == "panda":
        raise InputError("a moving utility (a gaussian with path and speed) is planned for the point robot, the "
                         "drone and the multirotor; not yet for the Panda")
    kernel_count = len(samples.targets) if compressed is None else len(compressed.points)
    problem = PlanProblem(robot=req.robot, samples=samples, sigma=float(sigma), step=float(step), horizon=horizon,
                          agents=agents, solver=_settings(req, spec, seed, agents * horizon, kernel_count),
                          bounds=_bounds(spec, samples), compressed=compressed,
                          dt=float(positive("dt", req.dt) or spec.robot.dt or defaults.STEP_SECONDS),
                          airspace=airspace, samples_excluded=excluded, history=history)
    if flown is not None and spec.robot.start is not None:
        raise InputError("--flown continues from the last flown state: drop robot.start from the spec")
    problem = pipeline(req.robot).build(problem, spec, req)
    if flown is not None and req.robot == "panda":  # the last flown joint angles, moving as the log ended
        problem = replace(problem, panda=_resumed_arm(problem.panda, flown[-1, :7], last_velocity))
    elif flown is not None:  # the plan's fixed start: the last flown state (a camera's position and rotation)
        _check_resumed_start(problem, flown[-1, :samples.domain.dim], req.flown)
        problem = replace(problem, start=flown[-1:, :samples.domain.dim].copy())
        if req.robot == "drone":
            problem = replace(problem, camera=replace(problem.camera, start_rotation=matrix_from_quat(flown[-1, 3:])))
        elif req.robot == "multirotor":
            velocity = np.zeros(3) if last_velocity is None else last_velocity  # it resumes at the log's velocity
            problem = replace(problem, gimbal=_resumed_gimbal(problem.gimbal, flown[-1, 3:], velocity))
    problem = replace(problem, sorties=_sorties(req, problem))
    return replace(problem, seconds={"load": t_load - t0, "prepare": time.perf_counter() - t_load})


def _bandwidth(req: PlanRequest, spec, samples, extent: float, n: int) -> float:
    """The bandwidth asked for, or the auto / moment-matched one from reference samples (the same for
    every seed), checked against the domain's extent."""
    bw = req.bandwidth if req.bandwidth is not None else spec.bandwidth
    if bw is None or bw in ("auto", "moments"):
        ref_targets, ref_weights = reference(samples, spec, len(samples.targets))
        if bw == "moments":
            dim = 2 if samples.domain.mesh is not None else samples.domain.dim  # a surface is 2-D
            sigma = moment_bandwidth(ref_targets, ref_weights, n, dim)
        else:
            sigma = auto_bandwidth(ref_targets, ref_weights, n, np.random.default_rng(REFERENCE_SEED))
        if not (np.isfinite(sigma) and sigma > BANDWIDTH_RANGE[0] * extent):
            raise InputError(f"the {'moment-matched' if bw == 'moments' else 'automatic'} bandwidth is "
                             f"{sigma:.3g}: the samples have (almost) no spread for {n} points; give --bandwidth")
        return float(sigma)
    sigma = float(positive("bandwidth", float(bw)))
    if not BANDWIDTH_RANGE[0] * extent <= sigma <= BANDWIDTH_RANGE[1] * extent:
        raise InputError(f"bandwidth {sigma:g} is out of range for a domain of extent {extent:.3g} "
                         f"(from {BANDWIDTH_RANGE[0]:g} to {BANDWIDTH_RANGE[1]:g} times the extent)")
    return sigma


CAMERA_FLOWN = ("drone", "multirotor", "panda")  # camera robots --flown resumes (their history: camera poses)
MAX_FLOWN = 50_000  # flown states a plan resumes from (benchmarks: 200,000 took 85 s for T = 50)


def _check_resumed_start(problem: PlanProblem, p: np.ndarray, source: str) -> None:
    """Refuse, before any solving, a flown log whose last position ``p`` (d,) the plan cannot start from:
    outside the robot bounds (a camera robot: far outside its surface's reach) or inside a zone."""
    lo, hi = reach_of(problem, CAMERA_REACH)
    if np.any(p < lo) or np.any(p > hi):
        where = "the robot bounds" if problem.bounds is not None else "the domain's reach"
        raise InputError(f"--flown {source}: its last position {np.round(p, 6).tolist()} lies outside {where} "
                         f"({(np.round(lo, 6) + 0.0).tolist()} to {(np.round(hi, 6) + 0.0).tolist()}): a log in "
                         "another frame? (see --origin)")
    if problem.airspace is not None and not problem.airspace.allowed(p[None]).all():
        raise InputError(f"--flown {source}: its last position {np.round(p, 6).tolist()} lies in a keep-out zone "
                         "or outside the geofence")


def _flown(req: PlanRequest, agents: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The states (H, w) of the ``--flown`` trajectory (any trajectory emmd reads: a point robot's positions,
    a camera robot's poses x, y, z, qw, qx, qy, qz, a Panda's joint angles then its camera's pose) and its last
    velocity (length/s, when it has velocities; a Panda's joint velocities in rad/s, from its last step);
    (None, None) without one."""
    if req.flown is None:
        return None, None
    if req.robot not in ("point", *CAMERA_FLOWN) or agents != 1:
        raise InputError("--flown resumes one point robot, drone, multirotor or Panda so far (--agents 1)")
    if (req.dynamics or "kinematic") != "kinematic":
        raise InputError("--flown resumes the kinematic point robot so far (its velocity is not carried over)")
    if req.robot in CAMERA_FLOWN and req.kernel == "se3":
        raise InputError(f"--flown resumes a {req.robot} planned with the pose kernel (--kernel pose) so far")
    traj, _ = load_trajectory(req.flown, req.flown_frame, req.dt or 1.0)
    if traj.horizon > MAX_FLOWN:
        raise InputError(f"--flown {req.flown}: {traj.horizon} flown states, more than the {MAX_FLOWN} a plan resumes "
                         "from (each is a term of every evaluation); keep every k-th row, or resample a log with a "
                         "larger --dt")
    if traj.kind != req.robot or traj.agents != 1:
        raise InputError(f"--flown {req.flown}: a {req.robot}'s trajectory of one agent is needed, got "
                         f"{traj.agents} x {traj.kind}")
    states = np.asarray(traj.states[0], dtype=float)
    last = None if traj.velocities is None else np.asarray(traj.velocities[0, -1], dtype=float)
    if traj.kind == "panda":
        last = (states[-1, :7] - states[-2, :7]) / traj.dt if len(states) > 1 else np.zeros(7)
    return states, last


def _resumed_arm(arm, q: np.ndarray, velocity: np.ndarray):
    """The arm's options resuming at the last flown joint angles q (7,) (inside the joint limits) moving at the
    log's last joint velocities (rad/s, within the limits): ``joint_before`` one plan step behind at that
    velocity, so the plan's first acceleration is bounded across the seam."""
    if np.any(q < Q_MIN - 1e-9) or np.any(q > Q_MAX + 1e-9):
        raise InputError(f"--flown: the last flown joint angles {np.round(q, 4).tolist()} are outside the Panda's "
                         "joint limits")
    ratio = float(np.max(np.abs(velocity) / V_MAX))
    if ratio > 1 + 1e-6:
        raise InputError(f"--flown: the log's last step moves a joint at {ratio:.3g} x its velocity limit")
    return replace(arm, joint_start=q.copy(), joint_before=q - velocity * arm.dt)


def _resumed_gimbal(g, q: np.ndarray, velocity: np.ndarray):
    """The gimbal options with the start angles of the last flown camera rotation (unit quaternion q) and the
    last flown velocity (length/s), which must be within the speed and climb bounds."""
    horizontal, climb = float(np.linalg.norm(velocity[:2])), abs(float(velocity[2]))
    if horizontal > g.max_speed * (1 + 1e-9) or climb > g.max_climb_rate * (1 + 1e-9):
        raise InputError(f"--flown: the log ends at {horizontal:.4g} per second horizontally and {climb:.4g} "
                         f"climbing, beyond --max-speed {g.max_speed:.4g} or --max-climb-rate {g.max_climb_rate:.4g}")
    R = matrix_from_quat(q)
    yaw = float(np.arctan2(R[0, 0], -R[1, 0]))  # from the level x axis (sin yaw, -cos yaw, 0): any pitch
    pitch = float(gimbal.yaw_pitch(R[:, 2])[1])
    lo, hi = g.pitch_range
    if not lo - 1e-9 <= pitch <= hi + 1e-9:
        raise InputError(f"--flown: the last camera pitch {np.degrees(pitch):.4g} degrees is outside the gimbal's "
                         f"range {np.degrees(lo):g} to {np.degrees(hi):g}")
    moving = tuple(float(v) for v in velocity) if np.any(velocity) else None
    return replace(g, start_angles=(yaw, float(np.clip(pitch, lo, hi))), start_velocity=moving)


def _sorties(req: PlanRequest, problem: PlanProblem):
    """(budget seconds, home) when --max-flight-time and --home are given (both or neither), else None."""
    if req.max_flight_time is None and req.home is None:
        return None
    if req.max_flight_time is None or req.home is None:
        raise InputError("sorties need both --max-flight-time S and --home X,Y[,Z]")
    budget = positive("max-flight-time", req.max_flight_time)
    if problem.robot == "panda" or problem.agents != 1:
        raise InputError("sorties are for one flying or driving vehicle (not a Panda, one agent)")
    home = np.asarray(req.home, dtype=float)
    check_home(home, problem.domain.dim, transits_of(problem, home))  # before any solving
    return float(budget), home


def _bounds(spec, samples):
    """The spec's robot.bounds, else those of a box domain (None for other domains)."""
    if spec.robot.bounds is None:
        return samples.domain.bounds
    lo, hi = np.asarray(spec.robot.bounds.lo, float), np.asarray(spec.robot.bounds.hi, float)
    if lo.size != samples.domain.dim:
        raise InputError(f"robot.bounds: expected {samples.domain.dim} coordinates, got {lo.size}")
    return lo, hi


def _settings(req: PlanRequest, spec, seed: int, n: int, kernel_count: int) -> SolverSettings:
    """The solver's settings from the request, the spec and the defaults (the time limit by problem size)."""
    camera = req.robot in defaults.CAMERA_ROBOTS
    max_iter = (positive("max-iter", req.max_iter, True) or spec.solver.max_iter
                or (defaults.MAX_ITER_CAMERA if camera else defaults.MAX_ITER))
    return SolverSettings(
        max_iter=max_iter,
        time_limit=(positive("time-limit", req.time_limit) or min(defaults.TIME_LIMIT_MAX, defaults.TIME_LIMIT_BASE
                    + defaults.TIME_LIMIT_PER_PAIR * max_iter * (n * n + n * kernel_count))),
        tol=spec.solver.tol or defaults.TOL,
        smoothness=spec.solver.smoothness if spec.solver.smoothness is not None else defaults.SMOOTHNESS,
        beta=spec.solver.beta or defaults.BETA, schedule=bool(spec.solver.schedule), seed=seed,
        restarts=(positive("restarts", req.restarts, True) or spec.solver.restarts
                  or default_restarts(n * kernel_count)),
        workers=positive("workers", req.workers, True) or spec.solver.workers or defaults.WORKERS,
        rtol=spec.solver.rtol if spec.solver.rtol is not None else defaults.RTOL)
