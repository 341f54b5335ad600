"""``emmd_cli.domains.repair`` and ``emmd_cli.geometry.proximity.MeshQuery`` against ground truth that does
not come from the repair code: the hard-mesh generators' own construction (before their deliberate
flips), analytic solids (icosphere, box), an independent solid-angle formula (Girard's spherical
excess) and dense sampling."""

import numpy as np
import pytest
import trimesh

from emmd_cli.domains.repair import repair, solid_angle_share
from emmd_cli.geometry.proximity import MeshQuery
from hard_meshes import open_hull_mm, scan_with_holes, turbine_soup

# --------------------------------------------------------------------------------------------
# helpers (independent of repair.py)


def normals(V, F):
    """Unnormalised face normals (m, 3)."""
    tri = V[F]
    return np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])


def face_keys(V, F):
    """Per face its three corner positions sorted lexicographically, flattened (m, 9): identifies a
    face by where it is, whatever the vertex numbering and winding."""
    tri = V[F]
    order = np.lexsort((tri[:, :, 2], tri[:, :, 1], tri[:, :, 0]), axis=1)
    return np.take_along_axis(tri, order[:, :, None], axis=1).reshape(len(F), 9)


def match(V_a, F_a, V_b, F_b):
    """Index into F_b of the face at the same place as each face of F_a (positions are copied
    exactly by repair, so exact comparison is right). Raises if some face has no match."""
    ka, kb = face_keys(V_a, F_a), face_keys(V_b, F_b)
    both = np.vstack([ka, kb])
    _, inv = np.unique(both, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    ia, ib = inv[: len(ka)], inv[len(ka):]
    lookup = np.full(inv.max() + 1, -1, dtype=np.int64)
    lookup[ib] = np.arange(len(kb))  # duplicates in b: any copy is fine (same place)
    idx = lookup[ia]
    assert (idx >= 0).all(), f"{(idx < 0).sum()} faces have no counterpart"
    return idx


def oriented_set(V, F):
    """The mesh as a sorted array (m, 9) of oriented triangles by position: each triangle's
    corners rotated cyclically (winding kept) so the lexicographically smallest comes first."""
    tri = V[F]
    m = len(F)
    # rank of each corner within its triangle, lexicographic on (x, y, z)
    order = np.lexsort((tri[:, :, 2], tri[:, :, 1], tri[:, :, 0]), axis=1)
    first = order[:, 0]
    rot = (first[:, None] + np.arange(3)) % 3
    tri = np.take_along_axis(tri, rot[:, :, None], axis=1).reshape(m, 9)
    return tri[np.lexsort(tri.T[::-1])]


def orientation_agrees(V_rep, F_rep, V_truth, F_truth):
    """Per repaired face: does its normal agree with the ground-truth face at the same place?"""
    idx = match(V_rep, F_rep, V_truth, F_truth)
    return np.einsum("ij,ij->i", normals(V_rep, F_rep), normals(V_truth, F_truth[idx])) > 0, idx


def unflip(F, flipped):
    return np.where(flipped[:, None], F[:, ::-1], F)


def face_size(V, F):
    return np.sqrt(np.linalg.norm(normals(V, F), axis=1))  # sqrt(2 area)


def unit_normals(V, F):
    n = normals(V, F)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def icosphere(subdivisions=3, radius=1.0):
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)


def box():
    m = trimesh.creation.box(extents=[2.0, 1.0, 0.5])
    V, F = np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)
    assert np.linalg.det(V[F]).sum() > 0  # trimesh's box is outward
    return V, F


def square_sheet(n=6):
    """Open flat n x n square grid in z = 0, consistently wound, normals +z."""
    x = np.linspace(0.0, 1.0, n + 1)
    X, Y = np.meshgrid(x, x, indexing="ij")
    V = np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)]
    idx = np.arange(V.shape[0]).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    F = np.vstack([np.c_[a, b, c], np.c_[a, c, d]]).astype(np.int64)
    assert (normals(V, F)[:, 2] > 0).all()
    return V, F


