"""Procedural "hard" meshes of the kind users really bring (all generated, none copied).

Each generator returns ``(V, F)``: ``V`` float64 (n, 3) vertex positions, ``F`` int64 (m, 3)
vertex indices, deterministic for a given ``seed``.  With ``return_info=True`` it returns
``(V, F, info)`` where ``info`` records the defects that were injected.

* ``turbine_soup``    metres, ~113 m tall wind turbine as a triangle soup (no shared vertices,
                      ~15 % flipped faces, ~1 % duplicated faces, intersecting parts).
* ``open_hull_mm``    millimetres, 60 000 mm submarine hull, tail end open, ALL faces inverted.
* ``scan_with_holes`` metres, bumpy ~1 m scan with holes, one flipped patch and a 1 cm speck.
"""

from pathlib import Path

import numpy as np
import trimesh


def _signed_volume(V, F):
    """Sum of det(v0, v1, v2) / 6 over faces (units: length**3). Positive = outward normals."""
    return float(np.linalg.det(V[F]).sum() / 6.0)


def _outward(V, F):
    """Return F with winding flipped if the closed body has negative signed volume."""
    return F[:, ::-1].copy() if _signed_volume(V, F) < 0 else F


def _lathe(profile, n_seg):
    """Closed surface of revolution about +z.

    ``profile`` is (k, 2) of (r, z); the first and last points must have r == 0 (poles).
    Units are whatever the profile is in.  Returns outward-wound (V, F).
    """
    profile = np.asarray(profile, dtype=np.float64)
    rings = profile[1:-1]
    t = np.linspace(0.0, 2.0 * np.pi, n_seg, endpoint=False)
    ring_v = np.stack(
        [rings[:, :1] * np.cos(t), rings[:, :1] * np.sin(t), np.repeat(rings[:, 1:], n_seg, axis=1)],
        axis=-1,
    ).reshape(-1, 3)
    V = np.vstack([[0.0, 0.0, profile[0, 1]], ring_v, [0.0, 0.0, profile[-1, 1]]])
    k, top = len(rings), len(V) - 1
    j = np.arange(n_seg)
    jn = (j + 1) % n_seg
    ring = lambda i, jj: 1 + i * n_seg + jj  # noqa: E731
    faces = [np.stack([np.zeros(n_seg, int), ring(0, jn), ring(0, j)], 1)]
    for i in range(k - 1):
        a, b, c, d = ring(i, j), ring(i, jn), ring(i + 1, jn), ring(i + 1, j)
        faces += [np.stack([a, b, c], 1), np.stack([a, c, d], 1)]
    faces.append(np.stack([np.full(n_seg, top), ring(k - 1, j), ring(k - 1, jn)], 1))
    F = np.vstack(faces).astype(np.int64)
    return V, _outward(V, F)


def _box(lo, hi, subdivisions=0):
    """Closed axis-aligned box between corners ``lo`` and ``hi`` (any length unit), outward."""
    m = trimesh.creation.box(bounds=[lo, hi])
    V, F = np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)
    for _ in range(subdivisions):
        V, F = trimesh.remesh.subdivide(V, F)
    return np.asarray(V, np.float64), _outward(V, np.asarray(F, np.int64))


def _sphere(subdivisions):
    """Unit icosphere (radius 1), outward."""
    m = trimesh.creation.icosphere(subdivisions=subdivisions)
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)


def _concat(parts):
    """Concatenate [(V, F), ...] into one indexed mesh (no vertex merging)."""
    Vs, Fs, off = [], [], 0
    for V, F in parts:
        Vs.append(V)
        Fs.append(F + off)
        off += len(V)
    return np.vstack(Vs), np.vstack(Fs).astype(np.int64)


def _compact(V, F):
    """Drop vertices no face references; reindex F."""
    used, inv = np.unique(F, return_inverse=True)
    return V[used], inv.reshape(F.shape).astype(np.int64)


