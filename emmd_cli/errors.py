"""Errors that the command line turns into a message and an exit code (no traceback)."""

from __future__ import annotations

import math
import numbers


class InputError(Exception):
    """Bad input or usage: missing or unreadable files, invalid values, impossible requests.

    The command line prints ``error: <message>`` on stderr and exits with code 2.
    """

    exit_code = 2


SMALLEST_LENGTH = 1e-9  # a positive length below this x the domain's extent is refused (sub-ulp in the solver's units)


def length_in_range(name: str, value: float, extent: float, largest: float | None = None) -> float:
    """A positive length checked against the domain's extent: at least ``SMALLEST_LENGTH`` x extent and at
    most ``largest`` x extent (when given), else InputError naming the allowed range."""
    lo = SMALLEST_LENGTH * extent
    hi = None if largest is None else largest * extent
    if not (math.isfinite(value) and value >= lo and (hi is None or value <= hi)):
        allowed = (f"between {lo:.4g} and {hi:.4g} ({SMALLEST_LENGTH:g} to {largest:g} times the extent)"
                   if hi is not None else f"of at least {lo:.4g} ({SMALLEST_LENGTH:g} times the extent)")
        raise InputError(f"{name} {value:g} is out of range for a domain of extent {extent:.4g}: give a length "
                         + allowed)
    return value


def positive(name: str, value, integer: bool = False):
    """``value`` if it is None or a positive (whole, with ``integer``) number, else InputError."""
    if value is None:
        return None
    if integer and (not isinstance(value, numbers.Integral) or isinstance(value, bool)):
        raise InputError(f"{name} must be a whole number, got {value!r}")
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{name} must be positive, got {value}")
    return value
