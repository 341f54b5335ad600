"""``emmd replan``: the receding-horizon loop of :class:`emmd_cli.pipelines.replan.Replanner` over JSON lines
(``--serve``) or against the spec's own world (``--simulate``).

Serve: one JSON object per line on standard input, ``{"executed": [[...], ...]}`` (the states executed since
the last message, possibly none; optional ``"samples"`` and ``"weights"`` replacing the domain's, ``"time"``
in seconds, ``"deadline_ms"``), and one JSON object per line on standard output, ``{"window": [[...], ...],
"mmd2": ..., "solve_ms": ..., "feasible": ...}``. A line that is not valid JSON or has a wrong shape gets
``{"error": "..."}`` and the loop goes on; end of input ends it (exit 0). Each answer is flushed at once.

A line is bounded before it is decoded: at most ``MAX_LINE_BYTES`` bytes (a longer one is skipped to its end
and answered with an error) and ``MAX_DEPTH`` levels of nesting; a key given twice, ``NaN`` or ``Infinity``
are refused. What a message may hold is bounded by the loop (:func:`emmd_cli.pipelines.replan.parsed`).
"""

from __future__ import annotations

import json
import re
import sys

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.pipelines.replan import MAX_HISTORY, Replanner
from emmd_cli.pipelines.replan_camera import DroneReplanner, MultirotorReplanner
from emmd_cli.trajectory import Trajectory

MAX_LINE_BYTES = 64 << 20  # 64 MiB: a message of 100,000 samples of three coordinates is about 6 MB
MAX_DEPTH = 8              # nesting levels of a message ({"samples": [[x, y, z], ...]} has three)
_STRINGS = re.compile(r'"(?:[^"\\]|\\.)*"')
_NOT_BRACKETS = re.compile(r"[^\[\]{}]+")


def _bounded_lines(stream, limit: int | None = None):
    """The lines of ``stream``, each read at most ``limit`` characters at a time (default MAX_LINE_BYTES); a
    longer line is consumed to its end and given as None."""
    limit = MAX_LINE_BYTES if limit is None else limit
    while True:
        line = stream.readline(limit + 1)
        if not line:
            return
        if len(line) > limit and not line.endswith("\n"):
            while True:  # skip the rest of it, in bounded pieces
                rest = stream.readline(limit)
                if not rest or rest.endswith("\n"):
                    break
            yield None
            continue
        yield line


def _no_duplicates(pairs):
    keys = [k for k, _ in pairs]
    if len(set(keys)) != len(keys):
        raise ValueError(f"key {next(k for k in keys if keys.count(k) > 1)!r} is given twice")
    return dict(pairs)


def _no_constant(name):
    raise ValueError(f"{name} is not a number a message may hold")


def decode(line: str):
    """One message line as JSON, its nesting checked before decoding (ValueError naming what is wrong)."""
    brackets = _NOT_BRACKETS.sub("", _STRINGS.sub("", line))
    if brackets:
        steps = np.frombuffer(brackets.encode(), np.uint8)
        depth = int(np.max(np.cumsum(np.where((steps == ord("[")) | (steps == ord("{")), 1, -1))))
        if depth > MAX_DEPTH:
            raise ValueError(f"a message nests {depth} levels deep, more than {MAX_DEPTH}")
    try:
        return json.loads(line, object_pairs_hook=_no_duplicates, parse_constant=_no_constant)
    except json.JSONDecodeError as err:
        raise ValueError(f"not valid JSON: {err}") from None
    except RecursionError:  # not reached within MAX_DEPTH; kept as the last line of defence
        raise ValueError("a message nests too deep") from None


def serve(replanner: Replanner | DroneReplanner | MultirotorReplanner, lines=None, out=None) -> int:
    """Answer every line of ``lines`` (default: standard input) on ``out`` (standard output); the number of
    messages answered."""
    lines = _bounded_lines(sys.stdin) if lines is None else lines
    out = sys.stdout if out is None else out
    count = 0
    for line in lines:
        if line is not None and not line.strip():
            continue
        try:
            if line is None:
                raise InputError(f"a message is longer than {MAX_LINE_BYTES >> 20} MiB")
            answer = replanner.message(decode(line))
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
    if steps > MAX_HISTORY:
        raise InputError(f"--simulate {steps}: at most {MAX_HISTORY} steps (one loop's history)")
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
