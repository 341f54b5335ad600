"""Hostile input: the CLI's error contract under out-of-range numbers, degenerate samples, odd files,
huge sizes, unwritable outputs, signals and a read-only install; round two: inputs without end (devices,
FIFOs, byte and row limits), YAML structure (depth, size, aliases, non-string keys), outputs onto inputs,
refused arrays, time limits, zero-like lengths and angles for every robot, a full stdout, batch runs with a
dead scheduler, unreadable records and signals, and a signal inside one long kernel call.

Every failure: the expected exit code; exactly one ``error:`` line on stderr naming the cause (plus an
optional ``try 'emmd ... --help'`` line for usage errors); no ``Traceback`` and no ``Warning`` on stderr;
nothing on stdout; and an existing ``-o`` file left byte for byte as it was (on any non-zero exit but 3),
with no stray temporary file next to it. Exit 1 (an internal error) is never acceptable here.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from cli_run import run_recording_warnings
from emmd_cli import spec as spec_module  # the limits that some cases lower
from emmd_cli import text as text_module


TINY_OPTS = {"--horizon": "10", "--samples": "200", "--max-iter": "5"}
TINY = [*(a for kv in TINY_OPTS.items() for a in kv), "-q"]
NO_T = TINY[2:]  # TINY without --horizon (the spec sets it)
BOX = "domain: {box: {lo: [0, 0], hi: [1, 1]}}\n"
ORIGINAL = b"t,x,y\n0,0.25,0.75\n1,0.5,0.5\n"  # what an existing output file holds before a failing run
EMMD = str(Path(sys.executable).with_name("emmd"))
posix_only = pytest.mark.skipif(os.name != "posix", reason="POSIX signals")


# ------------------------------------------------------------------------------------------ helpers


def run(*args, input=None):
    """Invoke the CLI in-process; Python warnings a user would see are kept in ``result.shown_warnings``."""
    return run_recording_warnings(*args, input=input, action="always")


def info(r):
    return (f"exit {r.exit_code}\nstdout:\n{r.stdout[:2000]}\nstderr:\n{r.stderr[:2000]}\n"
            f"exc: {getattr(r, 'exception', None)!r}")


def finished(p, timeout, what):
    """Wait for the process ``p``: its result (with ``exit_code``), or a failure naming ``what`` after
    ``timeout`` seconds (the process killed)."""
    try:
        so, se = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        pytest.fail(f"{what} did not end within {timeout} s")
    r = subprocess.CompletedProcess(p.args, p.returncode, so, se)
    r.exit_code = p.returncode
    return r


def ok(r, code=0):
    assert r.exit_code == code, info(r)
    assert "Traceback" not in r.stderr + r.stdout, info(r)
    return r


def listing(folder):
    return sorted(p.relative_to(folder).as_posix() for p in Path(folder).rglob("*"))


def existing(folder, name="out.csv"):
    """An output file that already exists with known content, and the folder's listing."""
    out = Path(folder) / name
    out.write_bytes(ORIGINAL)
    return out, listing(folder)


def _norm(s):
    return re.sub(r"[-_\s]+", " ", s.lower()).strip()


def bad(r, code=2, needles=(), out=None, before=None, usage=False):
    """The error contract. ``needles``: strings the error line must contain (a tuple: any one of them)."""
    i = info(r)
    assert r.exit_code == code, i
    assert "Traceback" not in r.stderr + r.stdout, i
    assert "Warning" not in r.stderr, f"a warning leaks to stderr\n{i}"
    assert not getattr(r, "shown_warnings", []), f"warnings leak to stderr: {r.shown_warnings}\n{i}"
    assert r.stdout == "", f"something was written to stdout\n{i}"
    lines = r.stderr.strip().splitlines()
    errors = [ln for ln in lines if ln.startswith("error:")]
    assert len(errors) == 1, f"want exactly one 'error:' line\n{i}"
    assert "internal error" not in r.stderr, i
    if usage:
        assert lines[0].startswith("error:") and len(lines) <= 2, i
        assert len(lines) == 1 or (lines[1].startswith("try '") and lines[1].endswith("--help'")), i
    msg = _norm(errors[0])
    for n in needles:
        alts = n if isinstance(n, tuple) else (n,)
        assert any(_norm(a) in msg for a in alts), f"none of {alts!r} named in the message\n{i}"
    if out is not None:
        assert Path(out).read_bytes() == ORIGINAL, f"{out} was changed\n{i}"
        folder = Path(out).parent
        assert listing(folder) == before, f"files appeared: {sorted(set(listing(folder)) - set(before))}\n{i}"
    return r


def refused(folder, *args, needles=(), input=None):
    """Run ``args -o EXISTING`` and check the error contract with exit 2."""
    out, before = existing(folder)
    return bad(run(*args, "-o", out, input=input), 2, needles, out, before)


def _no_constants(name):
    raise ValueError(f"non-standard JSON constant {name}")


def strict_json(text):
    """json.loads refusing NaN/Infinity, and no number overflowing to inf (1e999)."""
    obj = json.loads(text, parse_constant=_no_constants)

    def walk(v):
        if isinstance(v, float):
            assert math.isfinite(v), f"non-finite number in JSON: {v}"
        elif isinstance(v, dict):
            for x in v.values():
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)

    walk(obj)
    return obj


def finite_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert len(rows) > 1, f"{path}: no data rows"
    values = [float(v) for row in rows[1:] for v in row]
    bad_values = [v for v in values if not math.isfinite(v)]
    assert not bad_values, f"{path}: non-finite values {bad_values[:5]}"


def finite_output(r, out):
    """Exit 0 (or 3): strict JSON on stdout (when there is any) and a CSV of finite numbers."""
    assert "Traceback" not in r.stderr, info(r)
    assert "Warning" not in r.stderr, info(r)
    if r.stdout.strip():
        strict_json(r.stdout)
    finite_csv(out)


def zero_or_two(r, out, before, needles=()):
    """Either a finite result (exit 0) or a clean refusal (exit 2); never exit 1."""
    assert r.exit_code in (0, 2), info(r)
    if r.exit_code == 0:
        finite_output(r, out)
    else:
        bad(r, 2, needles, out, before)


def tiny(*opts):
    """TINY with ``opts`` appended, an option in ``opts`` replacing TINY's own."""
    return [*(a for k, v in TINY_OPTS.items() if k not in opts for a in (k, v)), "-q", *opts]


def write(folder, name, content):
    p = Path(folder) / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    elif isinstance(content, str):
        p.write_text(content)
    else:
        np.save(p, content) if name.endswith(".npy") else np.savez(p, **content)
    return p


def subproc(args, timeout, **kw):
    """Run the real ``emmd`` with a timeout; a timed-out process is killed and the test fails."""
    if not os.path.exists(EMMD):
        pytest.skip(f"no {EMMD}")
    t0 = time.monotonic()
    p = subprocess.Popen([EMMD, *map(str, args)], stdout=kw.pop("stdout", subprocess.PIPE),
                         stderr=subprocess.PIPE, text=True, **kw)
    r = finished(p, timeout, f"emmd {' '.join(map(str, args))}")
    r.stdout, r.stderr, r.seconds = r.stdout or "", r.stderr or "", time.monotonic() - t0
    return r


# ------------------------------------------------------------------------------ 1-2 option ranges


@pytest.mark.parametrize("cmd", [["plan", "bunny", *TINY], ["sample", "bunny", "--samples", "200"]],
                         ids=["plan", "sample"])
def test_negative_seed(tmp_path, cmd):
    refused(tmp_path, *cmd, "--seed", "-1", needles=["seed"])


OUT_OF_RANGE = [
    (["--bandwidth", "0"], "bandwidth"), (["--bandwidth", "-1"], "bandwidth"),
    (["--bandwidth", "nan"], "bandwidth"), (["--bandwidth", "inf"], "bandwidth"),
    (["--bandwidth", "1e-300"], "bandwidth"), (["--standoff", "1e300"], "standoff"),
    (["--standoff", "-1"], "standoff"), (["--max-step", "0"], "max-step"), (["--max-step", "nan"], "max-step"),
    (["--horizon", "1"], "horizon"), (["--horizon", "0"], "horizon"), (["--samples", "0"], "samples"),
    (["--agents", "0"], "agents"), (["--robot", "drone", "--max-turn", "100"], "max-turn"),
    (["--robot", "drone", "--max-turn", "0"], "max-turn"), (["--robot", "drone", "--clearance", "-1"], "clearance"),
]


