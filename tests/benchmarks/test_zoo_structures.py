"""benchmarks/zoo_structures.py: the 3-D structure problems are deterministic, every witness passes the
independent checker, a witness moved into the structure (or a zone, or onto another agent) fails it, the
meshes load with trimesh as the surface the checker uses, and the checker's conventions (Panda forward
kinematics, gimbal rotations, quaternions, the exact cylinder test) hold against references."""

import dataclasses
import io
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import independent_check as ic  # noqa: E402  (benchmarks/ is not a package)
import zoo_structures as zs  # noqa: E402


@pytest.fixture(scope="module")
def zoo():
    return zs.problems(certify=False)


def _by_name(zoo):
    return {p.name: p for p in zoo}


def _first(zoo, variant, structure=None):
    return next(p for p in zoo if p.name.split("/")[2] == variant
                and (structure is None or p.tags.get("structure") == structure))


def _constraints(result):
    return {v["constraint"] for v in result["violations"]}


def test_problems_are_deterministic(zoo):
    again = zs.problems(certify=False)
    assert [p.name for p in again] == [p.name for p in zoo]
    for a, b in zip(zoo, again):
        assert a.args == b.args and a.files == b.files and a.tags == b.tags
        assert (a.witness is None) == (b.witness is None)
        if a.witness is not None:
            assert np.array_equal(a.witness, b.witness)


def test_the_zoo_has_every_class_variant_and_pairing(zoo):
    names = [p.name for p in zoo]
    assert len(set(names)) == len(names) and 100 <= len(zoo) <= 120
    klasses = Counter(p.klass for p in zoo)
    for structure in zs.CLASSES:
        assert klasses[f"drone-{structure}"] >= 4 and klasses[f"multirotor-{structure}"] >= 4
    assert 4 <= klasses["panda-table"] <= 6
    assert all(p.seeds == zs.DRONE_SEEDS for p in zoo if p.name.split("/")[2] == "drone")
    pairs = Counter(p.tags["pair"] for p in zoo if "pair" in p.tags)
    assert pairs and set(pairs.values()) == {2}
    fleets = {}
    for p in zoo:
        if "fleet" in p.tags:
            fleets.setdefault(p.tags["fleet"], set()).add(p.tags["agents"])
            assert p.check["horizon"] == zs.FLEET_T
    assert fleets and all(v == {1, 3} for v in fleets.values())
    extents = [p.tags["extent"] for p in zoo if "extent" in p.tags]
    assert min(extents) <= 0.05 * 1.001 and max(extents) >= 2000 * 0.999
    infeasible = [p for p in zoo if p.expect == "infeasible"]
    assert len(infeasible) == 4 and all(p.witness is None and p.reason for p in infeasible)


def test_every_witness_passes_the_checker(zoo):
    for p in zoo:
        if p.expect == "feasible":
            r = zs.check(p, p.witness_columns, p.witness)
            assert r["feasible"], (p.name, r["violations"][:3])
            assert r["min_clearance"] >= p.check["clearance"]


def test_a_witness_csv_reads_back_and_passes(zoo, tmp_path):
    for variant in ("drone", "multirotor-zones", "multirotor-fleet3", "drone-fleet1", "panda"):
        p = _first(zoo, variant)
        path = tmp_path / "w.csv"
        path.write_text(p.witness_csv())
        cols, states = ic.read_plan_csv(path)
        assert zs.check(p, cols, states)["feasible"], p.name


def _moved(W, k, point):
    """The witness with waypoint k (of agent 0 for a fleet) moved to ``point``."""
    W = np.array(W, dtype=float)
    (W[0] if W.ndim == 3 else W)[k, :3] = point
    return W


def test_a_witness_moved_onto_the_structure_fails(zoo):
    for klass in sorted({p.klass for p in zoo if p.robot in ("drone", "multirotor") and p.expect == "feasible"}):
        p = next(q for q in zoo if q.klass == klass)
        k = p.check["horizon"] // 2
        r = zs.check(p, p.witness_columns, _moved(p.witness, k, p.check["V"][0]))
        assert not r["feasible"] and "clearance" in _constraints(r), p.name
        assert r["min_clearance"] <= 0.0


