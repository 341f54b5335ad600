"""Tests of benchmarks/independent_check.py, the planner-independent brute-force checker: exact geometry
against dense sampling (with rigorous Lipschitz error bounds), winding numbers on a hand-built cube, and
the drone / point / panda checkers and the CSV reader on hand-made trajectories."""

import ast
import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
_PATH = ROOT / "benchmarks" / "independent_check.py"
_spec = importlib.util.spec_from_file_location("independent_check", _PATH)
ic = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ic)


# ---------------------------------------------------------------------------------------------- fixtures

def cube(lo=0.0, hi=1.0):
    """The closed cube [lo, hi]^3 as 8 vertices and 12 outward-oriented triangles, built by hand."""
    V = np.array([[x, y, z] for x in (lo, hi) for y in (lo, hi) for z in (lo, hi)], dtype=float)
    # vertex index = 4*ix + 2*iy + iz
    F = np.array([
        [0, 1, 3], [0, 3, 2],  # x = lo  (normal -x)
        [4, 6, 7], [4, 7, 5],  # x = hi  (normal +x)
        [0, 4, 5], [0, 5, 1],  # y = lo  (normal -y)
        [2, 3, 7], [2, 7, 6],  # y = hi  (normal +y)
        [0, 2, 6], [0, 6, 4],  # z = lo  (normal -z)
        [1, 5, 7], [1, 7, 3],  # z = hi  (normal +z)
    ])
    return V, F


def box_distance(P, lo=0.0, hi=1.0):
    """Exact distance from points to the SURFACE of the cube [lo, hi]^3 (inside points: to the nearest
    face)."""
    P = np.atleast_2d(P)
    outside = np.linalg.norm(np.maximum(0, np.maximum(lo - P, P - hi)), axis=1)
    inside = np.min(np.minimum(P - lo, hi - P), axis=1)
    is_in = np.all((P >= lo) & (P <= hi), axis=1)
    return np.where(is_in, inside, outside)


