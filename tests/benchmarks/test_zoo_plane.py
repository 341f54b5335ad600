"""Tests of benchmarks/zoo_plane.py, the planar problems of the zoo: deterministic, every witness certified
by the independent checker (also read back from its CSV), a witness pushed into a wall or past a bound
fails it, the fleet's witnesses (A, T, 2) pass it agent by agent, and every spec is one the planner's spec
model accepts."""

import io
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from shapely.geometry import Point, Polygon

from emmd_cli.spec import parse_spec

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import independent_check  # noqa: E402
import zoo_plane  # noqa: E402  (benchmarks/ is not a package)


@pytest.fixture(scope="module")
def problems():
    return zoo_plane.problems()


def feasible(problems):
    return [p for p in problems if p.expect == "feasible"]


def first(problems, dynamics, klass="walls"):
    return next(p for p in feasible(problems) if p.klass == f"plane-{klass}-{dynamics}")


def fleet(problems):
    return [p for p in problems if p.klass == "plane-fleet-kinematic"]


def test_problems_are_deterministic(problems):
    again = zoo_plane.problems()
    assert [p.name for p in again] == [p.name for p in problems]
    for p, q in zip(problems, again):
        assert (p.files, p.args, p.check, p.seeds, p.expect, p.reason) == (q.files, q.args, q.check, q.seeds,
                                                                           q.expect, q.reason)
        assert (p.witness is None and q.witness is None) or np.array_equal(p.witness, q.witness)


def test_every_class_and_dynamics_has_its_problems(problems):
    names = [p.name for p in problems]
    assert len(set(names)) == len(names)
    for klass in zoo_plane.CLASSES:
        for dynamics in zoo_plane.DYNAMICS:
            group = [p for p in problems if p.klass == f"plane-{klass}-{dynamics}"]
            assert len(group) == zoo_plane.PER_PAIR
            assert all(p.seeds == ((0, 1, 2) if klass in ("walls", "zones") else (0,)) for p in group)
    horizons = {p.check["horizon"] for p in problems}
    assert {30, 60, 100, 150, 300} <= horizons
    extents = [p.check["extent"] for p in problems]
    assert min(extents) <= 0.05 * 1.01 and max(extents) >= 5000 * 0.99
    ratios = [p.check["step"] / p.check["extent"] for p in problems]
    assert min(ratios) >= 1 / 60 * 0.99 and max(ratios) <= 1 / 15 * 1.01
    assert any(p.check["end"] is not None for p in problems) and any(p.check["end"] is None for p in problems)


def test_the_fleet_class_has_its_problems(problems):
    group = fleet(problems)
    assert len(group) == len(zoo_plane.FLEET) == 6
    assert [p.name for p in problems[-18:-12]] == [f"plane/fleet/kinematic/{i}" for i in range(6)]
    assert {p.tags["scene"] for p in group} == {"walls", "zones"} and {p.tags["agents"] for p in group} == {2, 3}
    assert {p.check["horizon"] for p in group} <= set(range(60, 201)) and {60, 200} <= {p.check["horizon"]
                                                                                     for p in group}
    assert sorted(p.check["extent"] for p in group) == pytest.approx(sorted(zoo_plane.SCALES))
    for p in group:
        A = p.tags["agents"]
        assert p.robot == "point" and p.check["dynamics"] == "kinematic" and p.seeds == (0, 1, 2)
        assert p.args[4:6] == ["--agents", str(A)] and p.check["agents"] == A
        assert p.witness.shape == (A, p.check["horizon"], 2) and p.witness_columns == ("x", "y")
        starts = np.asarray(p.check["start"])
        assert starts.shape == (A, 2) and np.array_equal(p.witness[:, 0], starts)
        assert min(np.linalg.norm(starts[a] - starts[b]) for a in range(A) for b in range(a)) > 0
        if p.check["end"] is not None:
            assert np.array_equal(p.witness[:, -1], np.asarray(p.check["end"]))


def sweep(problems):
    return [p for p in problems if p.klass == "plane-sweep-kinematic"]