def test_a_witness_moved_inside_a_box_is_inside(zoo):
    p = _first(zoo, "drone", "boxes")
    centre = p.check["V"][:8].mean(axis=0)  # the first box's corners come first
    r = zs.check(p, p.witness_columns, _moved(p.witness, 10, centre))
    assert {"inside", "clearance", "step"} <= _constraints(r)
    assert r["min_clearance"] < 0


def test_a_panda_camera_in_the_object_fails(zoo):
    p = _first(zoo, "panda")
    k = p.check["horizon"] // 2
    P, _ = zs.panda_camera(p.witness[k, :7])
    shifted = dataclasses.replace(p, check={**p.check, "V": p.check["V"] + (P[0] - p.check["V"][0])})
    r = zs.check(shifted, p.witness_columns, p.witness)
    assert not r["feasible"] and "clearance" in _constraints(r)
    W = p.witness.copy()
    W[k:, 0] += 0.5  # a jump of joint 1: too fast, and the CSV's camera no longer matches the joints
    assert {"velocity", "acceleration"} <= _constraints(zs.check(p, p.witness_columns, W))
    W = p.witness.copy()
    W[:, 7] += 0.01
    assert "camera_position" in _constraints(zs.check(p, p.witness_columns, W))


def test_zones_and_separation_are_enforced(zoo):
    p = _first(zoo, "multirotor-zones")
    cyl = p.check["zones"]["keep_out"][0]
    inside_zone = [*cyl["center"], np.mean(cyl["z"])]
    k = p.check["horizon"] // 2
    assert "keep_out" in _constraints(zs.check(p, p.witness_columns, _moved(p.witness, k, inside_zone)))
    W = np.array(p.witness)
    W[k, 2] = p.check["zones"]["geofence"]["z"][1] + 1.0  # above the ceiling
    assert "geofence" in _constraints(zs.check(p, p.witness_columns, W))
    d = _first(zoo, "drone-zones")
    W = np.array(d.witness)
    W[3, :2] = np.asarray(d.check["zones"]["geofence"]["polygon"]).max(axis=0) * 2 + 1.0
    assert "geofence" in _constraints(zs.check(d, d.witness_columns, W))
    for variant in ("drone-fleet3", "multirotor-fleet3"):
        f = _first(zoo, variant)
        W = np.array(f.witness)
        W[1] = W[0]
        r = zs.check(f, f.witness_columns, W)
        assert "separation" in _constraints(r) and r["min_separation"] <= 0.0


def test_multirotor_dynamics_are_checked(zoo):
    p = _first(zoo, "multirotor")
    cols = list(p.witness_columns)
    no_v = [c for c in cols if c not in ("vx", "vy", "vz")]
    assert zs.check(p, no_v, p.witness[:, [cols.index(c) for c in no_v]])["feasible"]
    W = p.witness.copy()
    W[5, cols.index("yaw")] += 1.0
    assert {"yaw_rate", "attitude"} <= _constraints(zs.check(p, cols, W))
    W = p.witness.copy()
    W[:, cols.index("vx")] *= 3.0
    assert {"spline", "start velocity"} & _constraints(zs.check(p, cols, W))
    W = p.witness.copy()
    W[:, cols.index("gimbal_pitch")] = np.radians(60.0)
    assert "gimbal_pitch" in _constraints(zs.check(p, cols, W))


def test_meshes_load_with_trimesh_as_the_checked_surface(zoo):
    for p in zoo:
        name = p.check["mesh"]
        content = p.files[name]
        data = content if isinstance(content, bytes) else content.encode()
        m = trimesh.load(io.BytesIO(data), file_type=name.rsplit(".", 1)[1], process=False, force="mesh")
        if p.expect == "infeasible":
            assert len(m.faces) > 0
            continue
        V = np.asarray(m.vertices, dtype=float)
        if p.robot == "panda":
            pose = p.check["object_pose"]
            V = V @ ic.quat_to_rot(pose[3:]).T + pose[:3]
        scale = float(np.ptp(p.check["V"], axis=0).max())
        assert np.allclose(V.min(axis=0), p.check["V"].min(axis=0), atol=1e-6 * scale, rtol=0), p.name
        assert np.allclose(V.max(axis=0), p.check["V"].max(axis=0), atol=1e-6 * scale, rtol=0), p.name
        assert len(m.faces) >= len(p.check["F"])


