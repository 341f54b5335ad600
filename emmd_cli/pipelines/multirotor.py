"""Gimballed multirotors: camera poses a two-axis gimbal can point, flown by a double integrator.

The same camera targets as the drone (:mod:`.drone`: occlusion-aware viewpoints at the stand-off, the
same kernels, clearance and zones), planned with :class:`emmd_cli.robots.multirotor.MultirotorRobot`:
horizontal speed, climb rate and acceleration bounds on a B-spline position, yaw and gimbal pitch rates,
the gimbal's pitch range, and no camera roll. Viewpoints the gimbal cannot point (a view steeper up
than the range allows) are tilted as occluded ones are. Lengths in the mesh's units, times in seconds,
angles in radians (``--gimbal-pitch`` in degrees, as gimbal datasheets give it).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

from emmd_cli import defaults
from emmd_cli.errors import InputError, positive
from emmd_cli.geometry import gimbal, lie
from emmd_cli.initial import initial_paths
from emmd_cli.kernels.warmup import warm_up
from emmd_cli.pipelines import camera
from emmd_cli.pipelines.point import LENGTH_RANGE, MOTION_MARGIN
from emmd_cli.pipelines.report import separation_metrics, solver_metrics
from emmd_cli.pipelines.types import GimbalOptions, Plan, PlanProblem
from emmd_cli.robots.double_integrator import control_points, timed, timed_step
from emmd_cli.robots.fleet import FleetRobot
from emmd_cli.robots.multirotor import MultirotorRobot
from emmd_cli.robots.room import ROOM_MARGIN
from emmd_cli.solver import restarts
from emmd_cli.solver.optimize import emmd_cost
from emmd_cli.solver.restoration import restore
from emmd_cli.solver.verdict import (check_accelerations, check_curve_clearance, check_curve_room, check_fixed,
                                     check_range, check_rates, check_separation, check_speeds, merge)
from emmd_cli.trajectory import Trajectory

check_request = camera.check_request  # what a camera robot needs of the request (fleets of any size)


SMALLEST_RATE_STEP = 1e-9  # radians per step: a smaller yaw or pitch rate x dt is refused
INITIAL_RATE_SHARE = 0.9   # the initial angles turn by at most this share of the rate bounds per step


def _gimbal_range(value) -> tuple[float, float]:
    """The gimbal pitch range in radians from [min, max] degrees (each from -90 to 90, min below max)."""
    lo, hi = (float(v) for v in value)
    if not (np.isfinite(lo) and np.isfinite(hi) and -90.0 <= lo < hi <= 90.0):
        raise InputError(f"--gimbal-pitch {lo:g},{hi:g}: give MIN,MAX degrees with -90 <= MIN < MAX <= 90 "
                         "(0 level, -90 straight down)")
    return float(np.radians(lo)), float(np.radians(hi))


def _options(problem: PlanProblem, spec, req) -> GimbalOptions:
    """Speeds, acceleration, rates and the gimbal range from the request, the spec and the defaults: max
    speed the step bound per dt, climb rate CLIMB_SHARE of it, acceleration full speed in ACCEL_STEPS steps,
    yaw and pitch rates the drone's turn per step per dt, the gimbal -90 to 30 degrees."""
    r, dt, extent = spec.robot, problem.dt, problem.domain.extent
    speed = positive("max-speed", req.max_speed) or r.max_speed or problem.step / dt
    climb = positive("max-climb-rate", req.max_climb_rate) or r.max_climb_rate or defaults.CLIMB_SHARE * speed
    accel = positive("max-accel", req.max_accel) or r.max_accel or speed / (defaults.ACCEL_STEPS * dt)
    for name, length in (("max-speed", speed * dt), ("max-climb-rate", climb * dt), ("max-accel", accel * dt * dt)):
        if not (np.isfinite(length) and length >= LENGTH_RANGE[0] * extent):
            raise InputError(f"--{name} x --dt{'^2' if name == 'max-accel' else ''} is {length:.3g}, under "
                             f"{LENGTH_RANGE[0]:g} x the domain's extent {extent:.3g}: the multirotor cannot move")
    cap = LENGTH_RANGE[1] * extent
    rates = []
    for name, value in (("max-yaw-rate", positive("max-yaw-rate", req.max_yaw_rate) or r.max_yaw_rate),
                        ("max-pitch-rate", positive("max-pitch-rate", req.max_pitch_rate) or r.max_pitch_rate)):
        rate = value or defaults.MAX_TURN / dt
        if not rate * dt >= SMALLEST_RATE_STEP:
            raise InputError(f"--{name} x --dt is {rate * dt:.3g} rad per step, under {SMALLEST_RATE_STEP:g}: the "
                             "camera could not turn")
        rates.append(float(min(rate, np.pi / dt)))
    pitch = req.gimbal_pitch if req.gimbal_pitch is not None else r.gimbal_pitch
    return GimbalOptions(max_speed=float(min(speed, cap / dt)), max_climb_rate=float(min(climb, cap / dt)),
                         max_accel=float(min(accel, cap / dt ** 2)), max_yaw_rate=rates[0], max_pitch_rate=rates[1],
                         pitch_range=_gimbal_range(defaults.GIMBAL_PITCH if pitch is None else pitch),
                         end_free=bool(r.end_free))


