"""The polygon signed-distance kernel against the NumPy code it replaced, on random and on adversarial
points (vertices, edges, outside the bounding box), for convex and non-convex polygons."""

import numpy as np
import pytest

from emmd_cli.geometry import zones


@pytest.mark.parametrize("m", [3, 7, 12, 40])
def test_matches_numpy(m):
    rng = np.random.default_rng(m)
    ang = np.sort(rng.uniform(0, 2 * np.pi, m))
    poly = np.stack([np.cos(ang), np.sin(ang)], axis=1) * rng.uniform(0.5, 1.5, size=(m, 1))  # star-shaped
    edges = poly + rng.uniform(size=(m, 1)) * (np.roll(poly, -1, axis=0) - poly)
    P = np.vstack([rng.uniform(-2, 2, size=(2000, 2)), poly, edges, [[50.0, -50.0]]])
    d, g = zones._polygon_signed(P, poly)
    d_ref, g_ref = zones._polygon_signed_numpy(P, poly)
    np.testing.assert_array_equal(d, d_ref)
    np.testing.assert_allclose(g, g_ref, atol=1e-15)


@pytest.mark.parametrize("d", [2, 3])
def test_boxes_match_the_box_formula(d):
    """The least signed distance to many boxes (and its gradient) against the Box zones one by one, at random
    points, on faces, at corners and at the boxes' centres."""
    from emmd_cli.kernels.polygon import boxes_signed

    rng = np.random.default_rng(d)
    lo = rng.uniform(-1, 1, size=(9, d))
    hi = lo + rng.uniform(0.01, 0.5, size=(9, d))
    boxes = [zones.Box(a, b) for a, b in zip(lo, hi)]
    P = np.vstack([rng.uniform(-1.5, 1.5, size=(3000, d)), lo, hi, 0.5 * (lo + hi)])
    d_k, g_k = boxes_signed(P, lo, hi)
    each = [b.signed(P) for b in boxes]
    D = np.stack([e[0] for e in each], axis=1)
    k = np.argmin(D, axis=1)
    rows = np.arange(len(P))
    np.testing.assert_array_equal(d_k, D[rows, k])
    np.testing.assert_allclose(g_k, np.stack([e[1] for e in each], axis=1)[rows, k], atol=1e-15)