def test_the_sweep_class_has_its_problems_last(problems):
    group = sweep(problems)
    assert len(group) == 12 and [p.name for p in problems[-12:]] == [p.name for p in group]
    assert [p.name for p in group] == [f"plane/sweep/kinematic/{i}" for i in range(12)]
    assert [p.check["horizon"] for p in group] == [30, 60, 100, 150, 200, 300] * 2
    for p in group:
        T = p.check["horizon"]
        assert p.robot == "point" and p.check["dynamics"] == "kinematic" and p.seeds == (0,)
        assert p.expect == "feasible" and p.check["end"] is None and p.witness.shape == (T, 2)
        assert p.args == ["--spec", "spec.yaml", "--horizon", str(T)]
        assert set(p.tags) == {"T", "crosses"} and p.tags["T"] == T and isinstance(p.tags["crosses"], bool)
        assert np.array_equal(p.witness[0], np.asarray(p.check["start"]))
    yard, zones = group[:6], group[6:]
    for scene in (yard, zones):  # one scene at six horizons: the same spec but for the title
        assert len({p.files["spec.yaml"].split("\n", 1)[1] for p in scene}) == 1
        assert len({repr(dict(p.check, horizon=0)) for p in scene}) == 1
        crosses = [p.tags["crosses"] for p in scene]
        assert crosses == sorted(crosses) and crosses[0] is False and crosses[-1] is True  # monotone in T
    data = yaml.safe_load(yard[0].files["spec.yaml"])  # examples/obstacles_2d.yaml, copied as data
    assert "examples/obstacles_2d.yaml" in yard[0].files["spec.yaml"].splitlines()[0]
    assert data["domain"] == {"box": {"lo": [0, 0], "hi": [40, 30]}}
    assert data["utility"] == [{"type": "uniform", "weight": 0.2},
                               {"type": "gaussian", "center": [8, 15], "sigma": 3, "weight": 1},
                               {"type": "gaussian", "center": [32, 15], "sigma": 3, "weight": 1}]
    assert data["keep_out"] == [{"box": {"lo": [19, 4], "hi": [21, 26]}},
                                {"prism": {"polygon": [[26, 22], [36, 22], [36, 28], [34, 28], [34, 24], [26, 24]]}}]
    assert data["geofence"] == {"polygon": [[1, 1], [39, 1], [39, 29], [24, 29], [20, 27.5], [16, 29], [1, 29]]}
    assert data["robot"] == {"start": [2, 2], "max_step": 1.0, "dt": 1.0}
    assert zones[0].check["extent"] == pytest.approx(30.0) and zones[0].check["fence"] is not None
    assert zones[0].check["step"] == pytest.approx(30.0 / 40)


def test_the_sweep_witnesses_pass_the_checker_and_cross_when_tagged(problems):
    for p in sweep(problems):
        verdict = zoo_plane.check(p, p.witness_columns, p.witness, tol=1e-9)
        assert verdict["feasible"], (p.name, verdict["violations"][:3])
        assert verdict["min_room"] >= zoo_plane.ROOM * p.check["step"]
        assert all(u <= zoo_plane.SPEED * (1 + 1e-9) for u in verdict["usage"].values())
        rows = np.loadtxt(io.StringIO(p.witness_csv()), delimiter=",", skiprows=1)
        assert zoo_plane.check(p, ["x", "y"], rows[:, 1:])["feasible"], p.name
    scenes = zoo_plane._sweep_scenes()
    for j, (key, scene, v, origin) in enumerate(scenes):  # crosses: the lattice's geodesic to its farthest node
        lattice = zoo_plane._field(scene, v)[0]
        start = np.asarray(sweep(problems)[6 * j].check["start"])
        node = lattice.main[np.argmin(np.linalg.norm(lattice.points[lattice.main] - start, axis=1))]
        dist = zoo_plane.dijkstra(lattice.graph, directed=False, indices=node)[lattice.main]
        far = float(dist.max())
        assert far >= np.linalg.norm(lattice.points[lattice.main] - lattice.points[node], axis=1).max() - 1e-9
        for p in sweep(problems)[6 * j:6 * j + 6]:
            reach = (p.check["horizon"] - 1) * p.check["step"]
            assert p.tags["crosses"] == (reach >= far + np.linalg.norm(lattice.points[node] - start)), p.name