@pytest.mark.parametrize("opts,name", OUT_OF_RANGE, ids=[" ".join(o) for o, _ in OUT_OF_RANGE])
def test_option_out_of_range(tmp_path, opts, name):
    refused(tmp_path, "plan", "bunny", *tiny(*opts), needles=[name])


HOSTILE_FLOATS = st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, 0.0, 1e-300, 1e300]),
                           st.floats(min_value=-1e300, max_value=-1e-300))
CUBE_OBJ = ("".join(f"v {x} {y} {z}\n" for x in (0, 1) for y in (0, 1) for z in (0, 1))
            + "f 1 2 4 3\nf 5 7 8 6\nf 1 5 6 2\nf 3 4 8 7\nf 1 3 7 5\nf 2 6 8 4\n")


@pytest.fixture(scope="module")
def cube(tmp_path_factory):
    """A unit cube mesh: a surface with normals that loads in milliseconds (the bunny takes 0.4 s)."""
    return write(tmp_path_factory.mktemp("cube"), "cube.obj", CUBE_OBJ)


@pytest.mark.parametrize("option", ["--bandwidth", "--max-step", "--standoff", "--dt"])
@settings(max_examples=15, deadline=None)  # plus the 7 explicit examples
@given(value=HOSTILE_FLOATS)
@example(value=math.nan)
@example(value=math.inf)
@example(value=-math.inf)
@example(value=0.0)
@example(value=-1.0)
@example(value=1e-300)
@example(value=1e300)
def test_hostile_floats_property(cube, option, value):
    with tempfile.TemporaryDirectory() as d:
        out, before = existing(d)
        r = run("plan", cube, *TINY, option, repr(value), "--json", "-o", out)
        assert r.exit_code in (0, 2, 3), f"{option} {value!r}: " + info(r)
        if r.exit_code == 2:
            bad(r, 2, [option.lstrip("-")], out, before)
        else:
            finite_output(r, out)


@pytest.mark.parametrize("dynamics,option", [("double-integrator", "--max-speed"), ("double-integrator", "--max-accel"),
                                              ("double-integrator", "--dt"), ("unicycle", "--max-speed"),
                                              ("unicycle", "--max-turn-rate"), ("unicycle", "--min-turn-radius")])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 0.0, -1.0, 1e-300, 1e-200, 1e300])
def test_hostile_dynamics_floats(tmp_path, dynamics, option, value):
    """The dynamics' speeds, acceleration, turn rate, radius and time step at the edges of floating point
    (a turn rate of 1e-300 once made a kernel's grid loop for ever on overflowed points)."""
    box = write(tmp_path, "box.csv", "x,y\n" + "".join(f"{i / 7 % 1},{i / 11 % 1}\n" for i in range(200)))
    out, before = existing(tmp_path)
    r = run("plan", box, *TINY, "--dynamics", dynamics, option, repr(value), "--json", "-o", out)
    assert r.exit_code in (0, 2, 3), f"{option} {value!r}: " + info(r)
    if r.exit_code == 2:
        bad(r, 2, [option.lstrip("-")], out, before)
    else:
        finite_output(r, out)


@pytest.mark.parametrize("option", ["--max-speed", "--max-climb-rate", "--max-accel", "--max-yaw-rate",
                                    "--max-pitch-rate", "--dt"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 0.0, -1.0, 1e-300, 1e-200,
                                   pytest.param(1e300, marks=pytest.mark.heavy)])  # huge steps: 10-20 s of restoration
def test_hostile_multirotor_floats(cube, tmp_path, option, value):
    """The multirotor's speeds, acceleration, rates and time step at the edges of floating point."""
    out, before = existing(tmp_path)
    r = run("plan", cube, *TINY, "--robot", "multirotor", option, repr(value), "--json", "-o", out)
    assert r.exit_code in (0, 2, 3), f"{option} {value!r}: " + info(r)
    if r.exit_code == 2:
        bad(r, 2, [option.lstrip("-")], out, before)
    else:
        finite_output(r, out)


@pytest.mark.parametrize("value", ["nan,0", "0,inf", "-91,0", "0,91", "10,-10", "5,5", "abc", "1,2,3", ""])
def test_hostile_gimbal_pitch(cube, tmp_path, value):
    out, before = existing(tmp_path)
    bad(run("plan", cube, *TINY, "--robot", "multirotor", "--gimbal-pitch", value, "-o", out), 2,
        ["gimbal-pitch"], out, before)


# ----------------------------------------------------------------------------------- 3 tiny steps


@pytest.mark.parametrize("robot,step", [("point", "1e-6"), ("point", "1e-100"), ("point", "2e-4"),
                                        ("drone", "1e-9")])
def test_tiny_max_step_is_solved(tmp_path, robot, step):
    out = tmp_path / "out.csv"
    r = ok(run("plan", "bunny", *TINY, "--robot", robot, "--max-step", step, "--json", "-o", out))
    m = strict_json(r.stdout)
    assert m["feasible"] is True, m
    finite_csv(out)


# ---------------------------------------------------------------------------- 4 degenerate samples


def test_four_distinct_points_repeated(tmp_path):
    pts = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], float)[np.arange(200) % 4]
    f = write(tmp_path, "four.csv", "x,y\n" + "".join(f"{x},{y}\n" for x, y in pts))
    out, before = existing(tmp_path)
    r = run("plan", f, *TINY, "--json", "-o", out)
    zero_or_two(r, out, before, [("distinct", "duplicate", "repeat", "identical", "same")])


def test_all_rows_the_same_point(tmp_path):
    f = write(tmp_path, "same.csv", "x,y\n" + "0.5,0.25\n" * 200)
    refused(tmp_path, "plan", f, *TINY, needles=[("same point", "identical", "one point", "single point",
                                                   "one distinct", "coincide", "all samples are")])


@pytest.mark.parametrize("scale", [1e300, 1e-200])
def test_extreme_coordinate_scales(tmp_path, scale):
    f = write(tmp_path, "scaled.npy", np.random.default_rng(3).normal(size=(200, 2)) * scale)
    out, before = existing(tmp_path)
    zero_or_two(run("plan", f, *TINY, "--json", "-o", out), out, before)


# ------------------------------------------------------------------------------------------ 5 files


def _rand(shape):
    return np.random.default_rng(4).random(shape)


@pytest.mark.parametrize("name,content,needle", [
    ("flags.npy", _rand((100, 2)) > 0.5, "flags.npy"),
    ("complex.npy", _rand((100, 2)) + 1j * _rand((100, 2)), "complex.npy"),
    ("w.npz", {"samples": _rand((100, 2)), "weights": _rand((10, 10))}, "weights"),
], ids=["bool-npy", "complex-npy", "npz-weights-shape"])
def test_bad_sample_arrays(tmp_path, name, content, needle):
    f = write(tmp_path, name, content)
    refused(tmp_path, "plan", f, *TINY, needles=[needle])


def test_box_spanning_float_max(tmp_path):
    spec = write(tmp_path, "huge.yaml", "domain: {box: {lo: [0, 0], hi: [1e308, 1e308]}}\n")
    out, before = existing(tmp_path)
    zero_or_two(run("plan", "--spec", spec, *TINY, "--json", "-o", out), out, before)


@pytest.mark.parametrize("text,needle", [
    (BOX + "horizon: true\n", "horizon"),
    (BOX + "horizon: 10\nhorizon: 12\n", "horizon"),
], ids=["boolean-horizon", "duplicate-key"])
def test_bad_spec_values(tmp_path, text, needle):
    spec = write(tmp_path, "s.yaml", text)
    refused(tmp_path, "plan", "--spec", spec, *NO_T, needles=[needle])


def test_ragged_drone_start(tmp_path):
    spec = write(tmp_path, "s.yaml", "robot: {start: [[0, 0, 1], [1, 2]]}\n")
    refused(tmp_path, "plan", "bunny", "--robot", "drone", "--spec", spec, *TINY, needles=["start"])


def test_obj_with_inf_vertex(tmp_path):
    f = write(tmp_path, "inf.obj", "v 0 0 0\nv 1 0 0\nv 0 1 inf\nv 1 1 0\nv 0 0 1\nf 1 2 3\nf 2 4 3\nf 1 2 5\n")
    r = refused(tmp_path, "plan", f, *TINY, needles=["inf.obj"])
    assert "RuntimeWarning" not in r.stderr


# ----------------------------------------------------------------------- 6 stored bandwidth in NPZ


@pytest.fixture(scope="module")
def trajectory_npz(tmp_path_factory):
    path = tmp_path_factory.mktemp("traj") / "t.npz"
    ok(run("plan", "bunny", *TINY, "-o", path))
    with np.load(path) as z:
        assert "bandwidth" in z.files, z.files
        return path, {k: z[k] for k in z.files}


