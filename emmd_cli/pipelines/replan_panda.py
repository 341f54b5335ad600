"""Receding-horizon replanning for one Panda: windows of W joint configurations planned again after every batch
of executed states (see :mod:`emmd_cli.pipelines.replan` for the message format, :mod:`.replan_camera` for the
flying cameras' loops).

States are the Panda CSV's columns but t: ``q1..q7`` (radians) then the camera pose ``x, y, z, qw, qx, qy, qz``
(metres). Only the joint angles of an executed state are read: its camera pose is their forward kinematics.
The target poses (within reach, clear of the object, outside the zones) are computed once; the executed
cameras are fixed history of the pose kernel's time average (:func:`emmd_cli.pipelines.camera.history_goal`),
and each window starts at the last executed joint angles with the ones before them bounding its first
acceleration (:attr:`emmd_cli.robots.panda.PandaRobot.before`), so Franka's velocity and acceleration limits
hold across every seam. The first window starts from a sweep through viewpoints (as a Panda plan's); later
ones from the last window moved on by what was executed (its new tail retracing its last steps). Each is
solved by AL-NCG, projected and restored against the Panda's exact verdict (joint limits, velocities,
accelerations, the camera's clearance to the triangles along every segment, zones); one the restoration
leaves infeasible gives way to its warm start when that one is exactly feasible. The reported MMD^2 is of the
executed cameras plus the window's against every target, weighted by the utility as known: a hidden term
(``reveal_radius``) joins it once a camera position is executed within its radius.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.geometry import lie
from emmd_cli.kernels.kinematics import forward
from emmd_cli.pipelines import camera, panda
from emmd_cli.pipelines.replan import WINDOW_ITER, Window, answered, or_moved_on, shifted
from emmd_cli.pipelines.types import PlanProblem
from emmd_cli.robots.panda import Q_MAX, Q_MIN, V_MAX
from emmd_cli.solver.optimize import emmd_cost, optimize
from emmd_cli.trajectory import Trajectory

WIDTH = 14  # q1..q7, x, y, z, qw, qx, qy, qz


class PandaReplanner:
    """Windows of ``window`` joint configurations for one arm's problem (its targets, bandwidth, limits)."""

    kind, width = "panda", WIDTH

    def __init__(self, problem: PlanProblem, window: int, iterations: int = WINDOW_ITER):
        if problem.robot != "panda" or problem.agents != 1:
            raise InputError("the Panda's replanning loop plans one arm")
        if problem.camera.kernel != "pose":
            raise InputError("the Panda's replanning loop is built for the pose kernel (--kernel pose) so far")
        if window < 1:
            raise InputError(f"--window must be at least 1, got {window}")
        self.window, self.iterations = int(window), int(iterations)
        self.problem = replace(problem, horizon=self.window + 1)
        self.frame = camera.frame(self.problem)
        self.usable = camera.usable_targets(self.problem, self.frame, panda.reachable_targets(self.problem),
                                            "reachable target pose")
        arm = problem.panda
        self.history = np.zeros((0, 7))  # the executed joint angles
        self.cameras = np.zeros((0, 7))  # their camera poses x, y, z, qw, qx, qy, qz
        self.start, self.before = arm.joint_start.copy(), arm.joint_before
        self._Q = None  # the last window's joint angles (W + 1, 7)
        self.reveals = problem.samples.reveals
        self.known: frozenset[int] = frozenset()
        self.revealed: list[tuple[int, int]] = []
        self._know(problem.weights if self.reveals is None else self.reveals.weights(0.0, self.known))

    def _know(self, weights: np.ndarray) -> None:
        """The world as known: the samples' weights (M,), zero where no camera may be or reach (for the
        objective) and as they are (for the reported MMD^2)."""
        problem = self.problem
        self.weights = camera.on_usable(weights, self.usable)
        self._scorer = camera.objective(problem.targets, self.frame.views, weights / weights.sum(), problem.sigma,
                                        problem.camera)

    def _poses(self, Q: np.ndarray) -> np.ndarray:
        """Camera poses (n, 7) x, y, z, qw, qx, qy, qz (metres) of joint angles Q (n, 7)."""
        P, R, _ = forward(np.ascontiguousarray(Q, dtype=float), self.problem.panda.tool)
        return np.concatenate([P, lie.quat_from_matrix(R)], axis=1)

    def as_trajectory(self, rows: np.ndarray) -> Trajectory:
        """Executed rows (T, 14) as a Panda's trajectory."""
        return Trajectory("panda", rows[None], self.problem.dt)

    def execute(self, states: np.ndarray) -> None:
        """Append executed states (k, 14) to the history; the next window starts at the last of them, the one
        before it (or the window's start) bounding its first acceleration."""
        states = np.asarray(states, dtype=float).reshape(-1, self.width)
        if not np.all(np.isfinite(states)):
            raise InputError("executed states must be finite")
        if not len(states):
            return
        Q = states[:, :7]
        if np.any(Q < Q_MIN - 1e-9) or np.any(Q > Q_MAX + 1e-9):
            raise InputError("executed joint angles are outside the Panda's joint limits")
        chain = np.vstack([self.start, Q])
        if np.any(np.abs(np.diff(chain, axis=0)) > V_MAX * self.problem.dt * (1 + 1e-6)):
            raise InputError("an executed step moves a joint faster than its velocity limit")
        self.history = np.vstack([self.history, Q])
        self.cameras = np.vstack([self.cameras, self._poses(Q)])
        self.start, self.before = chain[-1].copy(), chain[-2].copy()
        k = min(len(Q), self.window)
        if self._Q is not None:
            self._Q = shifted(self._Q, k, self.start)
        if self.reveals is not None:  # a hidden term within its radius of a camera position becomes known
            now = self.problem.dt * (len(self.history) - 1)
            new = self.reveals.by(self.cameras[-len(Q):, :3], now) - self.known
            if new:
                self.known |= new
                self.revealed += [(j, len(self.history)) for j in sorted(new)]
                self._know(self.reveals.weights(now, self.known))

    def plan(self, deadline_ms: float | None = None) -> Window:
        """The next window from the last executed joint angles (warm-started), its exact verdict and the MMD^2
        of the executed cameras plus the window's."""
        t0 = time.perf_counter()
        problem, fr, n = self.problem, self.frame, self.window + 1
        own = replace(problem, panda=replace(problem.panda, joint_start=self.start, joint_before=self.before))
        robot = panda._robot(own, fr)
        H = self.cameras[:-1] if len(self.cameras) > 1 else None  # the last is the window's first
        tour, obj = camera.target_goal(own, fr, fr.targets, fr.views, self.weights, self.usable, H)
        first = self._Q is None
        z0 = (panda._sweep(own, fr, tour, robot, problem.solver.seed) if first else self._Q).ravel()
        settings = replace(problem.solver, max_iter=problem.solver.max_iter if first else self.iterations,
                           deadline=None if deadline_ms is None else time.monotonic() + deadline_ms / 1000.0)
        res = optimize(robot, lambda f: emmd_cost(robot, obj, n), z0, settings)
        z, verdict, _ = panda.restored(own, fr, robot, res.z)
        if not first:
            z, verdict = or_moved_on(z, verdict, z0, lambda z: panda.verdict_of(own, fr, robot, z))
        Q = robot.joints(z)
        self._Q = Q.copy()
        X = np.concatenate([Q, self._poses(Q)], axis=1)
        new = X[1:]  # the first is the fixed start (the last executed state)
        whole = np.vstack([self.cameras, new[:, 7:]]) if len(self.cameras) else X[:, 7:]
        mmd2 = self._scorer.mmd2_poses(whole[:, :3], lie.matrix_from_quat(whole[:, 3:]))
        return Window(states=new, mmd2=float(mmd2), solve_ms=1e3 * (time.perf_counter() - t0),
                      feasible=bool(verdict.feasible))

    message = answered
