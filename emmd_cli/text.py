"""Reading inputs as users produce them: UTF-8 with or without a byte-order mark, any line ends,
``-`` for standard input; CSV header names trimmed and unquoted.

Every input is bounded where it enters. A path must name a regular file of at most
``MAX_INPUT_BYTES``: a folder, a device (``/dev/zero``, ``/dev/urandom``), a FIFO or a socket
given as a path is refused (a stream comes through ``-``). Files are opened non-blocking, so a
FIFO without a writer is refused at once instead of waiting for one. Standard input may be a pipe,
a socket, a regular file or a terminal (any other device is refused) and is read up to the same
``MAX_INPUT_BYTES``. Readers that open a file by name (NumPy, trimesh, the mesh cache's hash) call
:func:`input_file` first; the rest read through :func:`read_bytes`. CSV text is also bounded in
lines (``MAX_CSV_ROWS``) and values (``MAX_CSV_VALUES``), counted before it is split
(:func:`csv_lines`). Every file read is remembered by device and inode (:func:`was_read`), so no output can
replace an input of the same command, whatever path, symlink or hard link names it.
"""

from __future__ import annotations

import json
import math
import os
import stat
import sys

from emmd_cli.errors import InputError

MAX_INPUT_BYTES = 2 << 30        # 2 GiB: the largest input file or standard input read
MAX_CSV_ROWS = 10_000_000        # lines of a CSV file (header, comments and blank lines included)
MAX_CSV_VALUES = 100_000_000     # comma-separated values of a CSV file: 800 MB as float64
_CHUNK = 1 << 24                 # bytes per read of a bounded read
_read: set[tuple[int, int]] = set()  # (device, inode) of every file read since forget_reads()


def forget_reads() -> None:
    """Start a command: no file read yet."""
    _read.clear()


def was_read(path: str) -> bool:
    """Whether ``path`` is (a link to) a file this command has read."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):  # missing: an output not written yet
        return False
    return (st.st_dev, st.st_ino) in _read


def source_name(path: str) -> str:
    """How messages name an input: its path, or ``stdin`` for ``-``."""
    return "stdin" if path == "-" else str(path)


def size_text(n: int) -> str:
    """A byte count for messages: ``2 GiB``, ``1 MiB``, ``512 bytes``."""
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n} bytes"


def _too_large(source: str, limit: int, kind: str) -> InputError:
    return InputError(f"{source}: larger than the {size_text(limit)} limit for {kind}")


def _not_a_file(mode: int) -> str | None:
    """What a non-regular file is (``a folder``, ``a character device`` ...), None for a regular file."""
    for test, what in ((stat.S_ISREG, None), (stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return what
    return "not a regular file"


def _check_file(st: os.stat_result, path: str, limit: int, kind: str) -> int:
    """The size of a regular file within ``limit``, else InputError."""
    what = _not_a_file(st.st_mode)
    if what == "a folder":
        raise InputError(f"{path}: is a folder, not a file")
    if what is not None:
        raise InputError(f"{path}: is {what}, not a regular file (to read a stream, give - and pipe it to "
                         "standard input)")
    if st.st_size > limit:
        raise _too_large(path, limit, kind)
    return st.st_size


def input_file(path: str, what: str = "file") -> int:
    """The size in bytes of ``path``, checked to be a regular file of at most ``MAX_INPUT_BYTES`` (InputError
    naming the file otherwise; ``what`` names it when it is missing). For readers that open a file by name."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError(f"{what} not found: {path}") from None
    except OSError as err:
        raise InputError(f"cannot read {path}: {err.strerror or err}") from None
    size = _check_file(st, str(path), MAX_INPUT_BYTES, "an input file")
    _read.add((st.st_dev, st.st_ino))
    return size