@pytest.mark.parametrize("bw", [-1.0, 0.0, math.nan], ids=["minus-one", "zero", "nan"])
def test_evaluate_rejects_stored_bandwidth(tmp_path, trajectory_npz, bw):
    _, arrays = trajectory_npz
    f = tmp_path / "t.npz"
    np.savez(f, **{**arrays, "bandwidth": np.float64(bw)})
    bad(run("evaluate", f, "bunny", "--json"), 2, ["bandwidth"])


# ------------------------------------------------------------------------------------- 7 huge sizes


@pytest.mark.parametrize("horizon", ["1000000000000", "100000000"])
def test_huge_horizon_is_refused_quickly(tmp_path, horizon):
    out, before = existing(tmp_path)
    r = subproc(["plan", "bunny", "--horizon", horizon, "--samples", "200", "--max-iter", "5", "-q", "-o", out],
                timeout=10)
    bad(r, 2, ["memory"], out, before)


# ------------------------------------------------------------------------------------------ 8 writes


def test_unwritable_output_refused_before_solving():
    t0 = time.monotonic()
    r = run("plan", "bunny", "--horizon", "200", "-q", "-o", "/proc/x.csv")
    assert time.monotonic() - t0 < 10, "took too long: the output should be checked before solving"
    bad(r, 2, ["/proc/x.csv"])


def test_unwritable_preview_leaves_output_alone(tmp_path):
    refused(tmp_path, "plan", "bunny", *TINY, "--preview", "/proc/x.png", needles=["/proc/x.png"])


def test_output_folder_missing(tmp_path):
    out = tmp_path / "nope" / "out.csv"
    before = listing(tmp_path)
    bad(run("plan", "bunny", *TINY, "-o", out), 2, ["nope"])
    assert listing(tmp_path) == before


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_stdout_on_a_full_disk():
    with open("/dev/full", "w") as full:
        r = subproc(["plan", "bunny", *TINY, "-o", "-"], timeout=60, stdout=full)
    bad(r, 2, [("no space", "full", "stdout")])


# ---------------------------------------------------------------------------------------- 9 signals


