"""What a picture of a plan shows, whatever the file format: the domain, its utility, the paths by time.

:class:`RenderScene` is drawn by :mod:`emmd_cli.drawing.render` (PNG, PDF, SVG, JPG through matplotlib) and
:mod:`emmd_cli.drawing.render_web` (an offline interactive HTML page, a GLB scene):

- the mesh (vertices and faces, decimated for the matplotlib views only) coloured by the utility
  interpolated from the samples to its faces, or a neutral grey where the utility is uniform;
  without a mesh, the samples coloured by their weights;
- every agent's path coloured by the time step (the ``plasma`` colour map), its start marked;
- camera frusta (drone, panda: the camera path) along about 25 poses per agent.

Colour maps are tables here (sampled from matplotlib's ``viridis`` and ``plasma``), so the HTML and
GLB outputs need no matplotlib. :func:`load_scene` builds a scene from the files of ``emmd render``:
a trajectory CSV/NPZ and the INPUT (or the NPZ's stored samples and input). Lengths in domain units.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from emmd_cli.domains.load import bundled_meshes
from emmd_cli.domains.surface import MESH_SUFFIXES
from emmd_cli.errors import InputError
from emmd_cli.exchange.readers import load_trajectory
from emmd_cli.geometry.lie import matrix_from_quat
from emmd_cli.geometry.sensor import DEFAULT_HALF_FOV
from emmd_cli.pipelines.types import PlanRequest
from emmd_cli.sampling import build_samples
from emmd_cli.trajectory import Trajectory

# 17 evenly spaced entries of matplotlib's colour maps (0..255), interpolated linearly
VIRIDIS = np.array([(68, 1, 84), (72, 24, 106), (71, 45, 123), (66, 64, 134), (59, 82, 139), (51, 99, 141),
                    (44, 114, 142), (38, 130, 142), (33, 145, 140), (31, 160, 136), (40, 174, 128), (63, 188, 115),
                    (94, 201, 98), (132, 212, 75), (173, 220, 48), (216, 226, 25), (253, 231, 37)]) / 255.0
PLASMA = np.array([(13, 8, 135), (49, 5, 151), (76, 2, 161), (102, 0, 167), (126, 3, 168), (149, 17, 161),
                   (170, 35, 149), (188, 53, 135), (204, 71, 120), (218, 90, 106), (230, 108, 92), (240, 128, 78),
                   (248, 149, 64), (253, 172, 51), (253, 197, 39), (248, 223, 37), (240, 249, 33)]) / 255.0
MESH_GREY = (0.72, 0.75, 0.80)  # the mesh where the utility is uniform
FRUSTUM_COLOUR = (0.12, 0.12, 0.14)
UTILITY_LABEL = "utility (sample weight / mean)"
FRUSTA_PER_AGENT = 25
UNIFORM_SPREAD = 1e-6  # utility spread (relative to its largest value) below which it is uniform


def colormap(table: np.ndarray, t) -> np.ndarray:
    """RGB in 0..1 of values ``t`` in [0, 1] (clipped) on a colour-map table; shape ``t.shape + (3,)``."""
    t = np.clip(np.nan_to_num(np.asarray(t, dtype=float)), 0.0, 1.0)
    x = t * (len(table) - 1)
    i = np.minimum(x.astype(int), len(table) - 2)
    f = (x - i)[..., None]
    return table[i] * (1 - f) + table[i + 1] * f


# the mesh's utility colours: viridis without its darkest fifth, a quarter white, so the shading shows
MESH_UTILITY = 0.75 * colormap(VIRIDIS, np.linspace(0.2, 1.0, 17)) + 0.25


def css_gradient(table: np.ndarray, direction: str = "to right") -> str:
    """A CSS ``linear-gradient`` of a colour map (legends of the HTML page)."""
    stops = ", ".join(f"rgb({r:.0f},{g:.0f},{b:.0f}) {100 * k / (len(table) - 1):.0f}%"
                      for k, (r, g, b) in enumerate(255 * table))
    return f"linear-gradient({direction}, {stops})"


@dataclass(frozen=True)
class RenderScene:
    """A plan to draw. paths: (A, T, d) positions, d = 2 or 3 (boxes of more dimensions: their first two);
    quats: (A, T, 4) camera quaternions (drone, panda) or None; samples (M, d) and weights (M,): the
    domain's samples; mesh: (vertices (n, 3), faces (m, 3)) or None; face_utility: (m,) the utility on
    the faces (interpolated from the samples' weights); frustum_size: depth of a camera frustum."""

    kind: str
    paths: np.ndarray
    samples: np.ndarray
    weights: np.ndarray
    quats: np.ndarray | None = None
    mesh: tuple[np.ndarray, np.ndarray] | None = None
    face_utility: np.ndarray | None = None
    frustum_size: float = 0.0
    title: str = ""
    note: str = ""  # e.g. "first two of 5 coordinates"
    notes: list[str] = field(default_factory=list)  # what loading noticed, for stderr
    outlines: list = field(default_factory=list)    # (kind, (n, 2) ring): keep-out zones and the fence, x-y

    @property
    def dim(self) -> int:
        return int(self.paths.shape[-1])

    agents = property(lambda self: int(self.paths.shape[0]), doc="Paths drawn (one per agent).")
    horizon = property(lambda self: int(self.paths.shape[1]), doc="Time steps of each path.")

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corner of everything drawn."""
        parts = [self.paths.reshape(-1, self.dim)]
        parts.append(self.mesh[0][:, :self.dim] if self.mesh is not None else self.samples)
        pts = np.vstack([p for p in parts if len(p)])
        return pts.min(axis=0), pts.max(axis=0)

    @property
    def extent(self) -> float:
        lo, hi = self.bounds()
        ext = float(np.max(hi - lo))
        return ext if ext > 0 and np.isfinite(ext) else 1.0

    def _utility(self) -> np.ndarray:
        return self.face_utility if self.mesh is not None and self.face_utility is not None else self.weights

    @property
    def uniform(self) -> bool:
        """The utility is the same everywhere (the mesh is drawn grey, no utility legend)."""
        u = self._utility()
        if len(u) == 0:
            return True
        top = float(np.max(np.abs(u)))
        return top == 0 or float(np.ptp(u)) <= UNIFORM_SPREAD * top

    def utility_range(self) -> tuple[float, float]:
        u = self._utility()
        return (float(np.min(u)), float(np.max(u))) if len(u) else (0.0, 1.0)

    @property
    def utility_table(self) -> np.ndarray:
        """The colour map of the utility: :data:`MESH_UTILITY` on a mesh, else :data:`VIRIDIS`."""
        return MESH_UTILITY if self.mesh is not None else VIRIDIS

    @property
    def utility_unit(self) -> float:
        """The mean sample weight: legends show the utility relative to it (1 = average)."""
        m = float(np.mean(self.weights)) if len(self.weights) else 0.0
        return m if m > 0 and np.isfinite(m) else 1.0

    def _scaled(self, values: np.ndarray) -> np.ndarray:
        lo, hi = self.utility_range()
        return (values - lo) / (hi - lo) if hi > lo else np.full(len(values), 0.5)

    def sample_colours(self) -> np.ndarray:
        """(M, 3) RGB of the samples by weight."""
        return colormap(VIRIDIS, self._scaled(self.weights))

    def face_colours(self) -> np.ndarray:
        """(m, 3) RGB of the mesh faces: the utility, or grey where it is uniform."""
        if self.uniform or self.face_utility is None:
            return np.tile(MESH_GREY, (len(self.mesh[1]), 1))
        return colormap(MESH_UTILITY, self._scaled(self.face_utility))

    def vertex_colours(self) -> np.ndarray:
        """(n, 3) RGB of the mesh vertices: the area-weighted mean utility of the faces around each."""
        v, f = self.mesh
        if self.uniform or self.face_utility is None:
            return np.tile(MESH_GREY, (len(v), 1))
        area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1) + 1e-300
        num = np.bincount(f.reshape(-1), np.repeat(area * self.face_utility, 3), minlength=len(v))
        den = np.bincount(f.reshape(-1), np.repeat(area, 3), minlength=len(v))
        util = np.divide(num, den, out=np.full(len(v), float(np.mean(self.face_utility))), where=den > 0)
        return colormap(MESH_UTILITY, self._scaled(util))

    def time_colours(self) -> np.ndarray:
        """(A, T, 3) RGB of the waypoints by time step."""
        t = np.arange(self.horizon) / max(1, self.horizon - 1)
        return np.broadcast_to(colormap(PLASMA, t), (self.agents, self.horizon, 3))

    def frusta(self, count: int = FRUSTA_PER_AGENT) -> np.ndarray:
        """(K, 2, 3) line segments of camera frusta (pyramids along the body z axis) at about ``count``
        poses per agent; empty for point robots."""
        if self.quats is None or self.dim != 3:
            return np.zeros((0, 2, 3))
        size = self.frustum_size if self.frustum_size > 0 else 0.05 * self.extent
        r = size * np.tan(DEFAULT_HALF_FOV)
        corners = np.array([[r, r, size], [-r, r, size], [-r, -r, size], [r, -r, size]])
        segs = []
        for P, Q in zip(self.paths, self.quats):
            for t in range(0, len(P), max(1, len(P) // count)):
                c = P[t] + corners @ matrix_from_quat(Q[t]).T
                for k in range(4):
                    segs.append((P[t], c[k]))
                    segs.append((c[k], c[(k + 1) % 4]))
        return np.array(segs, dtype=float).reshape(-1, 2, 3)


def face_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Unit face normals (zero for degenerate faces)."""
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)


