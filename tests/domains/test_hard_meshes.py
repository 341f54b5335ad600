"""The hard-mesh generators really have the defects they claim."""

import numpy as np
import pytest
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from hard_meshes import HARD_MESHES, open_hull_mm, scan_with_holes, turbine_soup, write


def signed_volume(V, F):
    return float(np.linalg.det(V[F]).sum() / 6.0)


def edge_counts(F):
    """(undirected edges, how many faces use each, how many times each directed edge occurs)."""
    directed = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, undirected_count = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    _, directed_count = np.unique(directed, axis=0, return_counts=True)
    return undirected_count, directed_count


def face_components(F):
    m = trimesh.Trimesh(vertices=np.zeros((F.max() + 1, 3)), faces=F, process=False)
    return trimesh.graph.connected_components(m.face_adjacency, nodes=np.arange(len(F)))


@pytest.mark.parametrize("name", sorted(HARD_MESHES))
def test_deterministic_finite_valid(name):
    gen = HARD_MESHES[name]
    V, F = gen(seed=3)
    V2, F2 = gen(seed=3)
    np.testing.assert_array_equal(V, V2)
    np.testing.assert_array_equal(F, F2)
    assert V.dtype == np.float64 and V.ndim == 2 and V.shape[1] == 3
    assert F.dtype == np.int64 and F.ndim == 2 and F.shape[1] == 3
    assert np.isfinite(V).all()
    assert F.min() >= 0 and F.max() < len(V)
    assert 4_000 <= len(F) <= 30_000
    V3, F3, info = gen(seed=3, return_info=True)
    np.testing.assert_array_equal(V, V3)
    np.testing.assert_array_equal(F, F3)
    assert isinstance(info, dict)


def test_turbine_soup():
    V, F, info = turbine_soup(return_info=True)
    assert len(np.unique(F)) == F.size == len(V)  # no vertex index shared by two faces
    assert 0.10 <= info["flipped"].mean() <= 0.20
    assert 0.005 <= info["duplicate"].mean() <= 0.02
    assert not trimesh.Trimesh(V, F, process=False).is_watertight
    assert len(face_components(F)) == len(F)  # every face is its own piece
    height = V[:, 2].max() - V[:, 2].min()
    assert 100.0 <= height <= 120.0  # metres
    # Duplicated faces really coincide with another face.
    _, vid = np.unique(np.round(V, 6), axis=0, return_inverse=True)
    _, counts = np.unique(np.sort(vid.ravel()[F], axis=1), axis=0, return_counts=True)
    assert (counts > 1).sum() == info["duplicate"].sum()


def test_open_hull_mm():
    V, F, info = open_hull_mm(return_info=True)
    undirected, directed = edge_counts(F)
    assert (undirected == 1).any()  # boundary edges: the hull is open
    assert (directed == 1).all()  # but winding is consistent ...
    assert signed_volume(V, F) < 0  # ... and inverted
    ext = V.max(axis=0) - V.min(axis=0)
    assert 55_000 <= ext.max() <= 65_000  # millimetres
    assert 6_500 <= ext[1] <= 7_500  # hull diameter
    assert len(face_components(F)) == 2  # hull + sail
    assert info["sail"].sum() > 0 and info["removed_faces"] > 0
    sail = trimesh.Trimesh(V, F[info["sail"]], process=False)
    assert sail.is_watertight  # the sail is a closed separate body
    assert signed_volume(V, F[info["sail"]]) < 0


def test_scan_with_holes():
    V, F, info = scan_with_holes(return_info=True)
    undirected, directed = edge_counts(F)
    assert (undirected == 1).any()
    assert (directed > 1).any()  # inconsistent winding (the flipped patch)
    assert 3 <= info["holes"] <= 6 and info["flipped"].any()
    # One boundary loop per hole.
    m = trimesh.Trimesh(V, F, process=False)
    b = m.edges_sorted[trimesh.grouping.group_rows(m.edges_sorted, require_count=1)]
    g = coo_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])), shape=(len(V), len(V)))
    n_cc, labels = connected_components(g, directed=False)
    assert len(np.unique(labels[b.ravel()])) == info["holes"]
    comps = face_components(F)
    assert len(comps) >= 2
    speck = min(comps, key=len)
    np.testing.assert_array_equal(np.sort(speck), np.flatnonzero(info["speck"]))
    pts = V[np.unique(F[speck])]
    assert np.ptp(pts, axis=0).max() < 0.02  # ~1 cm across (metres)
    main = V[np.unique(F[~info["speck"]])]
    gap = np.linalg.norm(main[:, None] - pts.mean(0), axis=2).min()
    assert 0.03 < gap < 0.08  # floats ~5 cm off the surface
    assert 0.9 <= np.ptp(main, axis=0).max() <= 1.1


@pytest.mark.parametrize("suffix", [".stl", ".obj", ".ply"])
@pytest.mark.parametrize("name", sorted(HARD_MESHES))
def test_write_roundtrip(tmp_path, name, suffix):
    V, F = HARD_MESHES[name]()
    path = write(V, F, tmp_path / f"{name}{suffix}")
    loaded = trimesh.load(path, force="mesh", process=False)
    assert len(loaded.faces) == len(F)
