"""``emmd batch``: JOBS.yaml checked before any job runs, failed jobs recorded, --resume, local
processes and a real Dask scheduler + worker giving the same trajectories bit for bit."""

import csv
import json
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cli_run import run_recording_warnings

QUICK = "defaults: {horizon: 20, max-iter: 15, restarts: 1}\n"


def write_jobs(folder: Path, text: str) -> Path:
    path = folder / "jobs.yaml"
    path.write_text(text)
    return path


def summary(out: Path) -> dict:
    with open(out / "summary.csv") as fh:
        return {row["job"]: row for row in csv.DictReader(fh)}


def trajectories(out: Path) -> dict:
    return {p.stem: np.load(p)["trajectory"] for p in sorted(out.glob("*.npz"))}


@pytest.mark.parametrize("text, message", [
    (QUICK + "jobs:\n  - {input: bunny, horizn: 30}\n", "unknown option 'horizn' (did you mean 'horizon'?)"),
    (QUICK + "jobs:\n  - {input: no_such_mesh.stl}\n", "jobs[0]: file not found: no_such_mesh.stl"),
    (QUICK + "jobs:\n  - {input: bunny, horizon: 1.5}\n", "jobs[0]"),
    (QUICK + "jobs:\n  - {input: bunny, seed: -1}\n", "jobs[0]"),
    (QUICK + "jobs:\n  - {input: bunny, robot: helicopter}\n", "helicopter"),
    (QUICK + "jobs:\n  - {input: bunny, compress: maybe}\n", "jobs[0]"),
    (QUICK + "jobs:\n  - {horizon: 10}\n", "needs 'input'"),
    (QUICK + "jobs:\n  - {input: bunny, output: x.npz}\n", "unknown option 'output'"),
    (QUICK + "sweep: {seed: 3}\njobs:\n  - {input: bunny}\n", "sweep"),
    ("jobs: []\n", "non-empty list"),
    ("job:\n  - {input: bunny}\n", "'jobs:'"),
    (QUICK + "jobs:\n  - {input: bunny}\nextra: 1\n", "unknown top-level key"),
    ("jobs: [\n", "not valid YAML"),
])
def test_bad_jobs_file_exits_2_before_any_job(tmp_path, text, message):
    out = tmp_path / "out"
    res = run_recording_warnings("batch", write_jobs(tmp_path, text), "--out-dir", out)
    assert res.exit_code == 2, res.stderr
    assert message in res.stderr and res.stderr.count("error:") == 1 and "Traceback" not in res.stderr
    assert not out.exists()  # nothing ran, nothing written


def test_failed_job_is_recorded_and_the_rest_go_on(tmp_path):
    (tmp_path / "broken.stl").write_text("solid nothing\nendsolid\n")  # a mesh file with no triangles
    jobs = write_jobs(tmp_path, QUICK + "sweep: {seed: [0, 1]}\njobs:\n  - {input: bunny}\n  - {input: broken.stl}\n")
    out = tmp_path / "out"
    res = run_recording_warnings("batch", jobs, "--out-dir", out)
    assert res.exit_code == 1
    rows = summary(out)
    assert [r["status"] for r in rows.values()] == ["ok", "ok", "failed", "failed"]
    assert all(rows[k]["error"] for k in rows if rows[k]["status"] == "failed")
    assert "error: job 002-broken-seed0 failed" in res.stderr
    ok = [k for k in rows if rows[k]["status"] == "ok"]
    assert sorted(trajectories(out)) == sorted(ok)
    for k in ok:
        assert float(rows[k]["mmd2"]) > 0 and rows[k]["feasible"] == "True" and float(rows[k]["seconds"]) > 0
    records = json.loads((out / "summary.json").read_text())
    assert [r["job"] for r in records] == list(rows) and records[0]["metrics"]["horizon"] == 20
    assert not list(out.glob("*.tmp")) and not list(out.glob(".*"))


