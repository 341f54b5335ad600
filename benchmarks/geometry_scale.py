"""Exact geometry at scale: repair, point-mesh distances, winding numbers and segment distances on a
mesh of about 1.3 million faces (an icosphere subdivided 8 times, radius 1, as a triangle soup with a
tenth of its faces flipped), against brute force on a sample of the queries.

Prints JSON and writes benchmarks/results/geometry_scale.json. Medians of 3 runs.
"""

from __future__ import annotations

import time

import numpy as np
import trimesh

from _common import emit, timed
from emmd_cli.domains.repair import repair
from emmd_cli.geometry.proximity import MeshQuery, point_mesh_distance

QUERIES = 10_000
SEGMENTS = 1_000


def main() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=8)
    V, F = np.asarray(sphere.vertices), np.asarray(sphere.faces, dtype=np.int64)
    rng = np.random.default_rng(0)
    soup_V = V[F].reshape(-1, 3)
    soup_F = np.arange(len(soup_V)).reshape(-1, 3)
    flip = rng.random(len(F)) < 0.1
    soup_F[flip] = soup_F[flip][:, ::-1]

    t0 = time.perf_counter()
    V2, F2, report = repair(soup_V, soup_F)
    repair_s = time.perf_counter() - t0

    t0 = time.perf_counter()
    q = MeshQuery(V2, F2)
    q.closest(np.zeros((1, 3)) + 2.0)
    build_s = time.perf_counter() - t0

    dirs = rng.normal(size=(QUERIES, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    X = dirs * rng.uniform(1.02, 1.5, size=(QUERIES, 1))  # outside, as cameras are
    dist_s, _, d = timed(lambda: q.distance(X), 3)
    wind_s, _, w = timed(lambda: q.winding(np.vstack([X, 0.5 * dirs])), 3)
    A = X[:SEGMENTS]
    B = A + 0.05 * rng.normal(size=(SEGMENTS, 3))
    seg_s, _, (ds, _, _) = timed(lambda: q.segments(A, B), 3)

    # brute force on a sample: the nearest triangles of the first 20 points among all 1.3 M faces
    sub = X[:20]
    tri = V2[F2]
    brute = np.array([np.min(np.linalg.norm(
        trimesh.triangles.closest_point(tri, np.repeat(p[None], len(tri), axis=0)) - p, axis=1)) for p in sub])
    emit("geometry_scale", {
        "faces": int(len(F2)), "soup_vertices": int(len(soup_V)), "flipped_in_input": int(flip.sum()),
        "repair": {"seconds": repair_s, "summary": report.summary(), "flipped_faces": report.flipped_faces},
        "aabb_build_seconds": build_s,
        "distance": {"queries": QUERIES, "seconds_median": dist_s, "per_query_us": 1e6 * dist_s / QUERIES,
                     "max_error_vs_brute_force_20": float(np.max(np.abs(d[:20] - brute))),
                     "max_error_vs_analytic_sphere": float(np.max(np.abs(d - (np.linalg.norm(X, axis=1) - 1))))},
        "winding": {"queries": 2 * QUERIES, "seconds_median": wind_s,
                    "outside_below_half": bool(np.all(w[:QUERIES] < 0.5)), "inside_above_half": bool(np.all(w[QUERIES:] > 0.5))},
        "segments": {"segments": SEGMENTS, "seconds_median": seg_s,
                     "never_above_endpoint_distance": bool(np.all(ds <= np.minimum(q.distance(A), q.distance(B)) + 1e-12))},
        "note": "the planner's old all-points x all-faces distance would compute 1.3e10 point-triangle pairs for these "
                "queries; point_mesh_distance now goes through the same AABB tree",
        "point_mesh_distance_seconds_100": timed(lambda: point_mesh_distance(X[:100], V2, F2), 1)[0],
    })


if __name__ == "__main__":
    main()
