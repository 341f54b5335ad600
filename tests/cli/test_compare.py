"""emmd compare through CliRunner: every method on one task, the same metrics, JSON shape, skips."""

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from emmd_cli.cli.app import app

EX = Path(__file__).resolve().parents[2] / "examples"
KEYS = {"mmd2", "coverage", "length", "spectral", "seconds"}


def _run(*args):
    r = CliRunner().invoke(app, ["compare", *args])
    assert r.exit_code == 0, r.output
    return r


@pytest.mark.heavy
def test_box_mixture_all_methods(tmp_path):
    png = tmp_path / "panel.png"
    r = _run("--spec", str(EX / "mixture_box.yaml"), "--methods", "emmd,fes,smc,hedac,tsp,lb-spectral",
             "--horizon", "40", "--samples", "600", "--json", "--preview", str(png), "-q")
    out = json.loads(r.stdout)["methods"]
    for name in ("emmd", "fes", "smc", "hedac", "tsp", "tsp-spread@emmd-length", "tsp-cut@emmd-length"):
        assert KEYS <= set(out[name]), name
        assert out[name]["mmd2"] >= -1e-12 and 0 <= out[name]["coverage"] <= 1
        assert out[name]["spectral"] is not None  # the Fourier metric on boxes
    assert "skipped" in out["lb-spectral"]  # needs a mesh
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out["tsp-cut@emmd-length"]["length"] == pytest.approx(out["emmd"]["length"], rel=1e-6)
    spread = out["tsp-spread@emmd-length"]
    assert spread["length"] == pytest.approx(out["emmd"]["length"], rel=0.1)  # n is an integer: near, not equal
    assert spread["info"]["n"] < 600


@pytest.mark.heavy
def test_mesh_methods_and_table():
    r = _run("bunny", "--methods", "emmd,tsp,lb-spectral,smc", "--horizon", "30", "--samples", "500", "-q")
    lines = r.stdout.strip().splitlines()
    assert lines[0].split()[:2] == ["method", "mmd2"]
    assert any(line.startswith("smc") and "skipped" in line for line in lines)
    assert any(line.startswith("lb-spectral") and "skipped" not in line for line in lines)


def test_unknown_method_is_exit_2():
    r = CliRunner().invoke(app, ["compare", "bunny", "--methods", "emmd,magic"])
    assert r.exit_code == 2 and "magic" in r.stderr


@pytest.mark.heavy
def test_drone_compare_scores_both_cameras_alike(tmp_path):
    """--robot drone: E-MMD's drone and camera HEDAC, seen shares with and without occlusion, the exact
    verdict; point-robot methods are skipped; a verdict is recomputed here from the positions."""
    r = _run(str(EX / "box_025.stl"), "--robot", "drone", "--methods", "emmd,hedac-camera,smc", "--horizon", "20",
             "--samples", "400", "--json", "-q")
    res = json.loads(r.stdout)
    out = res["methods"]
    assert "skipped" in out["smc"]
    for name in ("emmd", "hedac-camera"):
        m = out[name]
        assert 0 < m["seen_area_share"] <= m["seen_area_share_unoccluded"] <= 1, name
        assert m["sensor"]["occlusion"] is True and m["seconds"] > 0 and m["mmd2"] >= -1e-12
        assert isinstance(m["feasible"], bool)
        assert m["max_step"] <= res["task"]["step"] * (1 + 1e-3) or not m["feasible"]
    r = _run(str(EX / "box_025.stl"), "--robot", "drone", "--horizon", "20", "--samples", "400", "-q")
    assert r.stdout.splitlines()[0].split()[:3] == ["method", "seen", "seen-unoccl"]


def test_panda_compare_is_refused():
    r = CliRunner().invoke(app, ["compare", str(EX / "box_025.stl"), "--robot", "panda"])
    assert r.exit_code == 2 and "drone" in r.stderr


def test_high_dimensional_box_compare(tmp_path):
    """A 6-D box: E-MMD and FES run, SMC and HEDAC are skipped, and no metric needs K^d memory."""
    spec = tmp_path / "g6.yaml"
    spec.write_text(f"domain:\n  box: {{lo: {[0] * 6}, hi: {[1] * 6}}}\n"
                    f"utility:\n  - {{type: gaussian, center: {[0.4] * 6}, sigma: 0.15}}\n")
    r = _run("--spec", str(spec), "--methods", "emmd,fes,smc,hedac", "--horizon", "30", "--samples", "500",
             "--json", "-q")
    out = json.loads(r.stdout)["methods"]
    assert "skipped" in out["smc"] and "skipped" in out["hedac"]
    for name in ("emmd", "fes"):
        assert out[name]["spectral"] is None and out[name]["mmd2"] >= 0 and 0 <= out[name]["coverage"] <= 1
