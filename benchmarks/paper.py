"""``make paper``: the paper's comparisons, rerun here, written to results/paper.md (+ figures, paper.json).

Every point-robot method runs through :func:`emmd_cli.cli.compare.compare` (same task, same scoring
samples, same metrics: MMD² at the task's bandwidth, coverage, length, the Fourier metric on boxes
or the Laplace-Beltrami metric on meshes, seconds with any set-up). Camera methods are scored by
one sensor model (:func:`emmd_cli.geometry.sensor.camera_metrics`, occlusion by ray casts, the unoccluded
share beside it). Sections: the 2-D mixture; the horizon SMC and HEDAC need (sigma and step fixed);
E-MMD vs FES per objective evaluation against horizon and dimension; planning in d dimensions; the
uniform bunny (E-MMD vs full, fair and cut TSP tours); the non-uniform bunny vs Laplace-Beltrami;
camera Table I (E-MMD drone vs camera HEDAC on the bundled structures); the Panda inspecting the
bunny (Fig. 1) and the box's faces of interest (Fig. 2); a drone around the submarine (Fig. 7); the occlusion and roll-invariance checks; where we differ from the paper.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from _common import ROOT, machine

OUT = ROOT / "results"
EX = ROOT / "examples"
MESHES = ROOT / "sample_meshes"
STRUCTURES = ("wind_turbine", "portal_frame", "truss_bridge")
REPEATS = 7  # timed repetitions of one objective evaluation (the median is reported)
RESULTS: dict = {}  # every number in the markdown, also written to paper.json


def header(command: str = "make paper", json_name: str = "paper") -> list[str]:
    def git(*args):
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()

    dirty = [line for line in git("status", "--porcelain").splitlines() if not line[3:].startswith("results/")]
    commit = git("rev-parse", "HEAD") + (" (with uncommitted changes)" if dirty else "")
    date = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    RESULTS["header"] = {"commit": commit, "date": date, "machine": machine()}
    return ["# emmd: the paper's comparisons, rerun", "",
            f"- Commit: `{commit}`", f"- Date: {date}", f"- Machine: `{json.dumps(machine())}`",
            f"- Produced by `{command}` (`benchmarks/paper.py`); every number below is written by that script "
            f"in this run (also in `results/{json_name}.json`).", "",
            "Scoring, the same for every method: **MMD²** against 20,000 fresh samples of the domain with the "
            "task's bandwidth; **coverage**, the weighted share of those samples within one bandwidth of the "
            "path; **spectral**, the Fourier metric of SMC on boxes and the Laplace-Beltrami metric on meshes "
            "(lower is better for both); **length** of the path; **seconds** of the method's own compute, "
            "including any tuning sweep, eigenbasis or factorization. Lower is better except coverage.", ""]


def run_compare(methods, horizon, preview=None, keep=False, **kw):
    """compare() on one task, as a dict (with ``keep``: the Comparison too, for rescoring its paths)."""
    from emmd_cli.cli.compare import compare
    from emmd_cli.planner import PlanRequest
    from emmd_cli.drawing.render import render_panels

    res = compare(PlanRequest(horizon=horizon, **kw), methods)
    if preview:
        prob = res.problem
        render_panels(prob.targets, prob.weights, res.paths, str(OUT / preview), mesh=prob.domain.mesh)
    return (res.as_dict(), res) if keep else res.as_dict()


SCALES = ("auto", "moments")  # each method's own length scale (E-MMD's auto rule, FES's rule), one shared


def both_scales(methods, horizon, spec: str) -> dict:
    """Each method planned (a) at its own length scale (E-MMD auto, FES its rule) and (b) at the moment-matched
    one shared by both (``--bandwidth moments``), every path scored at both scales: {"sigma": {scale: sigma},
    "runs": {method@scale: {"plans_at", "seconds", "mmd2": {scale: v}, "coverage": {scale: v}}}}."""
    from emmd_cli.cli.compare import build_task
    from emmd_cli.metrics import coverage, paths_mmd2
    from emmd_cli.objective import EMMD
    from emmd_cli.planner import PlanRequest

    sigma, runs, done = {}, {}, []
    for scale in SCALES:
        res, full = run_compare(methods, horizon, keep=True, spec=spec, bandwidth=None if scale == "auto" else scale)
        sigma[scale] = res["task"]["sigma"]
        done.append((scale, res, full))
    fresh, fresh_w = build_task(PlanRequest(horizon=horizon, spec=spec))[1:3]  # the scoring samples of both runs
    objs = {k: EMMD(fresh, fresh_w, v) for k, v in sigma.items()}
    for scale, res, full in done:
        for m in methods:
            paths = full.paths[m]
            plans_at = res["methods"][m].get("info", {}).get("bandwidth_s", sigma[scale])
            runs[f"{m}@{scale}"] = {"plans_at": float(plans_at), "seconds": res["methods"][m]["seconds"],
                                    "mmd2": {k: float(paths_mmd2(objs[k], paths)[0]) for k in sigma},
                                    "coverage": {k: coverage(fresh, fresh_w, paths, v) for k, v in sigma.items()}}
    return {"sigma": sigma, "runs": runs}


def scales_table(res: dict) -> list[str]:
    """Rows of :func:`both_scales`, with the best run per column."""
    sig = res["sigma"]
    cols = [(f"MMD² @ {k} ({sig[k]:.3g})", "mmd2", k, min) for k in SCALES] + \
           [(f"coverage @ {k}", "coverage", k, max) for k in SCALES]
    lines = ["| run (method@scale) | plans at | " + " | ".join(c[0] for c in cols) + " | seconds |",
             "|---|---|" + "---|" * len(cols) + "---|"]
    runs = res["runs"]
    for name, r in runs.items():
        lines.append(f"| {name} | {r['plans_at']:.3g} | " + " | ".join(
            f"{r[key][k]:.4g}" if key == "mmd2" else f"{r[key][k]:.3f}" for _, key, k, _ in cols)
            + f" | {r['seconds']:.2f} |")
    best = [f"{label} **{pick(runs, key=lambda n: runs[n][key][k])}**" for label, key, k, pick in cols]
    best.append(f"seconds **{min(runs, key=lambda n: runs[n]['seconds'])}**")
    return lines + ["", "Best per column: " + ", ".join(best) + "."]


def table(res) -> list[str]:
    lines = ["| method | MMD² | coverage | length | spectral | seconds |", "|---|---|---|---|---|---|"]
    for name, m in res["methods"].items():
        if "skipped" in m:
            lines.append(f"| {name} | skipped: {m['skipped']} | | | | |")
            continue
        spec = "–" if m["spectral"] is None else f"{m['spectral']:.4g}"
        lines.append(f"| {name} | {m['mmd2']:.4g} | {m['coverage']:.3f} | {m['length']:.4g} | {spec} | "
                     f"{m['seconds']:.2f} |")
    return lines


def winners(res) -> str:
    """Which method is best on each metric (a baseline's wins are stated too)."""
    ms = {n: m for n, m in res["methods"].items() if "skipped" not in m}
    best = {"MMD²": min(ms, key=lambda n: ms[n]["mmd2"]), "coverage": max(ms, key=lambda n: ms[n]["coverage"]),
            "seconds": min(ms, key=lambda n: ms[n]["seconds"])}
    spectral = {n: m["spectral"] for n, m in ms.items() if m["spectral"] is not None}
    if spectral:
        best["spectral"] = min(spectral, key=spectral.get)
    return "Best per metric: " + ", ".join(f"{k} **{v}**" for k, v in best.items()) + "."


def mixture() -> list[str]:
    spec = str(EX / "mixture_box.yaml")
    mix = run_compare(["emmd", "fes", "smc", "hedac", "tsp"], 100, preview="mixture2d.png", spec=spec)
    RESULTS["mixture"] = mix
    lines = ["## 2-D Gaussian mixture, T = 100", "", "Each method at its own length scale (E-MMD's auto rule; FES its "
             "own rule; every run scored at E-MMD's bandwidth):", "", *table(mix), "", winners(mix), "",
             "![paths](mixture2d.png)", ""]
    scales = both_scales(["emmd", "fes"], 100, spec)
    RESULTS["mixture_scales"] = scales
    lines += ["### E-MMD and FES at one length scale and at their own, scored at both", "",
              "`@auto`: each at its own scale (E-MMD auto, FES its rule); `@moments`: both at the moment-matched "
              "scale (`--bandwidth moments`). Every path is scored at both scales.", "", *scales_table(scales), ""]
    lines += horizon_section(spec, mix)
    return lines


HORIZON_TOLERANCE = 0.05  # the bisection stops when the bracket of the horizon is within 5 %


def horizon_section(spec: str, mix: dict) -> list[str]:
    """The horizon SMC and HEDAC need to reach E-MMD's MMD² at T = 100, with sigma and the step bound fixed:
    doubling (1x to 16x) brackets the crossing, then bisection on the horizon narrows it to 5 %."""
    task = mix["task"]
    target = mix["methods"]["emmd"]["mmd2"]
    lines = [f"### The horizon SMC and HEDAC need (sigma {task['sigma']:.4g} and step bound {task['step']:.4g} "
             "fixed at every horizon, every run scored with that one kernel)", "",
             "| method | 1x | 2x | 4x | 8x | 16x | factor to reach E-MMD's MMD² at T = 100 (bisection, 5 %) |",
             "|---|---|---|---|---|---|---|"]
    RESULTS["horizon_factor"] = {}
    for method in ("smc", "hedac"):
        def mmd2(T: int) -> float:
            m = run_compare([method], T, spec=spec, bandwidth=task["sigma"], max_step=task["step"])
            return m["methods"][method]["mmd2"]

        rows, factor, probes = [], None, {}
        for f in (1, 2, 4, 8, 16):
            rows.append(mmd2(100 * f))
            if rows[-1] <= target:
                lo, hi = (50 * f, 100 * f) if f > 1 else (100, 100)
                while hi - lo > HORIZON_TOLERANCE * hi:  # invariant: mmd2(hi) <= target < mmd2(lo)
                    mid = (lo + hi) // 2
                    probes[mid] = mmd2(mid)
                    lo, hi = (lo, mid) if probes[mid] <= target else (mid, hi)
                factor = hi / 100
                break
        RESULTS["horizon_factor"][method] = {"mmd2_by_factor": rows, "factor": factor, "target": target,
                                             "bisection": {str(k): v for k, v in sorted(probes.items())}}
        cells = [f"{v:.4g}" for v in rows] + ["–"] * (5 - len(rows))
        lines.append(f"| {method} | " + " | ".join(cells) + f" | {f'**{factor:.2f}x**' if factor else 'not by 16x'} |")
    return lines + ["", f"E-MMD's MMD² at T = 100: {target:.4g}. The factor is the shortest horizon of the bisection "
                    "that reached it (MMD² is not monotone in the horizon, so this is one crossing, not the first).", ""]


def two_panels(name: str, panels) -> None:
    """results/NAME: two panels side by side, each (xlabel, ylabel, axes scale, {method: (x, y)})."""
    from emmd_cli.drawing.render import _pyplot

    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    for ax, (xlabel, ylabel, scale, curves) in zip(axes, panels):
        for method, (x, y) in curves.items():
            getattr(ax, scale)(x, y, "o-", label={"emmd": "E-MMD", "fes": "FES"}.get(method, method))
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / name, dpi=100)
    plt.close(fig)


