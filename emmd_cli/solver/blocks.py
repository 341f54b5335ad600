"""Names for the entries of a robot's constraint vectors, and the worst entry by name.

A robot's ``layout()`` returns ``(equality parts, inequality parts)``: the :class:`Part` s whose values
``equality(z)`` and ``inequality(z)`` concatenate, in order (each part's values flattened in C order).
:func:`worst` finds the most violated entry and names it: the part, and its index along each axis
(``agent``, ``step``, ``point``, ...). Values are the solver's scaled constraint values (dimensionless:
an inequality g <= 0 or an equality h = 0; positive g or nonzero h is violated); the diagnostics of
``-v`` and ``--json``'s ``solver_trace`` print them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Part:
    """``shape`` entries of the constraint called ``name``, indexed along ``axes`` (one name per axis);
    ``fixed``: (axis, index) pairs that hold for every entry (a fleet agent's parts: its agent)."""

    name: str
    shape: tuple
    axes: tuple
    fixed: tuple = ()

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))


def agent_parts(parts: list[Part], agent: int) -> list[Part]:
    """A fleet agent's parts: the same names and shapes, at ``agent``."""
    return [Part(p.name, p.shape, p.axes, (("agent", agent), *p.fixed)) for p in parts]


@dataclass(frozen=True)
class Worst:
    """The most violated constraint entry: its part's name, where (axis -> index), its scaled value (the smooth
    one the solver sees), whether it is an equality, its position in the equality or inequality values, and the
    same entry with exact geometry where an exact test exists (``exact``; None: none, or the same)."""

    name: str
    where: dict
    value: float
    equality: bool = False
    index: int = 0
    exact: float | None = None

    def describe(self) -> str:
        at = " ".join(f"{axis} {index}" for axis, index in self.where.items())
        value = f"{self.value:.3g}" if self.exact is None else f"smooth {self.value:.3g}, exact {self.exact:.3g}"
        return f"{self.name}{' ' + at if at else ''} ({value})"

    def as_dict(self) -> dict:
        out = {"constraint": self.name, **{k: int(v) for k, v in self.where.items()}, "value": float(self.value)}
        return out if self.exact is None else {**out, "exact": float(self.exact)}


def _locate(parts: list[Part], flat: int) -> tuple[Part, dict]:
    k = 0
    for part in parts:
        if flat < k + part.size:
            index = np.unravel_index(flat - k, part.shape)
            return part, {**dict(part.fixed), **{axis: int(i) for axis, i in zip(part.axes, index)}}
        k += part.size
    raise IndexError(f"constraint entry {flat} beyond the layout ({k} entries)")


def worst(layout: tuple[list[Part], list[Part]], h: np.ndarray, g: np.ndarray) -> Worst | None:
    """The entry of h (|h|) or g (g) with the largest violation, named by ``layout``; None when there are
    no constraints. A layout that does not add up to the values raises ValueError (a robot's bug)."""
    eq, ineq = layout
    for parts, values in ((eq, h), (ineq, g)):
        if sum(p.size for p in parts) != len(values):
            raise ValueError(f"layout of {sum(p.size for p in parts)} entries for {len(values)} constraint values")
    best = None
    if len(h):
        i = int(np.argmax(np.abs(h)))
        best = (abs(float(h[i])), True, i)
    if len(g):
        i = int(np.argmax(g))
        if best is None or float(g[i]) > best[0]:
            best = (float(g[i]), False, i)
    if best is None:
        return None
    value, is_eq, i = best
    part, where = _locate(eq if is_eq else ineq, i)
    return Worst(part.name, where, value, is_eq, i)
