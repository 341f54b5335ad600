"""emmd: ergodic coverage trajectories by kernel maximum mean discrepancy (E-MMD).

The library is usable from Python (``emmd_cli.planner.plan``); ``emmd_cli.cli.app``
is only the command-line front end. Heavy modules (Numba, trimesh) are imported
lazily so ``emmd --help`` stays fast.
"""

__version__ = "0.2.0"