def triangle_grid(A, B, C, n):
    """Points of the triangle on the barycentric grid (i/n, j/n); every triangle point is within
    max_edge / n of one of them."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    keep = i + j <= n
    u, v = i[keep] / n, j[keep] / n
    return A + u[:, None] * (B - A) + v[:, None] * (C - A)


def random_case(rng):
    A, B, C = rng.normal(size=(3, 3))
    S0 = rng.normal(size=3) * 1.5
    S1 = S0 + rng.normal(size=3) * rng.choice([0.2, 1.0, 3.0])
    return S0, S1, A, B, C


def quat_z(angle):
    return np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])


def drone_states(points, quats=None):
    points = np.asarray(points, dtype=float)
    if quats is None:
        quats = np.tile([1.0, 0, 0, 0], (len(points), 1))
    return np.hstack([points, quats])


# ---------------------------------------------------------------------------------------------- independence

def test_checker_imports_nothing_from_the_planner():
    tree = ast.parse(_PATH.read_text())
    mods = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            mods |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            mods.add((node.module or "").split(".")[0])
    assert mods <= {"__future__", "io", "pathlib", "numpy", "scipy"}, mods


# ---------------------------------------------------------------------------------------------- point-triangle

def test_point_triangle_matches_dense_sampling(rng):
    n = 300
    for _ in range(40):
        A, B, C = rng.normal(size=(3, 3))
        P = rng.normal(size=(5, 3)) * 1.5
        grid = triangle_grid(A, B, C, n)
        sampled = np.linalg.norm(P[:, None] - grid[None], axis=2).min(axis=1)
        exact = ic.point_triangle_distance(P, A, B, C)
        h = max(np.linalg.norm(B - A), np.linalg.norm(C - B), np.linalg.norm(A - C)) / n
        assert np.all(exact <= sampled + 1e-12)
        assert np.all(sampled - exact <= h + 1e-12)


def test_point_triangle_known_values():
    A, B, C = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    P = np.array([[0.2, 0.2, 0.7],     # above the interior: plane distance
                  [-1.0, -1.0, 0.0],   # vertex region
                  [0.5, -2.0, 1.0],    # edge region of AB
                  [1.0, 1.0, 0.0],     # edge region of BC (in-plane)
                  [0.25, 0.25, 0.0]])  # on the triangle
    expect = [0.7, np.sqrt(2), np.sqrt(5), np.sqrt(0.5), 0.0]
    np.testing.assert_allclose(ic.point_triangle_distance(P, A, B, C), expect, atol=1e-14)


def test_point_triangle_broadcasts(rng):
    P = rng.normal(size=(4, 1, 3))
    T = rng.normal(size=(3, 6, 3))
    d = ic.point_triangle_distance(P, T[0][None], T[1][None], T[2][None])
    assert d.shape == (4, 6)
    for i in range(4):
        for j in range(6):
            assert d[i, j] == pytest.approx(ic.point_triangle_distance(P[i, 0], T[0, j], T[1, j], T[2, j]))


def test_point_triangle_against_trimesh(rng):
    """An independent implementation (trimesh's closest point on triangles) agrees."""
    pytest.importorskip("trimesh")
    from trimesh.triangles import closest_point
    T = rng.normal(size=(40, 3, 3))
    P = rng.normal(size=(40, 3)) * 2
    tri = np.repeat(T, len(P), axis=0)
    pts = np.tile(P, (len(T), 1))
    ref = np.linalg.norm(closest_point(tri, pts) - pts, axis=1)
    ours = ic.point_triangle_distance(pts, tri[:, 0], tri[:, 1], tri[:, 2])
    np.testing.assert_allclose(ours, ref, atol=1e-9)


def test_point_to_degenerate_triangle_is_distance_to_its_segment(rng):
    A = np.array([0.0, 0, 0])
    B = np.array([1.0, 0, 0])
    C = np.array([2.0, 0, 0])  # collinear: the "triangle" is the segment [A, C]
    P = rng.normal(size=(200, 3))
    t = np.clip(P[:, 0] / 2.0, 0, 1)
    ref = np.linalg.norm(P - t[:, None] * (C - A), axis=1)
    np.testing.assert_allclose(ic.point_triangle_distance(P, A, B, C), ref, atol=1e-12)
    # all three vertices equal: a point
    np.testing.assert_allclose(ic.point_triangle_distance(P, A, A, A), np.linalg.norm(P, axis=1), atol=1e-12)


# ---------------------------------------------------------------------------------------------- segment-triangle

def test_segment_triangle_matches_dense_segment_sampling(rng):
    """The distance is 1-Lipschitz along the segment: the min over 2,000 samples exceeds the exact value by
    at most half the sample spacing, and never undercuts it."""
    m = 2000
    s = np.linspace(0, 1, m)
    for _ in range(200):
        S0, S1, A, B, C = random_case(rng)
        pts = S0 + s[:, None] * (S1 - S0)
        sampled = ic.point_triangle_distance(pts, A, B, C).min()
        exact = float(ic.segment_triangle_distance(S0, S1, A, B, C))
        h = np.linalg.norm(S1 - S0) / (m - 1) / 2
        assert exact <= sampled + 1e-12
        assert sampled - exact <= h + 1e-12


@pytest.mark.heavy
def test_segment_triangle_matches_fully_sampled_brute_force(rng):
    """Both the segment (2,000 points) and the triangle (barycentric grid) sampled: no shared code."""
    m, n = 2000, 120
    s = np.linspace(0, 1, m)
    for _ in range(12):
        S0, S1, A, B, C = random_case(rng)
        pts = S0 + s[:, None] * (S1 - S0)
        grid = triangle_grid(A, B, C, n)
        sampled = min(np.linalg.norm(pts[i:i + 250, None] - grid[None], axis=2).min() for i in range(0, m, 250))
        exact = float(ic.segment_triangle_distance(S0, S1, A, B, C))
        h = np.linalg.norm(S1 - S0) / (m - 1) / 2 \
            + max(np.linalg.norm(B - A), np.linalg.norm(C - B), np.linalg.norm(A - C)) / n
        assert exact <= sampled + 1e-12
        assert sampled - exact <= h + 1e-12


def test_segment_triangle_matches_convex_optimisation(rng):
    """min |S0 + s (S1-S0) - (A + u (B-A) + v (C-A))|^2 over s in [0,1], u, v >= 0, u + v <= 1 (convex):
    SLSQP from several starts can only find values >= the exact min, and should reach it."""
    optimize = pytest.importorskip("scipy.optimize")
    for _ in range(40):
        S0, S1, A, B, C = random_case(rng)
        M = np.column_stack([S1 - S0, -(B - A), -(C - A)])
        r = S0 - A

        def f(x):
            d = M @ x + r
            return d @ d

        best = np.inf
        for x0 in ([0.5, 1 / 3, 1 / 3], [0, 0, 0], [1, 0, 1], [1, 1, 0], [0, 0.5, 0.5]):
            res = optimize.minimize(f, x0, jac=lambda x: 2 * M.T @ (M @ x + r), method="SLSQP",
                                    bounds=[(0, 1), (0, 1), (0, 1)],
                                    constraints=[{"type": "ineq", "fun": lambda x: 1 - x[1] - x[2]}],
                                    options={"ftol": 1e-15, "maxiter": 500})
            x = np.clip(res.x, 0, 1)
            if x[1] + x[2] > 1:
                x[1:] /= x[1] + x[2]
            best = min(best, np.sqrt(f(x)))
        exact = float(ic.segment_triangle_distance(S0, S1, A, B, C))
        assert exact <= best + 1e-9
        assert best - exact < 1e-6


def test_segment_piercing_triangle_is_zero(rng):
    A, B, C = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    assert ic.segment_triangle_distance([0.2, 0.2, -1], [0.2, 0.2, 1], A, B, C) == 0.0
    # oblique, and random piercing segments through random triangles
    assert ic.segment_triangle_distance([-0.2, 0.1, -1], [0.7, 0.4, 2], A, B, C) == 0.0
    for _ in range(200):
        T = rng.normal(size=(3, 3))
        w = rng.dirichlet([1, 1, 1])
        X = w @ T
        d = rng.normal(size=3)
        a, b = rng.uniform(0.05, 2, size=2)
        assert ic.segment_triangle_distance(X - a * d, X + b * d, *T) <= 1e-9
    # a segment that stops short of the plane is NOT at distance 0
    assert ic.segment_triangle_distance([0.2, 0.2, 0.5], [0.2, 0.2, 2], A, B, C) == pytest.approx(0.5)


def test_parallel_segments():
    A, B, C = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    # parallel to the edge AB, off to the side and above
    assert ic.segment_triangle_distance([-1, -0.5, 0.3], [2, -0.5, 0.3], A, B, C) == pytest.approx(np.hypot(0.5, 0.3))
    # parallel to AB in the plane of the triangle
    assert ic.segment_triangle_distance([-1, -0.5, 0.0], [2, -0.5, 0.0], A, B, C) == pytest.approx(0.5)
    # parallel to the plane, above the interior
    assert ic.segment_triangle_distance([0.1, 0.1, 0.2], [0.3, 0.2, 0.2], A, B, C) == pytest.approx(0.2)
    # collinear with AB, beyond B
    assert ic.segment_triangle_distance([1.5, 0, 0], [3, 0, 0], A, B, C) == pytest.approx(0.5)
    # in the plane, crossing an edge (coplanar intersection)
    assert ic.segment_triangle_distance([-1, 0.2, 0.0], [0.1, 0.2, 0.0], A, B, C) == pytest.approx(0.0, abs=1e-15)
    # segment-segment: parallel, overlapping, disjoint collinear, and with a zero-length one
    ss = ic._segment_segment_distance
    assert ss(np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.5, 1, 0]), np.array([2.0, 1, 0])) == pytest.approx(1)
    assert ss(np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([2.0, 0, 0]), np.array([3.0, 0, 0])) == pytest.approx(1)
    assert ss(np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([3.0, 4, 0]), np.array([3.0, 4, 0])) == pytest.approx(np.hypot(2, 4))
    assert ss(np.array([0.0, 0, 0]), np.array([0.0, 0, 0]), np.array([0.0, 0, 2]), np.array([0.0, 0, 2])) == pytest.approx(2)
    # skew segments with the closest points interior to both
    assert ss(np.array([-1.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, -1, 1]), np.array([0.0, 1, 1])) == pytest.approx(1)


