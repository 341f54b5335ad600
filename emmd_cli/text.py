"""Reading text inputs as users produce them: UTF-8 with or without a byte-order mark, any line ends,
``-`` for standard input; CSV header names trimmed and unquoted."""

from __future__ import annotations

import sys
from pathlib import Path

from emmd_cli.errors import InputError


def read_text(path: str) -> str:
    """A text file (``-``: standard input) as UTF-8 with any byte-order mark dropped (split it with
    ``splitlines``, which takes every kind of line end)."""
    try:
        data = sys.stdin.buffer.read() if path == "-" else Path(path).read_bytes()
        return data.decode("utf-8-sig")
    except FileNotFoundError:
        raise InputError(f"file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"cannot read {'stdin' if path == '-' else path}: {err}") from None


def unquote(name: str) -> str:
    """A CSV header name trimmed and without surrounding quotes."""
    return name.strip().strip('"').strip("'").strip()


def header_names(line: str) -> list[str]:
    """CSV header names, unquoted, lower case."""
    return [unquote(h).lower() for h in line.split(",")]