def test_the_known_hard_case_is_in_the_zoo(problems):
    p = next(p for p in problems if p.tags.get("known_hard"))
    assert p.klass == "plane-walls-unicycle" and p.check["lo"] == [0.0, 0.0] and p.check["hi"] == [1.0, 1.0]
    args = " ".join(p.args)
    for option in ("--horizon 300", "--bandwidth 0.04", "--dt 0.1", "--max-speed 0.4", "--max-turn-rate 2.0",
                   "--min-turn-radius 0.05"):
        assert option in args
    wall = Polygon(p.check["zones"][0])
    assert len(p.check["zones"][0]) > 4 and not wall.equals(wall.convex_hull)  # a non-convex prism
    assert wall.bounds[3] - wall.bounds[1] == pytest.approx(0.8)


def test_every_witness_passes_the_checker_also_from_its_csv(problems):
    for p in feasible(problems):
        verdict = zoo_plane.check(p, p.witness_columns, p.witness)
        assert verdict["feasible"], (p.name, verdict["violations"][:3])
        assert verdict["min_room"] >= zoo_plane.ROOM * p.check["step"]
        if p.witness.ndim == 3:
            continue  # the fleet's: test_the_fleet_witnesses_pass_the_checker_also_from_their_csv
        rows = np.loadtxt(io.StringIO(p.witness_csv()), delimiter=",", skiprows=1)
        head = p.witness_csv().splitlines()[0].split(",")
        assert zoo_plane.check(p, head[1:], rows[:, 1:])["feasible"], p.name


def test_the_fleet_witnesses_pass_the_checker_also_from_their_csv(problems, tmp_path):
    for p in fleet(problems):
        A, T = p.witness.shape[:2]
        verdict = zoo_plane.check(p, p.witness_columns, p.witness, tol=1e-9)
        assert verdict["feasible"], (p.name, verdict["violations"][:3])
        assert all(u <= zoo_plane.SPEED * (1 + 1e-9) for u in verdict["usage"].values())
        text = p.witness_csv()
        assert text.splitlines()[0] == "agent,t,x,y" and len(text.splitlines()) == 1 + A * T
        (tmp_path / "witness.csv").write_text(text)
        names, states = independent_check.read_plan_csv(tmp_path / "witness.csv")  # as the zoo's runner reads
        assert names == ["x", "y"] and states.shape == (A, T, 2)
        assert zoo_plane.check(p, names, states)["feasible"], p.name


def test_a_fleet_witness_pushed_into_a_wall_or_misshapen_fails(problems):
    for p in fleet(problems):
        A, T = p.witness.shape[:2]
        a, k = A - 1, T // 2
        W = p.witness.copy()
        W[a, k] = Polygon(p.check["zones"][0]).representative_point().coords[0]
        verdict = zoo_plane.check(p, p.witness_columns, W)
        assert not verdict["feasible"], p.name
        assert any(v["constraint"] == "keep_out[0]" and v["agent"] == a and v["step"] in (k - 1, k)
                   for v in verdict["violations"]), p.name
        assert all(v["agent"] == a for v in verdict["violations"])  # the other agents still pass
        W = p.witness.copy()
        W[0, 0] = p.witness[1, 0]  # agent 0 from agent 1's start
        assert any(v["constraint"] == "start" and v["agent"] == 0
                   for v in zoo_plane.check(p, p.witness_columns, W)["violations"])
        for bad in (p.witness[0], p.witness[:-1], p.witness[:, :-1]):  # one agent, one too few, a step short
            verdict = zoo_plane.check(p, p.witness_columns, bad)
            assert not verdict["feasible"] and verdict["violations"][0]["constraint"] == "shape"


