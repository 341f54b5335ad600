"""Procedurally generate four inspection structures as binary STL files.

Run from the repository root::

    python sample_meshes/make_structures.py [--out DIR]

``DIR`` defaults to the folder of this script. Every structure is built only
from ``trimesh.creation`` primitives. Each body (tower, blade, member, ...) is
a closed, watertight mesh with outward normals (positive volume); the bodies
of a structure are joined with ``trimesh.util.concatenate`` (no boolean
operations), so bodies overlap or touch where they join and the combined file
is not one watertight solid. The output is deterministic (same bytes on every
run, no randomness, zeroed STL header).

All sizes are in metres, z is up, and the ground is the plane z = 0 wherever a
structure stands on the ground (all but the submarine).

``wind_turbine.stl`` (~148 m tall, 1,584 faces)
    Tapered tower (cone frustum) 100 m tall on the z axis, radius 3 m at the
    base and 2 m at the top; nacelle box 12 x 4 x 4 m on top (x from -4 to
    8 m, z from 100 to 104 m); spherical hub, radius 2 m, centred at
    (9.5, 0, 102) at the nacelle front (+x); three blades 45 m long, flat
    tapered boards 3 m wide at the root to 1 m at the tip and 0.6 m thick,
    lying in the plane x = 9.5 m, rotated 0/120/240 degrees about the x axis
    (blade 0 points straight up; root 1 m and tip 46 m from the hub centre).
    Bounds x -4..11.5, y -40.1..40.1, z 0..148.

``submarine.stl`` (100 m long, 4,156 faces)
    Capsule hull 100 m long along x (bow at +x), radius 5 m, centred at the
    origin; sail (conning tower) box 12 x 3 x 7 m on top, forward of the
    middle (x from 14 to 26 m, z from 4 to 11 m); at the stern
    (x from -47 to -42 m) two stern planes (horizontal fins, 0.4 m thick,
    out to |y| = 9 m) and a rudder of two vertical fins (0.4 m thick, out to
    |z| = 9 m). Bounds x -50..50, y -9..9, z -9..11. No ground.

``portal_frame.stl`` (13 x 1 x 11.2 m, 36 faces)
    Two square columns 1 x 1 x 10 m with centres at x = -6 and x = 6 m
    (12 m apart) and a top beam 13 x 1 x 1.2 m lying across their tops
    (z from 10 to 11.2 m), flush with the outer column faces.

``truss_bridge.stl`` (40 m span, 6 m wide, 5 m truss height, 528 faces)
    Pratt truss through-bridge along x, centred on x = y = 0. Member
    centrelines define the geometry: two side trusses in the planes
    y = -3 and y = 3 m, each with a bottom chord (z = 0.4 m) and a top chord
    (z = 5.4 m) from x = -20 to 20 m, verticals every 5 m (9 per truss) and
    one diagonal per panel sloping down towards mid-span; all members are
    boxes with a 0.4 x 0.4 m section (chords lengthened by 0.2 m at each end
    to close the corners). Deck slab 40 x 6 x 0.3 m (z from 0 to 0.3 m) and
    cross beams (0.4 x 0.4 m) between the top chords every 10 m. Outer
    bounds x -20.2..20.2, y -3.2..3.2, z 0..5.6.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh
from trimesh import creation, transformations

HERE = Path(__file__).resolve().parent


# --------------------------------------------------------------------- helpers
def finish(body: trimesh.Trimesh, name: str) -> trimesh.Trimesh:
    """Check one body: watertight, consistently wound, outward normals (volume > 0)."""
    trimesh.repair.fix_normals(body)
    if not body.is_watertight:
        raise RuntimeError(f"{name}: body is not watertight")
    if not body.is_winding_consistent:
        raise RuntimeError(f"{name}: body winding is not consistent")
    if not body.volume > 0:
        raise RuntimeError(f"{name}: body volume {body.volume} is not positive")
    return body


def box(extents, center) -> trimesh.Trimesh:
    """Axis-aligned box with the given extents (x, y, z) centred at ``center``."""
    return creation.box(extents=extents, transform=transformations.translation_matrix(center))


def member(a, b, size, extend: float = 0.0) -> trimesh.Trimesh:
    """A straight member: a box of length |b - a| (+ ``extend`` at each end) aligned from a to b.

    ``size`` is the side of a square section, or ``(width, depth)``. The
    section is oriented deterministically: its ``width`` side lies along the
    global y axis for members in an x-z plane (truss members), and along z for
    members parallel to y (cross beams).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    width, depth = (size, size) if np.isscalar(size) else size
    d = b - a
    length = float(np.linalg.norm(d))
    if length <= 0:
        raise ValueError("member end points coincide")
    u = d / length
    ref = np.array([0.0, 1.0, 0.0])
    if abs(u @ ref) > 0.9:
        ref = np.array([0.0, 0.0, 1.0])
    v = ref - (ref @ u) * u
    v /= np.linalg.norm(v)
    w = np.cross(u, v)  # right-handed frame: det = +1, volume stays positive
    transform = np.eye(4)
    transform[:3, :3] = np.column_stack([u, v, w])
    transform[:3, 3] = (a + b) / 2.0
    return creation.box(extents=(length + 2.0 * extend, width, depth), transform=transform)


