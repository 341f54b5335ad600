"""Robustness run: many meshes and seeds through the CLI, every plan checked independently.

Runs ``emmd plan`` as a subprocess only (the planner is not imported) and checks each CSV with
``benchmarks/independent_check.py`` (which shares no code with the planner).

A. Drone, T=100, on the procedural hard meshes of ``tests/hard_meshes.py`` (turbine soup .obj, open
   inverted hull in mm .ply, scan with holes .stl) and on the bundled structures. The checker gets
   the CORRECTLY oriented geometry (the generators' deliberate winding defects undone) and the
   bounds the plan reports (``max_step_bound``, ``max_turn_bound``, ``clearance_bound``).
B. 2-D mixture (examples/mixture_box.yaml), bandwidth 0.05, step 0.0218: MMD^2 of each path
   against 20,000 fresh samples of the mixture restricted to [0, 1]^2 (seed 12345), Gaussian RBF
   kernel with sigma 0.05, plus the step / box check.
C. Panda (examples/panda_box.yaml): joint limits and speeds against the published Franka limits,
   camera segments' exact clearance to the posed box, no camera position inside it.

Prints one JSON object (machine, settings, cases, summary, targets) and writes it to
``benchmarks/results/robustness.json`` (or ``--out``).

    python benchmarks/robustness.py            # 5 seeds, all cases
    python benchmarks/robustness.py --quick    # 2 seeds, fewer meshes (smoke run)
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import ROOT, machine

sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "tests"))

import independent_check as ic  # noqa: E402

T = 100
TIMEOUT_S = 900.0  # per plan; a hung planner is recorded, not waited for forever
HARD = {"turbine_soup": ".obj", "open_hull_mm": ".ply", "scan_with_holes": ".stl"}
BUNDLED = ("wind_turbine", "portal_frame", "truss_bridge", "submarine")
QUICK_BUNDLED = ("wind_turbine",)
HARD_SEED = 0  # generator seed of the hard meshes (the mesh is the same for every planner seed)

MIX_SPEC = ROOT / "examples" / "mixture_box.yaml"
MIX_SIGMA, MIX_STEP, MIX_SAMPLES, MIX_FRESH, MIX_FRESH_SEED = 0.05, 0.0218, 2000, 20000, 12345

PANDA_SPEC = ROOT / "examples" / "panda_box.yaml"
PANDA_DT = 0.1
Q_MIN = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
Q_MAX = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
V_MAX = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]  # rad/s

DRONE_SEEN_RATIO, DRONE_SOLVE_S = 0.9, 5.0
MIX_MMD_RATIO, MIX_SOLVE_S = 1.15, 1.0
KEEP = ("feasible", "seen_area_share", "mmd2", "solve_seconds", "standoff", "bandwidth", "iterations",
        "stop_reason", "max_step_bound", "max_turn_bound", "clearance_bound", "min_clearance")


# ---------------------------------------------------------------------------------------------- helpers

def emmd_exe() -> list[str]:
    for cand in (Path(sys.executable).parent / "emmd", ROOT / ".venv" / "bin" / "emmd"):
        if cand.exists():
            return [str(cand)]
    found = shutil.which("emmd")
    if found:
        return [found]
    return [sys.executable, "-m", "emmd_cli"]


def clean(x):
    """JSON-safe copy: numpy scalars/arrays to Python, NaN/inf to None."""
    if isinstance(x, dict):
        return {str(k): clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return clean(x.tolist())
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    return x


def plan(args: list[str], csv: Path) -> dict:
    """Run ``emmd plan ARGS -o CSV --json -q``; return exit code, wall seconds, parsed JSON, stderr."""
    cmd = emmd_exe() + ["plan", *args, "-o", str(csv), "--json", "-q"]
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S, cwd=str(ROOT))
        code, out, err = p.returncode, p.stdout, p.stderr
    except subprocess.TimeoutExpired as e:
        code, out, err = None, e.stdout or "", f"timeout after {TIMEOUT_S} s"
        out = out.decode() if isinstance(out, bytes) else out
    wall = time.perf_counter() - t0
    metrics = None
    try:
        metrics = json.loads(out) if out.strip() else None
    except json.JSONDecodeError:
        metrics = None
    return {"command": " ".join(["emmd", *cmd[len(emmd_exe()):]]), "exit_code": code, "wall_seconds": wall,
            "metrics": metrics, "stdout_json_ok": metrics is not None, "stderr": err.strip()[-2000:],
            "csv_exists": csv.exists()}


def base_record(case: str, mesh: str, seed: int, r: dict) -> dict:
    m = r["metrics"] or {}
    rec = {"case": case, "mesh": mesh, "seed": seed, "command": r["command"], "exit_code": r["exit_code"],
           "wall_seconds": r["wall_seconds"], "stdout_json_ok": r["stdout_json_ok"], "csv_exists": r["csv_exists"],
           "stderr": r["stderr"]}
    rec.update({("planner_feasible" if k == "feasible" else k): m.get(k) for k in KEEP})
    return rec


def columns(path: Path, want: list[str]) -> np.ndarray:
    names, states = ic.read_plan_csv(path)
    if states.ndim != 2:
        raise ValueError(f"expected one agent, got states of shape {states.shape}")
    missing = [w for w in want if w not in names]
    if missing:
        raise ValueError(f"CSV lacks columns {missing} (has {names})")
    return states[:, [names.index(w) for w in want]]


def short_violations(res: dict) -> tuple[int, list]:
    v = res.get("violations", [])
    return len(v), v[:5]


def ratio(num, den):
    return num / den if den else None


def distinct(vals):
    return sorted({v for v in vals if v is not None})


def median(vals):
    vals = [v for v in vals if v is not None]
    return statistics.median(vals) if vals else None


def vmax(vals):
    vals = [v for v in vals if v is not None]
    return max(vals) if vals else None


def vmin(vals):
    vals = [v for v in vals if v is not None]
    return min(vals) if vals else None


# ---------------------------------------------------------------------------------------------- A. drone

def hard_meshes(tmp: Path) -> dict:
    """name -> (input path for the CLI, (V, F) correctly oriented for the checker, notes)."""
    from hard_meshes import HARD_MESHES, write

    out = {}
    for name, ext in HARD.items():
        V, F, info = HARD_MESHES[name](seed=HARD_SEED, return_info=True)
        path = write(V, F, tmp / f"{name}{ext}")
        Fc = np.asarray(F, np.int64).copy()
        if name in ("turbine_soup", "scan_with_holes"):
            fl = np.asarray(info["flipped"], bool)
            Fc[fl] = Fc[fl][:, [0, 2, 1]]
            note = f"flipped back {int(fl.sum())} faces"
        else:  # open_hull_mm: every face was inverted on purpose
            Fc = Fc[:, ::-1].copy()
            note = "reversed all faces"
        out[name] = (str(path), (np.asarray(V, float), Fc), {"file": path.name, "faces": len(F), "oriented": note})
    return out


def bundled_meshes(names) -> dict:
    import trimesh

    out = {}
    for name in names:
        path = ROOT / "sample_meshes" / f"{name}.stl"
        m = trimesh.load(str(path), process=False, force="mesh")
        out[name] = (name, (np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)),
                     {"file": f"sample_meshes/{name}.stl", "faces": len(m.faces), "oriented": "as is"})
    return out


def drone_run(mesh: str, inp: str, geom, seed: int, tmp: Path) -> dict:
    csv = tmp / f"drone_{mesh}_{seed}.csv"
    r = plan([inp, "--robot", "drone", "--horizon", str(T), "--seed", str(seed)], csv)
    rec = base_record("drone", mesh, seed, r)
    rec.update(independent_feasible=None, independent_violations=None, independent_n_violations=None)
    try:
        if not r["csv_exists"]:
            raise RuntimeError("no CSV written")
        m = r["metrics"] or {}
        bounds = [m.get("max_step_bound"), m.get("max_turn_bound"), m.get("clearance_bound")]
        if any(b is None for b in bounds):
            raise RuntimeError(f"plan JSON lacks a bound: {bounds}")
        X = columns(csv, ["x", "y", "z", "qw", "qx", "qy", "qz"])
        t0 = time.perf_counter()
        chk = ic.check_drone(X, geom[0], geom[1], *bounds, tol=1e-3)
        n, first = short_violations(chk)
        rec.update(independent_feasible=chk["feasible"], independent_n_violations=n, independent_violations=first,
                   independent_min_clearance=chk["min_clearance"], independent_max_step=chk["max_step"],
                   independent_max_turn=chk["max_turn"], inside_waypoints=chk["inside_waypoints"],
                   steps=chk["steps"], check_seconds=time.perf_counter() - t0)
    except Exception as e:  # noqa: BLE001 -- report, don't crash
        rec["check_error"] = f"{type(e).__name__}: {e}"
    return rec


def verdict_summary(runs: list[dict]) -> dict:
    """Seeds, exit codes, the independent verdicts and whether the planner's agree with them."""
    return {
        "seeds": [r["seed"] for r in runs],
        "all_exit_0": all(r["exit_code"] == 0 for r in runs),
        "all_independent_feasible": all(r["independent_feasible"] is True for r in runs),
        "planner_and_checker_agree": all(r["planner_feasible"] is not None and r["independent_feasible"] is not None
                                         and bool(r["planner_feasible"]) == bool(r["independent_feasible"])
                                         for r in runs),
    }


