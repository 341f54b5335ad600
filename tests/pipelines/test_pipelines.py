"""Shell pipelines through real subprocesses: samples -> plan -> evaluate over stdin/stdout, CSV and NPZ;
no progress bar when stderr is not a terminal; Ctrl-C during a batch leaves no partial file."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

EMMD = str(Path(sys.executable).parent / "emmd")


def pipeline(*commands: list[str]):
    """Run ``a | b | c`` with real pipes; return (last stdout, every stderr, every exit code)."""
    procs, prev = [], None
    for i, cmd in enumerate(commands):
        p = subprocess.Popen([EMMD, *cmd], stdin=prev, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        if prev is not None:
            prev.close()  # the next process owns the read end
        prev = p.stdout
        procs.append(p)
    out = procs[-1].stdout.read()
    errs = [p.stderr.read().decode() for p in procs]
    return out, errs, [p.wait(timeout=300) for p in procs]


@pytest.mark.parametrize("fmt", ["csv", "npz"])
def test_sample_plan_evaluate_pipeline(fmt):
    plan = ["plan", "-", "--horizon", "60", "--max-iter", "40", "-o", "-"] + (["--format", "npz"] if fmt == "npz" else [])
    out, errs, codes = pipeline(["sample", "bunny", "-o", "-"], plan, ["evaluate", "-", "bunny", "--json"])
    assert codes == [0, 0, 0], errs
    m = json.loads(out)
    assert m["horizon"] == 60 and m["samples"] == 2000 and 0 < m["mmd2"] < 0.1
    for err in errs:  # stderr is a pipe here: a summary line at most, never a progress bar
        assert "\r" not in err and "\x1b[" not in err and "Traceback" not in err
    assert "planned 1x60 point steps" in errs[1]


def test_npz_on_stdout_is_the_npz_file(tmp_path):
    res = subprocess.run([EMMD, "plan", "bunny", "--horizon", "30", "--max-iter", "20", "-q", "-o", "-", "--format",
                          "npz"], capture_output=True)
    assert res.returncode == 0
    path = tmp_path / "p.npz"
    path.write_bytes(res.stdout)
    z = np.load(path)
    assert z["trajectory"].shape == (30, 3) and str(z["kind"]) == "point"
    res = subprocess.run([EMMD, "plan", "bunny", "-o", str(tmp_path / "p.csv"), "--format", "npz"], capture_output=True,
                         text=True)
    assert res.returncode == 2 and "--format is for -o -" in res.stderr


def test_ctrl_c_during_a_batch_leaves_no_partial_file(tmp_path):
    jobs = tmp_path / "jobs.yaml"
    jobs.write_text("defaults: {horizon: 150, restarts: 1}\nsweep: {seed: [0, 1, 2, 3, 4, 5, 6, 7]}\n"
                    "jobs:\n  - {input: bunny}\n")
    out = tmp_path / "out"
    p = subprocess.Popen([EMMD, "batch", str(jobs), "--out-dir", str(out), "--workers", "2"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(out.glob("*.npz")):  # interrupt once some job is done
        time.sleep(0.1)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert b"interrupted" in err and b"Traceback" not in err
    assert not [f for f in out.iterdir() if f.name.startswith(".") or f.suffix == ".tmp"]
    for f in out.glob("*.npz"):
        np.load(f)["trajectory"]  # every file there is whole
    time.sleep(1.0)
    leftover = subprocess.run(["pgrep", "-f", "loky"], capture_output=True, text=True).stdout.split()
    assert not [pid for pid in leftover if Path(f"/proc/{pid}/cmdline").exists()
                and str(out) in Path(f"/proc/{pid}/cmdline").read_text()]
