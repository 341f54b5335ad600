"""A two-axis gimbal on a multirotor: body yaw and gimbal pitch, and the camera rotation they point.

Conventions (world frame x east, y north, z up; angles in radians):

- yaw psi: the heading of the optical axis, counter-clockwise from +x (east) seen from above;
- pitch theta: the optical axis's elevation above the horizontal, positive up (-pi/2 looks straight down);
- the camera frame is x right, y down, z forward (the optical axis): with no roll, its x axis is
  horizontal, (sin psi, -cos psi, 0), and z = (cos theta cos psi, cos theta sin psi, sin theta).

``R(psi, theta) = [x, z cross x, z]`` (columns). Yaw turns it about world z, pitch about the camera's
own x axis: dR/dpsi = hat(e_z) R and dR/dtheta = hat(x) R, so a body increment d (R -> R Exp(d)) pairs
with psi through R^T e_z and with theta through e_x.
"""

from __future__ import annotations

import numpy as np

VERTICAL = 1e-9  # a camera whose axis is this close to vertical (cos of its pitch) has no roll


def camera_rotation(yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Rotations (..., 3, 3) of a camera at yaw and pitch (...,) radians, no roll."""
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    x = np.stack([sy, -cy, np.zeros_like(cy)], axis=-1)
    z = np.stack([cp * cy, cp * sy, sp], axis=-1)
    y = np.stack([sp * cy, sp * sy, -cp], axis=-1)  # z cross x
    return np.stack([x, y, z], axis=-1)


def yaw_pitch(views: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Yaw and pitch (...,) radians of optical axes ``views`` (..., 3) (need not be unit; yaw 0 straight
    up or down)."""
    v = np.asarray(views, dtype=float)
    return np.arctan2(v[..., 1], v[..., 0]), np.arctan2(v[..., 2], np.hypot(v[..., 0], v[..., 1]))


def roll(R: np.ndarray) -> np.ndarray:
    """Camera roll (...,) radians of rotations R (..., 3, 3): the turn about the optical axis that takes
    the camera of the same axis with no roll to R, positive clockwise as the camera sees it (0 for every
    rotation a two-axis gimbal points, and for any camera looking straight up or down)."""
    xz, yz = R[..., 2, 0], R[..., 2, 1]
    return np.where(np.hypot(xz, yz) < VERTICAL, 0.0, np.arctan2(-xz, -yz))


def body_axes(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The body increments (..., 3) that yaw and pitch turn by, per radian: R^T e_z and e_x."""
    return R[..., 2, :], np.broadcast_to(np.array([1.0, 0.0, 0.0]), R.shape[:-1])


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi
