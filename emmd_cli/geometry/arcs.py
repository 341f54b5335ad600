"""Circular arcs of a unicycle's steps: a step from x_k at heading theta_k to x_{k+1} at theta_{k+1}, with
chord c = x_{k+1} - x_k along the mean heading and turn D = theta_{k+1} - theta_k, is the arc of length
|c| g(D), g(D) = (D / 2) / sin(D / 2), radius |c| g(D) / |D|, that strays at most |c| tan(|D| / 4) / 2 (its
sagitta) from its chord. Angles in radians; lengths in the chord's units.
"""

from __future__ import annotations

import numpy as np

SERIES_BELOW = 1e-3  # |D| below this: g and its derivative from their Taylor series


def arc_factor(D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """g(D) = (D / 2) / sin(D / 2) and g'(D)."""
    small = np.abs(D) < SERIES_BELOW
    h = np.where(small, 1.0, 0.5 * D)
    s, c = np.sin(h), np.cos(h)
    g = np.where(small, 1.0 + D * D / 24.0, h / np.where(small, 1.0, s))
    dg = np.where(small, D / 12.0, 0.5 * (s - h * c) / np.where(small, 1.0, s * s))
    return g, dg


def sagitta_grad(C: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """|c| tan(|D| / 4) / 2 (how far an arc strays from its chord) and its gradients in c and in D."""
    norm = np.sqrt(np.sum(C * C, axis=-1))
    t = np.tan(np.abs(D) / 4.0)
    h = 0.5 * norm * t
    gc = 0.5 * t[..., None] * C / np.where(norm > 0, norm, 1.0)[..., None]
    gD = 0.5 * norm * np.sign(D) / (4.0 * np.cos(np.abs(D) / 4.0) ** 2)
    return h, gc, gD


def arcs(P: np.ndarray, th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arc lengths (..., T - 1) and turns (radians) of the steps of positions P (..., T, 2) with headings
    th (..., T) (the arcs the chords and headings define; see the module docstring)."""
    C, D = np.diff(P, axis=-2), np.diff(th, axis=-1)
    return np.sqrt(np.sum(C * C, axis=-1)) * arc_factor(D)[0], D


def sagitta(C: np.ndarray, D: np.ndarray) -> np.ndarray:
    """How far each arc strays from its chord C (..., 2), turning by D: |c| tan(|D| / 4) / 2."""
    return sagitta_grad(C, D)[0]
