"""One objective evaluation (value + gradient) with the pose kernel and the SE(3) kernels, here and at a reference.

    python benchmarks/se3_cross.py [--reference COMMIT] [--rounds 3]

T = 100 camera poses and M = 20,000 target poses in a 20-unit cube, sigma_p 3, sigma_r 0.5 rad, sigma_roll 0.5 rad
(the log-map kernel): seconds per evaluation (median of 7 after a warm-up) of PoseEMMD, SE3EMMD roll-free and
SE3EMMD log-map. Each round runs every side in its own process, one after the other, so both see the same load;
reported are the medians over rounds and each kernel's time over the pose kernel's in the same process.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from _common import ROOT, emit, json_from, reference_tree, remove_tree, short_commit

KERNELS = ("pose", "se3_roll_free", "se3_log_map")


def one(tree: str) -> None:
    sys.path.insert(0, tree)
    import numpy as np

    from emmd_cli.geometry import lie
    from emmd_cli.objective import SE3EMMD, PoseEMMD

    rng = np.random.default_rng(0)
    M, T = 20000, 100
    W, RW = rng.uniform(-10, 10, (M, 3)), lie.so3_exp(rng.normal(size=(M, 3)))
    P, R = rng.uniform(-10, 10, (T, 3)), lie.so3_exp(rng.normal(size=(T, 3)))
    p = np.full(M, 1 / M)
    objectives = {"pose": PoseEMMD(W, RW[:, :, 2], p, 3.0, 0.5), "se3_roll_free": SE3EMMD(W, RW, p, 3.0, 0.5),
                  "se3_log_map": SE3EMMD(W, RW, p, 3.0, 0.5, 0.5)}
    out = {}
    for name, obj in objectives.items():
        obj.value_grad_poses(P, R)
        times = []
        for _ in range(7):
            t0 = time.perf_counter()
            obj.value_grad_poses(P, R)
            times.append(time.perf_counter() - t0)
        out[name] = statistics.median(times)
    print(json.dumps(out))


def run(tree: Path) -> dict:
    return json_from([sys.executable, __file__, "--one", str(tree)])


def summary(rounds: list[dict]) -> dict:
    return {k: {"median_seconds": statistics.median(r[k] for r in rounds),
                "over_pose": statistics.median(r[k] / r["pose"] for r in rounds)} for k in KERNELS}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", default=None)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        one(args.one)
        return 0
    current, reference = [], []
    with tempfile.TemporaryDirectory() as tmp:
        tree = reference_tree(args.reference, Path(tmp)) if args.reference else None
        try:
            for _ in range(args.rounds):
                if tree is not None:
                    reference.append(run(tree))
                current.append(run(ROOT))
        finally:
            if tree is not None:
                remove_tree(tree)
    payload = {"settings": {"T": 100, "M": 20000, "sigma_p": 3.0, "sigma_r": 0.5, "sigma_roll": 0.5},
               "current": summary(current), "rounds": current}
    if reference:
        payload |= {"reference": short_commit(args.reference), "reference_run": summary(reference), "reference_rounds": reference,
                    "log_map_speed_up": statistics.median(r["se3_log_map"] / c["se3_log_map"]
                                                          for c, r in zip(current, reference))}
    emit("se3_cross", payload)
    return 0


if __name__ == "__main__":
    sys.exit(main())
