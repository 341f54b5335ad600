"""A 20-problem slice of the problem zoo (``benchmarks/zoo.py``: one problem of each class in turn, plan seed 0),
planned through the command line and judged by the zoo's independent checkers: every problem with a witness exits
0 with a plan the checker certifies, every problem infeasible by construction exits 2 naming the reason."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.heavy
def test_a_slice_of_the_zoo_plans_and_is_certified(tmp_path):
    out = tmp_path / "zoo.json"
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "zoo.py"), "--slice", "20", "--seeds", "0",
                        "--out", str(out)], capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr[-2000:]
    records = json.loads(out.read_text())["records"]
    assert len(records) == 20
    failed = [(x["name"], x.get("exit"), x.get("error", ""), x.get("independent_violations"))
              for x in records if x["expect"] == "feasible" and not (x.get("exit") == 0 and x.get("certified"))]
    assert not failed, failed
    assert all(x.get("refused") for x in records if x["expect"] == "infeasible")
