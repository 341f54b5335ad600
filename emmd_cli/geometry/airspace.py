"""Where a robot may be: outside every keep-out zone and inside the geofence (:mod:`emmd_cli.geometry.zones`).

:func:`from_spec` builds it from a spec's ``keep_out`` and ``geofence`` (InputError for a shape that does not
fit the domain's dimension or a polygon that is not simple).

``room(X) -> (r, grad)``: the smallest of the signed distances to the zones (positive outside) and to the
fence (positive inside), so a point is allowed where r >= 0. Lengths in domain units.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.kernels.polygon import boxes_signed
from emmd_cli.geometry.zones import Box, Cylinder, MeshZone, Prism, Zone, check_polygon, polygon_leaves


CROSSING_SAMPLES = 17  # points per segment where the zone barrier looks for a segment deep in a zone


@dataclass(frozen=True)
class Airspace:
    zones: tuple[Zone, ...] = ()
    fence: Prism | None = None

    def parts(self) -> list[tuple[str, object]]:
        """Each zone's room (``keep_out[i]``, its signed distance) and the fence's (``geofence``, minus its
        signed distance): (name, X -> (r, grad)), positive where a point is free of that part."""
        out = [(f"keep_out[{i}]", z.signed) for i, z in enumerate(self.zones)]
        if self.fence is not None:
            def inside(X, f=self.fence):
                d, g = f.signed(X)
                return -d, -g
            out.append(("geofence", inside))
        return out

    @cached_property
    def _boxes(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The boxes' corners stacked (K, d) when there are several (one kernel call for all), else None."""
        boxes = [z for z in self.zones if isinstance(z, Box)]
        return (np.array([b.lo for b in boxes], float), np.array([b.hi for b in boxes], float)) if len(boxes) > 1 \
            else None

    def room(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The smallest room over every zone and the fence at points X (n, d), and its gradient (the boxes
        together by :func:`emmd_cli.kernels.polygon.boxes_signed` when there are several)."""
        if self._boxes is None:
            parts = [signed(X) for _, signed in self.parts()]
        else:
            X = np.ascontiguousarray(X, dtype=np.float64)
            parts = [boxes_signed(X, *self._boxes)]
            parts += [z.signed(X) for z in self.zones if not isinstance(z, Box)]
            parts += [signed(X) for name, signed in self.parts() if name == "geofence"]
        D = np.stack([d for d, _ in parts], axis=1)
        k = np.argmin(D, axis=1)
        rows = np.arange(len(X))
        return D[rows, k], np.stack([g for _, g in parts], axis=1)[rows, k]

    def internal_room(self, centre: np.ndarray, scale: float):
        """``room`` for internal points x = (X - centre) / scale, in internal units (a robot's view)."""
        def room(X):
            r, g = self.room(X * scale + centre)
            return r / scale, g

        return room

    def internal_crossings(self, centre: np.ndarray, scale: float, depth: float):
        """For internal paths P (A, T, d) ((X - centre) / scale): how many of their segments come more than
        ``depth`` (internal units) into a zone or beyond the fence, by the room at CROSSING_SAMPLES points of each
        (spaced a sixteenth of it: a wall an eighth of a step thick cannot slip between them): a robot's zone
        barrier (:mod:`emmd_cli.solver.lagrangian`), which no step may raise, so no segment tunnels through a
        wall thinner than a step, where the penalty (the depth of the points inside) is too weak to stop it."""
        u = np.linspace(0.0, 1.0, CROSSING_SAMPLES)[:, None]

        def crossings(P):
            X = P * scale + centre
            on = X[:, :-1, None] + u * np.diff(X, axis=1)[:, :, None]
            low = self.room(on.reshape(-1, X.shape[-1]))[0].reshape(on.shape[:-1]).min(axis=-1)
            return int(np.count_nonzero(low < -depth * scale))

        return crossings

    def as_dict(self) -> dict:
        """The zones and the fence, JSON-ready (as the spec writes them; a mesh zone as its clearance)."""
        return {"keep_out_zones": len(self.zones), "geofence": self.fence is not None,
                "airspace": {"keep_out": [zone_dict(z) for z in self.zones],
                             "geofence": None if self.fence is None else zone_dict(self.fence)["prism"]}}

    def outlines(self) -> list[tuple[str, np.ndarray]]:
        """Each zone's and the fence's outline in the x-y plane, (kind, (n, 2) closed-ring vertices): for
        drawing."""
        out = []
        for z in self.zones:
            if isinstance(z, Box):
                (x0, y0), (x1, y1) = z.lo[:2], z.hi[:2]
                ring = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
            elif isinstance(z, Cylinder):
                a = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
                ring = z.center + z.radius * np.stack([np.cos(a), np.sin(a)], axis=1)
            elif isinstance(z, MeshZone):  # its footprint's bounding box, grown by the clearance
                lo, hi = z.query.V[:, :2].min(axis=0) - z.clearance, z.query.V[:, :2].max(axis=0) + z.clearance
                ring = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
            else:
                ring = z.polygon
            out.append(("keep_out", ring))
        if self.fence is not None:
            out.append(("geofence", self.fence.polygon))
        return out

    def allowed(self, X: np.ndarray) -> np.ndarray:
        """Whether each point is outside every zone's interior and not outside the fence."""
        return self.room(X)[0] >= 0

    def breaches(self, A: np.ndarray, B: np.ndarray) -> list[tuple[str, np.ndarray]]:
        """For each zone (``keep_out[i]``) and the fence (``geofence``): which segments A_j B_j enter the zone's
        interior or leave the fence, decided exactly."""
        out = [(f"keep_out[{i}]", z.segments_meet(A, B)) for i, z in enumerate(self.zones)]
        if self.fence is not None:
            out.append(("geofence", self._leaves_fence(A, B)))
        return out

    def _leaves_fence(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """Whether a segment has a part outside the (closed) fence: an end beyond its z range (z is linear
        along the segment), or a part outside its polygon."""
        f = self.fence
        leaves = polygon_leaves(A[:, :2], B[:, :2], f.polygon)
        if f.z is not None:
            for P in (A, B):
                leaves |= (P[:, 2] < f.z[0]) | (P[:, 2] > f.z[1])
        return leaves


def zone_dict(z) -> dict:
    """One zone as the spec writes it (``box``, ``cylinder``, ``prism``; ``mesh`` with its clearance only)."""
    if isinstance(z, Box):
        return {"box": {"lo": z.lo.tolist(), "hi": z.hi.tolist()}}
    if isinstance(z, Cylinder):
        return {"cylinder": {"center": z.center.tolist(), "radius": z.radius, "z": list(z.z)}}
    if isinstance(z, Prism):
        return {"prism": {"polygon": z.polygon.tolist(), "z": None if z.z is None else list(z.z)}}
    return {"mesh": {"clearance": z.clearance}}


def from_spec(spec, dim: int, load_mesh=None) -> Airspace | None:
    """The spec's zones and fence for a domain of ``dim`` dimensions (None when it has neither);
    ``load_mesh(path) -> (vertices, faces)`` reads a mesh zone's file (a path relative to the spec)."""
    if not spec.keep_out and spec.geofence is None:
        return None
    if dim not in (2, 3):
        raise InputError(f"keep_out and geofence need a 2-D or 3-D domain, not {dim}-D")
    zones = []
    for i, z in enumerate(spec.keep_out):
        what = f"keep_out[{i}]"
        if z.box is not None:
            if len(z.box.lo) != dim:
                raise InputError(f"{what}.box: expected {dim} coordinates, got {len(z.box.lo)}")
            zones.append(Box(np.asarray(z.box.lo, float), np.asarray(z.box.hi, float)))
        elif z.mesh is not None:
            if dim != 3 or load_mesh is None:
                raise InputError(f"{what}.mesh: a mesh zone needs a 3-D domain")
            from emmd_cli.geometry.proximity import MeshQuery  # libigl: only when a spec has a mesh zone

            V, F = load_mesh(spec.resolve(z.mesh.file))
            zones.append(MeshZone(MeshQuery(V, F), float(z.mesh.clearance)))
        elif z.cylinder is not None:
            if dim != 3:
                raise InputError(f"{what}.cylinder: a cylinder needs a 3-D domain (use a prism in the plane)")
            zones.append(Cylinder(np.asarray(z.cylinder.center, float), float(z.cylinder.radius), tuple(z.cylinder.z)))
        else:
            zones.append(_prism(z.prism, dim, f"{what}.prism"))
    fence = None if spec.geofence is None else _prism(spec.geofence, dim, "geofence")
    vertices = sum(len(z.polygon) for z in (*zones, fence) if isinstance(z, Prism))
    if vertices > MAX_POLYGON_VERTICES:
        raise InputError(f"keep_out and geofence: {vertices} polygon vertices in all; at most {MAX_POLYGON_VERTICES} "
                         "(every point of a plan is tested against every edge)")
    return Airspace(tuple(zones), fence)


MAX_POLYGON_VERTICES = 2_000


def _prism(p, dim: int, what: str) -> Prism:
    if (p.z is None) != (dim == 2):
        raise InputError(f"{what}: " + ("z [z0, z1] is needed in a 3-D domain" if dim == 3 else
                                        "a 2-D domain takes no z"))
    return Prism(check_polygon(p.polygon, what), None if p.z is None else tuple(p.z))
