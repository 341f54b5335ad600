"""The vectorized log-map cross term: its libm-free arctangent and SO(3) coefficients against NumPy in
extended precision, and the cross sum over pairs from every regime (the series below 0.1 rad, the closed
forms, the scalar near-pi path) against the plain reference kernel and finite differences."""

import numpy as np
import pytest
from numba import njit

from emmd_cli.diagnostics import check_gradient
from emmd_cli.geometry import lie
from emmd_cli.kernels import se3
from emmd_cli.kernels.common import sample_blocks
from test_se3_kernel import k_ref


@njit(cache=False)
def _atan_all(x):
    out = np.empty_like(x)
    for i in range(len(x)):
        out[i] = se3._atan_nonneg(x[i])
    return out


@njit(cache=False)
def _coefficients_all(th):
    out = np.empty((len(th), 5))
    for i in range(len(th)):
        out[i] = se3._so3_coefficients(th[i], np.sin(th[i]), np.cos(th[i]))
    return out


def test_arctangent_without_libm_matches_numpy():
    x = np.concatenate([[0.0, se3._TAN_PI_12, np.nextafter(se3._TAN_PI_12, 1), 1.0, np.nextafter(1.0, 2)],
                        np.logspace(-12, 4, 4001)])
    assert np.max(np.abs(_atan_all(x) - np.arctan(x))) <= 1e-15


def _closed_forms(th):
    """a, b, a'/th, b'/th, cv in extended precision (np.longdouble)."""
    t = th.astype(np.longdouble)
    s, c, t2 = np.sin(t), np.cos(t), t * t
    return np.stack([(1 - c) / t2, (t - s) / (t2 * t), (t * s - 2 * (1 - c)) / (t2 * t2),
                     (t * (1 - c) - 3 * (t - s)) / (t2 * t2 * t), (1 - t * s / (2 * (1 - c))) / t2], axis=1)


def test_so3_coefficients_match_extended_precision():
    """Series (below 0.1 rad) and closed forms (above) against the closed forms in long double, from 0.05 rad
    on (below, long double cancels too many digits itself); at 1e-9 rad the series' leading terms. The
    float64 closed forms cancel digits just above 0.1 rad: b'/th to about 1e-10 there, the others 1e-11."""
    th = np.concatenate([np.linspace(0.05, np.pi - 0.25, 2000), [0.0999999, 0.1, 0.1000001]])
    got, ref = _coefficients_all(th), _closed_forms(th)
    err = np.abs((got - ref) / ref)
    assert np.max(err[:, 3]) <= 2e-10 and np.max(err[:, [0, 1, 2, 4]]) <= 3e-11
    assert np.max(err[th >= 1.0]) <= 3e-14
    assert np.allclose(_coefficients_all(np.array([1e-9]))[0], [0.5, 1 / 6, -1 / 12, -1 / 60, 1 / 12], rtol=1e-15)


def _targets_in_every_regime(rng, R0, n):
    """Rotations R0 Exp(angle axis) with angles spread over [0, pi]: tiny, series, closed form, near pi."""
    angles = np.concatenate([[0.0, 1e-9, 1e-5, 0.0999, 0.1001, np.pi - 0.2501, np.pi - 0.2499, np.pi - 1e-6],
                             rng.uniform(0, np.pi, n - 8)])
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return R0 @ lie.so3_exp(axes * angles[:, None]), angles


@pytest.mark.parametrize("sroll", [0.7, 3.0])
def test_cross_sum_over_every_regime_matches_the_reference(rng, sroll):
    P = rng.normal(size=(3, 3)) * 0.3
    R = lie.so3_exp(rng.normal(size=(3, 3)))
    RW, angles = _targets_in_every_regime(rng, R[0], 60)
    W = P[0] + rng.normal(size=(60, 3)) * 0.4
    p = rng.random(60)
    order, blo, bhi, bstart = sample_blocks(W, 16)
    W, RW, p = W[order], RW[order], p[order]
    sp, sr = 0.9, 0.6
    rows, _, _ = se3.cross_rows_grad(P, R.reshape(-1, 9).copy(), W, RW.reshape(-1, 9).copy(), W.T.copy(),
                                     RW.reshape(-1, 9).T.copy(), p, blo, bhi, bstart, sp, sr, 1 / sroll**2)
    ref = [sum(p[j] * k_ref(P[a], R[a], W[j], RW[j], sp, sr, sroll) for j in range(60)) for a in range(3)]
    np.testing.assert_allclose(rows, ref, rtol=1e-11)
    assert (angles > np.pi - 0.25).sum() >= 3 and (angles < se3.SERIES_BELOW).sum() >= 4  # every path is used

    def fg(x):
        Pp, D = x[:9].reshape(3, 3), x[9:].reshape(3, 3)
        rows, gp, gd = se3.cross_rows_grad(Pp, (R @ lie.so3_exp(D)).reshape(-1, 9).copy(), W,
                                           RW.reshape(-1, 9).copy(), W.T.copy(), RW.reshape(-1, 9).T.copy(), p,
                                           blo, bhi, bstart, sp, sr, 1 / sroll**2)
        gD = np.einsum("tji,tj->ti", lie.right_jacobian(D), gd)
        return float(rows.sum()), np.concatenate([gp.ravel(), gD.ravel()])

    assert check_gradient(fg, np.concatenate([P.ravel(), np.zeros(9)]), rng) < 1e-6
