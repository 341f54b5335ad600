"""``emmd compare``: every method on the same task, scored by the same metrics.

Scores: ``mmd2`` against dense fresh samples of the domain (20,000 for meshes and
boxes; the given samples for sample files), ``coverage`` (weighted share of those
samples within sigma of the path), ``length``, ``spectral`` (the Fourier metric of SMC
on boxes of up to 3 dimensions, the Laplace-Beltrami metric on meshes, else None) and ``seconds`` (the
method's own compute time, any basis or set-up included). With both ``emmd`` and ``tsp``, two
tours as long as the E-MMD path: ``tsp-spread@emmd-length`` (the fair one: a whole tour through
fewer, spread samples, their number found by bisection) and ``tsp-cut@emmd-length`` (the full
tour cut short, which leaves part of the domain out by construction).
"""

from __future__ import annotations

import time

import numpy as np

from emmd_cli.baselines import Gaussian, NotApplicable, Task, get
from emmd_cli.baselines.smc import fourier_metric
from emmd_cli.cli.compare_camera import compare_cameras
from emmd_cli.cli.comparison import Comparison
from emmd_cli.metrics import coverage, paths_mmd2
from emmd_cli.objective import EMMD
from emmd_cli.geometry import polyline
from emmd_cli.planner import build_problem
from emmd_cli.sampling import sampler_weights
from emmd_cli.spec import load_spec
from emmd_cli.utility import importance_weights

FRESH_SAMPLES = 20_000
FOURIER_MAX_DIM = 3  # the boxes SMC's metric is scored on (SMC itself runs in 2-D and 3-D)


def density_from_spec(spec, dim: int):
    """Gaussian components of the utility when it is only Gaussian terms (else None).

    A term ``weight * exp(-|x - c|^2 / (2 s^2))`` is the density weight (2 pi s^2)^(d/2) N(c, s^2 I).
    """
    terms = list(spec.utility)
    if not terms or any(t.type != "gaussian" or t.path is not None for t in terms):
        return None
    mass = np.array([t.weight * (2 * np.pi * t.sigma**2) ** (dim / 2) for t in terms])
    if mass.sum() <= 0:
        return None
    return tuple(Gaussian(np.asarray(t.center, dtype=float), float(t.sigma), float(m / mass.sum()))
                 for t, m in zip(terms, mass))


def build_task(req) -> tuple[Task, np.ndarray, np.ndarray, object]:
    """The shared task, plus dense scoring samples and weights, and the built problem."""
    prob = build_problem(req)
    spec = load_spec(req.spec)
    dom = prob.domain
    task = Task(samples=prob.targets, weights=prob.weights, horizon=prob.horizon, step=prob.step, sigma=prob.sigma,
                seed=prob.solver.seed, bounds=prob.bounds, mesh=dom.mesh, standoff=prob.standoff,
                normals=dom.normals, density=density_from_spec(spec, dom.dim),
                start=None if prob.start is None else prob.start[0],
                shared_length=(req.bandwidth if req.bandwidth is not None else spec.bandwidth) not in (None, "auto"))
    if dom.draw is not None:
        surf, nrm, fields = dom.draw(FRESH_SAMPLES, np.random.default_rng(task.seed + 10_000))
        fresh = surf + prob.standoff * nrm if prob.standoff > 0 else surf
        fresh_w = importance_weights(spec.utility, surf, nrm, fields, sampler_weights(dom, surf))
    else:
        fresh, fresh_w = prob.targets, prob.weights
    return task, fresh, fresh_w, prob


def spectral_score(task: Task, paths: np.ndarray, fresh, fresh_w):
    """The Fourier metric on boxes of up to FOURIER_MAX_DIM dimensions (it has K^d coefficients: 8^5 of them
    over 20,000 samples would take gigabytes), the Laplace-Beltrami metric on meshes, else None."""
    if task.bounds is not None:
        if task.dim > FOURIER_MAX_DIM:
            return None
        return float(fourier_metric(paths, fresh, fresh_w, task.bounds))
    if task.mesh is not None:
        from emmd_cli.baselines.lb_spectral import spectral_metric  # optional extra (robust-laplacian)

        return float(spectral_metric(paths, fresh, fresh_w, *task.mesh))
    return None


def score(task: Task, paths: np.ndarray, seconds: float, fresh, fresh_w, obj: EMMD) -> dict:
    """Every metric of ``paths``; ``obj``: the E-MMD of the scoring samples at the task's bandwidth."""
    return {"mmd2": float(paths_mmd2(obj, paths)[0]),
            "coverage": coverage(fresh, fresh_w, paths, task.sigma), "length": polyline.length(paths),
            "spectral": spectral_score(task, paths, fresh, fresh_w), "seconds": float(seconds)}


def compare(req, methods: list[str], progress=None) -> Comparison:
    """Each method's {mmd2, coverage, length, spectral, seconds} or {"skipped": reason}; a drone task goes
    to :func:`emmd_cli.cli.compare_camera.compare_cameras` (seen shares instead)."""
    if req.robot != "point":
        return compare_cameras(req, methods, progress)
    for name in methods:
        get(name)  # unknown names fail before any work
    task, fresh, fresh_w, prob = build_task(req)
    obj = EMMD(fresh, fresh_w, task.sigma)  # one constant term for every method's score
    out, paths = {}, {}
    for name in methods:
        if progress:
            progress(name)
        try:
            res = get(name)(task)
        except NotApplicable as why:
            out[name] = {"skipped": str(why)}
            continue
        paths[name] = res.paths
        out[name] = score(task, res.paths, res.seconds, fresh, fresh_w, obj) | {"info": res.info}
    if "emmd" in paths and "tsp" in paths:
        from emmd_cli.baselines.tsp import spread_path, surface_dim, tsp_path  # optional extra (fast-tsp)

        length, dim = out["emmd"]["length"], surface_dim(task)
        t0 = time.perf_counter()
        spread, info = spread_path(task.samples, task.weights, task.horizon, length, task.seed, dim=dim)
        out["tsp-spread@emmd-length"] = score(task, spread[None], time.perf_counter() - t0, fresh, fresh_w, obj) | {
            "info": info}
        cut = tsp_path(task.samples, task.horizon, length=length, weights=task.weights, seed=task.seed, dim=dim)[None]
        out["tsp-cut@emmd-length"] = score(task, cut, out["tsp"]["seconds"], fresh, fresh_w, obj)
        paths["tsp-spread@emmd-length"], paths["tsp-cut@emmd-length"] = spread[None], cut
    return Comparison(methods=out, task={"horizon": task.horizon, "samples": int(len(task.samples)),
                                         "sigma": task.sigma, "step": task.step, "scored_against": int(len(fresh)),
                                         "input": prob.domain.source}, paths=paths, problem=prob)
