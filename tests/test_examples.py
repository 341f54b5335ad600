"""Every shipped example spec is valid; the self-contained ones plan (tiny budgets)."""

from pathlib import Path

import pytest

from emmd_cli.planner import PlanRequest, plan
from emmd_cli.spec import load_spec

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.yaml"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_parses(path):
    spec = load_spec(str(path))
    assert spec.domain is not None


@pytest.mark.parametrize("name,iterations", [("box_hotspots.yaml", 30), ("bunny_inspect.yaml", 30),
                                             ("two_agents.yaml", 30), ("obstacles_2d.yaml", 100)])
def test_example_plans(name, iterations):
    """(30 iterations leave the yard's path cut through its wall: the penalty has not grown yet, and 30 steps
    cannot hold the detour around it; exit 3 then, honestly.)"""
    path = next(p for p in EXAMPLES if p.name == name)
    res = plan(PlanRequest(spec=str(path), horizon=30, samples=300, max_iter=iterations))
    assert res.trajectory.states.shape[1] == 30
    assert res.feasible


MISSIONS = Path(__file__).resolve().parents[1] / "examples" / "missions"


def test_mission_examples_read_by_other_tools():
    """The export examples (examples/missions) parse with readers we did not write: pymavlink's waypoint
    loader, json, zipfile and ElementTree, csv, rosbags; each holds the same 30 waypoints."""
    import csv as csv_module
    import json as json_module
    import xml.etree.ElementTree as ET
    import zipfile

    from pymavlink import mavwp
    from rosbags.rosbag2 import Reader

    loader = mavwp.MAVWPLoader()
    loader.load(str(MISSIONS / "turbine.waypoints"))
    assert sum(loader.wp(i).command == 16 for i in range(loader.count())) == 31  # home and 30 waypoints
    plan = json_module.loads((MISSIONS / "turbine.plan").read_text())
    assert plan["fileType"] == "Plan" and sum(i["command"] == 16 for i in plan["mission"]["items"]) == 30
    with zipfile.ZipFile(MISSIONS / "turbine.kmz") as z:
        root = ET.fromstring(z.read("wpmz/waylines.wpml"))
    assert len(root.findall(".//{http://www.opengis.net/kml/2.2}Placemark")) == 30
    doc = json_module.loads((MISSIONS / "turbine.geojson").read_text())
    assert sum(f["geometry"]["type"] == "Point" for f in doc["features"]) == 30
    with open(MISSIONS / "turbine_litchi.csv", newline="") as fh:
        assert len(list(csv_module.DictReader(fh))) == 30
    with Reader(MISSIONS / "turbine_bag") as bag:
        assert {c.topic for c in bag.connections} >= {"/emmd/path", "/emmd/poses", "/emmd/kind"}
