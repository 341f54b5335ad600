"""The set-up shared by camera robots (drone, panda): targets, clearance surface, kernels, scores.

Target poses: surface sample s with outward normal n and stand-off d gives the
position s + d n and the viewing direction -n. The solver works in internal units
((x - centre) / sigma_p, centre the targets' mean), so plans do not depend on the
units of the mesh. Targets that sit closer than the clearance to the surface
(concave corners, joints between bodies) get zero weight: no camera may go there.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from itertools import combinations

import numpy as np
from scipy.ndimage import uniform_filter1d

from emmd_cli import defaults

from emmd_cli.geometry import lie
from emmd_cli.geometry.clearance import ExactSurface, SurfaceDistance, clearance_points
from emmd_cli.geometry.roadmap import Roadmap
from emmd_cli.errors import SMALLEST_LENGTH, InputError, length_in_range, positive
from emmd_cli.geometry import detour, polyline
from emmd_cli.geometry.sensor import DEFAULT_RANGE_FACTOR, camera_visibility, seen_shares, sensor_model
from emmd_cli.metrics import max_step
from emmd_cli.objective import SE3EMMD, PoseEMMD, TimeVaryingEMMD, windowed_mmd2
from emmd_cli.pipelines.point import (airspace_metrics, binned_history, drawn_in_time, per_agent, start_time,
                                     time_bins, uncovered, with_history)
from emmd_cli.pipelines.types import CAMERA_REACH, CameraOptions, PlanProblem, PlanRequest, reach_of
from emmd_cli.geometry.proximity import MeshQuery, SampleQuery
from emmd_cli.geometry.viewpoints import Viewpoints, viewpoints
from emmd_cli.geometry.visibility import as_occluder
from emmd_cli.initial import initial_paths, roadmap_paths
from emmd_cli.robots.room import BARRIER_DEPTH, room_on_segments
from emmd_cli.solver.verdict import Verdict, check_airspace, check_clearance, check_finite, judge

CLEARANCE_SAMPLES = 20_000  # dense surface samples (at least) for the clearance k-d tree
DENSE_SEED = 2              # their seed: the same surface for every --seed
SMALLEST_TURN = 1e-9        # radians per step: a smaller turn bound is refused
ROTATION_BANDWIDTH_RANGE = (1e-4, 1e2)  # radians: the pose kernel divides by its square
CHORD_CHECKS = 8            # an initial chord is checked for clearance at every eighth of its length
SMOOTH_STEPS = 9            # a moving world's initial path: drawn targets averaged over this many steps


def check_request(req: PlanRequest, agents: int) -> None:
    """What a camera robot needs of the request before anything is loaded (any number of agents: a fleet
    shares one time average)."""
    if req.kernel not in defaults.KERNELS:
        raise InputError(f"--kernel {req.kernel} is not available (available: {', '.join(defaults.KERNELS)})")
    if req.standoff is not None and req.standoff <= 0:
        raise InputError(f"a camera robot needs a positive --standoff (cameras look at the surface from it), "
                         f"got {req.standoff}")


def options(problem: PlanProblem, spec, req: PlanRequest, start_rotation: np.ndarray | None = None,
            turns: bool = True) -> CameraOptions:
    """Kernel, turn bound (``turns``: a robot that bounds its turn per step), clearance (default half the
    stand-off, below it) and rotation bandwidth."""
    dom = problem.domain
    if dom.dim != 3 or dom.normals is None:
        raise InputError(f"--robot {req.robot} needs a 3-D surface with normals (a mesh, or samples with nx,ny,nz)")
    if problem.standoff <= 0:
        raise InputError(f"--robot {req.robot} needs a positive stand-off (sampling.standoff or --standoff)")
    turn = positive("max-turn", req.max_turn) or spec.robot.max_turn or defaults.MAX_TURN
    if not turns and (req.max_turn is not None or spec.robot.max_turn is not None):
        raise InputError(f"--robot {req.robot} has no --max-turn: it turns by its yaw and pitch rates "
                         "(--max-yaw-rate, --max-pitch-rate, radians per second)")
    if not SMALLEST_TURN <= turn <= np.pi:
        raise InputError(f"--max-turn {turn:g} is out of range: a turn per step is an angle from {SMALLEST_TURN:g} "
                         "to pi radians")
    sigma_r = float(spec.rotation_bandwidth or defaults.ROTATION_BANDWIDTH)
    if not ROTATION_BANDWIDTH_RANGE[0] <= sigma_r <= ROTATION_BANDWIDTH_RANGE[1]:
        raise InputError(f"rotation_bandwidth {sigma_r:g} is out of range: give an angle from "
                         f"{ROTATION_BANDWIDTH_RANGE[0]:g} to {ROTATION_BANDWIDTH_RANGE[1]:g} radians")
    sigma_roll = req.sigma_roll
    if sigma_roll is not None:
        if req.kernel != "se3":
            raise InputError("--sigma-roll is the roll bandwidth of the SE(3) kernel: give --kernel se3 too")
        if not (np.isfinite(sigma_roll) and ROTATION_BANDWIDTH_RANGE[0] <= sigma_roll <= ROTATION_BANDWIDTH_RANGE[1]):
            raise InputError(f"--sigma-roll {sigma_roll:g} is out of range: give an angle from "
                             f"{ROTATION_BANDWIDTH_RANGE[0]:g} to {ROTATION_BANDWIDTH_RANGE[1]:g} radians")
    if problem.step < SMALLEST_LENGTH * dom.extent:
        length_in_range("max-step", problem.step, dom.extent)
    clearance = req.clearance if req.clearance is not None else spec.robot.clearance
    if clearance is not None and (not np.isfinite(clearance) or clearance < 0):
        raise InputError(f"clearance must be zero or positive, got {clearance}")
    clearance = float(defaults.CLEARANCE_FRACTION * problem.standoff if clearance is None else clearance)
    if 0 < clearance < SMALLEST_LENGTH * dom.extent:
        length_in_range("clearance", clearance, dom.extent)
    if clearance >= problem.standoff:
        raise InputError(f"clearance {clearance:g} must be below the stand-off {problem.standoff:g} "
                         "(targets sit at the stand-off)")
    separation = None
    if problem.agents > 1:  # a fleet: the least distance of two agents at the same time
        separation = req.min_separation if req.min_separation is not None else spec.robot.min_separation
        if separation is not None and not (np.isfinite(separation) and separation >= 0):
            raise InputError(f"--min-separation must be a length of 0 or more, got {separation}")
        separation = float(clearance if separation is None else separation)
        fleet_fits(problem, separation)
    return CameraOptions(kernel=req.kernel, turn=float(turn) if turns else None, clearance=clearance, sigma_r=sigma_r,
                         start_rotation=start_rotation, sigma_roll=None if sigma_roll is None else float(sigma_roll),
                         min_separation=separation)


def fleet_fits(problem: PlanProblem, separation: float) -> None:
    """Refuse, before any solving, a separation (a length) that the fleet's agents cannot keep at once in the
    space they fly in (the geofence's box, else the domain's reach, :func:`reach_of`): two agents need it within
    the box's diagonal, and A agents need A balls of diameter ``separation`` inside the box grown by half of it
    (a packing bound, taken at density 1: it never refuses a fleet that fits)."""
    lo, hi = reach_of(problem, CAMERA_REACH)
    fence = problem.airspace.fence if problem.airspace is not None else None
    where = "the domain's reach"
    if fence is not None:
        lo, hi = lo.copy(), hi.copy()
        lo[:2], hi[:2] = fence.polygon.min(axis=0), fence.polygon.max(axis=0)
        if fence.z is not None:
            lo[2], hi[2] = fence.z
        where = "the geofence"
    side = hi - lo
    ball = np.pi / 6 * separation ** 3  # the volume of a ball of diameter ``separation``
    if separation > np.linalg.norm(side) or problem.agents * ball > np.prod(side + separation):
        raise InputError(f"--min-separation {separation:g}: {problem.agents} agents cannot keep it at once inside "
                         f"{where} (a box of {np.round(side, 4).tolist()})")


@dataclass(frozen=True)
class CameraFrame:
    """Camera robots in internal units ((x - centre) / scale, scale = sigma_p)."""

    centre: np.ndarray
    scale: float
    targets: np.ndarray        # (M, 3) target positions
    views: np.ndarray          # (M, 3) target viewing directions (-normals)
    surface: SurfaceDistance   # over dense surface samples
    clearance: float | None    # internal units, None when zero
    query: MeshQuery | SampleQuery  # exact geometry, domain units (the samples of a point cloud)

    def internal(self, X: np.ndarray) -> np.ndarray:
        return (X - self.centre) / self.scale

    def exact(self) -> ExactSurface:
        """The exact signed distance in internal units (for the restoration)."""
        return ExactSurface(self.query, self.centre, self.scale)

    def segment_u(self, P_internal: np.ndarray) -> np.ndarray:
        """Each segment's parameter of its point nearest the surface."""
        P = P_internal * self.scale + self.centre
        return self.query.segments(P[:-1], P[1:])[1]


