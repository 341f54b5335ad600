"""One pipeline per robot, one signature: ``check_request(request, agents)`` refuses what the robot
cannot plan before anything is loaded, ``build(problem, spec, request) -> PlanProblem`` adds the robot's
options to the shared problem, ``solve(problem, progress, log) -> Plan`` plans it.

``PIPELINES`` maps the ``--robot`` names to their modules, as ``baselines.METHODS`` does for methods;
:func:`pipeline` imports the one asked for (a point robot's plan does not import the camera robots'
geometry), and :func:`emmd_cli.planner.solve` is a lookup through it.
"""

from __future__ import annotations

import importlib

PIPELINES = {
    "point": "emmd_cli.pipelines.point",    # positions of A agents (2-D or 3-D)
    "drone": "emmd_cli.pipelines.drone",    # camera poses in free flight
    "multirotor": "emmd_cli.pipelines.multirotor",  # a double-integrator multirotor with a yaw-and-pitch gimbal
    "panda": "emmd_cli.pipelines.panda",    # a Franka Panda's joint angles, its wrist camera's poses by forward kinematics
}


def pipeline(robot: str):
    """The pipeline module of ``robot`` (a key of :data:`PIPELINES`)."""
    return importlib.import_module(PIPELINES[robot])