def drone_summary(runs: list[dict]) -> dict:
    seen = [r["seen_area_share"] for r in runs]
    solve = [r["solve_seconds"] for r in runs]
    lo, hi = vmin(seen), vmax(seen)
    return {
        **verdict_summary(runs),
        "seen_area_share": {"min": lo, "median": median(seen), "max": hi,
                            "worst_over_best": ratio(lo, hi) if lo is not None else None},
        "solve_seconds": {"median": median(solve), "max": vmax(solve)},
        "standoff_distinct": distinct(r["standoff"] for r in runs),
        "bandwidth_distinct": distinct(r["bandwidth"] for r in runs),
        "standoff_single_value": len(distinct(r["standoff"] for r in runs)) == 1,
        "bandwidth_single_value": len(distinct(r["bandwidth"] for r in runs)) == 1,
        "independent_min_clearance": vmin(r.get("independent_min_clearance") for r in runs),
        "clearance_bound": distinct(r["clearance_bound"] for r in runs),
        "stop_reasons": distinct(r["stop_reason"] for r in runs),
    }


# ---------------------------------------------------------------------------------------------- B. mixture

def mixture_target(n: int, seed: int) -> tuple[np.ndarray, dict]:
    """n samples of the density the YAML's utility defines (sum of peak-weighted Gaussians) restricted to its
    box, by rejection."""
    import yaml

    spec = yaml.safe_load(MIX_SPEC.read_text())
    lo, hi = np.asarray(spec["domain"]["box"]["lo"], float), np.asarray(spec["domain"]["box"]["hi"], float)
    comps = [u for u in spec["utility"] if u.get("type") == "gaussian"]
    mu = np.array([c["center"] for c in comps], float)
    sig = np.array([c["sigma"] for c in comps], float)
    w = np.array([c.get("weight", 1.0) for c in comps], float)
    w = w * sig ** mu.shape[1]  # emmd's utility terms are weight x exp(-r^2 / 2 s^2) (peak = weight): mass ~ w s^d
    w = w / w.sum()
    rng = np.random.default_rng(seed)
    kept, have = [], 0
    while have < n:
        k = rng.choice(len(w), size=2 * n, p=w)
        x = mu[k] + sig[k, None] * rng.normal(size=(2 * n, mu.shape[1]))
        x = x[np.all((x >= lo) & (x <= hi), axis=1)]
        kept.append(x)
        have += len(x)
    Y = np.vstack(kept)[:n]
    return Y, {"centers": mu.tolist(), "sigmas": sig.tolist(), "weights": w.tolist(), "lo": lo.tolist(),
               "hi": hi.tolist()}


