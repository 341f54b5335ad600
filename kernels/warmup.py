"""``warm_up(*names)``: compile (or load from Numba's cache) kernel families on tiny inputs, so that
JIT start-up is not counted as solving. Names: ``rbf``, ``tours``, ``pose``, ``se3``, ``kinematics``, ``segments``,
``softmin``, ``polygon``; None
entries are skipped.

A family whose kernels are not in the cache yet is compiled in a child process first, and this process then
loads it from the cache: code compiled in a process and the same code loaded from the cache differ in the last
bits (fastmath), which a non-convex solve turns into another plan (``benchmarks/cache_determinism.py``), so
without this the first run after compiling would plan differently from every later one. A marker per family,
keyed by its modules' sources and the Numba and Python versions, says the child has run; a child that fails
leaves the compiling to this process, as before."""

from __future__ import annotations

import hashlib
import os
import platform
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np

from emmd_cli.kernels import cells, kinematics, polygon, pose, rbf, se3, segments, softmin, tours
from emmd_cli.kernels.common import sample_blocks


def _rbf() -> None:
    X = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    order, blo, bhi, bstart = sample_blocks(X)
    Wt, p = np.ascontiguousarray(X[order].T), np.full(2, 0.5)
    g = cells.grid(X, 9.0)
    rbf.self_sum_grad(np.ascontiguousarray(X[g.order].T), g.cell, g.starts, g.dims, 1.0)
    rbf.cross_rows_nd(X, Wt, p, blo, bhi, bstart, 1.0)
    rbf.cross_sum_grad(X, Wt, p, blo, bhi, bstart, 1.0)
    rbf.sample_sum(Wt, p, blo, bhi, bstart, 1.0)


def _pose() -> None:
    P = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    Z = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    _, blo, bhi, bstart = sample_blocks(P)
    Pt, Zt, w = np.ascontiguousarray(P.T), np.ascontiguousarray(Z.T), np.full(2, 0.5)
    pose.self_sum_grad(Pt, Zt, 2, 1.0, 1.0)
    pose.cross_sum_grad(P, Z, Pt, Zt, w, blo, bhi, bstart, 1.0, 1.0)
    pose.sample_sum(Pt, Zt, w, blo, bhi, bstart, 1.0, 1.0)


def _se3() -> None:
    P = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    R9 = np.tile(np.eye(3).ravel(), (2, 1))
    _, blo, bhi, bstart = sample_blocks(P)
    w = np.full(2, 0.5)
    se3.self_sum_grad(P, R9, 1.0, 1.0, 1.0)
    se3.cross_sum_grad(P, R9, P, R9, w, blo, bhi, bstart, 1.0, 1.0, 1.0)
    se3.sample_sum(P, R9, w, blo, bhi, bstart, 1.0, 1.0, 1.0)


def _kinematics() -> None:
    kinematics.forward(np.zeros((1, 7)))
    kinematics.forward(np.zeros((kinematics.PARALLEL_POSES, 7)))


def _segments() -> None:
    V = np.eye(3)
    A = np.zeros((1, 3))
    segments.segments_to_triangles(A, A + 1.0, V, np.array([[0, 1, 2]], dtype=np.int64),
                                   np.array([0, 1], dtype=np.int64), np.zeros(1, dtype=np.int64))


def _softmin() -> None:
    P = np.eye(3)
    idx = np.array([[0, 1], [1, 2]], dtype=np.intp)
    softmin.smooth_distance(np.zeros((2, 3)), P, P, idx, np.ones((2, 2)), 0.5)


def _polygon() -> None:
    polygon.polygon_signed(np.zeros((1, 2)), np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))
    for d in (2, 3):
        polygon.boxes_signed(np.zeros((1, d)), np.zeros((2, d)), np.ones((2, d)))


def _tours() -> None:
    P = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    perm, starts, D = np.arange(3), np.array([0, 3]), np.empty((0, 0))
    tours.farthest_point_order(P, perm, starts, 0, 3)
    order = tours.nearest_neighbour_tour(P, D, 0, perm, starts)
    tours.two_opt(P, D, order, 1)
    tours.two_opt_near(P, D, order, np.array([[0, 1], [1, 0], [2, 0]]), 1)


FAMILIES = {"rbf": _rbf, "tours": _tours, "pose": _pose, "se3": _se3, "kinematics": _kinematics, "segments": _segments,
            "softmin": _softmin, "polygon": _polygon}


MODULES = {"rbf": (rbf, cells), "tours": (tours,), "pose": (pose,), "se3": (se3,), "kinematics": (kinematics,),
           "segments": (segments,), "softmin": (softmin,), "polygon": (polygon,)}
CHILD = "EMMD_WARM_UP_CHILD"  # set in the child process that fills the cache

_LOADED: set[str] = set()  # families already compiled or loaded in this process


def _marker(name: str) -> Path | None:
    """The file that says family ``name`` is in Numba's cache (None without a cache folder)."""
    root = os.environ.get("NUMBA_CACHE_DIR")
    if not root:
        return None
    key = hashlib.sha256()
    for module in MODULES[name]:
        stat = os.stat(module.__file__)
        key.update(f"{module.__file__}:{stat.st_mtime_ns}:{stat.st_size};".encode())
    key.update(f"{numba.__version__}:{platform.python_version()}:{platform.machine()}".encode())
    return Path(root) / f"emmd-warm-{name}-{key.hexdigest()[:16]}"


def _fill_cache(names: list[str]) -> None:
    """Compile the families ``names`` whose marker is missing in a child process (which writes the markers)."""
    cold = [n for n in names if (m := _marker(n)) is not None and not m.exists()]
    if not cold or os.environ.get(CHILD):
        return
    code = f"from emmd_cli.kernels.warmup import warm_up; warm_up(*{cold!r})"
    subprocess.run([sys.executable, "-c", code], env={**os.environ, CHILD: "1"}, check=False,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def warm_up(*names: str | None) -> None:
    """Compile or load the named kernel families (all of them without names); a family loaded before
    costs nothing (a plan warms up before its time limit starts, and its pipeline again inside)."""
    todo = [n for n in (names or tuple(FAMILIES)) if n is not None and n not in _LOADED]
    _fill_cache(todo)
    for name in todo:
        FAMILIES[name]()
        _LOADED.add(name)
        if os.environ.get(CHILD) and (m := _marker(name)) is not None:
            m.touch()