def test_panda_kinematics_match_published_flange_poses():
    # Reference flange poses of the Panda (no camera offset), as tests/kernels/test_kinematics.py has them.
    P, R = zs.panda_camera(np.zeros(7), offset=(0.0, 0.0, 0.0))
    assert np.allclose(P[0], [0.088, 0.0, 0.926], atol=2e-6) and np.allclose(R[0], np.diag([1.0, -1.0, -1.0]))
    q = np.array([0.1, -0.5, 0.2, -1.8, 0.3, 1.5, -0.4])
    P, R = zs.panda_camera(q, offset=(0.0, 0.0, 0.0))
    assert np.allclose(P[0], [0.344371, 0.173015, 0.741326], atol=2e-6)
    assert np.allclose(R[0], [[0.726858, 0.676841, 0.116467], [0.639379, -0.728795, 0.245056],
                              [0.250744, -0.103654, -0.962488]], atol=2e-6)
    Pc, _ = zs.panda_camera(q)  # the camera 5 cm along the flange's z axis
    assert np.allclose(Pc[0], P[0] + 0.05 * R[0][:, 2])


def test_gimbal_and_quaternion_conventions():
    R = zs.gimbal_rotation(0.0, 0.0)
    assert np.allclose(R[:, 2], [1, 0, 0]) and np.allclose(R[:, 0], [0, -1, 0]) and np.allclose(R[:, 1], [0, 0, -1])
    R = zs.gimbal_rotation(np.pi / 2, -np.pi / 4)
    assert np.allclose(R[:, 2], [0, np.sqrt(0.5), -np.sqrt(0.5)]) and abs(R[2, 0]) < 1e-15  # level image x
    rng = np.random.default_rng(0)
    Rs = ic.quat_to_rot(rng.normal(size=(200, 4)))
    q = zs.rotation_to_quat(Rs)
    assert np.all(q[:, 0] >= 0) and np.allclose(np.linalg.norm(q, axis=1), 1)
    assert np.allclose(ic.quat_to_rot(q), Rs, atol=1e-12)


def test_the_cylinder_test_agrees_with_dense_sampling():
    rng = np.random.default_rng(1)
    zone = {"center": [0.3, -0.2], "radius": 1.0, "z": [-0.5, 0.5]}
    S0, S1 = rng.uniform(-2, 2, size=(2000, 3)), rng.uniform(-2, 2, size=(2000, 3))
    S1[:200, :2] = S0[:200, :2]  # vertical segments
    S1[200:400, 2] = S0[200:400, 2]  # level ones
    lo, hi = zs._cylinder_overlap(S0, S1, zone, np.zeros(len(S0)))
    s = np.linspace(0, 1, 4001)[None, :, None]
    X = S0[:, None] + s * (S1 - S0)[:, None]
    dense = ((np.linalg.norm(X[..., :2] - zone["center"], axis=2) < 1.0) & (np.abs(X[..., 2]) < 0.5)).any(axis=1)
    exact = lo < hi
    assert np.all(exact[dense])  # every breach the samples see is found
    assert np.all(hi[exact & ~dense] - lo[exact & ~dense] < 1e-3)  # the rest are slivers between samples


def test_a_holdout_set_draws_other_structures_of_the_same_classes(zoo):
    """Hold-out set 1: every structure class with its problems, other structures (certified witnesses: the
    generator asserts each), names ending /h1."""
    held = zs.problems(draw=1)
    ours = [p for p in zoo if p.expect == "feasible" and p.robot != "panda"]
    assert Counter(p.klass for p in held) == Counter(p.klass for p in ours)
    assert all(p.name.endswith("/h1") for p in held)
    by_name = {p.name: p for p in ours}
    assert all(p.files != by_name[p.name[:-3]].files for p in held)
