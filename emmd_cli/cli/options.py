"""The command line's option values as a planner reads them: ``--bandwidth``, number lists (``--home X,Y,Z``,
``--gimbal-pitch MIN,MAX``), the frame of ``--origin``/``--crs``, and a whole ``emmd plan`` request
(:func:`plan_request`), which ``emmd plan`` and every job of ``emmd batch`` go through alike.
"""

from __future__ import annotations

import math
from dataclasses import fields
from enum import Enum

from emmd_cli.errors import InputError
from emmd_cli.exchange.georef import Projected, parse_origin
from emmd_cli.pipelines.types import PlanRequest

POSITIVE = ("max_step", "max_turn", "dt", "max_speed", "max_accel", "max_turn_rate", "min_turn_radius",
            "max_climb_rate", "max_yaw_rate", "max_pitch_rate", "max_flight_time", "time_limit", "sigma_roll")
NOT_NEGATIVE = ("standoff", "clearance", "min_separation")


def bandwidth_option(value: str | None):
    """--bandwidth: a positive length, or "auto" or "moments", or None."""
    if value is None or value in ("auto", "moments"):
        return value
    try:
        bw = float(value)
    except ValueError:
        raise InputError(f"--bandwidth must be a positive length, 'auto' or 'moments', got {value!r}") from None
    if not (bw > 0 and bw != float("inf")):
        raise InputError(f"--bandwidth must be a positive length, 'auto' or 'moments', got {value!r}")
    return bw


def pair_option(name: str, value: str | None):
    """Two comma-separated numbers ``A,B`` as floats, or None."""
    if value is None:
        return None
    try:
        a, b = (float(v) for v in value.split(","))
    except ValueError:
        raise InputError(f"--{name} takes two numbers MIN,MAX, got {value!r}") from None
    return a, b


def numbers_option(name: str, value: str | None):
    """Comma-separated numbers as a tuple of floats, or None."""
    if value is None:
        return None
    try:
        return tuple(float(v) for v in value.split(","))
    except ValueError:
        raise InputError(f"--{name} takes comma-separated numbers, got {value!r}") from None


def georef_option(origin: str | None, crs: str | None):
    """The frame of --origin LAT,LON,ALT or --crs EPSG:CODE (not both), or None."""
    if origin is not None and crs is not None:
        raise InputError("give --origin or --crs, not both")
    if origin is not None:
        return parse_origin(origin)
    if crs is not None:
        return Projected(crs)
    return None


def checked_numbers(values: dict) -> None:
    """The lengths, rates and times of a plan's options: positive (or zero where zero means none) and finite;
    InputError naming the option otherwise, before any input is read."""
    for names, least, what in ((POSITIVE, None, "positive"), (NOT_NEGATIVE, 0.0, "zero or positive")):
        for name in names:
            v = values.get(name)
            if v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or (v <= 0 if least is None else v < least):
                raise InputError(f"--{name.replace('_', '-')} must be {what} and finite, got {v!r}")


def plan_request(values: dict):
    """A PlanRequest from ``emmd plan``'s parameter values by name (enums or their values; ``origin`` and ``crs``
    for the flown log's frame; other names, the command's own outputs, are ignored)."""
    v = {k: (x.value if isinstance(x, Enum) else x) for k, x in values.items()}
    checked_numbers(v)
    known = {f.name for f in fields(PlanRequest)}
    kw = {k: x for k, x in v.items() if k in known}
    kw.update(bandwidth=bandwidth_option(v.get("bandwidth")), flip_normals=v.get("flip_normals") or None,
              gimbal_pitch=pair_option("gimbal-pitch", v.get("gimbal_pitch")),
              home=numbers_option("home", v.get("home")), flown_frame=georef_option(v.get("origin"), v.get("crs")))
    return PlanRequest(**kw)
