"""Planar problems of the zoo for the point robot, each with a certified witness, and an independent checker.

Four classes (``klass`` ``plane-<class>-<dynamics>``), each for the kinematic point, the double integrator
and the unicycle, PER_PAIR problems each:

- ``walls``: a box with 1-3 thin walls (boxes, and L, T and zig-zag prisms) standing on its sides across
  50-85 % of it, a small box obstacle, a gaussian hot spot on each side of the main wall;
  ``plane/walls/unicycle/0`` is the known-hard case's class (unit box, a zig-zag wall across 80 %, a small
  box, a hot spot on each side; unicycle T = 300, --bandwidth 0.04, --dt 0.1, --max-speed 0.4,
  --max-turn-rate 2, --min-turn-radius 0.05);
- ``maze``: a random spanning tree of a k x k grid of cells (k = 3..6), the walls between cells thin boxes;
- ``corridor``: two rooms joined by one or two corridors 2-6 step bounds wide, hot spots in both rooms;
- ``zones``: random convex and non-convex keep-out prisms and a geofence polygon with a notch.

A fifth class, ``fleet`` (``plane-fleet-kinematic``, after the infeasible ones), is for the kinematic point
only: 6 problems of 2 or 3 agents (``--agents``) in one plan, in walls and zones scenes (the builders above),
one start per agent (``robot.start``: one row per agent, FLEET_APART of the extent apart), ends for two of
them, horizons of 60 to 200 steps per agent; its witness (A, T, 2) is one kinematic witness per agent from its
own start.

A sixth class, ``sweep`` (``plane-sweep-kinematic``, after the fleet's), is for the kinematic point only: 12
problems, two scenes each at the horizons SWEEP_HORIZONS (30 to 300 steps): the yard of the example
``examples/obstacles_2d.yaml`` (copied as data: :data:`YARD`, its start [2, 2], max_step 1, dt 1) and a zones
scene (the builder, a fixed seed, 30 wide, a step bound of extent / 40); each tagged ``T`` and ``crosses``
(whether (T - 1) step bounds reach the lattice's geodesic distance from the start to its farthest node).

Every problem is placed at a scale from millimetres to kilometres (boxes 0.05 to 5,000 wide), with a
horizon of 30 to 300 steps, a step bound of extent/60 to extent/15, a start (always) and sometimes an end.
Problems that are infeasible by construction (a start in a wall or outside the fence, an end out of reach)
expect exit 2 (``plane-infeasible``).

The WITNESS of a feasible problem is built without the planner: the shortest path on a lattice of nodes
clear of the zones, fence and box (scipy's Dijkstra) from the start through a few goals (the hot spots,
random nodes) and to the end, its corners cut greedily while the chords stay clear (shapely); then timed
for the dynamics: equal steps along each leg (kinematic), stop-and-go along the legs with all B-spline
control points on the polyline (double integrator), or every corner filleted by a circular arc and each
straight piece and arc split into equal steps, every step an exact arc (unicycle). Each witness uses at
most SPEED of every bound, keeps ROOM step bounds from the zones and the fence, and passes :func:`check`.

:func:`check` is the independent verdict of a trajectory (the planner's CSV or a witness); it imports nothing
from ``emmd_cli``; a fleet's states are (A, T, w), every agent checked as one robot (point-robot agents have
no separation bound). Lengths are in each problem's units, angles in radians (headings counter-clockwise from
+x, unwrapped), times in seconds.
"""

from __future__ import annotations

import math
import sys
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from shapely.geometry import LineString, Polygon
from shapely.geometry import box as rectangle
from shapely.ops import unary_union

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)
from zoo_types import ZooProblem  # noqa: E402  (benchmarks/ is not a package)

DYNAMICS = ("kinematic", "double-integrator", "unicycle")
CLASSES = ("walls", "maze", "corridor", "zones")
COLUMNS = {"kinematic": ("x", "y"), "double-integrator": ("x", "y", "vx", "vy"), "unicycle": ("x", "y", "heading")}
PER_PAIR = 6                                   # problems per (class, dynamics)
HORIZONS = (30, 60, 100, 150, 300, 200)        # steps
SCALES = (0.05, 1.0, 5000.0, 0.4, 30.0, 700.0)  # the box's longest side, in the problem's units
DTS = (0.1, 0.25, 0.5, 1.0)                    # seconds per step (double integrator, unicycle)
SEEDS = {"walls": (0, 1, 2), "zones": (0, 1, 2), "fleet": (0, 1, 2)}  # plan seeds; (0,) for the other classes

SPEED = 0.95     # the witness uses at most this fraction of every step, speed, acceleration and turn bound
ROOM = 0.03      # ... and keeps at least this many step bounds from every zone and the fence
GRID = 150       # lattice nodes along the box's longest side
NODE = 1.6       # lattice nodes keep NODE lattice spacings from the zones, the fence and the box ...
CUT = 0.5        # ... the chords of the polyline CUT of the nodes' room
RADIUS = 1.1     # fillet radii: at least RADIUS x the least turn radius ...
ARC_ROOM = 2.2   # ... and the nodes' room at least ARC_ROOM x the least fillet radius
SHRINK = 0.6667  # the next fillet radius tried when one does not fit
SAMPLES = 64     # points per step at which the checker samples a curved step
EPS = 1e-9       # zones shrunk and the fence grown by EPS x the extent: touching a boundary is allowed
ATTEMPTS = 60    # scenes drawn per problem before giving up


def _sig(x: float, digits: int = 10) -> float:
    """x rounded to ``digits`` significant digits (the spec's numbers, kept exact in the check)."""
    return float(f"{float(x):.{digits}g}")


def _rng(*key) -> np.random.Generator:
    """A generator seeded by a stable hash of ``key`` (the same problems on every run and machine)."""
    return np.random.default_rng(zlib.crc32("/".join(map(str, key)).encode()))


# ------------------------------------------------------------------------------------------------ scenes

@dataclass(frozen=True)
class Scene:
    """A planar problem's geometry in its own units: the box [lo, hi]; keep-out zones as the spec writes
    them (``{"box": {"lo", "hi"}}`` or ``{"prism": {"polygon"}}``); a geofence polygon or None; gaussian hot
    spots ((cx, cy), sigma); the narrowest passage the builder made (a length); a description for the tags."""

    lo: tuple
    hi: tuple
    zones: tuple
    fence: tuple | None
    hot: tuple
    passage: float
    shape: str = ""

    @property
    def extent(self) -> float:
        """The box's longest side."""
        return float(max(self.hi[0] - self.lo[0], self.hi[1] - self.lo[1]))


def zone_polygon(zone: dict) -> np.ndarray:
    """A zone's vertices (n, 2), a box as its 4 corners."""
    if "box" in zone:
        (x0, y0), (x1, y1) = zone["box"]["lo"], zone["box"]["hi"]
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)
    return np.asarray(zone["prism"]["polygon"], dtype=float)


def _prism(poly) -> dict:
    """A prism zone from a shapely polygon or vertices (the closing vertex dropped)."""
    coords = np.asarray(poly.exterior.coords if isinstance(poly, Polygon) else poly, dtype=float)
    if np.allclose(coords[0], coords[-1]):
        coords = coords[:-1]
    return {"prism": {"polygon": coords.tolist()}}


def _box(x0: float, y0: float, x1: float, y1: float) -> dict:
    """A box zone [x0, x1] x [y0, y1]."""
    return {"box": {"lo": [min(x0, x1), min(y0, y1)], "hi": [max(x0, x1), max(y0, y1)]}}


def _placed(scene: Scene, scale: float, origin, swap: bool, flips) -> Scene:
    """A normalized scene (box [0, a] x [0, b]) mirrored by ``flips``, transposed when ``swap``, scaled by
    ``scale`` and moved to ``origin``; every coordinate rounded (the spec's and the check's numbers)."""
    a, b = scene.hi

    def point(p):
        x, y = (a - p[0] if flips[0] else p[0]), (b - p[1] if flips[1] else p[1])
        x, y = (y, x) if swap else (x, y)
        return [_sig(origin[0] + scale * x), _sig(origin[1] + scale * y)]

    def zone(z):
        if "box" in z:
            (x0, y0), (x1, y1) = point(z["box"]["lo"]), point(z["box"]["hi"])
            return _box(x0, y0, x1, y1)
        return {"prism": {"polygon": [point(p) for p in z["prism"]["polygon"]]}}

    corners = np.array([point((0.0, 0.0)), point((a, b))])
    return Scene(lo=tuple(map(float, corners.min(axis=0))), hi=tuple(map(float, corners.max(axis=0))),
                 zones=tuple(zone(z) for z in scene.zones),
                 fence=None if scene.fence is None else tuple(tuple(point(p)) for p in scene.fence),
                 hot=tuple((tuple(point(c)), _sig(scale * s)) for c, s in scene.hot),
                 passage=scale * scene.passage, shape=scene.shape)