def combine(parts: list[tuple[str, trimesh.Trimesh]]) -> tuple[trimesh.Trimesh, list[dict]]:
    """Check every body, then concatenate; returns the mesh and per-body check results."""
    report = []
    bodies = []
    for name, body in parts:
        finish(body, name)
        report.append({"name": name, "faces": len(body.faces), "watertight": bool(body.is_watertight),
                       "volume": float(body.volume)})
        bodies.append(body)
    return trimesh.util.concatenate(bodies), report


# ------------------------------------------------------------------ structures
def wind_turbine() -> tuple[trimesh.Trimesh, list[dict]]:
    tower_h, r_base, r_top = 100.0, 3.0, 2.0
    tower = creation.cylinder(radius=r_base, height=tower_h, sections=64)
    v = tower.vertices.copy()
    v[:, 2] += tower_h / 2.0  # base on the ground (z = 0)
    top = v[:, 2] > tower_h / 2.0
    v[top, :2] *= r_top / r_base  # cone frustum: shrink the top ring
    tower.vertices = v

    nacelle_len, nacelle_w, nacelle_h = 12.0, 4.0, 4.0
    nacelle_x0 = -4.0  # rear end; the nacelle overhangs the tower forward
    hub_z = tower_h + nacelle_h / 2.0
    nacelle = box((nacelle_len, nacelle_w, nacelle_h), (nacelle_x0 + nacelle_len / 2.0, 0.0, hub_z))

    hub_r = 2.0
    hub_x = nacelle_x0 + nacelle_len + 1.5  # sphere centre 1.5 m ahead of the nacelle front
    hub = creation.icosphere(subdivisions=3, radius=hub_r)
    hub.apply_translation((hub_x, 0.0, hub_z))
    hub_center = np.array([hub_x, 0.0, hub_z])

    parts = [("tower", tower), ("nacelle", nacelle), ("hub", hub)]
    blade_len, root_w, tip_w, thick, root_r = 45.0, 3.0, 1.0, 0.6, 1.0
    for k, angle in enumerate((0.0, 120.0, 240.0)):
        blade = creation.box(extents=(thick, root_w, blade_len))
        bv = blade.vertices.copy()
        tip = bv[:, 2] > 0
        bv[tip, 1] *= tip_w / root_w  # taper the width towards the tip
        bv[:, 2] += root_r + blade_len / 2.0  # root 1 m from the hub centre (inside the hub)
        bv += hub_center
        blade.vertices = bv
        blade.apply_transform(transformations.rotation_matrix(np.radians(angle), (1.0, 0.0, 0.0), point=hub_center))
        parts.append((f"blade_{k}", blade))
    return combine(parts)


def submarine() -> tuple[trimesh.Trimesh, list[dict]]:
    length, radius = 100.0, 5.0
    # capsule height is the distance between the hemisphere centres; its axis is z
    hull = creation.capsule(height=length - 2.0 * radius, radius=radius, count=[64, 32])
    hull.apply_transform(transformations.rotation_matrix(np.pi / 2.0, (0.0, 1.0, 0.0)))  # z axis -> x axis

    sail = box((12.0, 3.0, 7.0), (20.0, 0.0, 4.0 + 3.5))  # x 14..26, z 4..11 (root inside the hull)

    fin_x, fin_chord, fin_t = -44.5, 5.0, 0.4  # x -47..-42, where the hull is still ~5 m in radius
    root, tip = 4.5, 9.0  # fin roots 0.5 m inside the hull surface, tips 4 m outside it
    span, mid = tip - root, (tip + root) / 2.0
    parts = [
        ("hull", hull),
        ("sail", sail),
        ("stern_plane_port", box((fin_chord, span, fin_t), (fin_x, mid, 0.0))),
        ("stern_plane_starboard", box((fin_chord, span, fin_t), (fin_x, -mid, 0.0))),
        ("rudder_upper", box((fin_chord, fin_t, span), (fin_x, 0.0, mid))),
        ("rudder_lower", box((fin_chord, fin_t, span), (fin_x, 0.0, -mid))),
    ]
    return combine(parts)


