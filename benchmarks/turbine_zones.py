"""Issue 21: the drone around the bundled wind turbine with the zones of examples/turbine_zones.yaml (a keep-out
cylinder round the tower base, a geofence with an altitude floor) against the same drone without them, in
one run.

    python benchmarks/turbine_zones.py [--seeds 3]

T = 100, 2,000 samples (the plan's default), pose kernel. Each plan runs through the command line; each CSV
is checked without planner code: every segment sampled at 1,000 points against the cylinder, the fence's
polygon (shapely) and its altitude range (the planner keeps a sixteenth of a step of room, so a breach
spans many of those points). Reported: exits, seen share (occlusion on) and solve seconds per seed, the
medians, and the ratios with zones / without.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import shapely
import yaml

from _common import ROOT, emit, launcher, short_commit

SPEC = ROOT / "examples" / "turbine_zones.yaml"
T = 100


def run(args: list[str], csv: Path) -> dict:
    launch, env = launcher(ROOT)
    p = subprocess.run([*launch, "plan", "wind_turbine", "--robot", "drone", "--horizon", str(T), *args,
                        "-o", str(csv), "--json", "-q"], capture_output=True, text=True, env=env)
    m = json.loads(p.stdout)
    return {"exit": p.returncode, "feasible": m["feasible"], "seen_area_share": m["seen_area_share"],
            "solve_seconds": m["solve_seconds"]}


def breaches(csv: Path, spec: dict) -> int:
    header = csv.read_text().splitlines()[0].split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    P = data[:, [header.index(k) for k in ("x", "y", "z")]]
    cyl = spec["keep_out"][0]["cylinder"]
    fence = shapely.Polygon(spec["geofence"]["polygon"])
    z0, z1 = spec["geofence"]["z"]
    u = np.linspace(0.0, 1.0, 1000)[:, None]
    count = 0
    for a, b in zip(P[:-1], P[1:]):
        X = a + u * (b - a)
        inside = (np.linalg.norm(X[:, :2] - cyl["center"], axis=1) < cyl["radius"]) & \
                 (X[:, 2] > cyl["z"][0]) & (X[:, 2] < cyl["z"][1])
        count += bool(inside.any() or X[:, 2].min() < z0 or X[:, 2].max() > z1
                      or not fence.covers(shapely.LineString(X[:, :2])))
    return count


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    spec = yaml.safe_load(SPEC.read_text())
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            for name, extra in (("free", []), ("zones", ["--spec", str(SPEC)])):
                csv = Path(tmp) / f"{name}{seed}.csv"
                rec = run([*extra, "--seed", str(seed)], csv)
                runs.append({"seed": seed, "case": name, **rec, "breaches": breaches(csv, spec)})
    free = [r for r in runs if r["case"] == "free"]
    zoned = [r for r in runs if r["case"] == "zones"]
    summary = {name: {"exits": [r["exit"] for r in rows], "breaches": sum(r["breaches"] for r in rows),
                      "median_seen_area_share": statistics.median(r["seen_area_share"] for r in rows),
                      "median_solve_seconds": statistics.median(r["solve_seconds"] for r in rows)}
               for name, rows in (("free", free), ("zones", zoned))}
    summary["seen_ratio"] = statistics.median(z["seen_area_share"] / f["seen_area_share"] for z, f in zip(zoned, free))
    summary["seconds_ratio"] = statistics.median(z["solve_seconds"] / f["solve_seconds"] for z, f in zip(zoned, free))
    emit("turbine_zones", {"commit": short_commit(), "settings": {"T": T, "spec": str(SPEC.relative_to(ROOT))},
                           "summary": summary, "runs": runs})


if __name__ == "__main__":
    main()
