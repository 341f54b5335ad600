"""Command-line latency: ``emmd --help`` and a warm-cache ``emmd plan sample_meshes/bunny.ply --horizon 100``.

Wall-clock medians of several runs of the installed console script (the one in
the same environment as this Python), after one untimed warm-up run that fills
the Numba cache.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import ROOT, emit


def wall(cmd: list[str], repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    emmd = str(Path(sys.executable).parent / "emmd")
    with tempfile.TemporaryDirectory() as tmp:
        plan = [emmd, "plan", "sample_meshes/bunny.ply", "--horizon", "100", "-o", str(Path(tmp) / "p.csv"), "-q"]
        wall(plan, 1)  # warm-up: compile or load the JIT cache
        help_times = wall([emmd, "--help"], 7)
        plan_times = wall(plan, 5)
    med = lambda xs: sorted(xs)[len(xs) // 2]  # noqa: E731
    emit("cli_latency", {"help_seconds_median": med(help_times), "plan_bunny_T100_seconds_median": med(plan_times),
                         "targets": {"help": 0.5, "plan": 3.0},
                         "seconds": {"help": help_times, "plan": plan_times}})


if __name__ == "__main__":
    main()
