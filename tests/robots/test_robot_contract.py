"""The Robot protocol, checked for every robot (as jaxlie's group axioms): finite-difference checks of
the running cost, every constraint block and the chain rule through the poses; violation zero on a
feasible point and positive off it; re-centring and freezing leave the functions unchanged."""

import numpy as np
import pytest

from emmd_cli.geometry import lie
from emmd_cli.geometry.clearance import SurfaceDistance
from emmd_cli.diagnostics import check_gradient, check_jacobian
from emmd_cli.objective import EMMD, SE3EMMD, PoseEMMD
from emmd_cli.robots.double_integrator import DoubleIntegratorRobot
from emmd_cli.robots.drone import DroneRobot
from emmd_cli.robots.panda import READY, PandaRobot
from emmd_cli.robots.point import PointRobot


def _sphere(rng, n=300, radius=3.0, centre=(0.0, 0.0, 0.0)):
    """A sphere known by samples, with its exact inside test."""
    nrm = rng.normal(size=(n, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    centre = np.asarray(centre, dtype=float)
    return SurfaceDistance(centre + radius * nrm, nrm, lambda X: np.linalg.norm(X - centre, axis=1) < radius)


def point(rng):
    robot = PointRobot(agents=2, horizon=7, dim=3, step=0.3, start=np.zeros((2, 3)), end=np.full((2, 3), 0.5),
                       lo=-np.ones(3), hi=2 * np.ones(3), smoothness=0.1)
    line = np.linspace(0.0, 0.5, 7)[:, None] * np.ones(3)
    return robot, rng.normal(size=2 * 7 * 3), np.stack([line, line]).ravel(), EMMD(rng.normal(size=(40, 3)), np.full(40, 1 / 40), 0.8)


def point_free(rng):
    robot = PointRobot(agents=1, horizon=5, dim=2, step=1.0)
    return robot, rng.normal(size=10), np.zeros(10), EMMD(rng.normal(size=(30, 2)), np.full(30, 1 / 30), 0.5)


def point_zones(rng):
    """A point robot kept out of a box and inside an L-shaped fence (the signed room is piecewise smooth:
    finite differences hold away from its kinks, which random points miss)."""
    from emmd_cli.geometry.airspace import Airspace
    from emmd_cli.geometry.zones import Box, Prism

    space = Airspace(zones=(Box(np.array([0.4, 0.4]), np.array([0.8, 0.9])),),
                     fence=Prism(np.array([[-3, -3], [3, -3], [3, 0.5], [0.5, 0.5], [0.5, 3], [-3, 3]], float)))
    robot = PointRobot(agents=2, horizon=6, dim=2, step=0.1, room=space.room, room_margin=0.01, smoothness=0.1)
    feasible = np.stack([np.linspace([-1.0, -1.0], [-0.6, -1.0], 6)] * 2).ravel()
    # steps too long, every segment well clear of the kinks of the room (the box's and the fence's
    # boundaries and medial axes), where finite differences hold
    z = feasible + 0.15 * rng.normal(size=feasible.shape)
    return robot, z, feasible, EMMD(rng.normal(size=(30, 2)), np.full(30, 1 / 30), 0.5)


def unicycle(rng, radius=0.3):
    from emmd_cli.geometry.airspace import Airspace
    from emmd_cli.geometry.zones import Box
    from emmd_cli.robots.unicycle import UnicycleRobot

    space = Airspace(zones=(Box(np.array([2.0, 2.0]), np.array([3.0, 3.0])),))
    robot = UnicycleRobot(agents=2, horizon=6, step=0.3, turn=0.6, radius=radius, start=np.zeros((2, 2)),
                          start_heading=np.zeros(2), end=np.array([[1.0, 0.0], [1.0, 0.0]]), room=space.room,
                          room_margin=0.02, smoothness=0.1)
    feasible = np.zeros((2, 6, 3))
    feasible[..., 0] = np.linspace(0.0, 1.0, 6)  # straight along x at heading 0, to the end
    z = feasible + 0.1 * rng.normal(size=feasible.shape)
    return robot, z.ravel(), feasible.ravel(), EMMD(rng.normal(size=(30, 2)), np.full(30, 1 / 30), 0.5)


def double_integrator(rng, end_free=False):
    from emmd_cli.geometry.airspace import Airspace
    from emmd_cli.geometry.zones import Box

    space = Airspace(zones=(Box(np.array([3.0, 3.0]), np.array([4.0, 4.0])),))
    robot = DoubleIntegratorRobot(agents=2, horizon=6, dim=2, dt=0.5, step=0.4, accel=0.2, start=np.zeros((2, 2)),
                                  end=None if end_free else np.full((2, 2), 0.3), end_free=end_free,
                                  lo=-np.ones(2), hi=2 * np.ones(2), smoothness=0.1, room=space.room,
                                  room_margin=0.02)
    still = np.zeros((2, 7, 2))
    if not end_free:  # rest, one gentle move to the end, rest
        still[:, 3:] = 0.3
        still[:, 3] = 0.1
        still[:, 4] = 0.2
    return (robot, rng.normal(size=2 * 7 * 2), still.ravel(),
            EMMD(rng.normal(size=(30, 2)), np.full(30, 1 / 30), 0.6))


def _targets(rng, n=40):
    W = rng.normal(size=(n, 3)) * 4
    V = -W / np.linalg.norm(W, axis=1, keepdims=True)
    return W, V, np.full(n, 1 / n)


def drone(rng, fixed=False):
    T = 6
    robot = DroneRobot(horizon=T, step=0.8, turn=0.5, Rbar=lie.so3_exp(rng.normal(size=(T, 3))),
                       fixed_position=np.array([0.0, 0.0, 8.0]) if fixed else None, fixed_rotation=fixed,
                       clearance=0.7, surface=_sphere(rng), smooth_p=0.3, smooth_r=0.2)
    z = robot.pack(rng.normal(size=(T, 3)) * 4, 0.3 * rng.normal(size=(T, 3)))
    hover = np.tile([0.0, 0.0, 8.0], (T, 1))        # standing still, far from the sphere
    Rbar = robot.Rbar.copy()
    robot.Rbar = np.repeat(Rbar[:1], T, axis=0)     # one orientation: no turn
    feasible = robot.pack(hover, np.zeros((T, 3)))
    W, V, p = _targets(rng)
    return robot, z, feasible, PoseEMMD(W, V, p, 1.0, 0.5)


def drone_zones(rng):
    """The drone with a keep-out box far from its waypoints (finite differences hold away from the kinks)."""
    from emmd_cli.geometry.airspace import Airspace
    from emmd_cli.geometry.zones import Box

    robot, z, feasible, obj = drone(rng)
    robot.room = Airspace(zones=(Box(np.array([30.0, 30.0, 30.0]), np.array([31.0, 31.0, 31.0])),)).room
    robot.room_margin = 0.05
    return robot, z, feasible, obj


def multirotor(rng, fixed=False, end_free=False):
    """The gimballed multirotor near a sphere, with a keep-out box far from its path; feasible: hovering
    still above the sphere, looking level."""
    from emmd_cli.geometry.airspace import Airspace
    from emmd_cli.geometry.zones import Box
    from emmd_cli.robots.multirotor import MultirotorRobot

    T = 6
    hover = np.array([0.0, 0.0, 8.0])
    robot = MultirotorRobot(horizon=T, dt=0.5, step=0.8, climb=0.4, accel=0.5, yaw_step=0.4, pitch_step=0.3,
                            pitch_range=(-1.5, 0.5), start=hover if fixed else None,
                            start_angles=np.array([0.2, -0.3]) if fixed else None, end_free=end_free,
                            clearance=0.7, surface=_sphere(rng), smoothness=0.2,
                            room=Airspace(zones=(Box(np.full(3, 30.0), np.full(3, 31.0)),)).room, room_margin=0.05)
    C = np.tile(hover, (T + 1, 1))
    feasible = robot.pack(C, np.full(T, 0.2), np.full(T, -0.3))
    z = robot.pack(C + rng.normal(size=C.shape) * 2, rng.normal(size=T), 0.8 * rng.normal(size=T))
    W, V, p = _targets(rng)
    return robot, np.where(robot._mask > 0, z, feasible), feasible, PoseEMMD(W, V, p, 1.0, 0.5)


def multirotor_fleet(rng):
    """Two multirotors in one time average, kept 1.5 apart along synchronized steps; feasible: hovering 10
    apart."""
    from emmd_cli.robots.fleet import FleetRobot

    (r1, z1, f1, obj), (r2, z2, f2, _) = multirotor(rng), multirotor(rng)
    C2 = r2.split(f2)[0] + np.array([10.0, 0.0, 0.0])
    f2 = r2.pack(C2, *r2.split(f2)[1:])
    fleet = FleetRobot([r1, r2], separation=1.5, margin=0.1)
    feasible = fleet.pack([f1, f2])
    z = fleet.pack([z1, z2 * 0.3])  # the two close: separation rows active
    return fleet, z, feasible, obj


def drone_se3(rng):
    robot, z, feasible, _ = drone(rng, fixed=True)
    W, V, p = _targets(rng)
    return robot, z, feasible, SE3EMMD(W, lie.camera_rotation_looking(V), p, 1.0, 0.5)


def panda(rng):
    tool = np.eye(4)
    tool[2, 3] = 0.05
    centre, scale = np.array([0.4, 0.0, 0.4]), 0.05
    surface = _sphere(rng, radius=0.1 / scale, centre=(np.array([0.6, 0.0, -0.3]) - centre) / scale)
    robot = PandaRobot(horizon=5, dt=0.1, tool=tool, centre=centre, scale=scale, clearance=0.5, surface=surface,
                       end=READY.copy())
    W, V, p = _targets(rng)
    z = (READY + 0.2 * rng.normal(size=(5, 7))).ravel()
    return robot, z, np.tile(READY, 5), PoseEMMD(W * 0.5, V, p, 2.0, 0.5)


def panda_zones(rng):
    """The arm with a keep-out box its camera path passes far from (finite differences hold off the kinks)."""
    from emmd_cli.geometry.airspace import Airspace
    from emmd_cli.geometry.zones import Box

    robot, z, feasible, obj = panda(rng)
    robot.room = Airspace(zones=(Box(np.full(3, 40.0), np.full(3, 41.0)),)).room
    robot.room_margin, robot.room_scale = 0.05, 0.5
    return robot, z, feasible, obj


def panda_resumed(rng):
    """The arm resuming a flown motion: the step before its start bounds the first acceleration too."""
    robot, z, feasible, obj = panda(rng)
    robot.before = READY - 0.05
    return robot, z, feasible, obj


def panda_fleet(rng):
    """Two arms facing each other 1 m apart (arm 1's base turned half round), their skeletons kept 0.1 m
    (2 internal units) apart at the sub-step configurations; feasible: both at the ready pose."""
    from emmd_cli.robots.fleet import ArmFleet

    (r1, z1, f1, obj), (r2, z2, f2, _) = panda(rng), panda(rng)
    base = np.diag([-1.0, -1.0, 1.0, 1.0])
    base[0, 3] = 1.0
    r2.base = base
    fleet = ArmFleet([r1, r2], separation=2.0, margin=0.1)
    return fleet, fleet.pack([z1, z2]), fleet.pack([f1, f2]), obj


ROBOTS = {"panda-fleet": panda_fleet, "panda-zones": panda_zones, "panda-resumed": panda_resumed, "drone-zones": drone_zones, "point": point, "point-free": point_free, "point-zones": point_zones, "unicycle": unicycle,
          "unicycle-no-radius": lambda r: unicycle(r, 0.0), "double-integrator": double_integrator,
          "double-integrator-end-free": lambda r: double_integrator(r, True), "drone": drone, "drone-fixed-start": lambda r: drone(r, True),
          "drone-se3": drone_se3, "panda": panda, "multirotor": multirotor,
          "multirotor-fixed-start": lambda r: multirotor(r, True), "multirotor-end-free": lambda r: multirotor(r, end_free=True),
          "multirotor-fleet": multirotor_fleet}


@pytest.fixture(params=list(ROBOTS))
def case(request, rng):
    return ROBOTS[request.param](rng)


def _free(robot, z, rng):
    """Decision variables that move: the chain rule gives them a gradient (all of a unicycle's: its headings
    are no part of the poses, and none of its variables is held fixed)."""
    if type(robot).__name__ == "UnicycleRobot":
        return np.ones(z.shape, dtype=bool)
    P, R = robot.poses(z)
    g = robot.chain(z, rng.normal(size=P.shape), None if R is None else rng.normal(size=(len(P), 3)))
    return g != 0


def _masked(fn, z, free):
    """fn with the fixed variables held at z (finite differences must not move them)."""
    return lambda x: fn(np.where(free, x, z))


def test_running_cost_gradient(case, rng):
    robot, z, _, _ = case
    assert check_gradient(_masked(robot.running_cost, z, _free(robot, z, rng)), z, rng) < 1e-6


def test_constraint_jacobians(case, rng):
    robot, z, _, _ = case
    free = _free(robot, z, rng)
    for block in (robot.equality, robot.inequality):
        if block(z)[0].size:
            assert check_jacobian(_masked(block, z, free), z, rng) < 1e-6


def test_chain_rule_through_the_objective(case, rng):
    robot, z, _, obj = case

    def fg(x):
        P, R = robot.poses(x)
        e, gP, gD = obj.value_grad_poses(P, R)
        return e, robot.chain(x, gP, gD)

    assert check_gradient(_masked(fg, z, _free(robot, z, rng)), z, rng) < 1e-6


def test_violation_zero_when_feasible_positive_otherwise(case, rng):
    robot, z, feasible, _ = case
    assert robot.violation(feasible) == 0.0
    assert np.all(robot.inequality(feasible)[0] <= 1e-12)
    assert np.all(np.abs(robot.equality(feasible)[0]) <= 1e-12)
    assert robot.violation(z) > 0.0


def test_recentre_keeps_poses(case, rng):
    robot, z, _, _ = case
    P, R = robot.poses(z)
    P2, R2 = robot.poses(robot.recentre(z))
    assert np.allclose(P, P2, atol=1e-12)
    if R is not None:
        assert np.allclose(R, R2, atol=1e-12)


def test_freeze_is_the_linearization(case, rng):
    robot, z, _, _ = case
    exact = robot.inequality(z)[0]
    robot.freeze(z)
    try:
        assert np.allclose(robot.inequality(z)[0], exact)
        free = _free(robot, z, rng)
        assert check_jacobian(_masked(robot.inequality, z, free), z + 1e-3 * rng.normal(size=z.shape), rng) < 1e-6
    finally:
        robot.freeze(None)
    assert np.allclose(robot.inequality(z)[0], exact)


def test_finish_and_projection_rounds(case):
    robot, _, feasible, _ = case
    assert robot.projection_rounds >= 1
    assert np.allclose(robot.finish(feasible), feasible)


def test_fixed_start_pose_never_moves(rng):
    robot, z, _, _ = drone(rng, fixed=True)
    g = robot.running_cost(z)[1].reshape(2, robot.horizon, 3)
    assert np.all(g[:, 0] == 0) and np.any(g[:, 1] != 0)


def test_point_violation_in_step_units():
    r = PointRobot(agents=1, horizon=3, dim=2, step=1.0)
    z = np.array([[0.0, 0.0], [1.5, 0.0], [2.0, 0.0]]).ravel()
    assert r.violation(z) == pytest.approx(0.5)
    g, _ = r.inequality(z)
    assert g[0] == pytest.approx(1.25) and g[1] < 0


def test_panda_finish_is_exact(rng):
    robot, _, _, _ = panda(rng)
    Q = robot.finish((READY + 3.0 * rng.normal(size=(5, 7))).ravel()).reshape(5, 7)
    assert np.all(Q >= robot.q_min) and np.all(Q <= robot.q_max)
    assert np.all(np.abs(np.diff(Q, axis=0)) <= robot.vstep + 1e-15)


def test_layout_names_every_constraint_entry(case, rng):
    """The layout adds up to the constraint values, and the worst entry it names is the largest value."""
    from emmd_cli.solver.blocks import worst

    robot, z, feasible, _ = case
    (h, _), (g, _) = robot.equality(z), robot.inequality(z)
    eq, ineq = robot.layout()
    assert sum(p.size for p in eq) == len(h) and sum(p.size for p in ineq) == len(g)
    w = worst(robot.layout(), h, g)
    assert w.value == pytest.approx(max(np.max(np.abs(h), initial=-np.inf), np.max(g, initial=-np.inf)))
    assert w.name in {p.name for p in eq + ineq}


def test_the_worst_clearance_entry_names_its_exact_value(rng):
    """A drone inside the clearance of a sampled sphere: the diagnostics name the clearance entry with its smooth
    value and the same entry by the exact distance (the surface's exact twin: the sphere's own distance)."""
    from emmd_cli.solver.lagrangian import worst_entry
    from emmd_cli.solver.optimize import exact_inequality
    from emmd_cli.solver.problem import Problem

    robot, _, _, _ = drone(rng)

    class Sphere:  # the exact signed distance to the sphere of radius 3 the samples lie on
        def __call__(self, X):
            r = np.linalg.norm(X, axis=1)
            return r - 3.0, X / r[:, None]

    robot.surface.exact = Sphere()
    P = np.tile([0.0, 0.0, 3.2], (robot.horizon, 1)) + 0.01 * rng.normal(size=(robot.horizon, 3))  # 0.2 < 0.7 away
    z = robot.pack(P, np.zeros_like(P))
    problem = Problem(cost=lambda z: (0.0, np.zeros_like(z)), inequality=robot.inequality, layout=robot.layout,
                      exact=exact_inequality(robot))
    w = worst_entry(problem, z)
    assert w.name.startswith("clearance") and w.exact is not None
    points = np.vstack([P, 0.5 * (P[:-1] + P[1:])])
    exact = (robot.clearance - (np.linalg.norm(points, axis=1) - 3.0)) / robot.clearance
    offset = 2 * (robot.horizon - 1)  # the steps' and turns' entries come first
    assert w.exact == pytest.approx(exact[w.index - offset], rel=1e-9)
    assert abs(w.exact - w.value) < 0.5  # the smooth stand-in within its margin of the exact value
