"""emmd export and sorties through the command line: every format from one plan, the missions read back and
evaluated, sorties that fit their budget with transits checked by trimesh and shapely, and the bad inputs
(exit 2 with one line, nothing written)."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
import trimesh
import yaml
from typer.testing import CliRunner

from emmd_cli.cli.app import app

pytestmark = pytest.mark.heavy  # two multirotor plans with sorties (about 15 s): make test-heavy; the formats'
# own round trips through independent readers are in tests/exchange (make test)

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "examples" / "turbine_zones.yaml"
TURBINE = ROOT / "sample_meshes" / "wind_turbine.stl"
ORIGIN = "47.4,8.5,400"
HOME = "-50,-70,60"


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def ok(r):
    assert r.exit_code == 0, r.output
    return r


def bad(r, needle):
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output and needle in r.output, r.output


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    d = tmp_path_factory.mktemp("export")
    common = ["plan", TURBINE, "--robot", "multirotor", "--spec", SPEC, "--horizon", "30", "--samples", "300", "-q"]
    ok(run(*common, "-o", d / "m.npz"))  # the sorties' files come beside the NPZ: s.sortie<k>.csv, s.sorties.csv
    r = ok(run(*common, "--max-climb-rate", "12", "--max-flight-time", "20", "--home", HOME, "-o", d / "s.npz", "--json"))
    return d, json.loads(r.stdout)


@pytest.mark.parametrize("name,extra", [("m.plan", []), ("m.waypoints", []), ("m.kmz", []), ("m.kml", []),
                                        ("m.geojson", []), ("m.csv", ["--format", "litchi"]),
                                        ("bag", ["--format", "ros2"])])
def test_every_format(plans, tmp_path, name, extra):
    d, _ = plans
    out = tmp_path / name
    ok(run("export", d / "m.npz", "-o", out, *([] if name == "bag" else ["--origin", ORIGIN]), *extra))
    assert out.exists() and (out.is_dir() or out.stat().st_size > 0)


@pytest.mark.parametrize("name,extra", [("m.plan", ["--origin", ORIGIN]), ("m.waypoints", ["--origin", ORIGIN]),
                                        ("bag", [])])
def test_missions_evaluate_as_the_plan(plans, tmp_path, name, extra):
    """A mission read back scores as the plan it came from (the same poses within export precision)."""
    d, _ = plans
    out = tmp_path / name
    ok(run("export", d / "m.npz", "-o", out, *extra, *(["--format", "ros2"] if name == "bag" else [])))
    scores = [json.loads(ok(run("evaluate", f, TURBINE, "--spec", SPEC, "--count", "300", "--json", *e)).stdout)
              for f, e in ((d / "m.npz", []), (out, extra))]
    for key in ("coverage", "max_speed", "max_climb_rate"):
        assert scores[1][key] == pytest.approx(scores[0][key], rel=1e-6, abs=1e-6), key
    assert scores[1]["breaches"] == scores[0]["breaches"]


def test_sorties_fit_and_transits_are_clear(plans):
    d, m = plans
    index = np.atleast_2d(np.loadtxt(d / "s.sorties.csv", delimiter=",", skiprows=1))
    assert len(index) == len(m["sorties"]) >= 2 and m["feasible"]
    assert index[0, 1] == 0 and index[-1, 2] == 29 and np.all(index[1:, 1] == index[:-1, 2])  # every leg flown once
    mesh = trimesh.load(TURBINE, force="mesh")
    spec = yaml.safe_load(SPEC.read_text())
    fence = shapely.Polygon(spec["geofence"]["polygon"])
    for k, *_ in index:
        rows = np.loadtxt(d / f"s.sortie{int(k)}.csv", delimiter=",", skiprows=1)
        assert rows[-1, 0] - rows[0, 0] <= 20 + 1e-9
        P = rows[:, 1:4]
        assert np.allclose(P[0], [-50, -70, 60]) and np.allclose(P[-1], [-50, -70, 60])
        u = np.linspace(0, 1, 200)[None, :, None]
        X = (P[:-1, None] + u * np.diff(P, axis=0)[:, None]).reshape(-1, 3)
        assert trimesh.proximity.closest_point(mesh, X)[1].min() >= m["clearance_bound"] * (1 - 1e-9)
        assert shapely.contains_xy(fence, X[:, 0], X[:, 1]).all() and X[:, 2].min() >= 8
        cyl = spec["keep_out"][0]["cylinder"]
        assert not ((np.linalg.norm(X[:, :2] - cyl["center"], axis=1) < cyl["radius"]) & (X[:, 2] < cyl["z"][1])).any()


def test_split_exports_one_mission_per_sortie(plans, tmp_path):
    d, m = plans
    r = ok(run("export", d / "s.npz", "-o", tmp_path / "s.plan", "--origin", ORIGIN, "--split"))
    files = sorted(tmp_path.glob("s.sortie*.plan"))
    assert len(files) == len(m["sorties"]) and "wrote" in r.output
    for f in files:
        plan = json.loads(f.read_text())
        nav = [i for i in plan["mission"]["items"] if i["command"] == 16]
        assert nav[0]["params"][6] == pytest.approx(60.0, abs=1e-3) and nav[-1]["params"][6] == pytest.approx(60.0, abs=1e-3)


@pytest.mark.parametrize("args,needle", [
    (["-o", "{d}/x.plan"], "--origin"),
    (["-o", "{d}/x.txt", "--origin", ORIGIN], "suffix"),
    (["-o", "{d}/x.csv", "--origin", ORIGIN], "litchi"),
    (["-o", "{d}/x.plan", "--origin", ORIGIN, "--crs", "EPSG:32632"], "not both"),
    (["-o", "{d}/x.plan", "--origin", "1,2"], "LAT,LON,ALT"),
    (["-o", "{d}/x.plan", "--origin", ORIGIN, "--units", "furlong"], "--units"),
    (["-o", "{d}/x.plan", "--origin", ORIGIN, "--altitude-mode", "agl"], "altitude-mode"),
    (["-o", "{d}/x.plan", "--origin", ORIGIN, "--split"], "sorties"),
    (["-o", "{d}/x.plan", "--crs", "EPSG:4326"], "projected"),
    (["-o", "{d}/x.kmz", "--origin", ORIGIN, "--format", "plan"], "--format plan"),
])
def test_bad_export_inputs(plans, tmp_path, args, needle):
    d, _ = plans
    args = [a.format(d=tmp_path) for a in args]
    bad(run("export", d / "m.npz", *args), needle)
    assert not any(tmp_path.iterdir())


def test_missing_plan_and_missing_extra(plans, tmp_path, monkeypatch):
    d, _ = plans
    bad(run("export", tmp_path / "none.npz", "-o", tmp_path / "x.plan", "--origin", ORIGIN), "not found")
    monkeypatch.setitem(sys.modules, "pyproj", None)  # as if the export extra were not installed
    bad(run("export", d / "m.npz", "-o", tmp_path / "x.plan", "--origin", ORIGIN), "emmd[export]")
    assert not (tmp_path / "x.plan").exists()


@pytest.mark.parametrize("args,needle", [
    (["--max-flight-time", "20"], "--home"),
    (["--home", HOME], "--max-flight-time"),
    (["--max-flight-time", "20", "--home", "1,2"], "--home"),
    (["--max-flight-time", "20", "--home", "3.75,0,20"], "--home"),          # inside the tower's keep-out cylinder
    (["--max-flight-time", "3", "--home", HOME], "least budget"),  # solved before it is refused
    (["--max-flight-time", "-1", "--home", HOME], "max-flight-time"),
])
def test_bad_sortie_inputs(tmp_path, args, needle):
    out = tmp_path / "o.csv"
    horizon = "30" if needle == "least budget" else "10"  # the same plan as the fixture's: its ends are in sight
    bad(run("plan", TURBINE, "--robot", "multirotor", "--spec", SPEC, "--horizon", horizon, "--samples", "300",
            "--max-climb-rate", "12", "-q", *args, "-o", out), needle)
    assert not any(tmp_path.iterdir())