def portal_frame() -> tuple[trimesh.Trimesh, list[dict]]:
    col_w, col_h, spacing = 1.0, 10.0, 12.0
    beam = (13.0, 1.0, 1.2)
    parts = [
        ("column_left", box((col_w, col_w, col_h), (-spacing / 2.0, 0.0, col_h / 2.0))),
        ("column_right", box((col_w, col_w, col_h), (spacing / 2.0, 0.0, col_h / 2.0))),
        ("beam", box(beam, (0.0, 0.0, col_h + beam[2] / 2.0))),
    ]
    return combine(parts)


def truss_bridge() -> tuple[trimesh.Trimesh, list[dict]]:
    span, width, height = 40.0, 6.0, 5.0
    panel, sec, deck_t = 5.0, 0.4, 0.3
    z_bot = deck_t + 0.1  # bottom chord centreline: chord rests 0.1 m into the deck
    z_top = z_bot + height
    xs = np.linspace(-span / 2.0, span / 2.0, int(round(span / panel)) + 1)
    n_panels = len(xs) - 1

    parts = [("deck", box((span, width, deck_t), (0.0, 0.0, deck_t / 2.0)))]
    for side, y in (("south", -width / 2.0), ("north", width / 2.0)):
        parts.append((f"{side}_bottom_chord", member((xs[0], y, z_bot), (xs[-1], y, z_bot), sec, extend=sec / 2.0)))
        parts.append((f"{side}_top_chord", member((xs[0], y, z_top), (xs[-1], y, z_top), sec, extend=sec / 2.0)))
        for i, x in enumerate(xs):
            parts.append((f"{side}_vertical_{i}", member((x, y, z_bot), (x, y, z_top), sec)))
        for i in range(n_panels):
            # Pratt: diagonals run from the top chord at the outer end of a panel
            # down to the bottom chord at its inner end (towards mid-span)
            if i < n_panels // 2:
                a, b = (xs[i], y, z_top), (xs[i + 1], y, z_bot)
            else:
                a, b = (xs[i], y, z_bot), (xs[i + 1], y, z_top)
            parts.append((f"{side}_diagonal_{i}", member(a, b, sec)))
    for x in np.arange(-span / 2.0, span / 2.0 + 1e-9, 10.0):
        parts.append((f"cross_beam_x{x:+.0f}", member((x, -width / 2.0, z_top), (x, width / 2.0, z_top), sec)))
    return combine(parts)


STRUCTURES = {
    "wind_turbine.stl": wind_turbine,
    "submarine.stl": submarine,
    "portal_frame.stl": portal_frame,
    "truss_bridge.stl": truss_bridge,
}


# ------------------------------------------------------------------------ main
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE, help="output folder (default: the folder of this script)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    for filename, build in STRUCTURES.items():
        mesh, report = build()
        if len(mesh.faces) > 20000:
            raise RuntimeError(f"{filename}: {len(mesh.faces)} faces (limit ~20,000)")
        path = args.out / filename
        path.write_bytes(trimesh.exchange.stl.export_stl(mesh))

        loaded = trimesh.load(str(path), file_type="stl")  # read it back to check the file
        if len(loaded.faces) != len(mesh.faces) or not np.allclose(loaded.bounds, mesh.bounds, atol=1e-4):
            raise RuntimeError(f"{filename}: the file read back does not match the mesh written")
        lo, hi = loaded.bounds
        print(f"{filename}: {len(loaded.faces)} faces, {path.stat().st_size} bytes, "
              f"bounds min ({lo[0]:.3f}, {lo[1]:.3f}, {lo[2]:.3f}) max ({hi[0]:.3f}, {hi[1]:.3f}, {hi[2]:.3f}) m, "
              f"{len(report)} bodies, all watertight with positive volume")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
