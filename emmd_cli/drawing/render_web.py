"""Plans as an interactive HTML page and as a GLB scene (``emmd render out.html|out.glb``).

- **HTML**: one self-contained file that needs no network and no WebGL: the scene's data as JSON in
  ``<script type="application/json" id="emmd-data">`` (keys ``mesh`` with ``vertices``, ``faces``,
  ``colors`` (per vertex) and ``face_colors``, or null; ``samples`` (without a mesh); ``path`` with
  ``agents``, ``steps``, ``points`` (A, T, 3) and ``colors`` (0..255); ``frusta`` (K, 2, 3); ``legend``) and a small inline script that draws it on a ``<canvas>`` with its own
  z-buffer: flat Lambert shading from the face normals (a light at the viewer), the path by time
  (drawn faintly where the mesh hides it), camera frusta; drag to rotate, shift-drag (or right-drag)
  to pan, the wheel to zoom, double-click to reset, ``U`` to switch the vertical axis between z and y.
  Meshes of more than :data:`HTML_MAX_FACES` faces are decimated (``mesh.decimated_from``).
  trimesh's own viewer (``trimesh.viewer.notebook.scene_to_html``) also works offline (it inlines
  three.js, about 0.7 MB) but needs WebGL, which headless and GPU-less browsers may refuse.
- **GLB**: a trimesh scene: ``mesh`` (vertex colours: the utility, or grey), ``path`` (a tube along
  every agent's path, vertex colours by time; a viewer shows it at any zoom), ``path_line`` (the
  waypoints as line geometry), ``frusta`` (line geometry), and ``samples`` (a point cloud, only
  without a mesh). 2-D domains lie in the plane z = 0.

Colours are the scene's (:mod:`emmd_cli.drawing.scene`); files are written atomically.
"""

from __future__ import annotations

import html
import json

import numpy as np
import trimesh

from emmd_cli.io import atomic_write
from emmd_cli.drawing.scene import FRUSTUM_COLOUR, PLASMA, UTILITY_LABEL, RenderScene, css_gradient, decimate

HTML_MAX_FACES = 200_000   # beyond: decimated (the page redraws the whole mesh on every move)
HTML_MAX_SAMPLES = 20_000  # samples drawn as dots without a mesh (evenly thinned beyond)
_TUBE_SIDES = 8
_TUBE_RADIUS = 0.004  # share of the scene's extent


def _xyz(points: np.ndarray) -> np.ndarray:
    """3-D coordinates of 2-D or 3-D points (2-D: z = 0)."""
    points = np.asarray(points, dtype=float)
    if points.shape[-1] == 3:
        return points
    return np.concatenate([points, np.zeros(points.shape[:-1] + (1,))], axis=-1)


def _rounded(a: np.ndarray, extent: float) -> list:
    """Coordinates rounded to about 1e-6 of the extent (smaller files), as nested lists."""
    decimals = int(np.clip(6 - np.floor(np.log10(extent)), 0, 15)) if extent > 0 and np.isfinite(extent) else 6
    return np.round(np.asarray(a, dtype=float), decimals).tolist()


def _rgb255(c: np.ndarray) -> list:
    return np.clip(np.rint(255 * np.asarray(c, dtype=float)), 0, 255).astype(int).tolist()


