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


def moving(terms) -> bool:
    """Whether any term changes with time (a gaussian with a path and a speed)."""
    return any(t.type == "gaussian" and t.path is not None for t in terms)


def centre_at(path, speed: float, t: float) -> np.ndarray:
    """The point a distance speed x t along the polyline ``path`` from its start (its end after that)."""
    P = np.asarray(path, dtype=float)
    legs = np.linalg.norm(np.diff(P, axis=0), axis=1)
    s = min(max(speed * t, 0.0), float(legs.sum()))
    cum = np.concatenate([[0.0], np.cumsum(legs)])
    k = min(int(np.searchsorted(cum, s, side="right")) - 1, len(legs) - 1)
    u = 0.0 if legs[k] == 0 else (s - cum[k]) / legs[k]
    return P[k] + u * (P[k + 1] - P[k])


def hidden(terms) -> tuple[int, ...]:
    """Indices of the terms that stay unknown until revealed (a ``reveal_radius``)."""
    return tuple(j for j, t in enumerate(terms) if getattr(t, "reveal_radius", None) is not None)


def revealed_by(terms, states: np.ndarray, t: float) -> frozenset[int]:
    """The hidden terms (:func:`hidden`) that some state of ``states`` (k, d) reveals at time t seconds: within
    the term's reveal_radius of a gaussian's centre (where it is at t) or of a region's box."""
    out, X = set(), np.asarray(states, dtype=float)
    if not len(X):
        return frozenset()
    for j in hidden(terms):
        term = terms[j]
        if term.type == "gaussian":
            c = centre_at(term.path, term.speed, t) if term.path is not None else np.asarray(term.center, float)
            d = np.linalg.norm(X - c, axis=1)
        else:
            d = np.linalg.norm(np.maximum(np.maximum(np.asarray(term.lo) - X, X - np.asarray(term.hi)), 0.0), axis=1)
        if d.min() <= term.reveal_radius:
            out.add(j)
    return frozenset(out)


def utility(terms, surface: np.ndarray, normals: np.ndarray | None, fields: dict, t: float = 0.0,
            known=None) -> np.ndarray:
    """Utility (M,) at surface points at time t seconds; raises InputError for terms the domain cannot support.
    ``known``: the indices of the hidden terms (:func:`hidden`) revealed so far, the others left out (None:
    every term, the clairvoyant utility); with nothing known, uniform."""
    dim = surface.shape[1]
    m = len(surface)
    unknown = set(hidden(terms)) - set(known) if known is not None else set()
    positive = [x for j, x in enumerate(terms) if x.type != "exclude" and j not in unknown]
    u = np.ones(m) if not positive else np.zeros(m)
    for i, term in enumerate(positive):
        if term.type == "uniform":
            u += term.weight
        elif term.type == "gaussian":
            if term.path is not None:
                for k, point in enumerate(term.path):
                    _dim_check(point, dim, f"#{i} gaussian path point {k}")
                c = centre_at(term.path, term.speed, t)
            else:
                c = _dim_check(term.center, dim, f"#{i} gaussian center")
            u += term.weight * np.exp(-np.sum((surface - c) ** 2, axis=1) / (2 * term.sigma**2))
        elif term.type == "region":
            lo, hi = _dim_check(term.lo, dim, f"#{i} region lo"), _dim_check(term.hi, dim, f"#{i} region hi")
            u += term.weight * _in_box(surface, lo, hi)
        elif term.type == "cone":
            if normals is None:
                raise InputError(f"utility #{i} cone: the domain has no normals (use a mesh or nx,ny,nz columns)")
            d = np.asarray(term.direction, dtype=float)
            d /= np.linalg.norm(d)
            u += term.weight * (normals @ d >= np.cos(term.half_angle))
        elif term.type == "field":
            if term.name not in fields:
                have = ", ".join(sorted(fields)) or "none"
                raise InputError(f"utility #{i} field: the input has no field '{term.name}' (fields: {have})")
            vals = fields[term.name]
            if np.any(vals < 0):
                raise InputError(f"utility #{i} field '{term.name}': values must be non-negative")
            u += term.weight * vals
    for term in terms:
        if term.type == "exclude":
            lo, hi = _dim_check(term.lo, dim, "exclude lo"), _dim_check(term.hi, dim, "exclude hi")
            u[_in_box(surface, lo, hi)] = 0.0
    return u


def importance_weights(terms, surface, normals, fields, given: np.ndarray | None = None, t: float = 0.0,
                       known=None) -> np.ndarray:
    """Normalized weights p_j >= 0, sum 1, at time t seconds (of the known terms, :func:`utility`); InputError
    when the utility vanishes everywhere."""
    u = utility(terms, surface, normals, fields, t, known)
    if given is not None:
        u = u * (given / given.max())  # scaled first, so huge weights cannot overflow the sum
    if not np.all(np.isfinite(u)):
        raise InputError("the utility is not finite at some samples (check term weights)")
    top = u.max()
    if top <= 0:
        raise InputError("the utility is zero at every sample (check exclude boxes and weights)")
    u = u / top
    return u / u.sum()