def per_evaluation() -> list[str]:
    """One objective + gradient of E-MMD and of FES's kernel metric, both through the same Numba kernels
    (FES's dense NumPy oracle timed too), against T and d."""
    from emmd_cli.baselines import Gaussian
    from emmd_cli.baselines.fes import FESObjective, metric_value_grad
    from emmd_cli.objective import EMMD

    M = 2000
    def timed(fn):
        fn()
        times = []
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return float(np.median(times)) * 1e3

    rows = []
    for T, d in [(T, 2) for T in (50, 100, 200, 400, 800)] + [(200, d) for d in (3, 5, 10, 20, 50, 100)]:
        rng = np.random.default_rng(0)
        comps = (Gaussian(np.full(d, 0.5), 0.15, 1.0),)
        Y = np.clip(0.5 + 0.15 * rng.standard_normal((M, d)), 0, 1)
        X = rng.random((T, d))
        sigma = 0.15 * np.sqrt(d)  # a bandwidth that grows like the distances in d dimensions
        obj, fes = EMMD(Y, np.full(M, 1 / M), sigma), FESObjective(comps, sigma, d)
        rows.append({"T": T, "d": d, "emmd_ms": timed(lambda: obj.value_grad(X)),
                     "fes_ms": timed(lambda: fes.value_grad(X)),
                     "fes_numpy_ms": timed(lambda: metric_value_grad(X, comps, sigma))})
    RESULTS["per_evaluation"] = rows
    lines = [f"## One objective + gradient: E-MMD (M = {M} samples) vs FES (analytic density)", "",
             "| T | d | E-MMD ms | FES ms | E-MMD / FES | FES, dense NumPy ms |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['T']} | {r['d']} | {r['emmd_ms']:.3f} | {r['fes_ms']:.3f} | {r['emmd_ms'] / r['fes_ms']:.2f} | "
              f"{r['fes_numpy_ms']:.3f} |" for r in rows]
    panels = []
    for key, sel, label in (("T", lambda r: r["d"] == 2, "horizon T (d = 2)"),
                            ("d", lambda r: r["T"] == 200, "dimension d (T = 200)")):
        pts = [r for r in rows if sel(r)]
        panels.append((label, "ms per objective + gradient", "loglog",
                       {m: ([r[key] for r in pts], [r[f"{m}_ms"] for r in pts]) for m in ("emmd", "fes")}))
    two_panels("per_evaluation.png", panels)
    return lines + ["", "Both objectives run the same Numba self term over the T points (cell lists in 2-D and 3-D); "
                    "E-MMD adds its cross term with the M samples, FES its analytic density at the T points "
                    "(vectorized NumPy), so the ratio compares the methods, not languages. The last column is "
                    "FES's dense NumPy metric, its test oracle. ![per evaluation](per_evaluation.png)", ""]