def _wall(shape: str, x: float, span: float, tau: float, reach: float, side: int, rng) -> dict:
    """A thin wall (normalized units) standing on y = 0 at x, ``span`` tall and ``tau`` thick: ``bar`` (a box),
    ``L`` and ``T`` (an arm at the top, ``reach`` long, towards ``side`` = +-1), ``zigzag`` (the centre line
    swinging ``reach`` to both sides)."""
    h = tau / 2
    if shape == "bar":
        return _box(x - h, 0.0, x + h, span)
    if shape == "L":
        s = side
        return _prism([[x - s * h, 0], [x + s * h, 0], [x + s * h, span - tau], [x + s * (h + reach), span - tau],
                       [x + s * (h + reach), span], [x - s * h, span]])
    if shape == "T":
        return _prism([[x - h, 0], [x + h, 0], [x + h, span - tau], [x + h + reach, span - tau], [x + h + reach, span],
                       [x - h - reach, span], [x - h - reach, span - tau], [x - h, span - tau]])
    turns = int(rng.integers(2, 4))
    levels = np.linspace(0.15, 0.85, turns + 2)
    swing = [x] + [x + reach * (1 if (j % 2 == 0) == (side > 0) else -1) for j in range(turns)] + [x]
    centre = [(x, 0.0)] + [(sx, span * t) for sx, t in zip(swing, levels)] + [(x, span)]
    return _prism(LineString(centre).buffer(h, cap_style="flat", join_style="mitre"))


def _flip_y(zone: dict, b: float) -> dict:
    """A zone mirrored about y = b / 2 (a wall standing on the top side instead)."""
    if "box" in zone:
        (x0, y0), (x1, y1) = zone["box"]["lo"], zone["box"]["hi"]
        return _box(x0, b - y0, x1, b - y1)
    return {"prism": {"polygon": [[p[0], b - p[1]] for p in zone["prism"]["polygon"]]}}


def _walls(rng, shape: str, known: bool) -> Scene | None:
    """1-3 parallel thin walls across 50-85 % of a box (the main one ``shape``), a small box, a hot spot on
    each side of the main wall (normalized units; ``known``: the known-hard case's unit box, one zig-zag
    wall across 80 %); None when the small box finds no place."""
    a, b = 1.0, (1.0 if known else float(rng.uniform(0.6, 1.0)))
    tau = 0.02 if known else float(rng.uniform(0.01, 0.03))
    count = 1 if known else int(rng.integers(1, 4))
    spacing, main = float(rng.uniform(0.24, 0.3)), float(rng.uniform(0.44, 0.56))
    sides = [int(rng.choice([-1, 1]))] if count == 2 else [-1, 1][: count - 1]
    xs = [main] + [main + s * spacing for s in sides]
    zones, passage = [], 1.0
    for j, x in enumerate(xs):
        room = min([abs(x - o) for o in xs if o != x] + [x, a - x])
        reach = float(rng.uniform(0.25, 0.4)) * min(room, 0.25)
        kind = shape if j == 0 else str(rng.choice(["bar", "L", "T", "zigzag"]))
        span = (0.8 if known else float(rng.uniform(0.5, 0.85))) * b
        wall = _wall(kind, x, span, tau, reach, int(rng.choice([-1, 1])), rng)
        top = j > 0 and rng.random() < 0.5
        zones.append(_flip_y(wall, b) if top else wall)
        passage = min(passage, b - span, room - reach - tau)
    gap = 0.15 if known else 0.1
    passage = min(passage, gap)
    walls = [Polygon(zone_polygon(z)) for z in zones]
    left = max([o for o in xs if o < main], default=0.0)
    right = min([o for o in xs if o > main], default=a)
    hot = [((lo_ + (hi_ - lo_) * float(rng.uniform(0.35, 0.65)), b * float(rng.uniform(0.25, 0.75))),
            float(rng.uniform(0.05, 0.1))) for lo_, hi_ in ((left, main), (main, right))]
    for _ in range(200):
        q = float(rng.uniform(0.04, 0.08))
        cx, cy = rng.uniform(gap + q / 2, a - gap - q / 2), rng.uniform(gap + q / 2, b - gap - q / 2)
        obstacle = rectangle(cx - q / 2, cy - q / 2, cx + q / 2, cy + q / 2)
        if all(obstacle.distance(w) >= gap for w in walls) and all(
                obstacle.distance(shapely.Point(c)) >= s for c, s in hot):
            zones.append(_box(cx - q / 2, cy - q / 2, cx + q / 2, cy + q / 2))
            break
    else:
        return None
    return Scene(lo=(0.0, 0.0), hi=(a, b), zones=tuple(zones), fence=None, hot=tuple(hot), passage=passage,
                 shape=shape)


def _spanning_tree(rng, k: int) -> set:
    """The passages of a random spanning tree (depth-first) of a k x k grid of cells: pairs {(i, j), (i', j')}."""
    seen, stack, tree = {(0, 0)}, [(0, 0)], set()
    while stack:
        i, j = stack[-1]
        free = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= i + di < k and 0 <= j + dj < k and (i + di, j + dj) not in seen]
        if not free:
            stack.pop()
            continue
        nxt = free[int(rng.integers(len(free)))]
        tree.add(frozenset(((i, j), nxt)))
        seen.add(nxt)
        stack.append(nxt)
    return tree


def _runs(flags) -> list[tuple[int, int]]:
    """(first, last) index of every run of True in ``flags``."""
    out, first = [], None
    for r, f in enumerate(list(flags) + [False]):
        if f and first is None:
            first = r
        elif not f and first is not None:
            out.append((first, r - 1))
            first = None
    return out


