"""Hostile input: the CLI's error contract under out-of-range numbers, degenerate samples, odd files,
huge sizes, unwritable outputs, signals and a read-only install.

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
    try:
        so, se = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        pytest.fail(f"emmd {' '.join(map(str, args))} ran for more than {timeout} s")
    r = subprocess.CompletedProcess(p.args, p.returncode, so or "", se or "")
    r.exit_code, r.seconds = p.returncode, time.monotonic() - t0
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


@pytest.mark.parametrize("option", ["--bandwidth", "--max-step", "--standoff"])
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
    try:
        so, se = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        pytest.fail(f"emmd did not stop within 30 s of {sig.name}")
    r = subprocess.CompletedProcess(p.args, p.returncode, so, se)
    r.exit_code = p.returncode
    assert "interrupted" in se, info(r)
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