def dimensions() -> list[str]:
    """Planning in d-dimensional boxes (Fig. 9 right): E-MMD vs FES at their own and at one shared length
    scale, MMD² and coverage at both, and seconds."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for d in (2, 5, 10, 20, 50):
            spec = Path(tmp) / f"box{d}.yaml"
            c1, c2 = [0.3] * d, [0.7] * d
            spec.write_text(f"domain:\n  box: {{lo: {[0] * d}, hi: {[1] * d}}}\nutility:\n"
                            f"  - {{type: gaussian, center: {c1}, sigma: 0.15, weight: 1.0}}\n"
                            f"  - {{type: gaussian, center: {c2}, sigma: 0.15, weight: 1.0}}\n"
                            "sampling: {count: 4000}\n")
            rows.append({"d": d, **both_scales(["emmd", "fes"], 100, str(spec))})
    RESULTS["dimensions"] = rows
    lines = ["## Planning in d dimensions (two Gaussians in the unit box, T = 100, 4,000 samples)", "",
             "`@auto`: each method at its own length scale; `@moments`: both at the moment-matched one. MMD² and "
             "coverage of every run at both scales.", ""]
    for r in rows:
        lines += [f"### d = {r['d']}", "", *scales_table(r), ""]
    two_panels("dimensions.png", [
        ("dimension d", label, "semilogy",
         {run: ([r["d"] for r in rows], [r["runs"][run][key]["moments"] if key != "seconds" else r["runs"][run][key]
                                          for r in rows]) for run in rows[0]["runs"]})
        for key, label in (("mmd2", "MMD² (moment-matched bandwidth)"), ("seconds", "seconds"))])
    return lines + ["![dimensions](dimensions.png)", ""]


def bunnies() -> list[str]:
    uni = run_compare(["emmd", "tsp", "hedac", "lb-spectral", "smc"], 200, preview="bunny_uniform.png",
                      input=str(MESHES / "bunny.ply"))
    RESULTS["bunny_uniform"] = uni
    m = uni["methods"]
    spread = m["tsp-spread@emmd-length"]
    lines = ["## Uniform bunny, T = 200 (E-MMD vs TSP tours, and every method that applies)", "", *table(uni), "",
             winners(uni), "",
             f"At E-MMD's length ({m['emmd']['length']:.4g}): the fair tour (`tsp-spread`, a whole tour through "
             f"{spread['info']['n']} spread samples, found by bisection in {spread['info']['tours']} tours) covers "
             f"{spread['coverage']:.3f} with MMD² {spread['mmd2']:.4g}; the full tour cut short (`tsp-cut`) covers "
             f"{m['tsp-cut@emmd-length']['coverage']:.3f} with MMD² {m['tsp-cut@emmd-length']['mmd2']:.4g}; E-MMD "
             f"covers {m['emmd']['coverage']:.3f} with MMD² {m['emmd']['mmd2']:.4g}. The full tour is "
             f"{m['tsp']['length'] / m['emmd']['length']:.2f} x as long.", "", "![paths](bunny_uniform.png)", ""]
    non = run_compare(["emmd", "lb-spectral", "tsp"], 200, preview="bunny_nonuniform.png",
                      spec=str(EX / "bunny_nonuniform.yaml"))
    RESULTS["bunny_nonuniform"] = non
    lines += ["## Non-uniform bunny, T = 200 (E-MMD vs Laplace-Beltrami)", "", *table(non), "", winners(non), "",
              "![paths](bunny_nonuniform.png)", ""]
    return lines


def panda_bunny(seeds=(0, 1, 2)) -> list[str]:
    """Fig. 1: the Panda's wrist camera inspecting the bunny (examples/panda_bunny.yaml), over seeds."""
    emmd = str(Path(sys.executable).parent / "emmd")
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            extra = ["--preview", str(OUT / "panda_bunny.png")] if seed == seeds[0] else []
            res = subprocess.run([emmd, "plan", "--spec", str(EX / "panda_bunny.yaml"), "--robot", "panda", "--seed",
                                  str(seed), "-o", str(Path(tmp) / "arm.npz"), "--json", "-q", *extra],
                                 capture_output=True, text=True)
            m = json.loads(res.stdout)
            runs.append({"seed": seed, "exit": res.returncode, **{k: m[k] for k in (
                "feasible", "seen_area_share", "seen_area_share_unoccluded", "mmd2", "solve_seconds", "min_clearance",
                "clearance_bound")}})
    RESULTS["panda_bunny"] = runs
    seen = [r["seen_area_share"] for r in runs]
    lines = ["## The Panda inspecting the bunny (Fig. 1; `examples/panda_bunny.yaml`, T = 100)", "",
             "| seed | feasible | seen | seen, no occlusion | MMD² | min clearance / bound | solve s |",
             "|---|---|---|---|---|---|---|"]
    lines += [f"| {r['seed']} | {'yes' if r['feasible'] else 'no'} | {r['seen_area_share']:.3f} | "
              f"{r['seen_area_share_unoccluded']:.3f} | {r['mmd2']:.4g} | {r['min_clearance']:.4g} / "
              f"{r['clearance_bound']:.4g} | {r['solve_seconds']:.1f} |" for r in runs]
    return lines + ["", f"Seen share over {len(runs)} seeds: median {np.median(seen):.3f}, from {min(seen):.3f} to "
                    f"{max(seen):.3f}. ![panda](panda_bunny.png)", ""]