# --------------------------------------------------------------------------------------------
# fixtures: each hard mesh generated and repaired once


@pytest.fixture(scope="module")
def turbine():
    V, F, info = turbine_soup(return_info=True)
    return V, F, info, repair(V, F)


@pytest.fixture(scope="module")
def hull():
    V, F, info = open_hull_mm(return_info=True)
    return V, F, info, repair(V, F)


@pytest.fixture(scope="module")
def scan():
    V, F, info = scan_with_holes(return_info=True)
    return V, F, info, repair(V, F)


# --------------------------------------------------------------------------------------------
# 1. orientation against the generators' construction


def test_turbine_faces_outward_per_body(turbine):
    V, F, info, (V1, F1, rep) = turbine
    truth = unflip(F, info["flipped"])
    assert np.linalg.det(V[truth]).sum() > 0  # the truth is outward (positive signed volume)
    ok, _ = orientation_agrees(V1, F1, V, truth)
    # includes blade roots inside the hub and hub / nacelle faces inside each other:
    # outward w.r.t. their own body all the same
    assert (~ok).sum() == 0, f"{(~ok).sum()} of {len(F1)} turbine faces point inward"


def test_hull_every_face_reversed(hull):
    V, F, info, (V1, F1, rep) = hull
    truth = F[:, ::-1]  # the generator inverted every face on purpose
    ok, idx = orientation_agrees(V1, F1, V, truth)
    assert (~ok).sum() == 0
    assert len(np.unique(idx)) == len(F) == len(F1)  # one to one, nothing lost
    # and literally the reverse of the input, corner for corner (up to rotation)
    np.testing.assert_array_equal(oriented_set(V1, F1), oriented_set(V, F[:, ::-1]))


def test_scan_faces_outward(scan):
    V, F, info, (V1, F1, rep) = scan
    truth = unflip(F, info["flipped"])
    ok, idx = orientation_agrees(V1, F1, V, truth)
    assert (~ok).sum() == 0, f"{(~ok).sum()} scan faces point inward"
    assert len(np.unique(idx)) == len(F) == len(F1)
    # truth is outward: the normals of the main surface point away from the centre
    main = ~info["speck"]
    c = V[truth[main]].mean(axis=1)
    assert (np.einsum("ij,ij->i", normals(V, truth[main]), c) > 0).mean() > 0.999


# --------------------------------------------------------------------------------------------
# 2. the report


def test_turbine_report(turbine):
    V, F, info, (V1, F1, rep) = turbine
    assert rep.merged_vertices > 0
    assert len(V1) < len(V)
    assert rep.dropped_faces == int(info["duplicate"].sum())
    assert rep.faces == len(F1) == len(F) - int(info["duplicate"].sum())
    survived_flipped = int((info["flipped"] & ~info["duplicate"]).sum())
    assert abs(rep.flipped_faces - survived_flipped) <= 3
    assert rep.pieces == info["n_bodies"] == 6
    assert rep.boundary_edges == 0 and rep.holes == 0
    assert "no open edges" in rep.summary()
    assert rep.changed


def test_hull_report(hull):
    V, F, info, (V1, F1, rep) = hull
    assert rep.merged_vertices == 0 and rep.dropped_faces == 0
    assert rep.flipped_faces == len(F) == rep.faces
    assert rep.holes == info["holes"] == 1
    assert rep.boundary_edges == 64  # the cut tail ring of the 64-segment lathe
    assert rep.pieces == 2


def test_scan_report(scan):
    V, F, info, (V1, F1, rep) = scan
    assert rep.merged_vertices == 0 and rep.dropped_faces == 0
    assert rep.holes == info["holes"]
    assert rep.boundary_edges > 0
    assert rep.pieces == 2
    assert rep.flipped_faces == int(info["flipped"].sum())


# --------------------------------------------------------------------------------------------
# 3. clean closed meshes unchanged, inverted ones turned back; open sheets keep their winding


