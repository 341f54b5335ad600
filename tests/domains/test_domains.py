"""Domain loading: mesh formats, OBJ with materials, multi-body scenes, point clouds with fields,
sample files, bundled names; stand-off and utility weights."""

import numpy as np
import pytest
import trimesh

from emmd_cli.domains.load import bundled_meshes, load_input
from emmd_cli.errors import InputError
from emmd_cli.planner import PlanRequest
from emmd_cli.sampling import build_samples


def _rng():
    return np.random.default_rng(0)


@pytest.mark.parametrize("suffix", ["stl", "obj", "ply", "off", "glb"])
def test_mesh_formats(tmp_path, suffix):
    path = tmp_path / f"box.{suffix}"
    trimesh.creation.box(extents=(2.0, 1.0, 0.5)).export(str(path))
    dom = load_input(str(path), 500, _rng())
    assert dom.kind == "mesh" and dom.surface.shape == (500, 3)
    assert np.allclose(np.abs(dom.surface).max(axis=0), [1.0, 0.5, 0.25], atol=1e-9)
    assert np.allclose(np.linalg.norm(dom.normals, axis=1), 1.0)


def test_area_weighted_sampling(tmp_path):
    """A 2 x 1 x 0.5 box: the share of samples on the two 2 x 1 faces is their share of area."""
    path = tmp_path / "b.stl"
    trimesh.creation.box(extents=(2.0, 1.0, 0.5)).export(str(path))
    dom = load_input(str(path), 20000, _rng())
    top_bottom = np.mean(np.abs(dom.normals[:, 2]) > 0.9)
    assert top_bottom == pytest.approx(4.0 / 7.0, abs=0.015)


def test_obj_with_texture_and_material(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl skin\nKd 0.8 0.8 0.8\nmap_Kd missing_texture.png\n")
    (tmp_path / "t.obj").write_text(
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\n"
        "usemtl skin\nf 1/1 2/2 3/3\nf 1/1 2/2 4/3\nf 1/1 3/2 4/3\nf 2/1 3/2 4/3\n")
    dom = load_input(str(tmp_path / "t.obj"), 100, _rng())
    assert dom.surface.shape == (100, 3)


def test_scene_with_several_bodies_is_concatenated(tmp_path):
    a = trimesh.creation.box(extents=(1, 1, 1))
    b = trimesh.creation.box(extents=(1, 1, 1))
    b.apply_translation([5, 0, 0])
    path = tmp_path / "scene.glb"
    trimesh.Scene([a, b]).export(str(path))
    dom = load_input(str(path), 2000, _rng())
    far = np.mean(dom.surface[:, 0] > 2.5)
    assert far == pytest.approx(0.5, abs=0.05)


def test_point_cloud_ply_fields(tmp_path):
    path = tmp_path / "cloud.ply"
    path.write_text("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                    "property uchar red\nproperty float quality\nend_header\n"
                    "0 0 0 255 0.5\n1 0 0 0 0.1\n0 1 0 10 0.9\n0 0 1 20 0.0\n")
    dom = load_input(str(path), 10, _rng())
    assert dom.kind == "cloud" and len(dom.surface) == 4
    assert np.allclose(dom.fields["quality"], [0.5, 0.1, 0.9, 0.0])
    assert np.allclose(dom.fields["red"], [255, 0, 10, 20])


def test_field_utility_from_csv_column(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("x,y,heat\n0,0,1\n1,0,3\n0,1,0\n")
    spec = tmp_path / "s.yaml"
    spec.write_text("utility:\n  - {type: field, name: heat}\n")
    ss = build_samples(PlanRequest(input=str(path), spec=str(spec)))
    assert np.allclose(ss.weights, [0.25, 0.75, 0.0])


def test_npy_and_npz_samples(tmp_path):
    pts = np.random.default_rng(0).random((20, 3))
    np.save(tmp_path / "p.npy", pts)
    np.savez(tmp_path / "p.npz", samples=pts[:, :2], weights=np.arange(1, 21.0))
    assert load_input(str(tmp_path / "p.npy"), 5, _rng()).surface.shape == (20, 3)
    dom = load_input(str(tmp_path / "p.npz"), 5, _rng())
    assert dom.surface.shape == (20, 2) and dom.weights[-1] == 20


def test_bundled_names_resolve():
    names = bundled_meshes()
    assert {"bunny", "featuretype"} <= set(names)
    assert load_input("bunny", 50, _rng()).kind == "mesh"
    with pytest.raises(InputError, match="bundled meshes"):
        load_input("no_such_mesh", 50, _rng())


def test_standoff_and_cone_utility(tmp_path):
    path = tmp_path / "b.stl"
    trimesh.creation.box(extents=(1.0, 1.0, 1.0)).export(str(path))
    spec = tmp_path / "s.yaml"
    spec.write_text("utility:\n  - {type: cone, direction: [0, 0, 1], half_angle: 0.3}\n")
    ss = build_samples(PlanRequest(input=str(path), spec=str(spec), samples=3000, standoff=0.25))
    top = ss.domain.normals[:, 2] > 0.9
    assert np.allclose(ss.weights[~top], 0.0) and ss.weights[top].sum() == pytest.approx(1.0)
    assert np.allclose(ss.targets - ss.domain.surface, 0.25 * ss.domain.normals)
