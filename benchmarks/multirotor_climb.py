"""The zoo's multirotor / drone pairs with zones (issue 33's target: the multirotor sees at least 0.9 x the
drone's share), with the multirotor's climb rate as drawn by the zoo (30-60 % of its horizontal speed) and
raised to its horizontal speed, the drone's one bound on every axis (``--max-step``): how much of the gap is
the climb bound, how much the planner.

Each plan runs as in ``zoo.py`` (``run_one``: exit code, the independent checker's verdict with the checker's
climb bound raised alike, seen share); one seed per pair. Prints JSON (``--out`` to keep it).

    python benchmarks/multirotor_climb.py --out benchmarks/results/multirotor_climb.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, short_commit  # noqa: E402
import zoo  # noqa: E402


def _climbing(problem):
    """The multirotor problem with its climb rate raised to its horizontal speed (request and checker)."""
    args = list(problem.args)
    speed = args[args.index("--max-speed") + 1]
    args[args.index("--max-climb-rate") + 1] = speed
    return dataclasses.replace(problem, name=problem.name + "/climb", args=args,
                               check={**problem.check, "max_climb_rate": float(speed)})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=None, help="JSON output")
    args = ap.parse_args(argv)
    pairs = {}
    for module, p in zoo.all_problems():
        if "pair" in p.tags:
            pairs.setdefault(p.tags["pair"], {})[p.robot] = (module, p)
    rows = []
    with tempfile.TemporaryDirectory(prefix="emmd-climb-") as tmp:
        for pair, got in sorted(pairs.items()):
            row = {"pair": pair}
            for label, (module, p) in (("drone", got["drone"]), ("multirotor", got["multirotor"]),
                                       ("multirotor_climb", (got["multirotor"][0], _climbing(got["multirotor"][1])))):
                rec = zoo.run_one(module, p, p.seeds[0], Path(tmp))
                row[label] = {"exit": rec.get("exit"), "certified": rec.get("certified"), "seen": rec.get("score"),
                              "solve_seconds": rec.get("solve_seconds")}
            d = row["drone"]["seen"] or 0.0
            row["ratio"] = row["multirotor"]["seen"] / d if d else None
            row["ratio_climb"] = row["multirotor_climb"]["seen"] / d if d else None
            print(f"  {pair}: {json.dumps(row)}", file=sys.stderr)
            rows.append(row)
    ratios = [r["ratio"] for r in rows if r["ratio"] is not None]
    climb = [r["ratio_climb"] for r in rows if r["ratio_climb"] is not None]
    payload = {"benchmark": "multirotor_climb", "commit": short_commit(), "machine": machine(),
               "ratio_median": statistics.median(ratios), "ratio_worst": min(ratios),
               "ratio_climb_median": statistics.median(climb), "ratio_climb_worst": min(climb),
               "all_certified": all(r[k]["certified"] for r in rows for k in ("drone", "multirotor", "multirotor_climb")),
               "pairs": rows}
    text = json.dumps(payload, indent=1, default=float)
    if args.out:
        Path(args.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
