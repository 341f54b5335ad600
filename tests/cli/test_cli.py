"""End-to-end tests of the ``emmd`` command line (plan, sample, evaluate) through Typer's CliRunner.

Problems are kept tiny (short horizons, few samples, few iterations) so the file runs in seconds
once the Numba cache is warm.
"""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest
from typer.testing import CliRunner

from emmd_cli.cli.app import app

FAST = ["--horizon", "20", "--samples", "300", "--max-iter", "30", "--quiet"]
METRIC_KEYS = {"mmd2", "emmd", "coverage", "length", "max_step", "max_violation", "feasible",
               "solve_seconds", "iterations", "bandwidth", "samples"}
NPZ_KEYS = {"trajectory", "samples", "weights", "bandwidth", "metrics_json", "config_json"}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(*args, input=None):
    """Invoke the CLI in-process; stdout and stderr are kept apart."""
    return CliRunner().invoke(app, [str(a) for a in args], input=input)


def ok(result, code=0):
    assert result.exit_code == code, (
        f"exit {result.exit_code}\nstdout:\n{result.stdout}\nstderr:\n{result.stderr}\nexc: {result.exception!r}")
    assert "Traceback" not in result.output
    return result


def box_spec(tmp_path, extra: str = "", name: str = "box.yaml"):
    p = tmp_path / name
    p.write_text("domain: {box: {lo: [0, 0], hi: [1, 1]}}\n" + extra)
    return p


def read_csv(path_or_text, text=False):
    content = path_or_text if text else open(path_or_text).read()
    lines = content.strip().splitlines()
    header = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    return header, data


# --------------------------------------------------------------------------------------------- plan


def test_plan_box_csv(tmp_path):
    spec = box_spec(tmp_path)
    out = tmp_path / "path.csv"
    r = ok(run("plan", "--spec", spec, *FAST, "-o", out))
    assert r.stdout == ""  # data went to the file, nothing on stdout
    header, data = read_csv(out)
    assert header == ["t", "x", "y"]
    assert data.shape == (20, 3)
    np.testing.assert_array_equal(data[:, 0], np.arange(20))
    assert np.all(np.isfinite(data))
    # the box bounds the robot
    assert np.all(data[:, 1:] >= -1e-6) and np.all(data[:, 1:] <= 1 + 1e-6)


def test_plan_box_stdout(tmp_path):
    spec = box_spec(tmp_path)
    r = ok(run("plan", "--spec", spec, *FAST, "-o", "-"))
    header, data = read_csv(r.stdout, text=True)
    assert header == ["t", "x", "y"]
    assert data.shape == (20, 3)


def test_plan_default_output_is_stdout(tmp_path):
    spec = box_spec(tmp_path)
    r = ok(run("plan", "--spec", spec, *FAST))
    assert r.stdout.splitlines()[0] == "t,x,y"
    assert len(r.stdout.strip().splitlines()) == 21


def test_plan_summary_on_stderr_not_stdout(tmp_path):
    spec = box_spec(tmp_path)
    args = [a for a in FAST if a != "--quiet"]
    r = ok(run("plan", "--spec", spec, *args, "-o", "-"))
    assert r.stdout.splitlines()[0] == "t,x,y"
    assert "planned" not in r.stdout
    assert "planned" in r.stderr


def test_plan_npz(tmp_path):
    spec = box_spec(tmp_path)
    out = tmp_path / "path.npz"
    ok(run("plan", "--spec", spec, *FAST, "-o", out))
    with np.load(out, allow_pickle=False) as z:
        assert NPZ_KEYS <= set(z.files)
        traj = z["trajectory"]
        assert traj.shape == (20, 2)
        assert z["samples"].shape == (300, 2)
        assert z["weights"].shape == (300,)
        assert abs(z["weights"].sum() - 1) < 1e-9
        assert float(z["bandwidth"]) > 0
        metrics = json.loads(str(z["metrics_json"]))
        config = json.loads(str(z["config_json"]))
    assert METRIC_KEYS <= set(metrics)
    assert config["horizon"] == 20
    assert metrics["bandwidth"] == pytest.approx(float(np.load(out)["bandwidth"]))