def _cli_runs(args: list[str], seeds, preview: str, keys: tuple[str, ...], out: str = "plan.csv") -> list[dict]:
    """``emmd plan ARGS --seed S --json`` for each seed (a preview of the first), the metrics ``keys`` of each."""
    emmd = str(Path(sys.executable).parent / "emmd")
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            extra = ["--preview", str(OUT / preview)] if seed == seeds[0] else []
            res = subprocess.run([emmd, "plan", *args, "--seed", str(seed), "-o", str(Path(tmp) / out), "--json", "-q",
                                  *extra], capture_output=True, text=True)
            m = json.loads(res.stdout)
            runs.append({"seed": seed, "exit": res.returncode, **{k: m[k] for k in keys}})
    return runs


def _spread(runs: list[dict], key: str) -> str:
    v = [r[key] for r in runs]
    return f"median {np.median(v):.3f}, from {min(v):.3f} to {max(v):.3f}"


def panda_box(seeds=(0, 1, 2)) -> list[str]:
    """Fig. 2: the Panda's wrist camera on the paper's 0.25 m box, two faces of interest (examples/panda_box.yaml)."""
    keys = ("feasible", "seen_share_of_interest", "seen_share_elsewhere", "seen_area_share_unoccluded", "mmd2",
            "joint_limit_margin", "max_velocity_ratio", "min_clearance", "clearance_bound", "solve_seconds")
    runs = _cli_runs(["--spec", str(EX / "panda_box.yaml"), "--robot", "panda"], seeds, "panda_box.png", keys,
                     "arm.npz")
    RESULTS["panda_box"] = runs
    lines = ["## The Panda on the 0.25 m box (Fig. 2; `examples/panda_box.yaml`, T = 100, two faces of interest)", "",
             "The top and the face toward the robot carry the utility (cones of half-angle 0.3 rad about their "
             "normals, weight 1 each, 0.05 elsewhere); seen shares are of those faces' area and of the rest, "
             "with occlusion.", "",
             "| seed | exit | feasible | seen, faces of interest | seen, elsewhere | seen, all, no occlusion | MMD² | "
             "joint-limit margin (rad) | velocity / limit | min clearance / bound (m) | solve s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r['seed']} | {r['exit']} | {'yes' if r['feasible'] else 'no'} | {r['seen_share_of_interest']:.3f} | "
              f"{r['seen_share_elsewhere']:.3f} | {r['seen_area_share_unoccluded']:.3f} | {r['mmd2']:.4g} | "
              f"{r['joint_limit_margin']:.3g} | {r['max_velocity_ratio']:.4f} | {r['min_clearance']:.4g} / "
              f"{r['clearance_bound']:.4g} | {r['solve_seconds']:.1f} |" for r in runs]
    return lines + ["", f"Faces of interest seen over {len(runs)} seeds: {_spread(runs, 'seen_share_of_interest')}. "
                    "![panda on the box](panda_box.png)", ""]


