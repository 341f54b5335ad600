"""Utility terms of a spec evaluated at samples, turned into importance weights p_j.

Terms add up (uniform, gaussian, cone, region, field); ``exclude`` boxes then set
the utility to zero. Without terms the utility is uniform. Given sample weights
(a ``w`` column) multiply the result. Lengths in domain units, angles in radians.
"""

from __future__ import annotations

import numpy as np

from emmd_cli.errors import InputError


def _dim_check(vec, dim: int, what: str) -> np.ndarray:
    arr = np.asarray(vec, dtype=float)
    if arr.size != dim:
        raise InputError(f"utility {what}: has {arr.size} coordinates but the domain is {dim}-D")
    return arr


def _in_box(points, lo, hi):
    return np.all((points >= lo) & (points <= hi), axis=1)


def utility(terms, surface: np.ndarray, normals: np.ndarray | None, fields: dict) -> np.ndarray:
    """Utility (M,) at surface points; raises InputError for terms the domain cannot support."""
    dim = surface.shape[1]
    m = len(surface)
    positive = [t for t in terms if t.type != "exclude"]
    u = np.ones(m) if not positive else np.zeros(m)
    for i, t in enumerate(positive):
        if t.type == "uniform":
            u += t.weight
        elif t.type == "gaussian":
            c = _dim_check(t.center, dim, f"#{i} gaussian center")
            u += t.weight * np.exp(-np.sum((surface - c) ** 2, axis=1) / (2 * t.sigma**2))
        elif t.type == "region":
            lo, hi = _dim_check(t.lo, dim, f"#{i} region lo"), _dim_check(t.hi, dim, f"#{i} region hi")
            u += t.weight * _in_box(surface, lo, hi)
        elif t.type == "cone":
            if normals is None:
                raise InputError(f"utility #{i} cone: the domain has no normals (use a mesh or nx,ny,nz columns)")
            d = np.asarray(t.direction, dtype=float)
            d /= np.linalg.norm(d)
            u += t.weight * (normals @ d >= np.cos(t.half_angle))
        elif t.type == "field":
            if t.name not in fields:
                have = ", ".join(sorted(fields)) or "none"
                raise InputError(f"utility #{i} field: the input has no field '{t.name}' (fields: {have})")
            vals = fields[t.name]
            if np.any(vals < 0):
                raise InputError(f"utility #{i} field '{t.name}': values must be non-negative")
            u += t.weight * vals
    for t in terms:
        if t.type == "exclude":
            lo, hi = _dim_check(t.lo, dim, "exclude lo"), _dim_check(t.hi, dim, "exclude hi")
            u[_in_box(surface, lo, hi)] = 0.0
    return u


def importance_weights(terms, surface, normals, fields, given: np.ndarray | None = None) -> np.ndarray:
    """Normalized weights p_j >= 0, sum 1; InputError when the utility vanishes everywhere."""
    u = utility(terms, surface, normals, fields)
    if given is not None:
        u = u * (given / given.max())  # scaled first, so huge weights cannot overflow the sum
    if not np.all(np.isfinite(u)):
        raise InputError("the utility is not finite at some samples (check term weights)")
    top = u.max()
    if top <= 0:
        raise InputError("the utility is zero at every sample (check exclude boxes and weights)")
    u = u / top
    return u / u.sum()