def test_resume_skips_finished_jobs_and_reruns_changed_ones(tmp_path):
    out = tmp_path / "out"
    jobs = write_jobs(tmp_path, QUICK + "sweep: {seed: [0, 1]}\njobs:\n  - {input: bunny}\n")
    assert run_recording_warnings("batch", jobs, "--out-dir", out).exit_code == 0
    first = {p.name: p.stat().st_mtime_ns for p in out.glob("*.npz")}
    res = run_recording_warnings("batch", jobs, "--out-dir", out, "--resume")
    assert res.exit_code == 0
    assert [r["status"] for r in summary(out).values()] == ["skipped", "skipped"]
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("*.npz")} == first
    assert summary(out)["000-bunny-seed0"]["mmd2"]  # the metrics come back from the record
    (out / "001-bunny-seed1.npz").write_bytes(b"not an archive")  # a damaged output is planned again
    write_jobs(tmp_path, QUICK.replace("max-iter: 15", "max-iter: 16") + "sweep: {seed: [0, 1]}\njobs:\n  - {input: bunny}\n")
    res = run_recording_warnings("batch", jobs, "--out-dir", out, "--resume")
    assert res.exit_code == 0
    assert [r["status"] for r in summary(out).values()] == ["ok", "ok"]  # options changed: both again


def emmd(*args, **kw):
    return subprocess.run([str(Path(sys.executable).parent / "emmd"), *map(str, args)], capture_output=True,
                          text=True, **kw)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    """A real `dask scheduler` and one `dask worker` on 127.0.0.1, as a user would start them."""
    pytest.importorskip("distributed", reason="the dask extra is not installed: pip install 'emmd[dask]'")
    dask = shutil.which("dask", path=str(Path(sys.executable).parent))
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = open(tmp_path / "dask.log", "w")
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--dashboard-address", ":0"], stdout=logs, stderr=logs)]
    time.sleep(1.0)
    procs.append(subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--nworkers", "1",
                                   "--local-directory", str(tmp_path / "worker"), "--dashboard-address", ":0"],
                                  stdout=logs, stderr=logs, cwd=tmp_path))
    try:
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(1, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
        logs.close()


@pytest.mark.heavy
def test_local_processes_and_dask_give_identical_trajectories(tmp_path, dask_cluster):
    mesh = tmp_path / "inputs" / "part.ply"  # a file only this process has: it must travel as bytes
    mesh.parent.mkdir()
    shutil.copy(Path(__file__).resolve().parents[2] / "sample_meshes" / "bunny.ply", mesh)
    jobs = write_jobs(tmp_path, QUICK + "sweep: {seed: [0, 1], horizon: [20, 30]}\njobs:\n  - {input: inputs/part.ply}\n")
    runs = {}
    for label, extra in (("one", []), ("pool", ["--workers", "2"]), ("dask", ["--scheduler", dask_cluster])):
        out = tmp_path / label
        res = emmd("batch", jobs, "--out-dir", out, *extra, cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        assert [r["status"] for r in summary(out).values()] == ["ok"] * 4
        runs[label] = trajectories(out)
    assert list(runs["one"]) == ["000-part-seed0-horizon20", "001-part-seed0-horizon30",
                                 "002-part-seed1-horizon20", "003-part-seed1-horizon30"]
    for label in ("pool", "dask"):
        assert runs[label].keys() == runs["one"].keys()
        for k, X in runs["one"].items():
            assert np.array_equal(runs[label][k], X), (label, k)  # bit for bit


def test_unreachable_scheduler_is_exit_2(tmp_path):
    jobs = write_jobs(tmp_path, QUICK + "jobs:\n  - {input: bunny}\n")
    pytest.importorskip("distributed")
    res = run_recording_warnings("batch", jobs, "--out-dir", tmp_path / "o", "--scheduler",
                                 f"tcp://127.0.0.1:{free_port()}")
    assert res.exit_code == 2 and "cannot reach the Dask scheduler" in res.stderr