@pytest.mark.parametrize("make", [icosphere, box], ids=["icosphere", "box"])
def test_clean_closed_unchanged_and_inverted_restored(make):
    V, F = make()
    V1, F1, rep = repair(V, F)
    np.testing.assert_array_equal(oriented_set(V1, F1), oriented_set(V, F))
    assert rep.flipped_faces == 0 and rep.dropped_faces == 0 and rep.merged_vertices == 0
    assert not rep.changed
    assert rep.pieces == 1 and rep.holes == 0 and rep.boundary_edges == 0

    V2, F2, rep2 = repair(V, F[:, ::-1])
    np.testing.assert_array_equal(oriented_set(V2, F2), oriented_set(V, F))
    assert rep2.flipped_faces == len(F)


def test_box_half_inverted_restored():
    """Faces of a box flipped at random (inconsistent winding) all come back outward."""
    V, F = box()
    flip = np.random.default_rng(1).random(len(F)) < 0.5
    V1, F1, rep = repair(V, unflip(F, flip))
    np.testing.assert_array_equal(oriented_set(V1, F1), oriented_set(V, F))
    assert rep.flipped_faces == flip.sum()


@pytest.mark.parametrize("reverse", [False, True])
def test_open_triangle_keeps_winding(reverse):
    V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    F = np.array([[0, 1, 2]])
    F = F[:, ::-1] if reverse else F
    V1, F1, rep = repair(V, F)
    np.testing.assert_array_equal(oriented_set(V1, F1), oriented_set(V, F))
    assert rep.flipped_faces == 0 and rep.holes == 1 and rep.boundary_edges == 3 and rep.pieces == 1


@pytest.mark.parametrize("reverse", [False, True])
def test_open_sheet_keeps_winding(reverse):
    V, F = square_sheet()
    F = F[:, ::-1].copy() if reverse else F
    V1, F1, rep = repair(V, F)
    np.testing.assert_array_equal(oriented_set(V1, F1), oriented_set(V, F))
    assert rep.flipped_faces == 0 and rep.holes == 1 and rep.boundary_edges == 4 * 6 and rep.pieces == 1


# --------------------------------------------------------------------------------------------
# 4. invariance under face order, vertex order and cyclic rotation of each face's corners


def shuffled(V, F, seed):
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(V))  # new vertex i is old vertex perm[i]
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(V))
    F2 = inv[F][rng.permutation(len(F))]
    shift = rng.integers(0, 3, len(F2))
    F2 = np.take_along_axis(F2, (shift[:, None] + np.arange(3)) % 3, axis=1)  # same winding
    return V[perm], F2


@pytest.mark.parametrize("seed", [7, 8])
@pytest.mark.parametrize("name", ["turbine", "hull", "scan"])
def test_invariant_under_reordering(name, seed, request):
    V, F, info, (V1, F1, rep) = request.getfixturevalue(name)
    V2, F2, rep2 = repair(*shuffled(V, F, seed=seed))
    np.testing.assert_array_equal(oriented_set(V2, F2), oriented_set(V1, F1))
    assert rep2 == rep


@pytest.mark.parametrize("name", ["turbine", "scan"])
def test_invariant_when_flipped_faces_come_first(name, request):
    """The consistent-winding pass starts from the first face: when that face is one of the
    deliberately flipped ones, whole bodies come out inside out and the vote must turn them back."""
    V, F, info, (V1, F1, rep) = request.getfixturevalue(name)
    order = np.argsort(~info["flipped"], kind="stable")
    V2, F2, rep2 = repair(V, F[order])
    np.testing.assert_array_equal(oriented_set(V2, F2), oriented_set(V1, F1))
    assert rep2 == rep


# --------------------------------------------------------------------------------------------
# 5. inside / outside and signed distance on the repaired meshes


def probe_points(V, F, eps=1e-3):
    c = V[F].mean(axis=1)
    off = (eps * face_size(V, F))[:, None] * unit_normals(V, F)
    return c - off, c + off


