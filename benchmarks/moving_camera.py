"""Camera robots and a moving hot spot on the bunny: the clairvoyant plan, a plan for a hot spot held still, and
the replanning loop, in one run.

    python benchmarks/moving_camera.py [--seeds 3]

The world: ``examples/bunny_moving_hotspot.yaml``, a gaussian hot spot (sigma 0.025 m) crossing the bundled bunny
from its tail to its head during 100 s over a faint uniform background. Per robot (drone, multirotor) and seed,
through the command line:

- ``clairvoyant``: ``emmd plan --spec ... --robot R`` (every pose against the utility of its time);
- ``still``: the same with the hot spot held at its path's middle waypoint (what a planner without a moving
  utility would plan for);
- ``replanned``: ``emmd replan --spec ... --robot R --simulate 100 --execute 10 --window 30`` (it knows the
  utility of the next 30 steps only).

Scored here, independently of emmd's code (NumPy and trimesh, the utility's formula evaluated here):

- ``tracked``: the mean over the 100 steps of the share of the utility of that time (on 20,000 area-uniform
  surface samples of trimesh, seed 999) that the step's camera sees, with emmd's sensor model re-implemented:
  within 2 x the stand-off, inside the 0.6 rad half field of view, facing within 1.3 rad of the normal, and
  no triangle between (trimesh's ray test);
- ``near``: the share of the steps whose camera is within 0.05 m of the hot spot's centre of that time;
- ``min_clearance``: the exact distance of every chord between consecutive camera positions to the bunny's
  triangles (``independent_check.segments_mesh_distance``), against the plan's clearance bound.

Reported: medians over seeds, and the ratios clairvoyant / still and replanned / still of ``tracked``. No
target in the issue: reported.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import trimesh
import yaml

from _common import ROOT, emit, launcher, short_commit
from independent_check import segments_mesh_distance

SPEC = ROOT / "examples" / "bunny_moving_hotspot.yaml"
ROBOTS = ("drone", "multirotor")
HALF_FOV, MAX_INCIDENCE, RANGE_FACTOR = 0.6, 1.3, 2.0  # emmd's sensor model (geometry/sensor.py)


def emmd(*args) -> dict:
    launch, env = launcher(ROOT)
    p = subprocess.run([*launch, *map(str, args)], capture_output=True, text=True, env=env, check=True)
    return json.loads(p.stdout)


def centre(path: np.ndarray, speed: float, t: float) -> np.ndarray:
    """The hot spot's centre at t seconds: along the polyline at ``speed``, stopped at its end."""
    s = speed * t
    for a, b in zip(path[:-1], path[1:]):
        length = float(np.linalg.norm(b - a))
        if s <= length:
            return a + (b - a) * (s / length)
        s -= length
    return path[-1]


def still_spec(spec: dict, folder: Path) -> Path:
    """The spec with the hot spot held at its path's middle waypoint (the mesh path made absolute)."""
    out = dict(spec, domain={"mesh": str((SPEC.parent / spec["domain"]["mesh"]).resolve())})
    terms = []
    for term in spec["utility"]:
        if "path" in term:
            term = {k: v for k, v in term.items() if k not in ("path", "speed")}
            term["center"] = spec_path(spec)[len(spec_path(spec)) // 2].tolist()
        terms.append(term)
    out["utility"] = terms
    path = folder / "still.yaml"
    path.write_text(yaml.safe_dump(out))
    return path


def spec_path(spec: dict) -> np.ndarray:
    return np.asarray(next(t["path"] for t in spec["utility"] if "path" in t), dtype=float)


def utility(spec: dict, S: np.ndarray, t: float) -> np.ndarray:
    """The utility's weights (M,) on the samples S at t seconds, summing to 1 (area-uniform samples)."""
    w = np.zeros(len(S))
    for term in spec["utility"]:
        if term["type"] == "uniform":
            w += term["weight"]
        else:
            c = centre(spec_path(spec), term["speed"], t) if "path" in term else np.asarray(term["center"])
            w += term["weight"] * np.exp(-np.sum((S - c) ** 2, axis=1) / (2 * term["sigma"] ** 2))
    return w / w.sum()


def rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of the unit quaternion qw, qx, qy, qz."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def seen(mesh: trimesh.Trimesh, S: np.ndarray, N: np.ndarray, position: np.ndarray, axis: np.ndarray,
         max_range: float) -> np.ndarray:
    """Boolean (M,): the samples one camera sees (range, field of view, facing, no triangle in between)."""
    ray = S - position
    dist = np.linalg.norm(ray, axis=1)
    unit = ray / np.maximum(dist, 1e-300)[:, None]
    ok = (dist <= max_range) & (unit @ axis >= np.cos(HALF_FOV)) & (-np.sum(unit * N, axis=1) >= np.cos(MAX_INCIDENCE))
    idx = np.flatnonzero(ok)
    if len(idx):  # a ray from the sample (lifted off its face) to the camera that hits a triangle is blocked
        origins = S[idx] + 1e-6 * N[idx]
        to_camera = position - origins
        length = np.linalg.norm(to_camera, axis=1)
        locations, rays, _ = mesh.ray.intersects_location(origins, to_camera / length[:, None], multiple_hits=False)
        blocked = np.zeros(len(idx), dtype=bool)
        hit = np.linalg.norm(locations - origins[rays], axis=1) < length[rays] - 1e-9
        blocked[rays[hit]] = True
        ok[idx[blocked]] = False
    return ok


