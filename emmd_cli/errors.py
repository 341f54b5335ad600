"""Errors that the command line turns into a message and an exit code (no traceback)."""

from __future__ import annotations

import math
import numbers


class InputError(Exception):
    """Bad input or usage: missing or unreadable files, invalid values, impossible requests.

    The command line prints ``error: <message>`` on stderr and exits with code 2.
    """

    exit_code = 2


def positive(name: str, value, integer: bool = False):
    """``value`` if it is None or a positive (whole, with ``integer``) number, else InputError."""
    if value is None:
        return None
    if integer and (not isinstance(value, numbers.Integral) or isinstance(value, bool)):
        raise InputError(f"{name} must be a whole number, got {value!r}")
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{name} must be positive, got {value}")
    return value
