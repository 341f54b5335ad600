"""SE(3) kernel sums with analytic gradients: the log-map kernel (its roll-free form is the pose kernel).

Poses A = (R_a, p_a): positions p (a length) and rotations R whose body z axis z = R e3 is the
camera's optical axis. Two kernels, told apart by ``inv_roll2`` = 1 / sigma_roll^2 (sigma_r and
sigma_roll in radians, sigma_p a length); the sums here are the first one's (``inv_roll2 > 0``):

* ``inv_roll2 > 0``, roll weighted: the log-map kernel

      k(A, B) = exp(-1/2 |log(A^-1 B)|_S^2),   log(A^-1 B) = (rho, phi) in R^6,
      |(rho, phi)|_S^2 = |rho|^2 / sigma_p^2 + (phi_x^2 + phi_y^2) / sigma_r^2 + phi_z^2 / sigma_roll^2

  with A^-1 B = (R_a^T R_b, R_a^T (p_b - p_a)), phi = log(R_a^T R_b) and rho = V(phi)^-1 t
  (V the SO(3) left Jacobian). The norm is symmetric: |log(B^-1 A)| = |log(A^-1 B)|.

* ``inv_roll2 == 0`` (sigma_roll None or infinite), roll free: the kernel of position and optical axis

      k(A, B) = exp(-1/2 q),   q = |p_a - p_b|^2 / sigma_p^2 + 2 (1 - z_a . z_b) / sigma_r^2
              = exp(-|p_a - p_b|^2 / (2 sigma_p^2)) * exp(-(1 - z_a . z_b) / sigma_r^2).

  The log-map norm with the phi_z term dropped is not roll-free: rolling B about its own z axis
  changes phi_x, phi_y and, through V(phi)^-1, rho. This kernel sees z_a, z_b and the positions only,
  so rolling either pose about its own optical axis leaves it unchanged, and its gradient in the
  roll increment d_z is exactly 0. 2 (1 - cos theta) = |z_a - z_b|^2 (theta the angle between the
  axes) is the chordal form of theta^2: equal to theta^2 (1 - theta^2 / 12 + ...), so sigma_r keeps
  the small-angle meaning it has in the log-map kernel (a pure tilt phi, phi_z = 0, gives theta = |phi|),
  and, unlike theta^2 = arccos(z_a . z_b)^2, it is smooth everywhere (arccos^2 has a kink at
  antipodal axes and loses half the digits near equal ones) and gives a positive definite kernel
  (an RBF times the von Mises-Fisher kernel exp(z_a . z_b / sigma_r^2)), so MMD^2 >= 0; a Gaussian
  of the geodesic angle is not positive definite on the sphere. It is the pose kernel of
  :mod:`emmd_cli.kernels.pose` on the optical axes, so :class:`emmd_cli.objective.SE3EMMD` sums it there
  and maps dE/dz to body increments (one implementation, the pose kernel's cell lists and vectorized
  loops). It is not the limit sigma_roll -> infinity of the log-map kernel (whose tilt and translation
  terms depend on the roll); a finite sigma_roll states that the roll matters, and then the full
  log-map kernel is used.

Layout: positions (N, 3) and rotation matrices flattened row-major (N, 9). Gradients are with
respect to positions and to body rotation increments d (R -> R Exp(d)).
Log-map derivation: d phi = -V^-1 d_a (moving A), = J_r^-1 d_b (moving B); d t = t x d_a - R_a^T dp_a
+ R_a^T dp_b; d rho = V^-1 d t - V^-1 (dV[d phi]) rho.
Roll-free gradient: d z_a = R_a (d_a x e3), so dE/dd_a = e3 x (R_a^T dE/dz_a), whose z entry is 0.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from emmd_cli.kernels.common import CUTOFF_HALF_R2, JIT, box_distance2, exp_neg, ordered_sum, row_sum
_SMALL = 1e-4


@njit(cache=True, fastmath=True, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, fastmath=True, inline="always")
def _vinv(p0, p1, p2, cv, sign, v0, v1, v2):
    """(I + sign/2 hat(phi) + cv hat(phi)^2) v: V^-1 v for sign = -1, V^-T v and J_r^-1 v for sign = +1."""
    c0, c1, c2 = _cross(p0, p1, p2, v0, v1, v2)
    d0, d1, d2 = _cross(p0, p1, p2, c0, c1, c2)
    h = 0.5 * sign
    return v0 + h * c0 + cv * d0, v1 + h * c1 + cv * d1, v2 + h * c2 + cv * d2


@njit(cache=True, fastmath=True)
def _pair(pa, Ra, pb, Rb, sp2, sr2, inv_roll2, out):
    """k(A, B) and its gradients: out[0:3] d/dp_a, [3:6] d/dd_a, [6:9] d/dp_b, [9:12] d/dd_b.

    Written with scalars and cross products only (no temporary arrays): hat(phi) v = phi x v.
    """
    # relative rotation R = Ra^T Rb (only the entries the log needs) and t = Ra^T (pb - pa)
    r = np.empty(9)
    for i in range(3):
        for j in range(3):
            r[3 * i + j] = Ra[0, i] * Rb[0, j] + Ra[1, i] * Rb[1, j] + Ra[2, i] * Rb[2, j]
    dp0, dp1, dp2 = pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]
    t0 = Ra[0, 0] * dp0 + Ra[1, 0] * dp1 + Ra[2, 0] * dp2
    t1 = Ra[0, 1] * dp0 + Ra[1, 1] * dp1 + Ra[2, 1] * dp2
    t2 = Ra[0, 2] * dp0 + Ra[1, 2] * dp1 + Ra[2, 2] * dp2
    # SO(3) log, robust near 0 and pi
    s0 = 0.5 * (r[7] - r[5])
    s1 = 0.5 * (r[2] - r[6])
    s2 = 0.5 * (r[3] - r[1])
    c = 0.5 * (r[0] + r[4] + r[8] - 1.0)
    sn = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    th = np.arctan2(sn, c)
    if th < np.pi - 1e-3:
        f = 1.0 + th * th / 6.0 if sn < _SMALL else th / sn
        p0, p1, p2 = f * s0, f * s1, f * s2
    else:  # near pi: (R + R^T)/2 = c I + (1 - c) a a^T, so column k is (1 - c) a_k a
        k = 0
        if r[4] > r[4 * k]:
            k = 1
        if r[8] > r[4 * k]:
            k = 2
        a0 = 0.5 * (r[k] + r[3 * k]) if k != 0 else r[0] - c
        a1 = 0.5 * (r[3 + k] + r[3 * k + 1]) if k != 1 else r[4] - c
        a2 = 0.5 * (r[6 + k] + r[3 * k + 2]) if k != 2 else r[8] - c
        nrm = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        sgn = 1.0 if (a0 * s0 + a1 * s1 + a2 * s2) >= 0 else -1.0
        p0, p1, p2 = sgn * th * a0 / nrm, sgn * th * a1 / nrm, sgn * th * a2 / nrm
    th2 = p0 * p0 + p1 * p1 + p2 * p2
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
    rho0, rho1, rho2 = _vinv(p0, p1, p2, cv, -1.0, t0, t1, t2)
    q = (rho0 * rho0 + rho1 * rho1 + rho2 * rho2) / sp2 + (p0 * p0 + p1 * p1) / sr2 + p2 * p2 * inv_roll2
    if 0.5 * q > CUTOFF_HALF_R2:
        for i in range(12):
            out[i] = 0.0
        return 0.0
    kv = np.exp(-0.5 * q)
    gr0, gr1, gr2 = 2.0 * rho0 / sp2, 2.0 * rho1 / sp2, 2.0 * rho2 / sp2
    gt0, gt1, gt2 = _vinv(p0, p1, p2, cv, 1.0, gr0, gr1, gr2)          # V^-T g_rho
    g0, g1, g2 = 2.0 * p0 / sr2, 2.0 * p1 / sr2, 2.0 * p2 * inv_roll2
    # d rho / d phi_i = -V^-1 dV_i rho, so d q / d phi_i gains -(dV_i rho) . g_t, with
    # dV_i rho = ap phi_i (phi x rho) + a e_i x rho + bp phi_i phi x (phi x rho) + b (e_i x (phi x rho) + phi x (e_i x rho))
    x0, x1, x2 = _cross(p0, p1, p2, rho0, rho1, rho2)
    y0, y1, y2 = _cross(p0, p1, p2, x0, x1, x2)
    for i in range(3):
        pi = p0 if i == 0 else (p1 if i == 1 else p2)
        e0, e1, e2 = (1.0, 0.0, 0.0) if i == 0 else ((0.0, 1.0, 0.0) if i == 1 else (0.0, 0.0, 1.0))
        u0, u1, u2 = _cross(e0, e1, e2, rho0, rho1, rho2)
        v0, v1, v2 = _cross(e0, e1, e2, x0, x1, x2)
        w0, w1, w2 = _cross(p0, p1, p2, u0, u1, u2)
        d0 = ap * pi * x0 + a * u0 + bp * pi * y0 + b * (v0 + w0)
        d1 = ap * pi * x1 + a * u1 + bp * pi * y1 + b * (v1 + w1)
        d2 = ap * pi * x2 + a * u2 + bp * pi * y2 + b * (v2 + w2)
        dq = -(d0 * gt0 + d1 * gt1 + d2 * gt2)
        if i == 0:
            g0 += dq
        elif i == 1:
            g1 += dq
        else:
            g2 += dq
    h = -0.5 * kv  # k = exp(-q/2): dk = -k/2 dq
    gpa0 = -(Ra[0, 0] * gt0 + Ra[0, 1] * gt1 + Ra[0, 2] * gt2)
    gpa1 = -(Ra[1, 0] * gt0 + Ra[1, 1] * gt1 + Ra[1, 2] * gt2)
    gpa2 = -(Ra[2, 0] * gt0 + Ra[2, 1] * gt1 + Ra[2, 2] * gt2)
    va0, va1, va2 = _vinv(p0, p1, p2, cv, 1.0, g0, g1, g2)            # V^-T g_phi
    tc0, tc1, tc2 = _cross(t0, t1, t2, gt0, gt1, gt2)
    vb0, vb1, vb2 = _vinv(p0, p1, p2, cv, -1.0, g0, g1, g2)           # J_r^-T g_phi
    out[0], out[1], out[2] = h * gpa0, h * gpa1, h * gpa2
    out[3], out[4], out[5] = -h * (va0 + tc0), -h * (va1 + tc1), -h * (va2 + tc2)
    out[6], out[7], out[8] = -h * gpa0, -h * gpa1, -h * gpa2
    out[9], out[10], out[11] = h * vb0, h * vb1, h * vb2
    return kv


@njit(**JIT)
def self_rows_grad(P, R9, sigma_p, sigma_r, inv_roll2, a0, a1, rows, gp, gd):
    """Rows a0..a1-1 of S = sum over ordered pairs (diagonal included) into ``rows`` (N,), and of the
    gradients (N, 3) in positions and body increments into ``gp``, ``gd`` (zeroed by the caller).

    Each task owns row a. The kernel is symmetric as a function, k(A, B) = k(B, A), so
    d/dA of k(B, A) equals d/dA of k(A, B): one evaluation per ordered pair, counted twice.
    """
    n = P.shape[0]
    sp2, sr2 = sigma_p * sigma_p, sigma_r * sigma_r
    for a in prange(a0, a1):
        out = np.empty(12)
        Ra = R9[a].reshape(3, 3)
        acc = 1.0
        for b in range(n):
            if b == a:
                continue
            Rb = R9[b].reshape(3, 3)
            acc += _pair(P[a], Ra, P[b], Rb, sp2, sr2, inv_roll2, out)
            for i in range(3):
                gp[a, i] += 2.0 * out[i]
                gd[a, i] += 2.0 * out[3 + i]
        rows[a] = acc


def self_sum_grad(P, R9, sigma_p, sigma_r, inv_roll2):
    """S and its gradients over all rows of :func:`self_rows_grad`."""
    n = P.shape[0]
    rows, gp, gd = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3))
    self_rows_grad(P, R9, sigma_p, sigma_r, inv_roll2, 0, n, rows, gp, gd)
    return row_sum(rows), gp, gd


# The vectorized cross term (:func:`cross_rows_grad`): branch-free, no libm call in the loop over targets.
C_VECTOR = -0.9689124217106447   # cos(pi - 0.25): pairs turned further apart take the exact scalar path
SERIES_BELOW = 0.1               # rotation angle (rad) below which a, b, a'/th, b'/th, cv come from series
_SIN_SERIES, _COS_SERIES = float(np.sin(SERIES_BELOW)), float(np.cos(SERIES_BELOW))
_TAN_PI_12 = 0.2679491924311227
_SQRT3 = 1.7320508075688772


@njit(cache=True, fastmath=True, inline="always")
def _atan_nonneg(x):
    """atan(x) for x >= 0 without a libm call: 1/x folds x into [0, 1], atan(u) = pi/6 + atan((sqrt(3) u - 1)
    / (u + sqrt(3))) into |v| <= tan(pi/12), then the Taylor series to v^29. Truncation below
    0.268^31 / 31 = 1e-19; rounding a few ulp of pi/2 (absolute error under 1e-15, tests check 2e-16 typical)."""
    inv = x > 1.0
    u = 1.0 / x if inv else x
    big = u > _TAN_PI_12
    v = (_SQRT3 * u - 1.0) / (u + _SQRT3) if big else u
    w = v * v
    q = 1.0 / 25.0 - w * (1.0 / 27.0 - w * (1.0 / 29.0))
    q = 1.0 / 19.0 - w * (1.0 / 21.0 - w * (1.0 / 23.0 - w * q))
    q = 1.0 / 13.0 - w * (1.0 / 15.0 - w * (1.0 / 17.0 - w * q))
    q = 1.0 / 7.0 - w * (1.0 / 9.0 - w * (1.0 / 11.0 - w * q))
    q = 1.0 - w * (1.0 / 3.0 - w * (1.0 / 5.0 - w * q))
    r = v * q + (np.pi / 6.0 if big else 0.0)
    return np.pi / 2.0 - r if inv else r


@njit(cache=True, fastmath=True, inline="always")
def _so3_coefficients(th, sn, c):
    """a = (1 - cos)/th^2, b = (th - sin)/th^3, ap = a'(th)/th, bp = b'(th)/th, cv = (1 - th sin / (2 (1 - cos)))
    / th^2 from th, sin th = sn, cos th = c: closed forms from SERIES_BELOW on, below it their Taylor series to
    th^8 (truncation under 1e-17 there, where the closed forms would cancel digits). Relative error, measured
    against long double: under 1e-16 in a and b, up to 1e-10 in b'/th and 1.5e-11 in a'/th and cv just above
    0.1 rad (the closed forms' cancellation), under 3e-14 from 1 rad on (tests/kernels/test_se3_vector.py)."""
    t2 = th * th
    sa = 0.5 - t2 * (1.0 / 24.0 - t2 * (1.0 / 720.0 - t2 * (1.0 / 40320.0 - t2 * (1.0 / 3628800.0))))
    sb = 1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 * (1.0 / 5040.0 - t2 * (1.0 / 362880.0 - t2 * (1.0 / 39916800.0))))
    sap = -1.0 / 12.0 + t2 * (1.0 / 180.0 - t2 * (1.0 / 6720.0 - t2 * (1.0 / 453600.0 - t2 * (1.0 / 47900160.0))))
    sbp = -1.0 / 60.0 + t2 * (1.0 / 1260.0 - t2 * (1.0 / 60480.0 - t2 * (1.0 / 4989600.0 - t2 * (1.0 / 622702080.0))))
    scv = 1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 * (1.0 / 30240.0 + t2 * (1.0 / 1209600.0 + t2 * (1.0 / 47900160.0))))
    series = th < SERIES_BELOW
    tt = SERIES_BELOW if series else th  # the closed forms at a harmless angle where the series are used
    st = _SIN_SERIES if series else sn
    ct = _COS_SERIES if series else c
    u2 = tt * tt
    a = (1.0 - ct) / u2
    b = (tt - st) / (u2 * tt)
    ap = (tt * st - 2.0 * (1.0 - ct)) / (u2 * u2)
    bp = (tt * (1.0 - ct) - 3.0 * (tt - st)) / (u2 * u2 * tt)
    cv = (1.0 - tt * st / (2.0 * (1.0 - ct))) / u2
    if series:
        return sa, sb, sap, sbp, scv
    return a, b, ap, bp, cv


