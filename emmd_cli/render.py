"""Preview pictures (``--preview out.png``): the domain samples coloured by utility and the paths.

Needs matplotlib (``pip install 'emmd[plot]'``). 3-D domains are drawn from two
viewpoints side by side. The file is written atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.io import atomic_write

PREVIEW_SUFFIXES = (".png", ".pdf", ".svg", ".jpg")
_MAX_DRAWN = 4000


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("--preview needs matplotlib: pip install 'emmd[plot]'") from None
    return plt


def render_preview(samples: np.ndarray, weights: np.ndarray, paths: np.ndarray, path: str, title: str = "") -> None:
    """Draw samples (coloured by weight) and (A, T, d) paths into an image file."""
    plt = _pyplot()
    step = max(1, len(samples) // _MAX_DRAWN)
    S, w = samples[::step], weights[::step]
    d = samples.shape[1]
    colours = plt.get_cmap("tab10")
    if d == 2:
        fig, ax = plt.subplots(figsize=(6.5, 6))
        sc = ax.scatter(S[:, 0], S[:, 1], c=w, s=6, cmap="viridis", alpha=0.6, linewidths=0)
        for a, P in enumerate(paths):
            ax.plot(P[:, 0], P[:, 1], "-", color=colours(a % 10), lw=1.4)
            ax.plot(P[0, 0], P[0, 1], "o", color=colours(a % 10), ms=6)
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        fig.colorbar(sc, ax=ax, shrink=0.8, label="sample weight")
    else:
        fig = plt.figure(figsize=(12, 6))
        lo, hi = samples.min(axis=0), samples.max(axis=0)
        centre, half = (lo + hi) / 2, (hi - lo).max() / 2
        for i, (elev, azim) in enumerate(((20, -60), (20, 120))):
            ax = fig.add_subplot(1, 2, i + 1, projection="3d")
            ax.scatter(S[:, 0], S[:, 1], S[:, 2], c=w, s=4, cmap="viridis", alpha=0.5, linewidths=0)
            for a, P in enumerate(paths):
                ax.plot(P[:, 0], P[:, 1], P[:, 2], "-", color=colours((a + 1) % 10), lw=1.3)
                ax.scatter(*P[0], color=colours((a + 1) % 10), s=25)
            for k, setter in enumerate((ax.set_xlim, ax.set_ylim, ax.set_zlim)):
                setter(centre[k] - half, centre[k] + half)
            ax.view_init(elev=elev, azim=azim)
            ax.set_box_aspect((1, 1, 1))
            ax.set_xlabel("x")
            ax.set_ylabel("y")
            ax.set_zlabel("z")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fmt = Path(path).suffix.lower().lstrip(".") or "png"
    try:
        atomic_write(path, lambda fh: fig.savefig(fh, format=fmt, dpi=110))
    finally:
        plt.close(fig)
