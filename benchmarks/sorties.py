"""Issue 22: sorties for the gimballed multirotor on the wind turbine (examples/turbine_zones.yaml), with a
flight-time budget of a third of the mission time, against 100 random valid splits of the same plan.

    python benchmarks/sorties.py [--seeds 3] [--random 100]

Each seed plans ``--robot multirotor --horizon 100 --max-climb-rate 12`` (climbing as fast as it flies:
the default half-speed climb needs 45 s of transit to the nacelle and back, more than a third of the 99 s
mission) with ``--max-flight-time 33 --home 40,-60,10``, and is checked from the files it writes, without
planner code:

- every sortie CSV lasts at most the budget (its ``t`` column) and matches the index's duration;
- every transit segment (home to the first waypoint, the last back home) sampled at 400 points: trimesh's
  exact distance to the turbine at least the clearance, none inside the keep-out cylinder, all inside the
  fence polygon (shapely) and its altitude range;
- the total transit time against 100 random valid splits: turn-back waypoints drawn one after another,
  uniformly among those that keep the sortie within the budget, with the plan's transit time to each waypoint
  (``transit_steps`` in its --json: straight, or around the structure where the straight line is blocked);
  the straight ones are recomputed here from the speeds and the independent clearance test and must agree.

Reported: exits, sorties, total transit seconds, the shortest random split's, and their ratio.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import shapely
import trimesh
import yaml

from _common import ROOT, emit, launcher, short_commit

SPEC = ROOT / "examples" / "turbine_zones.yaml"
MESH = ROOT / "sample_meshes" / "wind_turbine.stl"
HOME = np.array([40.0, -60.0, 10.0])
BUDGET = 33.0
CLIMB = 12.0
POINTS = 400


def table(path: Path) -> tuple[list[str], np.ndarray]:
    header = path.read_text().splitlines()[0].split(",")
    return header, np.atleast_2d(np.loadtxt(path, delimiter=",", skiprows=1))


def clear(A: np.ndarray, B: np.ndarray, mesh, clearance: float, spec: dict) -> np.ndarray:
    """Whether each straight segment A_i B_i keeps the clearance, stays out of the cylinder and in the fence."""
    u = np.linspace(0.0, 1.0, POINTS)[None, :, None]
    X = (A[:, None] + u * (B - A)[:, None]).reshape(-1, 3)
    _, dist, _ = trimesh.proximity.closest_point(mesh, X)
    cyl = spec["keep_out"][0]["cylinder"]
    inside = (np.linalg.norm(X[:, :2] - cyl["center"], axis=1) < cyl["radius"]) & (X[:, 2] > cyl["z"][0]) & \
             (X[:, 2] < cyl["z"][1])
    z0, z1 = spec["geofence"]["z"]
    fence = shapely.contains_xy(shapely.Polygon(spec["geofence"]["polygon"]), X[:, 0], X[:, 1]) & \
        (X[:, 2] >= z0) & (X[:, 2] <= z1)
    ok = (dist >= clearance * (1 - 1e-9)) & ~inside & fence
    return ok.reshape(len(A), POINTS).all(axis=1)


def random_splits(steps: np.ndarray, reachable: np.ndarray, limit: int, count: int, rng) -> list[int]:
    """Total transit steps of ``count`` random valid splits (turn-back points drawn uniformly among the valid)."""
    T, totals, tries = len(steps), [], 0
    while len(totals) < count and tries < 100 * count:
        tries += 1
        i, total = 0, 0
        while i < T - 1:
            j = np.arange(i + 1, T)
            ok = reachable[j] & (steps[i] + (j - i) + steps[j] <= limit)
            if not ok.any():
                break
            j = int(rng.choice(j[ok]))
            total += int(steps[i] + steps[j])
            i = j
        if i == T - 1:
            totals.append(total)
    return totals


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--random", type=int, default=100)
    args = ap.parse_args()
    spec = yaml.safe_load(SPEC.read_text())
    mesh = trimesh.load(MESH, force="mesh")
    launch, env = launcher(ROOT)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            out = Path(tmp) / f"s{seed}.csv"
            p = subprocess.run([*launch, "plan", str(MESH), "--robot", "multirotor", "--spec", str(SPEC),
                                "--horizon", "100", "--max-climb-rate", str(CLIMB), "--max-flight-time", str(BUDGET),
                                "--home", ",".join(map(str, HOME)), "--seed", str(seed), "-o", str(out), "--json", "-q"],
                               capture_output=True, text=True, env=env)
            if p.returncode != 0:
                runs.append({"seed": seed, "exit": p.returncode, "error": p.stderr.strip().splitlines()[-1:]})
                continue
            m = json.loads(p.stdout)
            _, index = table(out.with_suffix(".sorties.csv"))
            header, plan = table(out)
            P = plan[:, [header.index(k) for k in ("x", "y", "z")]]
            dt = float(plan[1, 0] - plan[0, 0])
            durations, transits_ok = [], []
            for k, first, last, duration, _ in index:
                h, rows = table(out.with_suffix(f".sortie{int(k)}.csv"))
                t = rows[:, h.index("t")]
                X = rows[:, [h.index(c) for c in ("x", "y", "z")]]
                durations.append(float(t[-1] - t[0]))
                assert abs(durations[-1] - duration) < 1e-9
                n_out = int(np.flatnonzero(np.all(np.isclose(X, P[int(first)]), axis=1))[0])
                n_back = len(X) - 1 - int(np.flatnonzero(np.all(np.isclose(X, P[int(last)]), axis=1))[-1])
                legs = [(X[i], X[i + 1]) for i in list(range(n_out)) + list(range(len(X) - 1 - n_back, len(X) - 1))]
                A, B = np.array([a for a, _ in legs]), np.array([b for _, b in legs])
                transits_ok.append(bool(clear(A, B, mesh, m["clearance_bound"], spec).all()))
            horizontal = np.linalg.norm(P[:, :2] - HOME[:2], axis=1) / m["max_speed_bound"]
            vertical = np.abs(P[:, 2] - HOME[2]) / m["max_climb_rate_bound"]
            straight = np.maximum(1, np.ceil(np.maximum(horizontal, vertical) / dt - 1e-9)).astype(int)
            in_sight = clear(np.tile(HOME, (len(P), 1)), P, mesh, m["clearance_bound"], spec)
            reported = m["transit_steps"]
            reachable = np.array([s is not None for s in reported])
            steps = np.array([0 if s is None else s for s in reported])
            agree = bool(np.all(steps[in_sight] == straight[in_sight]) and reachable[in_sight].all())
            totals = random_splits(steps, reachable, int(math.floor(BUDGET / dt + 1e-9)), args.random,
                                   np.random.default_rng(seed))
            runs.append({"seed": seed, "exit": p.returncode, "feasible": m["feasible"], "sorties": len(index),
                         "max_duration_s": max(durations), "budget_s": BUDGET, "mission_s": float(plan[-1, 0]),
                         "all_fit": all(d <= BUDGET + 1e-9 for d in durations), "transits_clear": all(transits_ok),
                         "transit_s": m["transit_seconds"], "random_splits": len(totals),
                         "straight_transits_agree": agree, "waypoints_in_sight": int(in_sight.sum()),
                         "waypoints_reached_around": int((reachable & ~in_sight).sum()),
                         "shortest_random_transit_s": min(totals) * dt if totals else None,
                         "median_random_transit_s": statistics.median(totals) * dt if totals else None})
    done = [r for r in runs if "transit_s" in r and r["shortest_random_transit_s"]]
    summary = {"exits": [r["exit"] for r in runs],
               "all_fit": all(r.get("all_fit") for r in runs), "transits_clear": all(r.get("transits_clear") for r in runs),
               "straight_transits_agree": all(r.get("straight_transits_agree") for r in runs),
               "median_ratio_to_shortest_random": statistics.median(r["transit_s"] / r["shortest_random_transit_s"]
                                                                   for r in done) if done else None,
               "max_ratio_to_shortest_random": max(r["transit_s"] / r["shortest_random_transit_s"] for r in done)
               if done else None}
    emit("sorties", {"commit": short_commit(), "settings": {**vars(args), "budget_s": BUDGET, "home": HOME.tolist(),
                                                            "max_climb_rate": CLIMB}, "summary": summary, "runs": runs})


if __name__ == "__main__":
    main()