def frame(problem: PlanProblem) -> CameraFrame:
    """The internal frame, the target views, the clearance surface (dense samples, the same for every
    seed) and the exact geometry."""
    dom = problem.domain
    if dom.draw is None:
        dense, dense_normals = dom.surface, problem.normals
    else:
        pts, nrm, _ = dom.draw(max(CLEARANCE_SAMPLES, len(dom.surface)), np.random.default_rng(DENSE_SEED))
        dense, dense_normals = pts, (-nrm if problem.samples.flipped else nrm)
    query = MeshQuery(*dom.mesh) if dom.mesh is not None else SampleQuery(dom.surface)
    query.closest(problem.targets[:1])  # build the trees now, before restarts share them

    centre, scale = problem.targets.mean(axis=0), problem.sigma
    c = problem.camera.clearance
    surface = (SurfaceDistance((dense - centre) / scale, dense_normals) if dom.mesh is None else
               SurfaceDistance.on_mesh(dense, dense_normals, query, centre, scale))
    surface.exact = ExactSurface(query, centre, scale)
    return CameraFrame(centre=centre, scale=scale, targets=(problem.targets - centre) / scale,
                       views=-problem.normals, surface=surface, clearance=c / scale if c > 0 else None, query=query)


def usable_weights(problem: PlanProblem, fr: CameraFrame, allowed: np.ndarray | None = None,
                   what: str = "target pose") -> np.ndarray:
    """The weights with zeros for the targets :func:`usable_targets` leaves out."""
    weights = np.where(usable_targets(problem, fr, allowed, what), problem.weights, 0.0)
    return weights / weights.sum()