def _check_stdin(limit: int, kind: str) -> None:
    """Refuse standard input that is a device other than a terminal (``< /dev/zero``) or a regular file over
    ``limit``; an in-memory stream (no descriptor) is only bounded by the read."""
    try:
        fd = sys.stdin.fileno()
        st = os.fstat(fd)
    except (OSError, ValueError, AttributeError):
        return
    mode = st.st_mode
    if stat.S_ISBLK(mode) or (stat.S_ISCHR(mode) and not os.isatty(fd)):
        raise InputError("stdin: standard input is a device, not a pipe, a file or a terminal")
    if stat.S_ISREG(mode) and st.st_size > limit:
        raise _too_large("stdin", limit, kind)


def _read_at_most(fh, source: str, limit: int, kind: str) -> bytes:
    """All of ``fh``, in chunks, refused as soon as it passes ``limit`` bytes."""
    chunks, total = [], 0
    while True:
        chunk = fh.read(min(_CHUNK, limit + 1 - total))
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)
        total += len(chunk)
        if total > limit:
            raise _too_large(source, limit, kind)


def read_bytes(path: str, limit: int | None = None, kind: str = "an input file") -> bytes:
    """A file's bytes (``-``: standard input), at most ``limit`` bytes (default ``MAX_INPUT_BYTES``; ``kind``
    names the limit in the message). A path must be a regular file (see the module's docstring)."""
    limit = MAX_INPUT_BYTES if limit is None else limit
    source = source_name(path)
    try:
        if path == "-":
            _check_stdin(limit, kind)
            return _read_at_most(sys.stdin.buffer, source, limit, kind)
        # non-blocking: opening a FIFO does not wait for a writer (it is refused below)
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as fh:
            st = os.fstat(fd)
            _check_file(st, source, limit, kind)
            _read.add((st.st_dev, st.st_ino))
            return _read_at_most(fh, source, limit, kind)
    except FileNotFoundError:
        raise InputError(f"file not found: {path}") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not a file") from None
    except OSError as err:
        raise InputError(f"cannot read {source}: {err.strerror or err}") from None


def decode_text(data: bytes, path: str) -> str:
    """UTF-8 text with any byte-order mark dropped."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputError(f"cannot read {source_name(path)}: not UTF-8 text (byte {err.start} is {data[err.start]:#04x}; "
                         "a binary file?)") from None


def read_text(path: str, limit: int | None = None, kind: str = "an input file") -> str:
    """A text file (``-``: standard input) as UTF-8 with any byte-order mark dropped (split it with
    ``splitlines``, which takes every kind of line end); ``limit``, ``kind``: see :func:`read_bytes`."""
    return decode_text(read_bytes(path, limit, kind), path)


def csv_lines(text: str, source: str) -> list[str]:
    """The non-blank lines of CSV text, once it is known to hold at most ``MAX_CSV_ROWS`` lines (LF, CRLF
    or CR ends) and ``MAX_CSV_VALUES`` values (commas plus lines): both are counted on the text before it
    is split, so a huge file is refused before its lines are made."""
    ends = text.count("\n") + text.count("\r") - text.count("\r\n")
    rows = ends + (1 if text and not text.endswith(("\n", "\r")) else 0)
    if rows > MAX_CSV_ROWS:
        raise InputError(f"{source}: more than the limit of {MAX_CSV_ROWS:,} lines for a CSV file")
    if rows + text.count(",") > MAX_CSV_VALUES:
        raise InputError(f"{source}: more than the limit of {MAX_CSV_VALUES:,} values for a CSV file")
    return [ln for ln in text.splitlines() if ln.strip()]


def unquote(name: str) -> str:
    """A CSV header name trimmed and without surrounding quotes."""
    return name.strip().strip('"').strip("'").strip()


def header_names(line: str) -> list[str]:
    """CSV header names, unquoted, lower case."""
    return [unquote(h).lower() for h in line.split(",")]


def strict_json(obj, **kwargs) -> str:
    """JSON text with every non-finite number written as null (strict JSON has no NaN or Infinity);
    NumPy scalars become Python numbers."""
    def clean(x):
        if isinstance(x, dict):
            return {str(k): clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if hasattr(x, "item") and not isinstance(x, (str, bytes)):  # NumPy scalar
            x = x.item()
        if isinstance(x, float) and not math.isfinite(x):
            return None
        return x

    return json.dumps(clean(obj), allow_nan=False, **kwargs)