def turbine_soup(seed=0, return_info=False):
    """Wind turbine in METRES as a triangle soup (~9.4k faces, ~113 m tall, base at z = 0).

    Parts (separate closed solids that intersect, not booleaned): tapered tower 70 m tall
    (radius 3.0 -> 1.8 m), nacelle box 15 x 4 x 5 m on top, hub sphere r = 2 m at
    (-4, 0, 71), three flattened-ellipsoid blades 45 m x 2.5 m x 0.4 m whose roots sit inside
    the hub.  Then: every face gets its own 3 vertices, 15 % of faces (random) have their
    winding flipped, 1 % are duplicated, and face order is shuffled.

    info: ``flipped`` (bool per output face, winding reversed vs. outward), ``duplicate``
    (bool per output face, True for the added copies), ``n_bodies`` (6).
    """
    rng = np.random.default_rng(seed)
    z = np.linspace(0.0, 70.0, 41)
    tower = _lathe(np.vstack([[0, 0], np.c_[np.linspace(3.0, 1.8, 41), z], [0, 70]]), 64)
    nacelle = _box([-3.0, -2.0, 68.5], [12.0, 2.0, 73.5], subdivisions=2)
    hub_c = np.array([-4.0, 0.0, 71.0])
    Vs, Fs = _sphere(2)
    parts = [tower, nacelle, (Vs * 2.0 + hub_c, Fs)]
    Vb, Fb = _sphere(3)
    Vb = Vb * [22.5, 1.25, 0.2]  # length along x, chord along y, thickness along z
    for k in range(3):
        a = 2.0 * np.pi * k / 3.0
        d = np.array([0.0, -np.sin(a), np.cos(a)])  # span direction in the rotor (y-z) plane
        w = np.array([0.0, np.cos(a), np.sin(a)])  # chord, also in the rotor plane
        R = np.column_stack([d, w, np.cross(d, w)])
        parts.append((Vb @ R.T + hub_c + 21.0 * d, Fb))  # root reaches 1.5 m into the hub
    V, F = _concat(parts)

    m = len(F)
    flipped = np.zeros(m, bool)
    flipped[rng.choice(m, size=round(0.15 * m), replace=False)] = True
    F = np.where(flipped[:, None], F[:, [0, 2, 1]], F)
    dup_src = rng.choice(m, size=max(1, round(0.01 * m)), replace=False)
    F = np.vstack([F, F[dup_src]])
    flipped = np.concatenate([flipped, flipped[dup_src]])
    duplicate = np.r_[np.zeros(m, bool), np.ones(len(dup_src), bool)]
    order = rng.permutation(len(F))
    F, flipped, duplicate = F[order], flipped[order], duplicate[order]

    V = V[F].reshape(-1, 3).astype(np.float64)  # soup: 3 private vertices per face
    F = np.arange(len(V), dtype=np.int64).reshape(-1, 3)
    if return_info:
        return V, F, {"flipped": flipped, "duplicate": duplicate, "n_bodies": len(parts)}
    return V, F


def open_hull_mm(seed=0, return_info=False):
    """Submarine hull in MILLIMETRES (~11.7k faces), axis along +x from x = 0 to 60 000 mm.

    Hull radius 3 500 mm (diameter 7 000): ellipsoidal nose over 8 000 mm, cylinder to
    45 000 mm, tail tapering to r = 700 mm at 60 000 mm.  A sail box (7 000 x 2 400 x 4 500 mm,
    z 3 000..7 500) is a separate closed body sunk 500 mm into the hull.  The tail end (faces
    with centroid x > 59 000 mm, incl. the end cap) is removed, so the hull is open, and ALL
    faces are inverted (normals point inward).  Indexed mesh with shared vertices.  ``seed``
    jitters the tail cut position by up to +-200 mm.

    info: ``holes`` (1), ``removed_faces`` (int), ``sail`` (bool per face, True on the sail).
    """
    rng = np.random.default_rng(seed)
    R = 3500.0
    xn = np.linspace(0.0, 8000.0, 21)[1:]
    xc = np.linspace(8000.0, 45000.0, 38)[1:]
    xt = np.linspace(45000.0, 60000.0, 31)[1:]
    r = np.r_[R * np.sqrt(1.0 - ((8000.0 - xn) / 8000.0) ** 2), np.full(len(xc), R),
              R + (700.0 - R) * ((xt - 45000.0) / 15000.0) ** 1.5]
    Vh, Fh = _lathe(np.vstack([[0, 0], np.c_[r, np.r_[xn, xc, xt]], [0, 60000.0]]), 64)
    Vh = Vh[:, [2, 0, 1]]  # lathe axis z -> x (cyclic permutation keeps handedness)
    cut = 59000.0 + rng.uniform(-200.0, 200.0)
    keep = Vh[Fh].mean(axis=1)[:, 0] <= cut
    Vh, Fh = _compact(Vh, Fh[keep])
    sail = _box([15000.0, -1200.0, 3000.0], [22000.0, 1200.0, 7500.0], subdivisions=2)
    V, F = _concat([(Vh, Fh), sail])
    F = F[:, ::-1].copy()  # invert every face
    if return_info:
        is_sail = np.r_[np.zeros(len(Fh), bool), np.ones(len(sail[1]), bool)]
        return V, F, {"holes": 1, "removed_faces": int((~keep).sum()), "sail": is_sail}
    return V, F