def usable_targets(problem: PlanProblem, fr: CameraFrame, allowed: np.ndarray | None = None,
                   what: str = "target pose") -> np.ndarray:
    """Boolean (M,): the targets ``allowed`` and at least the clearance from the surface, outside every body
    (exact: triangles and winding numbers); InputError when none is."""
    usable = np.ones(len(fr.targets), dtype=bool) if allowed is None else allowed.copy()
    if fr.clearance is not None:
        usable &= fr.query.signed(problem.targets)[0] >= problem.camera.clearance * (1.0 + problem.solver.tol)
    if not usable.any():
        raise InputError(f"every {what} is closer than the clearance to the surface; lower --clearance")
    return usable


def check_start(problem: PlanProblem, fr: CameraFrame, position: np.ndarray, what: str) -> None:
    """A fixed start camera position must be outside every body, at least the clearance from the surface,
    outside the keep-out zones and inside the fence: otherwise no plan can be feasible (InputError, exit 2,
    before any solving)."""
    c = problem.camera.clearance
    d = float(fr.query.signed(np.reshape(position, (1, 3)))[0][0])
    if d < 0:
        raise InputError(f"{what} {np.round(position, 6).tolist()} is inside the body ({-d:.4g} from its surface); "
                         "no plan from it can be feasible")
    if d < c:
        raise InputError(f"{what} {np.round(position, 6).tolist()} is {d:.4g} from the surface, closer than the "
                         f"clearance {c:.4g}; lower --clearance or move the start")
    if problem.airspace is not None and not problem.airspace.allowed(np.reshape(position, (1, 3)))[0]:
        raise InputError(f"{what} {np.round(position, 6).tolist()} lies inside a keep-out zone or outside the geofence")


def objective(targets: np.ndarray, views: np.ndarray, weights: np.ndarray, sigma_p: float, cam: CameraOptions,
              time_limit: float | None = None):
    """The pose kernel's or the SE(3) kernel's E-MMD against target poses looking along ``views``; an
    evaluation longer than ``time_limit`` seconds raises :class:`emmd_cli.objective.EvaluationTooLong`."""
    if cam.kernel == "se3":
        return SE3EMMD(targets, lie.camera_rotation_looking(views), weights, sigma_p, cam.sigma_r, cam.sigma_roll,
                       time_limit=time_limit)
    return PoseEMMD(targets, views, weights, sigma_p, cam.sigma_r, time_limit=time_limit)


