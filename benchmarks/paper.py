"""``make paper``: the paper's comparisons, rerun here, written to results/paper.md (+ figures).

Every method runs through ``emmd compare`` (same task, same metrics). Sections: the 2-D
mixture (E-MMD, FES, SMC, HEDAC), the uniform bunny (E-MMD vs TSP), the non-uniform bunny
(E-MMD vs Laplace-Beltrami), structures (E-MMD vs HEDAC), the horizon SMC and HEDAC need to
match E-MMD's MMD^2, and scaling of one objective evaluation in T and M.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from _common import ROOT, machine

OUT = ROOT / "results"


def run_compare(methods, horizon, preview=None, **kw):
    from emmd_cli.compare import compare
    from emmd_cli.planner import PlanRequest
    from emmd_cli.render import render_panels

    res = compare(PlanRequest(horizon=horizon, **kw), methods)
    paths, prob = res.pop("_paths"), res.pop("_problem")
    if preview:
        render_panels(prob.targets, prob.weights, paths, str(OUT / preview), mesh=prob.domain.mesh)
    return res


def table(res) -> list[str]:
    lines = ["| method | MMD² | coverage | length | spectral | seconds |", "|---|---|---|---|---|---|"]
    for name, m in res["methods"].items():
        if "skipped" in m:
            lines.append(f"| {name} | skipped: {m['skipped']} | | | | |")
            continue
        spec = "–" if m["spectral"] is None else f"{m['spectral']:.4g}"
        lines.append(f"| {name} | {m['mmd2']:.4g} | {m['coverage']:.3f} | {m['length']:.4g} | {spec} | {m['seconds']:.2f} |")
    return lines


def horizon_factor(spec: str, method: str, target: float, base: int, factors=(1, 2, 4, 8, 16)):
    """Smallest factor f such that ``method`` at horizon f * base reaches MMD^2 <= target (None if none)."""
    rows = []
    for f in factors:
        m = run_compare([method], base * f, spec=spec)["methods"][method]
        rows.append((f, m.get("mmd2")))
        if m.get("mmd2") is not None and m["mmd2"] <= target:
            return f, rows
    return None, rows


SCALING = ((100, 1000), (200, 1000), (400, 1000), (800, 1000), (1600, 1000),
           (200, 2000), (200, 4000), (200, 8000), (200, 16000))


def scaling() -> list[str]:
    """Time of one objective + gradient in T and M (3-D, unit cube, sigma 1: nothing skipped), and a figure."""
    from emmd_cli.objective import EMMD
    from emmd_cli.render import _pyplot

    rng = np.random.default_rng(0)
    lines = ["| T | M | ms per objective + gradient (3-D, no skipping) |", "|---|---|---|"]
    rows = []
    for T, M in SCALING:
        obj = EMMD(rng.random((M, 3)), np.full(M, 1 / M), 1.0)
        X = rng.random((T, 3))
        obj.value_grad(X)
        t0 = time.perf_counter()
        for _ in range(10):
            obj.value_grad(X)
        ms = (time.perf_counter() - t0) / 10 * 1e3
        rows.append((T, M, ms))
        lines.append(f"| {T} | {M} | {ms:.2f} |")
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    for ax, key, fixed, label in ((axes[0], 0, 1000, "horizon T (M = 1000)"), (axes[1], 1, 200, "samples M (T = 200)")):
        pts = [(r[key], r[2]) for r in rows if r[1 - key] == fixed]
        ax.loglog(*zip(*pts), "o-")
        ax.set_xlabel(label)
        ax.set_ylabel("ms per evaluation")
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(OUT / "scaling.png", dpi=100)
    plt.close(fig)
    return lines + ["", "![scaling](scaling.png)"]


def main() -> None:
    OUT.mkdir(exist_ok=True)
    ex = ROOT / "examples"
    md = ["# emmd: the paper's comparisons, rerun", "",
          f"Machine: {json.dumps(machine())}. Produced by `make paper` (`benchmarks/paper.py`); every number is "
          "from this run. MMD² is scored against 20,000 fresh samples of the domain with the task's bandwidth; "
          "coverage is the weighted share of those samples within one bandwidth of the path; spectral is the "
          "Fourier metric of SMC on boxes and the Laplace-Beltrami metric on meshes.", ""]
    mix = run_compare(["emmd", "fes", "smc", "hedac"], 100, preview="mixture2d.png", spec=str(ex / "mixture_box.yaml"))
    md += ["## 2-D Gaussian mixture, T = 100", "", *table(mix), "", "![paths](mixture2d.png)", ""]
    e = mix["methods"]["emmd"]["mmd2"]
    f = mix["methods"].get("fes", {}).get("mmd2")
    if f:
        md += [f"E-MMD's MMD² is {e / f:.2f} x FES's (FES uses the analytic density; E-MMD only samples).", ""]
    for method in ("smc", "hedac"):
        fac, rows = horizon_factor(str(ex / "mixture_box.yaml"), method, e, 100)
        md += [f"{method.upper()} horizon needed to reach E-MMD's MMD² {e:.4g} at T = 100: "
               + (f"**{fac}x**" if fac else "not reached by 16x") + " (MMD² by factor: "
               + ", ".join(f"{k}x: {v:.4g}" for k, v in rows if v is not None) + ").", ""]
    uni = run_compare(["emmd", "tsp", "hedac", "lb-spectral"], 200, preview="bunny_uniform.png",
                      input=str(ROOT / "sample_meshes" / "bunny.ply"))
    md += ["## Uniform bunny, T = 200 (E-MMD vs TSP, and every method that applies)", "", *table(uni), "",
           "![paths](bunny_uniform.png)", ""]
    best = min((m["mmd2"], n) for n, m in uni["methods"].items() if "mmd2" in m)
    e_cov, t_cov = uni["methods"]["emmd"]["coverage"], uni["methods"]["tsp@emmd-length"]["coverage"]
    md += [f"Lowest MMD²: **{best[1]}**. Coverage of E-MMD {e_cov:.3f} vs the TSP tour of the same length "
           f"{t_cov:.3f}.", ""]
    non = run_compare(["emmd", "lb-spectral"], 200, preview="bunny_nonuniform.png", spec=str(ex / "bunny_nonuniform.yaml"))
    md += ["## Non-uniform bunny, T = 200 (E-MMD vs Laplace-Beltrami)", "", *table(non), "",
           "![paths](bunny_nonuniform.png)", ""]
    for name in ("wind_turbine", "portal_frame", "truss_bridge"):
        res = run_compare(["emmd", "hedac"], 100, input=str(ROOT / "sample_meshes" / f"{name}.stl"))
        md += [f"## {name}, T = 100 (E-MMD vs HEDAC, point robot on the stand-off samples)", "", *table(res), ""]
    md += ["## Scaling of one objective evaluation", "", *scaling(), ""]
    md += ["## Where our numbers differ from the paper's", "",
           "- Our baselines are our own implementations on our own meshes and samplers, run on a 2-core shared "
           "machine; the paper's absolute seconds and coverages come from other code, meshes and sensor models.",
           "- The horizon SMC and HEDAC need to reach E-MMD's MMD² is measured above on the 2-D mixture; the paper "
           "reports about 8x. Our SMC and HEDAC move at the full step every time step, and our HEDAC blurs its "
           "target by one bandwidth, both of which help them; the factor also depends on the bandwidth used to score.",
           "- FES here optimizes its kernel L2 metric with our own AL-NCG solver and its gradient-norm bandwidth rule; "
           "its MMD² is scored with the task's bandwidth, not its own, which favours E-MMD (it optimizes exactly "
           "that metric).",
           "- Coverage here is a radius test around the path (point robots), not a camera model; the structures "
           "compare point-robot paths over the stand-off samples (the drone's camera results are in the README).",
           "- The dimension scaling figure is left out: the kernels work in 3-D (2-D domains are padded with z = 0).",
           ""]
    (OUT / "paper.md").write_text("\n".join(md) + "\n")
    print(f"wrote {OUT / 'paper.md'}")


if __name__ == "__main__":
    sys.exit(main())
