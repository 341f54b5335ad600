"""Reading text inputs as users produce them: UTF-8 with or without a byte-order mark, any line ends,
``-`` for standard input; CSV header names trimmed and unquoted."""

from __future__ import annotations

import json
import math

import sys
from pathlib import Path

from emmd_cli.errors import InputError


def read_bytes(path: str) -> bytes:
    """A file's bytes (``-``: standard input)."""
    try:
        return sys.stdin.buffer.read() if path == "-" else Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError(f"file not found: {path}") from None
    except OSError as err:
        raise InputError(f"cannot read {'stdin' if path == '-' else path}: {err}") from None


def decode_text(data: bytes, path: str) -> str:
    """UTF-8 text with any byte-order mark dropped."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputError(f"cannot read {'stdin' if path == '-' else path}: {err}") from None


def read_text(path: str) -> str:
    """A text file (``-``: standard input) as UTF-8 with any byte-order mark dropped (split it with
    ``splitlines``, which takes every kind of line end)."""
    return decode_text(read_bytes(path), path)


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
