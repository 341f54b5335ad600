"""Issue 23: two Panda arms sharing a workspace (examples/panda_pair.yaml: a 0.25 m box between two arms facing
each other) against arm 0 alone on the same task, T=50 each, in one run.

    python benchmarks/panda_fleet.py [--seeds 3] [--horizon 50]

Both through the command line (the example's 2,000 samples; the one-arm run is the same spec with arm 0's base
only). The pair's CSV is checked without planner code: the links of both arms (an independent chain of 4 x 4
DH matrices from each base, frame origins joined by straight pieces sampled at 12 points each) at 20
configurations along every joint step, their least distance against ``min_separation_bound``. Reported: exits,
feasibility, seen shares with occlusion of all the box and of its faces of interest (the pair's is of the union
of both cameras), their ratios, the least separation found, solve times. No target in the issue: reported.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

from _common import ROOT, emit, launcher, short_commit

sys.path.insert(0, str(ROOT / "tests" / "pipelines"))
from test_panda_fleet import _base, _link_points  # noqa: E402  (the independent DH chain of the tests)

SPEC = ROOT / "examples" / "panda_pair.yaml"


def plan(spec: Path, agents: int, seed: int, horizon: int, out: Path) -> dict:
    launch, env = launcher(ROOT)
    p = subprocess.run([*launch, "plan", "--spec", str(spec), "--robot", "panda", "--agents", str(agents), "--horizon",
                        str(horizon), "--seed", str(seed), "-o", str(out), "--json", "-q"],
                       capture_output=True, text=True, env=env)
    m = json.loads(p.stdout) if p.stdout.strip() else {}
    return {"exit": p.returncode, "feasible": m.get("feasible"), "seen_area_share": m.get("seen_area_share"),
            "seen_share_of_interest": m.get("seen_share_of_interest"), "solve_seconds": m.get("solve_seconds"),
            "min_separation_bound": m.get("min_separation_bound")}


def least_separation(csv: Path, spec: dict) -> float:
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    bases = [_base(b) for b in spec["robot"]["bases"]]
    offset = np.asarray(spec["robot"]["camera_offset"])
    Q = [data[data[:, 0] == a][:, 2:9] for a in (0, 1)]
    least = np.inf
    for t in range(len(Q[0]) - 1):
        for f in np.linspace(0.0, 1.0, 20):
            A = _link_points(Q[0][t] + f * (Q[0][t + 1] - Q[0][t]), bases[0], offset)
            B = _link_points(Q[1][t] + f * (Q[1][t + 1] - Q[1][t]), bases[1], offset)
            least = min(least, float(np.min(np.linalg.norm(A[:, None] - B[None], axis=2))))
    return least


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--horizon", type=int, default=50)
    args = ap.parse_args()
    spec = yaml.safe_load(SPEC.read_text())
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        single = {**spec, "domain": {"mesh": str(SPEC.parent / spec["domain"]["mesh"])},
                  "robot": {k: v for k, v in spec["robot"].items() if k != "bases"}}
        one_spec = d / "one.yaml"
        one_spec.write_text(yaml.safe_dump(single))
        for seed in range(args.seeds):
            pair_csv, one_csv = d / f"pair{seed}.csv", d / f"one{seed}.csv"
            pair, one = plan(SPEC, 2, seed, args.horizon, pair_csv), plan(one_spec, 1, seed, args.horizon, one_csv)
            runs.append({"seed": seed, "pair": pair, "one": one,
                         "seen_ratio": pair["seen_area_share"] / one["seen_area_share"],
                         "interest_ratio": pair["seen_share_of_interest"] / one["seen_share_of_interest"],
                         "least_separation": least_separation(pair_csv, spec) if pair_csv.exists() else None})
    summary = {"exits": [[r["pair"]["exit"], r["one"]["exit"]] for r in runs],
               "all_feasible": all(r["pair"]["feasible"] and r["one"]["feasible"] for r in runs),
               "separation_held": all(r["least_separation"] >= r["pair"]["min_separation_bound"] * (1 - 1e-3)
                                      for r in runs),
               "median_seen_ratio": statistics.median(r["seen_ratio"] for r in runs),
               "median_interest_ratio": statistics.median(r["interest_ratio"] for r in runs),
               "median_seen_pair": statistics.median(r["pair"]["seen_area_share"] for r in runs),
               "median_seen_one": statistics.median(r["one"]["seen_area_share"] for r in runs)}
    emit("panda_fleet", {"commit": short_commit(), "settings": vars(args), "summary": summary, "runs": runs})


if __name__ == "__main__":
    main()
