"""The zoo's 3-D structures: inspection problems for the drone, the gimballed multirotor, their fleets and
the Franka Panda around random structures, each with a certified witness, and their independent checker.

Nothing here comes from ``emmd_cli``: meshes are built with numpy (and trimesh for primitives and STL
export), the witnesses are constructed analytically, and :func:`check` decides a trajectory with the exact
geometry of ``independent_check`` (segment-to-triangle distances, winding numbers) plus exact zone tests.

Structure classes (``klass = f"{robot}-{structure}"``), each built at unit size, then scaled to an extent
(largest side of the bounding box) from 0.05 to 2000 units and moved:

- ``boxes``: 3-8 boxes stacked or set side by side, overlapping or touching, concatenated (internal faces kept);
- ``cylinders``: towers, capped tubes, horizontal pipes;
- ``plates``: thin plates (0.5-3 % of their span thick) as blades, fins and V pairs round a post;
- ``soup``: a turbine (tapered tower, platform and nacelle with coincident faces, hub, three tapered flat
  blades) written as a triangle soup: no shared vertices, 15 % faces flipped, 1.5 % duplicated, shuffled;
- ``shells``: open surfaces: a box with sides removed, a hull with its end cut off, a half cylinder, a U sheet;
- ``pieces``: 100-500 small boxes and tetrahedra scattered over an aircraft's outline.

Variants per class: ``drone`` (5 plan seeds), ``multirotor`` and ``multirotor-zones`` (a keep-out cylinder
round the base and a geofence with a floor), ``drone-zones`` (the same structure and zones as a
``multirotor-zones`` problem: ``tags["pair"]``), ``drone-fleet3`` / ``drone-fleet1`` and ``multirotor-fleet3`` /
``multirotor-fleet1`` (the same structure with 3 agents and with 1, T = 30: ``tags["fleet"]``); plus
``panda-table`` (boxes on a table in front of the arm) and four problems infeasible by construction.

Witnesses: orbits about the structure's vertical axis outside every vertex (drones: a helix; multirotors:
a quadratic B-spline from rest to rest, its knots as the CSV rows with the planner's full columns
``x..qz, yaw, gimbal_pitch, vx, vy, vz``; fleets: one circle per agent at its own height and phase) and
the Panda's ready pose held or swept slowly; every one is certified by :func:`check` in :func:`problems`.

Lengths are in the structure's units (metres for the Panda), angles in radians, ``dt`` in seconds.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import shapely
import trimesh
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
import independent_check as ic  # noqa: E402  (benchmarks/ is not a package)
from zoo_types import ZooProblem  # noqa: E402

__all__ = ["problems", "check", "panda_camera", "gimbal_rotation", "rotation_to_quat"]

CLASSES = ("boxes", "cylinders", "plates", "soup", "shells", "pieces")
FORMATS = ("stl", "obj", "ply")
EXTENTS = np.geomspace(0.05, 2000.0, 11)  # one per structure of a class (11 structures each)
DRONE_SEEDS = (0, 1, 2, 3, 4)
MAX_TURN = 0.5                # the planner's default --max-turn, rad per step
CLEARANCE_SHARE = 0.5         # the default --clearance: half the stand-off
YAW_RATE = 0.5                # the multirotor's default --max-yaw-rate and --max-pitch-rate x dt, rad per step
GIMBAL_DEG = (-90.0, 30.0)    # the multirotor's default --gimbal-pitch, degrees
WITNESS_SHARE = 0.8           # witnesses use at most this share of each motion bound
FLEET_T = 30

# Franka Emika Panda, the published numbers (Franka's "Robot and interface specifications"): the modified
# DH table (a, d, alpha; metres, radians; Craig's convention), flange 0.107 m beyond joint 7, joint limits
# (rad), joint velocity limits (rad/s) and joint acceleration limits (rad/s^2).
PANDA_DH = ((0.0, 0.333, 0.0), (0.0, 0.0, -np.pi / 2), (0.0, 0.316, np.pi / 2), (0.0825, 0.0, np.pi / 2),
            (-0.0825, 0.384, -np.pi / 2), (0.0, 0.0, np.pi / 2), (0.088, 0.0, np.pi / 2))
PANDA_FLANGE = 0.107
PANDA_Q_MIN = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
PANDA_Q_MAX = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
PANDA_V_MAX = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
PANDA_A_MAX = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
PANDA_READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
PANDA_CAMERA = (0.0, 0.0, 0.05)  # the default camera offset in the flange frame, metres
PANDA_DT = 0.1

DRONE_COLUMNS = ("x", "y", "z", "qw", "qx", "qy", "qz")
MULTIROTOR_COLUMNS = (*DRONE_COLUMNS, "yaw", "gimbal_pitch", "vx", "vy", "vz")
PANDA_COLUMNS = tuple(f"q{i}" for i in range(1, 8)) + DRONE_COLUMNS


# ============================================================================================ mesh parts

@dataclasses.dataclass
class Structure:
    """A generated structure: ``V`` (n, 3), ``F`` (m, 3) the true surface (closed parts wound outward),
    ``file_V``/``file_F`` what the file holds (a soup's corrupted copy, else the same), ``inside`` a point
    inside a closed part or None (lengths in the structure's units)."""

    V: np.ndarray
    F: np.ndarray
    file_V: np.ndarray
    file_F: np.ndarray
    inside: np.ndarray | None


def _mesh(m: trimesh.Trimesh):
    """(V, F) of a trimesh mesh as float64 / int64 arrays."""
    return np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int64)


def _outward(V, F):
    """F wound so that the closed part (V, F) has positive signed volume."""
    return F[:, ::-1].copy() if np.linalg.det(V[F]).sum() < 0 else F


def _concat(parts):
    """One indexed mesh from [(V, F), ...], no vertex merging."""
    Vs, Fs, off = [], [], 0
    for V, F in parts:
        Vs.append(V)
        Fs.append(F + off)
        off += len(V)
    return np.vstack(Vs), np.vstack(Fs).astype(np.int64)


def _moved(part, R=np.eye(3), t=(0.0, 0.0, 0.0)):
    """The part (V, F) rotated by R (3 x 3) then translated by t."""
    V, F = part
    return V @ np.asarray(R).T + np.asarray(t, dtype=float), F


def _rot_z(a):
    """Rotation by ``a`` rad about z."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_x(a):
    """Rotation by ``a`` rad about x."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(a):
    """Rotation by ``a`` rad about y."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _random_rotation(rng):
    """A uniformly random rotation matrix (from a normalized Gaussian quaternion)."""
    return ic.quat_to_rot(rng.normal(size=4))


def _box(lo, hi):
    """The closed box between corners lo and hi, outward (12 triangles)."""
    return _mesh(trimesh.creation.box(bounds=[lo, hi]))


def _prism(outline, thickness):
    """A convex CCW polygon ``outline`` (k, 2) in the xy plane extruded to z in [-thickness/2, thickness/2],
    closed and outward (fans on the two faces, two triangles per side)."""
    P = np.asarray(outline, dtype=float)
    k = len(P)
    h = thickness / 2.0
    V = np.vstack([np.c_[P, np.full(k, -h)], np.c_[P, np.full(k, h)]])
    fan = np.array([[0, i, i + 1] for i in range(1, k - 1)])
    i = np.arange(k)
    j = (i + 1) % k
    sides = np.vstack([np.c_[i, j, j + k], np.c_[i, j + k, i + k]])
    F = np.vstack([fan[:, ::-1], fan + k, sides]).astype(np.int64)
    return V, _outward(V, F)


def _frustum(r0, r1, height, sections=32):
    """A closed truncated cone about +z from radius r0 at z = 0 to r1 at z = height, outward."""
    a = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    ring = np.c_[np.cos(a), np.sin(a)]
    V = np.vstack([[0, 0, 0], np.c_[r0 * ring, np.zeros(sections)], np.c_[r1 * ring, np.full(sections, height)],
                   [0, 0, height]])
    i = np.arange(sections)
    j = (i + 1) % sections
    top = 2 * sections + 1
    F = np.vstack([np.c_[np.zeros(sections, int), j + 1, i + 1], np.c_[i + 1, j + 1, j + 1 + sections],
                   np.c_[i + 1, j + 1 + sections, i + 1 + sections],
                   np.c_[np.full(sections, top), i + 1 + sections, j + 1 + sections]]).astype(np.int64)
    return V, _outward(V, F)


def _tetra(rng, size):
    """A random closed tetrahedron of about ``size`` centred near the origin, outward."""
    V = rng.normal(size=(4, 3)) * size / 2.0
    F = np.array([[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]])
    return V, _outward(V, F)


def _grid_surface(points):
    """An open surface triangulating a (rows, cols, 3) grid of points (two triangles per cell)."""
    r, c = points.shape[:2]
    idx = np.arange(r * c).reshape(r, c)
    a, b, d, e = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    return points.reshape(-1, 3), np.vstack([np.c_[a, b, e], np.c_[a, e, d]]).astype(np.int64)


def _plate(span, root, tip, thickness, edge=False):
    """A thin flat blade: a trapezoid spanning x in [0, span], chord ``root`` at x = 0 and ``tip`` at x = span,
    ``thickness`` thick (z); centred on the x axis, or with one edge on it (``edge``: y from 0 to the chord)."""
    if edge:
        outline = [(0, 0), (span, 0), (span, tip), (0, root)]
    else:
        outline = [(0, -root / 2), (span, -tip / 2), (span, tip / 2), (0, root / 2)]
    return _prism(outline, thickness)


# ============================================================================================ structures

def _compact(V, F):
    """(V, F) without the vertices no face uses (so that bounds are the surface's)."""
    used, inverse = np.unique(F, return_inverse=True)
    return V[used], inverse.reshape(F.shape).astype(np.int64)


def _structure(parts, inside=None):
    """A Structure whose file holds the same surface as its truth."""
    V, F = _compact(*_concat(parts))
    return Structure(V, F, V, F, None if inside is None else np.asarray(inside, dtype=float))


def _boxes(rng) -> Structure:
    """3-8 axis-aligned boxes, each set on (+z) or beside (+-x, +-y) an earlier one, touching it (coincident
    planes) or overlapping it, then the union turned about z. Unit-ish size."""
    boxes = [(np.array([-0.2, -0.15, 0.0]), np.array([0.2, 0.15, rng.uniform(0.2, 0.5)]))]
    for _ in range(rng.integers(2, 8)):
        lo0, hi0 = boxes[rng.integers(len(boxes))]
        size = rng.uniform(0.1, 0.45, size=3)
        axis = int(rng.integers(3))
        sign = 1.0 if axis == 2 else rng.choice([-1.0, 1.0])
        centre = rng.uniform(lo0, hi0)
        lo = centre - size / 2
        lo[2] = rng.uniform(lo0[2], (lo0[2] + hi0[2]) / 2)
        sink = 0.0 if rng.random() < 0.5 else rng.uniform(0.1, 0.5) * size[axis]  # touching or overlapping
        lo[axis] = hi0[axis] - sink if sign > 0 else lo0[axis] - size[axis] + sink
        boxes.append((lo, lo + size))
    R = _rot_z(rng.uniform(0, np.pi))
    lo, hi = boxes[0]
    return _structure([_moved(_box(lo, hi), R) for lo, hi in boxes], inside=R @ ((lo + hi) / 2))


def _cylinders(rng) -> Structure:
    """Vertical towers (cylinders), capped tubes (closed annuli, vertical or horizontal) and horizontal pipes
    between them. Unit-ish size."""
    parts, inside = [], None
    for _ in range(rng.integers(2, 5)):
        r, h = rng.uniform(0.03, 0.12), rng.uniform(0.3, 1.0)
        x, y = rng.uniform(-0.4, 0.4, size=2)
        if rng.random() < 0.7:
            parts.append(_moved(_mesh(trimesh.creation.cylinder(radius=r, height=h, sections=32)), t=(x, y, h / 2)))
            inside = inside if inside is not None else np.array([x, y, h / 2])
        else:
            tube = _mesh(trimesh.creation.annulus(r_min=0.6 * r, r_max=r, height=h, sections=32))
            parts.append(_moved(tube, t=(x, y, h / 2)))
    for _ in range(rng.integers(1, 4)):
        length, r, z = rng.uniform(0.4, 1.0), rng.uniform(0.015, 0.05), rng.uniform(0.1, 0.8)
        R = _rot_z(rng.uniform(0, np.pi)) @ _rot_y(np.pi / 2)
        if rng.random() < 0.5:
            part = _mesh(trimesh.creation.cylinder(radius=r, height=length, sections=24))
        else:
            part = _mesh(trimesh.creation.annulus(r_min=0.7 * r, r_max=r, height=length, sections=24))
        parts.append(_moved(part, R, (*rng.uniform(-0.2, 0.2, size=2), z)))
    return _structure(parts, inside)


def _plates(rng) -> Structure:
    """A vertical post (a square bar) with 3-7 thin plates (thickness 0.5-3 % of their span): blades at
    random headings and rolls, V pairs meeting along an edge at an angle, and a base fin. Unit-ish size."""
    height, w = rng.uniform(0.6, 1.0), rng.uniform(0.02, 0.05)
    parts = [_box([-w, -w, 0.0], [w, w, height])]
    for _ in range(rng.integers(3, 8)):
        span = rng.uniform(0.25, 0.5)
        root, tip = span * rng.uniform(0.15, 0.4), span * rng.uniform(0.05, 0.2)
        thick = span * rng.uniform(0.005, 0.03)
        heading, roll = rng.uniform(0, 2 * np.pi), rng.uniform(0, np.pi)
        at = (0.0, 0.0, rng.uniform(0.2, 0.95) * height)
        if rng.random() < 0.4:  # a V: two plates sharing their root-to-tip edge at an angle
            opening = rng.uniform(0.3, 1.4)
            for r in (roll, roll + opening):
                parts.append(_moved(_plate(span, root, tip, thick, edge=True), _rot_z(heading) @ _rot_x(r), at))
        else:
            tilt = _rot_y(rng.uniform(-0.4, 0.4))
            parts.append(_moved(_plate(span, root, tip, thick), _rot_z(heading) @ tilt @ _rot_x(roll), at))
    fin = _plate(rng.uniform(0.2, 0.35), 0.12, 0.05, rng.uniform(0.002, 0.008))
    parts.append(_moved(fin, _rot_z(rng.uniform(0, 2 * np.pi)) @ _rot_x(np.pi / 2), (0.0, 0.0, 0.06)))
    return _structure(parts, inside=(0.0, 0.0, height / 2))


def _soupify(V, F, rng):
    """A triangle soup of (V, F): 15 % of the faces flipped, 1.5 % duplicated, shuffled, three private vertices
    per face."""
    m = len(F)
    flip = np.zeros(m, bool)
    flip[rng.choice(m, size=round(0.15 * m), replace=False)] = True
    G = np.where(flip[:, None], F[:, ::-1], F)
    G = np.vstack([G, G[rng.choice(m, size=max(1, round(0.015 * m)), replace=False)]])
    G = G[rng.permutation(len(G))]
    return V[G].reshape(-1, 3), np.arange(3 * len(G), dtype=np.int64).reshape(-1, 3)


def _soup(rng) -> Structure:
    """A wind turbine as a soup: a tapered tower, a platform box whose top coincides with the nacelle's bottom
    (coincident faces), the nacelle, a hub and three tapered flat blades (thickness 2 % of their span) in
    the rotor plane; the truth is the clean surface, the file the soup (:func:`_soupify`). Unit-ish size."""
    tower_h = rng.uniform(0.5, 0.65)
    r0 = rng.uniform(0.025, 0.04)
    parts = [_frustum(r0, 0.6 * r0, tower_h, 40)]
    nl, nw, nh = rng.uniform(0.08, 0.14), rng.uniform(0.03, 0.05), rng.uniform(0.03, 0.05)
    z0 = tower_h + 0.01
    parts.append(_box([-nl / 3, -nw, tower_h - 0.005], [2 * nl / 3, nw, z0]))       # the platform
    parts.append(_box([-nl / 3, -nw, z0], [2 * nl / 3, nw, z0 + nh]))                # the nacelle, on it
    hub = np.array([-nl / 3 - 0.015, 0.0, z0 + nh / 2])
    Vs, Fs = _mesh(trimesh.creation.icosphere(subdivisions=2, radius=0.022))
    parts.append((Vs + hub, Fs))
    span = rng.uniform(0.3, 0.4)
    phase = rng.uniform(0, 2 * np.pi)
    for k in range(3):
        a = phase + 2 * np.pi * k / 3
        blade = _plate(span, 0.09 * span, 0.03 * span, 0.02 * span)
        R = np.column_stack([[0.0, np.cos(a), np.sin(a)], [0.0, -np.sin(a), np.cos(a)], [1.0, 0.0, 0.0]])
        parts.append(_moved(blade, R, hub + 0.01 * R[:, 0]))
    V, F = _concat(parts)
    sV, sF = _soupify(V, F, rng)
    return Structure(V, F, sV, sF, np.array([0.0, 0.0, tower_h / 2]))


def _open_box(rng):
    """A box with 1-3 of its six sides removed (open edges), subdivided once."""
    size = rng.uniform(0.2, 0.5, size=3)
    V, F = _mesh(trimesh.creation.box(extents=size).subdivide())
    normals = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    axis = np.argmax(np.abs(normals), axis=1)
    side = 2 * axis + (normals[np.arange(len(F)), axis] > 0)  # 0..5: -x, +x, -y, +y, -z, +z
    gone = rng.choice(6, size=rng.integers(1, 4), replace=False)
    return V + [0, 0, size[2] / 2], F[~np.isin(side, gone)]


def _open_hull(rng):
    """An ellipsoidal hull along x with its end (x beyond 70 % of the half length) cut off."""
    a, b = rng.uniform(0.25, 0.45), rng.uniform(0.06, 0.12)
    V, F = _mesh(trimesh.creation.icosphere(subdivisions=3))
    V = V * [a, b, b] + [0, 0, b]
    keep = V[F][:, :, 0].mean(axis=1) < 0.7 * a
    return V, F[keep]


def _half_cylinder(rng):
    """A half cylinder (a hangar roof) along x, open at both ends and along its base."""
    r, length = rng.uniform(0.1, 0.25), rng.uniform(0.3, 0.6)
    a = np.linspace(0.0, np.pi, 17)
    x = np.linspace(-length / 2, length / 2, 9)
    grid = np.stack(np.broadcast_arrays(x[:, None], r * np.cos(a)[None], r * np.sin(a)[None]), axis=-1)
    return _grid_surface(grid)


def _u_sheet(rng):
    """A sheet bent in a U (two straight flanks joined by a half circle), extruded along x, open."""
    r, flank, length = rng.uniform(0.05, 0.12), rng.uniform(0.1, 0.3), rng.uniform(0.3, 0.6)
    a = np.linspace(np.pi, 2 * np.pi, 13)
    arc = np.c_[r * np.cos(a), r * np.sin(a) + r]
    left = np.c_[np.full(4, -r), np.linspace(r + flank, r, 5)[:-1]]
    right = np.c_[np.full(4, r), np.linspace(r, r + flank, 5)[1:]]
    curve = np.vstack([left, arc, right])
    x = np.linspace(-length / 2, length / 2, 9)
    grid = np.stack(np.broadcast_arrays(x[:, None], curve[None, :, 0], curve[None, :, 1]), axis=-1)
    return _grid_surface(grid)


def _shells(rng) -> Structure:
    """2-3 open shells (open box, cut hull, half cylinder, U sheet) side by side on the ground, each turned
    about z. Unit-ish size; no point is certainly inside (``inside`` None)."""
    makers = (_open_box, _open_hull, _half_cylinder, _u_sheet)
    chosen = rng.choice(len(makers), size=rng.integers(2, 4), replace=False)
    parts = []
    for k, i in enumerate(chosen):
        parts.append(_moved(makers[i](rng), _rot_z(rng.uniform(0, np.pi)), (0.7 * k, rng.uniform(-0.2, 0.2), 0.0)))
    return _structure(parts)


def _pieces(rng) -> Structure:
    """100-500 small boxes and tetrahedra (1-4 % of the size) scattered over an aircraft's outline: fuselage,
    wing, tail booms and tail plane, like a model in open pieces, about 0.2 above the ground. Unit-ish size."""
    n = int(rng.integers(100, 501))
    where = rng.choice(4, size=n, p=[0.3, 0.4, 0.2, 0.1])
    x = np.select([where == 0, where == 1, where == 2], [rng.uniform(0, 1, n), rng.uniform(0.35, 0.5, n),
                                                          rng.uniform(0.3, 0.95, n)], rng.uniform(0.85, 0.95, n))
    y = np.select([where == 0, where == 1, where == 2], [rng.normal(0, 0.03, n), rng.uniform(-0.5, 0.5, n),
                                                          rng.choice([-0.15, 0.15], n) + rng.normal(0, 0.02, n)],
                  rng.uniform(-0.2, 0.2, n))
    z = 0.2 + rng.normal(0, 0.015, n) + np.where(where == 3, 0.06, 0.0)
    parts = []
    for p in np.c_[x - 0.5, y, z]:
        size = rng.uniform(0.01, 0.04)
        if rng.random() < 0.5:
            part = _box(-size * rng.uniform(0.3, 1, 3) / 2, size * rng.uniform(0.3, 1, 3) / 2)
        else:
            part = _tetra(rng, size)
        parts.append(_moved(part, _random_rotation(rng), p))
    return _structure(parts)


GENERATORS = {"boxes": _boxes, "cylinders": _cylinders, "plates": _plates, "soup": _soup, "shells": _shells,
              "pieces": _pieces}


def _scaled(s: Structure, extent, rng) -> Structure:
    """The structure scaled so that its bounding box's largest side is ``extent``, its lowest point at height
    0 or a random -0.5..1 extents, and its footprint's centre at a random point within 2 extents of the
    origin in x and y."""
    lo, hi = s.V.min(axis=0), s.V.max(axis=0)
    k = extent / float(np.max(hi - lo))
    offset = np.array([*rng.uniform(-2, 2, size=2) * extent, rng.choice([0.0, rng.uniform(-0.5, 1.0) * extent])])
    centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])

    def move(X):
        return (X - centre) * k + offset
    return Structure(move(s.V), s.F, move(s.file_V), s.file_F, None if s.inside is None else move(s.inside))