def submarine_drone(seeds=(0, 1, 2)) -> list[str]:
    """Fig. 7: the drone around the bundled submarine (uniform utility, T = 100, pose kernel)."""
    keys = ("feasible", "seen_area_share", "seen_area_share_unoccluded", "seen_utility_share", "mmd2", "length",
            "max_step", "max_step_bound", "min_clearance", "clearance_bound", "solve_seconds", "stop_reason")
    runs = _cli_runs([str(MESHES / "submarine.stl"), "--robot", "drone", "--horizon", "100"], seeds,
                     "submarine_drone.png", keys)
    RESULTS["submarine_drone"] = runs
    lines = ["## A drone around the submarine (Fig. 7; `sample_meshes/submarine.stl`, T = 100, default bounds)", "",
             "Our submarine is a procedural hull (`sample_meshes/make_structures.py`), not the paper's model, and "
             "this machine is not the paper's: its seconds compare with nothing in the paper.", "",
             "| seed | exit | feasible | seen | seen, no occlusion | MMD² | length | max step / bound | "
             "min clearance / bound | stop | solve s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r['seed']} | {r['exit']} | {'yes' if r['feasible'] else 'no'} | {r['seen_area_share']:.3f} | "
              f"{r['seen_area_share_unoccluded']:.3f} | {r['mmd2']:.4g} | {r['length']:.4g} | "
              f"{r['max_step']:.4g} / {r['max_step_bound']:.4g} | {r['min_clearance']:.4g} / "
              f"{r['clearance_bound']:.4g} | {r['stop_reason']} | {r['solve_seconds']:.1f} |" for r in runs]
    return lines + ["", f"Seen share over {len(runs)} seeds: {_spread(runs, 'seen_area_share')}. "
                    "![drone around the submarine](submarine_drone.png)", ""]


