"""Receding-horizon replanning for a drone or a multirotor: windows of W camera poses planned again after every
batch of executed states (see :mod:`emmd_cli.pipelines.replan` for the point robot's loop and the message
format). :class:`MultirotorReplanner` is the drone's loop with the multirotor's states, robot and verdict.

States are poses ``x, y, z, qw, qx, qy, qz`` (domain units, unit quaternions). The occlusion-aware viewpoints
(:func:`emmd_cli.pipelines.camera.flight`) are computed once; the executed poses are fixed history in the pose
kernel's time average (positions and views as targets of weight -1/n, as ``--flown`` does), and each window
starts at the last executed pose (its position and rotation held). A window is warm-started from the previous
one moved on by what was executed (its new tail retracing its last poses), then solved by AL-NCG with the
final projection and the exact restoration of a drone's plan: the window's verdict is exact (every step and
turn, the clearance to the triangles at the waypoints and along the chords, zones). A window the restoration
leaves infeasible gives way to that warm start when its exact verdict is feasible. The reported MMD^2 is of
everything executed plus the window, against the normal target poses of every sample (the drone's ``mmd2``)
weighted by the utility as known: a hidden term of the spec (``reveal_radius``) joins it once a camera position
is executed within its radius (of a gaussian's centre, of a region's box). In a moving world (a gaussian with
``path`` and ``speed``) each window's pose is held against the utility of its time, the executed poses still
fixed history of the average (unlike the point robot's loop: a camera's background coverage is worth keeping),
and the reported MMD^2 is the window's against the utility at its middle time.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.geometry import gimbal, lie
from emmd_cli.pipelines import camera, drone, multirotor
from emmd_cli.pipelines.replan import WINDOW_ITER, Window, answered, or_moved_on, retraced, shifted
from emmd_cli.pipelines.types import PlanProblem
from emmd_cli.trajectory import Trajectory
from emmd_cli.robots.drone import DroneRobot
from emmd_cli.robots.room import ROOM_MARGIN
from emmd_cli.solver.optimize import emmd_cost, optimize
from emmd_cli.solver.restoration import restore
from emmd_cli.solver.verdict import check_fixed, check_steps, check_turns

WIDTH = 7  # x, y, z, qw, qx, qy, qz


class DroneReplanner:
    """Windows of ``window`` poses for one drone's problem (its viewpoints, bandwidths, step, turn, clearance)."""

    kind, width = "drone", WIDTH

    def __init__(self, problem: PlanProblem, window: int, iterations: int = WINDOW_ITER):
        if problem.robot != self.kind or problem.agents != 1:
            raise InputError(f"the {self.kind}'s replanning loop plans one {self.kind}")
        if problem.camera.kernel != "pose":
            raise InputError(f"the {self.kind}'s replanning loop is built for the pose kernel (--kernel pose) so far")
        if window < 1:
            raise InputError(f"--window must be at least 1, got {window}")
        self.window, self.iterations = int(window), int(iterations)
        self.problem = replace(problem, horizon=self.window + 1)
        self.flight = self._flight()  # the viewpoints, once
        self.history = np.zeros((0, WIDTH))  # the executed poses
        self.start = None if problem.start is None else problem.start[0].copy()
        self.start_rotation = problem.camera.start_rotation
        self._P = self._R = None  # the last window's poses, internal units
        self.reveals = problem.samples.reveals  # the spec's terms unknown until seen, or None
        self.known: frozenset[int] = frozenset()  # those revealed so far
        self.revealed: list[tuple[int, int]] = []  # (term, executed poses when it was revealed)
        self.weights_at = problem.samples.weights_at  # t -> weights of a moving world, or None
        if self.weights_at is not None and self.reveals is not None:  # moving, and learned as it is seen
            self.weights_at = lambda t: self.reveals.weights(t, self.known)
        self._know(problem.weights if self.reveals is None else self.reveals.weights(0.0, self.known))

    def _know(self, weights: np.ndarray) -> None:
        """The world as known: the samples' weights (M,), for the viewpoints planned for (those without one
        keep zero) and for the reported MMD^2."""
        problem, fl = self.problem, self.flight
        usable = np.where(fl.seen_from.usable, weights, 0.0)
        if usable.sum() <= 0:  # what is known lies only where no viewpoint sees: plan for what can be seen
            usable = fl.seen_from.usable.astype(float)
        self.flight = replace(fl, weights=usable / usable.sum())
        self._scorer = camera.objective(problem.targets, fl.frame.views, weights / weights.sum(), problem.sigma,
                                        problem.camera)

    def _flight(self) -> camera.Flight:
        return camera.flight(self.problem)

    def as_trajectory(self, rows: np.ndarray) -> Trajectory:
        """Executed poses (T, 7) as a drone's trajectory."""
        return Trajectory("drone", rows[None], self.problem.dt)

    def execute(self, states: np.ndarray) -> None:
        """Append executed states (k, width) to the history; the next window starts at the last of them."""
        states = np.asarray(states, dtype=float).reshape(-1, self.width)
        if not np.all(np.isfinite(states)):
            raise InputError("executed states must be finite")
        norms = np.linalg.norm(states[:, 3:7], axis=1)
        if np.any(norms < 1e-9):
            raise InputError("an executed pose's quaternion qw, qx, qy, qz is zero")
        if not len(states):
            return
        poses = np.concatenate([states[:, :3], states[:, 3:7] / norms[:, None]], axis=1)
        self.history = np.vstack([self.history, poses])
        self.start, self.start_rotation = poses[-1, :3].copy(), lie.matrix_from_quat(poses[-1, 3:])
        self._arrived(states[-1], min(len(states), self.window))
        if self.reveals is not None:  # a hidden term within its radius of a camera position becomes known
            now = self.problem.dt * (len(self.history) - 1)
            new = self.reveals.by(states[:, :3], now) - self.known
            if new:
                self.known |= new
                self.revealed += [(j, len(self.history)) for j in sorted(new)]
                self._know(self.reveals.weights(now, self.known))

    def _arrived(self, last: np.ndarray, k: int) -> None:
        """The last window moved on by the k states executed (its first pose the last executed one)."""
        if self._P is not None:
            self._P = shifted(self._P, k, self.flight.frame.internal(self.start))
            self._R = self._R[retraced(len(self._R), k)]
            self._R[0] = self.start_rotation

    @property
    def now(self) -> float:
        """Seconds at the window's first pose (the last executed one, or the start)."""
        return self.problem.dt * max(0, len(self.history) - 1)

    def _goal(self) -> tuple:
        """The window's initial-tour weights and objective (:func:`camera.goal`): the viewpoints, with the
        history but its last pose (the window's fixed first) as fixed points of the average; in a moving world
        each pose against the utility of its time."""
        H = self.history[:-1] if self.start is not None and len(self.history) else self.history
        world = replace(self.problem, samples=replace(self.problem.samples, weights_at=self.weights_at))
        return camera.goal(world, self.flight, H, t0=self.now)

    def _moving(self):
        """In a moving world, t -> the viewpoint weights t seconds after the window's first pose (the first
        window's initial path follows them); else None."""
        at, fl, now = self.weights_at, self.flight, self.now
        return None if at is None else (lambda t: camera.seen_weights(fl, at(now + t)))

    def _mmd2(self, whole: np.ndarray, window: np.ndarray) -> float:
        """The MMD^2 of the executed poses plus the window (rows x, y, z, qw, qx, qy, qz) against the utility as
        known; in a moving world the window's alone against the utility at its middle time."""
        if self.weights_at is None:
            return float(self._scorer.mmd2_poses(whole[:, :3], lie.matrix_from_quat(whole[:, 3:])))
        problem = self.problem
        at = self.weights_at(self.now + 0.5 * (len(window) - 1) * problem.dt)
        scorer = camera.objective(problem.targets, self.flight.frame.views, at / at.sum(), problem.sigma,
                                  problem.camera)
        return float(scorer.mmd2_poses(window[:, :3], lie.matrix_from_quat(window[:, 3:7])))

    def plan(self, deadline_ms: float | None = None) -> Window:
        """The next window from the last executed pose (warm-started), its exact verdict and the MMD^2 of
        history plus window."""
        t0 = time.perf_counter()
        problem, fl = self.problem, self.flight
        fr, cam, n = fl.frame, problem.camera, self.window + 1
        tour, obj = self._goal()
        start_p = None if self.start is None else fr.internal(self.start)
        first = self._P is None
        if first:  # the first window from scratch (its tour where the history, if any, left gaps)
            own = replace(problem, camera=replace(cam, start_rotation=self.start_rotation))
            P0, R0 = drone.initial_poses(own, fr, fl.targets, fl.seen_from.views, tour,
                                         None if start_p is None else start_p[None], problem.solver.seed,
                                         self._moving())[0]
        else:
            P0, R0 = self._P, self._R
        robot = DroneRobot(horizon=n, step=problem.step / fr.scale, turn=cam.turn, Rbar=R0.copy(),
                           fixed_position=start_p, fixed_rotation=self.start_rotation is not None,
                           clearance=fr.clearance, surface=fr.surface.copy(), smooth_p=problem.solver.smoothness,
                           smooth_r=problem.solver.smoothness, room=camera.room(problem, fr),
                           room_margin=ROOM_MARGIN * problem.step / fr.scale)
        settings = replace(problem.solver, max_iter=problem.solver.max_iter if first else self.iterations,
                           deadline=None if deadline_ms is None else time.monotonic() + deadline_ms / 1000.0)
        res = optimize(robot, lambda f: emmd_cost(robot, obj, n), robot.pack(P0, np.zeros_like(P0)), settings)

        def verdict_of(z):
            P, R = robot.poses(z)
            P = P * fr.scale + fr.centre
            checks = [check_steps(P, problem.step), check_turns(R, cam.turn)]
            if self.start is not None:
                checks.append(check_fixed("start", P[0], self.start, problem.step, 0))
            return camera.verdict(problem, fr, P, checks)

        z, verdict, _ = restore(robot, res.z, verdict_of, fr.exact(), lambda z: fr.segment_u(robot.poses(z)[0]),
                                problem.solver.tol)
        if not first:
            z, verdict = or_moved_on(z, verdict, robot.pack(P0, np.zeros_like(P0)), verdict_of)
        P, R = robot.poses(z)
        self._P, self._R = P.copy(), R.copy()
        X = np.concatenate([P * fr.scale + fr.centre, lie.quat_from_matrix(R)], axis=1)
        new = X[1:] if self.start is not None else X  # from a free start the first pose is where to begin
        whole = np.vstack([self.history, new]) if len(self.history) else X
        return Window(states=new, mmd2=self._mmd2(whole, X), solve_ms=1e3 * (time.perf_counter() - t0),
                      feasible=bool(verdict.feasible))

    message = answered