# ============================================================================================ files

def _stl_bytes(V, F) -> bytes:
    """Binary STL of (V, F) written by trimesh (float32 coordinates)."""
    return trimesh.Trimesh(V, F, process=False).export(file_type="stl")


def _obj_text(V, F) -> str:
    """Wavefront OBJ text (1-based faces, exact float repr)."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in V.tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in F.tolist()]
    return "\n".join(lines) + "\n"


def _ply_text(V, F) -> str:
    """ASCII PLY text (exact float repr)."""
    head = ["ply", "format ascii 1.0", f"element vertex {len(V)}", "property double x", "property double y",
            "property double z", f"element face {len(F)}", "property list uchar int vertex_indices", "end_header"]
    body = [f"{x!r} {y!r} {z!r}" for x, y, z in V.tolist()] + [f"3 {a} {b} {c}" for a, b, c in F.tolist()]
    return "\n".join(head + body) + "\n"


def _f32(X):
    """Coordinates rounded to float32, as a binary STL stores them."""
    return np.asarray(X, dtype=np.float32).astype(float)


def _mesh_file(s: Structure, fmt: str):
    """(file name, content, structure) for ``s`` in the format ``fmt``; for STL the returned structure's
    coordinates are rounded to float32 as the file holds them, so the checker sees the surface the planner
    reads."""
    if fmt == "stl":
        s = Structure(_f32(s.V), s.F, _f32(s.file_V), s.file_F, s.inside)
        return "structure.stl", _stl_bytes(s.file_V, s.file_F), s
    if fmt == "obj":
        return "structure.obj", _obj_text(s.file_V, s.file_F), s
    return "structure.ply", _ply_text(s.file_V, s.file_F), s


def _spec_text(spec: dict) -> str:
    """A YAML spec (block style at the top level, flow style inside)."""
    return yaml.safe_dump(spec, default_flow_style=None, sort_keys=False)


# ============================================================================================ rotations

def gimbal_rotation(yaw, pitch):
    """Camera rotations (..., 3, 3) of a level two-axis gimbal (columns: image x, image y, optical axis z):
    yaw (rad) counter-clockwise from +x, pitch (rad) the optical axis's elevation; image x horizontal,
    (sin yaw, -cos yaw, 0), optical axis (cos p cos y, cos p sin y, sin p), image y = z x x."""
    yaw, pitch = np.broadcast_arrays(np.asarray(yaw, dtype=float), np.asarray(pitch, dtype=float))
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    x = np.stack([sy, -cy, np.zeros_like(cy)], axis=-1)
    z = np.stack([cp * cy, cp * sy, sp], axis=-1)
    return np.stack([x, np.cross(z, x), z], axis=-1)


def rotation_to_quat(R):
    """Unit quaternions (..., 4) ``w, x, y, z`` with w >= 0 of rotation matrices R (..., 3, 3) (Shepperd's
    method: the largest of 4w^2, 4x^2, 4y^2, 4z^2 picks the stable formula)."""
    R = np.asarray(R, dtype=float)
    M = R.reshape(-1, 3, 3)
    out = np.empty((len(M), 4))
    for n, m in enumerate(M):
        tr = np.trace(m)
        k = int(np.argmax([tr, m[0, 0], m[1, 1], m[2, 2]]))
        if k == 0:
            s = 2.0 * np.sqrt(1.0 + tr)
            q = [s / 4, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
        elif k == 1:
            s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
            q = [(m[2, 1] - m[1, 2]) / s, s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
        elif k == 2:
            s = 2.0 * np.sqrt(1.0 - m[0, 0] + m[1, 1] - m[2, 2])
            q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s]
        else:
            s = 2.0 * np.sqrt(1.0 - m[0, 0] - m[1, 1] + m[2, 2])
            q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4]
        q = np.asarray(q) / np.linalg.norm(q)
        out[n] = -q if q[0] < 0 else q
    return out.reshape(R.shape[:-2] + (4,))


def _rotation_gap(A, B):
    """Angles (rad) of A^T B for rotations (..., 3, 3): 2 asin(|A - B|_F / sqrt 8), accurate when small."""
    d = np.linalg.norm(np.asarray(A) - np.asarray(B), axis=(-2, -1))
    return 2.0 * np.arcsin(np.clip(d / np.sqrt(8.0), 0.0, 1.0))


def panda_camera(Q, offset=PANDA_CAMERA):
    """Camera positions (T, 3) (metres, base frame) and rotations (T, 3, 3) of the Panda at joint angles
    Q (T, 7) (rad): the modified DH chain T_i = RotX(alpha) TransX(a) RotZ(q) TransZ(d), the flange
    TransZ(0.107), then the camera ``offset`` (metres, flange frame; the camera looks along the flange z)."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    P, R = np.empty((len(Q), 3)), np.empty((len(Q), 3, 3))
    tool = np.eye(4)
    tool[:3, 3] = [0.0, 0.0, PANDA_FLANGE]
    cam = np.eye(4)
    cam[:3, 3] = offset
    for n, q in enumerate(Q):
        T = np.eye(4)
        for (a, d, al), qi in zip(PANDA_DH, q):
            ca, sa, ct, st = np.cos(al), np.sin(al), np.cos(qi), np.sin(qi)
            T = T @ np.array([[ct, -st, 0, a], [st * ca, ct * ca, -sa, -d * sa], [st * sa, ct * sa, ca, d * ca],
                              [0, 0, 0, 1]])
        T = T @ tool @ cam
        P[n], R[n] = T[:3, 3], T[:3, :3]
    return P, R


