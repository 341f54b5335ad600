"""The planning pipeline as one library call: ``plan(PlanRequest) -> Plan`` (point robots here;
drones in :mod:`emmd_cli.plan_drone`, the Panda in :mod:`emmd_cli.plan_panda`).

input + spec -> domain samples and weights -> bandwidth, step bound, initial
tour -> E-MMD + smoothness under AL-NCG -> trajectory and metrics.

Defaults scale with the domain (documented in the README):
- samples: 2000 for meshes and boxes (sample files use all their rows);
- stand-off: 10 % of the domain's largest extent for meshes, 0 otherwise;
- bandwidth ``auto``: see :func:`emmd_cli.initial.auto_bandwidth`;
- step bound: 2 x bandwidth; coverage radius: the bandwidth;
- bounds: the box of a box domain, else none (unless the spec gives them).

The solver works in internal coordinates (x - centre) / sigma, so results do
not depend on the units of the input.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from emmd_cli.errors import InputError

DEFAULT_SAMPLES = 2000
DEFAULT_HORIZON = 100
DEFAULT_MAX_ITER = 200
DEFAULT_MAX_ITER_DRONE = 150       # drone: each iteration also queries the clearance k-d tree
DEFAULT_STANDOFF_FRACTION = 0.1
DEFAULT_STEP_FACTOR = 2.0
DEFAULT_SMOOTHNESS = 1e-3
DEFAULT_MAX_TURN = 0.5             # drone: radians per step
DEFAULT_CLEARANCE_FRACTION = 0.5   # drone: clearance = half the stand-off
DEFAULT_ROTATION_BANDWIDTH = 0.5   # drone: sigma_r, radians
ROBOTS = ("point", "drone", "panda")
CAMERA_ROBOTS = ("drone", "panda")
DEFAULT_DT = 0.1                   # panda: seconds per step
DEFAULT_CAMERA_OFFSET = (0.0, 0.0, 0.05)  # panda: camera 5 cm beyond the flange, looking along its z axis
KERNELS = ("pose", "se3")          # drone kernels
COARSE_FACTOR = 2.0      # optional coarse-to-fine schedule (spec solver.schedule: true): 2 sigma ...
COARSE_SHARE = 0.3       # ... for 30 % of the iteration budget


@dataclass
class PlanRequest:
    """What ``emmd plan`` asks for; None means "from the spec, else the default"."""

    input: str | None = None
    spec: str | None = None
    horizon: int | None = None
    samples: int | None = None
    bandwidth: float | str | None = None
    standoff: float | None = None
    max_step: float | None = None
    agents: int | None = None
    seed: int | None = None
    max_iter: int | None = None
    robot: str = "point"
    max_turn: float | None = None      # drone: radians per step
    clearance: float | None = None     # drone: a length
    flip_normals: bool | None = None
    kernel: str = "pose"               # drone: pose (RBF x von Mises-Fisher) or se3 (log-map kernel)


@dataclass
class PlanProblem:
    """The resolved planning problem, in domain units."""

    domain: object
    targets: np.ndarray      # (M, d) sample positions after stand-off
    weights: np.ndarray      # (M,), sum 1
    normals: np.ndarray | None
    sigma: float
    step: float
    standoff: float
    horizon: int
    agents: int
    start: np.ndarray | None
    end: np.ndarray | None
    bounds: tuple[np.ndarray, np.ndarray] | None
    settings: dict = field(default_factory=dict)
    robot: str = "point"
    turn: float = 0.0                        # drone: max rotation per step (radians)
    clearance: float = 0.0                   # drone: min distance to the surface
    sigma_r: float = 0.0                     # drone: rotation bandwidth (radians)
    start_rotation: np.ndarray | None = None  # drone: (3, 3) start rotation, if given
    kernel: str = "pose"                      # drone/panda: pose or se3
    dt: float = 0.0                           # panda: seconds per step
    joint_start: np.ndarray | None = None     # panda: (7,) radians
    joint_end: np.ndarray | None = None
    tool: np.ndarray | None = None            # panda: 4 x 4 camera frame in the flange frame
    flipped: bool = False                     # normals were reversed (--flip-normals)


@dataclass
class Plan:
    paths: np.ndarray        # (A, T, d) positions in domain units
    problem: PlanProblem
    metrics: dict
    config: dict

    @property
    def feasible(self) -> bool:
        return bool(self.metrics["feasible"])


def _positive(name: str, value, integer: bool = False):
    if value is None:
        return None
    if integer and (not isinstance(value, (int, np.integer)) or isinstance(value, bool)):
        raise InputError(f"{name} must be a whole number, got {value!r}")
    if not np.isfinite(value) or value <= 0:
        raise InputError(f"{name} must be positive, got {value}")
    return value


def _per_agent(value, agents: int, dim: int, what: str) -> np.ndarray | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1:
        arr = np.repeat(arr[None], agents, axis=0)
    if arr.shape != (agents, dim):
        raise InputError(f"robot.{what}: expected {dim} coordinates (or {agents} rows of {dim}), got shape {arr.shape}")
    return arr


@dataclass
class SampleSet:
    """The domain's samples after stand-off and utility."""

    domain: object
    targets: np.ndarray      # (M, d) sample positions after stand-off
    weights: np.ndarray      # (M,), sum 1
    standoff: float
    flipped: bool = False


