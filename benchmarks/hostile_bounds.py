"""How long the bounded hostile inputs of issue 38 take, as a user's commands (whole processes, wall seconds).

- ``serve_3x10000``: ``emmd replan --serve`` on the unit box (300 samples, window 10) answering three messages of
  10,000 executed states each (the per-message cap): the history's kernel sums in one call per message;
- ``serve_to_cap``: ten such messages, filling a loop to its 100,000-state cap; the slowest answer's ``solve_ms``;
- ``batch_1e8_refused``: a JOBS file whose sweep expands to 10^8 jobs, refused before any job runs;
- ``separation_refused``: two multirotors round the bunny with ``--min-separation 50`` inside a 6 m geofence;
- ``flown_200000_refused``: ``--flown`` with 200,000 rows (the cap is 50,000).

Each is run ``--repeats`` times (median reported); the refusals must exit 2, the serve runs 0.

    python benchmarks/hostile_bounds.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit, short_commit  # noqa: E402

EMMD = str(Path(sys.executable).with_name("emmd"))
BOX = "domain: {box: {lo: [0, 0], hi: [1, 1]}}\n"


def _messages(count: int, states: int, seed: int = 1) -> str:
    rng = random.Random(seed)
    return "".join(json.dumps({"executed": [[rng.random(), rng.random()] for _ in range(states)]}) + "\n"
                   for _ in range(count))


def _run(args: list, cwd: Path, stdin: str | None = None, code: int = 0) -> tuple[float, str]:
    t0 = time.perf_counter()
    r = subprocess.run([EMMD, *map(str, args)], cwd=cwd, input=stdin, capture_output=True, text=True, timeout=600)
    seconds = time.perf_counter() - t0
    if r.returncode != code:
        raise SystemExit(f"emmd {' '.join(map(str, args))}: exit {r.returncode}, wanted {code}\n{r.stderr[-2000:]}")
    return seconds, r.stdout


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    out: dict[str, list] = {}
    slowest_answer = []
    with tempfile.TemporaryDirectory(prefix="emmd-hostile-") as tmp:
        folder = Path(tmp)
        (folder / "box.yaml").write_text(BOX)
        (folder / "fence.yaml").write_text("geofence: {polygon: [[-3, -3], [3, -3], [3, 3], [-3, 3]], z: [-3, 4]}\n")
        sweep = "".join(f"  {k}: [{', '.join(str(i + 2) for i in range(100))}]\n"
                        for k in ("seed", "horizon", "samples", "max-iter"))
        (folder / "jobs.yaml").write_text("jobs: [{input: bunny}]\nsweep:\n" + sweep)
        (folder / "long.csv").write_text("t,x,y\n" + "".join(f"{i},0.5,0.5\n" for i in range(200_000)))
        serve = ["replan", "--spec", "box.yaml", "--serve", "--window", "10", "--samples", "300"]
        three, ten = _messages(3, 10_000), _messages(10, 10_000)
        for _ in range(args.repeats):
            out.setdefault("serve_3x10000", []).append(_run(serve, folder, three)[0])
            seconds, answers = _run(serve, folder, ten)
            out.setdefault("serve_to_cap", []).append(seconds)
            slowest_answer.append(max(json.loads(a)["solve_ms"] for a in answers.splitlines()))
            out.setdefault("batch_1e8_refused", []).append(_run(["batch", "jobs.yaml", "-d", "out", "-q"], folder,
                                                                code=2)[0])
            out.setdefault("separation_refused", []).append(_run(
                ["plan", "bunny", "--spec", "fence.yaml", "--robot", "multirotor", "--agents", "2",
                 "--min-separation", "50", "--horizon", "100", "-o", "m.csv", "-q"], folder, code=2)[0])
            out.setdefault("flown_200000_refused", []).append(_run(
                ["plan", "--spec", "box.yaml", "--horizon", "50", "--flown", "long.csv", "-o", "o.csv", "-q"],
                folder, code=2)[0])
    emit("hostile_bounds", {"commit": short_commit(), "repeats": args.repeats,
                            "median_seconds": {k: statistics.median(v) for k, v in out.items()},
                            "seconds": out, "serve_to_cap_slowest_answer_ms": statistics.median(slowest_answer)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