@njit(cache=True, fastmath=True, inline="always")
def _pair_a(x0, x1, x2, a00, a01, a02, a10, a11, a12, a20, a21, a22, y0, y1, y2,
            b00, b01, b02, b10, b11, b12, b20, b21, b22, sp2, sr2, inv_roll2):
    """The log-map k(A, B) and its gradients in A (position, body increment) for a pair with
    cos th >= C_VECTOR, as :func:`_pair` computes them, written for vector loops: selects, no libm call
    (:func:`_atan_nonneg`, :func:`_so3_coefficients`, :func:`emmd_cli.kernels.common.exp_neg`). Position
    x of A, its rotation a_ij; position y and rotation b_ij of B. Returns (k, dk/dp_a (3), dk/dd_a (3))."""
    # R = Ra^T Rb, t = Ra^T (pb - pa)
    r00 = a00 * b00 + a10 * b10 + a20 * b20
    r11 = a01 * b01 + a11 * b11 + a21 * b21
    r22 = a02 * b02 + a12 * b12 + a22 * b22
    r01 = a00 * b01 + a10 * b11 + a20 * b21
    r10 = a01 * b00 + a11 * b10 + a21 * b20
    r02 = a00 * b02 + a10 * b12 + a20 * b22
    r20 = a02 * b00 + a12 * b10 + a22 * b20
    r12 = a01 * b02 + a11 * b12 + a21 * b22
    r21 = a02 * b01 + a12 * b11 + a22 * b21
    d0, d1, d2 = y0 - x0, y1 - x1, y2 - x2
    t0 = a00 * d0 + a10 * d1 + a20 * d2
    t1 = a01 * d0 + a11 * d1 + a21 * d2
    t2 = a02 * d0 + a12 * d1 + a22 * d2
    s0, s1, s2 = 0.5 * (r21 - r12), 0.5 * (r02 - r20), 0.5 * (r10 - r01)
    c = 0.5 * (r00 + r11 + r22 - 1.0)
    sn = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    th = 2.0 * _atan_nonneg(sn / (1.0 + max(c, C_VECTOR)))  # = atan2(sn, c) for c > -1
    f = 1.0 + th * th * (1.0 / 6.0 + th * th * (7.0 / 360.0)) if sn < 1e-4 else th / max(sn, 1e-300)
    p0, p1, p2 = f * s0, f * s1, f * s2
    a, b, ap, bp, cv = _so3_coefficients(th, sn, c)
    rho0, rho1, rho2 = _vinv(p0, p1, p2, cv, -1.0, t0, t1, t2)
    q = (rho0 * rho0 + rho1 * rho1 + rho2 * rho2) / sp2 + (p0 * p0 + p1 * p1) / sr2 + p2 * p2 * inv_roll2
    kv = exp_neg(min(0.5 * q, CUTOFF_HALF_R2)) if 0.5 * q < CUTOFF_HALF_R2 else 0.0
    gt0, gt1, gt2 = _vinv(p0, p1, p2, cv, 1.0, 2.0 * rho0 / sp2, 2.0 * rho1 / sp2, 2.0 * rho2 / sp2)  # V^-T g_rho
    # dq/dphi = g_phi - (ap (x.gt) phi + a (rho x gt) + bp (y.gt) phi + b (x x gt + rho x (gt x phi))),
    # x = phi x rho, y = phi x x (the sum over e_i of _pair's loop, in vector form)
    x0, x1, x2 = _cross(p0, p1, p2, rho0, rho1, rho2)
    z0, z1, z2 = _cross(p0, p1, p2, x0, x1, x2)
    xg = x0 * gt0 + x1 * gt1 + x2 * gt2
    yg = z0 * gt0 + z1 * gt1 + z2 * gt2
    u0, u1, u2 = _cross(rho0, rho1, rho2, gt0, gt1, gt2)
    v0, v1, v2 = _cross(x0, x1, x2, gt0, gt1, gt2)
    m0, m1, m2 = _cross(gt0, gt1, gt2, p0, p1, p2)
    w0, w1, w2 = _cross(rho0, rho1, rho2, m0, m1, m2)
    k1 = ap * xg + bp * yg
    g0 = 2.0 * p0 / sr2 - (k1 * p0 + a * u0 + b * (v0 + w0))
    g1 = 2.0 * p1 / sr2 - (k1 * p1 + a * u1 + b * (v1 + w1))
    g2 = 2.0 * p2 * inv_roll2 - (k1 * p2 + a * u2 + b * (v2 + w2))
    h = -0.5 * kv
    va0, va1, va2 = _vinv(p0, p1, p2, cv, 1.0, g0, g1, g2)  # V^-T g_phi
    tc0, tc1, tc2 = _cross(t0, t1, t2, gt0, gt1, gt2)
    return (kv, -h * (a00 * gt0 + a01 * gt1 + a02 * gt2), -h * (a10 * gt0 + a11 * gt1 + a12 * gt2),
            -h * (a20 * gt0 + a21 * gt1 + a22 * gt2), -h * (va0 + tc0), -h * (va1 + tc1), -h * (va2 + tc2))