def verdict(problem: PlanProblem, fr: CameraFrame, P: np.ndarray, checks: list) -> Verdict:
    """The exact verdict of camera positions P (domain units): the robot's own ``checks``, the
    clearance at every waypoint and along every segment, and the keep-out zones and fence."""
    checks = [check_finite(P[None]), *checks]
    low = None
    if problem.camera.clearance > 0 and np.all(np.isfinite(P)):
        records, low = check_clearance(P, fr.query, problem.camera.clearance)
        checks.append(records)
    if problem.airspace is not None and np.all(np.isfinite(P)):
        checks.append(check_airspace(P, problem.airspace, problem.step))
    return judge(checks, problem.solver.tol, low)


@dataclass(frozen=True)
class Flight:
    """What a flying camera robot (drone, multirotor) plans against: the internal frame, the occlusion-aware
    viewpoints, their weights (zero for samples without one, normalized) and internal positions, every
    agent's checked start in internal units (A, 3) (or None) and the seconds the viewpoints took."""

    frame: CameraFrame
    seen_from: Viewpoints
    weights: np.ndarray
    targets: np.ndarray
    starts: np.ndarray | None
    seconds: float

    @property
    def start(self) -> np.ndarray | None:
        """The first agent's internal start (3,), or None."""
        return None if self.starts is None else self.starts[0]


def flight(problem: PlanProblem, pointable=None) -> Flight:
    """The frame, the viewpoints of every sample (:func:`emmd_cli.geometry.viewpoints.viewpoints`) admitted
    only outside the keep-out zones and inside the fence and, with ``pointable(views) -> bool``, along views
    the camera can point, and the checked start. InputError when no sample has a viewpoint."""
    fr = frame(problem)
    t0 = time.perf_counter()
    space = problem.airspace

    def admits(X, V):
        ok = np.ones(len(X), dtype=bool) if space is None else space.allowed(X)
        return ok if pointable is None else ok & pointable(V)

    seen_from = viewpoints(problem.domain.surface, problem.normals, problem.standoff, problem.camera.clearance,
                           fr.query, as_occluder(problem.domain.mesh), problem.solver.tol,
                           admits=None if space is None and pointable is None else admits)
    if not seen_from.usable.any():
        raise InputError("every target pose is closer than the clearance to the surface, hidden from its sample, "
                         "in a keep-out zone or outside the fence, or out of the gimbal's reach (no viewpoint at "
                         "the stand-off sees it); lower --clearance or --standoff")
    weights = np.where(seen_from.usable, problem.weights, 0.0)
    seconds = time.perf_counter() - t0
    starts = None
    if problem.start is not None:
        for a, position in enumerate(problem.start):
            check_start(problem, fr, position, "robot.start" if len(problem.start) == 1 else f"robot.start (agent {a})")
        starts = fr.internal(problem.start)
    return Flight(fr, seen_from, weights / weights.sum(), fr.internal(seen_from.targets), starts, seconds)


def check_apart(start: np.ndarray | None, separation: float | None) -> None:
    """A fleet's starts (A, 3) at least its min_separation apart (InputError: no plan from them is feasible)."""
    if start is None or not separation:
        return
    for a, b in combinations(range(len(start)), 2):
        gap = float(np.linalg.norm(start[a] - start[b]))
        if gap < separation:
            raise InputError(f"robot.start: agents {a} and {b} start {gap:.4g} apart, closer than --min-separation "
                             f"{separation:.4g}; no plan from there keeps them apart")


def fleet_starts(value, agents: int) -> np.ndarray | None:
    """A flying camera robot's start positions (A, 3) from robot.start (one x, y, z, or one row per agent of a
    fleet, each its own), or None."""
    start = per_agent(value, agents, 3, "start")
    if start is not None and agents > 1 and len({tuple(s) for s in start}) < agents:
        raise InputError("robot.start: agents of a fleet need starts of their own (give one row per agent)")
    return start


