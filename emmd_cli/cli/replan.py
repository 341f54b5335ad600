"""``emmd replan``: the receding-horizon loop of :class:`emmd_cli.pipelines.replan.Replanner` over JSON lines
(``--serve``) or against the spec's own world (``--simulate``).

Serve: one JSON object per line on standard input, ``{"executed": [[...], ...]}`` (the states executed since
the last message, possibly none; optional ``"samples"`` and ``"weights"`` replacing the domain's, ``"time"``
in seconds, ``"deadline_ms"``), and one JSON object per line on standard output, ``{"window": [[...], ...],
"mmd2": ..., "solve_ms": ..., "feasible": ...}``. A line that is not valid JSON or has a wrong shape gets
``{"error": "..."}`` and the loop goes on; end of input ends it (exit 0). Each answer is flushed at once.
"""

from __future__ import annotations

import json
import sys

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.pipelines.replan import Replanner
from emmd_cli.pipelines.replan_camera import DroneReplanner, MultirotorReplanner
from emmd_cli.trajectory import Trajectory


def serve(replanner: Replanner | DroneReplanner | MultirotorReplanner, lines=None, out=None) -> int:
    """Answer every line of ``lines`` (default: standard input) on ``out`` (standard output); the number of
    messages answered."""
    lines = sys.stdin if lines is None else lines
    out = sys.stdout if out is None else out
    count = 0
    for line in lines:
        if not line.strip():
            continue
        try:
            answer = replanner.message(json.loads(line))
        except json.JSONDecodeError as err:
            answer = {"error": f"not valid JSON: {err}"}
        except (InputError, ValueError, TypeError) as err:
            answer = {"error": str(err)}
        out.write(json.dumps(answer, allow_nan=False) + "\n")
        out.flush()
        count += 1
    return count


def simulate(replanner: Replanner | DroneReplanner | MultirotorReplanner, steps: int,
             execute: int) -> tuple[Trajectory, list[dict]]:
    """Run the loop for ``steps`` executed states, executing ``execute`` states of each window (the world as
    the problem's); the executed trajectory (its robot's kind) and each window's report."""
    if execute < 1 or execute > replanner.window:
        raise InputError(f"--execute must be from 1 to the window ({replanner.window}), got {execute}")
    if steps < 1:
        raise InputError(f"--simulate needs at least one step, got {steps}")
    reports, window = [], replanner.plan()
    flown = []
    while len(flown) < steps:
        take = window.states[:min(execute, steps - len(flown))]
        flown.extend(take)
        reports.append({"mmd2": window.mmd2, "solve_ms": window.solve_ms, "feasible": window.feasible})
        replanner.execute(np.asarray(take))
        if len(flown) < steps:
            window = replanner.plan()
    return replanner.as_trajectory(np.asarray(flown)), reports
