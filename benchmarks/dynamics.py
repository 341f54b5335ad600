"""Issue 21: the double integrator against the kinematic point robot on the 2-D mixture, in one run.

    python benchmarks/dynamics.py [--seeds 3] [--accels 2.5,5,10]

Each seed plans ``examples/mixture_box.yaml`` with T = 200 and dt = 0.1 s through the command line: once
kinematic with the step bound max-speed x dt, and once as a double integrator at max-speed 0.5 per
second for each max-accel. Each CSV is checked on its own (no planner code): the largest first
difference of the positions over dt against max-speed, the largest second difference over dt^2 against
max-accel, and the velocity columns against both (each as a ratio to its bound, the target <= 1 + 1e-6).
Reported: the medians over seeds of MMD^2, coverage and solve seconds, and the median MMD^2 ratio
double integrator / kinematic per max-accel (the issue's target: at most 1.3).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from _common import ROOT, emit, launcher, short_commit

SPEC = ROOT / "examples" / "mixture_box.yaml"
T, DT, SPEED = 200, 0.1, 0.5
TARGET_RATIO, TARGET_BOUND = 1.3, 1.0 + 1e-6


def run(args: list[str], csv: Path) -> dict:
    launch, env = launcher(ROOT)
    p = subprocess.run([*launch, "plan", "--spec", str(SPEC), "--horizon", str(T), "--dt", str(DT), *args,
                        "-o", str(csv), "--json", "-q"], capture_output=True, text=True, env=env, check=True)
    m = json.loads(p.stdout)
    return {k: m[k] for k in ("mmd2", "coverage", "solve_seconds", "feasible", "iterations")}


def check_csv(csv: Path, accel: float | None) -> dict:
    """Bound ratios from the CSV alone."""
    header = csv.read_text().splitlines()[0].split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    t, P = data[:, header.index("t")], data[:, [header.index("x"), header.index("y")]]
    out = {"dt_from_csv": float(np.median(np.diff(t))),
           "speed_ratio": float(np.linalg.norm(np.diff(P, axis=0), axis=1).max() / DT / SPEED)}
    if accel is not None:
        V = data[:, [header.index("vx"), header.index("vy")]]
        out.update(accel_ratio=float(np.linalg.norm(np.diff(P, n=2, axis=0), axis=1).max() / DT**2 / accel),
                   knot_speed_ratio=float(np.linalg.norm(V, axis=1).max() / SPEED),
                   knot_accel_ratio=float(np.linalg.norm(np.diff(V, axis=0), axis=1).max() / DT / accel))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--accels", default="2.5,5,10", help="max-accel values, length per second squared")
    args = ap.parse_args()
    accels = [float(a) for a in args.accels.split(",")]
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            csv = Path(tmp) / f"kin{seed}.csv"
            rec = run(["--max-step", str(SPEED * DT), "--seed", str(seed)], csv)
            runs.append({"seed": seed, "model": "kinematic", **rec, **check_csv(csv, None)})
            for a in accels:
                csv = Path(tmp) / f"di{seed}_{a}.csv"
                rec = run(["--dynamics", "double-integrator", "--max-speed", str(SPEED), "--max-accel", str(a),
                           "--seed", str(seed)], csv)
                runs.append({"seed": seed, "model": "double-integrator", "max_accel": a, **rec, **check_csv(csv, a)})

    def med(rows, key):
        return statistics.median(r[key] for r in rows)

    kin = [r for r in runs if r["model"] == "kinematic"]
    summary = {"kinematic": {k: med(kin, k) for k in ("mmd2", "coverage", "solve_seconds")}}
    for a in accels:
        rows = [r for r in runs if r.get("max_accel") == a]
        ratio = statistics.median(r["mmd2"] / k["mmd2"] for r, k in zip(rows, kin))
        summary[f"double_integrator_accel_{a:g}"] = {
            **{k: med(rows, k) for k in ("mmd2", "coverage", "solve_seconds")}, "median_mmd2_ratio": ratio,
            "worst_bound_ratio": max(max(r["speed_ratio"], r["accel_ratio"], r["knot_speed_ratio"],
                                         r["knot_accel_ratio"]) for r in rows),
            "feasible": sum(r["feasible"] for r in rows), "meets_ratio_target": ratio <= TARGET_RATIO}
    emit("dynamics", {"commit": short_commit(), "settings": {"T": T, "dt": DT, "max_speed": SPEED,
                                                             "spec": str(SPEC.relative_to(ROOT))},
                      "summary": summary, "runs": runs,
                      "targets": {"median_mmd2_ratio": TARGET_RATIO, "bound_ratio": TARGET_BOUND}})


if __name__ == "__main__":
    main()