def score(csv: Path, spec: dict, mesh, S, N, standoff: float, clearance: float) -> dict:
    X = np.loadtxt(csv, delimiter=",", skiprows=1)
    t, P = X[:, 0], X[:, 1:4]
    path, speed = spec_path(spec), next(term["speed"] for term in spec["utility"] if "path" in term)
    tracked = [float(utility(spec, S, ti)[seen(mesh, S, N, p, rotation(q)[:, 2], RANGE_FACTOR * standoff)].sum())
               for ti, p, q in zip(t, P, X[:, 4:8])]
    near = np.array([np.linalg.norm(p - centre(path, speed, ti)) for ti, p in zip(t, P)])
    chords = segments_mesh_distance(P[:-1], P[1:], mesh.vertices, mesh.faces)
    return {"tracked": float(np.mean(tracked)), "near": float(np.mean(near < 0.05)),
            "min_clearance": float(chords.min()), "clearance_held": bool(chords.min() >= clearance * (1 - 1e-3))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    spec = yaml.safe_load(SPEC.read_text())
    mesh = trimesh.load(SPEC.parent / spec["domain"]["mesh"], force="mesh")
    S, faces = trimesh.sample.sample_surface(mesh, 20000, seed=999)
    N = mesh.face_normals[faces]
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        still = still_spec(spec, d)
        for robot in ROBOTS:
            runs = []
            for seed in range(args.seeds):
                files = {name: d / f"{robot}_{name}{seed}.csv" for name in ("clairvoyant", "still", "replanned")}
                m = emmd("plan", "--spec", SPEC, "--robot", robot, "--seed", seed, "-q", "-o", files["clairvoyant"],
                         "--json")
                m_still = emmd("plan", "--spec", still, "--robot", robot, "--seed", seed, "-q", "-o", files["still"],
                               "--json")
                r = emmd("replan", "--spec", SPEC, "--robot", robot, "--simulate", 100, "--execute", 10, "--window", 30,
                         "--seed", seed, "-o", files["replanned"], "--json")
                run = {name: score(f, spec, mesh, S, N, m["standoff"], m["clearance_bound"]) for name, f in files.items()}
                run.update(seed=seed, feasible={"clairvoyant": m["feasible"], "still": m_still["feasible"],
                                                "replanned": r["all_feasible"]},
                           solve_seconds=m["solve_seconds"], replan_median_solve_ms=r["median_solve_ms"],
                           clairvoyant_over_still=run["clairvoyant"]["tracked"] / run["still"]["tracked"],
                           replanned_over_still=run["replanned"]["tracked"] / run["still"]["tracked"])
                runs.append(run)
            summary = {f"{name}_{key}": statistics.median(r[name][key] for r in runs)
                       for name in ("clairvoyant", "still", "replanned") for key in ("tracked", "near")}
            summary.update({key: statistics.median(r[key] for r in runs)
                            for key in ("clairvoyant_over_still", "replanned_over_still")},
                           all_feasible=all(all(r["feasible"].values()) for r in runs),
                           clearance_held=all(r[n]["clearance_held"] for r in runs for n in r["feasible"]))
            out[robot] = {"summary": summary, "runs": runs}
    emit("moving_camera", {"commit": short_commit(), "settings": vars(args), **out})


if __name__ == "__main__":
    main()