def scan_with_holes(seed=0, return_info=False):
    """Scan-like bumpy closed surface in METRES (~20.4k faces), centred at the origin.

    Icosphere (5 subdivisions) of radius 0.5 m with smooth radial noise (about +-3 %), then:
    3-6 holes punched (faces within ~3 cm of a random point removed), faces within ~15 cm
    of another point flipped (inconsistent winding), and a speck (icosphere r = 5 mm, i.e.
    1 cm across) floating 5 cm above the surface.

    info: ``holes`` (int), ``flipped`` (bool per face), ``speck`` (bool per face).
    """
    rng = np.random.default_rng(seed)
    V, F = _sphere(5)
    dirs = rng.normal(size=(6, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    freq, phase, amp = rng.uniform(2.0, 5.0, 6), rng.uniform(0, 2 * np.pi, 6), rng.uniform(-1, 1, 6)
    bump = (amp * np.sin(V @ (dirs * freq[:, None]).T + phase)).sum(axis=1)
    V = V * (0.5 * (1.0 + 0.03 * bump / np.abs(amp).sum()))[:, None]

    # Pick well-separated centres on the unit sphere: holes first, then the flip patch.
    n_holes = int(rng.integers(3, 7))
    centres = []
    while len(centres) < n_holes + 2:  # +1 flip patch, +1 speck direction
        c = rng.normal(size=3)
        c /= np.linalg.norm(c)
        if all(c @ o < np.cos(0.6) for o in centres):
            centres.append(c)
    u = V[F].mean(axis=1)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    hole = np.zeros(len(F), bool)
    for c in centres[:n_holes]:
        hole |= u @ c > np.cos(0.06)  # ~3 cm radius at r = 0.5 m
    flip = u @ centres[n_holes] > np.cos(0.3)  # ~15 cm radius patch
    F = np.where(flip[:, None], F[:, ::-1], F)[~hole]
    flip = flip[~hole]
    V, F = _compact(V, F)

    c = centres[n_holes + 1]
    surf_r = np.linalg.norm(V, axis=1)[np.argmax(V @ c)]
    Vs, Fs = _sphere(1)
    V, F = _concat([(V, F), (Vs * 0.005 + (surf_r + 0.05) * c, Fs)])
    speck = np.r_[np.zeros(len(flip), bool), np.ones(len(Fs), bool)]
    flip = np.r_[flip, np.zeros(len(Fs), bool)]
    if return_info:
        return V, F, {"holes": n_holes, "flipped": flip, "speck": speck}
    return V, F


def write(V, F, path):
    """Write (V, F) to ``path``; format (.stl / .obj / .ply) from the suffix. No processing."""
    path = Path(path)
    trimesh.Trimesh(V, F, process=False).export(path)
    return path


HARD_MESHES = {
    "turbine_soup": turbine_soup,
    "open_hull_mm": open_hull_mm,
    "scan_with_holes": scan_with_holes,
}