def test_plan_json(tmp_path):
    spec = box_spec(tmp_path)
    out = tmp_path / "path.csv"
    r = ok(run("plan", "--spec", spec, *FAST, "-o", out, "--json"))
    lines = [ln for ln in r.stdout.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stdout
    m = json.loads(lines[0])
    assert isinstance(m, dict)
    assert METRIC_KEYS <= set(m)
    assert m["feasible"] is True
    assert m["samples"] == 300
    assert m["mmd2"] >= -1e-12
    assert 0 <= m["coverage"] <= 1
    assert m["bandwidth"] > 0
    assert m["iterations"] >= 1
    assert m["max_step"] >= 0 and m["length"] >= m["max_step"]
    assert out.exists()


def test_plan_json_without_output_writes_no_csv(tmp_path):
    spec = box_spec(tmp_path)
    r = ok(run("plan", "--spec", spec, *FAST, "--json"))
    m = json.loads(r.stdout)
    assert METRIC_KEYS <= set(m)


def test_plan_bundled_bunny(tmp_path):
    out = tmp_path / "bunny.csv"
    r = ok(run("plan", "bunny", *FAST, "-o", out, "--json"))
    header, data = read_csv(out)
    assert header == ["t", "x", "y", "z"]
    assert data.shape == (20, 4)
    m = json.loads(r.stdout)
    assert m["feasible"] is True
    assert m["samples"] == 300


def test_plan_two_agents(tmp_path):
    spec = box_spec(tmp_path)
    out = tmp_path / "agents.csv"
    ok(run("plan", "--spec", spec, *FAST, "--agents", "2", "-o", out))
    header, data = read_csv(out)
    assert header == ["agent", "t", "x", "y"]
    assert data.shape == (40, 4)
    assert sorted(set(data[:, 0].astype(int))) == [0, 1]
    for a in (0, 1):
        np.testing.assert_array_equal(data[data[:, 0] == a, 1], np.arange(20))


def test_plan_two_agents_npz(tmp_path):
    spec = box_spec(tmp_path)
    out = tmp_path / "agents.npz"
    ok(run("plan", "--spec", spec, *FAST, "--agents", "2", "-o", out))
    with np.load(out) as z:
        assert z["trajectory"].shape == (2, 20, 2)


def test_plan_same_seed_is_byte_identical(tmp_path):
    spec = box_spec(tmp_path)
    a = ok(run("plan", "--spec", spec, *FAST, "--seed", "7", "-o", "-")).stdout
    b = ok(run("plan", "--spec", spec, *FAST, "--seed", "7", "-o", "-")).stdout
    assert a == b
    f1, f2 = tmp_path / "a.csv", tmp_path / "b.csv"
    ok(run("plan", "--spec", spec, *FAST, "--seed", "7", "-o", f1))
    ok(run("plan", "--spec", spec, *FAST, "--seed", "7", "-o", f2))
    assert f1.read_bytes() == f2.read_bytes()
    assert f1.read_bytes().decode() == a


def test_plan_different_seed_differs(tmp_path):
    spec = box_spec(tmp_path)
    a = ok(run("plan", "--spec", spec, *FAST, "--seed", "1", "-o", "-")).stdout
    b = ok(run("plan", "--spec", spec, *FAST, "--seed", "2", "-o", "-")).stdout
    assert a != b


def test_plan_preview_png(tmp_path):
    spec = box_spec(tmp_path)
    out, png = tmp_path / "path.csv", tmp_path / "preview.png"
    ok(run("plan", "--spec", spec, *FAST, "-o", out, "--preview", png))
    assert out.exists()
    assert png.read_bytes()[:8] == PNG_MAGIC


def test_plan_preview_png_3d(tmp_path):
    png = tmp_path / "bunny.png"
    ok(run("plan", "bunny", *FAST, "-o", tmp_path / "b.csv", "--preview", png))
    assert png.read_bytes()[:8] == PNG_MAGIC


def test_plan_stdin_samples(tmp_path):
    rng = np.random.default_rng(3)
    pts = rng.random((200, 2))
    text = "x,y\n" + "".join(f"{x:.6f},{y:.6f}\n" for x, y in pts)
    r = ok(run("plan", "-", "--horizon", "15", "--max-iter", "20", "-q", "-o", "-", input=text))
    header, data = read_csv(r.stdout, text=True)
    assert header == ["t", "x", "y"]
    assert data.shape == (15, 3)


def test_plan_stdin_json(tmp_path):
    rng = np.random.default_rng(4)
    pts = rng.random((200, 3))
    text = "x,y,z\n" + "".join(f"{x:.6f},{y:.6f},{z:.6f}\n" for x, y, z in pts)
    out = tmp_path / "p.csv"
    r = ok(run("plan", "-", "--horizon", "15", "--max-iter", "20", "-q", "-o", out, "--json", input=text))
    m = json.loads(r.stdout)
    assert m["samples"] == 200
    assert read_csv(out)[0] == ["t", "x", "y", "z"]


def test_plan_output_file_permissions_follow_umask(tmp_path):
    """Output files should get the usual permissions (0666 & ~umask), like any file a tool writes.

    atomic_write creates its temporary file 0600; os.replace keeps that mode.
    """
    spec = box_spec(tmp_path)
    old = os.umask(0o022)
    try:
        out = tmp_path / "perm.csv"
        ok(run("plan", "--spec", spec, *FAST, "-o", out))
        mode = stat.S_IMODE(out.stat().st_mode)
    finally:
        os.umask(old)
    assert mode == 0o644, oct(mode)


# ---------------------------------------------------------------------------------------- infeasible


def test_an_end_the_horizon_cannot_reach_is_exit_2_and_nothing_is_written(tmp_path):
    spec = box_spec(tmp_path, "robot: {start: [0.05, 0.05], end: [0.95, 0.95], max_step: 0.01}\n")
    out = tmp_path / "inf.csv"
    r = ok(run("plan", "--spec", spec, "--horizon", "10", "--samples", "200", "-o", out), code=2)
    assert "more than the horizon can reach" in r.stderr and not out.exists()


@pytest.fixture
def unrestorable(monkeypatch):
    """A point plan whose restoration leaves a step violation (the CLI's exit-3 path: the restoration
    repairs every reachable point set-up, so the verdict is forced here)."""
    from emmd_cli.pipelines import point
    from emmd_cli.solver.verdict import Violation, judge

    broken = judge([[Violation("step", 4, 0.25, 0.0125, 0.01)]], 1e-3)

    def restore(robot, z, verdict_of, *args, **kwargs):
        return z, broken, 6

    monkeypatch.setattr(point, "restore", restore)
    monkeypatch.setattr(point, "point_verdict", lambda problem, paths: broken)


def test_plan_infeasible_exit_3_output_written(tmp_path, unrestorable):
    spec = box_spec(tmp_path)
    out = tmp_path / "inf.csv"
    r = run("plan", "--spec", spec, "--horizon", "10", "--samples", "200", "--max-iter", "20", "-q",
            "-o", out, "--json")
    ok(r, code=3)
    m = json.loads(r.stdout)
    assert m["feasible"] is False and m["max_violation"] == pytest.approx(0.25)
    assert m["violations"][0]["constraint"] == "step" and m["violations"][0]["step"] == 4
    assert "error:" in r.stderr and "step 0.0125 > 0.01 at segment 4-5" in r.stderr
    header, data = read_csv(out)
    assert header == ["t", "x", "y"]
    assert data.shape == (10, 3)


def test_plan_infeasible_stdout(tmp_path, unrestorable):
    spec = box_spec(tmp_path)
    r = run("plan", "--spec", spec, "--horizon", "10", "--samples", "200", "--max-iter", "20", "-q", "-o", "-")
    ok(r, code=3)
    header, data = read_csv(r.stdout, text=True)
    assert header == ["t", "x", "y"] and data.shape == (10, 3)


def test_plan_infeasible_npz(tmp_path, unrestorable):
    spec = box_spec(tmp_path)
    out = tmp_path / "inf.npz"
    ok(run("plan", "--spec", spec, "--horizon", "10", "--samples", "200", "--max-iter", "20", "-q", "-o", out),
       code=3)
    with np.load(out) as z:
        assert json.loads(str(z["metrics_json"]))["feasible"] is False


def test_plan_feasible_with_start_end(tmp_path):
    spec = box_spec(tmp_path, "robot: {start: [0.1, 0.1], end: [0.9, 0.9]}\n")
    out = tmp_path / "se.csv"
    r = ok(run("plan", "--spec", spec, *FAST, "-o", out, "--json"))
    m = json.loads(r.stdout)
    assert m["feasible"] is True
    _, data = read_csv(out)
    np.testing.assert_allclose(data[0, 1:], [0.1, 0.1], atol=1e-3)
    np.testing.assert_allclose(data[-1, 1:], [0.9, 0.9], atol=1e-3)
    steps = np.linalg.norm(np.diff(data[:, 1:], axis=0), axis=1)
    assert steps.max() <= m["max_step_bound"] * (1 + 2e-3)


# -------------------------------------------------------------------------------------------- sample


def test_sample_mesh_csv(tmp_path):
    out = tmp_path / "s.csv"
    r = ok(run("sample", "bunny", "--samples", "250", "-o", out))
    assert r.stdout == ""
    header, data = read_csv(out)
    assert header == ["x", "y", "z", "nx", "ny", "nz", "w"]
    assert data.shape == (250, 7)
    np.testing.assert_allclose(np.linalg.norm(data[:, 3:6], axis=1), 1, atol=1e-6)
    assert abs(data[:, 6].sum() - 1) < 1e-6
    assert np.all(data[:, 6] >= 0)


def test_sample_box_csv(tmp_path):
    spec = box_spec(tmp_path)
    out = tmp_path / "s.csv"
    ok(run("sample", "--spec", spec, "--samples", "250", "-o", out))
    header, data = read_csv(out)
    assert header == ["x", "y", "w"]
    assert data.shape == (250, 3)
    assert np.all((data[:, :2] >= 0) & (data[:, :2] <= 1))


def test_sample_stdout(tmp_path):
    spec = box_spec(tmp_path)
    r = ok(run("sample", "--spec", spec, "--samples", "50"))
    header, data = read_csv(r.stdout, text=True)
    assert header == ["x", "y", "w"] and data.shape == (50, 3)


def test_sample_npz_mesh(tmp_path):
    out = tmp_path / "s.npz"
    ok(run("sample", "bunny", "--samples", "250", "-o", out))
    with np.load(out) as z:
        assert z["samples"].shape == (250, 3)
        assert z["normals"].shape == (250, 3)
        assert z["weights"].shape == (250,)


def test_sample_npz_box(tmp_path):
    spec = box_spec(tmp_path)
    out = tmp_path / "s.npz"
    ok(run("sample", "--spec", spec, "--samples", "250", "-o", out))
    with np.load(out) as z:
        assert z["samples"].shape == (250, 2)
        assert z["weights"].shape == (250,)
        assert "normals" not in z.files


def test_sample_seed_reproducible(tmp_path):
    spec = box_spec(tmp_path)
    a = ok(run("sample", "--spec", spec, "--samples", "40", "--seed", "5")).stdout
    b = ok(run("sample", "--spec", spec, "--samples", "40", "--seed", "5")).stdout
    c = ok(run("sample", "--spec", spec, "--samples", "40", "--seed", "6")).stdout
    assert a == b and a != c


def test_sample_file_roundtrip_into_plan(tmp_path):
    """Samples written by ``emmd sample`` (CSV and NPZ) are valid INPUT for plan."""
    for ext in ("csv", "npz"):
        s = tmp_path / f"s.{ext}"
        ok(run("sample", "bunny", "--samples", "250", "-o", s))
        r = ok(run("plan", s, "--horizon", "15", "--max-iter", "20", "-q", "--json", "-o", tmp_path / f"p{ext}.csv"))
        assert json.loads(r.stdout)["samples"] == 250


def test_sample_csv_to_plan_stdin(tmp_path):
    spec = box_spec(tmp_path)
    text = ok(run("sample", "--spec", spec, "--samples", "200")).stdout
    r = ok(run("plan", "-", "--horizon", "15", "--max-iter", "20", "-q", "--json", "-o", tmp_path / "p.csv",
               input=text))
    assert json.loads(r.stdout)["samples"] == 200


# ------------------------------------------------------------------------------------------ evaluate


def _check_eval_metrics(m):
    for k in ("mmd2", "emmd", "coverage", "length", "max_step", "bandwidth", "samples"):
        assert k in m, k
    assert m["mmd2"] >= -1e-12
    assert 0 <= m["coverage"] <= 1
    assert m["length"] >= 0 and m["max_step"] >= 0


def test_evaluate_csv_with_samples_file(tmp_path):
    spec = box_spec(tmp_path)
    s, p = tmp_path / "s.csv", tmp_path / "p.csv"
    ok(run("sample", "--spec", spec, "--samples", "300", "-o", s))
    ok(run("plan", s, "--horizon", "20", "--max-iter", "30", "-q", "-o", p))
    r = ok(run("evaluate", p, "--samples", s, "--json"))
    m = json.loads(r.stdout)
    _check_eval_metrics(m)
    assert m["samples"] == 300
    assert m["horizon"] == 20


def test_evaluate_csv_with_input(tmp_path):
    p = tmp_path / "p.csv"
    ok(run("plan", "bunny", *FAST, "-o", p))
    r = ok(run("evaluate", p, "bunny", "--count", "300", "--json"))
    m = json.loads(r.stdout)
    _check_eval_metrics(m)
    assert m["samples"] == 300


def test_evaluate_text_output(tmp_path):
    spec = box_spec(tmp_path)
    s, p = tmp_path / "s.csv", tmp_path / "p.csv"
    ok(run("sample", "--spec", spec, "--samples", "200", "-o", s))
    ok(run("plan", s, "--horizon", "15", "--max-iter", "20", "-q", "-o", p))
    r = ok(run("evaluate", p, "--samples", s))
    keys = {ln.split()[0] for ln in r.stdout.splitlines() if ln.strip()}
    assert {"mmd2", "coverage", "length"} <= keys


def test_evaluate_radius(tmp_path):
    spec = box_spec(tmp_path)
    s, p = tmp_path / "s.csv", tmp_path / "p.csv"
    ok(run("sample", "--spec", spec, "--samples", "200", "-o", s))
    ok(run("plan", s, "--horizon", "15", "--max-iter", "20", "-q", "-o", p))
    small = json.loads(ok(run("evaluate", p, "--samples", s, "--radius", "0.01", "--json")).stdout)
    big = json.loads(ok(run("evaluate", p, "--samples", s, "--radius", "5", "--json")).stdout)
    assert small["coverage"] <= big["coverage"]
    assert big["coverage"] == pytest.approx(1.0)


def test_evaluate_npz_agrees_with_plan(tmp_path):
    """evaluate on a plan's NPZ with the same samples file reproduces the plan's own mmd2."""
    spec = box_spec(tmp_path)
    s, p = tmp_path / "s.csv", tmp_path / "p.npz"
    ok(run("sample", "--spec", spec, "--samples", "300", "--seed", "3", "-o", s))
    planned = json.loads(ok(run("plan", s, "--horizon", "20", "--max-iter", "30", "-q", "-o", p, "--json")).stdout)
    with np.load(p) as z:
        bw = float(z["bandwidth"])
    assert bw == pytest.approx(planned["bandwidth"])
    # default: the NPZ's stored bandwidth
    ev = json.loads(ok(run("evaluate", p, "--samples", s, "--json")).stdout)
    _check_eval_metrics(ev)
    assert ev["bandwidth"] == pytest.approx(bw)
    assert ev["mmd2"] == pytest.approx(planned["mmd2"], rel=1e-6, abs=1e-12)
    assert ev["emmd"] == pytest.approx(planned["emmd"], rel=1e-6, abs=1e-12)
    assert ev["coverage"] == pytest.approx(planned["coverage"], abs=1e-9)
    assert ev["length"] == pytest.approx(planned["length"], rel=1e-9)
    # explicit bandwidth equal to the NPZ's
    ev2 = json.loads(ok(run("evaluate", p, "--samples", s, "--bandwidth", repr(bw), "--json")).stdout)
    assert ev2["mmd2"] == pytest.approx(planned["mmd2"], rel=1e-6, abs=1e-12)


def test_evaluate_csv_agrees_with_npz(tmp_path):
    """The CSV (10 significant digits) and NPZ of the same plan score the same."""
    spec = box_spec(tmp_path)
    s, p, c = tmp_path / "s.csv", tmp_path / "p.npz", tmp_path / "p.csv"
    ok(run("sample", "--spec", spec, "--samples", "300", "-o", s))
    ok(run("plan", s, "--horizon", "20", "--max-iter", "30", "-q", "--seed", "1", "-o", p))
    ok(run("plan", s, "--horizon", "20", "--max-iter", "30", "-q", "--seed", "1", "-o", c))
    bw = float(np.load(p)["bandwidth"])
    a = json.loads(ok(run("evaluate", p, "--samples", s, "--json")).stdout)
    b = json.loads(ok(run("evaluate", c, "--samples", s, "--bandwidth", repr(bw), "--json")).stdout)
    assert a["mmd2"] == pytest.approx(b["mmd2"], rel=1e-6, abs=1e-12)


def test_evaluate_two_agents(tmp_path):
    spec = box_spec(tmp_path)
    s, p = tmp_path / "s.csv", tmp_path / "p.csv"
    ok(run("sample", "--spec", spec, "--samples", "200", "-o", s))
    ok(run("plan", s, "--horizon", "15", "--max-iter", "20", "-q", "--agents", "2", "-o", p))
    m = json.loads(ok(run("evaluate", p, "--samples", s, "--json")).stdout)
    assert m["agents"] == 2 and m["horizon"] == 15
    _check_eval_metrics(m)


# -------------------------------------------------------------------------------------------- help


@pytest.mark.parametrize("args", [["--help"], ["plan", "--help"], ["sample", "--help"], ["evaluate", "--help"]])
def test_help(args):
    r = ok(run(*args))
    assert "Usage" in r.stdout


def test_no_args_shows_help():
    r = run()
    assert "Usage" in r.output
    assert "Traceback" not in r.output


# ------------------------------------------------------------------------------------- input formats


ONE_TRIANGLE_STL = b"""solid NAME
facet normal 0 0 1
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 1 0
 endloop
endfacet
endsolid NAME
"""


def test_ascii_stl(tmp_path):
    f = tmp_path / "tri.stl"
    f.write_bytes(ONE_TRIANGLE_STL.replace(b"NAME", b"tri"))
    r = ok(run("sample", f, "--samples", "20", "--standoff", "0"))
    header, data = read_csv(r.stdout, text=True)
    assert header == ["x", "y", "z", "nx", "ny", "nz", "w"]
    assert np.allclose(data[:, 2], 0) and np.allclose(np.abs(data[:, 5]), 1)


def test_ascii_stl_with_latin1_solid_name(tmp_path):
    """A valid ASCII STL whose solid name is not UTF-8 (e.g. exported on Windows) should load.

    trimesh falls back to charset_normalizer for non-UTF-8 text, which is not a declared dependency.
    """
    f = tmp_path / "latin1.stl"
    f.write_bytes(ONE_TRIANGLE_STL.replace(b"NAME", "pi\xe8ce".encode("latin-1")))
    r = ok(run("sample", f, "--samples", "20", "--standoff", "0"))
    assert r.stdout.splitlines()[0] == "x,y,z,nx,ny,nz,w"


def test_plan_off_and_obj(tmp_path):
    off = tmp_path / "sq.off"
    off.write_text("OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n")
    obj = tmp_path / "sq.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n")
    for f in (off, obj):
        r = ok(run("plan", f, "--horizon", "10", "--samples", "200", "--max-iter", "20", "-q", "--json",
                   "-o", tmp_path / (f.stem + f.suffix[1:] + ".csv")))
        m = json.loads(r.stdout)
        assert m["samples"] == 200
        assert m["standoff"] == pytest.approx(0.1, rel=0.05)  # 10 % of the (sampled) extent by default


