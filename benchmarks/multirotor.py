"""Issue 21: the gimballed multirotor against the drone on the bundled wind turbine, with the zones of
examples/turbine_zones.yaml (a keep-out cylinder round the tower base, a geofence with an altitude floor),
in one run.

    python benchmarks/multirotor.py [--seeds 3] [--samples 20000] [--horizon 100]

Both robots plan through the command line with the same samples, stand-off, clearance, kernel and step
bound (the multirotor's horizontal speed is the drone's step per second; its climb rate, acceleration,
yaw and pitch rates and the gimbal's range, -90 to 30 degrees, are the defaults). Every multirotor CSV is
checked without planner code:

- camera roll and gimbal pitch from the quaternions (the image x axis's rise out of the horizontal, the
  optical axis's elevation), against the range and the CSV's ``gimbal_pitch``;
- speeds, climb rates and accelerations from the CSV's velocities (at most the bounds x (1 + 1e-6)), and
  the positions' first differences over dt;
- clearance: the chords between waypoints and the curve between them (rebuilt from positions and
  velocities, p + v s + a s^2 / 2) sampled at 200 points each, distances to the mesh by trimesh; a
  breach deeper than the spacing of those points would be found;
- zones: the same points against the cylinder, the fence polygon (shapely) and its altitude range.

Reported per seed and as medians: exits, feasibility, seen share with occlusion, solve seconds; the ratios
multirotor / drone of seen share and solve time.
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
import trimesh
import yaml

from _common import ROOT, emit, launcher, short_commit

SPEC = ROOT / "examples" / "turbine_zones.yaml"
MESH = ROOT / "sample_meshes" / "wind_turbine.stl"
CHECK_POINTS = 200


def run(robot: str, args: list[str], csv: Path) -> dict:
    launch, env = launcher(ROOT)
    p = subprocess.run([*launch, "plan", str(MESH), "--robot", robot, "--spec", str(SPEC), *args,
                        "-o", str(csv), "--json", "-q"], capture_output=True, text=True, env=env)
    if not p.stdout.strip():
        return {"exit": p.returncode, "error": p.stderr.strip().splitlines()[-1:]}
    m = json.loads(p.stdout)
    return {"exit": p.returncode, "feasible": m["feasible"], "seen_area_share": m["seen_area_share"],
            "solve_seconds": m["solve_seconds"], "metrics": m}


def rotations(q: np.ndarray) -> np.ndarray:
    """Rotation matrices from unit quaternions qw,qx,qy,qz (the textbook formula)."""
    w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], axis=1)


def check(csv: Path, m: dict, spec: dict, mesh: trimesh.Trimesh) -> dict:
    """The independent checks of one multirotor CSV against the bounds its ``--json`` ``m`` reports."""
    header = csv.read_text().splitlines()[0].split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    col = {k: data[:, header.index(k)] for k in header}
    P = np.stack([col["x"], col["y"], col["z"]], axis=1)
    V = np.stack([col["vx"], col["vy"], col["vz"]], axis=1)
    dt = float(col["t"][1] - col["t"][0])
    R = rotations(np.stack([col[k] for k in ("qw", "qx", "qy", "qz")], axis=1))
    roll = np.abs(np.arcsin(np.clip(R[:, 2, 0], -1, 1)))  # the image x axis's rise: 0 for a level image
    pitch = np.degrees(np.arcsin(np.clip(R[:, 2, 2], -1, 1)))
    lo, hi = -90.0, 30.0
    vmax, climb, amax = m["max_speed_bound"], m["max_climb_rate_bound"], m["max_accel_bound"]
    A = np.diff(V, axis=0) / dt
    s = np.linspace(0.0, dt, CHECK_POINTS)[:, None, None]
    curve = P[None, :-1] + V[None, :-1] * s + 0.5 * A[None] * s * s         # (K, T - 1, 3)
    chords = P[None, :-1] + (s / dt) * (P[1:] - P[:-1])[None]
    X = np.concatenate([curve, chords]).reshape(-1, 3)
    _, dist, _ = trimesh.proximity.closest_point(mesh, X)
    cyl = spec["keep_out"][0]["cylinder"]
    in_cyl = (np.linalg.norm(X[:, :2] - cyl["center"], axis=1) < cyl["radius"]) & (X[:, 2] > cyl["z"][0]) & \
             (X[:, 2] < cyl["z"][1])
    fence = shapely.Polygon(spec["geofence"]["polygon"])
    z0, z1 = spec["geofence"]["z"]
    out_fence = ~shapely.contains_xy(fence, X[:, 0], X[:, 1]) | (X[:, 2] < z0) | (X[:, 2] > z1)
    clearance = m["clearance_bound"]
    return {
        "max_roll": float(roll.max()), "pitch_range_deg": [float(pitch.min()), float(pitch.max())],
        "pitch_inside": bool(pitch.min() >= lo - 1e-9 and pitch.max() <= hi + 1e-9),
        "pitch_column_error": float(np.max(np.abs(np.radians(pitch) - col["gimbal_pitch"]))),
        "speed_ratio": float(np.max(np.linalg.norm(V[:, :2], axis=1)) / vmax),
        "climb_ratio": float(np.max(np.abs(V[:, 2])) / climb),
        "accel_ratio": float(np.max(np.linalg.norm(A, axis=1)) / amax),
        "difference_speed_ratio": float(np.max(np.linalg.norm(np.diff(P[:, :2], axis=0), axis=1)) / dt / vmax),
        "min_distance": float(dist.min()), "clearance": clearance,
        "clearance_held": bool(dist.min() >= clearance * (1 - 1e-9)),
        "zone_breaches": int(in_cyl.sum() + out_fence.sum()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--samples", type=int, default=20_000)
    ap.add_argument("--horizon", type=int, default=100)
    args = ap.parse_args()
    spec = yaml.safe_load(SPEC.read_text())
    mesh = trimesh.load(MESH, force="mesh")
    common = ["--horizon", str(args.horizon), "--samples", str(args.samples)]
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            for robot in ("drone", "multirotor"):
                csv = Path(tmp) / f"{robot}{seed}.csv"
                rec = run(robot, [*common, "--seed", str(seed)], csv)
                metrics = rec.pop("metrics", None)
                if robot == "multirotor" and metrics is not None and csv.exists():
                    rec["check"] = check(csv, metrics, spec, mesh)
                runs.append({"seed": seed, "robot": robot, **rec})
    by = {r: [x for x in runs if x["robot"] == r] for r in ("drone", "multirotor")}
    ok = all("seen_area_share" in x for x in runs)
    summary = {r: {"exits": [x["exit"] for x in rows], "feasible": [x.get("feasible") for x in rows],
                   "median_seen_area_share": statistics.median(x["seen_area_share"] for x in rows) if ok else None,
                   "median_solve_seconds": statistics.median(x["solve_seconds"] for x in rows) if ok else None}
               for r, rows in by.items()}
    if ok:
        pairs = list(zip(by["multirotor"], by["drone"]))
        summary["seen_ratio"] = statistics.median(m["seen_area_share"] / d["seen_area_share"] for m, d in pairs)
        summary["seconds_ratio"] = statistics.median(m["solve_seconds"] / d["solve_seconds"] for m, d in pairs)
        checks = [x["check"] for x in by["multirotor"]]
        summary["independent"] = {
            "max_roll": max(c["max_roll"] for c in checks), "pitch_inside": all(c["pitch_inside"] for c in checks),
            "max_speed_ratio": max(c["speed_ratio"] for c in checks),
            "max_climb_ratio": max(c["climb_ratio"] for c in checks),
            "max_accel_ratio": max(c["accel_ratio"] for c in checks),
            "clearance_held": all(c["clearance_held"] for c in checks),
            "zone_breaches": sum(c["zone_breaches"] for c in checks)}
    emit("multirotor", {"commit": short_commit(), "settings": {**vars(args), "spec": str(SPEC.relative_to(ROOT))},
                        "summary": summary, "runs": runs})


if __name__ == "__main__":
    main()