def scene_data(scene: RenderScene) -> dict:
    """The JSON the HTML page draws."""
    ext = scene.extent
    lo, hi = scene.bounds()
    lo, hi = _xyz(lo), _xyz(hi)
    mesh = samples = None
    if scene.mesh is not None:
        V, F, C = decimate(*scene.mesh, HTML_MAX_FACES, scene.vertex_colours())
        mesh = {"vertices": _rounded(V, ext), "faces": np.asarray(F, dtype=int).tolist(), "colors": _rgb255(C)}
        if len(F) == len(scene.mesh[1]):
            mesh["face_colors"] = _rgb255(scene.face_colours())
        else:
            mesh["decimated_from"] = {"vertices": len(scene.mesh[0]), "faces": len(scene.mesh[1])}
    else:
        step = max(1, -(-len(scene.samples) // HTML_MAX_SAMPLES))
        samples = {"points": _rounded(_xyz(scene.samples[::step]), ext),
                   "colors": _rgb255(scene.sample_colours()[::step]), "of": len(scene.samples)}
    u_lo, u_hi = scene.utility_range()
    return {
        "format": "emmd-render", "version": 1, "title": scene.title, "note": scene.note, "kind": scene.kind,
        "dim": scene.dim, "bounds": [_rounded(lo, ext), _rounded(hi, ext)],
        "mesh": mesh, "samples": samples,
        "path": {"agents": scene.agents, "steps": scene.horizon, "points": _rounded(_xyz(scene.paths), ext),
                 "colors": _rgb255(scene.time_colours())},
        "frusta": _rounded(scene.frusta(), ext), "frustum_color": _rgb255(FRUSTUM_COLOUR),
        "legend": {"time": {"from": 0, "to": scene.horizon - 1, "gradient": css_gradient(PLASMA)},
                   "utility": None if scene.uniform else {
                       "from": u_lo / scene.utility_unit, "to": u_hi / scene.utility_unit, "label": UTILITY_LABEL,
                       "gradient": css_gradient(scene.utility_table)}},
    }


def html_page(scene: RenderScene) -> str:
    """The self-contained page (no external scripts, styles or fonts)."""
    data = json.dumps(scene_data(scene), separators=(",", ":"), allow_nan=False)
    data = data.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")  # inert inside <script>
    title = html.escape(scene.title or "emmd plan")
    return _PAGE.replace("@TITLE@", title).replace("@DATA@", data).replace("@SCRIPT@", _SCRIPT)


def write_html(scene: RenderScene, path: str) -> None:
    text = html_page(scene).encode("utf-8")
    atomic_write(path, lambda fh: fh.write(text))


def _frames(tangents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parallel-transported normals and binormals (T, 3) along unit tangents (T, 3)."""
    T = len(tangents)
    n = np.zeros((T, 3))
    t0 = tangents[0]
    seed = np.eye(3)[int(np.argmin(np.abs(t0)))]
    n[0] = np.cross(t0, seed)
    n[0] /= np.linalg.norm(n[0])
    for i in range(1, T):
        m = n[i - 1] - np.dot(n[i - 1], tangents[i]) * tangents[i]
        norm = np.linalg.norm(m)
        n[i] = m / norm if norm > 1e-9 else n[i - 1]
    return n, np.cross(tangents, n)


def path_tube(points: np.ndarray, colours: np.ndarray, radius: float, sides: int = _TUBE_SIDES) -> trimesh.Trimesh:
    """A tube of ``radius`` along a polyline (T, 3) with per-vertex colours (T, 3) in 0..1; a small sphere
    for a path that never moves."""
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-9 * radius])
    P, C = points[keep], colours[keep]
    if len(P) < 2:
        ball = trimesh.creation.icosphere(subdivisions=1, radius=2 * radius)
        ball.apply_translation(points[0])
        ball.visual.vertex_colors = np.tile(np.append(_rgb255(colours[0]), 255), (len(ball.vertices), 1))
        return ball
    d = np.diff(P, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tangents = np.vstack([d[:1], d[:-1] + d[1:], d[-1:]])
    tangents /= np.maximum(np.linalg.norm(tangents, axis=1, keepdims=True), 1e-300)
    bad = np.linalg.norm(tangents, axis=1) < 0.5  # a full reversal: use the incoming direction
    tangents[bad] = np.vstack([d[:1], d])[bad]
    n, b = _frames(tangents)
    ang = 2 * np.pi * np.arange(sides) / sides
    ring = np.cos(ang)[None, :, None] * n[:, None] + np.sin(ang)[None, :, None] * b[:, None]
    verts = (P[:, None] + radius * ring).reshape(-1, 3)
    i = np.arange(len(P) - 1)[:, None] * sides
    j = np.arange(sides)[None, :]
    a, bb = i + j, i + (j + 1) % sides
    faces = np.stack([np.stack([a, bb, bb + sides], -1), np.stack([a, bb + sides, a + sides], -1)], axis=2)
    rgba = np.hstack([np.repeat(_rgb255(C), sides, axis=0), np.full((len(verts), 1), 255)]).astype(np.uint8)
    return trimesh.Trimesh(verts, faces.reshape(-1, 3), vertex_colors=rgba, process=False)


def glb_bytes(scene: RenderScene) -> bytes:
    """The scene as binary glTF (see the module's docstring for its geometry)."""
    out = trimesh.Scene()
    if scene.mesh is not None:
        rgba = np.hstack([np.asarray(_rgb255(scene.vertex_colours())), np.full((len(scene.mesh[0]), 1), 255)])
        out.add_geometry(trimesh.Trimesh(scene.mesh[0], scene.mesh[1], vertex_colors=rgba.astype(np.uint8),
                                         process=False), geom_name="mesh")
    elif len(scene.samples):
        rgba = np.hstack([np.asarray(_rgb255(scene.sample_colours())), np.full((len(scene.samples), 1), 255)])
        out.add_geometry(trimesh.PointCloud(_xyz(scene.samples), colors=rgba.astype(np.uint8)), geom_name="samples")
    paths, colours = _xyz(scene.paths), scene.time_colours()
    radius = _TUBE_RADIUS * scene.extent
    tubes = [path_tube(P, C, radius) for P, C in zip(paths, colours)]
    out.add_geometry(trimesh.util.concatenate(tubes) if len(tubes) > 1 else tubes[0], geom_name="path")
    if scene.horizon > 1:
        out.add_geometry(trimesh.load_path(np.stack([paths[:, :-1], paths[:, 1:]], axis=2).reshape(-1, 2, 3)),
                         geom_name="path_line")
    fr = scene.frusta()
    if len(fr):
        out.add_geometry(trimesh.load_path(fr), geom_name="frusta")
    return out.export(file_type="glb")


def write_glb(scene: RenderScene, path: str) -> None:
    data = glb_bytes(scene)
    atomic_write(path, lambda fh: fh.write(data))


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="emmd render">
<title>@TITLE@</title>
<style>
html, body { margin: 0; height: 100%; overflow: hidden; background: #ffffff;
  font: 13px/1.35 system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; color: #222; }
#view { display: block; width: 100vw; height: 100vh; cursor: grab; touch-action: none; }
#view:active { cursor: grabbing; }
.panel { position: absolute; background: rgba(255,255,255,0.85); border-radius: 4px; padding: 6px 8px; }
#head { left: 8px; top: 8px; max-width: 70vw; }
#head b { font-size: 14px; }
#help { left: 8px; bottom: 8px; color: #555; font-size: 12px; }
#legend { right: 8px; bottom: 8px; width: 200px; }
.bar { height: 10px; border-radius: 2px; margin: 2px 0; }
.ends { display: flex; justify-content: space-between; font-size: 11px; color: #444; }
#tools { right: 8px; top: 8px; }
button { font: inherit; font-size: 12px; margin-left: 4px; padding: 2px 8px; border: 1px solid #bbb;
  border-radius: 3px; background: #f6f6f6; cursor: pointer; }
</style>
</head>
<body>
<canvas id="view"></canvas>
<div id="head" class="panel"><b id="title"></b><div id="sub"></div></div>
<div id="tools" class="panel"><button id="up">y up</button><button id="reset">reset</button></div>
<div id="legend" class="panel"></div>
<div id="help" class="panel">drag: rotate &middot; shift-drag: pan &middot; wheel: zoom &middot;
double-click: reset &middot; U: vertical axis</div>
<script type="application/json" id="emmd-data">@DATA@</script>
<script>
@SCRIPT@
</script>
</body>
</html>
"""

_SCRIPT = r"""
"use strict";
(function () {
  const D = JSON.parse(document.getElementById("emmd-data").textContent);
  const canvas = document.getElementById("view");
  const ctx = canvas.getContext("2d");
  const flat = (a) => Float64Array.from(a.flat(Infinity));
  const lo = D.bounds[0], hi = D.bounds[1];
  const centre = [0, 1, 2].map((k) => (lo[k] + hi[k]) / 2);
  const radius = Math.max(1e-300, 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
  const mesh = D.mesh ? { v: flat(D.mesh.vertices), f: Uint32Array.from(D.mesh.faces.flat()),
                          c: flat(D.mesh.colors), fc: D.mesh.face_colors ? flat(D.mesh.face_colors) : null } : null;
  const samples = D.samples ? { p: flat(D.samples.points), c: flat(D.samples.colors) } : null;
  const path = { p: flat(D.path.points), c: flat(D.path.colors), A: D.path.agents, T: D.path.steps };
  const frusta = flat(D.frusta);
  const fcol = D.frustum_color;

  // face normals and base colours (the mean of the vertex colours), once
  let fn = null, fc = null;
  if (mesh) {
    const m = mesh.f.length / 3;
    fn = new Float64Array(3 * m);
    fc = new Float64Array(3 * m);
    for (let i = 0; i < m; i++) {
      const a = 3 * mesh.f[3 * i], b = 3 * mesh.f[3 * i + 1], c = 3 * mesh.f[3 * i + 2], v = mesh.v;
      const ux = v[b] - v[a], uy = v[b + 1] - v[a + 1], uz = v[b + 2] - v[a + 2];
      const wx = v[c] - v[a], wy = v[c + 1] - v[a + 1], wz = v[c + 2] - v[a + 2];
      let nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx;
      const n = Math.hypot(nx, ny, nz) || 1;
      fn[3 * i] = nx / n; fn[3 * i + 1] = ny / n; fn[3 * i + 2] = nz / n;
      for (let k = 0; k < 3; k++) {
        fc[3 * i + k] = mesh.fc ? mesh.fc[3 * i + k] : (mesh.c[a + k] + mesh.c[b + k] + mesh.c[c + k]) / 3;
      }
    }
  }

  const initial = () => ({ az: -60, el: D.dim === 2 ? 90 : 20, zoom: 1, panX: 0, panY: 0,
                           up: D.dim === 2 ? 2 : (view ? view.up : 2) });
  let view = null;
  view = initial();
  let W = 0, H = 0, img = null, pix = null, zbuf = null, marks = null;

  function resize() {
    W = Math.max(1, canvas.clientWidth | 0);
    H = Math.max(1, canvas.clientHeight | 0);
    canvas.width = W; canvas.height = H;
    img = ctx.createImageData(W, H);
    pix = new Uint32Array(img.data.buffer);
    zbuf = new Float64Array(W * H);
    marks = new Uint32Array(W * H);
  }

  // camera axes (right u, up v, towards the viewer w) in data coordinates, as matplotlib's views
  function axes() {
    const e = view.el * Math.PI / 180, a = view.az * Math.PI / 180;
    const p = [Math.cos(e) * Math.cos(a), Math.cos(e) * Math.sin(a), Math.sin(e)];
    const k = view.up, w = [0, 0, 0];
    for (let i = 0; i < 3; i++) w[(i + k - 2 + 3) % 3] = p[i];  // numpy.roll(p, up - 2)
    const V = [0, 0, 0]; V[k] = 1;
    let u = [V[1] * w[2] - V[2] * w[1], V[2] * w[0] - V[0] * w[2], V[0] * w[1] - V[1] * w[0]];
    let n = Math.hypot(u[0], u[1], u[2]);
    if (n < 1e-9) { u = [1, 0, 0]; n = 1; }
    u = u.map((x) => x / n);
    const v = [w[1] * u[2] - w[2] * u[1], w[2] * u[0] - w[0] * u[2], w[0] * u[1] - w[1] * u[0]];
    return [u, v, w];
  }

  const pack = (r, g, b) => (255 << 24) | ((b & 255) << 16) | ((g & 255) << 8) | (r & 255);
  const BG = pack(255, 255, 255);

  function project(src, u, v, w, s, ox, oy) {
    const n = src.length / 3, out = new Float64Array(3 * n);
    for (let i = 0; i < n; i++) {
      const x = src[3 * i] - centre[0], y = src[3 * i + 1] - centre[1], z = src[3 * i + 2] - centre[2];
      out[3 * i] = ox + s * (x * u[0] + y * u[1] + z * u[2]);
      out[3 * i + 1] = oy - s * (x * v[0] + y * v[1] + z * v[2]);
      out[3 * i + 2] = x * w[0] + y * w[1] + z * w[2];  // larger is nearer
    }
    return out;
  }

  function triangle(P, a, b, c, colour) {
    const x0 = P[a], y0 = P[a + 1], z0 = P[a + 2], x1 = P[b], y1 = P[b + 1], z1 = P[b + 2];
    const x2 = P[c], y2 = P[c + 1], z2 = P[c + 2];
    const area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
    if (area === 0) return;
    const minX = Math.max(0, Math.floor(Math.min(x0, x1, x2))), maxX = Math.min(W - 1, Math.ceil(Math.max(x0, x1, x2)));
    const minY = Math.max(0, Math.floor(Math.min(y0, y1, y2))), maxY = Math.min(H - 1, Math.ceil(Math.max(y0, y1, y2)));
    const inv = 1 / area;
    for (let y = minY; y <= maxY; y++) {
      const py = y + 0.5;
      for (let x = minX; x <= maxX; x++) {
        const px = x + 0.5;
        const w0 = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) * inv;
        const w1 = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) * inv;
        const w2 = 1 - w0 - w1;
        if (w0 < -1e-7 || w1 < -1e-7 || w2 < -1e-7) continue;
        const z = w0 * z0 + w1 * z1 + w2 * z2, i = y * W + x;
        if (z > zbuf[i]) { zbuf[i] = z; pix[i] = colour; }
      }
    }
  }

  function blend(i, r, g, b, t) {
    const q = pix[i];
    const r0 = q & 255, g0 = (q >> 8) & 255, b0 = (q >> 16) & 255;
    pix[i] = pack(r0 + (r - r0) * t, g0 + (g - g0) * t, b0 + (b - b0) * t);
  }

  // a line of width ``lw`` pixels tested against the depth of the surface: hidden parts blended in
  // faintly (``faint``, once per pixel and line); ``solid`` lines (sample dots) write the depth too
  let stamp = 0;
  function line(xa, ya, za, xb, yb, zb, r, g, b, lw, faint, bias, solid) {
    const steps = Math.max(1, Math.ceil(Math.max(Math.abs(xb - xa), Math.abs(yb - ya))));
    const h = (lw - 1) / 2, colour = pack(r, g, b);
    stamp = (stamp + 1) >>> 0;
    for (let k = 0; k <= steps; k++) {
      const t = k / steps, cx = xa + (xb - xa) * t, cy = ya + (yb - ya) * t, z = za + (zb - za) * t + bias;
      for (let dy = -Math.floor(h); dy <= Math.ceil(h); dy++) {
        const y = Math.floor(cy) + dy;
        if (y < 0 || y >= H) continue;
        for (let dx = -Math.floor(h); dx <= Math.ceil(h); dx++) {
          const x = Math.floor(cx) + dx;
          if (x < 0 || x >= W) continue;
          const i = y * W + x;
          if (z >= zbuf[i]) {
            pix[i] = colour;
            if (solid) zbuf[i] = z;
          } else if (faint > 0 && marks[i] !== stamp) { marks[i] = stamp; blend(i, r, g, b, faint); }
        }
      }
    }
  }

  function draw() {
    const [u, v, w] = axes();
    const s = view.zoom * 0.46 * Math.min(W, H) / radius;
    const ox = W / 2 + view.panX, oy = H / 2 + view.panY;
    pix.fill(BG);
    zbuf.fill(-Infinity);
    // a light at the viewer, a little above and to the left
    let L = [0, 1, 2].map((k) => w[k] + 0.35 * v[k] - 0.25 * u[k]);
    const ln = Math.hypot(L[0], L[1], L[2]); L = L.map((x) => x / ln);
    if (mesh) {
      const P = project(mesh.v, u, v, w, s, ox, oy), m = mesh.f.length / 3;
      for (let i = 0; i < m; i++) {
        const shade = 0.3 + 0.7 * Math.abs(fn[3 * i] * L[0] + fn[3 * i + 1] * L[1] + fn[3 * i + 2] * L[2]);
        const colour = pack(fc[3 * i] * shade, fc[3 * i + 1] * shade, fc[3 * i + 2] * shade);
        triangle(P, 3 * mesh.f[3 * i], 3 * mesh.f[3 * i + 1], 3 * mesh.f[3 * i + 2], colour);
      }
    }
    if (samples) {
      const P = project(samples.p, u, v, w, s, ox, oy);
      for (let i = 0; i < P.length / 3; i++) {
        line(P[3 * i], P[3 * i + 1], P[3 * i + 2], P[3 * i], P[3 * i + 1], P[3 * i + 2],
             samples.c[3 * i], samples.c[3 * i + 1], samples.c[3 * i + 2], 3, 0, 0, true);
      }
    }
    const bias = 1e-3 * radius;
    if (frusta.length) {
      const P = project(frusta, u, v, w, s, ox, oy);
      for (let i = 0; i < P.length / 6; i++) {
        line(P[6 * i], P[6 * i + 1], P[6 * i + 2], P[6 * i + 3], P[6 * i + 4], P[6 * i + 5],
             fcol[0], fcol[1], fcol[2], 1, 0.2, bias, false);
      }
    }
    const P = project(path.p, u, v, w, s, ox, oy), C = path.c;
    for (const [lw, dark] of [[5, true], [3, false]]) {  // a dark outline, then the colours by time
      for (let a = 0; a < path.A; a++) {
        for (let t = 0; t + 1 < path.T; t++) {
          const i = 3 * (a * path.T + t), j = i + 3;
          const r = dark ? 40 : (C[i] + C[j]) / 2, g = dark ? 40 : (C[i + 1] + C[j + 1]) / 2;
          const b = dark ? 40 : (C[i + 2] + C[j + 2]) / 2;
          line(P[i], P[i + 1], P[i + 2], P[j], P[j + 1], P[j + 2], r, g, b, lw, dark ? 0 : 0.3, 2 * bias, false);
        }
      }
    }
    ctx.putImageData(img, 0, 0);
    for (let a = 0; a < path.A; a++) {  // starts, on top
      const i = 3 * a * path.T;
      ctx.beginPath();
      ctx.arc(P[i], P[i + 1], 4.5, 0, 2 * Math.PI);
      ctx.fillStyle = "#fff"; ctx.fill();
      ctx.lineWidth = 1.5; ctx.strokeStyle = "#000"; ctx.stroke();
    }
    gizmo(u, v);
  }

  function gizmo(u, v) {  // the data axes, bottom left above the help
    const x0 = 40, y0 = H - 70, len = 24, names = ["x", "y", "z"], cols = ["#c33", "#3a3", "#33c"];
    for (let k = 0; k < (D.dim === 2 ? 2 : 3); k++) {
      const dx = len * u[k], dy = -len * v[k];
      ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x0 + dx, y0 + dy);
      ctx.strokeStyle = cols[k]; ctx.lineWidth = 2; ctx.stroke();
      ctx.fillStyle = cols[k]; ctx.font = "11px sans-serif";
      ctx.fillText(names[k], x0 + 1.25 * dx - 3, y0 + 1.25 * dy + 4);
    }
  }

  let pending = false;
  function redraw() {
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => { pending = false; draw(); });
  }

  // legend and header
  document.getElementById("title").textContent = D.title || "emmd plan";
  const sub = [D.kind + " robot", D.path.agents + " x " + D.path.steps + " steps"];
  if (D.mesh) sub.push(D.mesh.vertices.length + " vertices, " + D.mesh.faces.length + " faces" +
                       (D.mesh.decimated_from ? " (decimated from " + D.mesh.decimated_from.faces + ")" : ""));
  if (D.note) sub.push(D.note);
  document.getElementById("sub").textContent = sub.join(" \u00b7 ");
  const legend = document.getElementById("legend");
  function bar(label, spec, fmt) {
    const box = document.createElement("div");
    const name = document.createElement("div"); name.textContent = label;
    const b = document.createElement("div"); b.className = "bar"; b.style.background = spec.gradient;
    const ends = document.createElement("div"); ends.className = "ends";
    const l = document.createElement("span"); l.textContent = fmt(spec.from);
    const r = document.createElement("span"); r.textContent = fmt(spec.to);
    ends.append(l, r); box.append(name, b, ends); legend.append(box);
  }
  bar("time step", D.legend.time, (x) => String(x));
  if (D.legend.utility) bar(D.legend.utility.label, D.legend.utility, (x) => x.toPrecision(3));
  if (D.frusta.length) {
    const f = document.createElement("div");
    f.textContent = "\u25b3 camera frusta"; legend.append(f);
  }

  // interaction
  const upButton = document.getElementById("up");
  const setUpLabel = () => { upButton.textContent = view.up === 2 ? "y up" : "z up"; };
  function toggleUp() { view.up = view.up === 2 ? 1 : 2; setUpLabel(); redraw(); }
  upButton.addEventListener("click", toggleUp);
  document.getElementById("reset").addEventListener("click", () => { view = initial(); setUpLabel(); redraw(); });
  canvas.addEventListener("dblclick", () => { view = initial(); setUpLabel(); redraw(); });
  window.addEventListener("keydown", (e) => { if (e.key === "u" || e.key === "U") toggleUp(); });
  let drag = null;
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) { view.panX += dx; view.panY += dy; } else {
      view.az -= 0.4 * dx;
      view.el = Math.max(-89.9, Math.min(89.9, view.el + 0.4 * dy));
    }
    redraw();
  });
  const end = () => { drag = null; };
  canvas.addEventListener("pointerup", end);
  canvas.addEventListener("pointercancel", end);
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    view.zoom = Math.max(0.05, Math.min(200, view.zoom * Math.exp(-0.0015 * e.deltaY)));
    redraw();
  }, { passive: false });
  window.addEventListener("resize", () => { resize(); redraw(); });
  resize();
  setUpLabel();
  draw();
  document.body.setAttribute("data-rendered", "1");
})();
"""
