"""The domain's samples as the planner uses them: loaded, placed, pushed out by the stand-off, weighted.

``build_samples(request) -> SampleSet``: INPUT (or the spec's domain) is loaded,
moved into the robot's base frame when the spec gives ``robot.object_pose``, its
normals reversed on ``--flip-normals``, the samples pushed by the stand-off along
their normals (the camera targets) and weighted by the utility terms (sum 1).
Lengths are in the units of the input.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from emmd_cli import defaults
from emmd_cli.domains import Domain
from emmd_cli.domains.load import load_domain
from emmd_cli.errors import SMALLEST_LENGTH, InputError, length_in_range, positive
from emmd_cli.geometry.lie import matrix_from_quat
from emmd_cli.spec import Spec, load_spec
from emmd_cli.utility import hidden, importance_weights, moving, revealed_by

REFERENCE_SEED = 0  # the reference samples behind seed-free defaults
MAX_STANDOFF = 1e3  # times the extent


@dataclass(frozen=True)
class SampleSet:
    """The domain's samples after stand-off and utility.

    targets: (M, d) sample positions pushed by ``standoff`` along the normals;
    weights: (M,) summing to 1 (at t = 0 for a time-varying utility); flipped: the normals were reversed
    (--flip-normals).
    """

    domain: Domain
    targets: np.ndarray
    weights: np.ndarray
    standoff: float
    flipped: bool = False
    weights_at: object = None  # t (seconds) -> (M,) weights of a time-varying utility, or None (weights hold)
    reveals: "Reveals | None" = None  # the utility's terms unknown until seen, or None


@dataclass(frozen=True)
class Reveals:
    """The utility's terms with a ``reveal_radius`` (``terms``: their indices in the spec's utility list), which a
    replanner knows only once revealed. ``weights(t, known)``: the samples' weights (M,) at time t seconds of
    the utility without the hidden terms not in ``known``; ``by(states, t)``: the hidden terms that executed
    states (k, d) reveal at time t (:func:`emmd_cli.utility.revealed_by`)."""

    terms: tuple[int, ...]
    weights: object
    by: object


def build_samples(req, spec: Spec | None = None, rng: np.random.Generator | None = None) -> SampleSet:
    """Load INPUT (or the spec's domain), push samples along normals, weight them by utility."""
    spec = spec if spec is not None else load_spec(req.spec)
    count = positive("samples", req.samples, True) or spec.sampling.count or defaults.SAMPLES
    if rng is None:
        rng = np.random.default_rng(req.seed if req.seed is not None else (spec.sampling.seed or 0))
    domain = load_domain(req.input, spec, count, rng, req.cache)
    if spec.robot.object_pose is not None:
        domain = place(domain, spec.robot.object_pose)
    standoff = req.standoff if req.standoff is not None else spec.sampling.standoff
    if standoff is not None and (not np.isfinite(standoff) or standoff < 0):
        raise InputError(f"standoff must be zero or positive, got {standoff}")
    if standoff is None:
        camera = domain.kind == "mesh" or req.robot in defaults.CAMERA_ROBOTS
        standoff = defaults.STANDOFF_FRACTION * domain.extent if camera else 0.0
    if 0 < standoff < SMALLEST_LENGTH * domain.extent:
        length_in_range("standoff", standoff, domain.extent, MAX_STANDOFF)
    if standoff > MAX_STANDOFF * domain.extent:
        raise InputError(f"standoff {standoff:g} is more than {MAX_STANDOFF:g} times the domain's extent "
                         f"{domain.extent:.3g}: no camera would see anything")
    flip = req.flip_normals if req.flip_normals is not None else bool(spec.robot.flip_normals)
    if flip and domain.normals is not None:
        domain = replace(domain, normals=-domain.normals)
    if standoff > 0 and domain.normals is None:
        raise InputError("a stand-off needs normals: use a mesh or samples with nx,ny,nz")
    given = domain.weights if domain.weights is not None else sampler_weights(domain, domain.surface)
    targets, weights = _targets_and_weights(domain.surface, domain.normals, domain.fields, given, standoff, spec)
    return SampleSet(domain=domain, targets=targets, weights=weights, standoff=float(standoff), flipped=flip,
                     weights_at=_weights_at(spec, domain, given), reveals=_reveals(spec, domain, given))


def _weights_at(spec: Spec, domain, given):
    """t -> the samples' weights at time t (seconds) for a time-varying utility, else None."""
    if not moving(spec.utility):
        return None

    def at(t: float) -> np.ndarray:
        return importance_weights(spec.utility, domain.surface, domain.normals, domain.fields, given, t)

    return at


def _reveals(spec: Spec, domain, given) -> Reveals | None:
    """The spec's hidden terms (a reveal_radius), or None."""
    terms = hidden(spec.utility)
    if not terms:
        return None

    def weights(t: float, known) -> np.ndarray:
        return importance_weights(spec.utility, domain.surface, domain.normals, domain.fields, given, t, known)

    return Reveals(terms=terms, weights=weights, by=lambda states, t: revealed_by(spec.utility, states, t))


def reference(ss: SampleSet, spec: Spec, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Targets and weights of ``count`` samples drawn with the fixed REFERENCE_SEED (the given
    samples where the domain draws no fresh ones): defaults derived from them, such as the
    automatic bandwidth, are the same for every ``--seed``."""
    dom = ss.domain
    if dom.draw is None:
        return ss.targets, ss.weights
    pts, nrm, fields = dom.draw(count, np.random.default_rng(REFERENCE_SEED))
    if nrm is not None and ss.flipped:
        nrm = -nrm
    return _targets_and_weights(pts, nrm, fields, sampler_weights(dom, pts), ss.standoff, spec)


def sampler_weights(domain, points: np.ndarray) -> np.ndarray | None:
    """1 / q at ``points`` (largest 1) for a domain whose sampler has a non-uniform density q, else None:
    the factor that makes utility-weighted samples of q represent the utility."""
    if domain.log_density is None:
        return None
    log_q = domain.log_density(points)
    return np.exp(np.min(log_q) - log_q)


def _targets_and_weights(points, normals, fields, given, standoff: float, spec: Spec):
    """Samples pushed by the stand-off along their normals, and their utility weights (sum 1)."""
    targets = points + standoff * normals if standoff > 0 else points.copy()
    return targets, importance_weights(spec.utility, points, normals, fields, given)


def place(domain: Domain, pose) -> Domain:
    """The domain moved by a rigid pose (x, y, z, qw, qx, qy, qz): object frame -> robot base frame."""
    pose = np.asarray(pose, dtype=float)
    if np.linalg.norm(pose[3:]) == 0:
        raise InputError("robot.object_pose: the quaternion qw,qx,qy,qz must be non-zero")
    if domain.dim != 3:
        raise InputError("robot.object_pose needs a 3-D domain")
    Rm, t = matrix_from_quat(pose[3:]), pose[:3]

    def move(X):
        return X @ Rm.T + t

    def turn(N):
        return None if N is None else N @ Rm.T

    draw = None
    if domain.draw is not None:
        def draw(n, rng, inner=domain.draw):
            pts, nrm, fields = inner(n, rng)
            return move(pts), turn(nrm), fields
    mesh = None if domain.mesh is None else (move(domain.mesh[0]), domain.mesh[1])
    return replace(domain, surface=move(domain.surface), normals=turn(domain.normals), draw=draw, mesh=mesh)
