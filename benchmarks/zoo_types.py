"""The record every problem generator of the zoo (``benchmarks/zoo.py``) returns.

A :class:`ZooProblem` is a plan request a user could have typed (files to write into an empty folder
and the ``emmd plan`` arguments that name them), together with a *witness*: a trajectory built by the
generator, independently of the planner, that satisfies every constraint of the request. The witness is
certified by the generator's own independent checker (which imports nothing from ``emmd_cli``), so "a
feasible plan exists" is known for every problem that ``expect``s one. Problems that are infeasible by
construction (a start inside a wall) carry no witness and expect exit 2 before any solving.

Lengths are in the problem's own units (the mesh's or the box's), angles in radians, ``dt`` in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class ZooProblem:
    """One generated problem.

    - ``name``: unique and stable, ``family/class/variant/seed`` (e.g. ``plane/walls/kinematic/3``);
    - ``klass``: the class the summary groups by (e.g. ``plane-walls-kinematic``, ``drone-plates``);
    - ``robot``: ``point``, ``drone``, ``multirotor`` or ``panda``;
    - ``files``: relative file name -> content (text or bytes) to write into the problem's folder;
    - ``args``: the ``emmd plan`` arguments (after ``plan``) naming those files by their relative names,
      without ``-o``, ``--json`` and ``--seed`` (the runner adds them);
    - ``witness``: the witness's states, (T, w) or (A, T, w) for a fleet, in the columns ``witness_columns``
      of the planner's CSV after ``t`` (``agent`` left out), or None when ``expect`` is ``"infeasible"``;
    - ``dt``: seconds per step (the CSV's ``t`` is step x dt);
    - ``check``: everything the independent checker needs (bounds, zones, mesh file, speeds, ...);
    - ``expect``: ``"feasible"`` (a witness exists: exit 0 expected) or ``"infeasible"`` (exit 2 up front,
      ``reason`` names what the error message should say);
    - ``seeds``: the plan seeds to run it with.
    """

    name: str
    klass: str
    robot: str
    files: dict
    args: list
    witness: np.ndarray | None
    witness_columns: tuple
    dt: float
    check: dict
    expect: str = "feasible"
    reason: str = ""
    seeds: tuple = (0,)
    tags: dict = field(default_factory=dict)

    def write(self, folder: Path) -> Path:
        """Write the files into ``folder`` (created) and return it."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        for rel, content in self.files.items():
            path = folder / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            if isinstance(content, bytes):
                path.write_bytes(content)
            else:
                path.write_text(content)
        return folder

    def witness_csv(self) -> str:
        """The witness as the planner's CSV (``agent`` first for a fleet, then ``t``)."""
        W = np.asarray(self.witness, dtype=float)
        fleet = W.ndim == 3
        rows = W if fleet else W[None]
        head = (["agent"] if fleet else []) + ["t", *self.witness_columns]
        lines = [",".join(head)]
        for a, states in enumerate(rows):
            for k, s in enumerate(states):
                lead = [str(a)] if fleet else []
                lines.append(",".join(lead + [repr(k * self.dt)] + [repr(float(v)) for v in s]))
        return "\n".join(lines) + "\n"
