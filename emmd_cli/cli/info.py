"""``emmd info INPUT``: what an input holds and the defaults ``emmd plan`` would pick for it.

Kind, source, dimension, extents (domain units), points or vertices/faces, for meshes the
number of connected bodies and whether each is watertight, what the repair on load did
(:mod:`emmd_cli.domains.repair`), whether normals are known,
and the resolved defaults: samples, stand-off, bandwidth (``auto``), step bound, iteration
budget, clearance and turn bound for camera robots.
"""

from __future__ import annotations

import numpy as np
import trimesh

from emmd_cli.pipelines.problem import build_problem
from emmd_cli.pipelines.types import PlanRequest


def mesh_summary(vertices: np.ndarray, faces: np.ndarray) -> dict:
    """Vertices and faces as stored; connected bodies, watertight bodies and the whole mesh's watertightness
    after merging coincident vertices (an STL stores every triangle's corners apart)."""
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    welded = mesh.copy()
    welded.merge_vertices()
    bodies = welded.split(only_watertight=False)
    return {"vertices": int(len(vertices)), "faces": int(len(faces)), "distinct_vertices": int(len(welded.vertices)),
            "bodies": int(len(bodies)),
            "watertight_bodies": int(sum(b.is_watertight for b in bodies)), "watertight": bool(welded.is_watertight),
            "area": float(mesh.area)}


def describe(input: str | None, spec: str | None = None, robot: str = "point", horizon: int | None = None) -> dict:
    """The summary as a JSON-ready dict (the defaults are those of ``emmd plan --robot ROBOT``)."""
    problem = build_problem(PlanRequest(input=input, spec=spec, robot=robot, horizon=horizon))
    dom = problem.domain
    points = dom.mesh[0] if dom.mesh is not None else dom.surface
    lo, hi = points.min(axis=0), points.max(axis=0)
    out = {"source": dom.source, "kind": dom.kind, "dimension": dom.dim,
           "extent": {"lo": lo.tolist(), "hi": hi.tolist(), "size": (hi - lo).tolist(), "largest": float(np.max(hi - lo))},
           "normals": dom.normals is not None}
    if dom.mesh is not None:
        out["mesh"] = mesh_summary(*dom.mesh)
        if dom.repair is not None:
            r = dom.repair
            out["repair"] = {"summary": r.summary(), "merged_vertices": r.merged_vertices,
                             "dropped_faces": r.dropped_faces, "flipped_faces": r.flipped_faces,
                             "pieces": r.pieces, "boundary_edges": r.boundary_edges, "holes": r.holes}
    else:
        out["points"] = int(len(dom.surface))
    if dom.fields:
        out["fields"] = sorted(dom.fields)
    defaults = {"robot": robot, "horizon": problem.horizon, "samples": int(len(problem.targets)),
                "standoff": problem.standoff, "bandwidth": problem.sigma, "max_step": problem.step,
                "max_iter": problem.solver.max_iter, "restarts": problem.solver.restarts,
                "seed": problem.solver.seed}
    if problem.camera is not None:
        defaults.update(clearance=problem.camera.clearance)
        if problem.camera.turn is not None:
            defaults["max_turn"] = problem.camera.turn
    if problem.gimbal is not None:
        defaults.update({k: v for k, v in problem.gimbal.as_dict().items() if k != "start_angles"})
    out["plan_defaults"] = defaults
    return out