@njit(**JIT)
def cross_rows_grad(P, R9, Wp, Wr9, Wpt, Wrt, p, blo, bhi, bstart, sigma_p, sigma_r, inv_roll2):
    """rows_a = sum_j p_j k(A_a, B_j); gradients (N, 3) of rows_a in positions and body increments
    (:func:`cross_sum_grad` sums the rows).

    Target positions ``Wp`` (M, 3) and rotations ``Wr9`` (M, 9) in skip-block order, and the same
    transposed (``Wpt`` (3, M), ``Wrt`` (9, M)) for unit-stride loads. Blocks farther than the cutoff in
    position are skipped: the exponent is at least |p_a - p_b|^2 / (2 sigma_p^2) (|rho| = |V^-1 t| >= |t|,
    the distance, because the singular values of V are 1 and 2 sin(th/2)/th <= 1). Each block's pairs go
    through the vector loop of :func:`_pair_a`; those turned more than pi - 0.25 apart (cos th < C_VECTOR,
    where the log needs its near-pi branch) are left out of it and taken by :func:`_pair` after it.
    """
    n = P.shape[0]
    nb = blo.shape[1]
    sp2, sr2 = sigma_p * sigma_p, sigma_r * sigma_r
    inv2s2 = 0.5 / sp2
    rows = np.zeros(n)
    gp = np.zeros((n, 3))
    gd = np.zeros((n, 3))
    bmax = 0
    for blk in range(nb):
        bmax = max(bmax, bstart[blk + 1] - bstart[blk])
    for a in prange(n):
        out = np.empty(12)
        left_out = np.empty(bmax, dtype=np.bool_)  # the vector loop's verdict, so each pair is taken once
        Ra = R9[a].reshape(3, 3)
        x0, x1, x2 = P[a, 0], P[a, 1], P[a, 2]
        a00, a01, a02, a10, a11, a12, a20, a21, a22 = (R9[a, 0], R9[a, 1], R9[a, 2], R9[a, 3], R9[a, 4], R9[a, 5],
                                                       R9[a, 6], R9[a, 7], R9[a, 8])
        acc = 0.0
        e0 = e1 = e2 = e3 = e4 = e5 = 0.0
        for blk in range(nb):
            if box_distance2(x0, x1, x2, blo, bhi, blk) * inv2s2 > CUTOFF_HALF_R2:
                continue
            lo, hi = bstart[blk], bstart[blk + 1]
            w0, w1, w2, q = Wpt[0, lo:hi], Wpt[1, lo:hi], Wpt[2, lo:hi], p[lo:hi]
            b00, b01, b02, b10, b11, b12 = Wrt[0, lo:hi], Wrt[1, lo:hi], Wrt[2, lo:hi], Wrt[3, lo:hi], Wrt[4, lo:hi], \
                Wrt[5, lo:hi]
            b20, b21, b22 = Wrt[6, lo:hi], Wrt[7, lo:hi], Wrt[8, lo:hi]
            far = 0.0
            for j in range(hi - lo):
                c = 0.5 * (a00 * b00[j] + a10 * b10[j] + a20 * b20[j] + a01 * b01[j] + a11 * b11[j] + a21 * b21[j]
                           + a02 * b02[j] + a12 * b12[j] + a22 * b22[j] - 1.0)
                keep = c >= C_VECTOR
                left_out[j] = not keep
                far += 0.0 if keep else 1.0
                # a pair left out is computed against B = A (harmless, finite) and its terms dropped
                kv, g0, g1, g2, g3, g4, g5 = _pair_a(
                    x0, x1, x2, a00, a01, a02, a10, a11, a12, a20, a21, a22,
                    w0[j] if keep else x0, w1[j] if keep else x1, w2[j] if keep else x2,
                    b00[j] if keep else a00, b01[j] if keep else a01, b02[j] if keep else a02,
                    b10[j] if keep else a10, b11[j] if keep else a11, b12[j] if keep else a12,
                    b20[j] if keep else a20, b21[j] if keep else a21, b22[j] if keep else a22, sp2, sr2, inv_roll2)
                wq = q[j] if keep else 0.0
                acc += wq * kv
                e0 += wq * g0
                e1 += wq * g1
                e2 += wq * g2
                e3 += wq * g3
                e4 += wq * g4
                e5 += wq * g5
            if far > 0.0:
                for j in range(lo, hi):
                    if left_out[j - lo]:
                        acc += p[j] * _pair(P[a], Ra, Wp[j], Wr9[j].reshape(3, 3), sp2, sr2, inv_roll2, out)
                        e0 += p[j] * out[0]
                        e1 += p[j] * out[1]
                        e2 += p[j] * out[2]
                        e3 += p[j] * out[3]
                        e4 += p[j] * out[4]
                        e5 += p[j] * out[5]
        rows[a] = acc
        gp[a, 0], gp[a, 1], gp[a, 2] = e0, e1, e2
        gd[a, 0], gd[a, 1], gd[a, 2] = e3, e4, e5
    return rows, gp, gd


