"""Pictures of plans: ``emmd render``, ``emmd plan --preview`` and ``emmd compare --preview``.

One scene (:mod:`emmd_cli.drawing.scene`), the format named by the file's extension:

- PNG, PDF, SVG, JPG (matplotlib, ``pip install 'emmd[plot]'``): 3-D domains from two viewpoints
  side by side (z up, then y up, as many scans are), the mesh shaded (two-sided Lambert light from
  the viewer) and coloured by the utility, the paths as ribbons coloured by time step that the mesh
  hides where they pass behind it (drawn faintly through it), camera frusta, equal axes; 2-D domains
  as a plot of the samples by utility and the paths by time;
- HTML (an interactive page that needs no network) and GLB (a 3-D scene): :mod:`emmd_cli.drawing.render_web`.

Every file is written atomically.
"""

from __future__ import annotations

import textwrap
from dataclasses import replace
from pathlib import Path

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.io import atomic_write
from emmd_cli.drawing import PREVIEW_SUFFIXES, RENDER_SUFFIXES
from emmd_cli.drawing.render_web import write_glb, write_html
from emmd_cli.drawing.scene import FRUSTUM_COLOUR, PLASMA, UTILITY_LABEL, RenderScene, build_scene, colormap, decimate, \
    face_normals, lambert
from emmd_cli.trajectory import Trajectory

VIEWS = ((20, -60, "z"), (15, -75, "y"))  # elevation, azimuth (degrees), vertical axis
_MAX_DRAWN = 4000   # samples drawn as dots
_MAX_FACES = 20000  # faces per matplotlib view (decimated beyond)
_RIBBON = 0.006     # path ribbon width, share of the drawing's extent


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("pictures need matplotlib: pip install 'emmd[plot]' (or write .html or .glb)") from None
    return plt


def _save(plt, fig, path: str, dpi: int) -> None:
    """Write atomically in the format the extension names, and close the figure."""
    fmt = Path(path).suffix.lower().lstrip(".") or "png"
    try:
        atomic_write(path, lambda fh: fig.savefig(fh, format=fmt, dpi=dpi))
    finally:
        plt.close(fig)


