"""Ctrl-C and SIGTERM at any moment: exit 130 / 143 with "interrupted", existing outputs untouched.

Python turns SIGINT into KeyboardInterrupt, which libraries can swallow (optional imports
inside trimesh catch it) and which a Numba kernel turns into a SystemError. The command
line instead installs :func:`install` before anything else is imported: the handler
removes the temporary files of outputs being written (:func:`track`) and ends the process
at once. Outputs are written to a temporary file and renamed into place
(:func:`emmd_cli.io.atomic_write`), so an interrupted run never leaves a partial or a
replaced output. Only the ``emmd`` command installs the handler; the library leaves
signals alone.
"""

from __future__ import annotations

import os
import signal

EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}
_temporary: set[str] = set()
_at_stop: list = []


def _stop(signum, frame) -> None:
    for fn in list(_at_stop):
        try:
            fn()
        except Exception:  # stopping must not fail
            pass
    for path in list(_temporary):
        try:
            os.unlink(path)
        except OSError:
            pass
    os.write(2, b"error: interrupted\n")
    os._exit(EXIT_CODES.get(signum, 128 + int(signum)))


def install() -> None:
    for sig in EXIT_CODES:
        signal.signal(sig, _stop)


def track(path: str) -> None:
    """A temporary file the handler removes if the run is stopped before it is renamed into place."""
    _temporary.add(path)


def untrack(path: str) -> None:
    _temporary.discard(path)


def at_stop(fn) -> None:
    """Call ``fn()`` when the run is stopped (e.g. end the worker processes of ``emmd batch``)."""
    _at_stop.append(fn)
