"""Numba kernels of emmd: pure array-in, array-out functions (float64, no I/O).

Importing this package first makes sure Numba has a writable cache directory
(see :mod:`emmd_cli.kernels.cache_dir`), so JIT compilation happens once per machine.
"""

from emmd_cli.kernels import cache_dir as _cache_dir

_cache_dir.ensure_writable_cache()