def _wrap(a):
    """Angles (rad) wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


# ============================================================================================ witnesses

def _footprint(V):
    """The structure's vertical axis (the centre of its bounding box in x, y), the largest horizontal distance
    of a vertex from it, and its z range (lengths in the structure's units). Every triangle lies in the
    convex hull of its vertices, so the whole surface is within that distance of the axis."""
    centre = (V[:, :2].min(axis=0) + V[:, :2].max(axis=0)) / 2
    return centre, float(np.max(np.linalg.norm(V[:, :2] - centre, axis=1))), float(V[:, 2].min()), \
        float(V[:, 2].max())


def _drone_orbit(centre, radius, z_lo, z_hi, T, max_step, phase=0.0):
    """A drone's witness (T, 7): a helix (a circle when z_lo = z_hi) of ``radius`` about the vertical axis
    through ``centre``, climbing from z_lo towards z_hi, the camera level and looking at the axis.

    Angular step min(2 pi / (T - 1), 0.7 max_step / radius, 0.9 MAX_TURN) (rad): the horizontal chord is at
    most 0.7 max_step, the climb per step keeps the step within 0.9 max_step, and the camera turns about the
    vertical by exactly the angular step."""
    d = min(2 * np.pi / (T - 1), 0.7 * max_step / radius, 0.9 * MAX_TURN)
    chord = 2 * radius * np.sin(d / 2)
    dz = min((z_hi - z_lo) / (T - 1), np.sqrt((0.9 * max_step) ** 2 - chord ** 2))
    t = np.arange(T)
    phi = phase + d * t
    P = np.c_[centre[0] + radius * np.cos(phi), centre[1] + radius * np.sin(phi), z_lo + dz * t]
    return np.c_[P, rotation_to_quat(gimbal_rotation(phi + np.pi, 0.0))]


def _angular_profile(radius, T, dt, b):
    """Per-step angle increments (T,) (rad) of a multirotor orbit of ``radius``: 0 at both ends (at rest),
    ramping at beta rad/step^2 to a cruise omega. omega keeps the speed R omega / dt and the yaw rate within
    WITNESS_SHARE of their bounds and the centripetal R omega^2 / dt^2 within 0.4 max_accel; beta keeps the
    tangential R beta / dt^2 within 0.3 max_accel. Returns (increments, omega, beta)."""
    omega = min(WITNESS_SHARE * b["max_speed"] * dt / radius, WITNESS_SHARE * b["max_yaw_rate"] * dt,
                np.sqrt(0.4 * b["max_accel"] * dt * dt / radius), 2 * np.pi / T)
    beta = min(0.3 * b["max_accel"] * dt * dt / radius, omega / 2)
    k = np.arange(T, dtype=float)
    return np.minimum.reduce([np.full(T, omega), beta * k, beta * (T - 1 - k)]), omega, beta


def _multirotor_orbit(centre, radius, z0, rise, T, dt, b, phase=0.0, pitch=-0.1):
    """A multirotor's witness (T, 12) (``MULTIROTOR_COLUMNS``): the control points c_0..c_T of its quadratic
    B-spline on a helix of ``radius`` about the axis through ``centre``, rising at most ``rise`` from z0 as
    the angle advances (:func:`_angular_profile`, c_0 = c_1 and c_{T-1} = c_T: at rest at both ends); the
    rows are the knots (c_k + c_{k+1}) / 2 with velocities (c_{k+1} - c_k) / dt, yaw towards the axis and a
    constant gimbal ``pitch`` (rad). The climb per radian keeps the climb rate within WITNESS_SHARE of its
    bound and the vertical acceleration within 0.2 max_accel."""
    inc, omega, beta = _angular_profile(radius, T, dt, b)
    phi = phase + np.r_[0.0, np.cumsum(inc)]
    total = float(phi[-1] - phase)
    kappa = 0.0 if total <= 0 or rise <= 0 else min(rise / total, WITNESS_SHARE * b["max_climb_rate"] * dt / omega,
                                                   0.2 * b["max_accel"] * dt * dt / beta)
    C = np.c_[centre[0] + radius * np.cos(phi), centre[1] + radius * np.sin(phi), z0 + kappa * (phi - phase)]
    knots, vel = (C[:-1] + C[1:]) / 2, np.diff(C, axis=0) / dt
    yaw = _wrap(np.arctan2(centre[1] - knots[:, 1], centre[0] - knots[:, 0]))
    pitch = np.full(T, pitch)
    return np.c_[knots, rotation_to_quat(gimbal_rotation(yaw, pitch)), yaw, pitch, vel]


def _panda_sweep(rng, T):
    """A Panda witness's joint angles (T, 7) (rad): from the ready pose, joint 1 swings A sin(2 pi t / (T-1))
    and joint 4 bends B (1 - cos(2 pi t / (T-1))) / 2 (|A| <= 0.6, |B| <= 0.25 rad): at most 0.14 rad per
    step and 0.03 rad per step^2, within Franka's velocity and acceleration limits at dt = 0.1 s."""
    u = 2 * np.pi * np.arange(T) / (T - 1)
    Q = np.tile(PANDA_READY, (T, 1))
    Q[:, 0] += rng.uniform(0.3, 0.6) * rng.choice([-1, 1]) * np.sin(u)
    Q[:, 3] += rng.uniform(-0.25, 0.25) * (1 - np.cos(u)) / 2
    return Q


# ============================================================================================ checker

def _violation(constraint, step, value, bound, amount, **extra):
    """One violation record (``amount`` relative to the bound)."""
    return {"constraint": constraint, "step": int(step), "amount": float(amount), "value": float(value),
            "bound": float(bound), **extra}


def _excess(name, values, bound, tol, offset=0):
    """Violations where ``values`` (n,) exceed ``bound (1 + tol)``; step = index + offset."""
    return [_violation(name, k + offset, values[k], bound, values[k] / bound - 1.0)
            for k in np.flatnonzero(values > bound * (1 + tol))]


def _cylinder_overlap(S0, S1, zone, grow):
    """The open interval (lo, hi) (n,) of the parameter s in [0, 1] where each segment S0 + s (S1 - S0)
    (n, 3) is inside the vertical cylinder ``zone`` (center, radius, z) grown by ``grow`` (n,) in radius and
    at both ends, exactly: horizontally inside between the roots of |(S0 + s d - c)_xy|^2 = r^2, vertically
    where z0 < z(s) < z1; the segment enters the zone when lo < hi."""
    c = np.asarray(zone["center"], dtype=float)
    r = zone["radius"] + grow
    z0, z1 = zone["z"][0] - grow, zone["z"][1] + grow
    d = S1 - S0
    e = S0[:, :2] - c
    A, B, C = np.sum(d[:, :2] ** 2, axis=1), 2 * np.sum(e * d[:, :2], axis=1), np.sum(e * e, axis=1) - r * r
    disc = B * B - 4 * A * C
    root = np.sqrt(np.maximum(disc, 0.0))
    flat = A <= 1e-300
    safe = np.where(flat, 1.0, 2 * A)
    lo_h = np.where(flat, np.where(C < 0, -np.inf, np.inf), np.where(disc > 0, (-B - root) / safe, np.inf))
    hi_h = np.where(flat, np.where(C < 0, np.inf, -np.inf), np.where(disc > 0, (-B + root) / safe, -np.inf))
    dz = d[:, 2]
    level = np.abs(dz) <= 1e-300
    sz = np.where(level, 1.0, dz)
    ta, tb = (z0 - S0[:, 2]) / sz, (z1 - S0[:, 2]) / sz
    inside_z = (S0[:, 2] > z0) & (S0[:, 2] < z1)
    lo_v = np.where(level, np.where(inside_z, -np.inf, np.inf), np.minimum(ta, tb))
    hi_v = np.where(level, np.where(inside_z, np.inf, -np.inf), np.maximum(ta, tb))
    return np.maximum.reduce([lo_h, lo_v, np.zeros(len(S0))]), np.minimum.reduce([hi_h, hi_v, np.ones(len(S0))])


def _cylinder_depth(a, b, zone):
    """How deep (a length) the segment [a, b] (3,) gets into the cylinder ``zone``: the largest least distance
    to its side, bottom or top over 65 points of the segment (for the report; entering is decided exactly)."""
    X = a + np.linspace(0.0, 1.0, 65)[:, None] * (b - a)
    side = zone["radius"] - np.linalg.norm(X[:, :2] - np.asarray(zone["center"]), axis=1)
    return float(max(np.max(np.minimum.reduce([side, X[:, 2] - zone["z"][0], zone["z"][1] - X[:, 2]])), 0.0))


def _fence_room(S0, S1, fence):
    """Room (n,) of each segment [S0, S1] (n, 3) inside the geofence (polygon and z range): the least of the
    exact distance of its xy projection to the polygon's boundary (GEOS ``covers`` and ``distance``) and its
    endpoints' heights above the floor and below the ceiling (z is linear on a segment); negative when any
    of it is outside (inside or out is decided exactly; how far out is the largest distance to the polygon
    over 65 points of the chord, for the report)."""
    poly = shapely.Polygon(fence["polygon"])
    lines = [shapely.LineString([a[:2], b[:2]]) if np.any(a[:2] != b[:2]) else shapely.Point(a[:2])
             for a, b in zip(S0, S1)]
    inside = shapely.covers(poly, lines)
    edge = shapely.distance(poly.exterior, lines)
    out = np.zeros(len(lines))
    for k in np.flatnonzero(~inside):  # how far out, for the report only: 65 points of the chord
        pts = shapely.points(S0[k, :2] + np.linspace(0, 1, 65)[:, None] * (S1[k, :2] - S0[k, :2]))
        out[k] = max(float(np.max(shapely.distance(poly, pts))), 1e-300)
    f0, f1 = fence["z"]
    zr = np.minimum.reduce([S0[:, 2] - f0, S1[:, 2] - f0, f1 - S0[:, 2], f1 - S1[:, 2]])
    return np.minimum(np.where(inside, edge, -out), zr)


def _zone_violations(P, stray, zones, scale):
    """Keep-out and geofence violations of the chords between positions P (T, 3), each chord's curve within
    ``stray`` (T-1,) of it (0 for straight steps): a chord breaches a cylinder grown by its stray (exact, see
    :func:`_cylinder_overlap`), and the fence when its room is below its stray. ``value`` is the room (a
    length, negative), ``amount`` the depth in units of ``scale`` (the clearance)."""
    if not zones or len(P) < 2:
        return []
    S0, S1 = P[:-1], P[1:]
    viol = []
    for i, zone in enumerate(zones.get("keep_out", [])):
        lo, hi = _cylinder_overlap(S0, S1, zone, stray)
        for k in np.flatnonzero(lo < hi):
            depth = _cylinder_depth(S0[k], S1[k], zone) + stray[k]
            viol.append(_violation("keep_out", k, -depth, 0.0, depth / scale, zone=i))
    if zones.get("geofence"):
        room = _fence_room(S0, S1, zones["geofence"]) - stray
        for k in np.flatnonzero(room < 0):
            viol.append(_violation("geofence", k, room[k], 0.0, -room[k] / scale))
    return viol


def _clearance(P, stray, V, F, clearance, tol):
    """Clearance of positions P (T, 3) from the mesh (V, F): exact waypoint and chord distances, each chord's
    less its curve's ``stray`` (T-1,), against ``clearance (1 - tol)``; waypoints inside (winding number
    > 0.5). Returns (violations, least room over chords and waypoints, minus the depth of a waypoint
    inside)."""
    wp = ic.segments_mesh_distance(P, P, V, F)
    chord = ic.segments_mesh_distance(P[:-1], P[1:], V, F) - stray if len(P) > 1 else wp
    wind = ic.winding_number(P, V, F)
    limit = clearance * (1 - tol)
    viol = [_violation("inside", k, -wp[k], clearance, 1 + wp[k] / clearance, winding=float(wind[k]))
            for k in np.flatnonzero(wind > 0.5)]
    viol += [_violation("clearance", k, wp[k], clearance, 1 - wp[k] / clearance, where="waypoint")
             for k in np.flatnonzero(wp < limit)]
    viol += [_violation("clearance", k, chord[k], clearance, 1 - chord[k] / clearance, where="segment")
             for k in np.flatnonzero(chord < limit)]
    return viol, float(min(np.where(wind > 0.5, -wp, wp).min(), chord.min()))


def _columns(cols, X, names):
    """The columns ``names`` of states X (T, w) whose header is ``cols``."""
    missing = [n for n in names if n not in cols]
    if missing:
        raise ValueError(f"missing columns {missing}")
    return X[:, [cols.index(n) for n in names]]


def _check_drone_agent(c, cols, X, tol):
    """One drone's violations, least clearance (negative: a waypoint that deep inside), positions and chord
    strays (zeros): ``check_drone`` (steps, turns, unit quaternions, exact clearance along every chord,
    inside, start) plus the zones."""
    S = _columns(cols, X, DRONE_COLUMNS)
    r = ic.check_drone(S, c["V"], c["F"], c["max_step"], c["max_turn"], c["clearance"], start=c.get("start"),
                       tol=tol)
    stray = np.zeros(max(len(S) - 1, 0))
    if not np.all(np.isfinite(S)):
        return r["violations"], r["min_clearance"], S[:, :3], stray
    room = min([r["min_clearance"]] + [v["value"] for v in r["violations"] if v["constraint"] == "inside"])
    return r["violations"] + _zone_violations(S[:, :3], stray, c.get("zones"), c["clearance"]), room, S[:, :3], stray


def _multirotor_motion(c, P, V, tol):
    """Speed, climb, acceleration, rest and spline-consistency violations of knots P (T, 3) with velocities
    V (T, 3) or None, and each chord's stray |a_k| dt^2 / 8 from its curve (zeros without velocities)."""
    dt, vmax, climb, amax = c["dt"], c["max_speed"], c["max_climb_rate"], c["max_accel"]
    D = np.diff(P, axis=0)
    viol = _excess("speed", np.linalg.norm(D[:, :2], axis=1), vmax * dt, tol)
    viol += _excess("climb_rate", np.abs(D[:, 2]), climb * dt, tol)
    if V is None:
        acc = np.linalg.norm(np.diff(P, 2, axis=0), axis=1) / dt ** 2  # the mean of two steps' accelerations
        return viol + _excess("accel", acc, amax, tol, offset=1), np.zeros(len(D))
    viol += _excess("speed", np.linalg.norm(V[:, :2], axis=1), vmax, tol)
    viol += _excess("climb_rate", np.abs(V[:, 2]), climb, tol)
    A = np.diff(V, axis=0) / dt
    viol += _excess("accel", np.linalg.norm(A, axis=1), amax, tol)
    spline = np.linalg.norm(D - dt * (V[:-1] + V[1:]) / 2, axis=1)
    viol += _excess("spline", spline, (tol + 1e-9) * vmax * dt, 0.0)
    rests = [(0, "start velocity")] + ([] if c.get("end_free") else [(len(V) - 1, "at rest")])
    for k, name in rests:
        speed = float(np.linalg.norm(V[k]))
        if speed > tol * vmax:
            viol.append(_violation(name, k, speed, tol * vmax, speed / (tol * vmax) - 1))
    return viol, np.linalg.norm(A, axis=1) * dt * dt / 8


def _multirotor_attitude(c, Q, yaw, pitch, tol):
    """Yaw and pitch rate, gimbal range, unit-quaternion and quaternion-matches-yaw-and-pitch violations."""
    dt = c["dt"]
    lo, hi = c["gimbal_pitch"]
    viol = _excess("yaw_rate", np.abs(_wrap(np.diff(yaw))), c["max_yaw_rate"] * dt, tol)
    viol += _excess("pitch_rate", np.abs(np.diff(pitch)), c["max_pitch_rate"] * dt, tol)
    span = hi - lo
    viol += [_violation("gimbal_pitch", k, pitch[k], lo if pitch[k] < lo else hi,
                        max(lo - pitch[k], pitch[k] - hi) / span)
             for k in np.flatnonzero((pitch < lo - tol * span) | (pitch > hi + tol * span))]
    qn = np.linalg.norm(Q, axis=1)
    viol += [_violation("quaternion", k, qn[k], 1.0, abs(qn[k] - 1)) for k in np.flatnonzero(np.abs(qn - 1) >= 1e-6)]
    gap = _rotation_gap(ic.quat_to_rot(Q), gimbal_rotation(yaw, pitch))
    viol += _excess("attitude", gap, 1e-5, 0.0)
    return viol


def _check_multirotor_agent(c, cols, X, tol):
    """One multirotor's violations, least room from the mesh (chords less their strays), knots and strays:
    motion (:func:`_multirotor_motion`), attitude (:func:`_multirotor_attitude`), clearance along the chords
    less each curve's stray, no knot inside, zones along the chords grown by the strays, and the start."""
    P, Q = _columns(cols, X, ("x", "y", "z")), _columns(cols, X, ("qw", "qx", "qy", "qz"))
    yaw, pitch = _columns(cols, X, ("yaw", "gimbal_pitch")).T
    V = _columns(cols, X, ("vx", "vy", "vz")) if "vx" in cols else None
    used = np.c_[P, Q, yaw, pitch] if V is None else np.c_[P, Q, yaw, pitch, V]
    if not np.all(np.isfinite(used)):
        bad = np.flatnonzero(~np.all(np.isfinite(used), axis=1))
        return [_violation("finite", k, np.nan, 0.0, np.inf) for k in bad], float("nan"), P, np.zeros(len(P) - 1)
    viol, stray = _multirotor_motion(c, P, V, tol)
    viol += _multirotor_attitude(c, Q, yaw, pitch, tol)
    room_viol, room = _clearance(P, stray, c["V"], c["F"], c["clearance"], tol)
    viol += room_viol + _zone_violations(P, stray, c.get("zones"), c["clearance"])
    if c.get("start") is not None:
        off, bound = float(np.linalg.norm(P[0] - np.asarray(c["start"])[:3])), tol * c["max_speed"] * c["dt"]
        if off > bound:
            viol.append(_violation("start", 0, off, bound, off / bound - 1))
    return viol, room, P, stray


def _separation_violations(paths, strays, bound, tol):
    """Every two agents' least distance over each step (both moving linearly between their positions: the
    closest approach of the difference d0 + s (d1 - d0), s in [0, 1], exact) less both chords' strays,
    against ``bound (1 - tol)``. Returns (violations, least separation)."""
    viol, least = [], np.inf
    for a in range(len(paths)):
        for b in range(a + 1, len(paths)):
            d = paths[a] - paths[b]
            if len(d) == 1:
                sep = np.linalg.norm(d, axis=1)
            else:
                d0, e = d[:-1], np.diff(d, axis=0)
                ee = np.sum(e * e, axis=1)
                s = np.clip(-np.sum(d0 * e, axis=1) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
                sep = np.linalg.norm(d0 + s[:, None] * e, axis=1) - strays[a] - strays[b]
            least = min(least, float(sep.min()))
            viol += [_violation("separation", k, sep[k], bound, 1 - sep[k] / bound, agents=[a, b])
                     for k in np.flatnonzero(sep < bound * (1 - tol))]
    return viol, least


def _check_vehicles(problem, cols, X, tol):
    """Drones and multirotors, one or a fleet: every agent, their number and steps, their separation (a fleet's
    result adds ``min_separation``, the least over every two agents and every step)."""
    c = problem.check
    agents = X if X.ndim == 3 else X[None]
    per_agent = _check_drone_agent if problem.robot == "drone" else _check_multirotor_agent
    viol, rooms, paths, strays = [], [], [], []
    if len(agents) != c["agents"] or agents.shape[1] != c["horizon"]:
        viol.append(_violation("shape", 0, agents.shape[1], c["horizon"], np.inf, agents_found=len(agents)))
    for a, S in enumerate(agents):
        v, room, P, stray = per_agent(c, cols, S, tol)
        viol += [dict(x, agent=a) for x in v]
        rooms.append(room)
        paths.append(P)
        strays.append(stray)
    out = {"min_clearance": float(min(rooms))}
    if len(agents) > 1 and all(np.all(np.isfinite(P)) for P in paths):
        apart, out["min_separation"] = _separation_violations(paths, strays, c["min_separation"], tol)
        viol += [dict(x, agent=x["agents"][0]) for x in apart]
    return {"feasible": not viol, "violations": viol, **out}


def _check_panda(c, cols, X, tol):
    """The Panda: ``check_panda`` (Franka's joint limits and velocity limits), Franka's acceleration limits on
    the second differences, the start, the CSV camera pose against this file's forward kinematics, and
    the camera's exact clearance from the object along every chord between camera positions (no camera
    inside)."""
    Q = _columns(cols, X, tuple(f"q{i}" for i in range(1, 8)))
    viol = list(ic.check_panda(Q, c["dt"], c["v_max"], c["q_min"], c["q_max"], tol=tol)["violations"])
    if not np.all(np.isfinite(X)):
        return {"feasible": False, "violations": [dict(v, agent=0) for v in viol], "min_clearance": float("nan")}
    if len(Q) != c["horizon"]:
        viol.append(_violation("shape", 0, len(Q), c["horizon"], np.inf))
    bound = np.asarray(c["a_max"]) * c["dt"] ** 2
    d2 = np.abs(np.diff(Q, 2, axis=0))
    viol += [_violation("acceleration", t + 1, d2[t, j], bound[j], d2[t, j] / bound[j] - 1, joint=int(j))
             for t, j in zip(*np.nonzero(d2 > bound * (1 + tol)))]
    off, near = np.abs(Q[0] - np.asarray(c["start"])), tol * np.asarray(c["v_max"]) * c["dt"]
    viol += [_violation("start", 0, off[j], near[j], off[j] / near[j] - 1, joint=int(j))
             for j in np.flatnonzero(off > near)]
    P, R = panda_camera(Q, c["camera_offset"])
    pose = _columns(cols, X, DRONE_COLUMNS)
    miss = np.linalg.norm(pose[:, :3] - P, axis=1)
    viol += _excess("camera_position", miss, 1e-6 + tol * c["clearance"], 0.0)
    viol += _excess("camera_rotation", _rotation_gap(ic.quat_to_rot(pose[:, 3:]), R), 1e-5, 0.0)
    room_viol, room = _clearance(P, np.zeros(len(P) - 1), c["V"], c["F"], c["clearance"], tol)
    viol += room_viol
    return {"feasible": not viol, "violations": [dict(v, agent=0) for v in viol], "min_clearance": room}


def check(problem: ZooProblem, columns, states, tol: float = 1e-3) -> dict:
    """The independent verdict of a trajectory of ``problem`` read from the planner's CSV.

    ``columns``: the state column names (after ``t``, without ``agent``); ``states``: (T, w), or (A, T, w)
    for a fleet (A = 1 may come either way). Returns ``feasible``, ``violations`` (dicts with
    ``constraint``, ``step`` (waypoint, or chord k -> k+1), ``amount`` (relative excess), ``value``,
    ``bound``, ``agent``) and ``min_clearance`` (exact least distance from the mesh over waypoints and chords;
    for the multirotor, less each chord's curve stray |a| dt^2 / 8).

    - drone (per agent): ``independent_check.check_drone`` (steps, turns, unit quaternions, exact clearance at
      waypoints and along chords, no waypoint inside by winding number, start) and the zones along chords;
    - multirotor (per agent): knot steps horizontally <= max_speed dt and vertically <= climb dt (1 + tol);
      with the CSV's vx, vy, vz: speeds, climb rates, accelerations |v_{k+1} - v_k| / dt, at rest at the
      start (and end unless end_free), and that the knots are those of one quadratic B-spline
      (p_{k+1} - p_k = dt (v_k + v_{k+1}) / 2); without them the second differences of the knots / dt^2;
      yaw and pitch rates, the gimbal range, the quaternion equal to the gimbal's rotation of yaw and pitch
      (within 1e-5 rad); clearance along chords less each chord's stray, no knot inside;
    - zones (drone and multirotor): a keep-out cylinder decided EXACTLY per chord (the roots of the
      quadratic in the segment parameter, not sampling: :func:`_cylinder_overlap`; for the multirotor the
      cylinder grown by the chord's stray, which contains the curve's sweep); the geofence by GEOS (the
      chord covered by the polygon, its exact distance to the polygon's boundary and its endpoints' heights
      at least the stray); only the reported depths are sampled (65 points a chord);
    - fleets: every two agents at least ``min_separation (1 - tol)`` apart at every step and along every
      linearly interpolated step (exact closest approach; less both strays for the multirotor);
    - panda: ``independent_check.check_panda`` with Franka's limits, Franka's acceleration limits, the
      start, the CSV's camera pose against :func:`panda_camera`, the camera's exact clearance from the
      object along the chords between camera positions, no camera inside.
    """
    cols = [str(n).lower() for n in columns]
    X = np.asarray(states, dtype=float)
    if problem.robot == "panda":
        return _check_panda(problem.check, cols, X[0] if X.ndim == 3 else X, tol)
    return _check_vehicles(problem, cols, X, tol)


# ============================================================================================ problems

def _num(x) -> float:
    """A float rounded to 6 significant digits (as written into the arguments, so the checker and the
    planner read the same bound)."""
    return float(f"{float(x):.6g}")


def _setting(extent, rng, horizon):
    """A request's stand-off (2-30 % of the extent), clearance (half of it, the planner's default), drone step
    bound and multirotor speeds (2-5 % of the extent per step; climb 30-60 % and acceleration 30-100 % of the
    speed per second), yaw rate and gimbal range (the defaults, or 0.3 rad/s and -60..20 degrees)."""
    standoff = _num(rng.uniform(0.02, 0.30) * extent)
    speed = _num(rng.uniform(0.02, 0.05) * extent)
    custom_yaw, custom_gimbal = rng.random() < 0.4, rng.random() < 0.4
    return {"extent": extent, "horizon": horizon, "standoff": standoff, "clearance": CLEARANCE_SHARE * standoff,
            "max_step": speed, "max_speed": speed, "max_climb_rate": _num(speed * rng.uniform(0.3, 0.6)),
            "max_accel": _num(speed * rng.uniform(0.3, 1.0)), "max_yaw_rate": 0.3 if custom_yaw else YAW_RATE,
            "custom_yaw": custom_yaw, "gimbal_deg": (-60.0, 20.0) if custom_gimbal else GIMBAL_DEG,
            "custom_gimbal": custom_gimbal}


def _zones(s: Structure, radius, st, rng):
    """Zones an orbit of ``radius`` about the structure's axis keeps: a keep-out cylinder round the base (up
    to 20-35 % of the height, radius the base's plus 0-30 % and the clearance) and a geofence (a star
    polygon of 5-9 vertices whose inscribed circle clears the orbit by 5 % of the extent; z from 10-18 % of
    the height, above the ground, to well above the top). Returns (zones, (z_lo, z_hi)): the heights an
    orbit may use, 2 % of the extent inside the cylinder's top and the ceiling."""
    centre, _, zmin, zmax = _footprint(s.V)
    H, E, c = zmax - zmin, st["extent"], st["clearance"]
    top = zmin + rng.uniform(0.2, 0.35) * H
    low = s.V[s.V[:, 2] <= top, :2]
    r_base = float(np.max(np.linalg.norm(low - centre, axis=1))) if len(low) else 0.05 * E
    cylinder = {"center": [float(v) for v in centre + rng.normal(0, 0.01 * E, 2)],
                "radius": float(r_base * rng.uniform(1.0, 1.3) + c), "z": [float(zmin - 0.1 * H - c), float(top)]}
    k = int(rng.integers(5, 10))
    rho = (radius + 0.05 * E) / np.cos(np.pi / k) * rng.uniform(1.0, 1.4, k)
    a = rng.uniform(0, 2 * np.pi) + 2 * np.pi * np.arange(k) / k
    polygon = (centre + np.c_[rho * np.cos(a), rho * np.sin(a)]).tolist()
    floor, ceiling = zmin + rng.uniform(0.1, 0.18) * H, zmax + 0.5 * H + 2 * c + 0.1 * E
    zones = {"keep_out": [cylinder], "geofence": {"polygon": polygon, "z": [float(floor), float(ceiling)]}}
    return zones, (top + 0.02 * E, ceiling - 0.02 * E)


def _files(s: Structure, fmt, zones, start=None):
    """(files, leading arguments, structure as written): the mesh file, and with zones or a start a spec
    naming it (``domain: {mesh: ...}``, ``keep_out``, ``geofence``, ``robot.start``)."""
    mesh, content, s = _mesh_file(s, fmt)
    files = {mesh: content}
    if zones is None and start is None:
        return files, [mesh], s
    spec = {"domain": {"mesh": mesh}}
    if zones is not None:
        spec["keep_out"] = [{"cylinder": z} for z in zones["keep_out"]]
        spec["geofence"] = zones["geofence"]
    if start is not None:
        spec["robot"] = {"start": np.asarray(start, dtype=float).tolist()}
    files["spec.yaml"] = _spec_text(spec)
    return files, ["--spec", "spec.yaml"], s


def _orbit_radius(s: Structure, st, extra=0.0):
    """The witness orbit's radius: the largest horizontal distance of a vertex from the axis, 1.5 clearances,
    2 % of the extent and ``extra``."""
    return _footprint(s.V)[1] + 1.5 * st["clearance"] + 0.02 * st["extent"] + extra


def _heights(s: Structure, st, agents):
    """Orbit heights for a fleet: 2 clearances apart about the structure's mid-height."""
    _, _, zmin, zmax = _footprint(s.V)
    return (zmin + zmax) / 2 + 2 * st["clearance"] * (np.arange(agents) - (agents - 1) / 2)


def _common_check(s: Structure, mesh, st, zones, agents):
    """The checker's entries shared by drones and multirotors."""
    return {"mesh": mesh, "V": s.V, "F": s.F, "clearance": st["clearance"], "zones": zones, "agents": agents,
            "min_separation": st["clearance"], "horizon": st["horizon"], "start": None}


def _drone_problem(name, structure, s, fmt, st, zones=None, band=None, agents=None, seeds=(0,), tags=None):
    """A drone problem (``agents`` None: one drone; else a fleet of that many, ``--agents`` given) with an
    orbit witness (:func:`_drone_orbit`): a helix through ``band`` (default the structure's height), or for
    a fleet one circle per agent 2 clearances apart in height and 2 pi / A apart in phase."""
    files, head, s = _files(s, fmt, zones)
    T, radius = st["horizon"], _orbit_radius(s, st)
    centre, _, zmin, zmax = _footprint(s.V)
    if agents is None:
        lo, hi = band if band is not None else (zmin + 0.1 * (zmax - zmin), zmax)
        witness = _drone_orbit(centre, radius, lo, hi, T, st["max_step"])
    else:
        witness = np.stack([_drone_orbit(centre, radius, z, z, T, st["max_step"], 2 * np.pi * a / agents)
                            for a, z in enumerate(_heights(s, st, agents))])
        witness = witness[0] if agents == 1 else witness  # one agent's CSV has no agent column
    args = [*head, "--robot", "drone", "--horizon", str(T), "--standoff", repr(st["standoff"]),
            "--max-step", repr(st["max_step"])]
    if T == 100 and agents is None and zones is None:  # the drone target: T = 100, 20,000 samples
        args += ["--samples", "20000"]
    if agents is not None:
        args += ["--agents", str(agents)]
    chk = _common_check(s, next(iter(files)), st, zones, agents or 1)
    chk.update(max_step=st["max_step"], max_turn=MAX_TURN)
    return ZooProblem(name=name, klass=f"drone-{structure}", robot="drone", files=files, args=args,
                      witness=witness, witness_columns=DRONE_COLUMNS, dt=1.0, check=chk, seeds=seeds,
                      tags={"structure": structure, "extent": st["extent"], "format": fmt, **(tags or {})})


def _multirotor_bounds(st):
    """The multirotor's bounds as the checker reads them (dt = 1 s; rates in rad/s, gimbal in rad)."""
    return {"dt": 1.0, "max_speed": st["max_speed"], "max_climb_rate": st["max_climb_rate"],
            "max_accel": st["max_accel"], "max_yaw_rate": st["max_yaw_rate"], "max_pitch_rate": YAW_RATE,
            "gimbal_pitch": tuple(np.radians(st["gimbal_deg"])), "end_free": False}


def _multirotor_problem(name, structure, s, fmt, st, zones=None, band=None, agents=None, tags=None):
    """A multirotor problem (``--dt 1`` and explicit speed, climb and acceleration bounds) with an orbit
    witness (:func:`_multirotor_orbit`): a rising helix within ``band`` (default the structure's height), or
    for a fleet one level circle per agent 2 clearances apart in height, 2 pi / A apart in phase. The orbit
    radius adds a quarter of max_accel dt^2, more than a curve strays from its chords."""
    files, head, s = _files(s, fmt, zones)
    b = _multirotor_bounds(st)
    T, radius = st["horizon"], _orbit_radius(s, st, 0.25 * st["max_accel"])
    centre, _, zmin, zmax = _footprint(s.V)
    if agents is None:
        lo, hi = band if band is not None else (zmin + 0.1 * (zmax - zmin), zmax)
        witness = _multirotor_orbit(centre, radius, lo, hi - lo, T, 1.0, b)
    else:
        witness = np.stack([_multirotor_orbit(centre, radius, z, 0.0, T, 1.0, b, phase=2 * np.pi * a / agents)
                            for a, z in enumerate(_heights(s, st, agents))])
        witness = witness[0] if agents == 1 else witness
    args = [*head, "--robot", "multirotor", "--horizon", str(T), "--standoff", repr(st["standoff"]), "--dt", "1",
            "--max-speed", repr(st["max_speed"]), "--max-climb-rate", repr(st["max_climb_rate"]),
            "--max-accel", repr(st["max_accel"])]
    if st["custom_yaw"]:
        args += ["--max-yaw-rate", repr(st["max_yaw_rate"])]
    if st["custom_gimbal"]:
        args += [f"--gimbal-pitch={st['gimbal_deg'][0]:g},{st['gimbal_deg'][1]:g}"]
    if agents is not None:
        args += ["--agents", str(agents)]
    chk = _common_check(s, next(iter(files)), st, zones, agents or 1)
    chk.update(b)
    return ZooProblem(name=name, klass=f"multirotor-{structure}", robot="multirotor", files=files, args=args,
                      witness=witness, witness_columns=MULTIROTOR_COLUMNS, dt=1.0, check=chk,
                      tags={"structure": structure, "extent": st["extent"], "format": fmt, **(tags or {})})


def _class_problems(ci, structure, draw=0):
    """The 16 problems of one structure class on 11 structures (extents spread over 0.05-2000, formats
    cycling): 4 drone (5 seeds), 2 multirotor, 2 multirotor-zones with their drone-zones pairs, drone fleets
    of 3 and 1 on 2 structures, a multirotor fleet of 3 and 1 on one."""
    extents = [float(e) for e in np.random.default_rng([11, ci, *([draw] if draw else [])]).permutation(EXTENTS)]
    tail = f"/h{draw}" if draw else ""

    def make(j):
        rng = np.random.default_rng([ci, j, *([1000 + draw] if draw else [])])
        return _scaled(GENERATORS[structure](rng), extents[j], rng), rng, FORMATS[(ci + j) % 3]

    out = []
    for j in range(4):
        s, rng, fmt = make(j)
        st = _setting(extents[j], rng, 60 if j == 3 else 100)
        out.append(_drone_problem(f"structure/{structure}/drone/{j}{tail}", structure, s, fmt, st, seeds=DRONE_SEEDS))
    for j in range(4, 8):
        s, rng, fmt = make(j)
        st = _setting(extents[j], rng, int(rng.choice([30, 50, 100])))
        if j >= 6:
            out.append(_multirotor_problem(f"structure/{structure}/multirotor/{j}{tail}", structure, s, fmt, st))
            continue
        zones, band = _zones(s, _orbit_radius(s, st, 0.25 * st["max_accel"]), st, rng)
        pair = {"pair": f"{structure}/{j}{tail}", "zones": True}
        out.append(_multirotor_problem(f"structure/{structure}/multirotor-zones/{j}{tail}", structure, s, fmt, st,
                                       zones, band, tags=pair))
        out.append(_drone_problem(f"structure/{structure}/drone-zones/{j}{tail}", structure, s, fmt, st, zones, band,
                                  tags=pair))
    for j, robot in ((8, "drone"), (9, "drone"), (10, "multirotor")):
        s, rng, fmt = make(j)
        st = _setting(extents[j], rng, FLEET_T)
        build = _drone_problem if robot == "drone" else _multirotor_problem
        for agents in (3, 1):
            out.append(build(f"structure/{structure}/{robot}-fleet{agents}/{j}{tail}", structure, s, fmt, st,
                             agents=agents, tags={"fleet": f"{structure}/{j}{tail}", "agents": agents}))
    return out


def _table_boxes(rng, table):
    """1-4 boxes (sides 6-20 cm, 5-30 cm tall) standing on the table top z = 0 in front of the arm (centres
    0.4-0.7 m ahead, within 0.3 m sideways, each turned about z), with a 3 cm table slab under them when
    ``table``: (V, F) in the base frame, metres."""
    parts = []
    for _ in range(rng.integers(1, 5)):
        half = np.r_[rng.uniform(0.03, 0.1, 2), 0.0]
        h = rng.uniform(0.05, 0.3)
        box = _box(-half, half + [0, 0, h])
        parts.append(_moved(box, _rot_z(rng.uniform(0, np.pi)), (rng.uniform(0.4, 0.7), rng.uniform(-0.3, 0.3), 0)))
    if table:
        parts.append(_box([0.25, -0.45, -0.03], [0.85, 0.45, 0.0]))
    return _concat(parts)


def _panda_problem(i) -> ZooProblem:
    """A Panda problem: boxes on a table (:func:`_table_boxes`) written in an object frame placed by
    ``robot.object_pose`` (a turn about z and a shift), stand-off 8-16 cm. Witness: the ready pose held
    (problem 0) or a slow sweep (:func:`_panda_sweep`); boxes are redrawn until the camera's chords clear
    them by 1.5 clearances."""
    rng = np.random.default_rng([7, i])
    T = (40, 60, 100, 50, 80, 30)[i]
    standoff = _num(rng.uniform(0.08, 0.16))
    clearance = CLEARANCE_SHARE * standoff
    Q = np.tile(PANDA_READY, (T, 1)) if i == 0 else _panda_sweep(rng, T)
    P, R = panda_camera(Q)
    for _ in range(100):
        V, F = _table_boxes(rng, table=i % 2 == 0)
        if ic.segments_mesh_distance(P[:-1], P[1:], V, F).min() >= 1.5 * clearance:
            break
    else:
        raise RuntimeError(f"panda problem {i}: no box layout clears the witness")
    gamma = rng.uniform(-np.pi, np.pi)
    pose = np.r_[V[:, 0].mean(), V[:, 1].mean(), 0.0, np.cos(gamma / 2), 0.0, 0.0, np.sin(gamma / 2)]
    Rz = ic.quat_to_rot(pose[3:])
    fmt = FORMATS[i % 3]
    V_obj = (V - pose[:3]) @ Rz
    name, content, obj = _mesh_file(Structure(V_obj, F, V_obj, F, None), fmt)
    spec = {"domain": {"mesh": name},
            "robot": {"object_pose": pose.tolist(), "dt": PANDA_DT, "camera_offset": list(PANDA_CAMERA)},
            "sampling": {"standoff": standoff}}
    if i % 2:
        spec["utility"] = [{"type": "uniform", "weight": 0.1},
                           {"type": "cone", "direction": [0, 0, 1], "half_angle": 0.4, "weight": 1.0}]
    chk = {"mesh": name, "V": obj.V @ Rz.T + pose[:3], "F": F, "clearance": clearance, "dt": PANDA_DT,
           "q_min": PANDA_Q_MIN, "q_max": PANDA_Q_MAX, "v_max": PANDA_V_MAX, "a_max": PANDA_A_MAX,
           "camera_offset": PANDA_CAMERA, "start": PANDA_READY, "horizon": T, "object_pose": pose}
    witness = np.c_[Q, P, rotation_to_quat(R)]
    return ZooProblem(name=f"structure/table/panda/{i}", klass="panda-table", robot="panda",
                      files={name: content, "spec.yaml": _spec_text(spec)},
                      args=["--spec", "spec.yaml", "--robot", "panda", "--horizon", str(T)], witness=witness,
                      witness_columns=PANDA_COLUMNS, dt=PANDA_DT, check=chk,
                      tags={"structure": "table", "format": fmt, "sweep": i != 0})


def _infeasible(name, robot, files, args, reason, tags):
    """A problem no plan can satisfy (exit 2 before solving, the error naming ``reason``)."""
    return ZooProblem(name=name, klass=f"{robot}-infeasible", robot=robot, files=files, args=args, witness=None,
                      witness_columns=DRONE_COLUMNS if robot == "drone" else MULTIROTOR_COLUMNS, dt=1.0,
                      check={"mesh": next(iter(files))}, expect="infeasible", reason=reason, tags=tags)


def _zone_start(s: Structure, st, zones):
    """A start (3,) inside the keep-out cylinder (widened to the base's radius plus 3 clearances), inside the
    fence, above its floor, at least 1.5 clearances from the mesh and outside it; the zones changed to match."""
    centre, _, zmin, _ = _footprint(s.V)
    cyl, fence = zones["keep_out"][0], zones["geofence"]
    top, c = cyl["z"][1], st["clearance"]
    low = s.V[s.V[:, 2] <= top, :2]
    r_base = float(np.max(np.linalg.norm(low - centre, axis=1))) if len(low) else 0.0
    cyl.update(center=[float(v) for v in centre], radius=r_base + 3 * c)
    z = (fence["z"][0] + top) / 2
    a = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    ring = np.c_[centre + (r_base + 2 * c) * np.c_[np.cos(a), np.sin(a)], np.full(64, z)]
    ok = (ic.segments_mesh_distance(ring, ring, s.V, s.F) >= 1.5 * c) & (ic.winding_number(ring, s.V, s.F) < 0.5)
    ok &= shapely.contains_xy(shapely.Polygon(fence["polygon"]), ring[:, 0], ring[:, 1])
    assert ok.any() and fence["z"][0] < z < top, "no start inside the keep-out zone"
    return ring[np.argmax(ok)]


def _infeasible_problems():
    """Four set-ups no plan can satisfy, on boxes of extent 20: a drone starting inside a box, a drone
    starting 0.3 clearances above the top, a multirotor starting inside the keep-out cylinder, and a fleet
    of three drones two of whose starts are half the minimum separation apart. ``reason`` is a word of the
    planner's error message (each run once with a tiny --max-iter: exit 2, "robot.start ... is inside the
    body", "... closer than the clearance", "... lies inside a keep-out zone or outside the geofence",
    "agents 0 and 1 start ... apart, closer than --min-separation")."""
    rng = np.random.default_rng(99)
    s = _scaled(_boxes(rng), 20.0, rng)
    st = _setting(20.0, rng, 30)
    c = st["clearance"]
    assert ic.winding_number(s.inside[None], s.V, s.F)[0] > 0.5
    top = s.V[np.argmax(s.V[:, 2])] + [0.0, 0.0, 0.3 * c]
    radius = _orbit_radius(s, st, 0.25 * st["max_accel"])
    zones, _ = _zones(s, radius, st, rng)
    zone_start = _zone_start(s, st, zones)
    centre, _, zmin, zmax = _footprint(s.V)
    z = (zmin + zmax) / 2
    fleet = [[centre[0] + radius, centre[1], z], [centre[0] + radius, centre[1] + 0.5 * c, z],
             [centre[0] - radius, centre[1], z]]
    drone = ["--robot", "drone", "--horizon", "30", "--standoff", repr(st["standoff"]), "--max-step",
             repr(st["max_step"])]
    multirotor = ["--robot", "multirotor", "--horizon", "30", "--standoff", repr(st["standoff"]), "--dt", "1",
                  "--max-speed", repr(st["max_speed"])]
    cases = [("start-inside", "drone", None, s.inside, drone, "inside"),
             ("start-too-near", "drone", None, top, drone, "clearance"),
             ("start-in-keep-out", "multirotor", zones, zone_start, multirotor, "keep-out"),
             ("fleet-starts-too-close", "drone", None, fleet, drone + ["--agents", "3"], "apart")]
    out = []
    for variant, robot, zz, start, args, reason in cases:
        files, head, _ = _files(s, "stl", zz, start)
        out.append(_infeasible(f"structure/boxes/infeasible-{variant}/0", robot, files, [*head, *args], reason,
                               {"structure": "boxes", "extent": 20.0, "format": "stl"}))
    return out


def problems(certify: bool = True, draw: int = 0) -> list[ZooProblem]:
    """Every structure problem, deterministic (fixed seeds). With ``certify`` each feasible problem's witness
    is checked by :func:`check` (an AssertionError names the first that fails). ``draw`` > 0: a hold-out set,
    the structure classes' problems drawn afresh (other structures, extents and settings)."""
    if draw:
        out = [p for ci, structure in enumerate(CLASSES) for p in _class_problems(ci, structure, draw)]
        for p in out if certify else ():
            r = check(p, p.witness_columns, p.witness)
            assert r["feasible"], (p.name, r["violations"][:3])
        return out
    out = [p for ci, structure in enumerate(CLASSES) for p in _class_problems(ci, structure)]
    out += [_panda_problem(i) for i in range(6)]
    if certify:
        for p in out:  # every problem so far expects a plan
            r = check(p, p.witness_columns, p.witness)
            assert r["feasible"], (p.name, r["violations"][:3])
    return out + _infeasible_problems()