class MultirotorReplanner(DroneReplanner):
    """Windows of ``window`` states for one gimballed multirotor (:mod:`emmd_cli.pipelines.multirotor`):
    states are the CSV's columns but t, ``x, y, z, qw, qx, qy, qz, yaw, gimbal_pitch, vx, vy, vz``; each window
    starts at the last executed position, yaw, pitch and velocity (its first two control points fixed,
    :attr:`emmd_cli.robots.multirotor.MultirotorRobot.start_points`), with the multirotor's exact verdict
    (speeds, climb, acceleration, rates, the gimbal's range, clearance along the curves and the chords)."""

    kind, width = "multirotor", 12

    def __init__(self, problem: PlanProblem, window: int, iterations: int = WINDOW_ITER):
        self._z = None  # the last window's variables (control points, yaw, pitch), internal units
        self.angles = problem.gimbal.start_angles
        self.velocity = None
        super().__init__(problem, window, iterations)

    def _flight(self) -> camera.Flight:
        return multirotor._flight(self.problem)

    def _arrived(self, last: np.ndarray, k: int) -> None:
        g = self.problem.gimbal
        yaw, pitch, v = float(last[7]), float(last[8]), last[9:12]
        if not g.pitch_range[0] - 1e-9 <= pitch <= g.pitch_range[1] + 1e-9:
            raise InputError(f"an executed gimbal pitch {pitch:g} rad is outside the gimbal's range")
        if np.linalg.norm(v[:2]) > g.max_speed * (1 + 1e-6) or abs(v[2]) > g.max_climb_rate * (1 + 1e-6):
            raise InputError("an executed velocity is beyond --max-speed or --max-climb-rate")
        self.angles, self.velocity = (yaw, float(np.clip(pitch, *g.pitch_range))), tuple(float(c) for c in v)
        if self._z is not None:  # control points, yaw and pitch moved on; the fixed start from the state
            robot = self._z[0]
            C, yaw_w, pitch_w = robot.split(self._z[1])
            n = self.window + 1
            C, yaw_w, pitch_w = C[retraced(n + 1, k)], yaw_w[retraced(n, k)], pitch_w[retraced(n, k)]
            yaw_w = yaw_w + (self.angles[0] - yaw_w[0])  # the window's yaws turned to continue the executed one
            pitch_w[0] = self.angles[1]
            self._z = (robot, robot.pack(C, yaw_w, pitch_w))

    def as_trajectory(self, rows: np.ndarray) -> Trajectory:
        """Executed rows (T, 12) as a multirotor's trajectory (poses, yaw and pitch, velocities)."""
        return Trajectory("multirotor", rows[None, :, :7], self.problem.dt, velocities=rows[None, :, 9:12],
                          gimbal=rows[None, :, 7:9])

    def plan(self, deadline_ms: float | None = None) -> Window:
        """The next window from the last executed state (warm-started), its exact verdict and the MMD^2 of
        history plus window."""
        t0 = time.perf_counter()
        problem, fl = self.problem, self.flight
        fr, n = fl.frame, self.window + 1
        tour, obj = self._goal()
        g = replace(problem.gimbal, start_angles=self.angles, start_velocity=self.velocity)
        own = replace(problem, gimbal=g, start=None if self.start is None else self.start[None])
        start_p = None if self.start is None else fr.internal(self.start)
        robot = multirotor._robot(own, fr, start_p)
        first = self._z is None
        if first:
            z0 = multirotor._initial_fleet(own, fr, [robot], fl.targets, fl.seen_from.views, tour,
                                           None if start_p is None else start_p[None], problem.solver.seed,
                                           self._moving())[0]
        else:
            C, yaw, pitch = self._z[0].split(self._z[1])
            if start_p is not None:
                C = C.copy()
                C[0], C[1] = robot.start_points
            z0 = robot.pack(C, yaw, pitch)
        settings = replace(problem.solver, max_iter=problem.solver.max_iter if first else self.iterations,
                           deadline=None if deadline_ms is None else time.monotonic() + deadline_ms / 1000.0)
        res = optimize(robot, lambda f: emmd_cost(robot, obj, n), z0, settings)
        z, verdict, _ = restore(robot, res.z, lambda z: multirotor.verdict_of(own, fr, robot, z), fr.exact(),
                                lambda z: fr.segment_u(robot.knots(z)[0]), problem.solver.tol)
        if not first:
            z, verdict = or_moved_on(z, verdict, z0, lambda z: multirotor.verdict_of(own, fr, robot, z))
        self._z = (robot, z)
        P, V, yaw, pitch = multirotor.states(robot, fr, z)
        R = gimbal.camera_rotation(yaw, pitch)
        X = np.concatenate([P, lie.quat_from_matrix(R), gimbal.wrap(yaw)[:, None], pitch[:, None], V], axis=1)
        new = X[1:] if self.start is not None else X
        whole = np.vstack([self.history, new[:, :7]]) if len(self.history) else X[:, :7]
        return Window(states=new, mmd2=self._mmd2(whole, X[:, :7]), solve_ms=1e3 * (time.perf_counter() - t0),
                      feasible=bool(verdict.feasible))