def test_help_imports_no_heavy_modules():
    """`emmd --help` stays fast: the CLI module imports neither Numba, trimesh, SciPy nor matplotlib."""
    import subprocess
    import sys

    code = ("import sys, emmd_cli.cli.app; heavy = [m for m in ('numba', 'trimesh', 'scipy', 'matplotlib') "
            "if m in sys.modules]; print(heavy); sys.exit(1 if heavy else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_temporary_output_is_tracked_before_it_exists(tmp_path, monkeypatch):
    """A Ctrl-C between creating the temporary file and tracking it would leave it behind: the name is
    tracked for removal before the file is created, and untracked once renamed into place."""
    from emmd_cli import io as emmd_io
    from emmd_cli import signals

    real_open, seen = os.open, []

    def spying_open(path, *args, **kwargs):
        seen.append((path, path in signals._temporary, os.path.exists(path)))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(emmd_io.os, "open", spying_open)
    out = tmp_path / "plan.csv"
    emmd_io.atomic_write(str(out), lambda fh: fh.write(b"t,x,y\n"))
    assert seen and all(tracked and not existed for _, tracked, existed in seen)
    assert out.read_bytes() == b"t,x,y\n" and not signals._temporary
    assert [p.name for p in tmp_path.iterdir()] == ["plan.csv"]