def _kmean(A, B, sigma, chunk=1000):
    """mean_ij exp(-|a_i - b_j|^2 / (2 sigma^2)), chunked over A."""
    tot, bb = 0.0, np.sum(B * B, axis=1)
    for i in range(0, len(A), chunk):
        a = A[i:i + chunk]
        d2 = np.maximum(np.sum(a * a, axis=1)[:, None] + bb[None] - 2.0 * a @ B.T, 0.0)
        tot += float(np.exp(-d2 / (2.0 * sigma * sigma)).sum())
    return tot / (len(A) * len(B))


def mixture_run(seed: int, tmp: Path, Y: np.ndarray, kyy: float, box) -> dict:
    csv = tmp / f"mixture_{seed}.csv"
    r = plan(["--spec", str(MIX_SPEC), "--samples", str(MIX_SAMPLES), "--horizon", str(T), "--bandwidth",
              str(MIX_SIGMA), "--max-step", str(MIX_STEP), "--seed", str(seed)], csv)
    rec = base_record("mixture", "mixture_box", seed, r)
    rec.update(independent_feasible=None, independent_violations=None, independent_n_violations=None,
               independent_mmd2=None)
    try:
        if not r["csv_exists"]:
            raise RuntimeError("no CSV written")
        X = columns(csv, ["x", "y"])
        rec["independent_mmd2"] = _kmean(X, X, MIX_SIGMA) - 2.0 * _kmean(X, Y, MIX_SIGMA) + kyy
        chk = ic.check_point(X, MIX_STEP, box[0], box[1])
        n, first = short_violations(chk)
        rec.update(independent_feasible=chk["feasible"], independent_n_violations=n, independent_violations=first,
                   independent_max_step=chk["max_step"], max_box_excess=chk["max_box_excess"], steps=chk["steps"])
    except Exception as e:  # noqa: BLE001
        rec["check_error"] = f"{type(e).__name__}: {e}"
    return rec


