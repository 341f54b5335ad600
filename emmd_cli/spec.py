"""The YAML utility spec (``--spec``): schema, loading and validation.

Every model forbids unknown keys, so a typo is reported with the key's name.
Lengths are in the units of the domain (whatever the mesh file uses); angles in
radians. Relative paths are resolved against the spec file's folder. The YAML itself is bounded
(:func:`load_yaml`, also for JOBS.yaml): ``MAX_YAML_BYTES``, ``MAX_YAML_DEPTH`` levels of nesting,
``MAX_YAML_NODES`` values with aliases expanded, and string keys only.

Example (see ``examples/`` for commented files)::

    domain: {mesh: part.stl}
    utility:
      - {type: uniform, weight: 1}
      - {type: gaussian, center: [0, 0, 0.1], sigma: 0.05, weight: 4}
      - {type: cone, direction: [0, 0, 1], half_angle: 0.6, weight: 2}
      - {type: region, lo: [0, 0, 0], hi: [1, 1, 1], weight: 1}
      - {type: exclude, lo: [-1, -1, -1], hi: [0, 0, 0]}
      - {type: field, name: quality, weight: 1}
    sampling: {count: 2000, seed: 0, standoff: 0.02}
    robot: {start: [0, 0, 0.3], max_step: 0.05}
    solver: {max_iter: 400}
    bandwidth: auto
"""

from __future__ import annotations

import math
import re
from collections.abc import Hashable
from pathlib import Path
from typing import Annotated, Literal, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from emmd_cli import bundled
from emmd_cli.errors import InputError
from emmd_cli.text import read_text, size_text, source_name


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


Vector = Annotated[list[float], Field(min_length=2, max_length=100)]  # a point of the domain (2 to 100 coordinates)
BoxCorner = Annotated[list[float], Field(min_length=2, max_length=100)]


class BoxSpec(_Strict):
    """An axis-aligned box [lo, hi] of 2 to 100 dimensions."""

    lo: BoxCorner
    hi: BoxCorner

    @model_validator(mode="after")
    def _check(self):
        if len(self.lo) != len(self.hi):
            raise ValueError("box lo and hi must have the same length")
        if any(h <= l for l, h in zip(self.lo, self.hi)):
            raise ValueError("box hi must be greater than lo on every axis")
        return self


