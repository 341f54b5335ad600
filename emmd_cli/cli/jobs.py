"""JOBS.yaml for ``emmd batch``: jobs, defaults and a sweep, checked against ``emmd plan``'s own options.

    defaults: {horizon: 200}            # merged into every job (a job's own keys win)
    sweep: {seed: [0, 1, 2]}            # option -> values: the Cartesian product over every job
    jobs:
      - {input: bunny}
      - {input: part.stl, max-step: 0.01, name: part}

Keys are the long names of ``emmd plan`` options (``max-step``, ``compress`` ...) plus ``input``
and an optional ``name``; each mapping is parsed by ``emmd plan``'s own command-line parser
(types, ranges, choices), so a typo or a bad value fails (InputError, exit 2) before any job runs. Options that
concern one run's terminal and files (output, json, preview, quiet, verbose, debug) are the
batch's business and are refused. Paths are relative to JOBS.yaml. The YAML is bounded as a spec's is
(:func:`emmd_cli.spec.load_yaml`), and every job's and every sweep value's ``input`` and ``spec`` are checked
(they exist; regular files within :data:`emmd_cli.text.MAX_INPUT_BYTES`; not ``-``) before any job runs.
"""

from __future__ import annotations

import difflib
import itertools
import math
import re
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

import yaml

from emmd_cli.cli.options import plan_request
from emmd_cli.domains.load import resolve_input
from emmd_cli.errors import InputError
from emmd_cli.spec import load_yaml, resolve_spec
from emmd_cli.text import input_file

NOT_PER_JOB = {"output", "json_out", "preview", "quiet", "verbose", "debug"}
TOP_KEYS = {"jobs", "defaults", "sweep"}
MAX_JOBS = 100_000  # jobs one batch runs (its records and summary hold one row each)


@dataclass(frozen=True)
class Job:
    """One plan: ``name`` (unique, file-safe), ``options`` (keyword arguments of ``emmd plan`` by
    parameter name, converted; ``input`` and ``spec`` as given or made absolute)."""

    name: str
    options: dict = field(default_factory=dict)


def plan_options(command) -> dict:
    """Long option name (``max-step``, ``compress``, ``input``) -> the parameter of ``emmd plan``."""
    table = {}
    for p in command.params:
        if p.name in NOT_PER_JOB:
            continue
        longs = [o[2:] for o in p.opts if o.startswith("--")]
        table[longs[0] if longs else p.name] = p
    return table


def _argv(key: str, value, param) -> list[str]:
    """The command-line words that give ``param`` this YAML value."""
    if key == "input":
        return [str(value)]
    if getattr(param, "is_flag", False):
        if not isinstance(value, bool):
            return [f"--{key}", str(value)]  # refused by the parser: a flag takes no value
        if value:
            return [f"--{key}"]
        off = [o for o in getattr(param, "secondary_opts", []) if o.startswith("--")]
        return off[:1]
    if isinstance(value, list) and value and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                 for v in value):
        value = ",".join(repr(v) for v in value)  # --home X,Y,Z and --gimbal-pitch MIN,MAX as lists
    elif isinstance(value, bool) or isinstance(value, (list, dict)) or value is None:
        value = repr(value)  # no option of plan takes these: the parser names the bad value
    return [f"--{key}", str(value)]