def mixture_summary(runs: list[dict]) -> dict:
    mmd = [r["independent_mmd2"] for r in runs]
    lo, hi = vmin(mmd), vmax(mmd)
    return {
        "seeds": [r["seed"] for r in runs],
        "mmd2_per_seed": mmd,
        "planner_mmd2_per_seed": [r["mmd2"] for r in runs],
        "mmd2_worst_over_best": ratio(hi, lo) if hi is not None else None,
        "solve_seconds_max": vmax(r["solve_seconds"] for r in runs),
        "solve_seconds_median": median(r["solve_seconds"] for r in runs),
        "all_exit_0": all(r["exit_code"] == 0 for r in runs),
        "all_independent_feasible": all(r["independent_feasible"] is True for r in runs),
        "all_planner_feasible": all(r["planner_feasible"] is True for r in runs),
    }


# ---------------------------------------------------------------------------------------------- C. panda

def panda_box():
    """The box mesh in the robot base frame: V R^T + t with the spec's object_pose (x y z qw qx qy qz)."""
    import trimesh
    import yaml

    spec = yaml.safe_load(PANDA_SPEC.read_text())
    pose = np.asarray(spec["robot"]["object_pose"], float)
    m = trimesh.load(str(PANDA_SPEC.parent / spec["domain"]["mesh"]), process=False, force="mesh")
    R = ic.quat_to_rot(pose[3:7])
    V = np.asarray(m.vertices, float) @ R.T + pose[:3]
    return V, np.asarray(m.faces, np.int64), pose.tolist()


def panda_run(seed: int, tmp: Path, box) -> dict:
    csv = tmp / f"panda_{seed}.csv"
    r = plan(["--spec", str(PANDA_SPEC), "--robot", "panda", "--seed", str(seed)], csv)
    rec = base_record("panda", "panda_box", seed, r)
    rec.update(independent_feasible=None, independent_violations=None, independent_n_violations=None)
    try:
        if not r["csv_exists"]:
            raise RuntimeError("no CSV written")
        clearance = (r["metrics"] or {}).get("clearance_bound")
        if clearance is None:
            raise RuntimeError("plan JSON lacks clearance_bound")
        Q = columns(csv, [f"q{i}" for i in range(1, 8)])
        P = columns(csv, ["x", "y", "z"])
        chk = ic.check_panda(Q, PANDA_DT, V_MAX, Q_MIN, Q_MAX)
        viol = list(chk["violations"])
        V, F = box
        seg = ic.segments_mesh_distance(P[:-1], P[1:], V, F) if len(P) > 1 else ic.segments_mesh_distance(P, P, V, F)
        limit = clearance * (1 - 1e-3)
        for t in np.nonzero(seg < limit)[0]:
            viol.append({"constraint": "clearance", "step": int(t), "value": float(seg[t]), "bound": clearance,
                         "amount": 1.0 - float(seg[t]) / clearance, "where": "segment"})
        wind = ic.winding_number(P, V, F)
        for t in np.nonzero(wind > 0.5)[0]:
            viol.append({"constraint": "inside", "step": int(t), "value": float(wind[t]), "bound": 0.5,
                         "amount": float(wind[t])})
        rec.update(independent_feasible=not viol, independent_n_violations=len(viol), independent_violations=viol[:5],
                   independent_min_clearance=float(seg.min()), max_velocity_ratio=chk["max_velocity_ratio"],
                   max_limit_excess=chk["max_limit_excess"], inside_waypoints=int((wind > 0.5).sum()),
                   steps=chk["steps"])
    except Exception as e:  # noqa: BLE001
        rec["check_error"] = f"{type(e).__name__}: {e}"
    return rec


