"""Robot models: decision variables -> states -> domain points, running cost, constraints.

Every robot implements :class:`Robot`, in the solver's internal units (lengths
divided by the position bandwidth; angles in radians), so one solver loop
(:func:`emmd_cli.solver.optimize.optimize`) and one contract test serve them all.
A new robot is one module here plus one pipeline in :mod:`emmd_cli.pipelines`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from emmd_cli.solver.blocks import Part
from emmd_cli.solver.problem import Block


class Robot(Protocol):
    """The contract between a robot model and the solver.

    - ``poses(z) -> (P, R)``: positions (N, d) that the kernel compares and their rotations
      (N, 3, 3), or None for point robots;
    - ``chain(z, gP, gD)``: the gradient in z of a function of the poses, from its gradients in
      the positions (N, d) and in body rotation increments d (R -> R Exp(d), (N, 3) or None);
    - ``running_cost(z) -> (value, gradient)``;
    - ``equality(z)`` / ``inequality(z)``: constraint blocks (h = 0, g <= 0), see :data:`emmd_cli.solver.problem.Block`;
    - ``violation(z)``: the largest violation relative to the bound it breaks (0 when feasible);
    - ``recentre(z)``: a re-parametrization between outer iterations that leaves every pose unchanged;
    - ``freeze(z)``: linearize the clearance at z (None restores the exact function);
    - ``finish(z)``: an exact last pass after the projection (the panda's limit clipping);
    - ``projection_rounds``: rounds of the final projection;
    - ``layout()``: the named parts of the equality and inequality values (:mod:`emmd_cli.solver.blocks`).
    """

    projection_rounds: int

    def poses(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]: ...

    def chain(self, z: np.ndarray, gP: np.ndarray, gD: np.ndarray | None) -> np.ndarray: ...

    def running_cost(self, z: np.ndarray) -> tuple[float, np.ndarray]: ...

    def equality(self, z: np.ndarray) -> Block: ...

    def inequality(self, z: np.ndarray) -> Block: ...

    def violation(self, z: np.ndarray) -> float: ...

    def recentre(self, z: np.ndarray) -> np.ndarray: ...

    def freeze(self, z: np.ndarray | None) -> None: ...

    def finish(self, z: np.ndarray) -> np.ndarray: ...

    def layout(self) -> tuple[list[Part], list[Part]]: ...


def acceleration_cost(X: np.ndarray) -> tuple[float, np.ndarray]:
    """sum_t |x_{t+1} - 2 x_t + x_{t-1}|^2 over a (T, k) sequence and its gradient (T, k)."""
    A = X[2:] - 2 * X[1:-1] + X[:-2]
    g = np.zeros_like(X)
    g[2:] += 2 * A
    g[1:-1] -= 4 * A
    g[:-2] += 2 * A
    return float(np.sum(A * A)), g


def clearance_parts(T: int) -> list[Part]:
    """The parts of a clearance block over :func:`emmd_cli.geometry.clearance.clearance_points` of T waypoints:
    the waypoints, then one point of each segment."""
    return [Part("clearance", (T,), ("step",)), Part("clearance_segment", (T - 1,), ("step",))]
