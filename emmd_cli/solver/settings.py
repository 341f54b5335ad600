"""``SolverSettings``: the one settings type of the solve path, from a pipeline down to the augmented
Lagrangian (:mod:`emmd_cli.solver.lagrangian`), NCG (:mod:`emmd_cli.solver.ncg`) and the restarts."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, fields

from emmd_cli import defaults


@dataclass(frozen=True)
class SolverSettings:
    """AL-NCG settings.

    What a plan chooses (and reports in its config, :meth:`as_dict`): ``max_iter`` NCG iterations in
    all (over every outer iteration and stage), feasibility tolerance ``tol`` (relative to the bound
    broken most), running-cost weight ``smoothness``, ``beta`` rule (:data:`emmd_cli.solver.ncg.BETA_RULES`),
    coarse-to-fine ``schedule`` (point robots), ``seed`` of the initial tour, ``restarts`` (initial tours,
    :mod:`emmd_cli.solver.restarts`) and the ``workers`` threads that solve them, convergence ``rtol``
    (relative decrease of the objective over ``window`` iterations below it, and feasible: stop; 0: off),
    ``backtrack`` (the line search starts from the last step's scale and falls back to backtracking,
    :func:`emmd_cli.solver.ncg.minimize`; on for every robot: without it SciPy's search fails at the first
    step once the penalty is large, and the solve stalls), and ``time_limit``, the seconds a solve may take (None: no
    limit); ``deadline`` is that limit as a ``time.monotonic()`` instant, set when the solve starts, after
    which NCG and the augmented Lagrangian stop with ``"time limit"`` (the restoration and the exact verdict
    still run)).

    The augmented Lagrangian's own constants: ``gtol`` (stationarity, largest entry of grad L),
    ``inner_iter`` NCG iterations per outer iteration at most, initial penalty ``rho0``, its growth
    ``gamma`` when the violation did not shrink by the factor ``tau``, its cap ``rho_max``, and
    ``max_outer`` outer iterations at most.
    """

    max_iter: int = 400
    tol: float = defaults.TOL
    smoothness: float = defaults.SMOOTHNESS
    beta: str = defaults.BETA
    schedule: bool = False
    seed: int = 0
    restarts: int = 1
    workers: int = 1
    rtol: float = 0.0
    backtrack: bool = True
    time_limit: float | None = None
    deadline: float | None = None
    gtol: float = 1e-5
    window: int = 10
    inner_iter: int = 60
    rho0: float = 10.0
    gamma: float = 10.0
    tau: float = 0.5
    rho_max: float = 1e8
    max_outer: int = 50

    def as_dict(self) -> dict:
        """The settings a plan chooses (the augmented Lagrangian's constants left out)."""
        out = asdict(self)
        return {f.name: out[f.name] for f in fields(self) if f.name in PLAN_FIELDS}


PLAN_FIELDS = ("max_iter", "tol", "smoothness", "beta", "schedule", "seed", "restarts", "workers", "rtol",
               "backtrack", "time_limit")


def past(deadline: float | None) -> bool:
    """The deadline (``time.monotonic()`` seconds) has passed."""
    return deadline is not None and time.monotonic() > deadline
