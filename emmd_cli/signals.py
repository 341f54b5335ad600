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
import threading
import time

EXIT_CODES = {int(signal.SIGINT): 130, int(signal.SIGTERM): 143}
_temporary: set[str] = set()
_at_stop: list = []


_stopping = threading.Lock()  # the first of the handler and the watchdog to run ends the process


def _stop(signum, frame) -> None:
    if not _stopping.acquire(blocking=False):
        while True:  # the other one is ending the process
            time.sleep(1)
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
    """The handler for SIGINT and SIGTERM, and a watchdog thread that runs it at once even while the main
    thread is inside a long kernel call: Python runs a signal handler only between bytecodes of the main
    thread, but the C-level handler writes the signal's number to the wakeup pipe right away, and the
    kernels release the GIL (``nogil``), so the watchdog gets to run."""
    for sig in EXIT_CODES:
        signal.signal(sig, _stop)
    try:
        r, w = os.pipe()
        os.set_blocking(w, False)
        signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    except (OSError, ValueError):  # not the main thread, or no pipes: the handler alone
        return
    threading.Thread(target=_watch, args=(r,), name="emmd-signal-watchdog", daemon=True).start()


def _watch(fd: int) -> None:
    while True:
        try:
            data = os.read(fd, 64)
        except OSError:
            return
        for signum in data:
            if signum in EXIT_CODES:
                _stop(signum, None)


def track(path: str) -> None:
    """A temporary file the handler removes if the run is stopped before it is renamed into place."""
    _temporary.add(path)


def untrack(path: str) -> None:
    _temporary.discard(path)


def at_stop(fn) -> None:
    """Call ``fn()`` when the run is stopped (e.g. end the worker processes of ``emmd batch``)."""
    _at_stop.append(fn)