def build(problem: PlanProblem, spec, req) -> PlanProblem:
    """Camera options, the dynamics and the start (x, y, z or x, y, z, yaw, pitch in radians)."""
    start_value, angles = spec.robot.start, None
    if start_value is not None and np.size(start_value) == 5 and np.ndim(start_value) == 1:
        if problem.agents != 1:
            raise InputError("robot.start: a fleet starts at one x, y, z per agent (start angles are for one)")
        start_value, angles = list(start_value[:3]), (float(start_value[3]), float(start_value[4]))
    start = camera.fleet_starts(start_value, problem.agents)
    if spec.robot.end is not None:
        raise InputError("robot.end: a multirotor plan has no fixed end pose")
    options = _options(problem, spec, req)
    if angles is not None:
        lo, hi = options.pitch_range
        if not (np.all(np.isfinite(angles)) and lo <= angles[1] <= hi):
            raise InputError(f"robot.start: the pitch {angles[1]:g} rad is outside the gimbal's range "
                             f"{np.degrees(lo):g} to {np.degrees(hi):g} degrees")
        options = replace(options, start_angles=angles)
    cam = camera.options(problem, spec, req, turns=False)
    camera.check_apart(start, cam.min_separation)
    return replace(problem, start=start, camera=cam, gimbal=options, step=options.max_speed * problem.dt)


def kernels(problem: PlanProblem) -> tuple[str | None, ...]:
    """The kernel families :func:`solve` runs (:func:`emmd_cli.kernels.warmup.warm_up` names)."""
    cam = problem.camera
    return "pose", "tours", "segments", "softmin", "se3" if cam.kernel == "se3" and cam.sigma_roll is not None else None, \
        "polygon" if problem.airspace is not None else None