def cross_sum_grad(P, R9, Wp, Wr9, p, blo, bhi, bstart, sigma_p, sigma_r, inv_roll2):
    """C = sum_a rows_a (by :func:`row_sum`) and its gradients: see :func:`cross_rows_grad`."""
    Wpt, Wrt = np.ascontiguousarray(Wp.T), np.ascontiguousarray(Wr9.T)
    rows, gp, gd = cross_rows_grad(P, R9, Wp, Wr9, Wpt, Wrt, p, blo, bhi, bstart, sigma_p, sigma_r, inv_roll2)
    return row_sum(rows), gp, gd


@njit(**JIT)
def sample_sum(Wp, Wr9, p, blo, bhi, bstart, sigma_p, sigma_r, inv_roll2):
    """Constant term sum_j sum_j' p_j p_j' k(B_j, B_j'); pairs j' > j, far blocks skipped, O(M) memory."""
    m = Wp.shape[0]
    nb = blo.shape[1]
    sp2, sr2 = sigma_p * sigma_p, sigma_r * sigma_r
    inv2s2 = 0.5 / sp2
    rows = np.zeros(m)
    for j in prange(m):
        out = np.empty(12)
        Rj = Wr9[j].reshape(3, 3)
        acc = 0.0
        for blk in range(nb):
            if bstart[blk + 1] <= j + 1:
                continue
            if box_distance2(Wp[j, 0], Wp[j, 1], Wp[j, 2], blo, bhi, blk) * inv2s2 > CUTOFF_HALF_R2:
                continue
            for i in range(max(bstart[blk], j + 1), bstart[blk + 1]):
                Ri = Wr9[i].reshape(3, 3)
                acc += p[i] * _pair(Wp[j], Rj, Wp[i], Ri, sp2, sr2, inv_roll2, out)
        rows[j] = p[j] * (p[j] + 2.0 * acc)
    return ordered_sum(rows)
