"""The conventions users expect of a Unix tool: --version and -h, stdin for trajectories and specs,
choices in help, -v solver log, --debug tracebacks, a clear exit 2 for a missing optional extra, CSVs as
spreadsheets write them, duplicate YAML keys refused, --json carrying the version and every resolved
default, the first-run note, emmd info, bundled names inside specs, every robot's output evaluated."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from emmd_cli import __version__
from emmd_cli.cli.app import app
from emmd_cli.io import read_trajectory
from emmd_cli.drawing.render import render_preview

FAST = ["--horizon", "20", "--samples", "300", "--max-iter", "30"]


def run(*args, input=None, env=None):
    return CliRunner().invoke(app, [str(a) for a in args], input=input, env=env)


def ok(r, code=0):
    assert r.exit_code == code, f"exit {r.exit_code}\nstdout:\n{r.stdout}\nstderr:\n{r.stderr}\nexc: {r.exception!r}"
    assert "Traceback" not in r.output
    return r


def test_version_and_short_help():
    assert ok(run("--version")).stdout.strip() == f"emmd {__version__}"
    assert "Usage" in ok(run("-h")).stdout
    assert "Usage" in ok(run("plan", "-h")).stdout


def test_choices_listed_in_help():
    out = ok(run("plan", "--help")).stdout
    assert "point|drone|multirotor|panda" in out and "pose|se3" in out
    r = run("plan", "bunny", "--robot", "tank")
    assert r.exit_code == 2 and "tank" in r.output


def test_plan_to_evaluate_through_stdin():
    csv = ok(run("plan", "bunny", *FAST, "-q", "-o", "-")).stdout
    m = json.loads(ok(run("evaluate", "-", "bunny", "--json", input=csv)).stdout)
    assert m["horizon"] == 20 and m["robot"] == "point" and 0 < m["coverage"] <= 1


def test_spec_from_stdin(tmp_path):
    spec = "domain: {box: {lo: [0, 0], hi: [1, 1]}}\nhorizon: 15\n"
    m = json.loads(ok(run("plan", "--spec", "-", "--max-iter", "20", "-q", "--json", input=spec)).stdout)
    assert m["horizon"] == 15


def test_verbose_solver_log():
    r = ok(run("plan", "bunny", *FAST, "-v", "-o", "-"))
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("restart")]
    assert lines and all(k in lines[0] for k in ("outer", "it", "objective", "violation", "rho", "step"))
    assert "outer" not in r.stdout


def test_debug_prints_a_traceback():
    r = run("plan", "no_such_mesh.stl", "--debug")
    assert r.exit_code == 2 and "Traceback" in r.stderr and "error: file not found" in r.stderr
    assert "Traceback" not in run("plan", "no_such_mesh.stl").stderr


def test_missing_optional_extra_is_exit_2(monkeypatch):
    monkeypatch.setitem(sys.modules, "fast_tsp", None)  # import fast_tsp now raises ModuleNotFoundError
    monkeypatch.delitem(sys.modules, "emmd_cli.baselines.tsp", raising=False)
    r = run("compare", "--spec", "mixture_box", "--methods", "tsp", "--horizon", "10", "-q")
    assert r.exit_code == 2, r.output
    assert "pip install 'emmd[baselines]'" in r.stderr and "Traceback" not in r.output


@pytest.mark.parametrize("encoding", ["bom", "quoted", "crlf"])
def test_spreadsheet_csvs(tmp_path, encoding, rng):
    pts = rng.random((200, 2))
    header, sep = ("\"x\",\"y\"" if encoding == "quoted" else "x,y"), ("\r\n" if encoding == "crlf" else "\n")
    text = header + sep + sep.join(f"{a},{b}" for a, b in pts) + sep
    data = ("\ufeff" if encoding == "bom" else "") + text
    f = tmp_path / "s.csv"
    f.write_bytes(data.encode("utf-8"))
    traj = tmp_path / "t.csv"
    ok(run("plan", f, "--horizon", "10", "--max-iter", "20", "-q", "-o", traj))
    t = traj.read_text().replace("\n", sep)
    t2 = tmp_path / "t2.csv"
    t2.write_bytes((("\ufeff" if encoding == "bom" else "") + (t.replace("t,x,y", '"t","x","y"') if encoding == "quoted" else t)).encode())
    m = json.loads(ok(run("evaluate", t2, "--samples", f, "--json")).stdout)
    assert m["horizon"] == 10


def test_duplicate_yaml_keys_are_an_error(tmp_path):
    spec = tmp_path / "dup.yaml"
    spec.write_text("domain: {box: {lo: [0, 0], hi: [1, 1]}}\nhorizon: 10\nhorizon: 20\n")
    r = run("plan", "--spec", spec, "-q")
    assert r.exit_code == 2 and "duplicate key 'horizon'" in r.stderr and "line 3" in r.stderr


def test_json_carries_version_seed_and_resolved_defaults():
    m = json.loads(ok(run("plan", "bunny", *FAST, "-q", "--json")).stdout)
    assert m["version"] == __version__ and m["seed"] == 0
    cfg = m["config"]
    for key in ("input", "robot", "horizon", "agents", "samples", "bandwidth", "max_step", "standoff",
                "max_iter", "tol", "smoothness", "beta", "schedule", "seed"):
        assert key in cfg, key
    assert cfg["bandwidth"] == m["bandwidth"] and cfg["max_iter"] == 30


def test_first_run_note(tmp_path):
    from emmd_cli.kernels.cache_dir import kernels_compiled

    empty = tmp_path / "cache"
    empty.mkdir()
    r = ok(run("plan", "bunny", *FAST, "-o", tmp_path / "p.csv", env={"NUMBA_CACHE_DIR": str(empty)}))
    assert "compiling the numerical kernels" in r.stderr
    assert kernels_compiled()  # the in-tree cache this process uses holds them now
    assert "compiling" not in ok(run("plan", "bunny", *FAST, "-o", tmp_path / "q.csv")).stderr


def test_info_summarizes_a_mesh_and_its_defaults():
    d = json.loads(ok(run("info", "wind_turbine", "--json")).stdout)
    assert d["kind"] == "mesh" and d["dimension"] == 3 and d["normals"]
    assert d["mesh"]["bodies"] == 6 and d["mesh"]["watertight"] and d["mesh"]["faces"] == 1584
    assert d["extent"]["size"][2] == pytest.approx(148.0)
    m = json.loads(ok(run("plan", "wind_turbine", "--json", "-q", "--max-iter", "5")).stdout)
    assert d["plan_defaults"]["bandwidth"] == pytest.approx(m["bandwidth"])
    assert d["plan_defaults"]["standoff"] == pytest.approx(m["standoff"])
    assert "bodies" in ok(run("info", "bunny")).stdout


def test_spec_naming_a_bundled_mesh(tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text("domain: {mesh: bunny}\nhorizon: 10\n")
    m = json.loads(ok(run("plan", "--spec", spec, "--max-iter", "10", "-q", "--json")).stdout)
    assert "bunny" in m["config"]["input"]


def test_bundled_example_spec_by_name():
    m = json.loads(ok(run("plan", "--spec", "examples/mixture_box.yaml", "--horizon", "10", "--max-iter", "10",
                          "-q", "--json")).stdout)
    assert m["horizon"] == 10


@pytest.mark.parametrize("robot,extra", [
    ("point", ["bunny"]),
    ("drone", ["portal_frame", "--max-iter", "20"]),
    ("panda", ["--spec", "panda_box", "--samples", "400", "--max-iter", "20"]),
])
@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_every_robot_output_is_evaluated_and_rendered(tmp_path, robot, extra, suffix):
    out = tmp_path / f"plan{suffix}"
    ok(run("plan", *extra, "--robot", robot, "--horizon", "12", "-q", "-o", out))
    traj, _ = read_trajectory(str(out))
    assert traj.kind == robot and traj.horizon == 12
    against = ["--spec", "panda_box", "--count", "400"] if robot == "panda" else extra[:1]
    m = json.loads(ok(run("evaluate", out, *against, "--json")).stdout)
    assert m["robot"] == robot and m["horizon"] == 12
    if robot == "panda":
        assert m["joint_limit_margin"] >= 0
    pytest.importorskip("matplotlib")
    png = tmp_path / "p.png"
    render_preview(np.zeros((3, traj.positions.shape[-1])), np.full(3, 1 / 3), traj, str(png))
    assert png.read_bytes()[:4] == b"\x89PNG"