def build_samples(req: PlanRequest, spec=None, rng: np.random.Generator | None = None) -> SampleSet:
    """Load INPUT (or the spec's domain), push samples along normals, weight them by utility."""
    from emmd_cli.domains.load import load_domain
    from emmd_cli.spec import load_spec
    from emmd_cli.utility import importance_weights

    spec = spec if spec is not None else load_spec(req.spec)
    count = _positive("samples", req.samples, True) or spec.sampling.count or DEFAULT_SAMPLES
    if rng is None:
        rng = np.random.default_rng(req.seed if req.seed is not None else (spec.sampling.seed or 0))
    domain = load_domain(req.input, spec, count, rng)
    if spec.robot.object_pose is not None:
        domain = place(domain, spec.robot.object_pose)
    standoff = req.standoff if req.standoff is not None else spec.sampling.standoff
    if standoff is not None and (not np.isfinite(standoff) or standoff < 0):
        raise InputError(f"standoff must be zero or positive, got {standoff}")
    if standoff is None:
        standoff = DEFAULT_STANDOFF_FRACTION * domain.extent if domain.kind == "mesh" or req.robot in CAMERA_ROBOTS else 0.0
    flip = req.flip_normals if req.flip_normals is not None else bool(spec.robot.flip_normals)
    if flip and domain.normals is not None:
        domain = replace(domain, normals=-domain.normals)
    if standoff > 0 and domain.normals is None:
        raise InputError("a stand-off needs normals: use a mesh or samples with nx,ny,nz")
    targets = domain.surface + standoff * domain.normals if standoff > 0 else domain.surface.copy()
    weights = importance_weights(spec.utility, domain.surface, domain.normals, domain.fields, domain.weights)
    return SampleSet(domain=domain, targets=targets, weights=weights, standoff=float(standoff), flipped=flip)


def place(domain, pose):
    """The domain moved by a rigid pose (x, y, z, qw, qx, qy, qz): object frame -> robot base frame."""
    from emmd_cli.lie import matrix_from_quat

    pose = np.asarray(pose, dtype=float)
    if np.linalg.norm(pose[3:]) == 0:
        raise InputError("robot.object_pose: the quaternion qw,qx,qy,qz must be non-zero")
    if domain.dim != 3:
        raise InputError("robot.object_pose needs a 3-D domain")
    Rm, t = matrix_from_quat(pose[3:]), pose[:3]
    move = lambda X: X @ Rm.T + t  # noqa: E731
    turn = lambda N: None if N is None else N @ Rm.T  # noqa: E731
    draw = None
    if domain.draw is not None:
        def draw(n, rng, inner=domain.draw):
            pts, nrm, fields = inner(n, rng)
            return move(pts), turn(nrm), fields
    mesh = None if domain.mesh is None else (move(domain.mesh[0]), domain.mesh[1])
    return replace(domain, surface=move(domain.surface), normals=turn(domain.normals), draw=draw, mesh=mesh)