class DomainSpec(_Strict):
    """Exactly one of ``box``, ``mesh`` (surface file) or ``points`` (point cloud / sample file)."""

    box: BoxSpec | None = None
    mesh: str | None = None
    points: str | None = None

    @model_validator(mode="after")
    def _one(self):
        given = [k for k in ("box", "mesh", "points") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("domain needs exactly one of 'box', 'mesh' or 'points'")
        return self


ZRange = Annotated[list[float], Field(min_length=2, max_length=2)]
XY = Annotated[list[float], Field(min_length=2, max_length=2)]


def _z_increasing(z):
    if z is not None and not z[0] < z[1]:
        raise ValueError("z must be [z0, z1] with z0 < z1")
    return z


class CylinderSpec(_Strict):
    """A vertical cylinder: ``center`` [x, y], ``radius`` (a length), ``z`` [z0, z1]."""

    center: XY
    radius: float = Field(gt=0)
    z: ZRange

    @model_validator(mode="after")
    def _check(self):
        _z_increasing(self.z)
        return self


class PrismSpec(_Strict):
    """A simple polygon [[x, y], ...] (not necessarily convex), extruded over ``z`` [z0, z1]; without
    ``z`` a region of the plane (2-D domains)."""

    polygon: Annotated[list[XY], Field(min_length=3, max_length=10_000)]
    z: ZRange | None = None

    @model_validator(mode="after")
    def _check(self):
        _z_increasing(self.z)
        return self


class MeshZoneSpec(_Strict):
    """A mesh file (relative to the spec) whose body, grown by ``clearance`` (a length), is kept out of."""

    file: str
    clearance: float = Field(0.0, ge=0)


class KeepOutSpec(_Strict):
    """One keep-out zone: exactly one of ``box``, ``cylinder``, ``prism`` or ``mesh``."""

    box: BoxSpec | None = None
    cylinder: CylinderSpec | None = None
    prism: PrismSpec | None = None
    mesh: MeshZoneSpec | None = None

    @model_validator(mode="after")
    def _one(self):
        given = [k for k in ("box", "cylinder", "prism", "mesh") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("a keep_out zone needs exactly one of 'box', 'cylinder', 'prism' or 'mesh'")
        return self


class _Term(_Strict):
    weight: float = Field(1.0, ge=0)


class Uniform(_Term):
    """Utility ``weight`` everywhere."""

    type: Literal["uniform"]


class Gaussian(_Term):
    """``weight * exp(-|s - center|^2 / (2 sigma^2))`` at surface point s; sigma is a length. With ``path``
    (a polyline of points) and ``speed`` (domain units per second) the centre moves along the path from its
    first point at t = 0 and stops at its end (``center`` then defaults to the path's start). With
    ``reveal_radius`` (a length) the term is unknown to ``emmd replan`` until a state is executed within that
    distance of its centre (``emmd plan`` knows it from the start: the clairvoyant reference)."""

    type: Literal["gaussian"]
    center: Vector | None = None
    sigma: float = Field(gt=0)
    path: Annotated[list[Vector], Field(min_length=2)] | None = None
    speed: float | None = Field(None, gt=0)
    reveal_radius: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _moving(self):
        if (self.path is None) != (self.speed is None):
            raise ValueError("a moving gaussian needs both path and speed")
        if self.center is None and self.path is None:
            raise ValueError("a gaussian needs a center (or a path and a speed)")
        return self


class Cone(_Term):
    """``weight`` where the surface normal lies within ``half_angle`` (radians) of ``direction``."""

    type: Literal["cone"]
    direction: Annotated[list[float], Field(min_length=3, max_length=3)]
    half_angle: float = Field(gt=0, le=math.pi)

    @field_validator("direction")
    @classmethod
    def _d(cls, v):
        if sum(c * c for c in v) == 0:
            raise ValueError("direction must be non-zero")
        return v


class Region(_Term, BoxSpec):
    """``weight`` inside the axis-aligned box [lo, hi]; with ``reveal_radius`` (a length) unknown to ``emmd
    replan`` until a state is executed within that distance of the box."""

    type: Literal["region"]
    reveal_radius: float | None = Field(None, gt=0)


class Exclude(BoxSpec):
    """Utility zero inside the axis-aligned box [lo, hi] (applied after all other terms)."""

    type: Literal["exclude"]


class FieldTerm(_Term):
    """``weight * value`` of a per-point field of the input (PLY colour channel or property, CSV column)."""

    type: Literal["field"]
    name: str = Field(min_length=1)


Term = Annotated[Union[Uniform, Gaussian, Cone, Region, Exclude, FieldTerm], Field(discriminator="type")]


class SamplingSpec(_Strict):
    count: int | None = Field(None, gt=0, strict=True)
    seed: int | None = Field(None, ge=0, strict=True)
    standoff: float | None = Field(None, ge=0)


class RobotSpec(_Strict):
    """``start``/``end``: one position, or one per agent; a drone's start may be x,y,z,qw,qx,qy,qz.

    ``dt`` is the time step (s) of every robot. ``max_turn`` (radians per step), ``clearance`` (a
    length) and ``flip_normals`` apply to drones; a panda's ``start``/``end`` are 7 joint angles
    (radians), ``object_pose`` places the mesh in the robot base frame and ``camera_offset`` puts
    the camera in the flange frame; a fleet of arms (``agents``) gives each arm's base pose in that frame
    (``bases``, one x,y,z,qw,qx,qy,qz per arm) and one start per arm or one for all. A point robot's
    ``dynamics`` is ``kinematic`` (a bound on each step) or ``double-integrator`` (``max_speed`` in
    length/s, ``max_accel`` in length/s^2; at rest at the start when one is given, and at the end unless
    ``end_free``) or ``unicycle`` (2-D: ``max_speed``, ``max_turn_rate`` in rad/s, ``min_turn_radius``,
    ``reverse``; ``start`` may be [x, y, heading]). A
    multirotor takes ``max_speed`` (horizontal), ``max_climb_rate``, ``max_accel``, ``end_free``,
    ``max_yaw_rate`` and ``max_pitch_rate`` (rad/s) and ``gimbal_pitch`` [min, max] in degrees; its
    ``start`` is x, y, z or x, y, z, yaw, pitch (radians).
    """

    start: list[float] | list[list[float]] | None = None
    end: list[float] | list[list[float]] | None = None
    max_step: float | None = Field(None, gt=0)
    max_turn: float | None = Field(None, gt=0, le=math.pi)
    clearance: float | None = Field(None, ge=0)
    flip_normals: bool | None = None
    dt: float | None = Field(None, gt=0)                 # seconds per step
    dynamics: Literal["kinematic", "double-integrator", "unicycle"] | None = None
    max_speed: float | None = Field(None, gt=0)          # double integrator: length per second
    max_accel: float | None = Field(None, gt=0)          # double integrator: length per second squared
    end_free: bool | None = None                         # double integrator: no rest at the end
    max_turn_rate: float | None = Field(None, gt=0)      # unicycle: radians per second
    min_turn_radius: float | None = Field(None, ge=0)    # unicycle: a length
    reverse: bool | None = None                          # unicycle: may drive backwards
    max_climb_rate: float | None = Field(None, gt=0)     # multirotor: length per second
    max_yaw_rate: float | None = Field(None, gt=0)       # multirotor: radians per second
    max_pitch_rate: float | None = Field(None, gt=0)     # multirotor: gimbal pitch, radians per second
    min_separation: float | None = Field(None, ge=0)     # fleets of drones, multirotors or arms: a length
    bases: list[Annotated[list[float], Field(min_length=7, max_length=7)]] | None = None  # arm fleets: poses
    gimbal_pitch: Annotated[list[float], Field(min_length=2, max_length=2)] | None = None  # multirotor: degrees
    object_pose: Annotated[list[float], Field(min_length=7, max_length=7)] | None = None  # x,y,z,qw,qx,qy,qz
    camera_offset: Annotated[list[float], Field(min_length=3, max_length=3)] | None = None  # flange frame, metres
    bounds: BoxSpec | None = None
    agents: int | None = Field(None, gt=0, strict=True)


class SolverSpec(_Strict):
    max_iter: int | None = Field(None, gt=0, strict=True)
    tol: float | None = Field(None, gt=0)
    smoothness: float | None = Field(None, ge=0)
    beta: Literal["polak-ribiere", "fletcher-reeves", "hestenes-stiefel", "dai-yuan", "hager-zhang"] | None = None
    schedule: bool | None = None
    restarts: int | None = Field(None, gt=0, le=64, strict=True)
    rtol: float | None = Field(None, ge=0, lt=1)
    workers: int | None = Field(None, gt=0, le=256, strict=True)


class Spec(_Strict):
    domain: DomainSpec | None = None
    utility: list[Term] = Field(default_factory=list)
    sampling: SamplingSpec = SamplingSpec()
    robot: RobotSpec = RobotSpec()
    solver: SolverSpec = SolverSpec()
    keep_out: Annotated[list[KeepOutSpec], Field(max_length=1000)] = Field(default_factory=list)
    geofence: PrismSpec | None = None
    bandwidth: Literal["auto", "moments"] | Annotated[float, Field(gt=0)] | None = None
    rotation_bandwidth: float | None = Field(None, gt=0)  # radians, drone pose kernel
    horizon: int | None = Field(None, gt=0, strict=True)
    base_dir: str = "."  # folder that relative paths refer to (set by load_spec)

    def resolve(self, path: str) -> str:
        """A path from the spec, relative to the spec file's folder."""
        p = Path(path).expanduser()
        return str(p if p.is_absolute() else Path(self.base_dir) / p)


def _describe(err: ValidationError) -> str:
    """One ``key.path: problem`` per bad key, without pydantic's union-branch labels."""
    by_loc: dict[str, str] = {}
    for e in err.errors():
        parts = [str(x) for x in e["loc"]
                 if not (isinstance(x, str) and (x in _TERM_TAGS or _BRANCH.match(x)))]
        loc = ".".join(parts) or "(top level)"
        msg = "unknown key" if e["type"] == "extra_forbidden" else e["msg"]
        by_loc.setdefault(loc, msg)
    return "; ".join(f"{loc}: {msg}" for loc, msg in by_loc.items())


_BRANCH = re.compile(r"^([a-z_]+\[.*\]|constrained-\w+|function-\w+.*)$")
_TERM_TAGS = {"uniform", "gaussian", "cone", "region", "exclude", "field"}


def parse_spec(data: object, base_dir: str = ".", source: str = "spec") -> Spec:
    """Validate an already-parsed YAML document; raise InputError naming the bad keys."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(f"{source}: the top level must be a mapping of keys, not {type(data).__name__}")
    if "base_dir" in data:
        raise InputError(f"{source}: base_dir: unknown key")
    try:
        return Spec.model_validate({**data, "base_dir": base_dir})
    except ValidationError as err:
        raise InputError(f"{source}: {_describe(err)}") from None


MAX_YAML_BYTES = 1 << 20      # 1 MiB: a spec or JOBS.yaml is a few kilobytes (PyYAML reads 0.1-0.5 MB/s)
MAX_YAML_DEPTH = 64           # mappings and sequences nested in one another (aliases followed)
MAX_YAML_NODES = 100_000      # scalars, sequences and mappings, with every alias expanded
_STR_TAG = "tag:yaml.org,2002:str"


class _Structure(Exception):
    """A YAML document beyond the limits of :func:`load_yaml`: where (a key path) and what."""

    def __init__(self, path: list[str], problem: str):
        super().__init__(problem)
        self.path, self.problem = path, problem


def _segment(parent, index) -> str:
    """The key path segment of a node composed under ``parent``: ``[i]``, ``.key`` or ``.{key}`` (a key
    itself, or a value under a key that is not a plain string)."""
    if parent is None:
        return ""
    if isinstance(index, int):
        return f"[{index}]"
    if isinstance(index, yaml.ScalarNode) and index.tag == _STR_TAG:
        return f".{index.value}"
    return ".{key}"


def _key_path(path: list[str]) -> str:
    """``robot.start[2]`` from its segments (``(top level)`` when empty); a path over 100 characters is cut."""
    text = "".join(path).lstrip(".") or "(top level)"
    return text if len(text) <= 100 else text[:97] + "..."


def _too_deep(path: list[str]) -> _Structure:
    return _Structure(path, f"nested more than {MAX_YAML_DEPTH} levels deep")


def _too_many(path: list[str]) -> _Structure:
    return _Structure(path, f"more than {MAX_YAML_NODES:,} values (aliases expanded)")


class UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a mapping that repeats a key (PyYAML keeps the last one), and
    composing at most ``MAX_YAML_DEPTH`` levels and ``MAX_YAML_NODES`` nodes (PyYAML's composer recurses
    once per level: 10,000 levels would be a RecursionError). Use it through :func:`load_yaml`."""

    def __init__(self, stream):
        super().__init__(stream)
        self.key_path: list[str] = []  # segments from the root to the node being composed
        self.composed = 0

    def compose_node(self, parent, index):
        self.key_path.append(_segment(parent, index))
        try:
            if len(self.key_path) > MAX_YAML_DEPTH + 1:  # the root is the first segment
                raise _too_deep(list(self.key_path))
            self.composed += 1
            if self.composed > MAX_YAML_NODES:
                raise _too_many(list(self.key_path))
            return super().compose_node(parent, index)
        finally:
            self.key_path.pop()

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if isinstance(key, Hashable) and key in seen:
                raise yaml.constructor.ConstructorError(None, None, f"duplicate key '{key}'", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


def _key_kind(node) -> str:
    """A mapping key that is not a plain string, for messages: ``the int 1``, ``a sequence``."""
    if isinstance(node, yaml.ScalarNode):
        tag = node.tag.rsplit(":", 1)[-1]
        return "a merge key (<<)" if tag == "merge" else f"the {tag} {node.value!r} (quote it to make it a string)"
    return "a sequence" if isinstance(node, yaml.SequenceNode) else "a mapping"


def _check_structure(root) -> None:
    """Walk the composed document with every alias followed, iteratively: at most ``MAX_YAML_DEPTH`` levels
    and ``MAX_YAML_NODES`` nodes (an alias repeated inside aliases, the "billion laughs", counts each time
    it appears, and an alias inside itself is too deep), and every mapping key a string. Raises
    :class:`_Structure` with the key path of the first problem."""
    stack = [(root, [])]
    visited = 0
    while stack:
        node, path = stack.pop()
        visited += 1
        if visited > MAX_YAML_NODES:
            raise _too_many(path)
        if len(path) > MAX_YAML_DEPTH:
            raise _too_deep(path)
        if isinstance(node, yaml.SequenceNode):
            stack.extend((child, path + [f"[{i}]"]) for i, child in reversed(list(enumerate(node.value))))
        elif isinstance(node, yaml.MappingNode):
            for key, value in reversed(node.value):
                if not (isinstance(key, yaml.ScalarNode) and key.tag == _STR_TAG):
                    where = f" (line {key.start_mark.line + 1})" if key.start_mark is not None else ""
                    raise _Structure(path + [".{key}"], f"mapping keys must be strings, not {_key_kind(key)}{where}")
                stack.append((value, path + [f".{key.value}"]))


def load_yaml(text: str, source: str):
    """One YAML document (PyYAML's safe types, no repeated keys) within the limits: ``MAX_YAML_BYTES`` of
    UTF-8, ``MAX_YAML_DEPTH`` levels, ``MAX_YAML_NODES`` nodes with aliases expanded, string keys. A
    structure beyond them is InputError ``source: key.path: problem``; a syntax error is left to the
    caller as ``yaml.YAMLError``."""
    if len(text) > MAX_YAML_BYTES or len(text.encode("utf-8", "surrogatepass")) > MAX_YAML_BYTES:
        raise InputError(f"{source}: larger than the {size_text(MAX_YAML_BYTES)} limit for a YAML file")
    loader = UniqueKeyLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_structure(node)
        return loader.construct_document(node)
    except _Structure as err:
        raise InputError(f"{source}: {_key_path(err.path)}: {err.problem}") from None
    finally:
        loader.dispose()


def bundled_examples() -> dict[str, Path]:
    """The example specs shipped with emmd, by file stem."""
    return bundled.files("emmd_cli.examples", (".yaml",))


def resolve_spec(path: str) -> str:
    """A spec path: an existing file, ``-``, or a bundled example (``panda_box``, ``examples/panda_box.yaml``)."""
    if path == "-" or Path(path).exists():
        return path
    examples = bundled_examples()
    stem = Path(path).stem if Path(path).suffix.lower() in (".yaml", ".yml") else Path(path).name
    if stem in examples:
        return str(examples[stem])
    hint = f" (bundled examples: {', '.join(sorted(examples))})" if examples else ""
    raise InputError(f"spec file not found: {path}{hint}")


def named_files(path: str | None) -> list[str]:
    """The files a spec file names (its domain's mesh or points), for the output-onto-input check;
    none for no spec, a spec on standard input (read once, later) or a box domain."""
    if path is None or path == "-":
        return []
    spec = load_spec(path)
    d = spec.domain
    return [] if d is None else [spec.resolve(f) for f in (d.mesh, d.points) if f is not None]


def load_spec(path: str | None) -> Spec:
    """Read and validate a YAML spec file (``-``: standard input; None gives the empty spec)."""
    if path is None:
        return Spec()
    path = resolve_spec(path)
    text = read_text(path, MAX_YAML_BYTES, "a YAML file")  # stops reading at the limit
    try:
        data = load_yaml(text, source_name(path))
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise InputError(f"{path}: invalid YAML: {str(err).splitlines()[0]}{where}") from None
    base = Path.cwd() if path == "-" else Path(path).resolve().parent
    return parse_spec(data, base_dir=str(base), source=source_name(path))