@pytest.mark.parametrize("name", ["scan", "hull"])
def test_inside_just_behind_faces(name, request):
    V, F, info, (V1, F1, rep) = request.getfixturevalue(name)
    if name == "hull":  # the main body: faces not on the sail
        _, idx = orientation_agrees(V1, F1, V, F[:, ::-1])
        sel = ~info["sail"][idx]
    else:
        sel = np.ones(len(F1), bool)
    q = MeshQuery(V1, F1)
    behind, front = probe_points(V1, F1[sel])
    assert q.inside(behind).mean() >= 0.95
    assert (~q.inside(front)).mean() >= 0.95
    lo, hi = V1.min(axis=0), V1.max(axis=0)
    ext = float(np.max(hi - lo))
    far = 0.5 * (lo + hi) + 10.0 * ext * np.array([[1.0, 0, 0], [0, -1.0, 0], [0.6, 0.0, 0.8]])
    assert not q.inside(far).any()
    assert np.abs(q.winding(far)).max() < 0.01


def test_inside_on_the_turbine(turbine):
    V, F, info, (V1, F1, rep) = turbine
    q = MeshQuery(V1, F1)
    pts = np.array([[0.0, 0.0, 10.0],      # tower
                    [8.0, 0.0, 71.0],      # nacelle
                    [-4.0, 0.0, 71.0],     # hub centre (and a blade root: winding 2)
                    [-4.0, 0.0, 71.0 + 30.0]])  # blade 0 (span along +z from the hub)
    assert q.inside(pts).all()
    out = np.array([[10.0, 10.0, 10.0], [-4.0, 0.0, 60.0], [0.0, 0.0, 200.0]])
    assert not q.inside(out).any()


def fd_gradient(fun, X, h):
    g = np.zeros_like(X)
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        g[:, i] = (fun(X + e) - fun(X - e)) / (2 * h)
    return g


@pytest.mark.parametrize("name", ["scan", "hull"])
def test_signed_distance_sign_and_gradient(name, request):
    V, F, info, (V1, F1, rep) = request.getfixturevalue(name)
    q = MeshQuery(V1, F1)
    ext = float(np.max(np.ptp(V1, axis=0)))
    rng = np.random.default_rng(3)
    if name == "scan":
        # 2 cm inside / outside of faces away from the holes and off the speck
        _, idx = orientation_agrees(V1, F1, V, unflip(F, info["flipped"]))
        speck = info["speck"][idx]
        boundary = V1[np.unique(boundary_vertices(F1))]
        c = V1[F1].mean(axis=1)
        far_from_holes = np.min(np.linalg.norm(c[:, None] - boundary[None], axis=2), axis=1) > 0.15
        pick = rng.choice(np.flatnonzero(far_from_holes & ~speck), 12, replace=False)
        depth = 0.02
        n = unit_normals(V1, F1[pick])
        inner, outer = c[pick] - depth * n, c[pick] + depth * n
    else:
        # inside the cylindrical mid part (off the axis, the medial axis) and outside it
        x = rng.uniform(25000.0, 40000.0, 12)
        phi = rng.uniform(0, 2 * np.pi, 12)
        r_in, r_out = rng.uniform(1500.0, 3000.0, 12), rng.uniform(3700.0, 5000.0, 12)
        ring = np.c_[np.zeros(12), np.cos(phi), np.sin(phi)]
        keep = np.sin(phi) < 0.3  # stay clear of the sail on top
        inner = (np.c_[x, np.zeros((12, 2))] + r_in[:, None] * ring)[keep]
        outer = (np.c_[x, np.zeros((12, 2))] + r_out[:, None] * ring)[keep]
    h = 1e-6 * ext
    for X, inside in ((inner, True), (outer, False)):
        s, g = q.signed(X)
        d, C = q.closest(X)
        np.testing.assert_allclose(np.abs(s), d)
        assert ((s < 0) == inside).all()
        np.testing.assert_allclose(np.linalg.norm(g, axis=1), 1.0, atol=1e-9)
        towards = np.einsum("ij,ij->i", g, C - X)
        assert ((towards > 0) == inside).all()  # inside: towards the surface; outside: away
        fd = fd_gradient(lambda Y: q.signed(Y)[0], X, h)
        np.testing.assert_allclose(fd, g, atol=1e-4)