def _panda_joints(spec) -> dict:
    """Start/end joint angles, time step and camera offset of a panda plan, validated."""
    from emmd_cli.robots.panda import Q_MAX, Q_MIN, READY

    out = {}
    for key, value, default in (("joint_start", spec.robot.start, READY), ("joint_end", spec.robot.end, None)):
        if value is None:
            out[key] = None if default is None else default.copy()
            continue
        q = np.asarray(value, dtype=float)
        if q.shape != (7,):
            raise InputError(f"robot.{key.split('_')[1]}: a panda needs 7 joint angles (radians), got shape {q.shape}")
        if np.any(q < Q_MIN) or np.any(q > Q_MAX):
            bad = int(np.argmax((q < Q_MIN) | (q > Q_MAX)))
            raise InputError(f"robot.{key.split('_')[1]}: joint {bad + 1} = {q[bad]:g} rad is outside "
                             f"[{Q_MIN[bad]:g}, {Q_MAX[bad]:g}]")
        out[key] = q
    out["dt"] = float(spec.robot.dt or DEFAULT_DT)
    tool = np.eye(4)
    tool[:3, 3] = spec.robot.camera_offset if spec.robot.camera_offset is not None else DEFAULT_CAMERA_OFFSET
    out["tool"] = tool
    return out