def lambert(normals: np.ndarray, light: np.ndarray, ambient: float = 0.3) -> np.ndarray:
    """Two-sided Lambert shading factors in [ambient, 1] of unit normals under a unit light direction."""
    return ambient + (1 - ambient) * np.abs(normals @ light)


def decimate(v: np.ndarray, f: np.ndarray, max_faces: int, values: np.ndarray | None = None):
    """``(vertices, faces, values)`` with at most ``max_faces`` faces by vertex clustering on a grid (the
    finest grid that fits), so a decimated surface stays closed where the mesh was; ``values`` (n, ...)
    per vertex are averaged over each cluster. The mesh itself when it is small enough."""
    if len(f) <= max_faces:
        return v, f, values
    lo = v.min(axis=0)
    ext = float(np.max(v.max(axis=0) - lo)) or 1.0
    best = None
    lo_res, hi_res = 2, 4096
    while lo_res <= hi_res:  # the number of faces grows with the resolution: bisect
        res = (lo_res + hi_res) // 2
        key = np.floor((v - lo) / ext * res).astype(np.int64)
        _, inverse = np.unique(key, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        g = inverse[f]
        keep = (g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 0] != g[:, 2])
        g = np.unique(g[keep], axis=0)
        if len(g) <= max_faces:
            best = (inverse, g)
            lo_res = res + 1
        else:
            hi_res = res - 1
    if best is None:
        return v, f[:: max(1, len(f) // max_faces)], values
    inverse, g = best
    counts = np.bincount(inverse)[:, None]

    def mean(X):
        X2 = X.reshape(len(X), -1)
        return (np.stack([np.bincount(inverse, weights=X2[:, k]) for k in range(X2.shape[1])], axis=1)
                / counts).reshape((-1,) + X.shape[1:])

    return mean(v), g, None if values is None else mean(np.asarray(values, dtype=float))


def face_utility(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray, weights: np.ndarray,
                 k: int = 6) -> np.ndarray:
    """The samples' weights carried to the mesh faces: inverse-distance average of the k samples nearest
    each face's centre (the centre lies on the face, so coarse meshes get their own faces' samples)."""
    centres = vertices[faces].mean(axis=1)
    k = min(k, len(points))
    dist, idx = cKDTree(points).query(centres, k=k)
    dist, idx = dist.reshape(len(centres), k), idx.reshape(len(centres), k)
    w = 1.0 / np.maximum(dist, 1e-12 * (1 + dist.max()))
    return np.sum(w * weights[idx], axis=1) / np.sum(w, axis=1)


def build_scene(samples: np.ndarray, weights: np.ndarray, traj: Trajectory, title: str = "",
                mesh: tuple[np.ndarray, np.ndarray] | None = None, frustum_size: float | None = None,
                surface: np.ndarray | None = None, notes: list[str] | None = None) -> RenderScene:
    """A scene of a trajectory over samples (the planner's targets) and weights; ``surface``: the
    points the samples came from before the stand-off (the utility is carried from them to ``mesh``)."""
    samples = np.asarray(samples, dtype=float)
    weights = np.asarray(weights, dtype=float).reshape(-1)
    paths = traj.positions
    d = paths.shape[-1]
    if samples.ndim != 2 or len(weights) != len(samples):
        raise InputError(f"samples {samples.shape} and weights {weights.shape} do not match")
    if len(samples) and samples.shape[1] != d:
        raise InputError(f"the trajectory is {d}-D but the samples are {samples.shape[1]}-D: "
                         "is INPUT the domain the plan was made on?")
    if mesh is not None and d != 3:
        mesh = None
    note = ""
    if d > 3:  # a box of more than three dimensions: its first two coordinates
        note = f"first two of {d} coordinates"
        paths, samples = paths[..., :2], samples[:, :2]
    util = None
    if mesh is not None:
        v, f = np.asarray(mesh[0], dtype=float), np.asarray(mesh[1], dtype=np.int64)
        mesh = (v, f)
        src = surface if surface is not None and len(surface) == len(samples) else samples
        util = face_utility(v, f, src, weights) if len(src) else np.zeros(len(f))
    if frustum_size is None or not np.isfinite(frustum_size) or frustum_size <= 0:
        frustum_size = 0.0
    return RenderScene(kind=traj.kind, paths=np.asarray(paths, dtype=float), samples=samples, weights=weights,
                       quats=traj.quaternions, mesh=mesh, face_utility=util, frustum_size=float(frustum_size),
                       title=title, note=note, notes=list(notes or []))


# ---------------------------------------------------------------------------------- emmd render's inputs


def _stored(path: str) -> dict | None:
    """What a trajectory NPZ stores beside the trajectory (samples, weights, normals, config, metrics)."""
    if path == "-" or Path(path).suffix.lower() != ".npz":
        return None
    try:
        z = np.load(path, allow_pickle=False)
        out = {}
        for key in ("samples", "weights", "normals"):
            if key in z.files:
                out[key] = np.asarray(z[key], dtype=float)
        for key in ("config_json", "metrics_json"):
            if key in z.files:
                try:  # only titles and the mesh's name come from them: a bad entry is ignored
                    value = json.loads(str(z[key]))
                except ValueError:
                    value = None
                out[key[:-5]] = value if isinstance(value, dict) else {}
    except Exception as err:  # a corrupt archive
        raise InputError(f"{path}: cannot read the stored samples ({type(err).__name__}: {err})") from None
    S = out.get("samples")
    if S is None or S.ndim != 2 or len(S) == 0 or "weights" not in out or out["weights"].shape != (len(S),):
        return {k: v for k, v in out.items() if k in ("config", "metrics")} or None
    if not (np.all(np.isfinite(S)) and np.all(np.isfinite(out["weights"]))):
        raise InputError(f"{path}: the stored samples or weights have NaN or infinite values")
    N = out.get("normals")
    if N is not None and N.shape != S.shape:
        out.pop("normals")
    return out


def _stored_mesh_input(config: dict | None) -> str | None:
    """The plan's INPUT from an NPZ's config when it is a mesh this machine has: the file, or a bundled
    mesh of the same name."""
    name = (config or {}).get("input")
    if not isinstance(name, str) or not name:
        return None
    p = Path(name)
    if p.suffix.lower() not in MESH_SUFFIXES:
        return None
    if p.is_file():
        return name
    bundled = bundled_meshes()
    return str(bundled[p.stem.lower()]) if p.stem.lower() in bundled else None


def _lines_up(mesh: tuple[np.ndarray, np.ndarray], points: np.ndarray, margin: float) -> bool:
    """Most points lie within the mesh's bounding box grown by ``margin``."""
    v = mesh[0]
    lo, hi = v.min(axis=0) - margin, v.max(axis=0) + margin
    inside = np.all((points >= lo) & (points <= hi), axis=1)
    return bool(np.mean(inside) >= 0.5)


def load_scene(trajectory: str, input: str | None = None, spec: str | None = None,
               title: str | None = None, georef=None) -> RenderScene:
    """The scene of ``emmd render``: the trajectory file, and the domain from INPUT (or the spec's
    domain), else from the NPZ's stored samples and weights (and the mesh of its stored input when that
    is a bundled mesh or an existing file). An NPZ's samples and weights are what the plan used, so they
    are kept even when INPUT gives the mesh."""
    if trajectory == "-" and input == "-":
        raise InputError("the trajectory and INPUT cannot both come from stdin")
    traj, _ = load_trajectory(trajectory, georef)
    stored = _stored(trajectory) or {}
    config, metrics = stored.get("config") or {}, stored.get("metrics") or {}
    notes: list[str] = []
    mesh = surface = None
    source = input or (spec and "spec") or config.get("input") or trajectory
    standoff = config.get("standoff") if isinstance(config.get("standoff"), (int, float)) else None
    if input is not None or spec is not None:
        if "samples" in stored:  # only the mesh is needed: no stand-off (it may want normals), few samples
            ss = build_samples(PlanRequest(input=input, spec=spec, samples=200, standoff=0.0, robot=traj.kind))
        else:
            ss = build_samples(PlanRequest(input=input, spec=spec, robot=traj.kind))
            samples, weights, surface, standoff = ss.targets, ss.weights, ss.domain.surface, ss.standoff
        mesh, source = ss.domain.mesh, ss.domain.source
        if ss.domain.dim != traj.positions.shape[-1]:
            raise InputError(f"the trajectory is {traj.positions.shape[-1]}-D but {source} is {ss.domain.dim}-D: "
                             "is INPUT the domain the plan was made on?")
        from_config = False
    elif "samples" in stored:
        name = _stored_mesh_input(config)
        if name is not None:
            ss = build_samples(PlanRequest(input=name, samples=200, standoff=0.0, robot=traj.kind))
            mesh = ss.domain.mesh
        from_config = True
    else:
        raise InputError(f"{trajectory} holds no samples: give INPUT (the mesh, sample file or bundled mesh the "
                         "plan was made on) or --spec")
    if "samples" in stored:
        samples, weights = stored["samples"], stored["weights"]
        N = stored.get("normals")
        surface = samples - standoff * N if N is not None and standoff else samples
        if mesh is not None and surface.shape[1] == 3:
            margin = 0.05 * float(np.max(np.ptp(mesh[0], axis=0)))
            if not _lines_up(mesh, surface, margin):
                if from_config:
                    notes.append(f"note: the mesh of {config.get('input')} does not line up with the samples "
                                 f"stored in {trajectory} (placed by a spec's robot.object_pose? pass that "
                                 "spec with --spec); drawing the samples only")
                    mesh = None
                else:
                    notes.append(f"note: {source} does not line up with the samples stored in {trajectory}: "
                                 "is it the input the plan was made on?")
    if title is None:
        title = f"{Path(str(source)).name}: {traj.kind}, {traj.agents}x{traj.horizon} steps"
        if isinstance(metrics.get("mmd2"), (int, float)):
            title += f", MMD^2={metrics['mmd2']:.4g}"
        if isinstance(metrics.get("coverage"), (int, float)):
            title += f", coverage={metrics['coverage']:.0%}"
    frustum = 0.5 * standoff if standoff else None
    return build_scene(samples, weights, traj, title, mesh=mesh, frustum_size=frustum, surface=surface, notes=notes)