def camera_table() -> list[str]:
    """Table I: the E-MMD drone vs camera HEDAC on the bundled structures, one sensor model (occluded)."""
    lines = ["## Camera Table I: E-MMD drone vs camera HEDAC (T = 100, `emmd compare --robot drone`)", "",
             "Both carry the same camera (range 2 x stand-off, half field of view 0.6 rad, incidence up to 1.3 rad); "
             "seen shares are of surface area, with occlusion by the structure (ray casts) and without; MMD² is "
             "the pose kernel's at the task's bandwidth; feasible is the drone's exact verdict (step, turn, "
             "clearance along segments) applied to both.", "",
             "| structure | method | seen | seen, no occlusion | seen utility | MMD² | length | feasible | seconds |",
             "|---|---|---|---|---|---|---|---|---|"]
    RESULTS["camera_table"] = {}
    for name in STRUCTURES:
        res = run_compare(["emmd", "hedac-camera"], 100, input=str(MESHES / f"{name}.stl"), robot="drone")
        RESULTS["camera_table"][name] = res
        for method, m in res["methods"].items():
            lines.append(f"| {name} | {method} | {m['seen_area_share']:.3f} | {m['seen_area_share_unoccluded']:.3f} | "
                         f"{m['seen_utility_share']:.3f} | {m['mmd2']:.4g} | {m['length']:.4g} | "
                         f"{'yes' if m['feasible'] else 'no'} | {m['seconds']:.1f} |")
    return lines + [""]