def panda_summary(runs: list[dict]) -> dict:
    return {
        **verdict_summary(runs),
        "independent_min_clearance": vmin(r.get("independent_min_clearance") for r in runs),
        "clearance_bound": distinct(r["clearance_bound"] for r in runs),
        "max_velocity_ratio": vmax(r.get("max_velocity_ratio") for r in runs),
        "solve_seconds": {"median": median(r["solve_seconds"] for r in runs),
                          "max": vmax(r["solve_seconds"] for r in runs)},
        "seen_area_share": {"min": vmin(r["seen_area_share"] for r in runs),
                            "max": vmax(r["seen_area_share"] for r in runs)},
    }


# ---------------------------------------------------------------------------------------------- targets

def targets(summary: dict, cases: list[dict], n_seeds: int) -> dict:
    drone = [c for c in cases if c["case"] == "drone"]
    per = summary["drone"]
    bad_runs = [{"mesh": c["mesh"], "seed": c["seed"], "exit_code": c["exit_code"],
                 "independent_feasible": c["independent_feasible"], "check_error": c.get("check_error")}
                for c in drone if c["exit_code"] != 0 or c["independent_feasible"] is not True]
    seen_ratio = {k: v["seen_area_share"]["worst_over_best"] for k, v in per.items()}
    solve = [c["solve_seconds"] for c in drone]
    mix, pan = summary["mixture"], summary["panda"]
    mix_runs = [c for c in cases if c["case"] == "mixture"]
    out = {
        "drone_exit0_and_independent_feasible": {
            "pass": bool(drone) and not bad_runs, "runs": len(drone), "failing_runs": bad_runs},
        "drone_seen_worst_ge_0.9_best": {
            "pass": bool(per) and all(r is not None and r >= DRONE_SEEN_RATIO for r in seen_ratio.values()),
            "threshold": DRONE_SEEN_RATIO, "worst_over_best_per_mesh": seen_ratio},
        "drone_solve_seconds_le_5": {
            "pass": bool(solve) and all(s is not None and s <= DRONE_SOLVE_S for s in solve),
            "threshold": DRONE_SOLVE_S, "max": vmax(solve),
            "runs_without_solve_seconds": sum(x is None for x in solve),
            "max_per_mesh": {k: v["solve_seconds"]["max"] for k, v in per.items()}},
        "mixture_mmd2_worst_le_1.15_best": {
            "pass": mix["mmd2_worst_over_best"] is not None and mix["mmd2_worst_over_best"] <= MIX_MMD_RATIO
            and all(m is not None for m in mix["mmd2_per_seed"]),
            "threshold": MIX_MMD_RATIO, "worst_over_best": mix["mmd2_worst_over_best"],
            "mmd2_per_seed": mix["mmd2_per_seed"]},
        "mixture_solve_seconds_le_1": {
            "pass": bool(mix_runs) and all(c["solve_seconds"] is not None and c["solve_seconds"] <= MIX_SOLVE_S
                                           for c in mix_runs),
            "threshold": MIX_SOLVE_S, "max": mix["solve_seconds_max"],
            "runs_without_solve_seconds": sum(c["solve_seconds"] is None for c in mix_runs)},
        "panda_all_independent_feasible": {
            "pass": pan["all_independent_feasible"] and len(pan["seeds"]) > 0,
            "feasible_per_seed": [c["independent_feasible"] for c in cases if c["case"] == "panda"],
            "min_clearance": pan["independent_min_clearance"], "clearance_bound": pan["clearance_bound"],
            "max_velocity_ratio": pan["max_velocity_ratio"]},
    }
    for v in out.values():
        v["seeds"] = n_seeds
    out["all_pass"] = all(v["pass"] for v in out.values())
    return out