def _maze(rng, k: int) -> Scene:
    """A k x k maze (normalized units): a wall (a thin box, collinear ones merged) between every two
    neighbouring cells the spanning tree does not join; hot spots in two random cells."""
    a, b = 1.0, float(rng.uniform(0.7, 1.0))
    cw, ch = a / k, b / k
    tau = float(rng.uniform(0.04, 0.08)) * min(cw, ch)
    tree, zones = _spanning_tree(rng, k), []
    for j in range(1, k):  # vertical grid lines x = j cw: walls between cells (j - 1, r) and (j, r)
        for r0, r1 in _runs([frozenset(((j - 1, r), (j, r))) not in tree for r in range(k)]):
            zones.append(_box(j * cw - tau / 2, max(r0 * ch - tau / 2, 0.0), j * cw + tau / 2,
                              min((r1 + 1) * ch + tau / 2, b)))
    for r in range(1, k):  # horizontal grid lines y = r ch: walls between cells (i, r - 1) and (i, r)
        for i0, i1 in _runs([frozenset(((i, r - 1), (i, r))) not in tree for i in range(k)]):
            zones.append(_box(max(i0 * cw - tau / 2, 0.0), r * ch - tau / 2, min((i1 + 1) * cw + tau / 2, a),
                              r * ch + tau / 2))
    cells = rng.choice(k * k, size=2, replace=False)
    hot = tuple((((c // k + 0.5) * cw, (c % k + 0.5) * ch), 0.3 * min(cw, ch)) for c in cells)
    return Scene(lo=(0.0, 0.0), hi=(a, b), zones=tuple(zones), fence=None, hot=hot, passage=min(cw, ch) - tau,
                 shape=f"{k}x{k}")


def _corridor(rng, step: float, unicycle: bool) -> Scene:
    """Two rooms (normalized units) either side of a band of boxes, joined by one or two corridors through
    it, each 2-6 step bounds wide (3-6 for the unicycle); a hot spot in each room."""
    a, b = 1.0, float(rng.uniform(0.55, 1.0))
    x1 = float(rng.uniform(0.38, 0.5))
    x2 = x1 + float(rng.uniform(0.08, 0.25))
    count = int(rng.integers(1, 3))
    widths = [min(float(rng.uniform(3.0 if unicycle else 2.0, 6.0)) * step, 0.25 * b) for _ in range(count)]
    centres = [float(rng.uniform(0.2, 0.8)) * b] if count == 1 else [float(rng.uniform(0.15, 0.4)) * b,
                                                                     float(rng.uniform(0.6, 0.85)) * b]
    edges = [0.0] + [e for c, w in zip(centres, widths) for e in (c - w / 2, c + w / 2)] + [b]
    zones = [_box(x1, y0, x2, y1) for y0, y1 in zip(edges[::2], edges[1::2])]
    hot = tuple(((float(rng.uniform(*xs)), b * float(rng.uniform(0.2, 0.8))), float(rng.uniform(0.05, 0.1)))
                for xs in ((0.1, x1 - 0.1), (x2 + 0.1, 0.9)))
    return Scene(lo=(0.0, 0.0), hi=(a, b), zones=tuple(zones), fence=None, hot=hot, passage=min(widths),
                 shape=f"{count} corridor{'s' if count > 1 else ''}")


TEMPLATES = {  # non-convex zone outlines in [-1, 1]^2
    "L": [[-1, -1], [1, -1], [1, -0.4], [-0.4, -0.4], [-0.4, 1], [-1, 1]],
    "U": [[-1, -1], [1, -1], [1, 1], [0.5, 1], [0.5, -0.4], [-0.5, -0.4], [-0.5, 1], [-1, 1]],
    "plus": [[-0.35, -1], [0.35, -1], [0.35, -0.35], [1, -0.35], [1, 0.35], [0.35, 0.35], [0.35, 1], [-0.35, 1],
             [-0.35, 0.35], [-1, 0.35], [-1, -0.35], [-0.35, -0.35]],
    "star": [[r * math.cos(math.pi / 2 + j * math.pi / 5), r * math.sin(math.pi / 2 + j * math.pi / 5)]
             for j, r in zip(range(10), [1, 0.45] * 5)],
}


def _outline(rng, kind: str, size: float) -> np.ndarray:
    """A zone outline (n, 2) about the origin, ``size`` its half-width: a template rotated at random, or
    the convex hull of random points (``convex``)."""
    if kind == "convex":
        pts = rng.uniform(-1, 1, size=(8, 2))
        hull = np.asarray(shapely.MultiPoint(pts).convex_hull.exterior.coords)[:-1]
        return size * hull
    t = rng.uniform(0, 2 * math.pi)
    rot = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    return size * np.asarray(TEMPLATES[kind], dtype=float) @ rot.T


def _notched(rng, a: float, b: float) -> list:
    """A geofence (normalized units): the box inset by 2-4 %, with a triangular or rectangular notch into
    its bottom side."""
    e = float(rng.uniform(0.02, 0.04))
    xn, wn, d = float(rng.uniform(0.3, 0.7)) * a, float(rng.uniform(0.12, 0.25)), float(rng.uniform(0.1, 0.2)) * b
    notch = [[xn - wn / 2, e], [xn, e + d], [xn + wn / 2, e]] if rng.random() < 0.5 else \
        [[xn - wn / 2, e], [xn - wn / 2, e + d], [xn + wn / 2, e + d], [xn + wn / 2, e]]
    return [[e, e]] + notch + [[a - e, e], [a - e, b - e], [e, b - e]]


def _zones(rng) -> Scene:
    """3-7 convex and non-convex keep-out prisms at least a passage apart and from the fence, inside a
    notched geofence; two hot spots (normalized units)."""
    a, b = 1.0, float(rng.uniform(0.6, 1.0))
    fence = _notched(rng, a, b)
    gap = float(rng.uniform(0.07, 0.1))
    inner = Polygon(fence).buffer(-gap)
    count, polys = int(rng.integers(3, 8)), []
    for _ in range(400):
        if len(polys) == count:
            break
        kind = str(rng.choice(["convex", "L", "U", "star", "plus", "convex"]))
        poly = Polygon(_outline(rng, kind, float(rng.uniform(0.05, 0.11))) + rng.uniform([0, 0], [a, b]))
        if poly.within(inner) and all(poly.distance(q) >= gap for q in polys):
            polys.append(poly)
    hot = []
    while len(hot) < 2:
        c = rng.uniform([0.1, 0.1], [a - 0.1, b - 0.1])
        if Polygon(fence).contains(shapely.Point(c)) and all(q.distance(shapely.Point(c)) >= 0.05 for q in polys):
            hot.append(((float(c[0]), float(c[1])), float(rng.uniform(0.05, 0.1))))
    return Scene(lo=(0.0, 0.0), hi=(a, b), zones=tuple(_prism(p) for p in polys), fence=tuple(map(tuple, fence)),
                 hot=tuple(hot), passage=gap, shape=f"{len(polys)} zones")


# ---------------------------------------------------------------------------------------------- vehicles

@dataclass(frozen=True)
class Vehicle:
    """A point robot's bounds in the problem's units: ``step`` the length bound per step (``max_step``, or
    max_speed x dt with dynamics), ``dt`` seconds per step, ``max_speed`` length/s, ``max_accel``
    length/s^2, ``max_turn_rate`` rad/s, ``min_turn_radius`` a length (0: none), ``end_free`` (the double
    integrator need not end at rest), ``heading`` (the start heading is given)."""

    dynamics: str
    step: float
    dt: float
    max_speed: float = 0.0
    max_accel: float = 0.0
    max_turn_rate: float = 0.0
    min_turn_radius: float = 0.0
    end_free: bool = False
    heading: bool = False


def _vehicle(rng, dynamics: str, step: float, passage: float, extent: float, i: int) -> Vehicle:
    """Bounds near a step of ``step`` (a length) for problem i: the unicycle's least turn radius (problems 0,
    3, 4) small enough for its fillets to pass the narrowest ``passage``, its start heading given (1, 4); the
    double integrator's acceleration brings it to full speed in 1.5-5 steps, its end free (4, 5)."""
    if dynamics == "kinematic":
        return Vehicle(dynamics, step=_sig(step, 6), dt=float(rng.choice([1.0, 0.5, 2.0])))
    dt = float(rng.choice(DTS))
    speed = _sig(step / dt, 6)
    if dynamics == "double-integrator":
        accel = _sig(speed / (float(rng.uniform(1.5, 5.0)) * dt), 6)
        return Vehicle(dynamics, step=speed * dt, dt=dt, max_speed=speed, max_accel=accel, end_free=i >= 4)
    rate = _sig(float(rng.uniform(0.25, 1.2)) / dt, 6)
    room = passage / 2 - 2 * extent / GRID
    radius = _sig(float(rng.uniform(0.5, 1.0)) * room / (ARC_ROOM * RADIUS), 6) if i in (0, 3, 4) and room > 0 else 0.0
    return Vehicle(dynamics, step=speed * dt, dt=dt, max_speed=speed, max_turn_rate=rate, min_turn_radius=radius,
                   heading=i in (1, 4))


KNOWN_HARD = Vehicle("unicycle", step=0.4 * 0.1, dt=0.1, max_speed=0.4, max_turn_rate=2.0, min_turn_radius=0.05)


# ----------------------------------------------------------------------------------------------- witness

def _allowed(scene: Scene, zone_room: float, box_room: float):
    """The region (shapely, prepared) inside the box shrunk by ``box_room`` and the fence shrunk by
    ``zone_room``, and at least ``zone_room`` from every zone (lengths)."""
    (x0, y0), (x1, y1) = scene.lo, scene.hi
    region = rectangle(x0 + box_room, y0 + box_room, x1 - box_room, y1 - box_room)
    if scene.fence is not None:
        region = region.intersection(Polygon(scene.fence).buffer(-zone_room))
    if scene.zones:
        region = region.difference(unary_union([Polygon(zone_polygon(z)) for z in scene.zones]).buffer(zone_room))
    shapely.prepare(region)
    return region


@dataclass(frozen=True)
class Lattice:
    """The nodes (n, 2) of a lattice over the box that lie in the nodes' region, their 8-neighbour graph
    (edge weights: lengths), and the nodes of its largest connected piece (indices)."""

    points: np.ndarray
    graph: object
    main: np.ndarray


def _lattice(scene: Scene, region, h: float) -> Lattice:
    """The lattice of spacing at most ``h`` (a length) over the box, its nodes those in ``region``."""
    (x0, y0), (x1, y1) = scene.lo, scene.hi
    nx, ny = max(2, math.ceil((x1 - x0) / h)), max(2, math.ceil((y1 - y0) / h))
    hx, hy = (x1 - x0) / nx, (y1 - y0) / ny
    X, Y = np.meshgrid(x0 + (np.arange(nx) + 0.5) * hx, y0 + (np.arange(ny) + 0.5) * hy, indexing="ij")
    free = shapely.contains_xy(region, X, Y)
    index = np.full(free.shape, -1)
    index[free] = np.arange(int(free.sum()))
    rows, cols, weights = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):  # node (i, j) and node (i + di, j + dj)
        a = index[:nx - di, max(0, -dj):ny - max(0, dj)]
        b = index[di:, max(0, dj):ny - max(0, -dj)]
        both = (a >= 0) & (b >= 0)
        rows.append(a[both])
        cols.append(b[both])
        weights.append(np.full(int(both.sum()), math.hypot(di * hx, dj * hy)))
    n = int(free.sum())
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    _, labels = connected_components(graph, directed=False)
    main = np.flatnonzero(labels == np.argmax(np.bincount(labels))) if n else np.array([], dtype=int)
    return Lattice(points=np.stack([X[free], Y[free]], axis=1), graph=graph, main=main)


def _paths(lattice: Lattice, pred: np.ndarray, sources: list[int], nodes: list[int]) -> list[np.ndarray]:
    """The lattice's shortest paths between consecutive ``nodes`` (node positions (m, 2) per leg), from the
    predecessor rows ``pred`` of Dijkstra's search from each of ``sources`` (which hold every leg's start)."""
    out = []
    for source, target in zip(nodes[:-1], nodes[1:]):
        row, leg, k = pred[sources.index(source)], [target], target
        while k != source:
            k = row[k]
            leg.append(k)
        out.append(lattice.points[leg[::-1]])
    return out


def _clear(region, A: np.ndarray, B: np.ndarray) -> bool:
    """Whether the chord A-B lies in ``region``."""
    return bool(shapely.within(LineString([A, B]), region)) if np.any(A != B) else bool(
        shapely.contains_xy(region, *A))


def _shortcut(P: np.ndarray, region) -> np.ndarray:
    """The polyline P with its corners cut: from each kept vertex on to the farthest vertex of the run
    whose chords all lie in ``region`` (doubling, then bisection), repeated points dropped."""
    keep, i, n = [0], 0, len(P)
    while i < n - 1:
        good, step = i + 1, 1
        while good + step < n and _clear(region, P[i], P[good + step]):
            good, step = good + step, step * 2
        bad = min(good + step, n)
        while bad - good > 1:
            mid = (good + bad) // 2
            good, bad = (mid, bad) if _clear(region, P[i], P[mid]) else (good, mid)
        keep.append(good)
        i = good
    Q = P[keep]
    return Q[np.concatenate([[True], np.any(np.diff(Q, axis=0) != 0, axis=1)])]


def _legs(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lengths (m,) and unit directions (m, 2) of the polyline's legs."""
    d = np.diff(P, axis=0)
    L = np.linalg.norm(d, axis=1)
    return L, d / L[:, None]


def _kinematic(P: np.ndarray, v: Vehicle, T: int) -> tuple[np.ndarray, bool]:
    """Positions (T, 2): every leg of P in equal steps of at most SPEED x the step bound, then standing still;
    and whether the whole polyline fits into the horizon."""
    X = [P[:1]]
    for A, B in zip(P[:-1], P[1:]):
        n = math.ceil(np.linalg.norm(B - A) / (SPEED * v.step))
        f = np.arange(1, n + 1)[:, None] / n
        X.append(A + f * (B - A))
        X[-1][-1] = B
    X = np.concatenate(X)
    return np.concatenate([X[:T], np.repeat(X[-1:], max(0, T - len(X)), axis=0)]), len(X) <= T


def _fastest(n: int, dmax: float, amax: float) -> np.ndarray:
    """The longest increments (n,) from and to rest: at most ``dmax``, changing by at most ``amax``."""
    i = np.arange(1, n + 1)
    return np.minimum(dmax, np.minimum(i, n + 1 - i) * amax)


def _profile(L: float, dmax: float, amax: float) -> np.ndarray:
    """The fewest increments from and to rest (at most ``dmax``, changing by at most ``amax``) that cover
    the length L exactly: the fastest such profile scaled down to L."""
    lo, hi = 1, math.ceil(L / dmax) + math.ceil(dmax / amax) + 2
    while lo < hi:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if _fastest(mid, dmax, amax).sum() >= L else (mid + 1, hi)
    d = _fastest(lo, dmax, amax)
    return d * (L / d.sum())


def _double_integrator(P: np.ndarray, v: Vehicle, T: int) -> tuple[np.ndarray, bool]:
    """Knot positions and velocities (T, 4) of a stop-and-go B-spline: its control points c_0..c_T on the
    polyline P, two at the start and at every vertex (at rest there), their spacing a profile from and to
    rest on each leg (at most SPEED x max_speed dt, changing by at most SPEED x max_accel dt^2), so that every
    piece of curve lies on one leg; it stops where the horizon ends; and whether all of P fits."""
    dmax, amax = SPEED * v.max_speed * v.dt, SPEED * v.max_accel * v.dt ** 2
    C, fits = [P[0], P[0]], True
    for A, B in zip(P[:-1], P[1:]):
        L = float(np.linalg.norm(B - A))
        d, budget = _profile(L, dmax, amax), T - len(C)  # keep one control point for the rest at the end
        if len(d) > budget:
            fits = False
            if budget < 1:
                break
            d = _fastest(budget, dmax, amax)
        f = np.cumsum(d) / L
        if fits:
            f[-1] = 1.0
        C += list(A + f[:, None] * (B - A)) + [A + f[-1] * (B - A)]
        if not fits:
            break
    C = np.array(C + [C[-1]] * (T + 1 - len(C)))
    return np.concatenate([(C[:-1] + C[1:]) / 2, np.diff(C, axis=0) / v.dt], axis=1), fits


@dataclass(frozen=True)
class Piece:
    """A piece of a unicycle's path: from ``start`` at heading ``heading`` (rad), ``length`` straight ahead
    (turn 0) or along a circle of radius ``radius`` turning by ``turn`` (rad, + counter-clockwise)."""

    start: np.ndarray
    heading: float
    length: float
    turn: float = 0.0
    radius: float = 0.0

    def points(self, u: np.ndarray) -> np.ndarray:
        """Positions (len(u), 2) at the fractions u of the piece (exact)."""
        chord = self.length * u * np.sinc(u * self.turn / (2 * np.pi))
        ang = self.heading + u * self.turn / 2
        return self.start + chord[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def _fillet(P: np.ndarray, j: int, heading: float, room: float, v: Vehicle, region) -> tuple[Piece, float] | None:
    """The arc rounding the corner P[j] (tangent to both legs, entered at ``heading``) and its tangent length:
    the largest radius from RADIUS x max(least radius, max_speed / max_turn_rate) down by SHRINK to RADIUS x
    the least radius (1e-4 of the first without one) whose tangent length fits in ``room`` and whose arc lies
    in ``region``; None when none does."""
    _, u = _legs(P[j - 1:j + 2])
    turn = math.atan2(u[0, 0] * u[1, 1] - u[0, 1] * u[1, 0], float(u[0] @ u[1]))
    if abs(turn) < 1e-12:
        return Piece(P[j], heading, 0.0), 0.0
    top = RADIUS * max(v.min_turn_radius, v.max_speed / v.max_turn_rate)
    least = RADIUS * v.min_turn_radius if v.min_turn_radius > 0 else 1e-4 * top
    count = max(0, math.ceil(math.log(least / top) / math.log(SHRINK)))
    for radius in [top * SHRINK ** k for k in range(count)] + [least]:
        t = radius * math.tan(abs(turn) / 2)
        if t <= room:
            arc = Piece(P[j] - t * u[0], heading, radius * abs(turn), turn, radius)
            if shapely.within(LineString(arc.points(np.linspace(0, 1, 33))), region):
                return arc, t
    return None


def _pieces(P: np.ndarray, v: Vehicle, region) -> list[Piece] | None:
    """The polyline P as straight pieces and fillet arcs (every tangent length within half of each leg
    between two corners, the whole of a first or last leg), or None when a corner cannot be rounded."""
    L, u = _legs(P)
    m = len(L)
    heading = math.atan2(u[0, 1], u[0, 0])
    out, at, t_prev = [], P[0], 0.0
    for j in range(1, m + 1):
        if j < m:
            room = 0.999 * min(L[j - 1] if j == 1 else L[j - 1] / 2, L[j] if j == m - 1 else L[j] / 2)
            got = _fillet(P, j, heading, room, v, region)
            if got is None:
                return None
            arc, t = got
        else:
            arc, t = None, 0.0
        out.append(Piece(at, heading, float(L[j - 1] - t_prev - t)))
        if arc is not None and arc.length > 0:
            out.append(arc)
            heading += arc.turn
        at, t_prev = (P[j] + t * u[j] if j < m else P[j]), t
    return out


def _unicycle(P: np.ndarray, v: Vehicle, T: int, region) -> tuple[np.ndarray, bool] | None:
    """Poses (T, 3) along the filleted polyline: each piece in equal steps of at most SPEED x max_speed dt
    (on an arc also at most SPEED x radius x max_turn_rate dt, so the turn rate holds), so every step is an
    exact arc; then standing still. Whether all of P fits; None when a corner cannot be rounded."""
    pieces = _pieces(P, v, region)
    if pieces is None:
        return None
    poses = [np.array([*P[0], pieces[0].heading])]
    for p in pieces:
        if p.length <= 0:
            continue
        limit = v.step if p.turn == 0 else min(v.step, p.radius * v.max_turn_rate * v.dt)
        n = math.ceil(p.length / (SPEED * limit))
        u = np.arange(1, n + 1) / n
        poses.append(np.concatenate([p.points(u), (p.heading + u * p.turn)[:, None]], axis=1))
    X = np.concatenate([np.atleast_2d(q) for q in poses])
    X[-1, :2] = P[-1]
    return np.concatenate([X[:T], np.repeat(X[-1:], max(0, T - len(X)), axis=0)]), len(X) <= T


def _timed(P: np.ndarray, v: Vehicle, T: int, region):
    """The witness states along the polyline P for the vehicle's dynamics (see the three builders)."""
    if v.dynamics == "kinematic":
        return _kinematic(P, v, T)
    if v.dynamics == "double-integrator":
        return _double_integrator(P, v, T)
    return _unicycle(P, v, T, region)


def _rounded(p) -> np.ndarray:
    """A point with its coordinates rounded as the spec writes them."""
    return np.array([_sig(p[0]), _sig(p[1])])


def _polyline(legs: list[np.ndarray], start, end, cut, v: Vehicle) -> np.ndarray | None:
    """The route through the lattice paths ``legs`` from ``start`` (to ``end`` when given: both rounded as
    the spec writes them) with its corners cut: leg by leg (the goals kept as vertices), the unicycle's over
    the whole route (so that it does not turn back on itself at a goal); None when it does not move."""
    legs = [leg.copy() for leg in legs]
    legs[0][0] = start
    if end is not None:
        legs[-1][-1] = end
    if v.dynamics == "unicycle":
        legs = [np.concatenate([legs[0]] + [leg[1:] for leg in legs[1:]])]
    cut_legs = [_shortcut(leg, cut) for leg in legs]
    P = np.concatenate([cut_legs[0]] + [leg[1:] for leg in cut_legs[1:]])
    P = P[np.concatenate([[True], np.any(np.diff(P, axis=0) != 0, axis=1)])]
    return P if len(P) >= 2 else None


def _field(scene: Scene, v: Vehicle):
    """(lattice, chords' region, arcs' region) of the witness for the scene and vehicle, or None when the
    lattice's largest piece has fewer than 20 nodes."""
    h = scene.extent / GRID
    zone_room = max(NODE * h, ARC_ROOM * RADIUS * v.min_turn_radius)
    lattice = _lattice(scene, _allowed(scene, zone_room, NODE * h), h)
    if len(lattice.main) < 20:
        return None
    cut = _allowed(scene, CUT * zone_room, CUT * NODE * h)
    arcs = _allowed(scene, 2 * ROOM * v.step, 2 * ROOM * v.step)
    return lattice, cut, arcs


def _witness(scene: Scene, v: Vehicle, T: int, rng, with_end: bool, start: int | None = None, field=None,
             origin=None):
    """(start, end or None, witness states) for the scene, or None when this draw does not give one: a random
    start on the lattice's largest piece (or the lattice node ``start``), goals at the hot spots and at 1-2
    random nodes, an end (``with_end``) within about half of what the horizon reaches; fewer goals when the
    whole path does not fit. ``field``: :func:`_field`'s answer when already known; ``origin``: the spec's
    start point (the path leaves from it to the node ``start``) instead of the start node's position."""
    field = _field(scene, v) if field is None else field
    if field is None:
        return None
    lattice, cut, arcs = field
    pts = lattice.points[lattice.main]
    if start is None:
        start = int(lattice.main[rng.integers(len(pts))])
    near = [int(lattice.main[np.argmin(np.linalg.norm(pts - np.asarray(c), axis=1))]) for c, _ in scene.hot]
    goals = near + [int(g) for g in rng.choice(lattice.main, size=int(rng.integers(1, 3)))]
    sources = [start] + goals
    dist, pred = dijkstra(lattice.graph, directed=False, indices=sources, return_predecessors=True)
    ends = [None]
    if with_end:
        share = {"kinematic": 0.5, "double-integrator": 0.3, "unicycle": 0.4}[v.dynamics]
        reach = share * (T - 1) * v.step
        ok = np.flatnonzero((dist[0] > 0.2 * reach) & (dist[0] <= reach)) if reach > 0 else []
        if len(ok) == 0:
            return None
        ends = [int(e) for e in rng.choice(ok, size=min(4, len(ok)), replace=False)]
    for end in ends:
        for chosen in (goals, goals[:1], []):
            nodes = [start] + chosen + ([] if end is None else [end])
            if len(nodes) < 2:
                continue
            first = _rounded(lattice.points[start]) if origin is None else np.asarray(origin, dtype=float)
            P = _polyline(_paths(lattice, pred, sources, nodes), first,
                          None if end is None else _rounded(lattice.points[end]), cut, v)
            if P is None:
                continue
            got = _timed(P, v, T, arcs)
            if got is not None and (got[1] or end is None):
                return P[0], (None if end is None else P[-1]), got[0]
    return None


# ----------------------------------------------------------------------------------------------- checker

class _Report:
    """The violations :func:`check` finds, and the largest use (value / bound) of every bound."""

    def __init__(self, tol: float):
        self.tol, self.violations, self.usage = tol, [], {}

    def _add(self, name: str, amounts: np.ndarray, limit: float, offset: int) -> None:
        for k in np.flatnonzero(amounts > limit):
            self.violations.append({"constraint": name, "step": int(k + offset), "amount": float(amounts[k])})

    def bound(self, name: str, ratio, offset: int = 0) -> None:
        """An inequality per step as value / bound: violated above 1 + tol; amount ratio - 1."""
        ratio = np.atleast_1d(np.asarray(ratio, dtype=float))
        if ratio.size:
            self.usage[name] = max(self.usage.get(name, 0.0), float(ratio.max()))
        self._add(name, ratio - 1.0, self.tol, offset)

    def excess(self, name: str, amount, offset: int = 0) -> None:
        """A residual (equality) or excess (inequality) per step in units of its scale: violated above tol."""
        self._add(name, np.abs(np.atleast_1d(np.asarray(amount, dtype=float))), self.tol, offset)

    def breach(self, name: str, step: int, amount: float) -> None:
        """A zone entered or the fence left at ``step`` (amount: how far, in step bounds)."""
        self.violations.append({"constraint": name, "step": int(step), "amount": float(amount)})


def _double_integrator_curve(report: _Report, c: dict, P: np.ndarray, V: np.ndarray) -> np.ndarray:
    """The double integrator's speed, acceleration, rests and knot consistency; its pieces of curve
    p_k + v_k tau + a_k tau^2 / 2 (a_k = (v_{k+1} - v_k) / dt, 0 <= tau <= dt) at SAMPLES + 1 points each
    (T - 1, SAMPLES + 1, 2). Between two samples the curve strays from their chord by at most
    |a_k| (dt / SAMPLES)^2 / 8."""
    dt, step = c["dt"], c["step"]
    A = np.diff(V, axis=0) / dt
    report.bound("speed", np.linalg.norm(V, axis=1) / c["max_speed"])
    report.bound("accel", np.linalg.norm(A, axis=1) / c["max_accel"])
    report.excess("at rest", np.linalg.norm(V[0]) * dt / step)
    if not c["end_free"]:
        report.excess("at rest", np.linalg.norm(V[-1]) * dt / step, len(V) - 1)
    report.excess("knots", np.linalg.norm(np.diff(P, axis=0) - (V[:-1] + V[1:]) * dt / 2, axis=1) / step)
    tau = np.linspace(0.0, dt, SAMPLES + 1)[None, :, None]
    return P[:-1, None] + V[:-1, None] * tau + 0.5 * A[:, None] * tau ** 2


def _unicycle_arcs(report: _Report, c: dict, P: np.ndarray, th: np.ndarray) -> np.ndarray:
    """The unicycle's steps: the chord along the mean heading (``arc``, in step bounds), forward
    (``reverse``), speed (arc length s = |c| (D/2) / sin(D/2) over max_speed dt), turn rate, least radius
    (``turn_radius``: the excess of min_turn_radius |D| over s, in step bounds) and the start heading; the
    exact arcs at SAMPLES + 1 points each (T - 1, SAMPLES + 1, 2). Between two samples an arc strays from
    their chord by at most s |D| / (8 SAMPLES^2)."""
    step, turn = c["step"], c["max_turn_rate"] * c["dt"]
    C, D = np.diff(P, axis=0), np.diff(th)
    phi = (th[:-1] + th[1:]) / 2
    along = C[:, 0] * np.cos(phi) + C[:, 1] * np.sin(phi)
    report.excess("arc", (-C[:, 0] * np.sin(phi) + C[:, 1] * np.cos(phi)) / step)
    if not c["reverse"]:
        report.excess("reverse", np.maximum(-along, 0.0) / step)
    s = np.linalg.norm(C, axis=1) / np.sinc(D / (2 * np.pi))
    report.bound("speed", s / step)
    report.bound("turn_rate", np.abs(D) / turn)
    if c["min_turn_radius"] > 0:
        report.excess("turn_radius", np.maximum(c["min_turn_radius"] * np.abs(D) - s, 0.0) / step)
        moving = s > 0
        report.usage["turn_radius"] = float(np.max(c["min_turn_radius"] * np.abs(D[moving]) / s[moving], initial=0))
    if c["start_heading"] is not None:
        report.excess("start_heading", (th[0] - c["start_heading"]) / turn)
    signed = np.where(along < 0, -s, s)
    u = np.linspace(0.0, 1.0, SAMPLES + 1)[None, :]
    chord = signed[:, None] * u * np.sinc(u * D[:, None] / (2 * np.pi))
    ang = th[:-1, None] + u * D[:, None] / 2
    return P[:-1, None] + chord[..., None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)


def _room(report: _Report, c: dict, curve: np.ndarray) -> float:
    """Zones, fence and box along the pieces of path ``curve`` (n, K, 2): a piece that enters a zone's interior
    (the zone shrunk by EPS x the extent) or leaves the fence (grown as much) is a breach, its amount the
    length inside (or outside) or the depth of its deepest sample, whichever is more, in step bounds. The box
    holds every sample to tol of the box's side (as the planner's verdict measures its bounds). Returns the
    least room to a zone or the fence boundary."""
    step, eps = c["step"], EPS * c["extent"]
    lines = shapely.linestrings(curve)
    lo, hi = np.asarray(c["lo"]), np.asarray(c["hi"])
    flat = curve.reshape(-1, 2)
    outside = (np.maximum(lo - flat, flat - hi) / (hi - lo)).max(axis=1)
    report.excess("box", np.maximum(outside, 0.0).reshape(curve.shape[:2]).max(axis=1))
    room = math.inf
    zones = [Polygon(z) for z in c["zones"]]
    if zones:
        shrunk = [shapely.buffer(z, -eps, join_style="mitre") for z in zones]
        union = unary_union(shrunk)
        shapely.prepare(union)
        for k in np.flatnonzero(shapely.intersects(lines, union)):
            for i, z in enumerate(shrunk):
                if z.intersects(lines[k]):
                    inside = shapely.contains_xy(z, curve[k, :, 0], curve[k, :, 1])
                    depth = float(np.max(shapely.distance(z.exterior, shapely.points(curve[k][inside])),
                                         initial=0.0))
                    report.breach(f"keep_out[{i}]", k, max(z.intersection(lines[k]).length, depth) / step)
        room = float(np.min(shapely.distance(lines, unary_union(zones))))
    if c["fence"] is not None:
        fence = Polygon(c["fence"])
        grown = shapely.buffer(fence, eps, join_style="mitre")
        inside = shapely.covered_by(lines, grown)
        for k in np.flatnonzero(~inside):
            out = ~shapely.contains_xy(grown, curve[k, :, 0], curve[k, :, 1])
            depth = float(np.max(shapely.distance(fence.exterior, shapely.points(curve[k][out])), initial=0.0))
            report.breach("geofence", k, max(lines[k].difference(fence).length, depth) / step)
        room = min(room, float(np.min(shapely.distance(lines, fence.exterior))))
    return room


def check(problem: ZooProblem, columns, states: np.ndarray, tol: float = 1e-3) -> dict:
    """The independent verdict of a trajectory ``states`` (T, len(columns)) in the planner's CSV columns after
    ``t`` (x,y; x,y,vx,vy; x,y,heading) for a plane problem: every step at most the step bound (1 + tol), the
    box (to tol of its side), the start and end within tol step bounds, every segment (kinematic), piece of
    curve (double integrator) or arc (unicycle) out of every zone's interior and inside the fence (exactly:
    touching a boundary is allowed, entering by more than EPS x the extent is not), and the dynamics' bounds
    (see :func:`_double_integrator_curve` and :func:`_unicycle_arcs`).

    A fleet's (``check["agents"]`` = A) ``states`` are (A, T, len(columns)), agent by agent as the CSV's
    ``agent`` column orders them; every agent is checked as one robot from its own start to its own end (the
    rows of ``check["start"]`` and ``check["end"]``). Point-robot agents have no separation bound (the
    planner keeps none: ``--min-separation`` is the drones', multirotors' and arms'), so none is checked.

    Returns ``feasible``, ``violations`` (``constraint``, ``step``, ``amount``: the relative excess over a
    bound, or a residual or breach in step bounds; a fleet's also ``agent``), ``usage`` (the largest value /
    bound of each bound) and ``min_room`` (the least distance from the path to a zone or to the fence's
    boundary; 0 when it touches or breaches one)."""
    c = problem.check
    agents = c.get("agents")
    if agents is None:
        return _check_one(c, columns, states, tol)
    S = np.asarray(states, dtype=float)
    if S.ndim != 3 or len(S) != agents:
        return {"feasible": False, "violations": [{"constraint": "shape", "step": 0, "amount": math.inf, "agent": 0}],
                "usage": {}, "min_room": -math.inf}
    violations, usage, room = [], {}, math.inf
    for a in range(agents):
        one = dict(c, start=c["start"][a], end=None if c["end"] is None else c["end"][a])
        verdict = _check_one(one, columns, S[a], tol)
        violations += [dict(v, agent=a) for v in verdict["violations"]]
        for name, u in verdict["usage"].items():
            usage[name] = max(usage.get(name, 0.0), u)
        room = min(room, verdict["min_room"])
    return {"feasible": not violations, "violations": violations, "usage": usage, "min_room": room}


def _check_one(c: dict, columns, states: np.ndarray, tol: float) -> dict:
    """:func:`check` of one robot's trajectory (T, len(columns)) against the check data ``c``."""
    cols = list(columns)
    S = np.asarray(states, dtype=float)
    report = _Report(tol)
    if S.ndim != 2 or S.shape != (c["horizon"], len(cols)) or not np.all(np.isfinite(S)):
        report.breach("shape", 0, math.inf)
        return {"feasible": False, "violations": report.violations, "usage": {}, "min_room": -math.inf}
    P = S[:, [cols.index("x"), cols.index("y")]]
    step = c["step"]
    if c["dynamics"] == "double-integrator":
        curve = _double_integrator_curve(report, c, P, S[:, [cols.index("vx"), cols.index("vy")]])
    elif c["dynamics"] == "unicycle":
        curve = _unicycle_arcs(report, c, P, S[:, cols.index("heading")])
    else:
        curve = np.stack([P[:-1], P[1:]], axis=1)
    report.bound("step", np.linalg.norm(np.diff(P, axis=0), axis=1) / step)
    report.excess("start", np.linalg.norm(P[0] - c["start"]) / step)
    if c["end"] is not None:
        report.excess("end", np.linalg.norm(P[-1] - c["end"]) / step, len(P) - 1)
    room = _room(report, c, curve)
    return {"feasible": not report.violations, "violations": report.violations, "usage": report.usage,
            "min_room": room}


# ---------------------------------------------------------------------------------------------- problems

def _flow(value) -> str:
    """A YAML value on one line (flow style): mappings, lists, strings, booleans and numbers written exactly
    (repr, with the '.0' YAML 1.1 needs to read 1e-05 as a number)."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_flow(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_flow(v) for v in value) + "]"
    if isinstance(value, (bool, str)):
        return str(value).lower() if isinstance(value, bool) else value
    text = repr(float(value))
    return text.replace("e", ".0e") if "e" in text and "." not in text else text


def _spec(scene: Scene, v: Vehicle, start, end, heading, title: str) -> str:
    """The spec YAML, one line per entry as the examples are written: domain box, utility (uniform 0.2
    plus the hot spots), zones, fence, robot."""
    robot = {"start": _point(start) + ([float(heading)] if heading is not None else [])}
    if end is not None:
        robot["end"] = _point(end)
    if v.dynamics == "kinematic":
        robot.update(max_step=v.step, dt=v.dt)
    if v.end_free:
        robot["end_free"] = True
    utility = [{"type": "uniform", "weight": 0.2}] + [
        {"type": "gaussian", "center": list(c), "sigma": s, "weight": 1.0} for c, s in scene.hot]
    lines = [f"# {title}", "domain:", f"  box: {_flow({'lo': list(scene.lo), 'hi': list(scene.hi)})}", "utility:"]
    lines += [f"  - {_flow(term)}" for term in utility]
    if scene.zones:
        lines += ["keep_out:"] + [f"  - {kind}: {_flow(data)}" for z in scene.zones for kind, data in z.items()]
    if scene.fence is not None:
        lines.append(f"geofence: {_flow({'polygon': [list(q) for q in scene.fence]})}")
    lines += ["robot:"] + [f"  {key}: {_flow(value)}" for key, value in robot.items()]
    return "\n".join(lines) + "\n"


def _point(p) -> list:
    """A point [x, y], or one row per agent [[x, y], ...] (a fleet's (A, 2))."""
    p = np.asarray(p, dtype=float)
    return [float(p[0]), float(p[1])] if p.ndim == 1 else [[float(q[0]), float(q[1])] for q in p]


def _args(v: Vehicle, T: int, bandwidth: float | None, agents: int | None = None) -> list:
    """The ``emmd plan`` arguments: the spec, the horizon, the agents of a fleet, the dynamics and their bounds."""
    args = ["--spec", "spec.yaml", "--horizon", str(T)]
    if agents is not None:
        args += ["--agents", str(agents)]
    if v.dynamics == "double-integrator":
        args += ["--dynamics", v.dynamics, "--dt", repr(v.dt), "--max-speed", repr(v.max_speed),
                 "--max-accel", repr(v.max_accel)]
    elif v.dynamics == "unicycle":
        args += ["--dynamics", v.dynamics, "--dt", repr(v.dt), "--max-speed", repr(v.max_speed),
                 "--max-turn-rate", repr(v.max_turn_rate)]
        if v.min_turn_radius > 0:
            args += ["--min-turn-radius", repr(v.min_turn_radius)]
    if bandwidth is not None:
        args += ["--bandwidth", repr(bandwidth)]
    return args


def _check_data(scene: Scene, v: Vehicle, T: int, start, end, heading, agents: int | None = None) -> dict:
    """What :func:`check` needs, in the problem's units (a fleet's: ``agents``, and ``start`` and ``end`` one
    row per agent)."""
    data = {"dynamics": v.dynamics, "horizon": T, "lo": list(scene.lo), "hi": list(scene.hi),
            "extent": scene.extent, "zones": [zone_polygon(z).tolist() for z in scene.zones],
            "fence": None if scene.fence is None else [list(p) for p in scene.fence],
            "step": v.step, "dt": v.dt, "start": _point(start), "start_heading": heading,
            "end": None if end is None else _point(end), "max_speed": v.max_speed,
            "max_accel": v.max_accel, "max_turn_rate": v.max_turn_rate, "min_turn_radius": v.min_turn_radius,
            "reverse": False, "end_free": v.end_free}
    if agents is not None:
        data["agents"] = agents
    return data


def _problem(name: str, klass: str, scene: Scene, v: Vehicle, T: int, start, end, heading, witness,
             bandwidth=None, expect: str = "feasible", reason: str = "", seeds=(0,), tags=None,
             agents: int | None = None) -> ZooProblem:
    """The ZooProblem record of a scene, vehicle and request (``agents``: a fleet's, start and end (A, 2))."""
    title = f"{name}: {scene.shape}" + ("" if agents is None else f", {agents} agents")
    return ZooProblem(name=name, klass=klass, robot="point",
                      files={"spec.yaml": _spec(scene, v, start, end, heading, title)},
                      args=_args(v, T, bandwidth, agents), witness=witness, witness_columns=COLUMNS[v.dynamics],
                      dt=v.dt, check=_check_data(scene, v, T, start, end, heading, agents), expect=expect,
                      reason=reason, seeds=seeds, tags=dict(tags or {}))


def _certified(problem: ZooProblem) -> bool:
    """Whether the witness passes :func:`check` (to 1e-9), keeps ROOM step bounds from the zones and the
    fence, and uses at most SPEED of every bound."""
    verdict = check(problem, problem.witness_columns, problem.witness, tol=1e-9)
    return (verdict["feasible"] and verdict["min_room"] >= ROOM * problem.check["step"]
            and all(u <= SPEED * (1 + 1e-9) for u in verdict["usage"].values()))


def _scene(rng, klass: str, i: int, dynamics: str, step: float, known: bool) -> Scene | None:
    """A normalized scene of the class (problem i picks the walls' main shape and the maze's size), or None
    when this draw gives none."""
    if klass == "walls":
        return _walls(rng, "zigzag" if known else ("zigzag", "T", "L", "bar", "T", "L")[i], known)
    if klass == "maze":
        return _maze(rng, 3 + i % 4)
    if klass == "corridor":
        return _corridor(rng, step, dynamics == "unicycle")
    return _zones(rng)


def _layout(rng, klass: str, dynamics: str, i: int, known: bool) -> tuple[float, list, bool, list, float, int]:
    """Scale, origin, transpose, mirror flips, normalized step bound and horizon of problem i."""
    c, d = CLASSES.index(klass), DYNAMICS.index(dynamics)
    if known:
        return 1.0, [0.0, 0.0], False, [False, False], KNOWN_HARD.step, 300
    scale = SCALES[(i + c) % len(SCALES)]
    origin = [round(float(u), 2) * scale for u in rng.uniform(-2, 2, 2)]
    return (scale, origin, bool(rng.random() < 0.5), [bool(f) for f in rng.random(2) < 0.5],
            1.0 / float(rng.uniform(15, 60)), HORIZONS[(i + d) % len(HORIZONS)])


def _feasible(klass: str, dynamics: str, i: int, draw: int = 0) -> ZooProblem:
    """Problem i of a (class, dynamics) pair: the first draw whose witness is certified (``draw`` > 0: of the
    hold-out set of that number, other random draws of the same generators, named ``.../h<draw>``)."""
    known = klass == "walls" and dynamics == "unicycle" and i == 0
    for attempt in range(ATTEMPTS):
        rng = _rng("plane", klass, dynamics, i, attempt, *(("holdout", draw) if draw else ()))
        scale, origin, swap, flips, step, T = _layout(rng, klass, dynamics, i, known)
        scene = _scene(rng, klass, i, dynamics, step, known)
        if scene is None:
            continue
        scene = _placed(scene, scale, origin, swap, flips)
        v = KNOWN_HARD if known else _vehicle(rng, dynamics, step * scale, scene.passage, scene.extent, i)
        got = _witness(scene, v, T, rng, with_end=i % 2 == 1)
        if got is None:
            continue
        start, end, W = got
        heading = float(W[0, 2]) if v.heading else None
        name = f"plane/{klass}/{dynamics}/{i}" + (f"/h{draw}" if draw else "")
        tags = {"scale": scene.extent, "T": T, "dynamics": dynamics, "shape": scene.shape, "end": end is not None,
                "known_hard": known, "start_heading": heading is not None, "min_turn_radius": v.min_turn_radius > 0,
                "witness_length": float(np.sum(np.linalg.norm(np.diff(W[:, :2], axis=0), axis=1)))}
        problem = _problem(name, f"plane-{klass}-{dynamics}", scene, v, T, start, end, heading, W,
                           bandwidth=0.04 if known else None, seeds=SEEDS.get(klass, (0,)), tags=tags)
        if _certified(problem):
            return problem
    raise RuntimeError(f"no certified witness for plane/{klass}/{dynamics}/{i} in {ATTEMPTS} draws")


FLEET = (("walls", 2), ("zones", 3), ("walls", 3), ("zones", 2), ("walls", 2), ("zones", 3))  # (scene, agents)
FLEET_HORIZONS = (60, 100, 150, 200, 100, 150)  # steps per agent
FLEET_WALLS = ("zigzag", "L", "T")              # the main wall of the fleet's walls scenes 0, 2, 4
FLEET_APART = 0.15                              # the agents' starts at least this share of the extent apart


def _fleet(i: int, draw: int = 0) -> ZooProblem:
    """Fleet problem i (kinematic point robots, ``--agents`` A): a walls or zones scene (their builders), one
    start per agent (lattice nodes FLEET_APART of the extent apart), ends for problems 4 and 5; the witness
    (A, T, 2) one kinematic witness per agent from its own start (:func:`_witness`); the first certified draw."""
    klass, agents = FLEET[i]
    for attempt in range(ATTEMPTS):
        rng = _rng("plane", "fleet", "kinematic", i, attempt, *(("holdout", draw) if draw else ()))
        scale = SCALES[i % len(SCALES)]
        origin = [round(float(u), 2) * scale for u in rng.uniform(-2, 2, 2)]
        swap, flips = bool(rng.random() < 0.5), [bool(f) for f in rng.random(2) < 0.5]
        step, T = 1.0 / float(rng.uniform(15, 60)), FLEET_HORIZONS[i]
        scene = _walls(rng, FLEET_WALLS[i // 2], False) if klass == "walls" else _zones(rng)
        if scene is None:
            continue
        scene = _placed(scene, scale, origin, swap, flips)
        v = _vehicle(rng, "kinematic", step * scale, scene.passage, scene.extent, i)
        field = _field(scene, v)
        if field is None:
            continue
        lattice = field[0]
        for _ in range(50):
            nodes = [int(n) for n in rng.choice(lattice.main, size=agents, replace=False)]
            pts = lattice.points[nodes]
            gaps = np.linalg.norm(pts[:, None] - pts[None], axis=-1)[np.triu_indices(agents, 1)]
            if gaps.min() >= FLEET_APART * scene.extent:
                break
        else:
            continue
        got = [_witness(scene, v, T, rng, with_end=i >= 4, start=n, field=field) for n in nodes]
        if any(g is None for g in got):
            continue
        start = np.array([g[0] for g in got])
        end = None if i < 4 else np.array([g[1] for g in got])
        W = np.stack([g[2] for g in got])
        name = f"plane/fleet/kinematic/{i}" + (f"/h{draw}" if draw else "")
        tags = {"scale": scene.extent, "T": T, "dynamics": "kinematic", "shape": scene.shape, "scene": klass,
                "agents": agents, "end": end is not None,
                "witness_length": float(np.sum(np.linalg.norm(np.diff(W, axis=1), axis=-1)))}
        problem = _problem(name, "plane-fleet-kinematic", scene, v, T, start, end, None, W,
                           seeds=SEEDS["fleet"], tags=tags, agents=agents)
        if _certified(problem):
            return problem
    raise RuntimeError(f"no certified witness for plane/fleet/kinematic/{i} in {ATTEMPTS} draws")


SWEEP_HORIZONS = (30, 60, 100, 150, 200, 300)  # steps: each sweep scene at every one of them
SWEEP_SEED = 0       # the internal seed of the sweep's zones scene
SWEEP_SCALE = 30.0   # ... its box's longest side
SWEEP_STEPS = 40     # ... its step bound: the extent / SWEEP_STEPS

# The yard of the example examples/obstacles_2d.yaml, copied here as data (the zoo reads no example file): a
# 40 x 30 m box, a wall box, an L-shaped shed prism and a geofence with a notch; the utility uniform 0.2 plus
# two gaussians (sigma 3, weight 1) behind the wall; the start [2, 2], max_step 1.0, dt 1.0.
YARD = Scene(lo=(0.0, 0.0), hi=(40.0, 30.0),
             zones=({"box": {"lo": [19.0, 4.0], "hi": [21.0, 26.0]}},  # a wall
                    {"prism": {"polygon": [[26.0, 22.0], [36.0, 22.0], [36.0, 28.0], [34.0, 28.0], [34.0, 24.0],
                                           [26.0, 24.0]]}}),  # an L-shaped shed
             fence=((1.0, 1.0), (39.0, 1.0), (39.0, 29.0), (24.0, 29.0), (20.0, 27.5), (16.0, 29.0), (1.0, 29.0)),
             hot=(((8.0, 15.0), 3.0), ((32.0, 15.0), 3.0)), passage=1.0,
             shape="the yard of the example examples/obstacles_2d.yaml (a wall, an L-shaped shed, a notched fence)")
YARD_START = (2.0, 2.0)
YARD_ROBOT = Vehicle("kinematic", step=1.0, dt=1.0)


def _sweep_scenes() -> list[tuple[str, Scene, Vehicle, np.ndarray | None]]:
    """The sweep's two scenes (key, scene, kinematic vehicle, the spec's start or None): the yard (its start
    YARD_START), and a zones-class scene (:func:`_zones`, seed SWEEP_SEED) at scale SWEEP_SCALE with a step
    bound of its extent / SWEEP_STEPS (its start: the lattice node nearest the box's low corner)."""
    scene = _placed(_zones(_rng("plane", "sweep", "zones", SWEEP_SEED)), SWEEP_SCALE, [0.0, 0.0], False,
                    [False, False])
    v = Vehicle("kinematic", step=_sig(scene.extent / SWEEP_STEPS, 6), dt=1.0)
    return [("yard", YARD, YARD_ROBOT, np.array(YARD_START)), ("zones", scene, v, None)]


def _sweep() -> list[ZooProblem]:
    """The sweep class (``plane-sweep-kinematic``): each of :func:`_sweep_scenes` at every horizon of
    SWEEP_HORIZONS, in that order (``plane/sweep/kinematic/<i>``); the witness the kinematic one from the
    start (:func:`_witness`, the first certified draw); tagged ``T`` and ``crosses``: whether (T - 1) step
    bounds reach the geodesic distance (the witness lattice's, Dijkstra) from the start to its farthest node."""
    out = []
    for key, scene, v, origin in _sweep_scenes():
        field = _field(scene, v)
        if field is None:
            raise RuntimeError(f"no lattice for the sweep's {key} scene")
        lattice = field[0]
        pts = lattice.points[lattice.main]
        aim = np.asarray(scene.lo) if origin is None else origin
        node = int(lattice.main[np.argmin(np.linalg.norm(pts - aim, axis=1))])
        start = _rounded(lattice.points[node]) if origin is None else origin
        dist = dijkstra(lattice.graph, directed=False, indices=node)
        farthest = float(np.max(dist[lattice.main])) + float(np.linalg.norm(lattice.points[node] - start))
        for T in SWEEP_HORIZONS:
            i = len(out)
            name = f"plane/sweep/kinematic/{i}"
            for attempt in range(ATTEMPTS):
                got = _witness(scene, v, T, _rng("plane", "sweep", key, attempt), with_end=False, start=node,
                               field=field, origin=origin)
                if got is None:
                    continue
                tags = {"T": T, "crosses": bool((T - 1) * v.step >= farthest)}
                problem = _problem(name, "plane-sweep-kinematic", scene, v, T, got[0], None, None, got[2],
                                   tags=tags)
                if _certified(problem):
                    out.append(problem)
                    break
            else:
                raise RuntimeError(f"no certified witness for {name} in {ATTEMPTS} draws")
    return out


INFEASIBLE = (  # (case, class, dynamics, reason: a word of the planner's error message)
    ("start-in-wall", "walls", "kinematic", "keep-out"),
    ("start-in-wall", "maze", "unicycle", "keep-out"),
    ("start-in-zone", "zones", "double-integrator", "keep-out"),
    ("start-outside-fence", "zones", "kinematic", "geofence"),
    ("start-outside-fence", "zones", "unicycle", "geofence"),
    ("end-out-of-reach", "corridor", "kinematic", "reach"),
    ("end-out-of-reach", "walls", "double-integrator", "reach"),
)


def _infeasible(case: str, klass: str, dynamics: str, reason: str) -> ZooProblem:
    """A problem no plan can satisfy: a start inside the first zone, a start in the box but outside the
    fence, or an end 1.5 times farther from the start than the horizon reaches (T = 30, the box's corners)."""
    for attempt in range(ATTEMPTS):
        rng = _rng("plane", "infeasible", case, dynamics, attempt)
        scale, origin, swap, flips, step, T = _layout(rng, klass, dynamics, 1, False)
        scene = _scene(rng, klass, 1, dynamics, step, False)
        if scene is not None:
            break
    else:
        raise RuntimeError(f"no scene for plane/infeasible/{case}-{dynamics} in {ATTEMPTS} draws")
    scene = _placed(scene, scale, origin, swap, flips)
    v = _vehicle(rng, dynamics, scene.extent / 60, scene.passage, scene.extent, 1)
    lo, hi = np.asarray(scene.lo), np.asarray(scene.hi)
    end = None
    if case.startswith("start-in"):
        start = np.asarray(Polygon(zone_polygon(scene.zones[0])).representative_point().coords[0])
    elif case == "start-outside-fence":
        box = rectangle(*lo, *hi)
        start = np.asarray(box.difference(Polygon(scene.fence)).representative_point().coords[0])
    else:
        T = 30
        h = scene.extent / GRID
        free = _lattice(scene, _allowed(scene, NODE * h, NODE * h), h)
        pts = free.points[free.main]
        start = pts[np.argmin(np.linalg.norm(pts - lo, axis=1))]
        end = pts[np.argmin(np.linalg.norm(pts - hi, axis=1))]
        assert np.linalg.norm(end - start) > 1.5 * (T - 1) * v.step
    start = _rounded(start)
    end = None if end is None else _rounded(end)
    name = f"plane/infeasible/{case}-{dynamics}/0"
    return _problem(name, "plane-infeasible", scene, v, T, start, end, None, None, expect="infeasible",
                    reason=reason, tags={"scale": scene.extent, "T": T, "dynamics": dynamics, "case": case})


def problems(draw: int = 0) -> list[ZooProblem]:
    """Every plane problem: PER_PAIR feasible ones per (class, dynamics), the infeasible ones, the fleet's,
    then the sweep's (each class added after the others, so that they keep their places; deterministic: the
    same list on every call). ``draw`` > 0: a hold-out set, the feasible and fleet problems drawn afresh."""
    if draw:
        return [_feasible(k, d, i, draw) for k in CLASSES for d in DYNAMICS for i in range(PER_PAIR)] + \
            [_fleet(i, draw) for i in range(len(FLEET))]
    out = [_feasible(k, d, i) for k in CLASSES for d in DYNAMICS for i in range(PER_PAIR)]
    out += [_infeasible(*case) for case in INFEASIBLE] + [_fleet(i) for i in range(len(FLEET))]
    return out + _sweep()