def render_file(scene: RenderScene, path: str, dpi: int = 110) -> None:
    """Write ``scene`` in the format of ``path``'s extension (see :data:`RENDER_SUFFIXES`)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".html":
        write_html(scene, path)
    elif suffix == ".glb":
        write_glb(scene, path)
    elif suffix in PREVIEW_SUFFIXES:
        _render_image(scene, path, dpi)
    else:
        raise InputError(f"{path}: unsupported extension '{suffix or '(none)'}'; use {', '.join(RENDER_SUFFIXES)}")


def render_preview(samples: np.ndarray, weights: np.ndarray, traj: Trajectory, path: str, title: str = "",
                   mesh: tuple[np.ndarray, np.ndarray] | None = None, frustum_size: float | None = None,
                   surface: np.ndarray | None = None, outlines: list | None = None) -> None:
    """Draw the samples' utility (on the mesh if given; ``surface``: the samples' points before the
    stand-off), the trajectory by time and camera frusta of depth ``frustum_size`` into ``path``
    (any of :data:`RENDER_SUFFIXES`); ``outlines``: keep-out zones and the fence (2-D pictures). Boxes of
    more than three dimensions: their first two coordinates."""
    scene = build_scene(samples, weights, traj, title, mesh=mesh, frustum_size=frustum_size, surface=surface)
    render_file(replace(scene, outlines=list(outlines or [])), path)


def render_panels(samples: np.ndarray, weights: np.ndarray, paths_by_name: dict, path: str,
                  mesh: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """One panel per method (``emmd compare --preview``): the views of :func:`render_preview` (the first
    viewpoint for 3-D domains), each method's path by time."""
    plt = _pyplot()
    names = list(paths_by_name)
    cols = min(3, max(1, len(names)))
    rows = -(-len(names) // cols)
    d = samples.shape[1]
    fig = plt.figure(figsize=(4.6 * cols + 0.8, 4.3 * rows))
    axes, scenes = [], []
    for i, name in enumerate(names):
        P = np.asarray(paths_by_name[name], dtype=float)
        P = (P[None] if P.ndim == 2 else P)[..., :d]
        scene = build_scene(samples, weights, Trajectory("point", P), name, mesh=mesh)
        ax = fig.add_subplot(rows, cols, i + 1, **({} if scene.dim == 2 else {"projection": "3d"}))
        if scene.dim == 2:
            _draw_2d(ax, scene)
        else:
            _draw_3d(ax, scene, VIEWS[0], max_faces=_MAX_FACES // 3, labels=False)
        ax.set_title(name, fontsize=10)
        axes.append(ax)
        scenes.append(scene)
    if scenes:
        fig.subplots_adjust(left=0.03, right=0.97, bottom=0.04 if scenes[0].uniform else 0.12, top=0.95,
                            wspace=0.12, hspace=0.18)
        _colourbars(plt, fig, axes, scenes[0], max(s.horizon for s in scenes))
    _save(plt, fig, path, dpi=100)


# ---------------------------------------------------------------------------------------------- drawing


def _cmap(table):
    from matplotlib.colors import ListedColormap  # optional extra (matplotlib)

    return ListedColormap(colormap(table, np.linspace(0, 1, 256)))


def _colourbars(plt, fig, axes, scene: RenderScene, horizon: int) -> None:
    """A "time step" colour bar, and a utility one where the utility is not uniform."""
    from matplotlib.cm import ScalarMappable  # optional extra (matplotlib)
    from matplotlib.colors import Normalize
    from matplotlib.ticker import MaxNLocator

    bar = fig.colorbar(ScalarMappable(Normalize(0, max(1, horizon - 1)), _cmap(PLASMA)), ax=axes,
                       shrink=0.7, pad=0.02, fraction=0.03)
    bar.set_label("time step")
    bar.locator = MaxNLocator(integer=True)
    bar.update_ticks()
    if not scene.uniform:
        lo, hi = (x / scene.utility_unit for x in scene.utility_range())
        ubar = fig.colorbar(ScalarMappable(Normalize(lo, hi if hi > lo else lo + 1), _cmap(scene.utility_table)),
                            ax=axes, location="bottom", shrink=0.4, pad=0.06, fraction=0.035, aspect=40)
        ubar.set_label(UTILITY_LABEL)


def _render_image(scene: RenderScene, path: str, dpi: int) -> None:
    plt = _pyplot()
    if scene.dim == 2:
        fig, ax = plt.subplots(figsize=(7.8, 6))
        _draw_2d(ax, scene)
        names = ("x1", "x2") if scene.note else ("x", "y")
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        axes = [ax]
    else:
        fig = plt.figure(figsize=(13.5, 6.2))
        axes = [fig.add_subplot(1, 2, i + 1, projection="3d") for i in range(len(VIEWS))]
        for ax, view in zip(axes, VIEWS):
            _draw_3d(ax, scene, view)
        fig.subplots_adjust(left=0.0, right=0.97, bottom=0.03 if scene.uniform else 0.1, top=0.93, wspace=0.02)
    _colourbars(plt, fig, axes, scene, scene.horizon)
    title = f"{scene.title} ({scene.note})" if scene.note else scene.title
    if title:
        fig.suptitle(textwrap.fill(title, 90 if scene.dim == 2 else 160), fontsize=10)
    _save(plt, fig, path, dpi=dpi)


def _segments(scene: RenderScene):
    """Path segments (K, 2, d) and their colours (K, 3): the time colour of the segment's middle."""
    P, C = scene.paths, scene.time_colours()
    if scene.horizon < 2:
        return np.zeros((0, 2, scene.dim)), np.zeros((0, 3))
    segs = np.stack([P[:, :-1], P[:, 1:]], axis=2).reshape(-1, 2, scene.dim)
    cols = (0.5 * (C[:, :-1] + C[:, 1:])).reshape(-1, 3)
    return segs, cols


def _draw_2d(ax, scene: RenderScene) -> None:
    from matplotlib.collections import LineCollection  # optional extra (matplotlib)

    step = max(1, len(scene.samples) // _MAX_DRAWN)
    S = scene.samples[::step]
    ax.scatter(S[:, 0], S[:, 1], c=scene.sample_colours()[::step], s=6, alpha=0.6, linewidths=0, zorder=1)
    segs, cols = _segments(scene)
    ax.add_collection(LineCollection(segs, colors="black", linewidths=3.2, alpha=0.35, zorder=2))
    ax.add_collection(LineCollection(segs, colors=cols, linewidths=1.8, zorder=3))
    starts = scene.paths[:, 0]
    ax.scatter(starts[:, 0], starts[:, 1], s=40, facecolors="white", edgecolors="black", linewidths=1.2, zorder=4)
    for kind, ring in scene.outlines:
        closed = np.vstack([ring, ring[:1]])
        if kind == "geofence":
            ax.plot(closed[:, 0], closed[:, 1], "--", color="tab:blue", linewidth=1.2, zorder=2)
        else:
            ax.fill(ring[:, 0], ring[:, 1], facecolor="tab:red", alpha=0.25, edgecolor="tab:red", hatch="//",
                    zorder=2)
    lo, hi = scene.bounds()
    pad = 0.03 * scene.extent
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")


def view_frame(elev: float, azim: float, up: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """matplotlib's view axes (right, screen up, towards the viewer) in data coordinates of a 3-D view
    with equal axes (as ``Axes3D.get_proj`` computes them)."""
    e, a = np.radians(elev), np.radians(azim)
    vertical = "xyz".index(up)
    w = np.roll([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], vertical - 2)
    V = np.zeros(3)
    V[vertical] = 1.0
    u = np.cross(V, w)
    u /= np.linalg.norm(u)
    return u, np.cross(w, u), w


def _ribbons(segs: np.ndarray, towards: np.ndarray, fallback: np.ndarray, width: float) -> np.ndarray:
    """(2K, 3, 3) triangles of flat ribbons of ``width`` along segments (K, 2, 3), facing the viewer."""
    d = segs[:, 1] - segs[:, 0]
    s = np.cross(d, towards)
    n = np.linalg.norm(s, axis=1, keepdims=True)
    s = np.where(n > 1e-12 * (1 + np.linalg.norm(d, axis=1, keepdims=True)), s / np.maximum(n, 1e-300), fallback)
    s *= width / 2
    a, b = segs[:, 0], segs[:, 1]
    return np.stack([np.stack([a - s, a + s, b + s], axis=1), np.stack([a - s, b + s, b - s], axis=1)],
                    axis=1).reshape(-1, 3, 3)


def _draw_3d(ax, scene: RenderScene, view, max_faces: int = _MAX_FACES, labels: bool = True) -> None:
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection  # optional extra (matplotlib)

    elev, azim, up = view
    u, v, w = view_frame(elev, azim, up)
    light = w + 0.35 * v - 0.25 * u
    light /= np.linalg.norm(light)
    lo, hi = scene.bounds()
    centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-12 * (1 + float(np.max(np.abs(lo)))))
    ax.computed_zorder = False  # the order below; the mesh and the path ribbons are depth-sorted together
    segs, cols = _segments(scene)
    if scene.mesh is not None:
        if len(scene.mesh[1]) <= max_faces:
            (V, F), FC = scene.mesh, scene.face_colours()
        else:
            V, F, C = decimate(*scene.mesh, max_faces, scene.vertex_colours())
            FC = C[F].mean(axis=1)
        shade = lambert(face_normals(V, F), light)
        tris = [V[F]]
        colours = [np.clip(FC * shade[:, None], 0, 1)]
        if len(segs):
            tris.append(_ribbons(segs, w, u, _RIBBON * 2 * half))
            colours.append(np.repeat(cols, 2, axis=0))
        fc = np.vstack(colours)
        ax.add_collection3d(Poly3DCollection(np.vstack(tris), facecolors=fc, edgecolors=fc, linewidths=0.2,
                                             zorder=1))
        if len(segs):  # the paths faintly through the mesh, where it hides them
            ax.add_collection3d(Line3DCollection(segs, colors=cols, linewidths=0.7, alpha=0.25, zorder=2))
    else:
        step = max(1, len(scene.samples) // _MAX_DRAWN)
        S = scene.samples[::step]
        ax.scatter(S[:, 0], S[:, 1], S[:, 2], c=scene.sample_colours()[::step], s=4, alpha=0.5, linewidths=0,
                   zorder=1, depthshade=False)
        if len(segs):
            ax.add_collection3d(Line3DCollection(segs, colors=cols, linewidths=1.6, zorder=2))
    fr = scene.frusta()
    if len(fr):
        ax.add_collection3d(Line3DCollection(fr, colors=[FRUSTUM_COLOUR], linewidths=0.5, alpha=0.75, zorder=3))
    starts = scene.paths[:, 0]
    ax.scatter(starts[:, 0], starts[:, 1], starts[:, 2], s=30, facecolors="white", edgecolors="black",
               linewidths=1.0, zorder=4, depthshade=False)
    for k, setter in enumerate((ax.set_xlim, ax.set_ylim, ax.set_zlim)):
        setter(centre[k] - half, centre[k] + half)
    ax.view_init(elev=elev, azim=azim, vertical_axis=up)
    ax.set_box_aspect((1, 1, 1))
    if labels:
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
    else:
        ax.set_xticklabels([])
        ax.set_yticklabels([])
        ax.set_zticklabels([])
