"""Preview pictures (``--preview out.png``): the domain samples coloured by utility and the paths.

Needs matplotlib (``pip install 'emmd[plot]'``). 3-D domains are drawn from two
viewpoints side by side (z up, then y up, as many scans are). The file is written atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.io import atomic_write
from emmd_cli.lie import matrix_from_quat
from emmd_cli.metrics import DEFAULT_HALF_FOV
from emmd_cli.trajectory import Trajectory, axes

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


def _save(plt, fig, path: str, dpi: int) -> None:
    """Lay out, write atomically in the format the extension names, and close the figure."""
    fig.tight_layout()
    fmt = Path(path).suffix.lower().lstrip(".") or "png"
    try:
        atomic_write(path, lambda fh: fig.savefig(fh, format=fmt, dpi=dpi))
    finally:
        plt.close(fig)


def _draw_mesh(ax, v: np.ndarray, f: np.ndarray, max_faces: int = 6000) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # optional extra (matplotlib)

    faces = f[:: max(1, len(f) // max_faces)]
    ax.add_collection3d(Poly3DCollection(v[faces], facecolor=(0.75, 0.75, 0.78, 0.35), edgecolor="none"))


def _draw_frusta(ax, positions: np.ndarray, quats: np.ndarray, size: float, half_fov: float, count: int = 25):
    """Camera frusta (pyramids along the body z axis) at about ``count`` poses."""
    r = size * np.tan(half_fov)
    corners = np.array([[r, r, size], [-r, r, size], [-r, -r, size], [r, -r, size]])
    for t in range(0, len(positions), max(1, len(positions) // count)):
        R = matrix_from_quat(quats[t])
        c = positions[t] + corners @ R.T
        for k in range(4):
            ax.plot(*np.stack([positions[t], c[k]]).T, color="crimson", lw=0.6)
            ax.plot(*np.stack([c[k], c[(k + 1) % 4]]).T, color="crimson", lw=0.6)


def render_preview(samples: np.ndarray, weights: np.ndarray, traj: Trajectory, path: str, title: str = "",
                   mesh: tuple[np.ndarray, np.ndarray] | None = None, frustum_size: float | None = None) -> None:
    """Draw samples (coloured by weight), the mesh surface if given, and the trajectory into an image file.

    Camera trajectories (drone, panda) get frusta of depth ``frustum_size`` along their poses; boxes of
    more than three dimensions are drawn in their first two coordinates.
    """
    plt = _pyplot()
    paths, quats = traj.positions, traj.quaternions
    step = max(1, len(samples) // _MAX_DRAWN)
    S, w = samples[::step], weights[::step]
    d = samples.shape[1]
    colours = plt.get_cmap("tab10")
    if d != 3:  # 2-D, or the first two coordinates of a box of more than three dimensions
        fig, ax = plt.subplots(figsize=(6.5, 6))
        sc = ax.scatter(S[:, 0], S[:, 1], c=w, s=6, cmap="viridis", alpha=0.6, linewidths=0)
        for a, P in enumerate(paths):
            ax.plot(P[:, 0], P[:, 1], "-", color=colours(a % 10), lw=1.4)
            ax.plot(P[0, 0], P[0, 1], "o", color=colours(a % 10), ms=6)
        ax.set_aspect("equal")
        ax.set_xlabel(axes(d)[0])
        ax.set_ylabel(axes(d)[1])
        if d > 3:
            title = f"{title} (first two of {d} coordinates)"
        fig.colorbar(sc, ax=ax, shrink=0.8, label="sample weight")
    else:
        fig = plt.figure(figsize=(12, 6))
        pts = np.vstack([samples, paths.reshape(-1, 3)])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre, half = (lo + hi) / 2, (hi - lo).max() / 2
        for i, (elev, azim, up) in enumerate(((20, -60, "z"), (15, -75, "y"))):  # two up axes: scans are often +y up
            ax = fig.add_subplot(1, 2, i + 1, projection="3d")
            if mesh is not None:
                _draw_mesh(ax, *mesh)
            ax.scatter(S[:, 0], S[:, 1], S[:, 2], c=w, s=4, cmap="viridis", alpha=0.5, linewidths=0)
            for a, P in enumerate(paths):
                ax.plot(P[:, 0], P[:, 1], P[:, 2], "-", color=colours((a + 1) % 10), lw=1.3)
                ax.scatter([P[0, 0]], [P[0, 1]], [P[0, 2]], color=colours((a + 1) % 10), s=25)
                if quats is not None:
                    _draw_frusta(ax, P, quats[a], frustum_size or 0.05 * (hi - lo).max(), DEFAULT_HALF_FOV)
            for k, setter in enumerate((ax.set_xlim, ax.set_ylim, ax.set_zlim)):
                setter(centre[k] - half, centre[k] + half)
            ax.view_init(elev=elev, azim=azim, vertical_axis=up)
            ax.set_box_aspect((1, 1, 1))
            ax.set_xlabel("x")
            ax.set_ylabel("y")
            ax.set_zlabel("z")
    if title:
        fig.suptitle(title, fontsize=10)
    _save(plt, fig, path, dpi=110)


def render_panels(samples: np.ndarray, weights: np.ndarray, paths_by_name: dict, path: str,
                  mesh: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """One panel per method: the samples (coloured by weight) and that method's path."""
    plt = _pyplot()
    names = list(paths_by_name)
    cols = min(3, max(1, len(names)))
    rows = -(-len(names) // cols)
    d = samples.shape[1]
    fig = plt.figure(figsize=(4.5 * cols, 4.2 * rows))
    step = max(1, len(samples) // _MAX_DRAWN)
    S, w = samples[::step], weights[::step]
    for i, name in enumerate(names):
        P = paths_by_name[name][0][:, :d]
        if d == 2:
            ax = fig.add_subplot(rows, cols, i + 1)
            ax.scatter(S[:, 0], S[:, 1], c=w, s=4, cmap="viridis", alpha=0.5, linewidths=0)
            ax.plot(P[:, 0], P[:, 1], "-", color="tab:orange", lw=1.2)
            ax.set_aspect("equal")
        else:
            ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
            if mesh is not None:
                _draw_mesh(ax, *mesh)
            ax.scatter(S[:, 0], S[:, 1], S[:, 2], c=w, s=2, cmap="viridis", alpha=0.3, linewidths=0)
            ax.plot(P[:, 0], P[:, 1], P[:, 2], "-", color="tab:orange", lw=1.0)
            ax.set_box_aspect((1, 1, 1))
        ax.set_title(name, fontsize=10)
    _save(plt, fig, path, dpi=100)
