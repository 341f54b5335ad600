"""``emmd batch``: run many plans (:mod:`emmd_cli.cli.jobs`) in a local process pool or on a Dask cluster.

Every job runs :func:`run_job` in a worker: its input (and spec) travel as bytes when they are
files, so workers need no shared filesystem, and the plan comes back as NPZ bytes with its
``--json`` metrics. Only this process writes files, each atomically: ``DIR/NAME.npz`` and
``DIR/NAME.job.json`` (the job's options and result, which ``--resume`` compares), then
``summary.csv`` and ``summary.json``. A failed job is recorded and the others go on.

Local runs (loky processes) give each of N workers cores / N Numba threads; the JIT cache is
the shared one of :mod:`emmd_cli.kernels.cache_dir`. ``workers=1`` runs the jobs one after another
in this process. The kernels' sums do not depend on the thread count, so a job's plan is the same
bit for bit wherever it runs.
"""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import tempfile
import time
import warnings
from concurrent.futures import as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numba
from loky import get_reusable_executor

from emmd_cli import signals
from emmd_cli.errors import InputError
from emmd_cli.io import atomic_write, plan_npz, read_trajectory
from emmd_cli.cli.jobs import Job
from emmd_cli.cli.options import plan_request
from emmd_cli.planner import build_problem, solve
from emmd_cli.text import read_bytes, strict_json

STATUSES = ("ok", "infeasible", "failed", "skipped")
SUMMARY_FIELDS = ("job", "status", "seconds", "error")
CONNECT_TIMEOUT = 5.0  # seconds to reach a Dask scheduler before the run is refused


@dataclass
class Outcome:
    """What a job gave: status (``ok``, ``infeasible``: written but failing its verdict, ``failed``:
    nothing written, ``skipped``: done before, see ``--resume``), metrics, NPZ bytes, seconds, error."""

    job: str
    status: str
    metrics: dict
    npz: bytes | None = None
    seconds: float = 0.0
    error: str = ""


def payload(job: Job) -> dict:
    """The job with its input and spec files read into bytes (bundled names and '-' stay names)."""
    files = {}
    for key in ("input", "spec"):
        value = job.options.get(key)
        if isinstance(value, str) and value != "-" and Path(value).is_file():
            files[key] = (Path(value).name, read_bytes(value))  # remembered as read: no job output replaces it
    return {"name": job.name, "options": job.options, "files": files}


def run_job(payload: dict, threads: int | None = None) -> Outcome:
    """Plan one job (in any process): write its files to a private folder, plan, return NPZ bytes."""
    if threads:
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    t0 = time.perf_counter()
    options = dict(payload["options"])
    try:
        with tempfile.TemporaryDirectory(prefix="emmd-job-") as tmp, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for key, (name, data) in payload["files"].items():
                folder = Path(tmp) / key
                folder.mkdir()
                (folder / name).write_bytes(data)
                options[key] = str(folder / name)
            plan = solve(build_problem(request(options)))
            status = "ok" if plan.feasible else "infeasible"
            error = "" if plan.feasible else plan.metrics["verdict"]
            return Outcome(payload["name"], status, plan.metrics, plan_npz(plan), time.perf_counter() - t0, error)
    except InputError as err:
        return Outcome(payload["name"], "failed", {}, None, time.perf_counter() - t0, str(err))
    except Exception as err:  # a bug in one job must not stop the others: recorded with its type
        return Outcome(payload["name"], "failed", {}, None, time.perf_counter() - t0, f"{type(err).__name__}: {err}")


def request(options: dict):
    """``emmd plan``'s keyword arguments (by parameter name) -> a PlanRequest, converted as plan converts them."""
    return plan_request(options)


# --- where the jobs run ---------------------------------------------------------------------------