def boundary_vertices(F):
    e = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    u, cnt = np.unique(e, axis=0, return_counts=True)
    return u[cnt == 1].ravel()


# --------------------------------------------------------------------------------------------
# 6. solid_angle_share: closed-surface sums and Girard's spherical excess


def girard_share(Q, A, B, C):
    """Omega / (4 pi) by spherical excess: angles of the spherical triangle of the unit directions,
    sign from the orientation seen from Q."""
    a, b, c = (x - Q for x in (A, B, C))
    a, b, c = (x / np.linalg.norm(x, axis=-1, keepdims=True) for x in (a, b, c))

    def angle(p, u, v):  # angle at p between great arcs p-u and p-v
        tu = u - np.sum(p * u, axis=-1, keepdims=True) * p
        tv = v - np.sum(p * v, axis=-1, keepdims=True) * p
        cos = np.sum(tu * tv, axis=-1) / (np.linalg.norm(tu, axis=-1) * np.linalg.norm(tv, axis=-1))
        return np.arccos(np.clip(cos, -1.0, 1.0))

    excess = angle(a, b, c) + angle(b, c, a) + angle(c, a, b) - np.pi
    sign = np.sign(np.einsum("...i,...i->...", a, np.cross(b, c)))
    return sign * excess / (4 * np.pi)


def test_solid_angle_share_sums_on_closed_icosphere():
    V, F = icosphere(subdivisions=2)
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    rng = np.random.default_rng(0)
    interior = rng.uniform(-0.5, 0.5, (5, 3))
    exterior = rng.normal(size=(5, 3))
    exterior *= (rng.uniform(1.2, 5.0, 5) / np.linalg.norm(exterior, axis=1))[:, None]
    exterior = np.vstack([exterior, [[0.0, 0.0, 1e3]]])
    for P, want in ((interior, 1.0), (exterior, 0.0)):
        for p in P:
            w = solid_angle_share(p[None, :], A, B, C)
            assert abs(w.sum() - want) < 1e-9
            w_inv = solid_angle_share(p[None, :], A, C, B)
            assert abs(w_inv.sum() + want) < 1e-9  # inverted: -1 inside
    # the very centre: every face's share equals its spherical-excess share
    np.testing.assert_allclose(solid_angle_share(np.zeros(3), A, B, C), girard_share(np.zeros(3), A, B, C),
                               atol=1e-12)


def test_solid_angle_share_matches_spherical_excess():
    rng = np.random.default_rng(5)
    n = 2000
    A, B, C = (rng.normal(size=(n, 3)) for _ in range(3))
    Q = rng.normal(size=(n, 3)) * 2.0
    np.testing.assert_allclose(solid_angle_share(Q, A, B, C), girard_share(Q, A, B, C), atol=1e-9)
    # broadcasting: one point against many triangles
    np.testing.assert_allclose(solid_angle_share(Q[0], A, B, C), girard_share(Q[0], A, B, C), atol=1e-9)
    # |share| < 1/2 always, and a point in the triangle's plane outside it sees nothing
    assert np.abs(solid_angle_share(Q, A, B, C)).max() < 0.5
    far_in_plane = A + 3.0 * (B - A) + 3.0 * (C - A)
    np.testing.assert_allclose(solid_angle_share(far_in_plane, A, B, C), 0.0, atol=1e-12)


# --------------------------------------------------------------------------------------------
# 7. exact segment distance against dense sampling


