"""Issue 3 acceptance run: drone inspection of the bundled wind turbine (metres), and units.

T=100 camera poses, stand-off 5 m, step bound 8 m, 20,000 surface samples, pose kernel.
Reports solve_seconds (median of several seeds, warm JIT), every bound (step, turn,
clearance measured exactly against the mesh), and the seen share of surface area
with the sensor model. Then seed 0 with the SE(3) kernels (roll free, and the log-map kernel with
sigma_roll 0.5 rad), each next to a fresh run of the pose kernel: their time over the pose kernel's. Then the submarine in metres and the same submarine scaled
to millimetres with every length option scaled: the two plans must agree up to scale.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

from _common import ROOT, emit

T, M, STANDOFF, STEP = 100, 20000, 5.0, 8.0


def run(path: str, seed: int, scale: float = 1.0, standoff: float = STANDOFF, step: float = STEP, samples: int = M,
        kernel: str = "pose", sigma_roll: float | None = None):
    from emmd_cli.planner import PlanRequest, build_problem, solve

    prob = build_problem(PlanRequest(input=path, robot="drone", horizon=T, samples=samples, standoff=standoff * scale,
                                     max_step=step * scale, seed=seed, kernel=kernel, sigma_roll=sigma_roll))
    return solve(prob)


SIGMA_ROLL = 0.5  # radians: the log-map kernel's roll bandwidth in the SE(3) rows


def main(seeds: int = 3) -> None:
    import trimesh

    from emmd_cli.geometry.lie import matrix_from_quat

    turbine = str(ROOT / "sample_meshes" / "wind_turbine.stl")
    run(turbine, 0, samples=500)  # warm-up: JIT cache load
    runs = []
    for seed in range(seeds):
        m = run(turbine, seed).metrics
        runs.append({k: m[k] for k in ("solve_seconds", "feasible", "max_violation", "max_step", "max_turn",
                                       "min_clearance", "clearance_bound", "seen_area_share", "mmd2",
                                       "iterations", "evaluations", "bandwidth")} | {"seed": seed})
    sensor = m["sensor"]
    se3_runs = {}  # seed 0 with each SE(3) kernel, right after the pose kernel's seed 0 again (same machine load)
    for label, roll in (("se3_roll_free", None), ("se3_log_map", SIGMA_ROLL)):
        run(turbine, 0, samples=500, kernel="se3", sigma_roll=roll)  # warm-up
        pose0 = run(turbine, 0).metrics["solve_seconds"]
        se3 = run(turbine, 0, kernel="se3", sigma_roll=roll).metrics
        se3_runs[label] = {k: se3[k] for k in ("solve_seconds", "feasible", "min_clearance", "seen_area_share", "mmd2",
                                               "iterations")} | {"pose_seed0_seconds": pose0,
                                                                 "seconds_over_pose": se3["solve_seconds"] / pose0}
    units = {}
    with tempfile.TemporaryDirectory() as tmp:
        sub = trimesh.load(str(ROOT / "sample_meshes" / "submarine.stl"))
        p_m = Path(tmp) / "sub_m.stl"
        sub.export(str(p_m))
        a = run(str(p_m), 0, standoff=3.0, step=6.0)
        for factor in (1000.0, 1024.0):  # millimetres, and a power of two (float32 STL rounding scales exactly)
            scaled = sub.copy()
            scaled.apply_scale(factor)
            p_s = Path(tmp) / f"sub_{factor:g}.stl"
            scaled.export(str(p_s))
            b = run(str(p_s), 0, scale=factor, standoff=3.0, step=6.0)
            Ra, Rb = matrix_from_quat(a.trajectory.states[0, :, 3:]), matrix_from_quat(b.trajectory.states[0, :, 3:])
            angle = np.arccos(np.clip((np.einsum("tij,tij->t", Ra, Rb) - 1) / 2, -1, 1))
            units[f"x{factor:g}"] = {
                "max_position_deviation_m": float(np.max(np.abs(b.trajectory.states[0, :, :3] / factor - a.trajectory.states[0, :, :3]))),
                "median_position_deviation_m": float(np.median(np.linalg.norm(b.trajectory.states[0, :, :3] / factor - a.trajectory.states[0, :, :3], axis=1))),
                "max_rotation_deviation_rad": float(angle.max()),
                "seen_area_share": [a.metrics["seen_area_share"], b.metrics["seen_area_share"]],
                "mmd2": [a.metrics["mmd2"], b.metrics["mmd2"]],
                "feasible": [a.metrics["feasible"], b.metrics["feasible"]],
            }
    emit("turbine", {
        "settings": {"T": T, "samples": M, "standoff_m": STANDOFF, "max_step_m": STEP, "kernel": "pose",
                     "max_turn_rad": 0.5, "clearance_m": 0.5 * STANDOFF},
        "sensor_model": sensor,
        "median_solve_seconds": statistics.median(r["solve_seconds"] for r in runs),
        "all_feasible": all(r["feasible"] for r in runs),
        "worst_min_clearance_m": min(r["min_clearance"] for r in runs),
        "median_seen_area_share": statistics.median(r["seen_area_share"] for r in runs),
        "targets": {"solve_seconds": 5.0},
        "runs": runs,
        "units_submarine_metres_vs_scaled": units,
        "se3_kernel_seed0": se3_runs, "sigma_roll_rad": SIGMA_ROLL,
    })


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
