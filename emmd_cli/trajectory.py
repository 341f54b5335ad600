"""A typed trajectory: the robot kind and its states, one row per time step.

Kinds and their state columns (the CSV header after ``t``, and ``agent`` first with
several agents):

- ``point``: ``x,y`` or ``x,y,z`` (positions), or ``x1..xd`` in a box of d = 4 to 100 dimensions;
- ``drone``: ``x,y,z,qw,qx,qy,qz`` (camera position and unit quaternion, w first);
- ``multirotor``: the same, then ``yaw,gimbal_pitch`` (radians, :mod:`emmd_cli.geometry.gimbal`) and the
  velocities ``vx,vy,vz``;
- ``panda``: ``q1..q7,x,y,z,qw,qx,qy,qz`` (joint angles in radians, then the camera pose).

A double integrator also has velocities, columns ``vx,vy[,vz]`` after the positions, and a unicycle its
heading (radians, counter-clockwise from +x), column ``heading``. Step k is
at time k dt seconds. The camera looks along the body z axis of its rotation. Lengths in domain units.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.geometry.lie import matrix_from_quat

AXES = ("x", "y", "z")
MAX_DIM = 100  # boxes of up to 100 dimensions
QUATERNION = ("qw", "qx", "qy", "qz")
JOINTS = tuple(f"q{i}" for i in range(1, 8))
WIDTHS = {"point": tuple(range(2, MAX_DIM + 1)), "drone": (7,), "multirotor": (7,), "panda": (14,)}  # state columns per kind
KINDS = tuple(WIDTHS)

MAX_COORDINATE = 1e100  # the largest state value read: squared distances of such values stay finite


def axes(d: int) -> tuple[str, ...]:
    """Coordinate names of d-dimensional positions: x,y[,z], or x1..xd beyond three."""
    return AXES[:d] if d <= 3 else tuple(f"x{i}" for i in range(1, d + 1))


def columns(kind: str, width: int) -> tuple[str, ...]:
    """State column names of a kind (``width`` tells the points' dimension)."""
    if kind == "point":
        return axes(width)
    if kind in ("drone", "multirotor"):
        return (*AXES, *QUATERNION)
    return (*JOINTS, *AXES, *QUATERNION)


def kind_of_width(width: int) -> str | None:
    """The kind whose states have ``width`` columns (NPZ files from before the ``kind`` entry), or None."""
    return next((kind for kind, widths in WIDTHS.items() if width in widths), None)


def kind_of(names) -> str:
    """The kind whose columns ``names`` holds (joints -> panda, gimbal pitch -> multirotor, quaternions ->
    drone, else point)."""
    names = set(names)
    if set(JOINTS) <= names:
        return "panda"
    if "gimbal_pitch" in names:
        return "multirotor"
    if set(QUATERNION) & names:
        return "drone"
    return "point"


@dataclass(frozen=True)
class Trajectory:
    """``states`` (A, T, w): A agents of T steps; the columns are :func:`columns` of ``kind``; ``dt``
    seconds per step; ``velocities`` (A, T, d) in length per second, or None (kinematic robots);
    ``headings`` (A, T) in radians (a unicycle), or None; ``gimbal`` (A, T, 2) yaw and gimbal pitch in
    radians (a multirotor), or None."""

    kind: str
    states: np.ndarray
    dt: float = 1.0
    velocities: np.ndarray | None = None
    headings: np.ndarray | None = None
    gimbal: np.ndarray | None = None
    t0: float = 0.0  # seconds of the first step (a plan that continues a flown trajectory starts later)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InputError(f"unknown trajectory kind '{self.kind}' (known: {', '.join(KINDS)})")
        widths = WIDTHS[self.kind]
        if self.states.ndim != 3 or self.states.shape[-1] not in widths:
            raise InputError(f"a {self.kind} trajectory needs states of shape (agents, steps, "
                             f"{' or '.join(map(str, widths))}), got {self.states.shape}")
        with np.errstate(invalid="ignore"):
            big = np.abs(self.states) > MAX_COORDINATE  # NaN is not (the readers name it)
        if np.any(big):
            raise InputError(f"the trajectory's values reach {float(np.max(np.abs(self.states[big]))):.3g}, beyond "
                             f"+-{MAX_COORDINATE:g}: distances between its states would overflow")

    @property
    def columns(self) -> tuple[str, ...]:
        return columns(self.kind, self.states.shape[-1])

    def extra_columns(self) -> tuple[tuple[str, ...], np.ndarray | None]:
        """The columns after the states (``yaw,gimbal_pitch``, ``vx,vy[,vz]``, ``heading``) and their values
        (A, T, k), or none."""
        names, parts = [], []
        if self.gimbal is not None:
            names += ["yaw", "gimbal_pitch"]
            parts.append(self.gimbal)
        if self.velocities is not None:
            names += ["v" + a for a in axes(self.velocities.shape[-1])]
            parts.append(self.velocities)
        if self.headings is not None:
            names.append("heading")
            parts.append(self.headings[..., None])
        return tuple(names), (np.concatenate(parts, axis=2) if parts else None)

    @property
    def agents(self) -> int:
        return int(self.states.shape[0])

    @property
    def horizon(self) -> int:
        return int(self.states.shape[1])

    @property
    def is_camera(self) -> bool:
        return self.kind != "point"

    @property
    def positions(self) -> np.ndarray:
        """(A, T, d) positions: the points, or the camera positions."""
        return self.states if self.kind == "point" else self.states[..., -7:-4]

    @property
    def quaternions(self) -> np.ndarray | None:
        """(A, T, 4) camera quaternions ``qw,qx,qy,qz``, or None for points."""
        return None if self.kind == "point" else self.states[..., -4:]

    @property
    def joints(self) -> np.ndarray | None:
        """(A, T, 7) joint angles (radians) of a panda, else None."""
        return self.states[..., :7] if self.kind == "panda" else None

    def rotations(self) -> np.ndarray:
        """(A, T, 3, 3) camera rotations (normalizing the quaternions)."""
        q = self.quaternions
        if q is None:
            raise InputError("a point trajectory has no camera rotations")
        return matrix_from_quat(q)

    def normalized(self) -> "Trajectory":
        """The same trajectory with unit quaternions; InputError for a zero quaternion."""
        if self.kind == "point":
            return self
        q = self.quaternions
        norm = np.linalg.norm(q, axis=-1, keepdims=True)
        if np.any(norm == 0):
            raise InputError("some quaternions are zero")
        return replace(self, states=np.concatenate([self.states[..., :-4], q / norm], axis=-1))