def test_segments_against_dense_sampling(scan):
    V, F, info, (V1, F1, rep) = scan
    q = MeshQuery(V1, F1)
    rng = np.random.default_rng(11)
    k, s = 24, 2000
    A = rng.uniform(-0.9, 0.9, (k, 3))
    B = A + rng.normal(size=(k, 3)) * rng.uniform(0.01, 0.6, (k, 1))
    A[0], B[0] = [0.2, 0.1, 0.55], [0.2, 0.1, 0.55]  # a point (zero length), near the surface
    d, u, P = q.segments(A, B)
    t = np.linspace(0.0, 1.0, s)
    X = A[:, None] + t[None, :, None] * (B - A)[:, None]
    sampled = q.distance(X.reshape(-1, 3)).reshape(k, s)
    smin = sampled.min(axis=1)
    half = 0.5 * np.linalg.norm(B - A, axis=1) / (s - 1)
    assert (d <= smin + 1e-12).all()
    assert (smin - d <= half + 1e-12).all()
    assert ((u >= 0) & (u <= 1)).all()
    # the reported closest pair really is at that distance, and P lies on the mesh
    np.testing.assert_allclose(np.linalg.norm(A + u[:, None] * (B - A) - P, axis=1), d, atol=1e-9)
    np.testing.assert_allclose(q.distance(P), 0.0, atol=1e-9)
    np.testing.assert_allclose(d[0], q.distance(A[:1])[0], atol=1e-12)


def test_segments_crossing_the_surface_are_zero(scan):
    V, F, info, (V1, F1, rep) = scan
    q = MeshQuery(V1, F1)
    c = V1[F1].mean(axis=1)
    n = unit_normals(V1, F1)
    pick = np.random.default_rng(2).choice(np.flatnonzero(~info["speck"]), 10, replace=False)
    A, B = c[pick] - 0.05 * n[pick], c[pick] + 0.05 * n[pick]
    d, u, P = q.segments(A, B)
    np.testing.assert_allclose(d, 0.0, atol=1e-12)
    np.testing.assert_allclose(A + u[:, None] * (B - A), P, atol=1e-9)
    # through the whole body, from far outside to far outside
    d2, _, _ = q.segments(np.array([[-5.0, 0.1, 0.2]]), np.array([[5.0, -0.1, 0.1]]))
    assert d2[0] == pytest.approx(0.0, abs=1e-12)


def test_segments_on_the_turbine(turbine):
    """Long segments in metres near intersecting bodies: exact <= sampled, within half a step."""
    V, F, info, (V1, F1, rep) = turbine
    q = MeshQuery(V1, F1)
    rng = np.random.default_rng(4)
    k, s = 12, 2000
    lo, hi = V1.min(axis=0), V1.max(axis=0)
    A = rng.uniform(lo - 5, hi + 5, (k, 3))
    B = rng.uniform(lo - 5, hi + 5, (k, 3))
    d, u, P = q.segments(A, B)
    t = np.linspace(0.0, 1.0, s)
    X = A[:, None] + t[None, :, None] * (B - A)[:, None]
    smin = q.distance(X.reshape(-1, 3)).reshape(k, s).min(axis=1)
    half = 0.5 * np.linalg.norm(B - A, axis=1) / (s - 1)
    assert (d <= smin + 1e-9).all()
    assert (smin - d <= half + 1e-9).all()


# --------------------------------------------------------------------------------------------
def test_all_faces_collapsing_is_an_input_error():
    from emmd_cli.errors import InputError

    with pytest.raises(InputError, match="degenerate"):  # a needle triangle passes check_mesh's area test
        repair(np.array([[0, 0, 0], [1e-10, 0, 0], [0.5, 1, 0]]), np.array([[0, 1, 2]]))


def test_merged_vertices_counts_only_merges():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5], [5, 5, 5 + 1e-12], [6, 5, 5]], float)
    F = np.array([[0, 1, 2], [3, 4, 5]])  # the second face collapses: vertices 3 and 4 are one
    _, F1, rep = repair(V, F)
    assert rep.dropped_faces == 1 and len(F1) == 1
    assert rep.merged_vertices == 1
