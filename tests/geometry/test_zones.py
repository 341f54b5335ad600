"""Keep-out shapes against an independent oracle (shapely/GEOS for polygons, dense sampling for 3-D), and
their signed distances against finite differences."""

import numpy as np
import pytest
import shapely

from emmd_cli.errors import InputError
from emmd_cli.geometry.zones import Box, Cylinder, Prism, check_polygon

L_SHAPE = np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 3], [0, 3]], float)  # non-convex
SHAPES = {
    "box2": Box(np.array([0.0, 0.0]), np.array([2.0, 1.0])),
    "box3": Box(np.array([0.0, 0.0, 0.0]), np.array([2.0, 1.0, 3.0])),
    "L2": Prism(L_SHAPE),
    "L3": Prism(L_SHAPE, (0.5, 2.0)),
    "cylinder": Cylinder(np.array([1.0, 1.0]), 0.8, (0.0, 2.0)),
}


def _points(shape, n, rng):
    return rng.uniform(-1.5, 4.5, size=(n, shape.dim))


def test_polygon_distance_and_inside_match_shapely(rng):
    poly = shapely.Polygon(L_SHAPE)
    P = rng.uniform(-1, 5, size=(500, 2))
    d, _ = Prism(L_SHAPE).signed(P)
    ref = np.array([(-1 if poly.contains(shapely.Point(p)) else 1) * poly.exterior.distance(shapely.Point(p))
                    for p in P])
    np.testing.assert_allclose(d, ref, atol=1e-12)


def test_polygon_segments_match_shapely(rng):
    poly = shapely.Polygon(L_SHAPE)
    A, B = rng.uniform(-1, 5, size=(600, 2)), rng.uniform(-1, 5, size=(600, 2))
    meets = Prism(L_SHAPE).segments_meet(A, B)
    ref = np.array([shapely.LineString([a, b]).intersection(poly).length > 0 or poly.contains(shapely.Point(a))
                    for a, b in zip(A, B)])
    assert meets.any() and (~meets).any()
    np.testing.assert_array_equal(meets, ref)


@pytest.mark.parametrize("name", list(SHAPES))
def test_segments_meet_matches_dense_sampling(name, rng):
    shape = SHAPES[name]
    A, B = _points(shape, 400, rng), _points(shape, 400, rng)
    meets = shape.segments_meet(A, B)
    u = np.linspace(0, 1, 4001)[:, None]
    dense = np.array([(shape.signed(a + u * (b - a))[0] < -1e-9).any() for a, b in zip(A, B)])
    grazing = np.array([abs(shape.signed(a + u * (b - a))[0]).min() < 1e-3 for a, b in zip(A, B)])
    assert meets.any() and (~meets).any()
    np.testing.assert_array_equal(meets[~grazing], dense[~grazing])


@pytest.mark.parametrize("name", list(SHAPES))
def test_signed_distance_gradient(name, rng):
    shape = SHAPES[name]
    X = _points(shape, 300, rng)
    d, g = shape.signed(X)
    h = 1e-6
    for k in range(shape.dim):
        E = np.zeros_like(X)
        E[:, k] = h
        fd = (shape.signed(X + E)[0] - shape.signed(X - E)[0]) / (2 * h)
        smooth = np.abs(fd - g[:, k]) < 1e-4
        assert smooth.mean() > 0.97  # the medial axis and rims are kinks


def test_box_signed_distance_exact(rng):
    box = SHAPES["box3"]
    X = rng.uniform(-2, 5, size=(300, 3))
    outside = np.sqrt(np.sum(np.maximum(np.maximum(box.lo - X, X - box.hi), 0) ** 2, axis=1))
    inside = np.minimum(np.min(X - box.lo, axis=1), np.min(box.hi - X, axis=1))
    ref = np.where(outside > 0, outside, -np.maximum(inside, 0))
    np.testing.assert_allclose(box.signed(X)[0], ref, atol=1e-12)


@pytest.mark.parametrize("poly,needle", [
    ([[0, 0], [1, 1], [1, 0], [0, 1]], "crosses itself"),
    ([[0, 0], [1, 0]], "at least 3"),
    ([[0, 0], [1, 0], [2, 0]], "no area"),
    ([[0, 0], [1, 0], [float("nan"), 1]], "NaN"),
])
def test_bad_polygons(poly, needle):
    with pytest.raises(InputError, match=needle):
        check_polygon(poly, "keep_out[0]")


def test_closed_ring_is_accepted():
    assert len(check_polygon([[0, 0], [1, 0], [1, 1], [0, 0]], "geofence")) == 3


@pytest.mark.parametrize("name", list(SHAPES))
def test_lowest_on_segments_matches_dense_sampling(name, rng):
    from emmd_cli.geometry.zones import lowest_on_segments

    shape = SHAPES[name]
    A, B = _points(shape, 200, rng), _points(shape, 200, rng)
    d, t, g = lowest_on_segments(shape.signed, A, B)
    u = np.linspace(0, 1, 2001)[:, None]
    dense = np.array([shape.signed(a + u * (b - a))[0].min() for a, b in zip(A, B)])
    np.testing.assert_allclose(shape.signed(A + t[:, None] * (B - A))[0], d)  # a value on the segment, at t
    found = d <= dense + 1e-5 * (1 + np.abs(dense))  # as low as 2,001 samples find
    assert found.mean() >= (1.0 if name.startswith(("box", "cyl")) else 0.9)


def test_fence_leaves_matches_shapely(rng):
    from emmd_cli.geometry.airspace import Airspace

    fence = Airspace(fence=Prism(L_SHAPE))
    poly = shapely.Polygon(L_SHAPE)
    A, B = rng.uniform(-0.5, 4.5, size=(600, 2)), rng.uniform(-0.5, 4.5, size=(600, 2))
    (_, leaves), = fence.breaches(A, B)
    ref = np.array([not poly.covers(shapely.LineString([a, b])) for a, b in zip(A, B)])
    np.testing.assert_array_equal(leaves, ref)


def test_chunked_polygon_tests_give_the_same_answers(rng, monkeypatch):
    import emmd_cli.geometry.zones as zones

    P = rng.uniform(-1, 5, size=(300, 2))
    A, B = rng.uniform(-1, 5, size=(200, 2)), rng.uniform(-1, 5, size=(200, 2))
    whole = Prism(L_SHAPE).signed(P), Prism(L_SHAPE).segments_meet(A, B), zones.polygon_leaves(A, B, L_SHAPE)
    monkeypatch.setattr(zones, "POINT_EDGE_PAIRS", 50)
    chunked = Prism(L_SHAPE).signed(P), Prism(L_SHAPE).segments_meet(A, B), zones.polygon_leaves(A, B, L_SHAPE)
    np.testing.assert_array_equal(whole[0][0], chunked[0][0])
    np.testing.assert_array_equal(whole[0][1], chunked[0][1])
    np.testing.assert_array_equal(whole[1], chunked[1])
    np.testing.assert_array_equal(whole[2], chunked[2])


def test_too_many_polygon_vertices_are_refused():
    from emmd_cli.geometry.airspace import from_spec
    from emmd_cli.spec import parse_spec

    ring = [[np.cos(a), np.sin(a)] for a in np.linspace(0, 2 * np.pi, 2500, endpoint=False)]
    with pytest.raises(InputError, match="polygon vertices"):
        from_spec(parse_spec({"geofence": {"polygon": ring}}), 2)
