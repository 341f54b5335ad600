"""SE(3) log-map kernel sums with analytic gradients.

    k(A, B) = exp(-1/2 |log(A^-1 B)|_S^2),   log(A^-1 B) = (rho, phi) in R^6,
    |(rho, phi)|_S^2 = |rho|^2 / sigma_p^2 + (phi_x^2 + phi_y^2) / sigma_r^2 + phi_z^2 / sigma_roll^2

with A^-1 B = (R_a^T R_b, R_a^T (p_b - p_a)), phi = log(R_a^T R_b) and rho = V(phi)^-1 t
(V the SO(3) left Jacobian). ``inv_roll2`` = 1 / sigma_roll^2, 0 for a free roll about
the camera's optical (body z) axis. The norm is symmetric: |log(B^-1 A)| = |log(A^-1 B)|.

Poses: positions (N, 3) and rotation matrices flattened row-major (N, 9). Gradients
are with respect to positions and to body rotation increments d (R -> R Exp(d)).
Derivation: d phi = -V^-1 d_a (moving A), = J_r^-1 d_b (moving B); d t = t x d_a - R_a^T dp_a
+ R_a^T dp_b; d rho = V^-1 d t - V^-1 (dV[d phi]) rho.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from kernels.rbf import CUTOFF_HALF_R2, _box_half_r2

_JIT = dict(parallel=True, fastmath=True, cache=True, nogil=True)
_SMALL = 1e-4


@njit(cache=True, fastmath=True)
def _pair(pa, Ra, pb, Rb, sp2, sr2, inv_roll2, out):
    """k(A, B) and its gradients: out[0:3] d/dp_a, [3:6] d/dd_a, [6:9] d/dp_b, [9:12] d/dd_b."""
    # relative rotation R = Ra^T Rb and translation t = Ra^T (pb - pa)
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R[i, j] = Ra[0, i] * Rb[0, j] + Ra[1, i] * Rb[1, j] + Ra[2, i] * Rb[2, j]
    dp0, dp1, dp2 = pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]
    t = np.empty(3)
    for i in range(3):
        t[i] = Ra[0, i] * dp0 + Ra[1, i] * dp1 + Ra[2, i] * dp2
    # SO(3) log, robust near 0 and pi
    s0 = 0.5 * (R[2, 1] - R[1, 2])
    s1 = 0.5 * (R[0, 2] - R[2, 0])
    s2 = 0.5 * (R[1, 0] - R[0, 1])
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    sn = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    th = np.arctan2(sn, c)
    phi = np.empty(3)
    if th < np.pi - 1e-3:
        f = 1.0 + th * th / 6.0 if sn < _SMALL else th / sn
        phi[0], phi[1], phi[2] = f * s0, f * s1, f * s2
    else:  # near pi: axis from the symmetric part
        k = 0
        if R[1, 1] > R[k, k]:
            k = 1
        if R[2, 2] > R[k, k]:
            k = 2
        ax = np.empty(3)
        for i in range(3):
            ax[i] = 0.5 * (R[i, k] + R[k, i])
        ax[k] = R[k, k] - c  # (R + R^T)/2 = c I + (1 - c) a a^T: column k is (1 - c) a_k a
        nrm = np.sqrt(ax[0] ** 2 + ax[1] ** 2 + ax[2] ** 2)
        sgn = 1.0 if (ax[0] * s0 + ax[1] * s1 + ax[2] * s2) >= 0 else -1.0
        for i in range(3):
            phi[i] = sgn * th * ax[i] / nrm
    th2 = phi[0] ** 2 + phi[1] ** 2 + phi[2] ** 2
    th = np.sqrt(th2)
    if th < _SMALL:
        a = 0.5 - th2 / 24.0
        b = 1.0 / 6.0 - th2 / 120.0
        ap = -1.0 / 12.0 + th2 / 180.0      # a'(th) / th
        bp = -1.0 / 60.0 + th2 / 1260.0     # b'(th) / th
        cv = 1.0 / 12.0 + th2 / 720.0
    else:
        st, ct = np.sin(th), np.cos(th)
        a = (1.0 - ct) / th2
        b = (th - st) / (th2 * th)
        ap = (th * st - 2.0 * (1.0 - ct)) / (th2 * th2)
        bp = (th * (1.0 - ct) - 3.0 * (th - st)) / (th2 * th2 * th)
        cv = (1.0 - th * st / (2.0 * (1.0 - ct))) / th2
    # Phi = hat(phi), Phi2 = Phi @ Phi
    P = np.zeros((3, 3))
    P[0, 1], P[0, 2], P[1, 0], P[1, 2], P[2, 0], P[2, 1] = -phi[2], phi[1], phi[2], -phi[0], -phi[1], phi[0]
    P2 = P @ P
    Vinv = np.empty((3, 3))
    Jrinv = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            eye = 1.0 if i == j else 0.0
            Vinv[i, j] = eye - 0.5 * P[i, j] + cv * P2[i, j]
            Jrinv[i, j] = eye + 0.5 * P[i, j] + cv * P2[i, j]
    rho = Vinv @ t
    q = (rho[0] ** 2 + rho[1] ** 2 + rho[2] ** 2) / sp2 + (phi[0] ** 2 + phi[1] ** 2) / sr2 + phi[2] ** 2 * inv_roll2
    e = 0.5 * q
    if e > CUTOFF_HALF_R2:
        for i in range(12):
            out[i] = 0.0
        return 0.0
    kv = np.exp(-e)
    g_rho = 2.0 * rho / sp2
    g_t = Vinv.T @ g_rho
    g_phi = np.empty(3)
    g_phi[0] = 2.0 * phi[0] / sr2
    g_phi[1] = 2.0 * phi[1] / sr2
    g_phi[2] = 2.0 * phi[2] * inv_roll2
    # d rho / d phi_i = -Vinv dV_i rho, dV_i = ap phi_i Phi + a E_i + bp phi_i Phi2 + b (E_i Phi + Phi E_i)
    Prho = P @ rho
    P2rho = P2 @ rho
    for i in range(3):
        Ei = np.zeros((3, 3))
        if i == 0:
            Ei[1, 2], Ei[2, 1] = -1.0, 1.0
        elif i == 1:
            Ei[0, 2], Ei[2, 0] = 1.0, -1.0
        else:
            Ei[0, 1], Ei[1, 0] = -1.0, 1.0
        dV_rho = ap * phi[i] * Prho + a * (Ei @ rho) + bp * phi[i] * P2rho + b * (Ei @ Prho + P @ (Ei @ rho))
        m = -(Vinv @ dV_rho)
        g_phi[i] += m[0] * g_rho[0] + m[1] * g_rho[1] + m[2] * g_rho[2]
    # chain to the poses; k = exp(-q/2) so dk = -k/2 dq
    h = -0.5 * kv
    gpa = -(Ra @ g_t)
    gda = -(Vinv.T @ g_phi)
    gda[0] -= t[1] * g_t[2] - t[2] * g_t[1]
    gda[1] -= t[2] * g_t[0] - t[0] * g_t[2]
    gda[2] -= t[0] * g_t[1] - t[1] * g_t[0]
    gdb = Jrinv.T @ g_phi
    for i in range(3):
        out[i] = h * gpa[i]
        out[3 + i] = h * gda[i]
        out[6 + i] = -h * gpa[i]
        out[9 + i] = h * gdb[i]
    return kv


@njit(**_JIT)
def self_sum_grad(P, R9, sigma_p, sigma_r, inv_roll2):
    """S = sum over ordered pairs (diagonal included); gradients (N, 3) in positions and body increments.

    Each task owns row a and evaluates all b != a, using d/dA of k(A, B) and
    d/dA of k(B, A) = k(A, B) read from the (B, A) evaluation's second slot.
    """
    n = P.shape[0]
    sp2, sr2 = sigma_p * sigma_p, sigma_r * sigma_r
    rows = np.zeros(n)
    gp = np.zeros((n, 3))
    gd = np.zeros((n, 3))
    for a in prange(n):
        out = np.empty(12)
        out2 = np.empty(12)
        Ra = R9[a].reshape(3, 3)
        acc = 1.0
        for b in range(n):
            if b == a:
                continue
            Rb = R9[b].reshape(3, 3)
            acc += _pair(P[a], Ra, P[b], Rb, sp2, sr2, inv_roll2, out)
            _pair(P[b], Rb, P[a], Ra, sp2, sr2, inv_roll2, out2)
            for i in range(3):
                gp[a, i] += out[i] + out2[6 + i]
                gd[a, i] += out[3 + i] + out2[9 + i]
        rows[a] = acc
    return rows.sum(), gp, gd


@njit(**_JIT)
def cross_sum_grad(P, R9, Wp, Wr9, p, blo, bhi, bstart, sigma_p, sigma_r, inv_roll2):
    """C = sum_a sum_j p_j k(A_a, B_j); gradients (N, 3) in positions and body increments.

    Target positions ``Wp`` (M, 3) and rotations ``Wr9`` (M, 9) in skip-block order.
    Blocks farther than the cutoff in position are skipped: |rho| = |V^-1 t| >= |t|,
    the distance, because the singular values of V are 1 and 2 sin(th/2)/th <= 1.
    """
    n = P.shape[0]
    nb = blo.shape[1]
    sp2, sr2 = sigma_p * sigma_p, sigma_r * sigma_r
    inv2s2 = 0.5 / sp2
    rows = np.zeros(n)
    gp = np.zeros((n, 3))
    gd = np.zeros((n, 3))
    for a in prange(n):
        out = np.empty(12)
        Ra = R9[a].reshape(3, 3)
        acc = 0.0
        for blk in range(nb):
            if _box_half_r2(P[a, 0], P[a, 1], P[a, 2], blo, bhi, blk) * inv2s2 > CUTOFF_HALF_R2:
                continue
            for j in range(bstart[blk], bstart[blk + 1]):
                kv = _pair(P[a], Ra, Wp[j], Wr9[j].reshape(3, 3), sp2, sr2, inv_roll2, out)
                acc += p[j] * kv
                for i in range(3):
                    gp[a, i] += p[j] * out[i]
                    gd[a, i] += p[j] * out[3 + i]
        rows[a] = acc
    return rows.sum(), gp, gd


@njit(**_JIT)
def sample_sum(Wp, Wr9, p, sigma_p, sigma_r, inv_roll2):
    """Constant term sum_j sum_j' p_j p_j' k(B_j, B_j'), O(M^2) evaluations, O(M) memory."""
    m = Wp.shape[0]
    sp2, sr2 = sigma_p * sigma_p, sigma_r * sigma_r
    rows = np.zeros(m)
    for j in prange(m):
        out = np.empty(12)
        Rj = Wr9[j].reshape(3, 3)
        acc = 0.0
        for i in range(j + 1, m):
            acc += p[i] * _pair(Wp[j], Rj, Wp[i], Wr9[i].reshape(3, 3), sp2, sr2, inv_roll2, out)
        rows[j] = p[j] * (p[j] + 2.0 * acc)
    return rows.sum()


def warm_up() -> None:
    """Compile or load every SE(3) kernel on tiny inputs."""
    from kernels.rbf import sample_blocks

    P = np.zeros((2, 3))
    P[1, 0] = 1.0
    R9 = np.tile(np.eye(3).ravel(), (2, 1))
    order, blo, bhi, bstart = sample_blocks(P)
    w = np.full(2, 0.5)
    self_sum_grad(P, R9, 1.0, 1.0, 0.0)
    cross_sum_grad(P, R9, P, R9, w, blo, bhi, bstart, 1.0, 1.0, 0.0)
    sample_sum(P, R9, w, 1.0, 1.0, 0.0)
