"""Defaults that ``emmd plan`` derives when neither an option nor the spec gives a value.

Lengths are in the units of the input; angles in radians; times in seconds. The
README's "Defaults" table lists the same values; pipelines resolve them
deterministically from the input (see :mod:`emmd_cli.pipelines.problem`).
"""

from __future__ import annotations

import os

ROBOTS = ("point", "drone", "multirotor", "panda")  # --robot (emmd_cli.pipelines.PIPELINES has one pipeline each)
CAMERA_ROBOTS = ("drone", "multirotor", "panda")
KERNELS = ("pose", "se3")              # camera robots' --kernel

SAMPLES = 2000                 # surface / box samples M (sample files use all their rows)
HORIZON = 100                  # time steps T per agent
MAX_ITER = 1000                # cap on NCG iterations (point robots); solves stop when converged (RTOL)
MAX_ITER_CAMERA = 600          # camera robots' cap
TOL = 1e-3                     # feasibility tolerance, relative to the bound broken most
BETA = "polak-ribiere"         # conjugate-gradient beta rule (see emmd_cli.solver.ncg.BETA_RULES)
WORKERS = 1                    # threads solving the restarts side by side (2 were slower here: see README)
RTOL = float(os.environ.get("EMMD_RTOL", "1e-4"))  # converged: objective down < RTOL relative over 10 iterations
SMOOTHNESS = 1e-3              # running-cost weight
TIME_LIMIT_BASE = 60.0         # seconds a solve may take by default: this, plus ...
TIME_LIMIT_PER_PAIR = 2e-7     # ... this per kernel pair (N^2 + N M, N = agents x horizon) per NCG iteration allowed
                               # (80 x a camera robot's measured cost per pair and iteration, 250 x a point robot's)
TIME_LIMIT_MAX = 1800.0        # and at most half an hour
STANDOFF_FRACTION = 0.1        # stand-off = 10 % of the mesh's largest extent (meshes and camera robots)
STEP_FACTOR = 2.0              # step bound = 2 x bandwidth
MAX_TURN = 0.5                 # drone: radians per step
CLEARANCE_FRACTION = 0.5       # camera robots: clearance = half the stand-off
ROTATION_BANDWIDTH = 0.5       # camera robots: sigma_r of the pose kernels, radians
DT = 0.1                       # panda: seconds per step
STEP_SECONDS = 1.0             # every other robot: seconds per step (CSV t = step number)
ACCEL_STEPS = 2                # double integrator, multirotor: max_accel = max_speed / (2 dt) unless given
CLIMB_SHARE = 0.5              # multirotor: max climb rate = half the max (horizontal) speed unless given
GIMBAL_PITCH = (-90.0, 30.0)   # multirotor: gimbal pitch range, degrees (0 level, -90 straight down)
CAMERA_OFFSET = (0.0, 0.0, 0.05)  # panda: camera 5 cm beyond the flange, looking along its z axis
COARSE_FACTOR = 2.0            # optional coarse-to-fine schedule (solver.schedule: true): 2 sigma ...
COARSE_SHARE = 0.3             # ... for 30 % of the iteration budget