def _options(mapping, command, table: dict, where: str, base: Path) -> dict:
    """A job's mapping checked and converted by ``emmd plan``'s own parser (types, ranges, choices)."""
    if not isinstance(mapping, dict):
        raise InputError(f"{where}: expected a mapping of option: value, got {type(mapping).__name__}")
    argv, given = [], []
    for key, value in mapping.items():
        if key == "name":
            continue
        if key not in table:
            near = difflib.get_close_matches(str(key), list(table) + ["name"], n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise InputError(f"{where}: unknown option '{key}'{hint}; the keys are emmd plan's long option names")
        if key in ("input", "spec") and isinstance(value, str) and value != "-" and (base / value).exists():
            value = str((base / value).resolve())
        argv += _argv(key, value, table[key])
        given.append(table[key].name)
    try:
        ctx = command.make_context("plan", argv)
    except Exception as err:  # the parser's usage errors: their message names the option and the value
        message = err.format_message() if hasattr(err, "format_message") else str(err)
        raise InputError(f"{where}: {message}") from None
    return {name: (v.value if isinstance(v := ctx.params[name], Enum) else v) for name in given}


def _check_files(options: dict, where: str) -> None:
    """The input and spec of a job (or of a sweep's value) exist (files, bundled meshes or examples) and are
    regular files within :data:`emmd_cli.text.MAX_INPUT_BYTES`, before any job runs."""
    for key, resolve in (("input", resolve_input), ("spec", resolve_spec)):
        value = options.get(key)
        if value == "-":
            raise InputError(f"{where}: {key} '-' (standard input) cannot be shared by batch jobs: give a file")
        if value is not None:
            try:
                input_file(resolve(value))
            except InputError as err:
                raise InputError(f"{where}: {err}") from None


def _sweep_value(key: str, value, i: int, command, table: dict, base: Path) -> dict:
    """One value of a sweep, converted and checked as a job's own keys are (files included)."""
    where = f"sweep.{key}[{i}]"
    options = _options({key: value}, command, table, where, base)
    _check_files(options, where)
    try:
        plan_request(options)
    except InputError as err:
        raise InputError(f"{where}: {err}") from None
    return options


def _slug(value) -> str:
    return re.sub(r"[^A-Za-z0-9.]+", "_", str(value)).strip("_")[:40] or "x"


def load_jobs(text: str, command, base: Path) -> list[Job]:
    """Parse JOBS.yaml text into the expanded, validated list of jobs (InputError on any problem)."""
    try:
        doc = load_yaml(text, "JOBS.yaml")
    except yaml.YAMLError as err:
        raise InputError(f"JOBS.yaml is not valid YAML: {err}".splitlines()[0]) from None
    if not isinstance(doc, dict) or "jobs" not in doc:
        raise InputError("JOBS.yaml needs a 'jobs:' list (and optionally 'defaults:' and 'sweep:')")
    unknown = set(doc) - TOP_KEYS
    if unknown:
        raise InputError(f"JOBS.yaml: unknown top-level key(s) {', '.join(map(str, sorted(unknown)))} "
                         f"(known: {', '.join(sorted(TOP_KEYS))})")
    table = plan_options(command)
    defaults = _options(doc.get("defaults") or {}, command, table, "defaults", base)
    sweep = doc.get("sweep") or {}
    if not isinstance(sweep, dict) or any(not isinstance(v, list) or not v for v in sweep.values()):
        raise InputError("sweep: expected option: [value, ...] with at least one value each")
    sweeps = [[(k, _sweep_value(k, v, i, command, table, base)) for i, v in enumerate(values)]
              for k, values in sweep.items()]
    jobs = doc["jobs"]
    if not isinstance(jobs, list) or not jobs:
        raise InputError("jobs: expected a non-empty list of mappings")
    count = len(jobs) * math.prod(len(values) for values in sweeps)
    if count > MAX_JOBS:
        raise InputError(f"JOBS.yaml expands to {count} jobs, more than the {MAX_JOBS} one batch runs: split it")
    out = []
    for i, entry in enumerate(jobs):
        where = f"jobs[{i}]"
        own = _options(entry, command, table, where, base)
        merged = {**defaults, **own}
        if "input" not in merged and "spec" not in merged:
            raise InputError(f"{where}: needs 'input' (or a 'spec' that names the domain)")
        _check_files(merged, where)
        try:  # converted as emmd plan converts its options (lists of numbers, frames, lengths and rates)
            plan_request(merged)
        except InputError as err:
            raise InputError(f"{where}: {err}") from None
        stem = entry.get("name") or Path(str(merged.get("input") or merged.get("spec"))).stem
        for combo in itertools.product(*sweeps) if sweeps else [()]:
            options = dict(merged)
            for _, opt in combo:
                options.update(opt)
            parts = [_slug(stem)] + [f"{_slug(k)}{_slug(v)}" for k, o in combo for v in o.values()]
            out.append(Job(name=f"{len(out):03d}-" + "-".join(parts), options=options))
    return out