def occlusion_check() -> list[str]:
    """A plate 1 above another, a camera 3 above both looking down: what each plate shows, with and without
    occlusion (the scene of tests/test_visibility.py), and the share of each structure the drone loses to it."""
    from emmd_cli.geometry.sensor import camera_visibility

    def plate(z):
        return np.array([[-1, -1, z], [1, -1, z], [1, 1, z], [-1, 1, z]], float), np.array([[0, 1, 2], [0, 2, 3]])

    (V0, F0), (V1, F1) = plate(0.0), plate(1.0)
    g = np.linspace(-0.8, 0.8, 5)
    far = np.array([[x, y, 0.0] for x in g for y in g])
    S = np.vstack([far, far + [0, 0, 1.0]])
    N = np.tile([0.0, 0.0, 1.0], (len(S), 1))
    free, seen = camera_visibility(S, N, np.array([[0, 0, 3.0]]), np.array([[0, 0, -1.0]]), max_range=10.0,
                                   half_fov=1.0, max_incidence=1.3, mesh=(np.vstack([V0, V1]), np.vstack([F0, F1 + 4])))
    n = len(far)
    res = {"far_seen_unoccluded": float(free[:n].mean()), "far_seen": float(seen[:n].mean()),
           "near_seen": float(seen[n:].mean())}
    RESULTS["occlusion"] = res
    return ["## Occlusion: one plate hiding another", "",
            "Two 2 x 2 plates 1 apart, 25 samples on each, a camera 3 above looking down (range 10, half field of "
            f"view 1 rad): the far plate's seen share is {res['far_seen']:.2f} with occlusion and "
            f"{res['far_seen_unoccluded']:.2f} without; the near plate's {res['near_seen']:.2f}. "
            "(`tests/test_visibility.py`: the same scene for both ray engines, and a brute-force segment-triangle "
            "check over every triangle.)", ""]


def roll_check() -> list[str]:
    """Rolling every pose about its own optical axis: E-MMD (SE(3) kernel) unchanged when the roll is free."""
    from emmd_cli.geometry import lie
    from emmd_cli.objective import SE3EMMD

    rng = np.random.default_rng(5)

    def poses(n):
        return rng.normal(size=(n, 3)), lie.so3_exp(rng.normal(size=(n, 3)))

    def rolled(R):
        return np.einsum("nij,njk->nik", R, lie.so3_exp(np.outer(rng.uniform(-np.pi, np.pi, len(R)), [0, 0, 1])))

    P, R = poses(50)
    W, RW = poses(400)
    p = np.full(400, 1 / 400)
    R2, RW2 = rolled(R), rolled(RW)
    change = {}
    for label, roll in (("free (sigma_roll None)", None), ("sigma_roll 0.7 rad", 0.7)):
        e = SE3EMMD(W, RW, p, 1.0, 0.8, roll).mmd2(P, R)
        e2 = SE3EMMD(W, RW2, p, 1.0, 0.8, roll).mmd2(P, R2)
        change[label] = abs(e2 - e) / abs(e)
    RESULTS["roll_invariance"] = change
    return ["## SE(3) kernel: the roll about the optical axis", "",
            "50 trajectory poses and 400 target poses, each rolled about its own z axis by a random angle; "
            "relative change of MMD²: " + "; ".join(f"{k}: {v:.2g}" for k, v in change.items()) + ". "
            "(`tests/test_se3_kernel.py` checks every kernel value and gradient to 1e-12.)", ""]


