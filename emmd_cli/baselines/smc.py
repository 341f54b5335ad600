"""Spectral Multiscale Coverage (Mathew & Mezic 2011) on a box, and its Fourier ergodic metric.

Conventions. The box is ``bounds = (lo, hi)`` with side lengths ``L = hi - lo`` (domain
units), in 2-D or 3-D. The basis is indexed by the integer multi-index
``k = (k_1, ..., k_d)``, ``0 <= k_i < K``:

    f_k(x) = prod_i cos(k_i pi (x_i - lo_i) / L_i) / h_k,
    h_k    = sqrt(prod_i L_i * (1 if k_i == 0 else 1/2)),

so every f_k has unit L2 norm over the box (Lebesgue measure; f_k is in units of
volume^(-1/2)) and the f_k are orthonormal. The weights are
``Lambda_k = (1 + |k|^2)^(-(d+1)/2)`` with ``|k|`` the Euclidean norm of the integer
index (not of the wave number ``k_i pi / L_i``), so they do not depend on the box size.

Target coefficients ``phi_k = sum_j w_j f_k(s_j)`` (weights normalized to sum 1),
trajectory coefficients ``c_k`` = the average of ``f_k`` over all points of all agents,
metric ``sum_k Lambda_k (c_k - phi_k)^2``. The constant mode ``k = 0`` cancels exactly.
"""

from __future__ import annotations

import time

import numpy as np

from emmd_cli.baselines import NotApplicable, Result, Task, unit_or_random

K_2D = 20  # basis functions per dimension in 2-D (400 in all)
K_3D = 8   # ... and in 3-D (512 in all)


def default_K(d: int) -> int:
    """Basis functions per dimension: 20 up to 2-D, 8 from 3-D on."""
    return K_2D if d <= 2 else K_3D


def _box(bounds) -> tuple[np.ndarray, np.ndarray]:
    """(lo, L) as float arrays; L = hi - lo must be positive."""
    lo = np.asarray(bounds[0], dtype=float)
    L = np.asarray(bounds[1], dtype=float) - lo
    if np.any(L <= 0):
        raise ValueError(f"the box has a non-positive side: {L}")
    return lo, L


def normalizers(L: np.ndarray, K: int) -> np.ndarray:
    """h_k (shape (K,)*d): the L2 norm over the box of prod_i cos(k_i pi (x_i - lo_i) / L_i)."""
    per_dim = [np.sqrt(Li * np.where(np.arange(K) == 0, 1.0, 0.5)) for Li in L]
    return _outer(per_dim)


def spectral_weights(d: int, K: int) -> np.ndarray:
    """Lambda_k = (1 + |k|^2)^(-(d+1)/2) on the integer multi-index grid, shape (K,)*d."""
    k2 = _outer_sum([np.arange(K, dtype=float) ** 2] * d)
    return (1.0 + k2) ** (-(d + 1) / 2.0)


def _outer(vectors: list[np.ndarray]) -> np.ndarray:
    """Outer product of 1-D arrays: out[k_1, ..., k_d] = prod_i v_i[k_i]."""
    out = vectors[0]
    for v in vectors[1:]:
        out = np.multiply.outer(out, v)
    return out


def _outer_sum(vectors: list[np.ndarray]) -> np.ndarray:
    """out[k_1, ..., k_d] = sum_i v_i[k_i]."""
    out = vectors[0]
    for v in vectors[1:]:
        out = np.add.outer(out, v)
    return out


def _cos_tables(x: np.ndarray, lo: np.ndarray, L: np.ndarray, K: int) -> list[np.ndarray]:
    """Per dimension i, the (K, N) table cos(k pi (x_i - lo_i) / L_i) for points x (N, d)."""
    k = np.arange(K, dtype=float)[:, None]
    return [np.cos(k * (np.pi * (x[:, i] - lo[i]) / L[i])[None, :]) for i in range(x.shape[1])]


def coefficients(x: np.ndarray, w: np.ndarray, bounds, K: int) -> np.ndarray:
    """sum_n w_n f_k(x_n) for points x (N, d) and weights w (N,); shape (K,)*d."""
    x = np.asarray(x, dtype=float)
    lo, L = _box(bounds)
    tables = _cos_tables(x, lo, L, K)
    letters = "abcdefghij"[: x.shape[1]]
    spec = ",".join(f"{c}n" for c in letters) + ",n->" + letters
    return np.einsum(spec, *tables, np.asarray(w, dtype=float), optimize=True) / normalizers(L, K)