def test_zero_length_segment_equals_point_distance(rng):
    for _ in range(100):
        P = rng.normal(size=3) * 2
        T = rng.normal(size=(3, 3))
        assert ic.segment_triangle_distance(P, P, *T) == pytest.approx(ic.point_triangle_distance(P, *T), abs=1e-14)


def test_degenerate_triangle_is_a_segment(rng):
    A, C = np.array([0.0, 0, 0]), np.array([2.0, 0, 0])
    B = (A + C) / 2
    ss = ic._segment_segment_distance
    for _ in range(100):
        S0, S1 = rng.normal(size=(2, 3))
        assert ic.segment_triangle_distance(S0, S1, A, B, C) == pytest.approx(float(ss(S0, S1, A, C)), abs=1e-12)


# ---------------------------------------------------------------------------------------------- mesh distance

def test_segments_mesh_distance_cube_points(rng):
    V, F = cube()
    P = rng.uniform(-1, 2, size=(300, 3))
    np.testing.assert_allclose(ic.segments_mesh_distance(P, P, V, F), box_distance(P), atol=1e-12)


def test_segments_mesh_distance_prune_and_chunk_do_not_change_results(rng):
    V = rng.normal(size=(200, 3))
    F = rng.integers(0, 200, size=(400, 3))
    S0 = rng.normal(size=(37, 3)) * 2
    S1 = S0 + rng.normal(size=(37, 3)) * 0.5
    ref = np.array([ic.segment_triangle_distance(S0[i], S1[i], V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]).min()
                    for i in range(len(S0))])
    for chunk in (20, 1000, 1 << 20):
        for prune in (False, True):
            np.testing.assert_array_equal(ic.segments_mesh_distance(S0, S1, V, F, chunk=chunk, prune=prune), ref)