# ---------------------------------------------------------------------------------------------- main

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=None, help="seeds 0..N-1 per case [default: 5, 2 with --quick]")
    ap.add_argument("--quick", action="store_true", help="2 seeds and only one bundled mesh (smoke run)")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "robustness.json")
    args = ap.parse_args(argv)
    n_seeds = args.seeds if args.seeds is not None else (2 if args.quick else 5)
    seeds = list(range(n_seeds))
    t_start = time.perf_counter()
    cases: list[dict] = []
    log = lambda msg: print(f"[robustness] {msg}", file=sys.stderr, flush=True)  # noqa: E731

    with tempfile.TemporaryDirectory(prefix="emmd_robust_") as tmpname:
        tmp = Path(tmpname)
        # warm-up (not recorded as cases): loads/compiles the JIT caches so seed 0 is not penalized
        warm = {}
        for name, a in {"drone": ["wind_turbine", "--robot", "drone", "--horizon", "10", "--samples", "300"],
                        "point": ["--spec", str(MIX_SPEC), "--horizon", "10", "--samples", "300"],
                        "panda": ["--spec", str(PANDA_SPEC), "--robot", "panda", "--horizon", "10",
                                  "--samples", "300"]}.items():
            w = plan(a, tmp / f"warm_{name}.csv")
            warm[name] = {"exit_code": w["exit_code"], "wall_seconds": w["wall_seconds"]}

        meshes = {}
        for name, v in hard_meshes(tmp).items():
            meshes[name] = v
        meshes.update(bundled_meshes(QUICK_BUNDLED if args.quick else BUNDLED))
        for mesh, (inp, geom, _) in meshes.items():
            for s in seeds:
                rec = drone_run(mesh, inp, geom, s, tmp)
                log(f"drone {mesh} seed {s}: exit {rec['exit_code']} planner {rec['planner_feasible']} "
                    f"independent {rec['independent_feasible']} seen {rec['seen_area_share']} "
                    f"solve {rec['solve_seconds']}")
                cases.append(rec)

        Y, mix_info = mixture_target(MIX_FRESH, MIX_FRESH_SEED)
        kyy = _kmean(Y, Y, MIX_SIGMA)
        for s in seeds:
            rec = mixture_run(s, tmp, Y, kyy, (mix_info["lo"], mix_info["hi"]))
            log(f"mixture seed {s}: exit {rec['exit_code']} mmd2 {rec['independent_mmd2']} "
                f"solve {rec['solve_seconds']}")
            cases.append(rec)

        Vb, Fb, pose = panda_box()
        for s in seeds:
            rec = panda_run(s, tmp, (Vb, Fb))
            log(f"panda seed {s}: exit {rec['exit_code']} independent {rec['independent_feasible']} "
                f"solve {rec['solve_seconds']}")
            cases.append(rec)

    summary = {
        "drone": {m: drone_summary([c for c in cases if c["case"] == "drone" and c["mesh"] == m]) for m in meshes},
        "mixture": mixture_summary([c for c in cases if c["case"] == "mixture"]),
        "panda": panda_summary([c for c in cases if c["case"] == "panda"]),
    }
    payload = {
        "benchmark": "robustness",
        "machine": machine(),
        "settings": {
            "seeds": seeds, "quick": args.quick, "T": T, "cli": " ".join(emmd_exe()),
            "drone": {"meshes": {m: info for m, (_, _, info) in meshes.items()}, "hard_mesh_generator_seed": HARD_SEED,
                      "check_tol": 1e-3,
                      "bounds": "max_step_bound, max_turn_bound, clearance_bound from the plan JSON"},
            "mixture": {"spec": "examples/mixture_box.yaml", "samples": MIX_SAMPLES, "bandwidth": MIX_SIGMA,
                        "max_step": MIX_STEP, "fresh_samples": MIX_FRESH, "fresh_seed": MIX_FRESH_SEED,
                        "kernel": "exp(-|x-y|^2 / (2 * 0.05^2))", "target": mix_info, "mean_k_yy": kyy},
            "panda": {"spec": "examples/panda_box.yaml", "dt": PANDA_DT, "q_min": Q_MIN, "q_max": Q_MAX,
                      "v_max_rad_s": V_MAX, "object_pose": pose, "clearance_tol": 1e-3},
            "warmup": warm,
        },
        "cases": cases,
        "summary": summary,
        "total_wall_seconds": time.perf_counter() - t_start,
    }
    payload["targets"] = targets(summary, cases, n_seeds)
    text = json.dumps(clean(payload), indent=2, sort_keys=True, allow_nan=False)
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
