"""Writers and readers: trajectory CSV/NPZ, sample CSV/NPZ; every file is written atomically.

Trajectory CSV: a header, then one row per step: ``t,x,y[,z]`` for points,
``t,x,y,z,qw,qx,qy,qz`` for drones, ``t,q1..q7,x,y,z,qw,qx,qy,qz`` for the panda
(``agent`` first with several agents). NPZ: ``trajectory`` ((T, d), or (A, T, d) with several
agents), ``samples``, ``weights``, ``bandwidth``, ``metrics_json``, ``config_json``.
Samples CSV: ``x,y[,z][,nx,ny,nz],w``. ``-`` means standard output (CSV).
"""

from __future__ import annotations

import io
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from emmd_cli.errors import InputError

OUTPUT_SUFFIXES = (".csv", ".npz")
_AXES = ("x", "y", "z")
_QUAT = ("qw", "qx", "qy", "qz")


def check_output(path: str | None, suffixes=OUTPUT_SUFFIXES, what: str = "output") -> None:
    """Fail early (before any work) when ``path`` cannot be written."""
    if path is None or path == "-":
        return
    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise InputError(f"{what} {path}: unsupported extension; use {' or '.join(suffixes)}")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{what} {path}: folder {parent} does not exist")
    if p.is_dir():
        raise InputError(f"{what} {path}: is a folder")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise InputError(f"{what} {path}: not writable")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str, write) -> None:
    """Call ``write(file_object)`` on a temporary file beside ``path``, then rename it into place."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent if str(p.parent) else ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; a plain open() would honour the umask
        os.replace(tmp, p)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        raise InputError(f"cannot write {path}: {err}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _csv_text(header: list[str], rows: np.ndarray, int_cols: int = 0) -> str:
    buf = io.StringIO()
    buf.write(",".join(header) + "\n")
    for row in rows:
        head = [str(int(v)) for v in row[:int_cols]]
        buf.write(",".join(head + [f"{v:.10g}" for v in row[int_cols:]]) + "\n")
    return buf.getvalue()


def state_columns(width: int) -> list[str]:
    """Column names of a state row: positions (2 or 3), a camera pose (position + wxyz quaternion, 7),
    or a panda's 7 joint angles followed by its camera pose (14)."""
    if width <= 3:
        return list(_AXES[:width])
    joints = [f"q{i}" for i in range(1, 8)] if width == 14 else []
    return [*joints, *_AXES, *_QUAT]


def trajectory_csv(paths: np.ndarray) -> str:
    """CSV text of (A, T, w) paths (w = 2, 3 or 7)."""
    A, T, w = paths.shape
    t = np.arange(T, dtype=float)
    if A == 1:
        return _csv_text(["t", *state_columns(w)], np.column_stack([t, paths[0]]), int_cols=1)
    rows = np.vstack([np.column_stack([np.full(T, a), t, paths[a]]) for a in range(A)])
    return _csv_text(["agent", "t", *state_columns(w)], rows, int_cols=2)


def _emit(path: str, text: str | None = None, arrays: dict | None = None) -> None:
    if path == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
    elif arrays is not None:
        atomic_write(path, lambda fh: np.savez_compressed(fh, **arrays))
    else:
        atomic_write(path, lambda fh: fh.write(text.encode()))


def write_plan(plan, path: str) -> None:
    """Write a :class:`emmd_cli.planner.Plan` as CSV (or ``-``) or NPZ, chosen by extension."""
    import json

    if path != "-" and Path(path).suffix.lower() == ".npz":
        traj = plan.paths[0] if plan.paths.shape[0] == 1 else plan.paths
        extra = {"normals": plan.problem.normals} if plan.problem.normals is not None else {}
        _emit(path, arrays={
            **extra, "trajectory": traj, "samples": plan.problem.targets, "weights": plan.problem.weights,
            "bandwidth": np.float64(plan.problem.sigma), "metrics_json": np.array(json.dumps(plan.metrics)),
            "config_json": np.array(json.dumps(plan.config)),
        })
    else:
        _emit(path, trajectory_csv(plan.paths))


def write_samples(targets: np.ndarray, normals: np.ndarray | None, weights: np.ndarray, path: str) -> None:
    """Samples as CSV ``x,y[,z][,nx,ny,nz],w`` (or ``-``) or NPZ (``samples``, ``normals``, ``weights``)."""
    d = targets.shape[1]
    if path != "-" and Path(path).suffix.lower() == ".npz":
        arrays = {"samples": targets, "weights": weights}
        if normals is not None:
            arrays["normals"] = normals
        _emit(path, arrays=arrays)
        return
    header = list(_AXES[:d]) + (["nx", "ny", "nz"] if normals is not None else []) + ["w"]
    cols = [targets] + ([normals] if normals is not None else []) + [weights[:, None]]
    _emit(path, _csv_text(header, np.hstack(cols)))


def read_trajectory(path: str) -> tuple[np.ndarray, float | None]:
    """(A, T, w) states and the stored bandwidth (NPZ): w = 2 or 3 positions, or 7 for camera poses
    (x, y, z, qw, qx, qy, qz; quaternions are normalized)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"trajectory file not found: {path}")
    if p.suffix.lower() == ".npz":
        try:
            z = np.load(path, allow_pickle=False)
            traj = np.asarray(z["trajectory"], dtype=float)
            bw = float(z["bandwidth"]) if "bandwidth" in z.files else None
        except Exception as err:  # numpy's many errors for a corrupt archive or header
            raise InputError(f"{path}: not a trajectory NPZ ({type(err).__name__}: {err})") from None
        paths = traj[None] if traj.ndim == 2 else traj
    else:
        paths, bw = _read_trajectory_csv(path), None
    if paths.ndim != 3 or paths.shape[2] not in (2, 3, 7) or paths.shape[1] < 1:
        raise InputError(f"{path}: expected positions with 2 or 3 coordinates, or x,y,z,qw,qx,qy,qz poses")
    if not np.all(np.isfinite(paths)):
        raise InputError(f"{path}: the trajectory has NaN or infinite values")
    if paths.shape[2] == 7:
        norm = np.linalg.norm(paths[..., 3:], axis=-1, keepdims=True)
        if np.any(norm == 0):
            raise InputError(f"{path}: some quaternions are zero")
        paths = np.concatenate([paths[..., :3], paths[..., 3:] / norm], axis=-1)
    return paths, bw


def _read_trajectory_csv(path: str) -> np.ndarray:
    try:
        with open(path, encoding="utf-8") as fh:
            header = [h.strip().lower() for h in fh.readline().split(",")]
            body = fh.read()
        data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, dtype=float) if body.strip() else np.zeros((0, 0))
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise InputError(f"{path}: not a trajectory CSV ({err})") from None
    if "x" not in header or "y" not in header or data.size == 0 or data.shape[1] != len(header):
        raise InputError(f"{path}: a trajectory CSV needs a header with x,y[,z] and at least one row")
    names = [*_AXES, *_QUAT] if all(q in header for q in _QUAT) else list(_AXES)
    if all(q in header for q in _QUAT) and "z" not in header:
        raise InputError(f"{path}: camera poses need x,y,z")
    xyz = data[:, [header.index(a) for a in names if a in header]]
    if "agent" not in header:
        return xyz[None]
    agent = data[:, header.index("agent")].astype(int)
    groups = [xyz[agent == a] for a in np.unique(agent)]
    if len({len(g) for g in groups}) != 1:
        raise InputError(f"{path}: agents have different numbers of steps")
    return np.stack(groups)