# ---------------------------------------------------------------------------------------------- winding number

def test_winding_number_cube(rng):
    V, F = cube()
    inside = rng.uniform(0.01, 0.99, size=(200, 3))
    outside = rng.uniform(-2, 3, size=(2000, 3))
    outside = outside[np.any((outside < -0.01) | (outside > 1.01), axis=1)]
    np.testing.assert_allclose(ic.winding_number(inside, V, F), 1.0, atol=1e-9)
    np.testing.assert_allclose(ic.winding_number(outside, V, F), 0.0, atol=1e-9)
    # reversed orientation flips the sign; chunking does not matter
    np.testing.assert_allclose(ic.winding_number(inside, V, F[:, ::-1]), -1.0, atol=1e-9)
    np.testing.assert_allclose(ic.winding_number(inside, V, F, chunk=5), ic.winding_number(inside, V, F), atol=1e-12)


# ---------------------------------------------------------------------------------------------- rotations

def test_turn_angles_match_rotation_matrices(rng):
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    R = ic.quat_to_rot(q)
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    rel = np.swapaxes(R[:-1], 1, 2) @ R[1:]
    ref = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
    np.testing.assert_allclose(ic.turn_angles(q), ref, atol=1e-7)
    np.testing.assert_allclose(ic.turn_angles(q), 2 * np.arccos(np.clip(np.abs(np.sum(q[:-1] * q[1:], 1)), 0, 1)),
                               atol=1e-7)
    # sign of the quaternion does not matter; small angles are accurate
    assert ic.turn_angles(np.array([quat_z(0.0), -quat_z(1e-9)]))[0] == pytest.approx(1e-9, rel=1e-6)


# ---------------------------------------------------------------------------------------------- check_drone

def straight_far():
    x = np.arange(-1.0, 2.0001, 0.1)
    return drone_states(np.column_stack([x, np.full_like(x, -2.0), np.full_like(x, 0.5)]))


def test_check_drone_feasible_far_from_cube():
    V, F = cube()
    X = straight_far()
    r = ic.check_drone(X, V, F, max_step=0.11, max_turn=0.1, clearance=0.5, start=X[0, :3])
    assert r["feasible"], r["violations"]
    assert r["violations"] == []
    assert r["min_clearance"] == pytest.approx(2.0, abs=1e-12)
    assert r["max_step"] == pytest.approx(0.1)
    assert r["max_turn"] == 0.0
    assert r["inside_waypoints"] == 0


def test_check_drone_segment_close_to_corner_but_waypoints_clear():
    V, F = cube()
    # both waypoints 0.5 from the cube; the segment passes the vertical edge x = y = 0 at 0.3 / sqrt(2)
    X = drone_states([[-0.5, 0.2, 0.5], [0.2, -0.5, 0.5]])
    r = ic.check_drone(X, V, F, max_step=1.0, max_turn=0.1, clearance=0.3)
    assert not r["feasible"]
    assert r["min_waypoint_clearance"] == pytest.approx(0.5)
    assert r["min_clearance"] == pytest.approx(0.3 / np.sqrt(2), abs=1e-12)
    assert {v["constraint"] for v in r["violations"]} == {"clearance"}
    (v,) = r["violations"]
    assert v["where"] == "segment" and v["step"] == 0
    assert v["amount"] == pytest.approx(1 - (0.3 / np.sqrt(2)) / 0.3)