def main() -> None:
    """Every section into results/paper.md; ``--sections a,b NAME``: only those, into results/NAME.md (and .json)."""
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sections", default=None, help="comma-separated section functions (default: all)")
    ap.add_argument("name", nargs="?", default="paper", help="output name in results/ (with --sections)")
    args = ap.parse_args()
    chosen = SECTIONS if args.sections is None else [globals()[n] for n in args.sections.split(",")]
    OUT.mkdir(exist_ok=True)
    md = header() if args.sections is None else header(
        f"python benchmarks/paper.py --sections {args.sections} {args.name}", args.name)
    for section in chosen:
        t0 = time.perf_counter()
        md += section()
        print(f"{section.__name__}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    if args.sections is None:
        md += differences()
    (OUT / f"{args.name}.md").write_text("\n".join(md) + "\n")
    (OUT / f"{args.name}.json").write_text(json.dumps(RESULTS, indent=1, default=float) + "\n")
    print(f"wrote {OUT / (args.name + '.md')}")


def differences() -> list[str]:
    """Where these experiments differ from the paper's (numbers from this run's RESULTS)."""
    lines = ["## Where we differ from the paper", ""]
    say = lines.append
    say("- **Implementations.** Every baseline is our implementation, on our meshes and samplers, on a 2-core "
        "shared CPU; the paper's seconds come from JAX code on other hardware. The authors' JAX E-MMD is not "
        "run here (no network to fetch it, no GPU): these tables compare methods, not implementations of E-MMD.")
    hf = RESULTS.get("horizon_factor", {})
    if hf:
        say("- **Horizon factor.** With sigma and the step bound fixed at every horizon (one kernel scores all), "
            + "; ".join(f"{m.upper()} needs {'%.2fx' % v['factor'] if v['factor'] else 'more than 16x'}" for m, v in hf.items())
            + " the horizon to reach E-MMD's MMD² at T = 100; the paper reports about 8x. Our SMC and HEDAC move at "
            "the full step bound every step, and HEDAC is tuned per task (its sweep is in its seconds).")
    pe = RESULTS.get("per_evaluation", [])
    if pe:
        r = next(r for r in pe if r["T"] == 200 and r["d"] == 2)
        say(f"- **Cost per evaluation.** The paper puts E-MMD at about 2x FES per evaluation. Here, at T = 200 in 2-D, "
            f"E-MMD with 2,000 samples takes {r['emmd_ms']:.3g} ms and FES {r['fes_ms']:.3g} ms "
            f"({r['emmd_ms'] / r['fes_ms']:.2g}x): FES evaluates an analytic density at T points where E-MMD sums "
            "over T x M sample pairs; both run the same Numba self term.")
    say("- **FES** is its kernel L2 metric with the analytic density and its own bandwidth rule, optimized by our "
        "AL-NCG loop (the paper's FES uses its own solver). Its MMD² is scored at the task's bandwidth, the metric "
        "E-MMD optimizes; the Fourier metric and coverage are scored too, where it can win.")
    say("- **HEDAC** follows Ivić, Crnković & Mezić (2017) with one agent; its target is the weighted samples "
        "spread by its footprint (the paper is given a density), and the tuning sweep is ours. On meshes the "
        "point-robot table uses a surface walker. **hedac-camera** follows the UAV method of Ivić et al. (2023) "
        "in the 3-D free space, but its coverage is what the drone's camera sees of the surface (the paper's is "
        "a volume footprint), its view rule is ours, and it flies one UAV.")
    say("- **TSP**: `fast-tsp`'s heuristic on at most 2,000 weighted samples; the fair tour of E-MMD's length "
        "(k-means-spread samples, their number by bisection) is our construction.")
    say("- **Laplace-Beltrami**: `robust-laplacian` cotangent Laplacian, its lowest eigenpairs, optimized by our "
        "AL-NCG with a smooth interpolation of the eigenfunctions; its seconds include the eigenbasis.")
    say("- **Structures** (wind turbine, portal frame, truss bridge) are procedural meshes of our own "
        "(`sample_meshes/make_structures.py`), not the paper's models, with our sensor model (range 2 x "
        "stand-off, half field of view 0.6 rad, incidence up to 1.3 rad, occlusion by ray casts): Table I's "
        "numbers are not comparable with the paper's, only the two methods with each other.")
    say("- **Dimension scaling**: our protocol (two Gaussians in the unit box, T = 100, 4,000 samples, each method "
        "at its own length scale and both at the moment-matched one); the paper's Fig. 9 set-up may differ in "
        "horizon, samples and targets.")
    say("- **One length scale.** `--bandwidth moments` is our moment-matched rule: the Gaussian with the utility's "
        "first two moments, and the kernel width that minimizes the AMISE of a kernel estimate from the N "
        "trajectory points (Silverman's form). Sun et al.'s own text was not available offline, so this is the "
        "standard moment-based rule, not a copy of theirs.")
    say("- **Panda**: our forward kinematics of the Franka Panda (checked against published reference poses), "
        "our placement of the bunny (`examples/panda_bunny.yaml`); the spread over seeds is reported, not the best.")
    say("- **SE(3) kernel**: with the roll free we use the RBF on positions times exp(-(1 - z_a.z_b)/sigma_r²) "
        "on the optical axes, exactly roll-invariant; the paper's log-map kernel depends on the roll through "
        "V(phi)^-1 even when the roll weight is zero.")
    return lines + [""]


SECTIONS = [mixture, per_evaluation, dimensions, bunnies, camera_table, panda_bunny, panda_box, submarine_drone,
            occlusion_check, roll_check]


if __name__ == "__main__":
    sys.exit(main())
