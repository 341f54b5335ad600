"""One pipeline per robot, one signature: ``build(problem, spec, request) -> PlanProblem`` adds the
robot's options to the shared problem, ``solve(problem, progress, log) -> Plan`` plans it.

``PIPELINES`` maps the ``--robot`` names to their modules, as ``baselines.METHODS``
does for methods; :func:`emmd_cli.planner.solve` is a lookup in it.
"""

from __future__ import annotations

from emmd_cli.pipelines import drone, panda, point

PIPELINES = {
    "point": point,    # positions of A agents (2-D or 3-D)
    "drone": drone,    # camera poses in free flight
    "panda": panda,    # a Franka Panda's joint angles, its wrist camera's poses by forward kinematics
}