def test_check_drone_segment_cutting_through_a_corner():
    V, F = cube()
    # the segment crosses the corner region x, y > 0 of the cube; both waypoints are 0.5 outside
    X = drone_states([[-0.5, 0.7, 0.5], [0.7, -0.5, 0.5]])
    r = ic.check_drone(X, V, F, max_step=2.0, max_turn=0.1, clearance=0.3)
    assert not r["feasible"]
    assert r["min_clearance"] == 0.0
    assert r["inside_waypoints"] == 0
    assert [(v["constraint"], v["where"], v["step"]) for v in r["violations"]] == [("clearance", "segment", 0)]
    assert r["violations"][0]["amount"] == pytest.approx(1.0)


def test_check_drone_step_violation():
    V, F = cube()
    X = straight_far()
    X[10:, 0] += 0.05  # one step of 0.15
    r = ic.check_drone(X, V, F, max_step=0.11, max_turn=0.1, clearance=0.5)
    assert not r["feasible"]
    (v,) = r["violations"]
    assert v["constraint"] == "step" and v["step"] == 9
    assert v["amount"] == pytest.approx(0.15 / 0.11 - 1)
    # within the relative tolerance: fine
    assert ic.check_drone(straight_far(), V, F, max_step=0.1 / (1 + 5e-4), max_turn=0.1, clearance=0.5)["feasible"]


def test_check_drone_turn_violation():
    V, F = cube()
    X = straight_far()
    angles = np.zeros(len(X))
    angles[5:] = 0.3  # one turn of 0.3 rad between waypoints 4 and 5
    X[:, 3:] = np.array([quat_z(a) for a in angles])
    r = ic.check_drone(X, V, F, max_step=0.11, max_turn=0.1, clearance=0.5)
    assert not r["feasible"]
    (v,) = r["violations"]
    assert v["constraint"] == "turn" and v["step"] == 4
    assert v["amount"] == pytest.approx(2.0)
    assert r["max_turn"] == pytest.approx(0.3)
    # q and -q are the same rotation: no turn
    X[::2, 3:] *= -1
    X[:, 3:] = quat_z(0.3)
    X[::2, 3:] *= -1
    assert ic.check_drone(X, V, F, max_step=0.11, max_turn=0.1, clearance=0.5)["feasible"]


def test_check_drone_waypoint_inside():
    V, F = cube()
    X = drone_states([[-1.0, 0.5, 0.5], [0.5, 0.45, 0.5], [2.0, 0.5, 0.5]])
    r = ic.check_drone(X, V, F, max_step=2.0, max_turn=0.1, clearance=0.2)
    assert not r["feasible"]
    assert r["inside_waypoints"] == 1
    inside = [v for v in r["violations"] if v["constraint"] == "inside"]
    assert len(inside) == 1 and inside[0]["step"] == 1
    assert inside[0]["winding"] == pytest.approx(1.0)
    assert inside[0]["amount"] == pytest.approx(1 + 0.45 / 0.2)
    # a deep waypoint (0.45 from the surface, more than the clearance) is still caught through "inside"
    assert not any(v["constraint"] == "clearance" and v["where"] == "waypoint" for v in r["violations"])


def test_check_drone_start_and_quaternion():
    V, F = cube()
    X = straight_far()
    r = ic.check_drone(X, V, F, max_step=0.11, max_turn=0.1, clearance=0.5, start=X[0, :3] + [0, 0, 0.01])
    assert [v["constraint"] for v in r["violations"]] == ["start"]
    X[3, 3] = 1.01
    r = ic.check_drone(X, V, F, max_step=0.11, max_turn=0.1, clearance=0.5)
    assert [(v["constraint"], v["step"]) for v in r["violations"]] == [("quaternion", 3)]
    X[3, 0] = np.nan
    r = ic.check_drone(X, V, F, max_step=0.11, max_turn=0.1, clearance=0.5)
    assert not r["feasible"] and r["violations"][0]["constraint"] == "finite"


def test_check_drone_single_waypoint():
    V, F = cube()
    r = ic.check_drone(drone_states([[2.0, 0.5, 0.5]]), V, F, max_step=0.1, max_turn=0.1, clearance=0.5)
    assert r["feasible"] and r["min_clearance"] == pytest.approx(1.0)