def build_problem(req: PlanRequest) -> PlanProblem:
    """Load and validate everything; InputError for any bad input."""
    from emmd_cli.initial import auto_bandwidth
    from emmd_cli.spec import load_spec

    spec = load_spec(req.spec)
    horizon = _positive("horizon", req.horizon, True) or spec.horizon or DEFAULT_HORIZON
    if horizon < 2:
        raise InputError("horizon must be at least 2")
    agents = _positive("agents", req.agents, True) or spec.robot.agents or 1
    seed = req.seed if req.seed is not None else (spec.sampling.seed or 0)
    if req.robot not in ROBOTS:
        raise InputError(f"robot '{req.robot}' is not available (available: {', '.join(ROBOTS)})")
    camera = req.robot in CAMERA_ROBOTS  # drone or panda
    if camera:
        if req.kernel not in KERNELS:
            raise InputError(f"--kernel {req.kernel} is not available (available: {', '.join(KERNELS)})")
        if agents != 1:
            raise InputError(f"--robot {req.robot} plans one robot (--agents 1)")
        if req.standoff is not None and req.standoff <= 0:
            raise InputError(f"a camera robot needs a positive --standoff (cameras look at the surface from it), got {req.standoff}")
    rng = np.random.default_rng(seed)
    ss = build_samples(req, spec, rng)
    domain, targets, weights, standoff = ss.domain, ss.targets, ss.weights, ss.standoff
    if camera and (domain.dim != 3 or domain.normals is None):
        raise InputError(f"--robot {req.robot} needs a 3-D surface with normals (a mesh, or samples with nx,ny,nz)")
    if camera and standoff <= 0:
        raise InputError(f"--robot {req.robot} needs a positive stand-off (sampling.standoff or --standoff)")

    bw = req.bandwidth if req.bandwidth is not None else spec.bandwidth
    if bw is None or bw == "auto":
        sigma = auto_bandwidth(targets, weights, agents * horizon, rng)
    else:
        sigma = float(_positive("bandwidth", float(bw)))
    step = _positive("max-step", req.max_step) or spec.robot.max_step or DEFAULT_STEP_FACTOR * sigma
    dim = domain.dim
    start_rotation = None
    start_value = spec.robot.start
    joints = _panda_joints(spec) if req.robot == "panda" else {}
    if req.robot == "panda":
        start_value = None
    if camera and start_value is not None and np.asarray(start_value, dtype=float).shape == (7,):
        from emmd_cli.lie import matrix_from_quat

        q = np.asarray(start_value[3:], dtype=float)
        if np.linalg.norm(q) == 0:
            raise InputError("robot.start: the quaternion qw,qx,qy,qz must be non-zero")
        start_rotation = matrix_from_quat(q)
        start_value = start_value[:3]
    start = _per_agent(start_value, agents, dim, "start")
    end = _per_agent(spec.robot.end if req.robot != "panda" else None, agents, dim, "end")
    bounds = domain.bounds
    if spec.robot.bounds is not None:
        lo, hi = np.asarray(spec.robot.bounds.lo, float), np.asarray(spec.robot.bounds.hi, float)
        if lo.size != dim:
            raise InputError(f"robot.bounds: expected {dim} coordinates, got {lo.size}")
        bounds = (lo, hi)
    if bounds is not None:
        for what, pts in (("start", start), ("end", end)):
            if pts is not None and (np.any(pts < bounds[0] - 1e-12) or np.any(pts > bounds[1] + 1e-12)):
                raise InputError(f"robot.{what} lies outside the robot bounds")
    settings = {
        "max_iter": (_positive("max-iter", req.max_iter, True) or spec.solver.max_iter
                     or (DEFAULT_MAX_ITER_DRONE if req.robot in CAMERA_ROBOTS else DEFAULT_MAX_ITER)),
        "tol": spec.solver.tol or 1e-3,
        "smoothness": spec.solver.smoothness if spec.solver.smoothness is not None else DEFAULT_SMOOTHNESS,
        "beta": spec.solver.beta or "polak-ribiere",
        "schedule": bool(spec.solver.schedule),
        "seed": seed,
    }
    turn = clearance = sigma_r = 0.0
    if camera:
        turn = float(_positive("max-turn", req.max_turn) or spec.robot.max_turn or DEFAULT_MAX_TURN)
        clearance = req.clearance if req.clearance is not None else spec.robot.clearance
        if clearance is not None and (not np.isfinite(clearance) or clearance < 0):
            raise InputError(f"clearance must be zero or positive, got {clearance}")
        clearance = float(DEFAULT_CLEARANCE_FRACTION * standoff if clearance is None else clearance)
        if clearance >= standoff:
            raise InputError(f"clearance {clearance:g} must be below the stand-off {standoff:g} (targets sit at the stand-off)")
        sigma_r = float(spec.rotation_bandwidth or DEFAULT_ROTATION_BANDWIDTH)
    return PlanProblem(domain=domain, targets=targets, weights=weights, normals=domain.normals, sigma=sigma,
                       step=step, standoff=float(standoff), horizon=horizon, agents=agents, start=start, end=end,
                       bounds=bounds, settings=settings, robot=req.robot, turn=turn, clearance=clearance,
                       sigma_r=sigma_r, start_rotation=start_rotation, flipped=ss.flipped, kernel=req.kernel,
                       **joints)


def solve(prob: PlanProblem, progress: Callable[[int, int], None] | None = None) -> Plan:
    """Solve a built problem with its robot's pipeline."""
    if prob.robot == "drone":
        from emmd_cli.plan_drone import solve_drone

        return solve_drone(prob, progress)
    if prob.robot == "panda":
        from emmd_cli.plan_panda import solve_panda

        return solve_panda(prob, progress)
    return _solve_point(prob, progress)


