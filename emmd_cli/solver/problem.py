"""What the solver minimizes: ``Problem`` (a smooth cost and constraint blocks) and the block type that
robot models implement (:class:`emmd_cli.robots.Robot`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

# A constraint block: its values at z and vjp(v) = J(z)^T v.
Block = tuple[np.ndarray, Callable[[np.ndarray], np.ndarray]]
ConstraintFn = Callable[[np.ndarray], Block]


def no_constraint(z: np.ndarray) -> Block:
    """An empty constraint block."""
    return np.zeros(0), lambda v: np.zeros_like(z)


@dataclass
class Problem:
    """Minimize ``cost(z) -> (f, grad)`` subject to ``equality(z)`` = 0 and ``inequality(z)`` <= 0 (blocks;
    None: none); ``violation(z)`` is the reported violation measure (default: the largest |h| or g), and
    ``recentre(z)`` a re-parametrization between outer iterations that changes nothing the cost sees;
    ``layout()`` names the constraint entries (:mod:`emmd_cli.solver.blocks`), ``reroute(z)`` is a feasibility
    phase's other start (a path moved around what it is stuck in), and ``barrier(z) -> int`` counts what no
    step may add to (the chords through zones: the augmented Lagrangian never lets a path tunnel through a
    wall thinner than a step, where the penalty, proportional to the depth, is too weak to stop it); ``exact(z)``
    the inequality values with exact geometry (the diagnostics name a clearance entry's exact value)."""

    cost: Callable[[np.ndarray], tuple[float, np.ndarray]]
    equality: ConstraintFn | None = None
    inequality: ConstraintFn | None = None
    violation: Callable[[np.ndarray], float] | None = None
    recentre: Callable[[np.ndarray], np.ndarray] | None = None
    layout: Callable[[], tuple] | None = None
    reroute: Callable[[np.ndarray], np.ndarray] | None = None
    barrier: Callable[[np.ndarray], int] | None = None
    exact: Callable[[np.ndarray], np.ndarray] | None = None

    def blocks(self, z: np.ndarray) -> tuple[Block, Block]:
        """The equality and inequality blocks at z (empty ones for None)."""
        return tuple(no_constraint(z) if fn is None else fn(z) for fn in (self.equality, self.inequality))
