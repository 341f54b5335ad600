"""Does the coarse-to-fine bandwidth schedule help? The bunny (issue 2 settings) and the 2-D mixture,
each solved with ``solver.schedule`` off and on from the same seeds; MMD^2 against fresh samples."""

from __future__ import annotations

import statistics
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from _common import emit
from bunny import SIGMA, STANDOFF, STEP, unit_bunny
from mixture2d import draw


def main(seeds: int = 4) -> None:
    from emmd_cli.metrics import mmd2
    from emmd_cli.planner import PlanRequest, build_problem, solve

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        bunny = unit_bunny(tmp)
        fresh_mix = draw(20000, np.random.default_rng(0))
        for name in ("bunny", "mixture2d"):
            res = {False: [], True: []}
            for seed in range(seeds):
                if name == "bunny":
                    req = PlanRequest(input=bunny, horizon=200, samples=1000, bandwidth=SIGMA, standoff=STANDOFF,
                                      max_step=STEP, seed=seed)
                else:
                    path = Path(tmp) / f"mix{seed}.csv"
                    np.savetxt(path, draw(5000, np.random.default_rng(100 + seed)), delimiter=",", header="x,y",
                               comments="")
                    req = PlanRequest(input=str(path), horizon=100, seed=seed)
                prob = build_problem(req)
                if name == "bunny":
                    s, n, _ = prob.domain.draw(20000, np.random.default_rng(10_000))
                    fresh = s + STANDOFF * n
                else:
                    fresh = fresh_mix
                for sched in (False, True):
                    plan = solve(replace(prob, solver=replace(prob.solver, schedule=sched)))
                    res[sched].append(mmd2(fresh, np.full(len(fresh), 1 / len(fresh)), plan.trajectory.states, prob.sigma)[0])
            out[name] = {"median_mmd2_fresh_off": statistics.median(res[False]),
                         "median_mmd2_fresh_on": statistics.median(res[True]), "off": res[False], "on": res[True]}
    emit("ablation_schedule", out)


if __name__ == "__main__":
    main()