def initial_angles(views: np.ndarray, g: GimbalOptions, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Yaw and pitch (T,) along ``views`` (T, 3): the pitch clipped to the gimbal's range, both turned by at
    most INITIAL_RATE_SHARE of their rate bounds per step (the start angles first when given)."""
    yaw, pitch = gimbal.yaw_pitch(views)
    yaw, pitch = np.unwrap(yaw), np.clip(pitch, *g.pitch_range)
    if g.start_angles is not None:
        yaw = np.unwrap(np.concatenate([[g.start_angles[0]], yaw[1:]]))
        pitch[0] = g.start_angles[1]
    for angle, rate in ((yaw, g.max_yaw_rate), (pitch, g.max_pitch_rate)):
        b = INITIAL_RATE_SHARE * rate * dt
        for t in range(1, len(angle)):
            angle[t] = angle[t - 1] + np.clip(angle[t] - angle[t - 1], -b, b)
    return yaw, pitch


def _robot(problem: PlanProblem, fr: camera.CameraFrame, start_p) -> MultirotorRobot:
    """The robot in internal units, its bounds MOTION_MARGIN inside the stated ones."""
    g, dt, s = problem.gimbal, problem.dt, fr.scale
    keep = 1.0 - MOTION_MARGIN
    step, climb, accel = (keep * v for v in (g.max_speed * dt / s, g.max_climb_rate * dt / s, g.max_accel * dt * dt / s))
    lo, hi = g.pitch_range
    margin = ROOM_MARGIN * float(np.hypot(step, climb)) + accel / 8.0
    return MultirotorRobot(horizon=problem.horizon, dt=dt, step=step, climb=climb, accel=accel,
                           yaw_step=keep * g.max_yaw_rate * dt, pitch_step=keep * g.max_pitch_rate * dt,
                           pitch_range=(lo, hi), start=start_p,
                           start_angles=None if g.start_angles is None else np.asarray(g.start_angles),
                           start_velocity=None if g.start_velocity is None else np.asarray(g.start_velocity) / s,
                           end_free=g.end_free, clearance=fr.clearance, surface=fr.surface.copy(),
                           room=camera.room(problem, fr), room_margin=margin,
                           crossings=camera.crossings(problem, fr, margin), smoothness=problem.solver.smoothness)


def verdict_of(problem: PlanProblem, fr: camera.CameraFrame, robot: MultirotorRobot, z: np.ndarray):
    """The exact verdict: speeds (horizontal, climb) and accelerations at their stated bounds, the rests,
    the start, yaw and pitch rates, the gimbal range, and (:func:`camera.verdict`) clearance along every
    chord and zones; the curve between the knots kept clear too."""
    g, dt = problem.gimbal, problem.dt
    P, V, yaw, pitch = states(robot, fr, z)
    checks = [check_speeds(V[:, :2], g.max_speed), check_speeds(V[:, 2:], g.max_climb_rate, name="climb_rate"),
              check_accelerations(V, dt, g.max_accel), check_rates("yaw_rate", yaw, g.max_yaw_rate * dt),
              check_rates("pitch_rate", pitch, g.max_pitch_rate * dt),
              check_range("gimbal_pitch", pitch, *g.pitch_range),
              check_fixed("start velocity", V[0] * dt, np.zeros(3) if g.start_velocity is None
                          else np.asarray(g.start_velocity) * dt, problem.step, 0)]
    if not g.end_free:
        checks.append(check_fixed("at rest", V[-1] * dt, np.zeros(3), problem.step, len(V) - 1))
    if problem.start is not None:
        checks.append(check_fixed("start", P[0], problem.start[0], problem.step, 0))
    if np.all(np.isfinite(P)) and np.all(np.isfinite(V)):
        if problem.camera.clearance > 0:
            checks.append(check_curve_clearance(P, V, dt, fr.query, problem.camera.clearance))
        if problem.airspace is not None:
            checks.append(check_curve_room(P, V, dt, problem.airspace.room, problem.step))
    return camera.verdict(problem, fr, P, checks)


def states(robot: MultirotorRobot, fr: camera.CameraFrame, z: np.ndarray):
    """Knot positions and velocities (T, 3) in domain units, yaw and pitch (T,) radians."""
    P, V = robot.knots(z)
    _, yaw, pitch = robot.split(z)
    return P * fr.scale + fr.centre, V * fr.scale, yaw, pitch


def motion_metrics(P: np.ndarray, V: np.ndarray, R: np.ndarray, yaw: np.ndarray, pitch: np.ndarray,
                   g: GimbalOptions, dt: float) -> dict:
    """The largest horizontal speed, climb rate (length/s), acceleration (length/s^2), yaw and pitch
    rates (rad/s), the pitch range used and the largest camera roll (radians), with their bounds."""
    return {"max_speed": float(np.max(np.linalg.norm(V[:, :2], axis=1))), "max_speed_bound": g.max_speed,
            "max_climb_rate": float(np.max(np.abs(V[:, 2]))), "max_climb_rate_bound": g.max_climb_rate,
            "max_accel": float(np.max(np.linalg.norm(np.diff(V, axis=0), axis=1)) / dt), "max_accel_bound": g.max_accel,
            "max_yaw_rate": float(np.max(np.abs(np.diff(yaw))) / dt), "max_yaw_rate_bound": g.max_yaw_rate,
            "max_pitch_rate": float(np.max(np.abs(np.diff(pitch))) / dt), "max_pitch_rate_bound": g.max_pitch_rate,
            "gimbal_pitch_range": [float(pitch.min()), float(pitch.max())], "gimbal_pitch_bounds": list(g.pitch_range),
            "max_roll": float(np.max(np.abs(gimbal.roll(R))))}


def _initial_fleet(problem: PlanProblem, fr: camera.CameraFrame, robots: list, targets, views, weights, starts,
                   seed: int, moving=None, roadmap=None) -> list[np.ndarray]:
    """Initial variables of every agent: tours through spread targets shared out among the agents
    (:func:`emmd_cli.initial.initial_paths`), sized to and flown at a timing the multirotor can fly
    (:func:`emmd_cli.robots.double_integrator.timed`), each agent looking as its nearest target does; in a
    moving world (``moving(t)``: the targets' weights at t seconds) :func:`camera.following`."""
    rng = np.random.default_rng(seed + 1)
    r0 = robots[0]
    speed = min(r0.step, r0.climb)
    timing = (0.9 * speed, 0.9 * r0.accel, starts is not None and r0.start_velocity is None, not r0.end_free)
    step = timed_step(speed, problem.horizon - 1, *timing)  # the tour fits the timing
    if moving is None:
        retour = None if roadmap is None else (
            lambda: camera.roadmap_tours(problem, fr, roadmap(), targets, weights, len(robots), step, seed, starts))
        P0 = camera.clear_tours(initial_paths(targets, weights, len(robots), problem.horizon, step, rng, starts,
                                              blocked=camera.chord_blocker(fr)), fr, step, retour,
                                camera.room(problem, fr))
        P0 = timed(P0, *timing, keep_end=False)
    else:
        P0 = camera.following(problem, targets, moving, len(robots), starts, rng)
    usable = np.flatnonzero(weights > 0)
    tree = cKDTree(targets[usable])
    out = []
    for a, robot in enumerate(robots):
        C0 = control_points(P0[a][None])[0]
        if starts is not None:
            C0[0], C0[1] = robot.start_points
        yaw, pitch = initial_angles(views[usable[tree.query(P0[a])[1]]], problem.gimbal, problem.dt)
        out.append(robot.pack(C0, yaw, pitch))
    return out


def _flight(problem: PlanProblem) -> camera.Flight:
    """The flight's set-up (:func:`camera.flight`) with the viewpoints the gimbal can point."""
    lo, hi = problem.gimbal.pitch_range

    def pointable(V):
        pitch = gimbal.yaw_pitch(V)[1]
        return (pitch >= lo) & (pitch <= hi)

    return camera.flight(problem, pointable)


def solve(problem: PlanProblem, progress=None, log=None) -> Plan:
    """AL-NCG over control points, yaw and pitch of one multirotor, or of a fleet (A agents in one time
    average, ``min_separation`` apart along every step, each with its own start); the exact verdict of every
    agent and of the separation; seen share, exact clearance and the motion in the metrics."""
    warm_up(*kernels(problem))
    A, T, g = problem.agents, problem.horizon, problem.gimbal
    t0 = time.perf_counter()
    fl = _flight(problem)
    fr, targets, views, starts = fl.frame, fl.targets, fl.seen_from.views, fl.starts
    H = problem.history  # --flown: the poses flown before the fixed start (h, 7), or None
    tour_weights, obj = camera.goal(problem, fl, H)

    shared = {}  # the roadmap round the structure, built when a start needs it

    def prepare(seed):
        robots = [_robot(problem, fr, None if starts is None else starts[a]) for a in range(A)]

        def roadmap():
            if "roadmap" not in shared:
                shared["roadmap"] = camera.camera_roadmap(fr, camera.room(problem, fr), robots[0].room_margin)
            return shared["roadmap"]

        z0 = _initial_fleet(problem, fr, robots, targets, views, tour_weights, starts, seed,
                            camera.moving_weights(problem, fl), roadmap)
        if A == 1:
            return restarts.Start(robots[0], lambda f: emmd_cost(robots[0], obj, T), z0[0])
        fleet = FleetRobot(robots, problem.camera.min_separation / fr.scale, margin=robots[0].accel / 4.0)
        return restarts.Start(fleet, lambda f: emmd_cost(fleet, obj, A * T), fleet.pack(z0))

    res = restarts.run(prepare, problem.solver, progress=progress, log=log)
    robot = res.start.robot
    agents = [robot] if A == 1 else robot.agents
    parts = (lambda z: [z]) if A == 1 else robot.split

    def verdict(z):
        verdicts, P, V = [], [], []
        for a, (r, za) in enumerate(zip(agents, parts(z))):
            own = replace(problem, start=None if problem.start is None else problem.start[a:a + 1])
            verdicts.append(verdict_of(own, fr, r, za))
            Pa, Va, _, _ = states(r, fr, za)
            P.append(Pa)
            V.append(Va)
        if A == 1:
            return verdicts[0]
        return merge(verdicts, check_separation(P, problem.camera.min_separation, V, problem.dt), problem.solver.tol)

    def segment_u(z):
        return np.concatenate([fr.segment_u(r.knots(za)[0]) for r, za in zip(agents, parts(z))])

    z, verdict_, rounds = restore(robot, res.outcome.z, verdict, fr.exact(), segment_u, problem.solver.tol)
    seconds = time.perf_counter() - t0
    rows = [states(r, fr, za) for r, za in zip(agents, parts(z))]
    P, V = np.stack([r[0] for r in rows]), np.stack([r[1] for r in rows])
    yaw, pitch = np.stack([r[2] for r in rows]), np.stack([r[3] for r in rows])
    R = gimbal.camera_rotation(yaw, pitch)
    per = [motion_metrics(P[a], V[a], R[a], yaw[a], pitch[a], g, problem.dt) for a in range(A)]
    motion = {k: (max(m[k] for m in per) if k.startswith("max_") else per[0][k]) for k in per[0]}
    motion["gimbal_pitch_range"] = [min(m["gimbal_pitch_range"][0] for m in per),
                                    max(m["gimbal_pitch_range"][1] for m in per)]
    if H is None:
        scored = camera.flight_metrics(problem, fl, P, R, V)
    else:  # all that was flown (the flown part's curves not rebuilt: zones' room at the waypoints and chords)
        scored = camera.flight_metrics(problem, fl, *camera.flown_poses(H, P[0], R[0]))
    metrics = {**scored, **motion, **solver_metrics(problem, res, verdict_, rounds, seconds)}
    if A > 1:
        metrics.update(separation_metrics(P, problem.camera.min_separation))
    traj = Trajectory("multirotor", np.concatenate([P, lie.quat_from_matrix(R)], axis=2), dt=problem.dt, velocities=V,
                      gimbal=np.stack([gimbal.wrap(yaw), pitch], axis=2))
    if H is not None:  # the new steps after the last flown pose (the plan's fixed first, at its velocity)
        metrics.update(history_steps=len(H) + 1, new_steps=T - 1)
        traj = Trajectory("multirotor", traj.states[:, 1:], dt=problem.dt, velocities=V[:, 1:],
                          gimbal=traj.gimbal[:, 1:], t0=(len(H) + 1) * problem.dt)
    return Plan(trajectory=traj, problem=problem, metrics=metrics, config=problem.config())
