"""Issue 23 (online): resuming from what was flown, on the bundled bunny, in one run.

    python benchmarks/online.py [--seeds 3]

Per seed, through the command line with the defaults (point robot, 2,000 samples, automatic bandwidth):

- ``first``: a T=100 plan (seed s);
- ``resumed``: ``--flown first.csv --horizon 100``, 100 new steps after the flown ones, the flown states
  fixed history in the time average;
- ``single``: one T=200 plan (seed s);
- ``joined``: ``first`` followed by an independent T=100 plan (seed s + 100).

All 200-step trajectories are scored by ``emmd evaluate`` against the same samples with one bandwidth, the
automatic one for 200 points (the ``single`` plan's), so the MMD^2 values compare. Reported: the medians
and the ratios resumed / single and resumed / joined (the issue asks at most 1.15 and 0.95).
The other scenarios of the issue (replanning, a drifting hot spot, fleets) are not built yet.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
from pathlib import Path

from _common import ROOT, emit, launcher, short_commit


def emmd(*args) -> dict:
    launch, env = launcher(ROOT)
    p = subprocess.run([*launch, *map(str, args)], capture_output=True, text=True, env=env, check=True)
    return json.loads(p.stdout) if p.stdout.strip() else {}


def joined(a: Path, b: Path, out: Path) -> Path:
    out.write_text(a.read_text() + "".join(b.read_text().splitlines(True)[1:]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for seed in range(args.seeds):
            f, r, s, o = (d / f"{name}{seed}.csv" for name in ("first", "resumed", "single", "other"))
            emmd("plan", "bunny", "-T", 100, "--seed", seed, "-q", "-o", f)
            m_res = emmd("plan", "bunny", "-T", 100, "--seed", seed, "--flown", f, "--json", "-q", "-o", r)
            m_single = emmd("plan", "bunny", "-T", 200, "--seed", seed, "--json", "-q", "-o", s)
            emmd("plan", "bunny", "-T", 100, "--seed", seed + 100, "-q", "-o", o)
            bw = m_single["bandwidth"]
            score = {name: emmd("evaluate", path, "bunny", "--bandwidth", bw, "--json")["mmd2"]
                     for name, path in (("resumed", joined(f, r, d / f"fr{seed}.csv")), ("single", s),
                                        ("joined", joined(f, o, d / f"fo{seed}.csv")))}
            runs.append({"seed": seed, "bandwidth": bw, "mmd2": score, "resumed_feasible": m_res["feasible"],
                         "resumed_solve_seconds": m_res["solve_seconds"],
                         "ratio_single": score["resumed"] / score["single"],
                         "ratio_joined": score["resumed"] / score["joined"],
                         "single_over_joined": score["single"] / score["joined"]})
    summary = {key: statistics.median(r[key] for r in runs)
               for key in ("ratio_single", "ratio_joined", "single_over_joined")}
    summary["all_feasible"] = all(r["resumed_feasible"] for r in runs)
    emit("online", {"commit": short_commit(), "settings": vars(args), "summary": summary, "runs": runs})


if __name__ == "__main__":
    main()
