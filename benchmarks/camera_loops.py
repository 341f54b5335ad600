"""Issue 23: the camera robots' replanning loops, timed through the command line, in one run.

    python benchmarks/camera_loops.py [--seeds 3]

Per seed: ``emmd replan bunny --robot drone --simulate 60 --execute 10 --window 20 --samples 800`` and
``emmd replan wind_turbine --robot multirotor --simulate 60 --execute 10 --window 15 --samples 600``; each
reports its windows' median solve time (the first window, planned from scratch with the whole budget,
included) and whether every window was feasible by its exact verdict. The executed trajectories are then
read by ``emmd evaluate`` (seen share with occlusion). No target in the issue: reported.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
from pathlib import Path

from _common import ROOT, emit, launcher, short_commit

LOOPS = {"drone": ("bunny", 20, 800), "multirotor": ("wind_turbine", 15, 600)}


def emmd(*args) -> dict:
    launch, env = launcher(ROOT)
    p = subprocess.run([*launch, *map(str, args)], capture_output=True, text=True, env=env, check=True)
    return json.loads(p.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for robot, (mesh, window, samples) in LOOPS.items():
            runs = []
            for seed in range(args.seeds):
                csv = Path(tmp) / f"{robot}{seed}.csv"
                r = emmd("replan", mesh, "--robot", robot, "--simulate", 60, "--execute", 10, "--window", window,
                         "--samples", samples, "--seed", seed, "-o", csv, "--json")
                e = emmd("evaluate", csv, mesh, "--count", samples, "--json")
                runs.append({"seed": seed, "windows": r["windows"], "all_feasible": r["all_feasible"],
                             "median_solve_ms": r["median_solve_ms"], "seen_area_share": e["seen_area_share"]})
            out[robot] = {"settings": {"input": mesh, "window": window, "samples": samples, "steps": 60,
                                       "execute": 10},
                          "median_solve_ms": statistics.median(r["median_solve_ms"] for r in runs),
                          "all_feasible": all(r["all_feasible"] for r in runs), "runs": runs}
    emit("camera_loops", {"commit": short_commit(), "settings": vars(args), **out})


if __name__ == "__main__":
    main()
