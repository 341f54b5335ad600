"""What flows through a pipeline: the request, the resolved problem with typed options, the plan.

Units: lengths in the input's units, angles in radians, times in seconds;
rotations are 3 x 3 matrices, quaternions ``qw,qx,qy,qz``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emmd_cli.compress import Compressed
from emmd_cli.domains import Domain
from emmd_cli.geometry.airspace import Airspace
from emmd_cli.sampling import SampleSet
from emmd_cli.solver.settings import SolverSettings
from emmd_cli.trajectory import Trajectory


@dataclass(frozen=True)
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
    clearance: float | None = None     # camera robots: a length
    flip_normals: bool | None = None
    kernel: str = "pose"               # camera robots: pose (RBF x von Mises-Fisher) or se3 (kernels/se3.py, roll free)
    sigma_roll: float | None = None    # se3: the roll bandwidth (radians) of the log-map kernel; None: roll free
    restarts: int | None = None        # initial tours solved, the best kept (default by problem size)
    workers: int | None = None         # threads that solve them (default: the machine's cores)
    compress: bool = True              # point robots: a weighted grid summary of many samples (emmd_cli.compress)
    cache: bool = True                 # meshes from the repaired-mesh cache (emmd_cli.domains.cache)
    time_limit: float | None = None    # seconds the solve may take (default: by problem size, emmd_cli.defaults)
    dt: float | None = None            # seconds per step (default 1; the panda's 0.1)
    dynamics: str | None = None        # point robots: kinematic (default), double-integrator or unicycle
    max_speed: float | None = None     # double integrator, unicycle: length per second
    max_accel: float | None = None     # double integrator: length per second squared
    max_turn_rate: float | None = None  # unicycle: radians per second
    min_turn_radius: float | None = None  # unicycle: a length
    reverse: bool | None = None        # unicycle: may drive backwards
    max_climb_rate: float | None = None  # multirotor: vertical speed, length per second
    max_yaw_rate: float | None = None  # multirotor: radians per second
    max_pitch_rate: float | None = None  # multirotor: gimbal pitch, radians per second
    gimbal_pitch: tuple[float, float] | None = None  # multirotor: gimbal pitch range, degrees
    max_flight_time: float | None = None  # sorties: seconds per flight, transits included
    home: tuple[float, ...] | None = None  # sorties: where each flight starts and ends
    flown: str | None = None           # a trajectory already flown: the plan continues it (fixed history)
    min_separation: float | None = None  # fleets of flying cameras: least distance between agents (a length)
    flown_frame: object = None         # the georeference of a geodetic --flown log (emmd_cli.exchange.georef)


@dataclass(frozen=True)
class CameraOptions:
    """Camera robots (drone, panda): kernel ``pose`` or ``se3``; turn: max rotation per step (radians,
    drone); clearance: min distance of the camera to the surface (a length); sigma_r: rotation
    bandwidth (radians); sigma_roll: the se3 kernel's roll bandwidth (radians; None: the roll is free);
    start_rotation: (3, 3) fixed first rotation of a drone, or None."""

    kernel: str
    turn: float | None  # None: the robot bounds its turns otherwise (a multirotor's yaw and pitch rates)
    clearance: float
    sigma_r: float
    start_rotation: np.ndarray | None = None
    sigma_roll: float | None = None
    min_separation: float | None = None  # a fleet's least distance between agents at the same time (a length)

    def as_dict(self) -> dict:
        out = {"kernel": self.kernel, "clearance": self.clearance, "rotation_bandwidth": self.sigma_r,
               "roll_bandwidth": self.sigma_roll}
        if self.min_separation is not None:
            out["min_separation"] = self.min_separation
        return out if self.turn is None else {**out, "max_turn": self.turn}


@dataclass(frozen=True)
class PandaOptions:
    """The arm: dt (seconds per step), joint_start / joint_end (7,) radians (end may be None),
    tool: 4 x 4 camera frame in the flange frame (metres); a fleet's bases (A, 4, 4), each arm's base pose in
    the world (metres), and joint_starts (A, 7); joint_before (7,): the joint angles one step (dt) before
    joint_start, where a resumed plan (--flown) continues the flown motion (its acceleration across the seam
    bounded), else None."""

    dt: float
    joint_start: np.ndarray
    joint_end: np.ndarray | None
    tool: np.ndarray
    bases: np.ndarray | None = None
    joint_starts: np.ndarray | None = None
    joint_before: np.ndarray | None = None

    def as_dict(self) -> dict:
        out = {"dt": self.dt, "joint_start": self.joint_start.tolist(),
               "joint_end": None if self.joint_end is None else self.joint_end.tolist(), "tool": self.tool.tolist()}
        if self.joint_before is not None:
            out["joint_before"] = self.joint_before.tolist()
        if self.bases is not None:
            out.update(bases=self.bases.tolist(), joint_starts=self.joint_starts.tolist())
        return out


@dataclass(frozen=True)
class MotionOptions:
    """A point robot's dynamics: ``kind`` double-integrator or unicycle; max_speed (length/s); the double
    integrator's max_accel (length/s^2, Euclidean) and end_free (no rest at the end; it always starts at
    rest when a start is given); the unicycle's max_turn_rate (rad/s), min_turn_radius (a length; 0: none),
    reverse (may drive backwards) and start_heading (radians, or None: free)."""

    kind: str
    max_speed: float
    max_accel: float = 0.0
    end_free: bool = False
    max_turn_rate: float = 0.0
    min_turn_radius: float = 0.0
    reverse: bool = False
    start_heading: float | None = None

    def as_dict(self) -> dict:
        if self.kind == "unicycle":
            return {"dynamics": "unicycle", "max_speed": self.max_speed, "max_turn_rate": self.max_turn_rate,
                    "min_turn_radius": self.min_turn_radius, "reverse": self.reverse,
                    "start_heading": self.start_heading}
        return {"dynamics": "double-integrator", "max_speed": self.max_speed, "max_accel": self.max_accel,
                "end_free": self.end_free}


@dataclass(frozen=True)
class GimbalOptions:
    """A gimballed multirotor: max_speed (horizontal) and max_climb_rate (vertical), length/s; max_accel
    (Euclidean), length/s^2; max_yaw_rate and max_pitch_rate, rad/s; pitch_range (min, max) radians, 0 level
    and negative down; end_free (no rest at the end; it always starts at rest); start_angles (yaw, pitch)
    radians held at the first step, or None."""

    max_speed: float
    max_climb_rate: float
    max_accel: float
    max_yaw_rate: float
    max_pitch_rate: float
    pitch_range: tuple[float, float]
    end_free: bool = False
    start_angles: tuple[float, float] | None = None
    start_velocity: tuple[float, float, float] | None = None  # length/s at the start (None: at rest)

    def as_dict(self) -> dict:
        return {"dynamics": "multirotor", "start_velocity": None if self.start_velocity is None else
                list(self.start_velocity), "max_speed": self.max_speed, "max_climb_rate": self.max_climb_rate,
                "max_accel": self.max_accel, "max_yaw_rate": self.max_yaw_rate, "max_pitch_rate": self.max_pitch_rate,
                "gimbal_pitch": [float(np.degrees(a)) for a in self.pitch_range], "end_free": self.end_free,
                "start_angles": None if self.start_angles is None else list(self.start_angles)}


@dataclass(frozen=True)
class PlanProblem:
    """The resolved planning problem, in domain units.

    sigma: position bandwidth (a length); step: the step bound (max_speed x dt for a double integrator);
    dt: seconds per step; motion: the double integrator of a point robot (None: kinematic); airspace: the
    keep-out zones and geofence (None: none); start / end: (A, d)
    fixed first / last positions or None; bounds: (lo, hi) or None; compressed: the weighted
    summary of the samples the objective uses instead of them (point robots), or None;
    seconds: wall-clock seconds of loading the samples and of preparing the rest.
    """

    robot: str
    samples: SampleSet
    sigma: float
    step: float
    horizon: int
    agents: int
    solver: SolverSettings
    start: np.ndarray | None = None
    end: np.ndarray | None = None
    bounds: tuple[np.ndarray, np.ndarray] | None = None
    camera: CameraOptions | None = None
    panda: PandaOptions | None = None
    compressed: Compressed | None = None
    seconds: dict | None = None
    dt: float = 1.0
    motion: MotionOptions | None = None
    gimbal: GimbalOptions | None = None
    airspace: Airspace | None = None
    samples_excluded: int = 0
    sorties: tuple[float, np.ndarray] | None = None  # (flight-time budget in seconds, home (d,)), or None
    history: np.ndarray | None = None  # (H, d) states flown before the plan's first (its fixed start), or None

    @property
    def domain(self) -> Domain:
        return self.samples.domain

    @property
    def targets(self) -> np.ndarray:
        return self.samples.targets

    @property
    def weights(self) -> np.ndarray:
        return self.samples.weights

    @property
    def kernel_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """The samples and weights of the objective: the compressed ones if any."""
        c = self.compressed
        return (self.targets, self.weights) if c is None else (c.points, c.weights)

    @property
    def normals(self) -> np.ndarray | None:
        return self.samples.domain.normals

    @property
    def standoff(self) -> float:
        return self.samples.standoff

    def config(self) -> dict:
        """Every resolved setting, JSON-ready (stored in NPZ outputs and printed by ``--json``)."""
        out = {
            "input": self.domain.source, "robot": self.robot, "horizon": self.horizon, "agents": self.agents,
            "samples": int(len(self.targets)), "bandwidth": self.sigma, "max_step": self.step, "dt": self.dt,
            "standoff": self.standoff, "flip_normals": self.samples.flipped,
            "start": None if self.start is None else self.start.tolist(),
            "end": None if self.end is None else self.end.tolist(),
            "bounds": None if self.bounds is None else [np.asarray(b).tolist() for b in self.bounds],
            **self.solver.as_dict(),
        }
        out["dynamics"] = "kinematic"
        for options in (self.camera, self.panda, self.motion, self.gimbal, self.airspace):
            if options is not None:
                out.update(options.as_dict())
        return out


@dataclass(frozen=True)
class Plan:
    """A solved plan: the trajectory (domain units), the problem, metrics and the resolved config."""

    trajectory: Trajectory
    problem: PlanProblem
    metrics: dict
    config: dict
    sorties: tuple = ()  # emmd_cli.pipelines.sorties.Sortie, when the plan was split

    @property
    def feasible(self) -> bool:
        return bool(self.metrics["feasible"])


CAMERA_REACH = 2.0  # a camera robot's positions lie within its domain's box grown by 2 diagonals


def reach_of(problem: PlanProblem, around: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The box a robot's positions may lie in: its bounds (with a relative tolerance of 1e-9), else the box of the
    domain and its targets grown on every side by ``around`` times its diagonal (a camera flies outside it)."""
    if problem.bounds is not None:
        lo, hi = (np.asarray(b, float) for b in problem.bounds)
        tol = 1e-9 * max(1.0, float(np.max(hi - lo)))
        return lo - tol, hi + tol
    domain = problem.samples.domain
    P = np.vstack([domain.mesh[0] if domain.mesh is not None else domain.surface, problem.samples.targets])
    lo, hi = np.min(P, axis=0), np.max(P, axis=0)
    grow = around * float(np.linalg.norm(hi - lo)) + 1e-9 * max(1.0, float(np.max(np.abs(P))))
    return lo - grow, hi + grow
