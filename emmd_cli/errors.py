"""Errors that the command line turns into a message and an exit code (no traceback)."""

from __future__ import annotations


class InputError(Exception):
    """Bad input or usage: missing or unreadable files, invalid values, impossible requests.

    The command line prints ``error: <message>`` on stderr and exits with code 2.
    """

    exit_code = 2
