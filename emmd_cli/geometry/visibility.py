"""Line of sight through a triangle mesh: is the segment from a point to another blocked by a triangle.

:func:`visible` answers it for many segments at once; :class:`Occluder` holds the acceleration
structure of one mesh so that repeated queries (every camera of a trajectory, every step of a
baseline) build it once, and :func:`occluder` returns a cached one per mesh.

Two engines give the same answers away from rays that graze an edge or a vertex:

- ``"embree"``: Intel Embree through the optional ``embreex`` package (``pip install 'emmd[fast]'``),
  an occlusion query per segment (any hit before the far end, not the nearest one). Embree works in
  float32, so the mesh and the segments are moved to the centre of the mesh's bounding box first.
- ``"igl"``: libigl's AABB tree (a required dependency), the first hit of each ray in float64. Its
  ray-triangle test drops hits whose determinant is below an absolute 1e-6 (rays pass through a millimetre-sized
  mesh), so the mesh is scaled to an extent of 10^4 and the rays are unit vectors there.

``"auto"`` takes Embree when ``embreex`` imports, else libigl. A surface sample that looks for a
camera starts its segment slightly off the surface (:attr:`Occluder.offset` along its normal) so that
its own triangle does not block it.
"""

from __future__ import annotations

import hashlib
import weakref
from collections import OrderedDict
from functools import lru_cache

import igl
import numpy as np

ENGINES = ("auto", "embree", "igl")
OFFSET_FACTOR = 1e-6    # a sample's segment starts this share of the mesh extent off the surface
RELATIVE_EPS = 1e-9     # ... plus this share of the largest coordinate (meshes far from the origin)
FAR_END = 1.0 - 1e-9    # a hit counts when nearer than this share of the segment's length
IGL_EXTENT = 1e4        # libigl rays run on the mesh scaled to this extent (see the module docstring)
CACHE_SIZE = 4


@lru_cache(maxsize=1)
def has_embree() -> bool:
    """Whether the optional ``embreex`` accelerator imports."""
    try:
        import embreex.rtcore_scene  # noqa: F401
        from embreex.mesh_construction import TriangleMesh  # noqa: F401
    except Exception:  # ImportError, or a broken binary wheel
        return False
    return True


def resolve_engine(engine: str = "auto") -> str:
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, not {engine!r}")
    if engine == "auto":
        return "embree" if has_embree() else "igl"
    if engine == "embree" and not has_embree():
        raise ImportError("the embree engine needs the optional embreex package (pip install 'emmd[fast]')")
    return engine


