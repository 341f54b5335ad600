"""Choose a writable Numba cache directory before Numba is imported.

Numba caches compiled kernels next to their source (``__pycache__``). When the
package is installed read-only (system site-packages, a CI image) that fails,
so we point ``NUMBA_CACHE_DIR`` at the first writable candidate:
``$EMMD_CACHE_DIR``, ``$XDG_CACHE_HOME/emmd/numba`` (``~/.cache/emmd/numba``),
then the system temporary directory. An explicit ``NUMBA_CACHE_DIR`` wins.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".emmd-probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def ensure_writable_cache() -> str | None:
    """Set ``NUMBA_CACHE_DIR`` if the in-tree cache is not writable; return the directory used."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    here = Path(__file__).resolve().parent
    if _writable(here / "__pycache__"):
        return None  # Numba's default in-tree cache works
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    candidates = [os.environ.get("EMMD_CACHE_DIR"), str(Path(xdg) / "emmd" / "numba"),
                  str(Path(tempfile.gettempdir()) / f"emmd-numba-{os.getuid()}")]
    for cand in candidates:
        if cand and _writable(Path(cand)):
            os.environ["NUMBA_CACHE_DIR"] = cand
            return cand
    return None


def kernels_compiled() -> bool:
    """True when Numba's cache (the in-tree one or ``NUMBA_CACHE_DIR``) already holds compiled RBF kernels,
    i.e. this is not the first run after an install."""
    root = os.environ.get("NUMBA_CACHE_DIR") or Path(__file__).resolve().parent / "__pycache__"
    return any(Path(root).rglob("rbf.cross_sum_grad-*.nbi"))