def run_local(payloads: list[dict], workers: int, done: Callable[[Outcome], None]) -> None:
    """Run the jobs on ``workers`` loky processes (in this process when 1), calling ``done`` as each ends."""
    if workers <= 1:
        for p in payloads:
            done(run_job(p))
        return
    threads = max(1, (os.cpu_count() or 1) // workers)
    os.environ.setdefault("PYTHONWARNINGS", "ignore")  # the pool's helper processes print no warnings either
    signals.at_stop(_kill_descendants)  # before the pool exists: a stop while it starts ends it too
    pool = get_reusable_executor(max_workers=workers, timeout=30)
    futures = [pool.submit(run_job, p, threads) for p in payloads]
    for f in as_completed(futures):
        done(f.result())


def _descendants(root: int) -> list[int]:
    """Every process below ``root`` (children, their children, ...), from /proc (Linux; [] elsewhere)."""
    parent = {}
    try:
        for entry in os.scandir("/proc"):
            if entry.name.isdigit():
                try:
                    with open(f"/proc/{entry.name}/stat", "rb") as fh:
                        stat = fh.read()
                    parent[int(entry.name)] = int(stat[stat.rindex(b")") + 2:].split()[1])
                except (OSError, ValueError, IndexError):
                    continue
    except OSError:
        return []
    out, frontier = [], [root]
    while frontier:
        children = [pid for pid, ppid in parent.items() if ppid in frontier]
        out += children
        frontier = children
    return out


def _kill_descendants() -> None:
    """End every process of the batch at once (Ctrl-C, SIGTERM): the pool's workers would otherwise finish
    their jobs first, and loky's helper processes outlive a parent that ends with os._exit."""
    for pid in _descendants(os.getpid()):
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass


def connect(scheduler: str):
    """A Dask client of the running scheduler ``tcp://HOST:PORT``, or InputError (checked before the
    output folder is touched)."""
    try:
        from distributed import Client
    except ModuleNotFoundError:
        raise InputError("--scheduler needs Dask's distributed: pip install 'emmd[dask]'") from None
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as err:
        raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {err}") from None


def run_dask(payloads: list[dict], client, done: Callable[[Outcome], None]) -> None:
    """Send the jobs to a Dask ``client``'s scheduler, calling ``done`` as each ends; closes the client."""
    from distributed import as_completed

    try:
        futures = [client.submit(run_job, p, None, pure=False, key=f"emmd-{p['name']}-{time.time_ns()}")
                   for p in payloads]
        for f in as_completed(futures):
            done(f.result())
    finally:
        client.close()


def run_batch(jobs: list[Job], folder: Path, workers: int = 1, scheduler: str | None = None, resume: bool = False,
              done: Callable[[Outcome], None] | None = None) -> list[tuple[Job, Outcome]]:
    """Run the jobs into ``folder`` (each job's NPZ and record saved as it finishes, the summaries at the
    end, also after an interruption) on ``workers`` local processes or a Dask ``scheduler``; with
    ``resume``, jobs whose files match their options are not run again. ``done(outcome)`` after each job
    (also those found done). Returns (job, outcome) in the jobs' order."""
    client = connect(scheduler) if scheduler else None
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        if client is not None:
            client.close()
        raise InputError(f"cannot create --out-dir {folder}: {err.strerror or err}") from None
    by_name = {j.name: j for j in jobs}
    results = {}

    def finished(outcome, write=True):
        if write:
            save(by_name[outcome.job], outcome, folder)
        results[outcome.job] = outcome
        if done is not None:
            done(outcome)

    todo = []
    for j in jobs:
        earlier = previous(j, folder) if resume else None
        if earlier is not None:
            finished(earlier, write=False)
        else:
            todo.append(j)
    payloads = [payload(j) for j in todo]
    try:
        if client is not None:
            run_dask(payloads, client, finished)
        else:
            run_local(payloads, workers, finished)
    finally:
        rows = [(j, results[j.name]) for j in jobs if j.name in results]
        if rows:  # an earlier run's summaries stay when nothing ran
            write_summary(rows, folder)
    return rows


def counts(rows: list[tuple[Job, Outcome]]) -> dict[str, int]:
    """Jobs by status."""
    return {s: sum(1 for _, o in rows if o.status == s) for s in STATUSES}


# --- files ----------------------------------------------------------------------------------------

def _record(job: Job, outcome: Outcome) -> dict:
    return {"job": job.name, "options": json.loads(strict_json(job.options, default=str)), "status": outcome.status,
            "seconds": outcome.seconds, "error": outcome.error, "metrics": outcome.metrics}


def previous(job: Job, out_dir: Path) -> Outcome | None:
    """The job's earlier outcome if its NPZ and record exist, the record holds the same options and
    the NPZ reads back as a trajectory (``--resume``); else None."""
    npz, rec = out_dir / f"{job.name}.npz", out_dir / f"{job.name}.job.json"
    try:
        record = json.loads(rec.read_text())
        if not isinstance(record, dict) or record.get("options") != json.loads(strict_json(job.options, default=str)):
            return None
        read_trajectory(str(npz))
    except (OSError, ValueError, InputError, RecursionError):  # unreadable, malformed or too deep: run again
        return None
    metrics = record.get("metrics")
    return Outcome(job.name, "skipped", metrics if isinstance(metrics, dict) else {}, None, 0.0, "")


def save(job: Job, outcome: Outcome, out_dir: Path) -> None:
    """The job's NPZ (if any) and its record, each written atomically (the record last)."""
    if outcome.npz is not None:
        atomic_write(str(out_dir / f"{job.name}.npz"), lambda fh: fh.write(outcome.npz))
    text = json.dumps(_record(job, outcome), indent=1, sort_keys=True, default=str).encode()
    atomic_write(str(out_dir / f"{job.name}.job.json"), lambda fh: fh.write(text))


def _scalars(metrics: dict) -> dict:
    """The metrics that fit a CSV cell (numbers, strings, booleans), nested dicts flattened with dots."""
    out = {}
    for k, v in metrics.items():
        if isinstance(v, dict):
            out.update({f"{k}.{kk}": vv for kk, vv in _scalars(v).items()})
        elif isinstance(v, (int, float, str, bool)) or v is None:
            out[k] = v
    return out


def write_summary(rows: list[tuple[Job, Outcome]], out_dir: Path) -> None:
    """summary.json (every job, status, metrics, seconds, error) and summary.csv (scalar metrics as columns)."""
    records = [_record(job, o) for job, o in rows]
    text = strict_json(records, indent=1, sort_keys=True, default=str).encode()
    atomic_write(str(out_dir / "summary.json"), lambda fh: fh.write(text))
    flat = [{"job": j.name, "status": o.status, "seconds": o.seconds, "error": o.error, **_scalars(o.metrics)}
            for j, o in rows]
    fields = list(SUMMARY_FIELDS) + sorted({k for r in flat for k in r} - set(SUMMARY_FIELDS))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    w.writeheader()
    w.writerows(flat)
    data = buf.getvalue().encode()
    atomic_write(str(out_dir / "summary.csv"), lambda fh: fh.write(data))