class Occluder:
    """Segment visibility against one mesh (vertices (n, 3), faces (m, 3)); the tree is built here."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, engine: str = "auto"):
        self.V = np.ascontiguousarray(vertices, dtype=np.float64)
        self.F = np.ascontiguousarray(faces, dtype=np.int64)
        if self.V.ndim != 2 or self.V.shape[1] != 3 or self.F.ndim != 2 or self.F.shape[1] != 3:
            raise ValueError("an occluder needs vertices (n, 3) and triangle faces (m, 3)")
        self.engine = resolve_engine(engine)
        used = self.V[np.unique(self.F)] if len(self.F) else np.zeros((1, 3))
        lo, hi = used.min(axis=0), used.max(axis=0)
        self.centre = 0.5 * (lo + hi)
        self.extent = float(np.max(hi - lo))
        self.offset = OFFSET_FACTOR * self.extent + RELATIVE_EPS * float(np.max(np.abs(used)))
        if len(self.F) == 0:
            self._tree = None
        elif self.engine == "embree":
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh
            self._tree = rtcore_scene.EmbreeScene()
            TriangleMesh(scene=self._tree, vertices=(self.V - self.centre).astype(np.float32),
                         indices=self.F.astype(np.int32))
        else:
            self._scale = IGL_EXTENT / self.extent if self.extent > 0 else 1.0
            self._Vs = np.ascontiguousarray((self.V - self.centre) * self._scale)
            self._tree = igl.AABB()
            self._tree.init(self._Vs, self.F)

    def visible(self, origins: np.ndarray, targets: np.ndarray, chunk: int = 1 << 18) -> np.ndarray:
        """Boolean (k,): True where no triangle crosses the segment from ``origins[i]`` to
        ``targets[i]`` (a hit within the last 1e-9 of its length does not count)."""
        O = np.reshape(np.asarray(origins, dtype=np.float64), (-1, 3))
        D = np.reshape(np.asarray(targets, dtype=np.float64), (-1, 3)) - O
        out = np.ones(len(O), dtype=bool)
        if self._tree is None or len(O) == 0:
            return out
        for i in range(0, len(O), chunk):
            o, d = O[i:i + chunk], D[i:i + chunk]
            if self.engine == "embree":
                hit = self._tree.run((o - self.centre).astype(np.float32), d.astype(np.float32),
                                     dists=np.full(len(o), FAR_END, dtype=np.float32), query="OCCLUDED")
                out[i:i + chunk] = np.asarray(hit) < 0
            else:
                d = d * self._scale
                length = np.linalg.norm(d, axis=1)
                ray = length > 0
                o, d, length = o[ray], d[ray], length[ray]
                face, t, _ = self._tree.intersect_ray_first(self._Vs, self.F,
                                                             np.ascontiguousarray((o - self.centre) * self._scale),
                                                             np.ascontiguousarray(d / length[:, None]))
                blocked = (np.asarray(face) >= 0) & (np.asarray(t) < FAR_END * length)
                out[i:i + chunk][ray] = ~blocked
        return out

    def visible_from_surface(self, points: np.ndarray, normals: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """:meth:`visible` for segments that start on the surface, at ``points`` moved by
        :attr:`offset` along their unit ``normals`` (the side that faces the target)."""
        return self.visible(np.asarray(points, dtype=np.float64) + self.offset * np.asarray(normals), targets)


_cache: OrderedDict = OrderedDict()
_last: list = []  # (weak refs to the last vertices and faces given, engine, occluder): no hashing for them


def occluder(vertices: np.ndarray, faces: np.ndarray, engine: str = "auto") -> Occluder:
    """An :class:`Occluder` of this mesh, reused while the same vertices, faces and engine come back
    (the last few meshes, keyed by their content; the very same arrays again skip the hash, so
    arrays are not to be changed in place once they have been given here)."""
    if _last:
        rv, rf, eng, occ = _last[0]
        if rv() is vertices and rf() is faces and eng == engine:
            return occ
    occ = _occluder(vertices, faces, engine)
    try:
        _last[:] = [(weakref.ref(vertices), weakref.ref(faces), engine, occ)]
    except TypeError:  # lists, tuples: no weak references, hash every time
        _last.clear()
    return occ


def _occluder(vertices, faces, engine: str) -> Occluder:
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    F = np.ascontiguousarray(faces, dtype=np.int64)
    h = hashlib.blake2b(digest_size=16)
    for a in (V, F):
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    key = (h.hexdigest(), resolve_engine(engine))
    if key in _cache:
        _cache.move_to_end(key)
        return _cache[key]
    occ = Occluder(V, F, key[1])
    _cache[key] = occ
    while len(_cache) > CACHE_SIZE:
        _cache.popitem(last=False)
    return occ


def visible(vertices: np.ndarray, faces: np.ndarray, origins: np.ndarray, targets: np.ndarray,
            engine: str = "auto") -> np.ndarray:
    """Boolean (k,): True where the segment from ``origins[i]`` to ``targets[i]`` crosses no triangle
    of the mesh (see :meth:`Occluder.visible`; the tree is cached by :func:`occluder`)."""
    return occluder(vertices, faces, engine).visible(origins, targets)


def as_occluder(mesh, engine: str = "auto") -> Occluder | None:
    """``mesh`` as an :class:`Occluder`: None, an Occluder (kept), or (vertices, faces) (cached)."""
    if mesh is None or isinstance(mesh, Occluder):
        return mesh
    return occluder(mesh[0], mesh[1], engine)
