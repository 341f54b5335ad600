"""Issue 23 (online): resuming from what was flown, on the bundled bunny, in one run.

    python benchmarks/online.py [--seeds 3]

Per seed, through the command line with the defaults (point robot, 2,000 samples, automatic bandwidth):

- ``first``: a T=100 plan (seed s);
- ``resumed``: ``--flown first.csv --horizon 100``, 100 new steps after the flown ones, the flown states
  fixed history in the time average;
- ``single``: one T=200 plan (seed s);
- ``joined``: ``first`` followed by an independent T=100 plan (seed s + 100).

All 200-step trajectories are scored by ``emmd evaluate`` against one dense reference, 50,000 samples of the
bunny drawn with a seed no plan uses (999), with one bandwidth, the automatic one for 200 points (the
``single`` plan's), so the MMD^2 values compare and estimate the distance to the surface's own measure (scored
against a plan's own 2,000 samples, a plan is rewarded for fitting them; against one seed's, that seed's plans
are). Reported: the medians and the ratios resumed / single and resumed / joined (the issue asks at most 1.15
and 0.95).

Serve: ``emmd replan bunny --serve --window 50`` (2,000 samples) in a subprocess, MESSAGES messages through
its pipes, each executing the first EXECUTE states of the last window; the round trip of each message
(write to the answer read) is timed. Reported: the first's, the median of the others, how many windows were
infeasible.

Drift: ``examples/drifting_hotspot.yaml`` (a hot spot crossing the unit square in 400 s), the clairvoyant
``emmd plan`` (each step against the utility of its time) against ``emmd replan --simulate 400 --execute 10
--window 50``, both scored here in NumPy by the time-windowed MMD^2 (each 50 steps against the utility at
their middle time, the utility's formula on a 40 x 40 grid, the clairvoyant plan's bandwidth). Reported:
the ratio replanned / clairvoyant (the issue asks at most 1.25). Fleets: ``benchmarks/fleet.py``.

Reveal: ``examples/hidden_hotspot.yaml`` (a hot spot unknown until a state passes within 0.15 of it), from the
corner: the clairvoyant ``emmd plan`` (it knows the hot spot), ``emmd replan --simulate 300 --execute 10
--window 50`` (it learns of it when it passes), and the same loop blind (a radius no state reaches), all scored
here in NumPy against the true utility on a 50 x 50 grid with the clairvoyant plan's bandwidth; and the share of
steps within two sigmas of the hot spot (the utility's own share there is reported beside it). No target in the
issue: reported.

Drone resume: the same comparison for one drone on the bunny at half the length (a T=50 plan, then ``--robot drone
--flown`` it and plan 50 more, against one T=100 plan and against the T=50 plan joined to an independent one),
scored by ``emmd evaluate`` on 20,000 samples of seed 999 with the T=100 plan's bandwidth: the seen share with
occlusion of all 100 cameras, and the MMD^2. No target in the issue: reported.

Figure ``benchmarks/results/online.png``: coverage over time, the MMD^2 of the first t steps of each 200-step
trajectory of seed 0 against 5,000 of the dense samples (NumPy), the drift's windowed MMD^2 window by window,
and the serve loop's round trips.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import ROOT, emit, launcher, short_commit


def emmd(*args) -> dict:
    """Run emmd; its JSON (a plan left infeasible, exit 3, is recorded as such: its ``feasible`` is false)."""
    launch, env = launcher(ROOT)
    p = subprocess.run([*launch, *map(str, args)], capture_output=True, text=True, env=env)
    if p.returncode not in (0, 3):
        raise subprocess.CalledProcessError(p.returncode, p.args, p.stdout, p.stderr)
    return json.loads(p.stdout) if p.stdout.strip() else {}


def joined(a: Path, b: Path, out: Path) -> Path:
    out.write_text(a.read_text() + "".join(b.read_text().splitlines(True)[1:]))
    return out


MESSAGES, EXECUTE, WINDOW = 30, 10, 50
DRIFT = ROOT / "examples" / "drifting_hotspot.yaml"


def windowed(csv: Path, spec: dict, sigma: float, window: int = 50) -> list[tuple[float, float]]:
    """Each window of 50 steps: its middle time and its MMD^2 against the utility at that time, in plain NumPy on
    a 40 x 40 grid of the unit square (the utility's formula evaluated here, not by emmd)."""
    X = np.loadtxt(csv, delimiter=",", skiprows=1)
    t, P = X[:, 0], X[:, 1:3]
    g = (np.arange(40) + 0.5) / 40
    G = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    k = lambda A, B: np.exp(-0.5 * np.sum((A[:, None] - B[None]) ** 2, axis=2) / sigma ** 2)  # noqa: E731
    KGG = k(G, G)
    (flat, hot) = spec["utility"]
    path = np.asarray(hot["path"], float)
    values = []
    for a in range(0, len(P), window):
        Y = P[a:a + window]
        mid = 0.5 * (t[a] + t[min(len(t), a + window) - 1])
        s = min(hot["speed"] * mid, float(np.linalg.norm(path[1] - path[0])))
        c = path[0] + s * (path[1] - path[0]) / np.linalg.norm(path[1] - path[0])
        u = flat["weight"] + hot["weight"] * np.exp(-np.sum((G - c) ** 2, axis=1) / (2 * hot["sigma"] ** 2))
        p = u / u.sum()
        values.append((mid, float(k(Y, Y).mean() - 2.0 * (k(Y, G) @ p).mean() + p @ KGG @ p)))
    return values


def drift(seed: int, d: Path) -> dict:
    """The drifting hot spot: the clairvoyant plan against the replanned loop, by the independent windowed MMD^2."""
    import yaml

    spec = yaml.safe_load(DRIFT.read_text())
    clair, online = d / f"clair{seed}.csv", d / f"online{seed}.csv"
    m = emmd("plan", "--spec", DRIFT, "--seed", seed, "--json", "-q", "-o", clair)
    r = emmd("replan", "--spec", DRIFT, "--seed", seed, "--simulate", 400, "--execute", EXECUTE, "--window", WINDOW,
             "--json", "-o", online)
    sigma = m["bandwidth"]
    curves = {"clairvoyant": windowed(clair, spec, sigma), "replanned": windowed(online, spec, sigma)}
    w_clair, w_online = (float(np.mean([v for _, v in curves[key]])) for key in ("clairvoyant", "replanned"))
    return {"seed": seed, "bandwidth": sigma, "clairvoyant": w_clair, "replanned": w_online, "curves": curves,
            "ratio": w_online / w_clair, "clairvoyant_reported": m["mmd2_windowed"], "replan_all_feasible": r["all_feasible"],
            "replan_median_solve_ms": r["median_solve_ms"]}


HIDDEN = ROOT / "examples" / "hidden_hotspot.yaml"


def reveal(seed: int, d: Path) -> dict:
    """The hidden hot spot: clairvoyant, replanned (it learns), blind; MMD^2 against the true utility (NumPy)."""
    import yaml

    spec = yaml.safe_load(HIDDEN.read_text())
    background, hot = spec["utility"]
    blind_spec = d / "blind.yaml"
    blind_spec.write_text(HIDDEN.read_text().replace(f"reveal_radius: {hot['reveal_radius']}", "reveal_radius: 1e-9"))
    paths = {name: d / f"{name}{seed}.csv" for name in ("clairvoyant", "replanned", "blind")}
    m = emmd("plan", "--spec", HIDDEN, "--seed", seed, "--json", "-q", "-o", paths["clairvoyant"])
    loops = {name: emmd("replan", "--spec", source, "--seed", seed, "--simulate", spec["horizon"], "--execute", EXECUTE,
                        "--window", WINDOW, "--json", "-o", paths[name])
             for name, source in (("replanned", HIDDEN), ("blind", blind_spec))}
    sigma, c, s = m["bandwidth"], np.asarray(hot["center"]), hot["sigma"]
    g = (np.arange(50) + 0.5) / 50
    G = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    u = background["weight"] + hot["weight"] * np.exp(-np.sum((G - c) ** 2, axis=1) / (2 * s ** 2))
    p = u / u.sum()
    k = lambda A, B: np.exp(-0.5 * np.sum((A[:, None] - B[None]) ** 2, axis=2) / sigma ** 2)  # noqa: E731
    const = float(p @ k(G, G) @ p)
    out = {"seed": seed, "bandwidth": sigma, "utility_share_near": float(p[np.linalg.norm(G - c, axis=1) < 2 * s].sum()),
           "revealed": loops["replanned"]["revealed"], "blind_revealed": loops["blind"]["revealed"],
           "all_feasible": m["feasible"] and all(r["all_feasible"] for r in loops.values())}
    for name, path in paths.items():
        X = np.loadtxt(path, delimiter=",", skiprows=1)[:, 1:3]
        out[name] = {"mmd2": float(k(X, X).mean() - 2.0 * (k(X, G) @ p).mean() + const),
                     "share_near": float(np.mean(np.linalg.norm(X - c, axis=1) < 2 * s))}
    out["replanned_over_clairvoyant"] = out["replanned"]["mmd2"] / out["clairvoyant"]["mmd2"]
    out["blind_over_clairvoyant"] = out["blind"]["mmd2"] / out["clairvoyant"]["mmd2"]
    return out


def drone_resume(seed: int, d: Path) -> dict:
    """A drone's plan resumed (--flown) against one plan of the whole length and two joined plans."""
    f, r, s, o = (d / f"drone_{name}{seed}.csv" for name in ("first", "resumed", "single", "other"))
    base = ("bunny", "--robot", "drone", "--json", "-q")
    emmd("plan", *base, "-T", 50, "--seed", seed, "-o", f)
    m_res = emmd("plan", *base, "-T", 50, "--seed", seed, "--flown", f, "-o", r)
    m_single = emmd("plan", *base, "-T", 100, "--seed", seed, "-o", s)
    emmd("plan", *base, "-T", 50, "--seed", seed + 100, "-o", o)
    plans = {"resumed": joined(f, r, d / f"drone_fr{seed}.csv"), "single": s, "joined": joined(f, o, d / f"drone_fo{seed}.csv")}
    scores = {name: emmd("evaluate", path, "bunny", "--count", 20000, "--seed", 999, "--bandwidth",
                         m_single["bandwidth"], "--json") for name, path in plans.items()}
    out = {"seed": seed, "resumed_feasible": m_res["feasible"], "resumed_solve_seconds": m_res["solve_seconds"],
           **{name: {"seen_area_share": e["seen_area_share"], "mmd2": e["mmd2"]} for name, e in scores.items()}}
    for key in ("seen_area_share", "mmd2"):
        out[f"{key}_resumed_over_single"] = out["resumed"][key] / out["single"][key]
        out[f"{key}_resumed_over_joined"] = out["resumed"][key] / out["joined"][key]
    return out


def serve_times(seed: int) -> dict:
    """Round trips (ms) of the serve loop's messages, and its answers' feasibility."""
    launch, env = launcher(ROOT)
    p = subprocess.Popen([*launch, "replan", "bunny", "--serve", "--window", str(WINDOW), "--samples", "2000",
                          "--seed", str(seed)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    times, infeasible, executed = [], 0, []
    try:
        for _ in range(MESSAGES):
            t0 = time.perf_counter()
            p.stdin.write(json.dumps({"executed": executed}) + "\n")
            p.stdin.flush()
            answer = json.loads(p.stdout.readline())
            times.append(1e3 * (time.perf_counter() - t0))
            infeasible += not answer["feasible"]
            window = answer["window"]
            executed = window[1:EXECUTE + 1] if not executed and len(window) > WINDOW else window[:EXECUTE]
    finally:
        p.stdin.close()
        p.wait(timeout=60)
    return {"first_ms": times[0], "round_trips_ms": times, "median_ms_after_first": statistics.median(times[1:]), "infeasible": infeasible,
            "messages": MESSAGES, "exit": p.returncode, "last_mmd2": answer["mmd2"]}


def prefix_mmd2(csv: Path, G: np.ndarray, sigma: float) -> list[float]:
    """MMD^2 of the first t steps (t = 1 .. T) of a trajectory CSV against the reference points G (uniform
    weights), in NumPy."""
    Y = np.loadtxt(csv, delimiter=",", skiprows=1)[:, 1:4]
    k = lambda A, B: np.exp(-0.5 * np.sum((A[:, None] - B[None]) ** 2, axis=2) / sigma ** 2)  # noqa: E731
    const = float(np.mean([k(G[i:i + 500], G).mean() for i in range(0, len(G), 500)]))
    KYY, cross = k(Y, Y), k(Y, G).mean(axis=1)
    t = np.arange(1, len(Y) + 1)
    self_sums = np.array([KYY[:n, :n].sum() for n in t])
    return list(self_sums / t ** 2 - 2.0 * np.cumsum(cross) / t + const)


def figure(curves: dict, drift: dict, serve: dict, path: Path) -> None:
    """Coverage over time: the resume's prefix MMD^2, the drift's windowed MMD^2, the serve round trips."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(16, 4.5))
    ax = axes[0]
    for name, values in curves.items():
        ax.semilogy(np.arange(1, len(values) + 1), values, label=name)
    ax.axvline(100, color="0.6", lw=0.8, ls=":")
    ax.set(title="resume on the bunny (seed 0): MMD$^2$ of the first t steps", xlabel="step t", ylabel="MMD$^2$")
    ax = axes[1]
    for name, values in drift["curves"].items():
        ax.plot(*zip(*values), "o-", label=name)
    ax.set(title="drifting hot spot (seed 0): MMD$^2$ of each 50-step window", xlabel="time at the window's middle (s)",
           ylabel="windowed MMD$^2$")
    ax = axes[2]
    ax.plot(np.arange(1, len(serve["round_trips_ms"]) + 1), serve["round_trips_ms"], "o-", label="round trip")
    ax.axhline(50, color="r", lw=0.8, ls="--", label="50 ms")
    ax.set(title="emmd replan --serve (W = 50, 2,000 samples, seed 0)", xlabel="message", ylabel="ms", yscale="log")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    runs, curves = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        dense = d / "dense.csv"
        emmd("sample", "bunny", "--samples", 50000, "--seed", 999, "-o", dense)
        for seed in range(args.seeds):
            f, r, s, o = (d / f"{name}{seed}.csv" for name in ("first", "resumed", "single", "other"))
            emmd("plan", "bunny", "-T", 100, "--seed", seed, "-q", "-o", f)
            m_res = emmd("plan", "bunny", "-T", 100, "--seed", seed, "--flown", f, "--json", "-q", "-o", r)
            m_single = emmd("plan", "bunny", "-T", 200, "--seed", seed, "--json", "-q", "-o", s)
            emmd("plan", "bunny", "-T", 100, "--seed", seed + 100, "-q", "-o", o)
            bw = m_single["bandwidth"]
            plans = {"resumed": joined(f, r, d / f"fr{seed}.csv"), "single": s, "joined": joined(f, o, d / f"fo{seed}.csv")}
            score = {name: emmd("evaluate", path, "--samples", dense, "--bandwidth", bw, "--json")["mmd2"]
                     for name, path in plans.items()}
            if seed == 0:
                G = np.loadtxt(dense, delimiter=",", skiprows=1)[:5000, :3]
                curves = {name: prefix_mmd2(path, G, bw) for name, path in plans.items()}
            runs.append({"seed": seed, "bandwidth": bw, "mmd2": score, "resumed_feasible": m_res["feasible"],
                         "resumed_solve_seconds": m_res["solve_seconds"],
                         "ratio_single": score["resumed"] / score["single"],
                         "ratio_joined": score["resumed"] / score["joined"],
                         "single_over_joined": score["single"] / score["joined"]})
    summary = {key: statistics.median(r[key] for r in runs)
               for key in ("ratio_single", "ratio_joined", "single_over_joined")}
    summary["all_feasible"] = all(r["resumed_feasible"] for r in runs)
    with tempfile.TemporaryDirectory() as tmp:
        drifts = [drift(seed, Path(tmp)) for seed in range(args.seeds)]
    summary["drift_ratio"] = statistics.median(r["ratio"] for r in drifts)
    with tempfile.TemporaryDirectory() as tmp:
        reveals = [reveal(seed, Path(tmp)) for seed in range(args.seeds)]
    for key in ("replanned_over_clairvoyant", "blind_over_clairvoyant"):
        summary[f"reveal_{key}"] = statistics.median(r[key] for r in reveals)
    summary["reveal_all_feasible"] = all(r["all_feasible"] for r in reveals)
    with tempfile.TemporaryDirectory() as tmp:
        drones = [drone_resume(seed, Path(tmp)) for seed in range(args.seeds)]
    for key in ("seen_area_share", "mmd2"):
        for other in ("single", "joined"):
            name = f"{key}_resumed_over_{other}"
            summary[f"drone_{name}"] = statistics.median(r[name] for r in drones)
    summary["drone_resumed_all_feasible"] = all(r["resumed_feasible"] for r in drones)
    serve = [serve_times(seed) for seed in range(args.seeds)]
    summary["serve_median_ms_after_first"] = statistics.median(s["median_ms_after_first"] for s in serve)
    summary["serve_infeasible_windows"] = sum(s["infeasible"] for s in serve)
    figure(curves, drifts[0], serve[0], ROOT / "benchmarks" / "results" / "online.png")
    emit("online", {"commit": short_commit(), "settings": vars(args), "summary": summary, "runs": runs,
                    "serve": serve, "drift": drifts, "reveal": reveals, "drone_resume": drones})


if __name__ == "__main__":
    main()
