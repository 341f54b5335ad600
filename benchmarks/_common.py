"""Shared helpers of the benchmark scripts: machine description, medians, JSON output."""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def machine() -> dict:
    import numba
    import numpy

    cpu = platform.processor()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "numba_threads": numba.get_num_threads(),
            "python": platform.python_version(), "numpy": numpy.__version__, "numba": numba.__version__,
            "platform": platform.platform()}


def timed(fn, repeats: int) -> tuple[float, list[float], object]:
    """Median seconds over ``repeats`` calls, all times, and the last result."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, out


def short_commit(rev: str = "HEAD") -> str:
    """The abbreviated hash of ``rev`` in this checkout."""
    return subprocess.run(["git", "rev-parse", "--short", rev], cwd=ROOT, capture_output=True, text=True).stdout.strip()


def json_from(cmd: list[str]) -> dict:
    """Run ``cmd`` (a benchmark's own one-run mode) and parse the JSON object on the last line of its stdout."""
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def emit(name: str, payload: dict) -> None:
    payload = {"benchmark": name, "machine": machine(), **payload}
    text = json.dumps(payload, indent=2, sort_keys=True)
    print(text)
    out = ROOT / "benchmarks" / "results"
    out.mkdir(exist_ok=True)
    (out / f"{name}.json").write_text(text + "\n")


LAUNCH = "import sys; sys.argv[0] = 'emmd'; from {entry} import main; main()"


def reference_tree(commit: str, folder: Path) -> Path:
    """A git worktree of ``commit`` in ``folder``, laid out as installed (kernels, meshes, examples inside the
    package), to run with this Python and the worktree first on ``PYTHONPATH`` (see :func:`launcher`)."""
    tree = folder / "reference"
    subprocess.run(["git", "worktree", "add", "--detach", str(tree), commit], cwd=ROOT, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    for name in ("kernels", "sample_meshes", "examples"):
        (tree / "emmd_cli" / name).symlink_to(tree / name)
    return tree


def remove_tree(tree: Path) -> None:
    subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, check=False,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def launcher(tree: Path) -> tuple[list[str], dict]:
    """The command that runs ``emmd`` from the checkout ``tree`` (its console entry, wherever it lives), and
    the environment for it (the tree first on PYTHONPATH; PYTHONDONTWRITEBYTECODE unset, as installed)."""
    entry = "emmd_cli.cli.entry" if (tree / "emmd_cli" / "cli" / "entry.py").exists() else "emmd_cli.entry"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return [sys.executable, "-c", LAUNCH.format(entry=entry)], {**env, "PYTHONPATH": str(tree)}