def _solve_point(prob: PlanProblem, progress: Callable[[int, int], None] | None = None) -> Plan:
    """Point robots: initial tour, then AL-NCG (optionally coarse-to-fine in sigma); metrics in domain units."""
    from emmd_cli import solver
    from emmd_cli.initial import initial_paths
    from emmd_cli.metrics import trajectory_metrics
    from emmd_cli.objective import EMMD
    from emmd_cli.projection import project
    from emmd_cli.robots.point import PointRobot
    from kernels.rbf import warm_up

    warm_up()  # JIT load is start-up, not solving
    t0 = time.perf_counter()
    s = prob.settings
    rng = np.random.default_rng(s["seed"] + 1)
    A, T, d = prob.agents, prob.horizon, prob.targets.shape[1]
    centre = prob.targets.mean(axis=0)
    scale = prob.sigma
    internal = lambda x: None if x is None else (x - centre) / scale  # noqa: E731
    lo, hi = (internal(prob.bounds[0]), internal(prob.bounds[1])) if prob.bounds is not None else (None, None)
    robot = PointRobot(agents=A, horizon=T, dim=d, step=prob.step / scale, start=internal(prob.start),
                       end=internal(prob.end), lo=lo, hi=hi, smoothness=s["smoothness"])
    W = internal(prob.targets)
    X0 = initial_paths(W, prob.weights, A, T, robot.step, rng, robot.start, robot.end)
    if lo is not None:
        X0 = np.clip(X0, lo, hi)
    N = A * T
    stages = [(COARSE_FACTOR, COARSE_SHARE), (1.0, 1.0 - COARSE_SHARE)] if s["schedule"] else [(1.0, 1.0)]
    z = X0.ravel()
    mult = None
    done = 0
    iterations = evaluations = 0
    reasons = []
    for factor, share in stages:
        obj = EMMD(W, prob.weights, factor)

        def cost(z, obj=obj):
            e, ge = obj.value_grad(z.reshape(N, d))
            r, gr = robot.running_cost(z)
            return N * N * e + r, N * N * ge.ravel() + gr

        problem = solver.Problem(cost=cost, equality=robot.equality, inequality=robot.inequality,
                                 violation=robot.violation)
        budget = max(1, int(round(share * s["max_iter"])))
        opts = solver.Options(max_iter=budget, tol=s["tol"], beta=s["beta"])
        base = done
        cb = (lambda it, f, v, base=base: progress(base + it, s["max_iter"])) if progress else None
        res = solver.run(problem, z, opts, start=mult, callback=cb)
        z, mult = res.z, res.multipliers
        done += res.iterations
        iterations += res.iterations
        evaluations += res.evaluations
        reasons.append(res.stop_reason)
    if robot.violation(z) > 0.5 * s["tol"]:
        z = project(robot, z, s["tol"])
    solve_seconds = time.perf_counter() - t0
    paths = robot.states(z) * scale + centre
    metrics = trajectory_metrics(prob.targets, prob.weights, paths, prob.sigma)
    viol = robot.violation(z)
    metrics.update({
        "max_violation": float(viol),
        "feasible": bool(viol <= s["tol"]),
        "solve_seconds": solve_seconds,
        "iterations": iterations,
        "evaluations": evaluations,
        "stop_reason": reasons[-1],
        "bandwidth": prob.sigma,
        "max_step_bound": prob.step,
        "standoff": prob.standoff,
        "samples": int(len(prob.targets)),
        "horizon": T,
        "agents": A,
    })
    config = {
        "input": prob.domain.source, "robot": "point", "horizon": T, "agents": A, "samples": len(prob.targets),
        "bandwidth": prob.sigma, "max_step": prob.step, "standoff": prob.standoff,
        "start": None if prob.start is None else prob.start.tolist(),
        "end": None if prob.end is None else prob.end.tolist(),
        "bounds": None if prob.bounds is None else [b.tolist() for b in prob.bounds], **s,
    }
    return Plan(paths=paths, problem=prob, metrics=metrics, config=config)


def plan(req: PlanRequest, progress: Callable[[int, int], None] | None = None) -> Plan:
    """Build and solve a plan (raises InputError for bad input)."""
    return solve(build_problem(req), progress)
