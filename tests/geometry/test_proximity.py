import numpy as np
import pytest
import trimesh

from emmd_cli.geometry.proximity import point_mesh_distance


def test_distance_to_a_box():
    box = trimesh.creation.box(extents=(2, 2, 2))
    P = np.array([[0, 0, 3.0], [3, 3, 0], [0.5, 0.2, 0.0], [2, 0, 0]])
    d = point_mesh_distance(P, box.vertices, box.faces)
    assert d == pytest.approx([2.0, np.sqrt(8.0), 0.5, 1.0])  # the third point is inside, 0.5 from a face


def test_against_dense_sampling(rng):
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    P = rng.normal(size=(40, 3)) * 2
    S, _ = trimesh.sample.sample_surface(mesh, 200_000, seed=1)
    brute = np.sqrt(((P[:, None] - S[None]) ** 2).sum(-1)).min(axis=1)
    d = point_mesh_distance(P, mesh.vertices, mesh.faces)
    assert np.all(d <= brute + 1e-12) and np.all(brute - d < 0.02)
