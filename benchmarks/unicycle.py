"""Issue 21: the unicycle among the yard's obstacles (examples/obstacles_2d.yaml) against the kinematic point
robot in the same obstacles, in one run.

    python benchmarks/unicycle.py [--seeds 3]

T = 150, dt 1 s, max speed 1 m/s (the kinematic plan: step 1 m), least turn radius 1.5 m, max turn rate
0.8 rad/s. Each plan runs through the command line; each CSV is then checked without planner code: every
unicycle step rebuilt as the circular arc its positions and headings define (from the circle's geometry),
its speed, turn rate and radius against the bounds, and the arc as a dense polyline checked by shapely
(GEOS) against every zone and the fence; the kinematic plans' segments the same way. Reported: medians
over seeds of MMD^2, coverage, solve seconds, and the MMD^2 ratio unicycle / kinematic (target <= 1.5).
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

SPEC = ROOT / "examples" / "obstacles_2d.yaml"
T, SPEED, RADIUS, RATE = 150, 1.0, 1.5, 0.8
TARGET_RATIO = 1.5


def run(args: list[str], csv: Path) -> dict:
    launch, env = launcher(ROOT)
    p = subprocess.run([*launch, "plan", "--spec", str(SPEC), "--horizon", str(T), *args, "-o", str(csv), "--json",
                        "-q"], capture_output=True, text=True, env=env)
    m = json.loads(p.stdout)
    return {"exit": p.returncode, **{k: m[k] for k in ("mmd2", "coverage", "solve_seconds", "feasible")}}


def arc(p, th0, th1, chord: float, n: int = 64) -> np.ndarray:
    D = th1 - th0
    u = np.linspace(0.0, 1.0, n)
    if abs(D) < 1e-9:
        return p + u[:, None] * chord * np.array([np.cos(th0), np.sin(th0)])
    R = chord / (2 * np.sin(abs(D) / 2))
    centre = p + R * np.sign(D) * np.array([-np.sin(th0), np.cos(th0)])
    ang = th0 - np.sign(D) * np.pi / 2 + u * D
    return centre + R * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def check(csv: Path, geometry) -> dict:
    zones, fence = geometry
    header = csv.read_text().splitlines()[0].split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    P = data[:, [header.index("x"), header.index("y")]]
    th = data[:, header.index("heading")] if "heading" in header else None
    lines, out = [], {}
    if th is None:
        lines = [shapely.LineString(P[k:k + 2]) for k in range(len(P) - 1)]
    else:
        C, D = np.diff(P, axis=0), np.diff(th)
        chord = np.linalg.norm(C, axis=1)
        s = np.where(np.abs(D) > 1e-9, chord * (np.abs(D) / 2) / np.sin(np.maximum(np.abs(D), 1e-12) / 2), chord)
        turning = np.abs(D) > 1e-6
        out = {"speed_ratio": float(s.max() / SPEED), "turn_rate_ratio": float(np.abs(D).max() / RATE),
               "radius_ratio": float(np.min(s[turning] / np.abs(D[turning])) / RADIUS) if turning.any() else None,
               "arc_end_miss": 0.0}
        for k in range(len(P) - 1):
            pts = arc(P[k], th[k], th[k + 1], chord[k])
            out["arc_end_miss"] = max(out["arc_end_miss"], float(np.linalg.norm(pts[-1] - P[k + 1])))
            lines.append(shapely.LineString(pts))
    out["breaches"] = sum(any(line.intersection(z).length > 0 for z in zones) or not fence.covers(line)
                          for line in lines)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    spec = yaml.safe_load(SPEC.read_text())
    zones = [shapely.box(*z["box"]["lo"], *z["box"]["hi"]) if "box" in z else shapely.Polygon(z["prism"]["polygon"])
             for z in spec["keep_out"]]
    geometry = (zones, shapely.Polygon(spec["geofence"]["polygon"]))
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            for model, extra in (("kinematic", ["--max-step", str(SPEED)]),
                                 ("unicycle", ["--dynamics", "unicycle", "--max-speed", str(SPEED),
                                               "--min-turn-radius", str(RADIUS), "--max-turn-rate", str(RATE)])):
                csv = Path(tmp) / f"{model}{seed}.csv"
                runs.append({"seed": seed, "model": model, **run([*extra, "--seed", str(seed)], csv),
                             **check(csv, geometry)})
    kin = [r for r in runs if r["model"] == "kinematic"]
    uni = [r for r in runs if r["model"] == "unicycle"]
    summary = {name: {k: statistics.median(r[k] for r in rows) for k in ("mmd2", "coverage", "solve_seconds")}
               for name, rows in (("kinematic", kin), ("unicycle", uni))}
    ratio = statistics.median(u["mmd2"] / k["mmd2"] for u, k in zip(uni, kin))
    summary["unicycle"].update(median_mmd2_ratio=ratio, meets_ratio_target=ratio <= TARGET_RATIO,
                               worst_speed_ratio=max(r["speed_ratio"] for r in uni),
                               worst_turn_rate_ratio=max(r["turn_rate_ratio"] for r in uni),
                               least_radius_ratio=min(r["radius_ratio"] for r in uni if r["radius_ratio"]),
                               breaches=sum(r["breaches"] for r in uni), exits=[r["exit"] for r in uni])
    summary["kinematic"].update(breaches=sum(r["breaches"] for r in kin), exits=[r["exit"] for r in kin])
    emit("unicycle", {"commit": short_commit(), "settings": {"T": T, "max_speed": SPEED, "min_turn_radius": RADIUS,
                                                             "max_turn_rate": RATE, "spec": str(SPEC.relative_to(ROOT))},
                      "summary": summary, "runs": runs, "targets": {"median_mmd2_ratio": TARGET_RATIO}})


if __name__ == "__main__":
    main()