@posix_only
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("delay", [0.3, 2.0], ids=["imports", "solving"])
def test_signal_leaves_output_alone(tmp_path, sig, code, delay):
    if not os.path.exists(EMMD):
        pytest.skip(f"no {EMMD}")
    out, before = existing(tmp_path)
    p = subprocess.Popen([EMMD, "plan", "bunny", "--horizon", "2000", "-o", str(out)],  # long enough to be solving
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    assert p.poll() is None, f"emmd finished (exit {p.returncode}) before the signal at {delay} s"
    p.send_signal(sig)
    r = finished(p, 30, f"emmd after {sig.name}")
    assert "interrupted" in r.stderr, info(r)
    bad(r, code, [], out, before)


# ----------------------------------------------------------------------------------- 10 usage errors


@pytest.mark.parametrize("args,needle", [
    (["--horizonn", "5"], "horizonn"), (["--horizon"], "horizon"),
    (["--robot", "tank"], "tank"), (["--horizon", "abc"], ("abc", "horizon")),
], ids=["unknown-option", "missing-value", "bad-choice", "not-an-integer"])
def test_usage_errors_one_format(tmp_path, args, needle):
    out, before = existing(tmp_path)
    bad(run("plan", "bunny", "-o", out, *args), 2, [needle], out, before, usage=True)


# ------------------------------------------------------------------------- 11 no writes into the package


def _package_folders():
    folders = {Path(importlib.util.find_spec("emmd_cli").origin).parent}
    # emmd_cli.kernels is mapped from the repository's kernels/ in an editable install
    folders.add(Path(importlib.util.find_spec("emmd_cli.kernels").origin).parent)
    return sorted(folders)


def test_no_writes_into_the_installed_package(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    args = ["plan", "bunny", *TINY, "-o", tmp_path / "a.csv"]
    ok(subproc(args, timeout=120, env=env, cwd=tmp_path))  # a first run may fill Numba's cache
    t0 = time.time_ns()
    time.sleep(0.05)
    ok(subproc(args, timeout=120, env=env, cwd=tmp_path))
    # source files are excluded: only an editor writes them, never the CLI
    touched = [str(p) for folder in _package_folders() for p in folder.rglob("*")
               if p.is_file() and p.suffix != ".py" and p.stat().st_mtime_ns > t0]
    assert not touched, f"the second run wrote into the package: {touched[:10]}"


# --- round two: inputs without end, YAML structure, outputs onto inputs, refused arrays ---

POINTS = "x,y\n" + "".join(f"{x:.4f},{y:.4f}\n" for x, y in np.random.default_rng(5).random((100, 2)))
STEPS = "t,x,y\n" + "".join(f"{t},{x:.4f},{y:.4f}\n" for t, (x, y) in enumerate(np.random.default_rng(6).random((100, 2))))
QUICK_JOBS = "defaults: {horizon: 10, samples: 200, max-iter: 5}\n"


def snapshot(folder):
    """Every entry under ``folder``: whether it is a symlink, and its bytes through a link (size and
    modification time for a file over 16 MiB, such as a sparse one; None for anything but a regular
    file, which is never opened)."""
    def content(p):
        if not p.is_file():
            return None
        st = p.stat()
        return (st.st_size, st.st_mtime_ns) if st.st_size > 1 << 24 else p.read_bytes()

    return {p.relative_to(folder).as_posix(): (p.is_symlink(), content(p)) for p in sorted(Path(folder).rglob("*"))}


def untouched(r, folder, before, needles=()):
    """The error contract (exit 2, one ``error:`` line naming ``needles``) and every file under ``folder``
    as it was, byte for byte, with none added."""
    bad(r, 2, needles)
    assert snapshot(folder) == before, f"files under {folder} changed or appeared\n{info(r)}"


def sparse(path, size):
    """A file of ``size`` bytes that takes no disk space (skip where the file system cannot make one)."""
    with open(path, "wb") as fh:
        fh.truncate(size)
    if os.stat(path).st_blocks * 512 > 1 << 20:
        os.unlink(path)
        pytest.skip("no sparse files here")
    return path


# ----------------------------------------------------------------- devices and FIFOs (real processes)

# name: (arguments, standard input, needles); each runs in a folder of its own holding out.csv (ORIGINAL),
# zero.csv -> /dev/zero, t.csv -> /dev/urandom and the FIFO fifo.yaml, which no process opens for writing
ENDLESS = {
    "stdin-is-dev-zero": (["plan", "-", *TINY, "-o", "out.csv"], "/dev/zero", ["stdin", "device"]),
    "input-csv-is-dev-zero": (["plan", "zero.csv", *TINY, "-o", "out.csv"], None, ["zero.csv", "device"]),
    "spec-is-fifo-without-writer": (["plan", "bunny", "--spec", "fifo.yaml", *TINY, "-o", "out.csv"], None,
                                    ["fifo.yaml", "fifo"]),
    "trajectory-is-dev-urandom": (["evaluate", "t.csv", "bunny"], None, ["t.csv", "device"]),
}


@pytest.fixture(scope="module")
def endless(tmp_path_factory):
    """The ENDLESS cases started side by side (each pays the 2 s start-up of the planner's imports; the
    cases run while the other tests do): name -> (process, folder, listing before)."""
    if not os.path.exists(EMMD):
        pytest.skip(f"no {EMMD}")
    if not hasattr(os, "mkfifo") or not os.path.exists("/dev/zero") or not os.path.exists("/dev/urandom"):
        pytest.skip("needs /dev/zero, /dev/urandom and FIFOs")
    procs = {}
    for name, (args, stdin, _) in ENDLESS.items():
        folder = tmp_path_factory.mktemp(name)
        (folder / "out.csv").write_bytes(ORIGINAL)
        (folder / "zero.csv").symlink_to("/dev/zero")
        (folder / "t.csv").symlink_to("/dev/urandom")
        os.mkfifo(folder / "fifo.yaml")
        before = listing(folder)
        with open(stdin or os.devnull, "rb") as fh:
            procs[name] = (subprocess.Popen([EMMD, *args], cwd=folder, stdin=fh, stdout=subprocess.PIPE,
                                            stderr=subprocess.PIPE, text=True), folder, before)
    yield procs
    for p, _, _ in procs.values():
        if p.poll() is None:
            p.kill()
            p.communicate()


@posix_only
@pytest.mark.parametrize("name", list(ENDLESS))
def test_devices_and_fifos_are_refused(endless, name):
    p, folder, before = endless[name]
    r = finished(p, 60, f"{name}: emmd")
    bad(r, 2, ENDLESS[name][2], folder / "out.csv", before)


# --------------------------------------------------------------------------- files over the byte limits

GIB2 = text_module.MAX_INPUT_BYTES + 1  # one byte over the limit of an input file
HUGE = {  # name: (file made sparse, its size, arguments, needles); every file name is relative to the test's folder
    "samples-csv": ("big.csv", GIB2, ["plan", "big.csv", *TINY], ["big.csv", "2 GiB"]),
    "samples-npy": ("big.npy", GIB2, ["plan", "big.npy", *TINY], ["big.npy", "2 GiB"]),
    "mesh-before-the-cache-hashes-it": ("big.stl", GIB2, ["plan", "big.stl", *TINY], ["big.stl", "2 GiB"]),
    "spec": ("big.yaml", spec_module.MAX_YAML_BYTES + 1, ["plan", "bunny", "--spec", "big.yaml", *TINY],
             ["big.yaml", "1 MiB"]),
    "trajectory-npz": ("big.npz", GIB2, ["evaluate", "big.npz", "bunny"], ["big.npz", "2 GiB"]),
    "jobs-file": ("big.yaml", GIB2, ["batch", "big.yaml", "-d", "runs"], ["big.yaml", "2 GiB"]),
    "batch-job-input": ("big.csv", GIB2, ["batch", "jobs.yaml", "-d", "runs"], ["jobs[0]", "big.csv", "2 GiB"]),
    "batch-sweep-input": ("big.csv", GIB2, ["batch", "sweep.yaml", "-d", "runs"], ["sweep.input[1]", "big.csv"]),
}


@pytest.mark.parametrize("name", list(HUGE))
def test_file_over_the_byte_limit(tmp_path, monkeypatch, name):
    filename, size, args, needles = HUGE[name]
    monkeypatch.chdir(tmp_path)
    sparse(tmp_path / filename, size)
    write(tmp_path, "jobs.yaml", QUICK_JOBS + "jobs:\n  - {input: big.csv}\n")
    write(tmp_path, "sweep.yaml", QUICK_JOBS + "sweep: {input: [bunny, big.csv]}\njobs:\n  - {input: bunny}\n")
    (tmp_path / "out.csv").write_bytes(ORIGINAL)
    before = snapshot(tmp_path)
    r = run(*args, *(["-o", "out.csv"] if args[0] == "plan" else []))
    untouched(r, tmp_path, before, needles)


@pytest.mark.parametrize("size,code", [(900, 0), (1100, 2)], ids=["under", "over"])
def test_stdin_byte_limit(tmp_path, monkeypatch, size, code):
    monkeypatch.setattr(text_module, "MAX_INPUT_BYTES", 1000)
    data = POINTS[:size]
    data = data[:data.rindex("\n") + 1] + ("#" * (size - data.rindex("\n") - 2) + "\n" if code == 2 else "")
    out, before = existing(tmp_path)
    r = run("plan", "-", *TINY, "-o", out, input=data)
    if code == 0:
        ok(r)
        finite_csv(out)
    else:
        bad(r, 2, ["stdin", "1000 bytes"], out, before)


@pytest.mark.parametrize("limit,value", [("MAX_CSV_ROWS", 50), ("MAX_CSV_VALUES", 150)], ids=["rows", "values"])
@pytest.mark.parametrize("command", ["plan-samples", "evaluate-trajectory"])
def test_csv_over_the_row_limits(tmp_path, monkeypatch, limit, value, command):
    monkeypatch.setattr(text_module, limit, value)
    pts, steps = write(tmp_path, "pts.csv", POINTS), write(tmp_path, "steps.csv", STEPS)
    if command == "plan-samples":
        refused(tmp_path, "plan", pts, *TINY, needles=["pts.csv", f"{value:,}"])
    else:
        bad(run("evaluate", steps, "--samples", pts), 2, ["steps.csv", f"{value:,}"])


# ---------------------------------------------------------------------------------------- YAML structure

DEEP = "[" * 10_000 + "]" * 10_000
LAUGHS = "".join(f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}" if i else "x"] * 10) + "]\n" for i in range(10))
YAML_STRUCTURE = {  # name: (spec text, needles); the message gives the path of the offending key
    "flow-10000-deep": (BOX + f"robot: {{start: [0, 0, {DEEP}]}}\n", ["robot.start[2][0][0]", "64"]),
    "block-100-deep": (BOX + "".join(f"{'  ' * i}k{i}:\n" for i in range(99)) + "  " * 99 + "k99: 1\n",
                       ["k0.k1.k2", "64"]),
    "list-key": (BOX + "utility:\n  - {type: uniform, ? [1, 2] : 3}\n", ["utility[0].{key}", "string", "sequence"]),
    "int-key": (BOX + "robot: {1: [0, 0]}\n", ["robot.{key}", "string", "int"]),
    "null-key": (BOX + "sampling: {~: 3}\n", ["sampling.{key}", "string", "null"]),
    "merge-key": (BOX + "base: &b {horizon: 10}\n<<: *b\n", ["{key}", "merge"]),
    "billion-laughs": (BOX + LAUGHS, ["100,000", "alias"]),
    "alias-inside-itself": (BOX + "robot: &r {start: [0, 0, *r]}\n", ["robot.start[2].start[2]", "64"]),
}


@pytest.mark.parametrize("name", list(YAML_STRUCTURE))
def test_spec_structure(tmp_path, name):
    text, needles = YAML_STRUCTURE[name]
    spec = write(tmp_path, "s.yaml", text)
    t0 = time.monotonic()
    refused(tmp_path, "plan", "--spec", spec, *TINY, needles=["s.yaml", *needles])
    assert time.monotonic() - t0 < 10, f"{name} took {time.monotonic() - t0:.1f} s to refuse"


@pytest.mark.parametrize("name", ["flow-10000-deep", "list-key", "billion-laughs"])
def test_jobs_structure(tmp_path, name):
    text, needles = YAML_STRUCTURE[name]
    body = {"flow-10000-deep": f"jobs:\n  - {{input: bunny, horizon: {DEEP}}}\n",
            "list-key": "jobs:\n  - {input: bunny, ? [1, 2] : 3}\n",
            "billion-laughs": LAUGHS + "jobs:\n  - {input: bunny}\n"}[name]
    path = {"flow-10000-deep": "jobs[0].horizon[0][0]", "list-key": "jobs[0].{key}", "billion-laughs": "100,000"}[name]
    jobs = write(tmp_path, "JOBS.yaml", body)
    bad(run("batch", jobs, "-d", tmp_path / "runs"), 2, ["JOBS.yaml", path])
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("what", ["spec", "jobs"])
def test_yaml_over_the_size_limits(tmp_path, monkeypatch, what):
    """Bytes at the real limit (1 MiB); nodes at a lowered one (100,000 take PyYAML seconds to compose)."""
    filler = "#" * 99 + "\n"
    huge = filler * (spec_module.MAX_YAML_BYTES // len(filler) + 1)
    if what == "spec":
        refused(tmp_path, "plan", "--spec", write(tmp_path, "s.yaml", BOX + huge), *TINY, needles=["s.yaml", "1 MiB"])
        monkeypatch.setattr(spec_module, "MAX_YAML_NODES", 500)
        long = BOX + "robot: {start: [" + ", ".join(["0"] * 1000) + "]}\n"
        refused(tmp_path, "plan", "--spec", write(tmp_path, "s.yaml", long), *TINY, needles=["s.yaml", "500 values"])
    else:
        jobs = write(tmp_path, "JOBS.yaml", QUICK_JOBS + "jobs:\n  - {input: bunny}\n" + huge)
        bad(run("batch", jobs, "-d", tmp_path / "runs"), 2, ["JOBS.yaml", "1 MiB"])
        monkeypatch.setattr(spec_module, "MAX_YAML_NODES", 500)
        jobs = write(tmp_path, "JOBS.yaml", "jobs:\n" + "  - {input: bunny}\n" * 300)
        bad(run("batch", jobs, "-d", tmp_path / "runs"), 2, ["JOBS.yaml", "500 values"])
        assert not (tmp_path / "runs").exists()


# ---------------------------------------------------------------------------------- outputs onto inputs


FLOWN = "t,x,y\n0,0.2,0.2\n1,0.3,0.3\n2,0.4,0.35\n"


def _user_files(folder):
    """A sample CSV and NPZ, a spec (named .csv, which a spec may be), a trajectory NPZ and flown logs (CSV,
    NPZ); links to them."""
    folder = Path(folder)
    write(folder, "pts.csv", POINTS)
    np.savez(folder / "pts.npz", samples=np.random.default_rng(7).random((100, 2)))
    write(folder, "spec.csv", BOX)
    np.savez(folder / "t.npz", kind=np.array("point"), trajectory=np.random.default_rng(8).random((10, 2)),
             bandwidth=np.float64(0.2))
    (folder / "link.csv").symlink_to("pts.csv")
    os.link(folder / "pts.csv", folder / "hard.csv")
    os.link(folder / "pts.csv", folder / "view.png")
    (folder / "traj.png").symlink_to("t.npz")
    write(folder, "names_pts.yaml", "domain: {points: pts.csv}\n")
    write(folder, "box.yaml", BOX)
    write(folder, "flown.csv", FLOWN)
    np.savez(folder / "flown.npz", kind=np.array("point"), trajectory=np.array([[0.2, 0.2], [0.3, 0.3]]))
    (folder / "flown_link.csv").symlink_to("flown.csv")
    os.link(folder / "flown.csv", folder / "flown_hard.csv")


ONTO_INPUT = {
    "plan-csv-onto-input": ["plan", "pts.csv", *TINY, "-o", "pts.csv"],
    "plan-npz-onto-input": ["plan", "pts.npz", *TINY, "-o", "pts.npz"],
    "plan-onto-input-spelt-otherwise": ["plan", "pts.csv", *TINY, "-o", "./pts.csv"],
    "plan-onto-input-through-symlink": ["plan", "pts.csv", *TINY, "-o", "link.csv"],
    "plan-onto-input-through-hard-link": ["plan", "pts.csv", *TINY, "-o", "hard.csv"],
    "plan-onto-spec": ["plan", "--spec", "spec.csv", *TINY, "-o", "spec.csv"],
    "plan-preview-onto-input": ["plan", "pts.csv", *TINY, "-o", "new.csv", "--preview", "view.png"],
    "plan-onto-the-spec-domain": ["plan", "--spec", "names_pts.yaml", *TINY, "-o", "pts.csv"],
    "compare-preview-onto-the-spec-domain": ["compare", "--spec", "names_pts.yaml", "--preview", "view.png",
                                             "--methods", "tsp"],
    "sample-csv-onto-input": ["sample", "pts.csv", "-o", "pts.csv"],
    "sample-npz-onto-input": ["sample", "pts.npz", "-o", "pts.npz"],
    "render-onto-trajectory": ["render", "t.npz", "-o", "traj.png"],
    "render-onto-input": ["render", "t.npz", "pts.csv", "-o", "view.png"],
    "plan-onto-flown-csv": ["plan", "--spec", "box.yaml", *TINY, "--flown", "flown.csv", "-o", "flown.csv"],
    "plan-onto-flown-npz": ["plan", "--spec", "box.yaml", *TINY, "--flown", "flown.npz", "-o", "flown.npz"],
    "plan-onto-flown-symlink": ["plan", "--spec", "box.yaml", *TINY, "--flown", "flown_link.csv", "-o",
                                "flown.csv"],
    "plan-onto-flown-hard-link": ["plan", "--spec", "box.yaml", *TINY, "--flown", "flown.csv", "-o",
                                  "flown_hard.csv"],
    "replan-onto-spec": ["replan", "--spec", "spec.csv", "--simulate", "20", "--window", "10", "--samples", "200",
                         "-o", "spec.csv"],
}


@pytest.mark.parametrize("name", list(ONTO_INPUT))
def test_output_onto_an_input(tmp_path, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    _user_files(tmp_path)
    before = snapshot(tmp_path)
    untouched(run(*ONTO_INPUT[name]), tmp_path, before, ["also an input"])


# --------------------------------------------------------------------------------------- refused arrays

REFUSED_TRAJECTORIES = {  # name: (file, content, needles)
    "npz-complex": ("c.npz", {"kind": np.array("point"), "trajectory": _rand((10, 2)) + 1j * _rand((10, 2))},
                    ["c.npz", "complex"]),
    "npz-boolean": ("b.npz", {"kind": np.array("point"), "trajectory": _rand((10, 2)) > 0.5}, ["b.npz", "boolean"]),
    "npz-complex-bandwidth": ("w.npz", {"trajectory": _rand((10, 2)), "bandwidth": np.complex128(0.2 + 1j)},
                              ["w.npz", "bandwidth", "complex"]),
    "csv-nan-agent": ("a.csv", "agent,t,x,y\n0,0,0.1,0.1\n0,1,0.2,0.2\nnan,0,0.3,0.3\nnan,1,0.4,0.4\n",
                      ["a.csv", "nan", "agent"]),  # NaN was cast to an agent of its own
    "csv-fractional-agent": ("f.csv", "agent,t,x,y\n0,0,0.1,0.1\n0.5,0,0.2,0.2\n", ["f.csv", "agent", "whole"]),
    "csv-repeated-x": ("r.csv", "t,x,y,x\n0,0.1,0.1,5\n1,0.2,0.2,5\n", ["r.csv", "repeated", "x"]),
}


@pytest.mark.parametrize("command", ["evaluate", "render"])
@pytest.mark.parametrize("name", list(REFUSED_TRAJECTORIES))
def test_refused_trajectory_arrays(tmp_path, name, command):
    filename, content, needles = REFUSED_TRAJECTORIES[name]
    traj, pts = write(tmp_path, filename, content), write(tmp_path, "pts.csv", POINTS)
    before = snapshot(tmp_path)
    args = ["evaluate", traj, "--samples", pts] if command == "evaluate" else ["render", traj, pts, "-o",
                                                                               tmp_path / "p.png"]
    untouched(run(*args), tmp_path, before, needles)


# ------------------------------------------------------------------------------------ batch sweep values


@pytest.mark.parametrize("sweep,needles", [
    ("{input: [pts.csv, nope.csv]}", ["sweep.input[1]", "nope.csv"]),
    ("{input: ['-']}", ["sweep.input[0]", "standard input"]),
    ("{spec: [nope.yaml]}", ["sweep.spec[0]", "nope.yaml"]),
], ids=["missing-input", "stdin-input", "missing-spec"])
def test_sweep_values_checked_before_any_job(tmp_path, sweep, needles):
    write(tmp_path, "pts.csv", POINTS)
    jobs = write(tmp_path, "JOBS.yaml", QUICK_JOBS + f"sweep: {sweep}\njobs:\n  - {{input: pts.csv}}\n")
    before = snapshot(tmp_path)
    untouched(run("batch", jobs, "-d", tmp_path / "runs"), tmp_path, before, needles)


# --- round two: time limits, numbers at the edge, a failing stdout, batch runs, signals inside kernels ---


def test_time_limit_stops_and_restores_honestly(tmp_path):
    """A solve past its --time-limit stops, restores and says so; the exit code follows the exact verdict."""
    t0 = time.monotonic()
    r = run("plan", "bunny", "--horizon", "400", "--time-limit", "0.2", "--json", "-o", tmp_path / "p.csv", "-q")
    assert time.monotonic() - t0 < 60
    assert r.exit_code in (0, 3), info(r)
    m = json.loads(r.stdout)
    assert m["stop_reason"] == "time limit" and m["config"]["time_limit"] == 0.2
    assert (r.exit_code == 0) == m["feasible"]


def test_an_evaluation_longer_than_the_time_limit_is_refused(tmp_path):
    """One evaluation of the objective outlasts its share of the time limit (thousands of agents; here a tiny
    limit), so no solve can get anywhere within it: the evaluation stops between row ranges, exit 2."""
    t0 = time.monotonic()
    r = run("plan", "bunny", "--agents", "2", "--horizon", "600", "--time-limit", "1e-6", "-o", tmp_path / "p.csv")
    assert time.monotonic() - t0 < 60
    assert r.exit_code == 2 and "one evaluation of the objective (1200 points" in r.stderr, info(r)
    assert not (tmp_path / "p.csv").exists()


def test_default_time_limit_grows_with_the_problem(tmp_path):
    from emmd_cli import defaults
    from emmd_cli.planner import PlanRequest, build_problem

    small = build_problem(PlanRequest(input="bunny", horizon=10, samples=200)).solver.time_limit
    large = build_problem(PlanRequest(input="bunny", horizon=200, samples=2000)).solver.time_limit
    assert defaults.TIME_LIMIT_BASE < small < large


@pytest.mark.parametrize("value", ["1e-300", "5e-324", "1e-12"])
@pytest.mark.parametrize("robot,option", [("drone", "--standoff"), ("drone", "--clearance"), ("drone", "--max-step"),
                                          ("panda", "--clearance"), ("point", "--standoff"), ("point", "--bandwidth"),
                                          ("drone", "--bandwidth"), ("drone", "--max-turn")])
def test_zero_like_lengths_and_angles(tmp_path, robot, option, value):
    """Denormal and zero-like lengths, bandwidths and angles: exit 2 naming the allowed range, or a plan."""
    where = ["--spec", "panda_box"] if robot == "panda" else ["bunny"]
    r = run("plan", *where, "--robot", robot, option, value, *TINY, "-o", tmp_path / "p.csv")
    if r.exit_code == 2:
        bad(r, 2, [(option.lstrip("-"), "range")])
    else:
        ok(r, r.exit_code if r.exit_code == 3 else 0)


@pytest.mark.parametrize("text,needle", [
    ("rotation_bandwidth: 1.0e-200\n", "rotation_bandwidth"),
    ("rotation_bandwidth: 1.0e+200\n", "rotation_bandwidth"),
])
def test_zero_like_rotation_bandwidth(tmp_path, text, needle):
    spec = tmp_path / "s.yaml"
    spec.write_text(text)
    refused(tmp_path, "plan", "bunny", "--robot", "drone", "--spec", spec, *TINY, needles=[needle])


def test_huge_camera_offset(tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text("domain: {mesh: ../x.stl}\n".replace("../x.stl", str(Path(__file__).resolve().parents[2]
                                                                      / "examples" / "box_025.stl"))
                    + "robot: {object_pose: [0.5, 0, 0.2, 1, 0, 0, 0], camera_offset: [1.0e+300, 0, 0]}\n")
    refused(tmp_path, "plan", "--robot", "panda", "--spec", spec, *TINY, needles=["camera_offset"])


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_full_stdout_leaves_every_output_as_it_was(tmp_path):
    """--json onto a full device: exit 2, and the existing -o file and preview are untouched."""
    out, before = existing(tmp_path)
    with open("/dev/full", "w") as full:
        r = subprocess.run([EMMD, "plan", "bunny", *TINY, "-o", str(out), "--json"], stdout=full,
                           stderr=subprocess.PIPE, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and "error:" in r.stderr
    assert out.read_bytes() == ORIGINAL and listing(tmp_path) == before


BATCH = "jobs:\n  - {name: a, input: bunny, horizon: 10, samples: 100, max-iter: 5}\n"


def _finished_batch(tmp_path):
    jobs = tmp_path / "jobs.yaml"
    jobs.write_text(BATCH)
    out = tmp_path / "out"
    ok(run("batch", jobs, "--out-dir", out, "-q"))
    return jobs, out, {p.name: p.read_bytes() for p in out.iterdir()}


def test_batch_with_a_dead_scheduler_keeps_the_finished_run(tmp_path):
    pytest.importorskip("distributed")
    jobs, out, before = _finished_batch(tmp_path)
    r = run("batch", jobs, "--out-dir", out, "--scheduler", "tcp://127.0.0.1:9", "-q")
    assert r.exit_code == 2 and "scheduler" in r.stderr, info(r)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


@pytest.mark.parametrize("record", ["[1, 2]", '"text"', "[" * 10000 + "]" * 10000, "{"])
def test_resume_over_an_unreadable_record_runs_the_job_again(tmp_path, record):
    jobs, out, _ = _finished_batch(tmp_path)
    rec = next(out.glob("*a.job.json"))  # the record of job a (its name prefixed by its index)
    rec.write_text(record)
    ok(run("batch", jobs, "--out-dir", out, "--resume", "-q"))
    assert json.loads(rec.read_text())["status"] == "ok"


def _tree(pid):
    from emmd_cli.cli.batch import _descendants

    return _descendants(pid)


@posix_only
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
def test_interrupted_batch_leaves_no_process_and_keeps_finished_jobs(tmp_path, sig, code):
    jobs = tmp_path / "jobs.yaml"
    jobs.write_text("jobs:\n" + "".join(f"  - {{name: j{i}, input: bunny, horizon: {h}}}\n"
                                        for i, h in enumerate([10, 3000, 3000, 3000])))
    out = tmp_path / "out"
    p = subprocess.Popen([EMMD, "batch", str(jobs), "--out-dir", str(out), "--workers", "2", "-q"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 50
    while not list(out.glob("*j0.job.json")) and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.1)
    kept = {f.name: f.read_bytes() for f in out.glob("*j0.*")}
    family = _tree(p.pid)
    assert p.poll() is None and family, "the batch ended before the signal"
    p.send_signal(sig)
    r = finished(p, 30, f"emmd batch after {sig.name}")
    assert r.exit_code == code, r.stderr
    time.sleep(0.5)
    alive = [pid for pid in family if os.path.exists(f"/proc/{pid}") and
             Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"]
    assert not alive, f"processes of the batch survive: {alive}"
    assert kept and {f.name: f.read_bytes() for f in out.glob("*j0.*")} == kept
    assert not list(out.glob(".*.tmp"))


@posix_only
def test_sigterm_inside_a_long_kernel_call_ends_within_a_second(tmp_path):
    """One kernel call of many seconds (the self term of 100,000 points that all see each other): the
    watchdog ends the process at once, not when the call returns."""
    code = ("import sys, time, numpy as np; from emmd_cli import signals; signals.install();"
            "from emmd_cli.objective import EMMD;"
            "rng = np.random.default_rng(0); W = rng.random((20000, 3)); X = rng.random((100000, 3));"
            "obj = EMMD(W, np.full(len(W), 1 / len(W)), 10.0); obj.value_grad(X[:10]);"
            "print('ready', flush=True); obj.value_grad(X); print('returned', flush=True)")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(0.5)
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    r = finished(p, 60, "the kernel call after SIGTERM")
    assert r.exit_code == 143 and "returned" not in r.stdout, info(r)
    assert time.monotonic() - t0 < 1.5


# ================================================================================== round three
# The newer surfaces: flown logs, replanning (--serve, --simulate), exports and batch (issue 38).



def test_every_file_read_is_guarded_when_written(tmp_path, monkeypatch):
    """The last line of defence: an output naming any file the command read (by device and inode) is refused
    at the write, even where the command's own early check does not list that input."""
    from emmd_cli import io as io_module, text as text_module_

    monkeypatch.chdir(tmp_path)
    write(tmp_path, "a.csv", POINTS)
    os.link(tmp_path / "a.csv", tmp_path / "b.csv")
    text_module_.forget_reads()
    text_module_.read_text("a.csv")
    with pytest.raises(Exception, match="also an input"):
        io_module.atomic_write("b.csv", lambda fh: fh.write(b"x"))
    assert (tmp_path / "a.csv").read_text() == POINTS and not list(tmp_path.glob(".b.csv*"))


def _serve(tmp_path, lines, window="5"):
    spec = write(tmp_path, "box.yaml", BOX)
    t0 = time.monotonic()
    r = run("replan", "--spec", spec, "--serve", "--window", window, "--samples", "200", "--iterations", "5",
            input="".join(line + "\n" for line in lines))
    assert r.exit_code == 0, info(r)
    answers = [json.loads(a) for a in r.stdout.splitlines()]
    assert len(answers) == len(lines), info(r)
    return answers, time.monotonic() - t0


GOOD = json.dumps({"executed": [[0.5, 0.5]]})
SERVE_REFUSED = {  # message -> a word the error names
    "arrays-100000-deep": ("[" * 100_000 + "]" * 100_000, "deep"),
    "objects-5000-deep": ('{"a":' * 5000 + "1" + "}" * 5000, "deep"),
    "state-at-1e29": (json.dumps({"executed": [[1e29, 0.5]]}), "outside"),
    "weights-without-samples": (json.dumps({"weights": [1.0, 2.0]}), "samples"),
    "negative-weights": (json.dumps({"samples": [[0.1, 0.1], [0.2, 0.2]], "weights": [1, -2]}), "non-negative"),
    "booleans-as-coordinates": (json.dumps({"executed": [[True, False]]}), "not a number"),
    "duplicate-key": ('{"executed": [[0.5, 0.5]], "executed": [[0.6, 0.6]]}', "twice"),
    "nan": ('{"executed": [[NaN, 0.5]]}', "NaN"),
    "too-many-states": (json.dumps({"executed": [[0.5, 0.5]] * 100_000}), "more than"),
    "huge-integer": ('{"executed": [[1' + "0" * 400 + ', 0.5]]}', "finite"),
    "ragged": (json.dumps({"executed": [[0.5, 0.5], [0.5]]}), "list of states"),
}


def test_serve_refuses_each_bad_message_and_goes_on(tmp_path):
    """Every bad message gets one {"error": ...} naming its cause; the loop answers the next good one; the whole
    exchange (one deep and one 100,000-state message among them) takes well under a minute."""
    names = list(SERVE_REFUSED)
    lines = [GOOD] + [SERVE_REFUSED[n][0] for n in names] + [GOOD]
    answers, seconds = _serve(tmp_path, lines)
    assert "window" in answers[0] and "window" in answers[-1]
    for name, answer in zip(names, answers[1:-1]):
        assert set(answer) == {"error"}, (name, answer)
        assert SERVE_REFUSED[name][1].lower() in answer["error"].lower(), (name, answer)
    assert seconds < 60


def test_serve_message_longer_than_the_line_limit(tmp_path, monkeypatch):
    from emmd_cli.cli import replan as replan_cli

    monkeypatch.setattr(replan_cli, "MAX_LINE_BYTES", 1000)
    answers, _ = _serve(tmp_path, [json.dumps({"executed": [[0.5, 0.5]] * 200}), GOOD])
    assert "longer than" in answers[0]["error"] and "window" in answers[1]


def test_serve_history_sums_match_a_plain_reference(tmp_path):
    """The executed states' kernel sums, now added a batch at a time, equal the pairwise NumPy sums."""
    from emmd_cli.pipelines.replan import Replanner
    from emmd_cli.planner import PlanRequest, build_problem

    spec = write(tmp_path, "box.yaml", BOX)
    loop = Replanner(build_problem(PlanRequest(spec=str(spec), horizon=6, samples=200)), 5, 5)
    X = np.random.default_rng(3).random((37, 2))
    loop.execute(X[:20])
    loop.execute(X[20:])
    s = loop.problem.sigma
    K = np.exp(-0.5 * np.sum((X[:, None] - X[None]) ** 2, axis=2) / s ** 2)
    C = np.exp(-0.5 * np.sum((X[:, None] - loop.samples[None]) ** 2, axis=2) / s ** 2) @ loop.weights
    assert loop._self_h == pytest.approx(K.sum(), rel=1e-9)
    assert loop._cross_h == pytest.approx(C.sum(), rel=1e-9)


def _stored_plan(tmp_path, name="p.npz", robot=()):
    path = tmp_path / name
    domain = ["bunny"] if robot else ["--spec", write(tmp_path, "box.yaml", BOX)]  # a camera robot needs a mesh
    ok(run("plan", *domain, *TINY, *robot, "-o", path))
    return dict(np.load(path))


def _with(base, path, **changes):
    np.savez(path, **{**base, **{k: (np.array(json.dumps(v)) if k == "config_json" else v)
                                 for k, v in changes.items()}})
    return path


CORRUPT_PLANS = {  # name -> (changes to the stored plan, a word the error names)
    "config-a-list": (dict(config_json=[1, 2]), "mapping"),
    "zone-a-string": (dict(config_json={"airspace": {"keep_out": ["abc"]}}), "zones"),
    "nan-radius": (dict(config_json={"airspace": {"keep_out": [{"cylinder": {"center": [0, 0], "radius": "NaN",
                                                                               "z": [0, 1]}}]}}), "radius"),
    "two-vertex-fence": (dict(config_json={"airspace": {"geofence": {"polygon": [[0, 0], [1, 1]]}}}), "polygon"),
    "3000-zones": (dict(config_json={"airspace": {"keep_out": [{"box": {"lo": [0, 0], "hi": [0.1, 0.1]}}] * 3000}}),
                   "1000"),
    "coordinate-1e300": (dict(trajectory=np.array([[0.2, 0.2], [1e300, 0.3], [0.4, 0.4]])), "1e+300"),
    "coordinate-nan": (dict(trajectory=np.array([[0.2, 0.2], [np.nan, 0.3], [0.4, 0.4]])), "finite"),
}


@pytest.mark.parametrize("suffix", [".plan", ".waypoints", ".kmz"])
@pytest.mark.parametrize("name", list(CORRUPT_PLANS))
def test_export_refuses_a_corrupt_stored_plan(tmp_path, name, suffix):
    base = _stored_plan(tmp_path)
    changes, needle = CORRUPT_PLANS[name]
    plan = _with(base, tmp_path / "bad.npz", **changes)
    before = snapshot(tmp_path)
    untouched(run("export", plan, "-o", tmp_path / f"m{suffix}", "--origin", "47,8,400"), tmp_path, before, [needle])


def test_export_refuses_a_gimbal_past_straight_down(tmp_path):
    base = _stored_plan(tmp_path, robot=("--robot", "multirotor"))
    gimbal = base["gimbal"].copy()
    gimbal[..., 1] = 5.0  # radians: 286.5 degrees
    plan = _with(base, tmp_path / "bad.npz", gimbal=gimbal)
    before = snapshot(tmp_path)
    untouched(run("export", plan, "-o", tmp_path / "m.plan", "--origin", "47,8,400"), tmp_path, before, ["pitch"])


def _bounded_mission(path):
    """Every number of an exported .plan or .waypoints finite, latitudes and longitudes in range."""
    if path.suffix == ".plan":
        doc = strict_json(path.read_text())
        for item in doc["mission"]["items"]:
            params = [p for p in item["params"] if p is not None]
            assert all(math.isfinite(p) for p in params), item
            if item["command"] == 16:
                lat, lon = item["params"][4], item["params"][5]
                assert abs(lat) <= 90 and abs(lon) <= 180, item
    else:
        for row in path.read_text().splitlines()[1:]:
            values = [float(v) for v in row.split("\t")]
            assert all(math.isfinite(v) for v in values), row
            assert abs(values[8]) <= 90 and abs(values[9]) <= 180, row


EXTREME = st.one_of(st.sampled_from([0.0, -1.0, 1e-300, 1e8, 1e12, 1e300, -1e300, math.nan, math.inf]),
                    st.floats(min_value=-1e6, max_value=1e6))
CONFIGS = st.one_of(
    st.none(), st.integers(), st.text(max_size=5), st.lists(st.integers(), max_size=3),
    st.fixed_dictionaries({"airspace": st.one_of(
        st.none(), st.text(max_size=3), st.lists(st.integers(), max_size=2),
        st.fixed_dictionaries({"keep_out": st.lists(st.one_of(
            st.text(max_size=3),
            st.fixed_dictionaries({"box": st.fixed_dictionaries({"lo": st.lists(EXTREME, min_size=2, max_size=3),
                                                                 "hi": st.lists(EXTREME, min_size=2, max_size=3)})}),
            st.fixed_dictionaries({"cylinder": st.fixed_dictionaries({"center": st.lists(EXTREME, min_size=2,
                                                                                         max_size=2),
                                                                      "radius": EXTREME,
                                                                      "z": st.lists(EXTREME, min_size=2,
                                                                                    max_size=2)})})), max_size=3),
            "geofence": st.one_of(st.none(), st.fixed_dictionaries({"polygon": st.lists(
                st.lists(EXTREME, min_size=2, max_size=2), max_size=4)}))}))}))


@pytest.fixture(scope="module")
def stored_plans(tmp_path_factory):
    folder = tmp_path_factory.mktemp("stored")
    return folder, _stored_plan(folder), _stored_plan(folder, "m.npz", ("--robot", "multirotor"))


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_export_and_evaluate_property(stored_plans, data):
    """Random, corrupt and extreme plans into export and evaluate: exit 0 with a mission whose every number is
    finite and in range (a score of finite numbers), or exit 2 with one error line; never anything else."""
    folder, point, multirotor = stored_plans
    base = dict(data.draw(st.sampled_from([point, multirotor])))
    T = base["trajectory"].shape[0]
    traj = base["trajectory"].copy()
    for _ in range(data.draw(st.integers(0, 3))):
        traj[data.draw(st.integers(0, T - 1)), data.draw(st.integers(0, traj.shape[1] - 1))] = data.draw(EXTREME)
    changes = {"trajectory": traj, "config_json": data.draw(CONFIGS)}
    if "gimbal" in base and data.draw(st.booleans()):
        g = base["gimbal"].copy()
        g[data.draw(st.integers(0, T - 1)), 1] = data.draw(EXTREME)
        changes["gimbal"] = g
    if data.draw(st.booleans()):
        changes["dt"] = np.float64(data.draw(EXTREME))
    plan = _with(base, folder / "x.npz", **changes)
    out = folder / f"x{data.draw(st.sampled_from(['.plan', '.waypoints', '.kmz', '.geojson']))}"
    out.unlink(missing_ok=True)
    r = run("export", plan, "-o", out, "--origin", "47,8,400", "-q")
    assert r.exit_code in (0, 2), info(r)
    if r.exit_code == 2:
        bad(r, 2)
        assert not out.exists()
    elif out.suffix in (".plan", ".waypoints"):
        _bounded_mission(out)
    r = run("evaluate", plan, "--json")
    assert r.exit_code in (0, 2), info(r)
    if r.exit_code == 0:
        strict_json(r.stdout)
    else:
        bad(r, 2)


def test_batch_takes_list_options_in_the_command_line_forms(tmp_path):
    from emmd_cli.cli.app import app
    from emmd_cli.cli.batch import request
    from emmd_cli.cli.jobs import load_jobs
    import typer

    command = typer.main.get_command(app).commands["plan"]
    jobs = load_jobs("jobs:\n  - {input: bunny, robot: multirotor, home: [30, -60, 10], gimbal-pitch: '-90,30'}\n"
                     "  - {input: bunny, robot: multirotor, home: '30,-60,10', gimbal-pitch: [-90, 30]}\n",
                     command, tmp_path)
    for job in jobs:
        req = request(job.options)
        assert req.home == (30.0, -60.0, 10.0) and req.gimbal_pitch == (-90.0, 30.0)


def test_batch_checks_every_job_before_any_runs(tmp_path):
    jobs = write(tmp_path, "jobs.yaml", QUICK_JOBS + "jobs:\n  - {input: bunny}\n  - {input: bunny, max-speed: -1}\n")
    before = snapshot(tmp_path)
    untouched(run("batch", jobs, "-d", tmp_path / "out", "-q"), tmp_path, before, ["jobs[1]", "max-speed"])


def test_batch_of_1e8_jobs_is_refused_at_once(tmp_path):
    sweep = "".join(f"  {k}: [{', '.join(str(i + 2) for i in range(100))}]\n"
                    for k in ("seed", "horizon", "samples", "max-iter"))
    jobs = write(tmp_path, "jobs.yaml", "jobs: [{input: bunny}]\nsweep:\n" + sweep)
    t0 = time.monotonic()
    before = snapshot(tmp_path)
    untouched(run("batch", jobs, "-d", tmp_path / "out", "-q"), tmp_path, before, ["100000000 jobs"])
    assert time.monotonic() - t0 < 30


UP_FRONT = {  # name -> (arguments, files, a word the error names)
    "flown-ends-outside-the-bounds": (["plan", "--spec", "box.yaml", *TINY, "--flown", "out.csv"],
                                      {"out.csv": "t,x,y\n0,0.2,0.2\n1,1.3,0.3\n"}, "outside the robot bounds"),
    "flown-5000-km-away": (["plan", "--spec", "box.yaml", *TINY, "--flown", "far.csv"],
                           {"far.csv": "t,x,y\n0,5.0e6,0.2\n1,5.1e6,0.3\n"}, "outside"),
    "flown-in-a-zone": (["plan", "--spec", "zoned.yaml", *TINY, "--flown", "f.csv"],
                        {"zoned.yaml": BOX + "keep_out: [{box: {lo: [0.25, 0.25], hi: [0.5, 0.5]}}]\n",
                         "f.csv": "t,x,y\n0,0.1,0.1\n1,0.3,0.3\n"}, "keep-out"),
    "separation-beyond-the-fence": (["plan", "bunny", "--spec", "fence.yaml", "--robot", "multirotor", "--agents",
                                     "2", "--min-separation", "50", *TINY],
                                    {"fence.yaml": "geofence: {polygon: [[-3, -3], [3, -3], [3, 3], [-3, 3]], "
                                                   "z: [-3, 4]}\n"}, "min-separation"),
    "separation-beyond-the-domain": (["plan", "bunny", "--robot", "drone", "--agents", "3", "--min-separation",
                                      "1e6", *TINY], {}, "min-separation"),
    "simulate-10-million": (["replan", "--spec", "box.yaml", "--simulate", "10000000", "--window", "10",
                             "--samples", "200"], {}, "at most"),
    "flown-over-the-row-limit": (["plan", "--spec", "box.yaml", *TINY, "--flown", "long.csv"],
                                 {"long.csv": "t,x,y\n" + "".join(f"{i},0.5,0.5\n" for i in range(50_001))},
                                 "50000"),
    "evaluate-1e300": (["evaluate", "huge.csv", "--spec", "box.yaml"], {"huge.csv": "t,x,y\n0,0.2,0.2\n1,1e300,0.3\n"},
                       "overflow"),
    "flown-a-las-file": (["plan", "--spec", "box.yaml", *TINY, "--flown", "x.las"], {"x.las": b"LASF\x01\x02\xff"},
                         "LAS point cloud"),
    "evaluate-a-kmz": (["evaluate", "m.kmz", "--spec", "box.yaml"], {"m.kmz": b"PK\x03\x04\xff\xfe"}, "KMZ"),
    "export-a-qgc-plan": (["export", "real.plan", "--origin", "47,8,0"],
                          {"real.plan": '{"fileType": "Plan", "mission": {"items": []}}'}, "QGroundControl mission"),
    "binary-csv": (["evaluate", "bin.csv", "--spec", "box.yaml"], {"bin.csv": b"t,x\xc3\x28\n"}, "UTF-8"),
}


@pytest.mark.parametrize("name", list(UP_FRONT))
def test_refused_up_front(tmp_path, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    args, files, needle = UP_FRONT[name]
    write(tmp_path, "box.yaml", BOX)
    for f, content in files.items():
        write(tmp_path, f, content)
    out, before = existing(tmp_path, "o.plan" if args[0] == "export" else "o.csv")
    t0 = time.monotonic()
    r = run(*args, *([] if args[0] == "evaluate" else ["-o", out]))
    bad(r, 2, [needle])
    assert out.read_bytes() == ORIGINAL and listing(tmp_path) == before
    assert time.monotonic() - t0 < 60


def test_datetime_samples_are_refused(tmp_path):
    traj = write(tmp_path, "t.csv", STEPS)
    dates = write(tmp_path, "d.npy", np.array(["2020-01-01", "2021-01-01"], dtype="datetime64[D]").reshape(2, 1)
                  .repeat(2, axis=1))
    before = snapshot(tmp_path)
    untouched(run("evaluate", traj, "--samples", dates), tmp_path, before, ["dates"])


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_replan_onto_a_full_stdout_writes_nothing(tmp_path):
    spec = write(tmp_path, "box.yaml", BOX)
    with open("/dev/full", "w") as full:
        r = subprocess.run([EMMD, "replan", "--spec", str(spec), "--simulate", "20", "--window", "10", "--samples",
                            "200", "-o", str(tmp_path / "x.csv"), "--json"], stdout=full, stderr=subprocess.PIPE,
                           text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "x.csv").exists() and listing(tmp_path) == ["box.yaml"]


def test_export_speeds_follow_each_formats_semantics(tmp_path):
    """A .plan's speed items are ground (horizontal) speeds of the leg into each waypoint; a WPML waypointSpeed is
    the 3-D speed of the leg out of it (documented in the writers)."""
    from emmd_cli.exchange import qgc
    from emmd_cli.exchange.georef import parse_origin
    from emmd_cli.exchange.mission import Mission

    P = np.array([[0.0, 0, 10], [3, 4, 10], [3, 4, 22], [6, 8, 22]])  # 5 m level, 12 m straight up, 5 m level
    t = np.arange(4.0)
    m = Mission(kind="point", t=t, positions=P, speeds=np.array([5.0, 5.0, 12.0, 5.0]))
    items, _ = qgc.items(m, parse_origin("47,8,400"))
    speeds = [p[1] for cmd, _, p in items if cmd == qgc.DO_CHANGE_SPEED]
    assert speeds == [pytest.approx(5.0)]  # the vertical leg sets no ground speed of 12


def test_batch_output_onto_a_jobs_input_is_refused(tmp_path, monkeypatch):
    """A job's output NPZ (OUT/NAME.npz) that is a job's input file: refused at the write, the input as it was
    (the batch reads every job's files before any runs, so the guard knows them)."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    np.savez(out / "000-a.npz", samples=np.random.default_rng(7).random((100, 2)))
    jobs = write(tmp_path, "jobs.yaml", QUICK_JOBS + "jobs:\n  - {name: a, input: out/000-a.npz}\n")
    before = snapshot(tmp_path)
    untouched(run("batch", jobs, "-d", out, "-q"), tmp_path, before, ["also an input"])
