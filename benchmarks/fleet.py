"""Issue 23: fleets on the wind turbine: three multirotors (and three drones) at T=30 each in one time average
against one of the same robot at T=30, with the zones of examples/turbine_zones.yaml, in one run.

    python benchmarks/fleet.py [--seeds 3] [--robots multirotor,drone]

All through the command line (2,000 samples, the default separation: the clearance). Each fleet's CSV is
checked without planner code: every two agents' paths sampled at 200 points of every step at the same times
(a multirotor's curves rebuilt from positions and velocities, p + v s + a s^2 / 2; a drone's chords), their
least distance against ``min_separation_bound``. Reported per robot: exits, feasibility, seen shares with
occlusion (the fleet's is of the union of its cameras' views), their ratio (the issue asks at least 1.8 for the
multirotors), the least separation found.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
from itertools import combinations
from pathlib import Path

import numpy as np

from _common import ROOT, emit, launcher, short_commit

SPEC = ROOT / "examples" / "turbine_zones.yaml"
T, AGENTS = 30, 3


def plan(robot: str, agents: int, seed: int, out: Path) -> dict:
    launch, env = launcher(ROOT)
    p = subprocess.run([*launch, "plan", "wind_turbine", "--robot", robot, "--spec", str(SPEC), "--horizon",
                        str(T), "--agents", str(agents), "--seed", str(seed), "-o", str(out), "--json", "-q"],
                       capture_output=True, text=True, env=env)
    m = json.loads(p.stdout) if p.stdout.strip() else {}
    return {"exit": p.returncode, "feasible": m.get("feasible"), "seen_area_share": m.get("seen_area_share"),
            "solve_seconds": m.get("solve_seconds"), "min_separation_bound": m.get("min_separation_bound")}


def separation(csv: Path) -> float:
    """The least distance between two agents' paths at the same times (200 points per step; chords without
    velocity columns)."""
    header = csv.read_text().splitlines()[0].split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    col = {k: i for i, k in enumerate(header)}
    agents = sorted(set(data[:, col["agent"]].astype(int)))
    curves = []
    for a in agents:
        rows = data[data[:, col["agent"]] == a]
        P = rows[:, [col["x"], col["y"], col["z"]]]
        dt = rows[1, col["t"]] - rows[0, col["t"]]
        V = rows[:, [col["vx"], col["vy"], col["vz"]]] if "vx" in col else None
        if V is None:
            s = np.linspace(0.0, 1.0, 200)[:, None, None]
            curves.append(P[None, :-1] + s * np.diff(P, axis=0)[None])
            continue
        A = np.diff(V, axis=0) / dt
        s = np.linspace(0.0, dt, 200)[:, None, None]
        curves.append(P[None, :-1] + V[None, :-1] * s + 0.5 * A[None] * s * s)
    return float(min(np.linalg.norm(curves[a] - curves[b], axis=2).min() for a, b in combinations(range(len(curves)), 2)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--robots", default="multirotor,drone")
    args = ap.parse_args()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for robot in args.robots.split(","):
            runs = []
            for seed in range(args.seeds):
                f, one = Path(tmp) / f"{robot}fleet{seed}.csv", Path(tmp) / f"{robot}one{seed}.csv"
                fleet, single = plan(robot, AGENTS, seed, f), plan(robot, 1, seed, one)
                runs.append({"seed": seed, "fleet": fleet, "single": single,
                             "ratio": fleet["seen_area_share"] / single["seen_area_share"],
                             "least_separation": separation(f) if f.exists() else None})
            summary = {"exits": [[r["fleet"]["exit"], r["single"]["exit"]] for r in runs],
                       "all_feasible": all(r["fleet"]["feasible"] and r["single"]["feasible"] for r in runs),
                       "median_ratio": statistics.median(r["ratio"] for r in runs),
                       "separation_held": all(r["least_separation"] >= r["fleet"]["min_separation_bound"] * (1 - 1e-9)
                                              for r in runs),
                       "median_seen_fleet": statistics.median(r["fleet"]["seen_area_share"] for r in runs),
                       "median_seen_single": statistics.median(r["single"]["seen_area_share"] for r in runs)}
            out[robot] = {"summary": summary, "runs": runs}
    emit("fleet", {"commit": short_commit(), "settings": {**vars(args), "T": T, "agents": AGENTS}, **out})


if __name__ == "__main__":
    main()
