"""``emmd evaluate``: metrics of a trajectory file against samples (a file, or INPUT sampled as plan does)."""

from __future__ import annotations

import numpy as np

from emmd_cli.errors import InputError


def evaluate_trajectory(trajectory: str, input: str | None = None, samples_file: str | None = None,
                        spec: str | None = None, count: int | None = None, standoff: float | None = None,
                        bandwidth: float | None = None, radius: float | None = None,
                        seed: int | None = None) -> dict:
    """Metrics dict (see :mod:`emmd_cli.metrics`) plus the bandwidth and sample count used."""
    from emmd_cli.initial import auto_bandwidth
    from emmd_cli.io import read_trajectory
    from emmd_cli.metrics import trajectory_metrics
    from emmd_cli.planner import PlanRequest, build_samples

    paths, stored_bw = read_trajectory(trajectory)
    if samples_file is not None:
        ss = build_samples(PlanRequest(input=samples_file, standoff=0.0))
    else:
        ss = build_samples(PlanRequest(input=input, spec=spec, samples=count, standoff=standoff, seed=seed))
    if ss.targets.shape[1] != paths.shape[2]:
        raise InputError(f"the trajectory is {paths.shape[2]}-D but the samples are {ss.targets.shape[1]}-D")
    sigma = bandwidth or stored_bw
    if sigma is None:
        sigma = auto_bandwidth(ss.targets, ss.weights, paths.shape[0] * paths.shape[1], np.random.default_rng(0))
    m = trajectory_metrics(ss.targets, ss.weights, paths, sigma, radius)
    m.update({"bandwidth": float(sigma), "samples": int(len(ss.targets)),
              "horizon": int(paths.shape[1]), "agents": int(paths.shape[0])})
    return m
