"""The problem zoo: generated planning problems, each with a witness that a feasible plan exists, run through
the command line as a user would, and judged by checkers that share no code with the planner.

Problems come from the generators ``zoo_plane.py`` (point robots among walls, mazes, corridors and zones, with
every dynamics) and ``zoo_structures.py`` (drones, multirotors, fleets and the Panda around random structures);
both build every problem from fixed seeds, with its witness certified by their own independent checker.

Per problem and plan seed this script records: the exit code (a problem infeasible by construction must exit 2
up front, its message naming the reason), the independent checker's verdict of the plan, the solve time, the
stop reason, the solver's stall flags and trace (``--json``'s ``solver_trace``: stalls, feasibility phases, NCG
iterations at the penalty cap), and the score of the plan (its ``--json``) and of the witness (``emmd evaluate``
with the same samples and bandwidth): the seen area share with occlusion for camera robots, MMD^2 for point
robots. It
prints one summary row per class on stderr and writes everything as JSON (``benchmarks/results/zoo.json``, or
``--out``).

    python benchmarks/zoo.py                      # every problem (about an hour on 2 cores)
    python benchmarks/zoo.py --slice 20           # 20 problems spread over the classes (make test-heavy)
    python benchmarks/zoo.py --match drone-plates --seeds 0,1
    python benchmarks/zoo.py --holdout 1 --out h1.json  # a hold-out set: the same generators, fresh draws

Targets (issue 33) are evaluated by :func:`targets` from the records and reported beside the summary.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, machine, short_commit  # noqa: E402
import independent_check  # noqa: E402
import zoo_plane  # noqa: E402
import zoo_structures  # noqa: E402

EMMD = str(Path(sys.executable).with_name("emmd"))
FAMILIES = {"plane": zoo_plane, "structure": zoo_structures}
TIMEOUT = 600.0  # seconds per plan: a run beyond it is recorded as a timeout
CAMERA_ROBOTS = ("drone", "multirotor", "panda")


def all_problems(draw: int = 0) -> list:
    """Every problem of every family, in a stable order: (family module, problem); ``draw`` > 0: the hold-out
    set of that number (fresh draws of the same generators, for problems nobody tuned on)."""
    return [(module, p) for module in FAMILIES.values() for p in module.problems(draw=draw)]


def spread_slice(problems: list, count: int) -> list:
    """``count`` problems spread over the classes: round-robin over the classes, in their order."""
    by_class: dict[str, list] = {}
    for item in problems:
        by_class.setdefault(item[1].klass, []).append(item)
    out, k = [], 0
    while len(out) < count and any(k < len(v) for v in by_class.values()):
        out += [v[k] for v in by_class.values() if k < len(v)][:count - len(out)]
        k += 1
    return out


def _option(args: list, name: str) -> str | None:
    for i, a in enumerate(args):
        if a == name and i + 1 < len(args):
            return args[i + 1]
        if a.startswith(name + "="):
            return a.split("=", 1)[1]
    return None


def evaluate_args(problem, bandwidth: float | None, seed: int) -> list:
    """``emmd evaluate`` arguments that score a trajectory of ``problem`` on the samples its plan drew."""
    args = problem.args
    out = []
    positional = [a for a in args[:1] if not a.startswith("-")]
    mesh = positional[0] if positional else next((f for f in problem.files if f.startswith("structure.")), None)
    if mesh is not None:
        out.append(mesh)
    for name, as_name in (("--spec", "--spec"), ("--standoff", "--standoff"), ("--samples", "--count")):
        value = _option(args, name)
        if value is not None:
            out += [as_name, value]
    if bandwidth is not None:
        out += ["--bandwidth", repr(float(bandwidth))]
    return out + ["--seed", str(seed), "--json"]


def score(problem, folder: Path, trajectory: str, bandwidth: float | None, seed: int) -> float | None:
    """The seen area share (camera robots) or MMD^2 (point robots) of a trajectory CSV, by ``emmd evaluate``."""
    r = subprocess.run([EMMD, "evaluate", trajectory, *evaluate_args(problem, bandwidth, seed)], cwd=folder,
                       capture_output=True, text=True, timeout=TIMEOUT)
    if r.returncode != 0:
        return None
    metrics = json.loads(r.stdout)
    return metrics.get("seen_area_share") if problem.robot in CAMERA_ROBOTS else metrics.get("mmd2")


def _trace_summary(js: dict) -> dict:
    rows = js.get("solver_trace", [])
    iterations = max(1, int(js.get("iterations", 0)))
    return {"rho_cap_share": sum(r["rho_cap_iterations"] for r in rows) / iterations,
            "longest_stall": max((r["longest_stall"] for r in rows), default=0),
            "longest_plateau": max((r.get("longest_plateau", 0) for r in rows), default=0),
            "stalls": sum(r["stalls"] for r in rows),
            "phases": sum(r["feasibility_phases"] for r in rows),
            "stalled_starts": sum(r["stop_reason"] == "stalled" for r in rows)}


def run_one(module, problem, seed: int, workdir: Path) -> dict:
    """Plan ``problem`` with ``seed`` in a fresh folder and judge it (see the module docstring)."""
    folder = problem.write(workdir / re.sub(r"[^A-Za-z0-9_.-]", "_", problem.name) / str(seed))
    rec = {"name": problem.name, "klass": problem.klass, "robot": problem.robot, "seed": seed,
           "expect": problem.expect, "tags": problem.tags}
    cmd = [EMMD, "plan", *problem.args, "--seed", str(seed), "-o", "plan.csv", "--json", "--quiet"]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        return {**rec, "exit": None, "wall_seconds": TIMEOUT, "error": "timeout"}
    rec.update(exit=r.returncode, wall_seconds=time.perf_counter() - t0)
    error = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ""
    if problem.expect == "infeasible":
        rec.update(error=error, refused=r.returncode == 2 and problem.reason.lower() in r.stderr.lower())
        return rec
    if r.returncode not in (0, 3):
        return {**rec, "error": error}
    js = json.loads(r.stdout)
    rec.update(feasible=bool(js["feasible"]), solve_seconds=float(js["solve_seconds"]), stop_reason=js["stop_reason"],
               iterations=int(js["iterations"]), stalled=bool(js.get("stalled")), restoration=js["restoration_rounds"],
               **_trace_summary(js))
    names, states = independent_check.read_plan_csv(folder / "plan.csv")
    verdict = module.check(problem, names, states)
    rec.update(certified=bool(verdict["feasible"]),
               independent_violations=[v["constraint"] for v in verdict["violations"][:5]])
    (folder / "witness.csv").write_text(problem.witness_csv())
    rec.update(score=js.get("seen_area_share") if problem.robot in CAMERA_ROBOTS else js.get("mmd2"),
               witness_score=score(problem, folder, "witness.csv", js.get("bandwidth"), seed))
    return rec


def _median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def summary(records: list) -> dict:
    """Per class: runs, exit 0 / certified / exit 3 counts, solve seconds (median, worst), the worst ratio of the
    worst to the best seed's score over each problem's seeds, score against the witness (median), rho-cap share
    (worst) and the longest stall."""
    out = {}
    for klass in sorted({r["klass"] for r in records}):
        rs = [r for r in records if r["klass"] == klass]
        row = {"runs": len(rs)}
        if rs[0]["expect"] == "infeasible":
            row["refused_up_front"] = sum(bool(r.get("refused")) for r in rs)
            out[klass] = row
            continue
        solved = [r for r in rs if r.get("exit") in (0, 3)]
        row.update(exit0=sum(r.get("exit") == 0 for r in rs), exit3=sum(r.get("exit") == 3 for r in rs),
                   certified=sum(bool(r.get("certified")) for r in rs),
                   certified_exit0=sum(r.get("exit") == 0 and bool(r.get("certified")) for r in rs),
                   other_exits=sorted({str(r.get("exit")) for r in rs if r.get("exit") not in (0, 3)}),
                   solve_median=_median([r["solve_seconds"] for r in solved]),
                   solve_worst=max((r["solve_seconds"] for r in solved), default=None),
                   rho_cap_share_worst=max((r["rho_cap_share"] for r in solved), default=None),
                   longest_stall=max((r["longest_stall"] for r in solved), default=None),
                   longest_plateau=max((r.get("longest_plateau", 0) for r in solved), default=None),
                   stalled_runs=sum(bool(r.get("stalled")) for r in solved))
        camera = rs[0]["robot"] in CAMERA_ROBOTS
        ratios, spread = [], []
        for name in sorted({r["name"] for r in solved}):
            scores = [r["score"] for r in solved if r["name"] == name and r.get("score") is not None]
            witness = [r["witness_score"] for r in solved if r["name"] == name and r.get("witness_score") is not None]
            if scores and witness:
                ratios.append(statistics.median(s / w if w else math.inf for s, w in zip(scores, witness)) if camera
                              else statistics.median(w / s if s else math.inf for s, w in zip(scores, witness)))
            if len(scores) > 1 and max(scores) > 0:  # the worst seed over the best (either way round: min / max)
                spread.append(min(scores) / max(scores))
        row["vs_witness_median"] = _median(ratios)  # > 1: the plan beats the witness (seen share, or 1/MMD^2)
        row["worst_over_best_seed"] = min(spread) if spread else None
        out[klass] = row
    return out


def targets(records: list) -> dict:
    """The issue's targets, from the records (None where the records hold no case)."""
    feasible = [r for r in records if r["expect"] == "feasible"]
    certified = [r for r in feasible if r.get("exit") == 0 and r.get("certified")]
    out = {"certified_share": len(certified) / len(feasible) if feasible else None,
           "exit3": sum(r.get("exit") == 3 for r in feasible),
           "infeasible_refused": all(r.get("refused") for r in records if r["expect"] == "infeasible"),
           "rho_cap_share_worst": max((r.get("rho_cap_share", 0.0) for r in feasible), default=None),
           "longest_stall": max((r.get("longest_stall", 0) for r in feasible), default=None),
           "longest_plateau": max((r.get("longest_plateau", 0) for r in feasible), default=None)}
    drones = [r for r in feasible if r["klass"].startswith("drone-") and "fleet" not in r["name"]
              and "zones" not in r["name"] and r.get("solve_seconds") is not None]
    out["drone_solve_median_worst_class"] = max((statistics.median(r["solve_seconds"] for r in drones
                                                                    if r["klass"] == k)
                                                 for k in {r["klass"] for r in drones}), default=None)
    out["drone_solve_worst"] = max((r["solve_seconds"] for r in drones), default=None)
    uni = [r for r in feasible if r["klass"] == "plane-walls-unicycle" and r["tags"].get("T") == 300]
    out["walled_unicycle_T300"] = {"runs": len(uni), "exit0": sum(r.get("exit") == 0 for r in uni),
                                   "worst_seconds": max((r.get("solve_seconds", math.inf) for r in uni), default=None)}
    zones = [r for r in feasible if r["klass"] == "plane-zones-kinematic" and r["tags"].get("T") == 100]
    out["zones_kinematic_T100_worst_seconds"] = max((r.get("solve_seconds", math.inf) for r in zones), default=None)
    pairs = {}
    for r in feasible:
        if "pair" in r["tags"] and r.get("score") is not None:
            pairs.setdefault(r["tags"]["pair"], {}).setdefault(r["robot"], []).append(r["score"])
    ratios = [statistics.median(v["multirotor"]) / statistics.median(v["drone"]) for v in pairs.values()
              if "multirotor" in v and "drone" in v and statistics.median(v["drone"]) > 0]
    out["multirotor_over_drone_with_zones_worst"] = min(ratios) if ratios else None
    fleets = {}
    for r in feasible:
        if "fleet" in r["tags"] and r.get("score") is not None:
            fleets.setdefault((r["robot"], r["tags"]["fleet"]), {}).setdefault(r["tags"]["agents"], []).append(r["score"])
    gains = [statistics.median(v[3]) / statistics.median(v[1]) for v in fleets.values()
             if 1 in v and 3 in v and 0 < statistics.median(v[1]) < 0.5]
    out["fleet_gain_worst_where_one_sees_under_half"] = min(gains) if gains else None
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--slice", type=int, default=None, help="run this many problems spread over the classes")
    ap.add_argument("--match", default=None, help="only problems whose name or class matches this regex")
    ap.add_argument("--seeds", default=None, help="plan seeds to use instead of each problem's (comma-separated)")
    ap.add_argument("--jobs", type=int, default=1, help="plans run side by side (1: timings undisturbed)")
    ap.add_argument("--holdout", type=int, default=0,
                    help="run hold-out set N instead (fresh draws of the same generators; written only with --out)")
    ap.add_argument("--out", default=None, help="JSON output (default benchmarks/results/zoo.json)")
    ap.add_argument("--keep", default=None, help="plan in this folder and keep it (default: a temporary one)")
    args = ap.parse_args(argv)
    problems = all_problems(args.holdout)
    if args.match:
        problems = [(m, p) for m, p in problems if re.search(args.match, p.name) or re.search(args.match, p.klass)]
    if args.slice:
        problems = spread_slice(problems, args.slice)
    runs = [(m, p, s) for m, p in problems
            for s in ([int(x) for x in args.seeds.split(",")] if args.seeds else p.seeds)]
    print(f"zoo: {len(problems)} problems, {len(runs)} plans", file=sys.stderr)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="emmd-zoo-") as scratch:
        tmp = args.keep or scratch

        def one(item):
            module, problem, seed = item
            rec = run_one(module, problem, seed, Path(tmp))
            print(f"  {problem.name} seed {seed}: exit {rec.get('exit')}, certified {rec.get('certified')}, "
                  f"{rec.get('solve_seconds', float('nan')):.2f} s, score {rec.get('score')} "
                  f"(witness {rec.get('witness_score')}) {rec.get('error', '')}", file=sys.stderr)
            return rec
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            records = list(pool.map(one, runs))
    table = summary(records)
    for klass, row in table.items():
        print(f"{klass:32s} {json.dumps(row)}", file=sys.stderr)
    payload = {"commit": short_commit(), "holdout": args.holdout, "problems": len(problems), "plans": len(runs),
               "seconds": time.perf_counter() - t0, "summary": table, "targets": targets(records),
               "records": records}
    if args.out or not (args.slice or args.match or args.seeds or args.holdout):  # a full run lands in results/
        path = Path(args.out) if args.out else ROOT / "benchmarks" / "results" / "zoo.json"
        path.write_text(json.dumps({"benchmark": "zoo", "machine": machine(), **payload}, indent=1, sort_keys=True,
                                   default=float))
    print(json.dumps({"targets": payload["targets"], "summary": table, "records": records}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
