"""The Panda online: a resume (``--flown``) and the replanning loop on ``examples/panda_box.yaml``, in one run.

    python benchmarks/panda_online.py [--seeds 3]

Per seed, through the command line (2,000 samples):

- ``first``: a T=50 plan; ``resumed``: ``--flown first.csv --horizon 50``; ``single``: one T=100 plan;
  ``joined``: ``first`` followed by an independent T=50 plan (seed s + 100). The 100-step trajectories are
  scored by ``emmd evaluate`` (MMD^2 with the T=100 plan's bandwidth against 20,000 samples of seed 999, and
  the seen share with occlusion), and the seam is checked from the CSVs alone: the largest joint step and
  second difference over Franka's velocity and acceleration limits (dt = 0.1 s) across the whole 100 steps.
- ``loop``: ``emmd replan --robot panda --simulate 60 --execute 5 --window 15 --samples 800``: its windows'
  median solve time, whether every window was feasible by its exact verdict, and the same joint ratios over
  the executed steps (from the ready pose).

No target in the issue for the Panda: reported.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

import numpy as np

from _common import ROOT, emit, short_commit
from online import emmd, joined

SPEC = ROOT / "examples" / "panda_box.yaml"
V_MAX = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])   # rad/s, Franka's published limits
A_MAX = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])         # rad/s^2
READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
DT = 0.1


def joint_ratios(csv: Path, before: np.ndarray | None = None) -> dict:
    """The largest joint step / (v_max dt) and second difference / (a_max dt^2) of a Panda CSV's joints."""
    Q = np.loadtxt(csv, delimiter=",", skiprows=1)[:, 1:8]
    if before is not None:
        Q = np.vstack([before, Q])
    return {"max_velocity_ratio": float(np.max(np.abs(np.diff(Q, axis=0)) / (V_MAX * DT))),
            "max_acceleration_ratio": float(np.max(np.abs(np.diff(Q[1 if before is not None else 0:], n=2, axis=0))
                                                   / (A_MAX * DT * DT)))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        base = ["--spec", SPEC, "--robot", "panda", "-q", "--json"]
        for seed in range(args.seeds):
            f, r, s, o, loop = (d / f"{name}{seed}.csv" for name in ("first", "resumed", "single", "other", "loop"))
            emmd("plan", *base, "-T", 50, "--seed", seed, "-o", f)
            m_res = emmd("plan", *base, "-T", 50, "--seed", seed, "--flown", f, "-o", r)
            m_single = emmd("plan", *base, "-T", 100, "--seed", seed, "-o", s)
            emmd("plan", *base, "-T", 50, "--seed", seed + 100, "-o", o)
            plans = {"resumed": joined(f, r, d / f"fr{seed}.csv"), "single": s, "joined": joined(f, o, d / f"fo{seed}.csv")}
            scores = {}
            for name, path in plans.items():
                e = emmd("evaluate", path, "--spec", SPEC, "--count", 20000, "--seed", 999, "--bandwidth",
                         m_single["bandwidth"], "--json")
                scores[name] = {"mmd2": e["mmd2"], "seen_area_share": e["seen_area_share"], **joint_ratios(path)}
            lp = emmd("replan", "--spec", SPEC, "--robot", "panda", "--simulate", 60, "--execute", 5, "--window", 15,
                      "--samples", 800, "--seed", seed, "-o", loop, "--json")
            runs.append({"seed": seed, "scores": scores, "resumed_feasible": m_res["feasible"],
                         "resumed_solve_seconds": m_res["solve_seconds"],
                         "mmd2_resumed_over_single": scores["resumed"]["mmd2"] / scores["single"]["mmd2"],
                         "mmd2_resumed_over_joined": scores["resumed"]["mmd2"] / scores["joined"]["mmd2"],
                         "loop": {"all_feasible": lp["all_feasible"], "median_solve_ms": lp["median_solve_ms"],
                                  **joint_ratios(loop, READY)}})
    summary = {key: statistics.median(r[key] for r in runs)
               for key in ("mmd2_resumed_over_single", "mmd2_resumed_over_joined")}
    summary.update(resumed_all_feasible=all(r["resumed_feasible"] for r in runs),
                   loop_all_feasible=all(r["loop"]["all_feasible"] for r in runs),
                   loop_median_solve_ms=statistics.median(r["loop"]["median_solve_ms"] for r in runs),
                   **{f"{key}_{name}": max(r["scores"][name][key] for r in runs)
                      for key in ("max_velocity_ratio", "max_acceleration_ratio") for name in ("resumed", "joined")},
                   **{f"loop_{key}": max(r["loop"][key] for r in runs)
                      for key in ("max_velocity_ratio", "max_acceleration_ratio")})
    emit("panda_online", {"commit": short_commit(), "settings": vars(args), "summary": summary, "runs": runs})


if __name__ == "__main__":
    main()
