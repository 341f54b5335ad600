"""Occlusion-aware camera targets (emmd_cli.geometry.viewpoints): a sample whose normal viewpoint is blocked by a plate,
or lies inside a box, gets a tilted viewpoint that sees it; a sample under a roof gets none (hidden); open
samples keep the normal viewpoint; the answer is deterministic and unit-free."""

import numpy as np
import pytest
import trimesh

from emmd_cli.geometry import viewpoints as vp
from emmd_cli.geometry.proximity import MeshQuery
from emmd_cli.geometry.visibility import Occluder

UP = np.array([0.0, 0.0, 1.0])
STANDOFF, CLEARANCE = 3.0, 1.0


def plate(z: float, half: float, centre=(0.0, 0.0)):
    """A square plate at height z (two triangles, facing +z)."""
    cx, cy = centre
    V = np.array([[cx - half, cy - half, z], [cx + half, cy - half, z], [cx + half, cy + half, z],
                  [cx - half, cy + half, z]], float)
    return V, np.array([[0, 1, 2], [0, 2, 3]])


def join(*parts):
    V, F, n = [], [], 0
    for v, f in parts:
        V.append(v)
        F.append(f + n)
        n += len(v)
    return np.vstack(V), np.vstack(F)


def solve(mesh, S, clearance=CLEARANCE, scale=1.0):
    V, F = mesh
    N = np.tile(UP, (len(S), 1))
    return vp.viewpoints(S * scale, N, STANDOFF * scale, clearance * scale, MeshQuery(V * scale, F),
                         Occluder(V * scale, F))


def check_seen(mesh, res, S, i, clearance=CLEARANCE):
    """Sample i's target is at the stand-off, within the largest tilt, looks at it, sees it, keeps the clearance."""
    V, F = mesh
    t, v = res.targets[i], res.views[i]
    assert np.linalg.norm(t - S[i]) == pytest.approx(STANDOFF)
    assert np.allclose(v, (S[i] - t) / STANDOFF)                  # the camera looks at the sample
    tilt = np.arccos(np.clip(-v @ UP, -1, 1))
    assert 0 < tilt <= max(vp.TILTS) + 1e-12
    assert Occluder(V, F).visible_from_surface(S[i:i + 1], UP[None], t[None])[0]
    assert MeshQuery(V, F).signed(t[None])[0][0] >= clearance


def test_blocked_normal_viewpoint_gets_a_visible_one():
    # floor at z = 0; a small plate at z = 1.5 hides the normal viewpoint (0, 0, 3) of the sample at the origin,
    # and the first tilt (0.3 rad) too; the sample at x = 4 is in the open
    mesh = join(plate(0.0, 8.0), plate(1.5, 0.6))
    S = np.array([[0.0, 0.0, 0.0], [4.0, 0.0, 0.0]])
    occ = Occluder(*mesh)
    assert not occ.visible_from_surface(S[:1], UP[None], S[:1] + STANDOFF * UP)[0]   # the scene does what it says
    res = solve(mesh, S)
    assert res.usable.all() and res.moved.tolist() == [True, False] and res.blocked.tolist() == [True, False]
    check_seen(mesh, res, S, 0)
    assert np.arccos(-res.views[0] @ UP) == pytest.approx(vp.TILTS[1])   # the smallest tilt that sees it
    assert np.array_equal(res.targets[1], S[1] + STANDOFF * UP) and np.array_equal(res.views[1], -UP)
    assert res.report() == {"targets_reoriented": 1, "targets_hidden": 0, "targets_blocked": 1}


@pytest.mark.parametrize("clearance", [CLEARANCE, 0.0])  # inside a body is ruled out at zero clearance too
def test_viewpoint_inside_a_body_moves_out(clearance):
    box = trimesh.creation.box(extents=(1.0, 1.0, 2.0))
    box.apply_translation([0.0, 0.0, 3.0])                         # (0, 0, 3) is inside it
    mesh = join(plate(0.0, 8.0), (np.asarray(box.vertices), np.asarray(box.faces)))
    S = np.array([[0.0, 0.0, 0.0]])
    assert MeshQuery(*mesh).signed(S + STANDOFF * UP)[0][0] < 0
    res = solve(mesh, S, clearance)
    assert res.usable[0] and res.moved[0] and not res.blocked[0]
    check_seen(mesh, res, S, 0, clearance)


def test_sample_under_a_roof_is_hidden():
    mesh = join(plate(0.0, 8.0), plate(1.0, 6.0))                # every tilt up to 0.9 rad meets the roof
    S = np.array([[0.0, 0.0, 0.0]])
    res = solve(mesh, S)
    assert res.hidden.tolist() == [True] and not res.moved[0]
    assert res.report()["targets_hidden"] == 1


def test_deterministic_and_unit_free():
    mesh = join(plate(0.0, 8.0), plate(1.5, 0.6), plate(1.2, 0.5, (2.0, 1.0)))
    g = np.linspace(-1.5, 3.0, 7)
    S = np.array([[x, y, 0.0] for x in g for y in g])
    a, b = solve(mesh, S), solve(mesh, S)
    assert np.array_equal(a.targets, b.targets) and np.array_equal(a.views, b.views)
    assert a.moved.any()
    c = solve(mesh, S, scale=1024.0)                               # a power of two: scaling is exact
    assert np.array_equal(c.usable, a.usable) and np.array_equal(c.moved, a.moved)
    assert np.allclose(c.targets / 1024.0, a.targets, atol=1e-12) and np.allclose(c.views, a.views, atol=1e-12)
