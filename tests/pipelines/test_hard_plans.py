"""Drone plans on meshes as users bring them (procedural: tests/hard_meshes.py), end to end through the
CLI, each checked by the independent brute-force checker (benchmarks/independent_check.py)."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import hard_meshes
from emmd_cli.cli.app import app

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import independent_check  # noqa: E402  (benchmarks/ is not a package)

CASES = {"turbine_soup": ".obj", "open_hull_mm": ".ply", "scan_with_holes": ".stl"}


def truth(name: str, V: np.ndarray, F: np.ndarray, info: dict) -> np.ndarray:
    """The faces with the orientation the generator broke on purpose restored (for the inside test)."""
    if name == "open_hull_mm":
        return F[:, ::-1]
    F = F.copy()
    flipped = info["flipped"]
    F[flipped] = F[flipped][:, ::-1]
    return F


@pytest.mark.heavy
@pytest.mark.parametrize("name", sorted(CASES))
def test_a_drone_plan_on_a_hard_mesh_is_feasible_by_an_independent_check(name, tmp_path):
    V, F, info = hard_meshes.HARD_MESHES[name](0, return_info=True)
    mesh = hard_meshes.write(V, F, tmp_path / f"{name}{CASES[name]}")
    out = tmp_path / "plan.csv"
    r = CliRunner().invoke(app, ["plan", str(mesh), "--robot", "drone", "--horizon", "40", "--samples", "800",
                                 "--max-iter", "120", "-o", str(out), "--json"])
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    assert m["feasible"] and m["violations"] == []
    _, states = independent_check.read_plan_csv(out)
    check = independent_check.check_drone(states, V, truth(name, V, F, info), m["max_step_bound"],
                                          m["max_turn_bound"], m["clearance_bound"])
    assert check["feasible"], check["violations"][:3]
    assert check["inside_waypoints"] == 0
    assert check["min_clearance"] == pytest.approx(m["min_clearance"], rel=1e-6)


def test_the_repair_is_reported_once_on_stderr(tmp_path):
    V, F = hard_meshes.turbine_soup(0)
    mesh = hard_meshes.write(V, F, tmp_path / "soup.obj")
    r = CliRunner().invoke(app, ["sample", str(mesh), "--samples", "50", "-o", str(tmp_path / "s.csv")])
    assert r.exit_code == 0
    r = CliRunner().invoke(app, ["plan", str(mesh), "--robot", "drone", "--horizon", "10", "--samples", "200",
                                 "--max-iter", "5", "-o", str(tmp_path / "p.csv")])
    notes = [ln for ln in r.stderr.splitlines() if ln.startswith("note:") and "flipped" in ln]
    assert len(notes) == 1 and "duplicate vertices" in notes[0] and "6 pieces" in notes[0]