def basis(x: np.ndarray, bounds, K: int) -> np.ndarray:
    """f_k(x_n) for points x (N, d); shape (N,) + (K,)*d."""
    x = np.asarray(x, dtype=float)
    lo, L = _box(bounds)
    tables = _cos_tables(x, lo, L, K)
    letters = "abcdefghij"[: x.shape[1]]
    spec = ",".join(f"{c}n" for c in letters) + "->n" + letters
    return np.einsum(spec, *tables, optimize=True) / normalizers(L, K)


def target_coefficients(samples: np.ndarray, weights: np.ndarray, bounds, K: int) -> np.ndarray:
    """phi_k = sum_j w_j f_k(s_j), with the weights normalized to sum 1."""
    w = np.asarray(weights, dtype=float)
    return coefficients(samples, w / w.sum(), bounds, K)


def fourier_metric(paths: np.ndarray, samples: np.ndarray, weights: np.ndarray, bounds, K: int | None = None) -> float:
    """The spectral ergodic metric sum_k Lambda_k (c_k - phi_k)^2 (units: 1 / volume).

    paths: (A, T, d) (or (T, d)); c_k is the average of f_k over all A*T points.
    samples (M, d), weights (M,) (normalized to sum 1 here); K defaults to :func:`default_K`.
    """
    d = int(np.shape(samples)[1])
    K = default_K(d) if K is None else int(K)
    X = np.asarray(paths, dtype=float).reshape(-1, d)
    c = coefficients(X, np.full(len(X), 1.0 / len(X)), bounds, K)
    phi = target_coefficients(samples, weights, bounds, K)
    return float(np.sum(spectral_weights(d, K) * (c - phi) ** 2))


def basis_and_gradient(x: np.ndarray, lo: np.ndarray, L: np.ndarray, K: int, h: np.ndarray):
    """f_k(x) (shape (K,)*d) and grad f_k(x) (shape (d,) + (K,)*d) at one point x (d,)."""
    d = len(x)
    k = np.arange(K, dtype=float)
    arg = k[None, :] * (np.pi * (x - lo) / L)[:, None]           # (d, K)
    cos, dsin = np.cos(arg), -np.sin(arg) * (k[None, :] * np.pi / L[:, None])
    f = _outer(list(cos)) / h
    grad = np.stack([_outer([dsin[j] if j == i else cos[j] for j in range(d)]) / h for i in range(d)])
    return f, grad


def reflect_step(x: np.ndarray, direction: np.ndarray, step: float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """x + step * direction, with the components that would leave the box mirrored.

    Mirroring keeps the step length exactly ``step`` whenever ``step`` is below half the
    smallest side of the box; a final clip only matters for boxes smaller than that.
    """
    cand = x + step * direction
    out = (cand < lo) | (cand > hi)
    if np.any(out):
        direction = np.where(out, -direction, direction)
        cand = x + step * direction
    return np.clip(cand, lo, hi)


def smc_path(task: Task, K: int) -> np.ndarray:
    """(T, d) SMC trajectory: x_{t+1} = x_t - step * B / |B|, B = sum_k Lambda_k S_k grad f_k(x_t).

    S_k = sum_{tau <= t} (f_k(x_tau) - phi_k) is the running (un-normalized) coefficient
    error including the current point.
    """
    lo, hi = (np.asarray(b, dtype=float) for b in task.bounds)
    L = hi - lo
    d = len(lo)
    h = normalizers(L, K)
    lam = spectral_weights(d, K)
    phi = target_coefficients(task.samples, task.weights, task.bounds, K)
    rng = np.random.default_rng(task.seed)
    x = np.clip(np.asarray(task.start, dtype=float), lo, hi) if task.start is not None else lo + L / 2
    path = np.empty((task.horizon, d))
    path[0] = x
    S = np.zeros_like(phi)
    axes = tuple(range(1, d + 1))
    for t in range(1, task.horizon):
        f, grad = basis_and_gradient(x, lo, L, K, h)
        S += f - phi
        B = np.sum(lam * S * grad, axis=axes)
        x = reflect_step(x, -unit_or_random(B, rng), task.step, lo, hi)
        path[t] = x
    return path


def run(task: Task) -> Result:
    """SMC on the task's box (2-D or 3-D); NotApplicable without bounds."""
    if task.bounds is None:
        raise NotApplicable("SMC needs a box domain (bounds)")
    if task.dim not in (2, 3):
        raise NotApplicable(f"SMC is implemented for 2-D and 3-D boxes, not {task.dim}-D")
    K = default_K(task.dim)
    t0 = time.perf_counter()
    path = smc_path(task, K)
    seconds = time.perf_counter() - t0
    paths = path[None]
    return Result(paths=paths, seconds=seconds,
                  info={"K": K, "metric": fourier_metric(paths, task.samples, task.weights, task.bounds, K)})