def test_fleet_agents_have_no_separation_bound(problems):
    p = next(p for p in fleet(problems) if p.check["end"] is None)
    W = p.witness.copy()
    W[1, 1:] = W[0, 1:]  # agent 1 jumps onto agent 0's path and shares it: only its first step is too long
    constraints = {(v["constraint"], v["agent"], v["step"]) for v in zoo_plane.check(p, p.witness_columns,
                                                                                     W)["violations"]}
    assert constraints <= {("step", 1, 0)} | {(f"keep_out[{i}]", 1, 0) for i in range(len(p.check["zones"]))}


@pytest.mark.parametrize("dynamics", zoo_plane.DYNAMICS)
def test_a_witness_pushed_into_a_wall_fails(problems, dynamics):
    p = first(problems, dynamics)
    W = p.witness.copy()
    k = len(W) // 2
    W[k, :2] = Polygon(p.check["zones"][0]).representative_point().coords[0]
    verdict = zoo_plane.check(p, p.witness_columns, W)
    assert not verdict["feasible"]
    assert any(v["constraint"] == "keep_out[0]" and v["step"] in (k - 1, k) for v in verdict["violations"])


def test_a_witness_past_its_bounds_fails(problems):
    p = first(problems, "double-integrator")
    W = p.witness.copy()
    W[:, 2:] *= 2.0  # velocities no longer match the positions, and too fast
    constraints = {v["constraint"] for v in zoo_plane.check(p, p.witness_columns, W)["violations"]}
    assert {"knots", "speed"} <= constraints
    p = first(problems, "unicycle")
    W = p.witness.copy()
    W[1:, 2] += 0.3  # the first step no longer an arc along its headings
    constraints = {v["constraint"] for v in zoo_plane.check(p, p.witness_columns, W)["violations"]}
    assert "arc" in constraints
    p = first(problems, "kinematic")
    W = p.witness.copy()
    W[1:] += 2 * p.check["step"] * np.array([1.0, 0.0])
    constraints = {v["constraint"] for v in zoo_plane.check(p, p.witness_columns, W)["violations"]}
    assert "step" in constraints


def test_every_spec_parses_and_matches_its_check(problems):
    for p in problems:
        data = yaml.safe_load(p.files["spec.yaml"])
        spec = parse_spec(data)
        if "agents" in p.check:  # a fleet: one start (and end) per agent
            assert spec.robot.start == p.check["start"] and len(spec.robot.start) == p.check["agents"]
            assert spec.robot.end == p.check["end"]
        else:
            assert spec.robot.start[:2] == p.check["start"]
        assert len(data.get("keep_out", [])) == len(p.check["zones"])
        assert p.args[:4] == ["--spec", "spec.yaml", "--horizon", str(p.check["horizon"])]


def test_infeasible_problems_say_why(problems):
    bad = [p for p in problems if p.expect == "infeasible"]
    assert len(bad) >= 6
    assert {p.reason for p in bad} == {"keep-out", "geofence", "reach"}
    for p in bad:
        assert p.witness is None and p.klass == "plane-infeasible"
        start = np.asarray(p.check["start"])
        if p.reason == "keep-out":
            assert any(Polygon(z).contains(Point(start)) for z in p.check["zones"])
        elif p.reason == "geofence":
            assert not Polygon(p.check["fence"]).contains(Point(start))
        else:
            reach = (p.check["horizon"] - 1) * p.check["step"]
            assert np.linalg.norm(np.asarray(p.check["end"]) - start) > reach


def test_a_holdout_set_draws_other_problems_of_the_same_classes(problems):
    """Hold-out set 1: the same classes (but the horizon sweep's) and counts, other names and scenes, every
    witness certified (the generator certifies each draw it returns)."""
    held = zoo_plane.problems(draw=1)
    ours = [p for p in feasible(problems) if p.klass != "plane-sweep-kinematic"]
    assert sorted({p.klass for p in held}) == sorted({p.klass for p in ours})
    assert len({p.name for p in held}) == len(held) and not {p.name for p in held} & {p.name for p in problems}
    assert all(p.name.endswith("/h1") for p in held)
    by_name = {p.name: p for p in ours}
    assert all(p.files != by_name[p.name[:-3]].files for p in held)