# ---------------------------------------------------------------------------------------------- point / panda

def test_check_point():
    x = np.linspace(0, 1, 11)
    X = np.column_stack([x, x * 0.5])
    assert ic.check_point(X, max_step=0.12, lo=0, hi=1)["feasible"]
    r = ic.check_point(X, max_step=0.1, lo=0, hi=1)
    assert not r["feasible"] and {v["constraint"] for v in r["violations"]} == {"step"}
    Y = X.copy()
    Y[4, 1] = -0.2
    r = ic.check_point(Y, max_step=1.0, lo=[0, 0], hi=[1, 1])
    (v,) = r["violations"]
    assert (v["constraint"], v["step"], v["axis"]) == ("box", 4, 1)
    assert v["amount"] == pytest.approx(0.2)
    assert r["max_box_excess"] == pytest.approx(0.2)
    assert ic.check_point(Y, max_step=1.0)["feasible"]  # no box given


def test_check_panda():
    lo, hi = -np.ones(7) * 2, np.ones(7) * 2
    q = np.zeros((20, 7))
    q[:, 2] = np.linspace(0, 1.9, 20)  # 0.1 rad per step
    assert ic.check_panda(q, dt=0.1, v_max=1.0, q_min=lo, q_max=hi)["feasible"]
    r = ic.check_panda(q, dt=0.1, v_max=np.full(7, 0.5), q_min=lo, q_max=hi)
    assert not r["feasible"]
    assert {(v["constraint"], v["joint"]) for v in r["violations"]} == {("velocity", 2)}
    assert r["max_velocity_ratio"] == pytest.approx(2.0)
    q[7, 5] = 2.5
    r = ic.check_panda(q, dt=0.1, v_max=100.0, q_min=lo, q_max=hi)
    (v,) = r["violations"]
    assert (v["constraint"], v["step"], v["joint"]) == ("joint_limit", 7, 5)
    assert v["amount"] == pytest.approx(0.5 / 4)


# ---------------------------------------------------------------------------------------------- CSV

def test_read_plan_csv(tmp_path):
    p = tmp_path / "drone.csv"
    p.write_text("# emmd plan\nt,x,y,z,qw,qx,qy,qz\n0,1,2,3,1,0,0,0\n# a comment\n1,1.5,2,3,1,0,0,0\n\n")
    names, X = ic.read_plan_csv(p)
    assert names == ["x", "y", "z", "qw", "qx", "qy", "qz"]
    np.testing.assert_array_equal(X, [[1, 2, 3, 1, 0, 0, 0], [1.5, 2, 3, 1, 0, 0, 0]])

    p = tmp_path / "panda.csv"
    cols = [f"q{i}" for i in range(1, 8)] + ["x", "y", "z", "qw", "qx", "qy", "qz"]
    p.write_text("t," + ",".join(cols) + "\n" + "0," + ",".join(map(str, range(14))) + "\n")
    names, X = ic.read_plan_csv(p)
    assert names == cols and X.shape == (1, 14) and X[0, 13] == 13

    p = tmp_path / "agents.csv"
    p.write_text("agent,t,x,y\n0,0,0,0\n0,1,0.1,0\n1,0,5,5\n1,1,5.1,5\n")
    names, X = ic.read_plan_csv(p)
    assert names == ["x", "y"] and X.shape == (2, 2, 2)
    np.testing.assert_array_equal(X[1], [[5, 5], [5.1, 5]])


def test_read_plan_csv_round_trips_the_planner_writer(tmp_path):
    """The planner's CSV writer (read as text, not imported by the checker) is readable."""
    io_mod = pytest.importorskip("emmd_cli.io")
    traj_mod = pytest.importorskip("emmd_cli.trajectory")
    states = np.array([[[0.0, 0, 1, 1, 0, 0, 0], [0.1, 0, 1, 1, 0, 0, 0]]])
    try:
        text = io_mod.trajectory_csv(traj_mod.Trajectory("drone", states))
    except Exception as err:  # the planner's API may move; the format is what matters here
        pytest.skip(f"planner writer unavailable: {err}")
    p = tmp_path / "plan.csv"
    p.write_text(text)
    names, X = ic.read_plan_csv(p)
    assert names == ["x", "y", "z", "qw", "qx", "qy", "qz"]
    np.testing.assert_allclose(X, states[0])