def history_goal(fr: CameraFrame, targets: np.ndarray, views: np.ndarray, weights: np.ndarray,
                 H: np.ndarray | None, n: int) -> tuple[np.ndarray, tuple]:
    """Initial-tour weights and the objective goal (targets, views, weights) for n new poses against target
    poses (internal positions ``targets``, ``views``, ``weights``) after the flown poses H (h, 7: x, y, z, qw,
    qx, qy, qz, domain units): H as fixed history in the pose kernel's time average (positions and views as
    targets of weight -1/n, :func:`emmd_cli.pipelines.point.with_history`), the tour where H left the targets
    uncovered; without H the targets' own."""
    if H is None or not len(H):
        return weights, (targets, views, weights)
    Hp = fr.internal(H[:, :3])
    W, p = with_history(targets, weights, Hp, n)
    views = np.vstack([views, lie.matrix_from_quat(H[:, 3:])[:, :, 2]])
    return uncovered(targets, weights, Hp, 1.0, n), (W, views, p)


def goal(problem: PlanProblem, fl: Flight, H: np.ndarray | None, t0: float | None = None) -> tuple[np.ndarray, object]:
    """A flight's initial-tour weights and its objective (internal units, bandwidth 1) for the problem's A T new
    poses after the flown poses H: :func:`target_goal` on its viewpoints."""
    return target_goal(problem, fl.frame, fl.targets, fl.seen_from.views, fl.weights, fl.seen_from.usable, H, t0)


def target_goal(problem: PlanProblem, fr: CameraFrame, targets: np.ndarray, views: np.ndarray, weights: np.ndarray,
                usable: np.ndarray, H: np.ndarray | None, t0: float | None = None,
                factor: float = 1.0) -> tuple[np.ndarray, object]:
    """Initial-tour weights and the objective (bandwidth ``factor`` in internal units) for the problem's A T new
    poses against target poses (internal ``targets``, ``views``, ``weights``; ``usable`` (M,) those a camera may
    take) after the flown poses H (:func:`history_goal`). With a moving utility (``problem.samples.weights_at``)
    each step is held against the usable targets' weights of its time (:class:`TimeVaryingEMMD`, bins of
    ``BIN_STEPS`` steps from ``t0`` seconds, by default the plan's first step's), H counted once in the time
    average, and the tour runs where the time-averaged utility is."""
    A, T, cam, limit = problem.agents, problem.horizon, problem.camera, problem.solver.time_limit
    tour, (W, V, p) = history_goal(fr, targets, views, weights, H, A * T)
    at = problem.samples.weights_at
    if at is None:
        return tour, objective(W, V, p, factor, cam, limit)
    t0 = start_time(problem) if t0 is None else t0
    bins, P = time_bins(lambda t: on_usable(at(t), usable), A, T, problem.dt, t0)
    if H is not None and len(H):
        _, P = binned_history(targets, P, fr.internal(H[:, :3]), A * T)
    else:
        tour = on_usable(P[bins].mean(axis=0), usable)
    crosses = [objective(W, V, q, factor, cam, limit) for q in P]
    return tour, TimeVaryingEMMD(objective(W[:1], V[:1], np.zeros(1), factor, cam, limit), crosses, bins)


def moving_weights(problem: PlanProblem, fl: Flight):
    """t -> the flight's viewpoint weights at t seconds in a moving world (:func:`seen_weights`), or None."""
    at = problem.samples.weights_at
    return None if at is None else (lambda t: seen_weights(fl, at(t)))


def following(problem: PlanProblem, targets: np.ndarray, moving, agents: int, starts: np.ndarray | None,
              rng: np.random.Generator) -> np.ndarray:
    """Initial camera paths (A, T, 3) in a moving world: targets (internal units) drawn from the utility of each
    step's time (``moving(t)``, :func:`emmd_cli.pipelines.point.drawn_in_time`), averaged over SMOOTH_STEPS
    steps (a path the step, turn and acceleration bounds can follow), every agent's first at its start."""
    drawn = drawn_in_time(targets, moving, agents, problem.horizon, problem.dt, start_time(problem), rng)
    paths = uniform_filter1d(drawn, SMOOTH_STEPS, axis=1, mode="nearest")
    if starts is not None:
        paths[:, 0] = starts
    return paths


def seen_weights(fl: Flight, weights: np.ndarray) -> np.ndarray:
    """The samples' weights (M,) on the flight's viewpoints (:func:`on_usable`)."""
    return on_usable(weights, fl.seen_from.usable)


def on_usable(weights: np.ndarray, usable: np.ndarray) -> np.ndarray:
    """The weights (M,) zero where not ``usable``, summing to 1 (all zero when nothing usable has weight)."""
    w = np.where(usable, weights, 0.0)
    total = w.sum()
    return w / total if total > 0 else w


def flown_poses(H: np.ndarray, P: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Everything flown: the poses H (h, 7) then the new positions P (T, 3) and rotations R (T, 3, 3)."""
    return np.vstack([H[:, :3], P]), np.concatenate([lie.matrix_from_quat(H[:, 3:]), R])


def flight_metrics(problem: PlanProblem, fl: Flight, P: np.ndarray, R: np.ndarray,
                   velocities: np.ndarray | None = None) -> dict:
    """The scores of a flight's poses (positions P (T, 3) in domain units, rotations R (T, 3, 3); a fleet's
    (A, T, 3) and (A, T, 3, 3)): :func:`scores`, the MMD^2 against the viewpoints planned for, the viewpoints'
    report, the seen shares of all cameras and, with zones, the nearest approach (along the curves of a
    double integrator's ``velocities``, shaped as P)."""
    paths, rotations = _agents(P), _agents(R, 4)
    stacked, turned = paths.reshape(-1, 3), rotations.reshape(-1, 3, 3)
    mmd2_views = objective(fl.seen_from.targets, fl.seen_from.views, fl.weights, problem.sigma,
                           problem.camera).mmd2_poses(stacked, turned)
    out = {**scores(problem, fl.frame, P, R), "mmd2_viewpoints": float(mmd2_views), **fl.seen_from.report(),
           "viewpoint_seconds": fl.seconds, **seen_scores(problem, stacked, turned)[0]}
    at = problem.samples.weights_at
    if at is not None:  # against the time-averaged utility, and window by window (steps from t = 0)
        def against(weights):
            return objective(problem.targets, fl.frame.views, weights, problem.sigma, problem.camera)

        bins, W = time_bins(at, len(paths), paths.shape[1], problem.dt)
        out["mmd2"] = float(against(W[bins].mean(axis=0)).mmd2_poses(stacked, turned))
        out["mmd2_windowed"] = windowed_mmd2(lambda t: against(at(t)), paths, problem.dt, rotations)
    if problem.airspace is not None:
        out.update(airspace_metrics(problem.airspace, paths, None if velocities is None else _agents(velocities),
                                    problem.dt), samples_excluded=problem.samples_excluded)
    return out


def _agents(X: np.ndarray, ndim: int = 3) -> np.ndarray:
    """Per-step values of one agent (T, ...) or of several (A, T, ...) as (A, T, ...)."""
    return X if X.ndim == ndim else X[None]


def room(problem: PlanProblem, fr: CameraFrame):
    """The keep-out zones and fence as a robot's room in internal units (X -> (r, grad)), or None."""
    return None if problem.airspace is None else problem.airspace.internal_room(fr.centre, fr.scale)


def crossings(problem: PlanProblem, fr: CameraFrame, margin: float):
    """The zone barrier's count for a camera robot whose room margin is ``margin`` (internal units), or None
    without zones (:meth:`emmd_cli.geometry.airspace.Airspace.internal_crossings`)."""
    return None if problem.airspace is None else problem.airspace.internal_crossings(fr.centre, fr.scale,
                                                                                     BARRIER_DEPTH * margin)


def scores(problem: PlanProblem, fr: CameraFrame, P: np.ndarray, R: np.ndarray) -> dict:
    """Metrics of camera poses (positions P (T, 3) in domain units, rotations R (T, 3, 3); a fleet's (A, T, 3)
    and (A, T, 3, 3) in one time average) that every camera robot reports: MMD^2 against every requested
    target (also those the clearance rules out), length (all agents'), largest step."""
    cam = problem.camera
    paths = _agents(P)
    obj = objective(problem.targets, fr.views, problem.weights, problem.sigma, cam)
    mmd2 = obj.mmd2_poses(paths.reshape(-1, 3), _agents(R, 4).reshape(-1, 3, 3))
    return {
        "mmd2": float(mmd2), "emmd": float(mmd2 - obj.constant), "length": polyline.length(paths),
        "max_step": max_step(paths), "clearance_bound": cam.clearance,
        "rotation_bandwidth": cam.sigma_r, "kernel": cam.kernel, "roll_bandwidth": cam.sigma_roll,
    }


def seen_scores(problem: PlanProblem, P: np.ndarray, R: np.ndarray) -> tuple[dict, np.ndarray]:
    """What every camera robot's cameras see (positions P in domain units, rotations R; range
    ``DEFAULT_RANGE_FACTOR`` x stand-off, occlusion by the mesh when there is one): the seen shares
    (:func:`emmd_cli.geometry.sensor.seen_shares`) with ``coverage`` the seen area share, and the
    boolean (M,) of the samples seen."""
    max_range = DEFAULT_RANGE_FACTOR * problem.standoff
    free, seen = camera_visibility(problem.domain.surface, problem.normals, P, R[:, :, 2], max_range,
                                   mesh=problem.domain.mesh)
    shares = seen_shares(free, seen, problem.weights, sensor_model(max_range, occlusion=seen is not None))
    return {**shares, "coverage": shares["seen_area_share"]}, (free if seen is None else seen)


def clear_tours(paths: np.ndarray, fr: CameraFrame, step: float, retour=None, zones=None) -> np.ndarray:
    """Initial camera paths (A, T, 3), internal units, with every stretch that passes too near the structure (a
    chord through it, which the tour could not avoid) detoured round it (:func:`emmd_cli.geometry.detour.around_surface`):
    a waypoint left inside a body is pushed towards the nearest face, which its neighbours on the far side may
    not allow (the solver stalled there). Where a detour does not fit the path's steps, or a path enters a
    zone (``zones``: the room in internal units, X -> (r, grad)), ``retour()`` (when given) tours again on a
    roadmap round the structure and the zones (:func:`roadmap_tours`)."""
    out = paths if fr.clearance is None else np.stack([detour.around_surface(P, fr.surface, fr.clearance, step)
                                                       for P in paths])
    if retour is not None and any(_blocked(fr, P, zones) for P in out):
        out = retour()
    return out


def _blocked(fr: CameraFrame, P: np.ndarray, zones) -> bool:
    """Whether a waypoint or a segment's midpoint of P (T, 3) is nearer the structure than the clearance, or a
    segment enters a zone (at its room points)."""
    near = fr.clearance is not None and bool(np.any(fr.surface(clearance_points(P))[0] < fr.clearance))
    return near or (zones is not None and bool(np.any(room_on_segments(zones, P)[0] < 0)))


ROADMAP_SPACING = 0.5  # the camera roadmap's lattice spacing, in clearances (it grows to fit MAX_NODES)


def camera_roadmap(fr: CameraFrame, room, margin: float) -> Roadmap:
    """A roadmap of the free space round the structure (internal units): over the targets' bounding box grown by
    two clearances, free where the smooth distance keeps the clearance and the zones' room keeps ``margin``."""
    lo, hi = fr.targets.min(axis=0) - 2 * fr.clearance, fr.targets.max(axis=0) + 2 * fr.clearance

    def distance(X):
        d = fr.surface(X)[0]
        return d if room is None else np.minimum(d, room(X)[0] - margin + fr.clearance)

    return Roadmap(lo, hi, distance, fr.clearance, ROADMAP_SPACING * fr.clearance)


def roadmap_tours(problem: PlanProblem, fr: CameraFrame, roadmap: Roadmap, targets: np.ndarray, weights: np.ndarray,
                  agents: int, step: float, seed: int, starts=None) -> np.ndarray:
    """Initial camera paths (A, T, 3) on the roadmap (:func:`emmd_cli.initial.roadmap_paths`): spread targets in
    geodesic order, as many as fit the budget."""
    paths = roadmap_paths(targets, weights, agents, problem.horizon, 0.9 * step * (problem.horizon - 1),
                          np.random.default_rng(seed + 1), starts, None, roadmap)
    return paths if paths is not None else initial_paths(targets, weights, agents, problem.horizon, step,
                                                         np.random.default_rng(seed + 1), starts)


def chord_blocker(fr: CameraFrame):
    """``blocked(A, B) -> bool (n,)``: the chords A[i]-B[i] (internal units) that come closer than the
    clearance at any checked point (for initial tours that avoid the structure); None without a clearance."""
    if fr.clearance is None:
        return None

    def blocked(A, B):
        out = np.zeros(len(A), dtype=bool)
        for f in np.arange(1, CHORD_CHECKS) / CHORD_CHECKS:
            out |= fr.surface.near(A + f * (B - A), fr.clearance)
        return out

    return blocked
