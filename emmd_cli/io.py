"""Writers and readers: trajectory CSV/NPZ, sample CSV/NPZ; every file is written atomically.

Trajectory CSV: a header, then one row per step: ``t`` and the state columns of the
trajectory's kind (:mod:`emmd_cli.trajectory`; ``agent`` first with several agents).
NPZ: ``kind``, ``trajectory`` ((T, w), or (A, T, w) with several agents), ``samples``,
``weights``, ``bandwidth``, ``metrics_json``, ``config_json``. CSV readers accept a UTF-8
byte-order mark, quoted header names and CRLF line ends; inputs are bounded as :mod:`emmd_cli.text`
says. Samples CSV: ``x,y[,z][,nx,ny,nz],w``. ``-`` means standard output (CSV). No output may be one of
the run's inputs (:func:`check_not_input`).
"""

from __future__ import annotations

import io
import os
import secrets
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from emmd_cli import signals
from emmd_cli.errors import InputError
from emmd_cli.text import (csv_lines, decode_text, header_names, input_file, read_bytes, read_text, source_name,
                           strict_json, was_read)
from emmd_cli.pipelines.sorties import Sortie, sortie_trajectory, vehicle_speeds
from emmd_cli.trajectory import AXES, QUATERNION, Trajectory, axes, columns, kind_of, kind_of_width

OUTPUT_SUFFIXES = (".csv", ".npz")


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
    try:  # a real probe: access() says yes to root on /proc and other special folders
        probe, fd = _temporary_beside(p, ".probe")
        os.close(fd)
        os.unlink(probe)
        signals.untrack(probe)
    except OSError as err:
        raise InputError(f"{what} {path}: cannot create a file in {parent} ({err.strerror or err})") from None


def _same_file(a: str, b: str) -> bool:
    """Whether two existing paths are one file (the same device and inode: a symlink or a hard link too)."""
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):  # either is missing (an output not written yet) or unreadable
        return False


def check_not_input(outputs, inputs) -> None:
    """Fail early (before any work) when an output file is one of the inputs: writing it would replace
    the input. ``outputs``, ``inputs``: paths, with None and ``-`` (standard streams) skipped; a name that
    is no existing path (a bundled mesh) is no file of the user's."""
    for out in outputs:
        if out is None or out == "-":
            continue
        for inp in inputs:
            if inp is not None and inp != "-" and _same_file(out, inp):
                same = "" if os.path.abspath(out) == os.path.abspath(inp) else f" (the same file as {inp})"
                raise InputError(f"output {out} is also an input{same}: writing it would replace the input; "
                                 "choose another output")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _temporary_beside(p: Path, suffix: str = ".tmp") -> tuple[str, int]:
    """A new file beside ``p`` (name, open descriptor), tracked for Ctrl-C *before* it exists: a stop
    between creating and tracking it would otherwise leave it behind. OSError when it cannot be made."""
    folder = p.parent if str(p.parent) else Path(".")
    while True:
        tmp = str(folder / f".{p.name}.{secrets.token_hex(6)}{suffix}")
        signals.track(tmp)
        try:
            return tmp, os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:
            signals.untrack(tmp)
        except OSError:
            signals.untrack(tmp)
            raise


_pending: list[tuple[str, Path]] | None = None  # renames held back by all_or_nothing()


def atomic_write(path: str, write) -> None:
    """Call ``write(file_object)`` on a temporary file beside ``path``, then rename it into place (inside
    :func:`all_or_nothing`: when the block ends without an error)."""
    p = Path(path)
    if was_read(path):  # the last line of defence: an input the command's early checks did not list
        raise InputError(f"output {path} is also an input: writing it would replace the input; choose another "
                         "output")
    try:
        tmp, fd = _temporary_beside(p)
    except OSError as err:
        raise InputError(f"cannot write {path}: {err.strerror or err}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.chmod(tmp, 0o666 & ~_umask())  # created 0600; a plain open() would honour the umask
        if _pending is not None:
            _pending.append((tmp, p))  # still tracked: removed on a stop until it is renamed
            return
        os.replace(tmp, p)
    except BaseException as err:
        Path(tmp).unlink(missing_ok=True)
        signals.untrack(tmp)
        if isinstance(err, OSError):
            raise InputError(f"cannot write {path}: {err.strerror or err}") from None
        raise
    signals.untrack(tmp)


@contextmanager
def all_or_nothing():
    """Outputs written with :func:`atomic_write` inside the block are renamed into place only when the
    block ends without an error (else their temporary files are removed and every existing output stays
    as it was): a command writes its files, then its JSON to stdout and flushes it, in the block."""
    global _pending
    outer, _pending = _pending, []
    done = 0
    try:
        yield
        for tmp, p in _pending:
            try:
                os.replace(tmp, p)
            except OSError as err:
                raise InputError(f"cannot write {p}: {err.strerror or err}") from None
            signals.untrack(tmp)
            done += 1
    finally:
        for tmp, _ in _pending[done:]:
            Path(tmp).unlink(missing_ok=True)
            signals.untrack(tmp)
        _pending = outer


def _csv_text(header: list[str], rows: np.ndarray, int_cols: int = 0) -> str:
    buf = io.StringIO()
    buf.write(",".join(header) + "\n")
    for row in rows:
        head = [str(int(v)) for v in row[:int_cols]]
        buf.write(",".join(head + [f"{v:.10g}" for v in row[int_cols:]]) + "\n")
    return buf.getvalue()


def trajectory_csv(traj: Trajectory) -> str:
    """CSV text of a trajectory: ``t`` (seconds), the state columns and any velocities (``agent`` first
    with several agents)."""
    A, T, _ = traj.states.shape
    t = traj.t0 + np.arange(T, dtype=float) * traj.dt
    names, extra = traj.extra_columns()
    states = traj.states if extra is None else np.concatenate([traj.states, extra], axis=2)
    header = ["t", *traj.columns, *names]
    if A == 1:
        return _csv_text(header, np.column_stack([t, states[0]]))
    rows = np.vstack([np.column_stack([np.full(T, a), t, states[a]]) for a in range(A)])
    return _csv_text(["agent", *header], rows, int_cols=1)


def _emit(path: str, text: str | None = None, arrays: dict | None = None) -> None:
    if path == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
    elif arrays is not None:
        atomic_write(path, lambda fh: np.savez_compressed(fh, **arrays))
    else:
        atomic_write(path, lambda fh: fh.write(text.encode()))


def plan_npz(plan) -> bytes:
    """A :class:`emmd_cli.pipelines.types.Plan` as NPZ bytes: ``kind``, ``trajectory``, ``samples``, ``weights``,
    ``normals`` (meshes), ``velocities``, ``headings`` and ``gimbal`` (dynamics), ``bandwidth``, ``dt`` (seconds per step),
    ``metrics_json``, ``config_json``."""
    traj, prob = plan.trajectory, plan.problem
    extra = {"normals": prob.normals} if prob.normals is not None else {}
    for key in ("velocities", "headings", "gimbal"):
        if getattr(traj, key) is not None:
            extra[key] = getattr(traj, key)[0] if traj.agents == 1 else getattr(traj, key)
    if plan.sorties:
        extra.update(sorties_arrays(plan))
    buf = io.BytesIO()
    np.savez_compressed(buf, **extra, kind=np.array(traj.kind),
                        trajectory=traj.states[0] if traj.agents == 1 else traj.states,
                        samples=prob.targets, weights=prob.weights, bandwidth=np.float64(prob.sigma),
                        dt=np.float64(traj.dt),
                        metrics_json=np.array(strict_json(plan.metrics)), config_json=np.array(strict_json(plan.config)))
    return buf.getvalue()


def write_plan(plan, path: str, fmt: str | None = None) -> None:
    """Write a :class:`emmd_cli.pipelines.types.Plan` as CSV or NPZ: ``fmt`` if given, else by extension
    (``-``: standard output, CSV unless ``fmt`` is ``npz``). A plan split into sorties also writes each
    sortie's trajectory as ``OUT.sortie<k>.csv`` and the index ``OUT.sorties.csv`` (sortie, first and last
    waypoint, duration and transit seconds) beside a file output."""
    fmt = fmt or ("npz" if path != "-" and Path(path).suffix.lower() == ".npz" else "csv")
    if plan.sorties and path != "-":
        _write_sorties(plan, path)
    if fmt == "npz":
        data = plan_npz(plan)
        if path == "-":
            sys.stdout.buffer.write(data)
            sys.stdout.flush()
        else:
            atomic_write(path, lambda fh: fh.write(data))
    else:
        _emit(path, trajectory_csv(plan.trajectory))


def sortie_paths(path: str, count: int) -> tuple[list[str], str]:
    """The sortie files and the index file written beside ``path``."""
    stem = str(Path(path).with_suffix(""))
    return [f"{stem}.sortie{k}.csv" for k in range(count)], f"{stem}.sorties.csv"


def sorties_arrays(plan) -> dict:
    """A split plan's sorties as NPZ members: ``sorties`` (k, 6) first, last, transit steps out and back and
    the point counts of the transit polylines, ``sortie_transits`` their points in order, ``home``, and
    ``sortie_speeds`` (the top speed and climb rate the transits fly at; NaN: no climb limit)."""
    speed, climb = vehicle_speeds(plan.problem)
    rows = [[s.first, s.last, s.steps_out, s.steps_back, len(s.out), len(s.back)] for s in plan.sorties]
    return {"sorties": np.array(rows), "sortie_transits": np.vstack([np.vstack([s.out, s.back]) for s in plan.sorties]),
            "home": np.asarray(plan.problem.sorties[1], dtype=float),
            "sortie_speeds": np.array([speed, np.nan if climb is None else climb])}


def read_sorties(path: str) -> tuple[list, np.ndarray, float, float | None]:
    """The sorties stored in a plan NPZ (:func:`sorties_arrays`), home, and the transits' speed and climb."""
    with np.load(path, allow_pickle=False) as z:
        if "sorties" not in z.files:
            raise InputError(f"{path}: the plan was not split into sorties: plan it with --max-flight-time S "
                             "--home X,Y,Z")
        rows, points = np.asarray(z["sorties"], int), np.asarray(z["sortie_transits"], float)
        home, (speed, climb) = np.asarray(z["home"], float), np.asarray(z["sortie_speeds"], float)
    out, k = [], 0
    for first, last, n_out, n_back, a, b in rows:
        out.append(Sortie(int(first), int(last), points[k:k + a], points[k + a:k + a + b], int(n_out), int(n_back)))
        k += a + b
    return out, home, float(speed), None if np.isnan(climb) else float(climb)


def _write_sorties(plan, path: str) -> None:
    home = plan.problem.sorties[1]
    speed, climb = vehicle_speeds(plan.problem)
    files, index = sortie_paths(path, len(plan.sorties))
    texts = [trajectory_csv(sortie_trajectory(plan.trajectory, home, s, speed, climb)) for s in plan.sorties]
    rows = np.array([[k, s.first, s.last, s.duration(plan.trajectory.dt), s.transit_seconds(plan.trajectory.dt)]
                     for k, s in enumerate(plan.sorties)])
    for f, text in zip(files, texts):
        _emit(f, text)
    _emit(index, _csv_text(["sortie", "first", "last", "duration_s", "transit_s"], rows, int_cols=3))


def write_samples(targets: np.ndarray, normals: np.ndarray | None, weights: np.ndarray, path: str) -> None:
    """Samples as CSV ``x,y[,z][,nx,ny,nz],w`` (or ``-``) or NPZ (``samples``, ``normals``, ``weights``)."""
    d = targets.shape[1]
    if path != "-" and Path(path).suffix.lower() == ".npz":
        arrays = {"samples": targets, "weights": weights}
        if normals is not None:
            arrays["normals"] = normals
        _emit(path, arrays=arrays)
        return
    header = list(axes(d)) + (["nx", "ny", "nz"] if normals is not None else []) + ["w"]
    cols = [targets] + ([normals] if normals is not None else []) + [weights[:, None]]
    _emit(path, _csv_text(header, np.hstack(cols)))


NPZ_MAGIC = b"PK\x03\x04"  # an NPZ is a zip archive


def _real(arr, path: str, key: str) -> np.ndarray:
    """An NPZ member as float, refused unless it holds real numbers (booleans would become 0/1 and
    complex numbers lose their imaginary part)."""
    kind = np.asarray(arr).dtype.kind
    if kind not in "fiu":
        what = {"b": "booleans", "c": "complex numbers"}.get(kind, f"{np.asarray(arr).dtype} values")
        raise InputError(f"{path}: '{key}' holds {what}, not real numbers")
    return np.asarray(arr, dtype=float)


FOREIGN = {  # suffixes of files a user may hand a trajectory reader by mistake: what they hold
    ".las": "a LAS point cloud", ".laz": "a LAZ point cloud", ".e57": "an E57 scan", ".pcd": "a PCD point cloud",
    ".kml": "a KML file", ".kmz": "a KMZ (zipped KML) file", ".geojson": "a GeoJSON file", ".tif": "a GeoTIFF",
    ".tiff": "a GeoTIFF", ".stl": "a mesh", ".obj": "a mesh", ".ply": "a mesh or point cloud", ".glb": "a 3-D scene",
    ".gltf": "a 3-D scene", ".off": "a mesh", ".plan": "a QGroundControl mission", ".waypoints": "a MAVLink mission",
    ".ulg": "a PX4 flight log", ".tlog": "a MAVLink telemetry log", ".bag": "a ROS 1 bag", ".mcap": "a ROS 2 bag file",
    ".db3": "a ROS 2 bag file", ".png": "an image", ".jpg": "an image", ".jpeg": "an image", ".pdf": "a PDF",
    ".html": "a web page", ".zip": "a zip archive", ".yaml": "a YAML file", ".yml": "a YAML file",
    ".json": "a JSON file", ".npy": "a NumPy array (samples?)"}


def read_trajectory(path: str) -> tuple[Trajectory, float | None]:
    """The trajectory in a CSV or NPZ file written by ``emmd plan`` (``-``: standard input, either
    format, told apart by the zip signature), and the stored bandwidth (NPZ only). Quaternions are
    normalized. A file whose suffix names another format (:data:`FOREIGN`) is refused by that name."""
    p = Path(path)
    if path != "-":
        input_file(path, "trajectory file")
        if p.suffix.lower() in FOREIGN:
            raise InputError(f"{path} is {FOREIGN[p.suffix.lower()]}, not a trajectory: give the CSV or NPZ that "
                             "emmd plan writes (--flown, evaluate and render also read .plan and .waypoints "
                             "missions, PX4 .ulg logs and ROS 2 bag folders)")
    bw = None
    data = read_bytes(path) if path == "-" else None
    if (data is not None and data.startswith(NPZ_MAGIC)) or (data is None and p.suffix.lower() == ".npz"):
        source = io.BytesIO(data) if data is not None else path
        try:
            z = np.load(source, allow_pickle=False)
            states = _real(z["trajectory"], path, "trajectory")
            bw = float(_real(z["bandwidth"], path, "bandwidth")) if "bandwidth" in z.files else None
            kind = str(z["kind"]) if "kind" in z.files else None
            dt = float(_real(z["dt"], path, "dt")) if "dt" in z.files else 1.0
        except InputError:
            raise
        except Exception as err:  # numpy's many errors for a corrupt archive or header
            raise InputError(f"{path}: not a trajectory NPZ ({type(err).__name__}: {err})") from None
        if bw is not None and not (np.isfinite(bw) and bw > 0):
            raise InputError(f"{path}: the stored bandwidth is {bw:g}, not a positive length; pass --bandwidth")
        states = states[None] if states.ndim == 2 else states
        if states.ndim != 3 or states.shape[1] < 1:
            raise InputError(f"{path}: 'trajectory' must be (steps, columns) or (agents, steps, columns)")
        kind = kind or kind_of_width(states.shape[2])
        if kind is None:
            raise InputError(f"{path}: {states.shape[2]} columns per step: not a point, drone or panda trajectory")
        try:
            extras = {key: _real(z[key], path, key) for key in EXTRAS if key in z.files}
        except InputError:
            raise
        except Exception as err:
            raise InputError(f"{path}: not a trajectory NPZ ({type(err).__name__}: {err})") from None
    else:
        kind, states, dt, extras = _read_trajectory_csv(path, None if data is None else decode_text(data, path))
    if not np.all(np.isfinite(states)):
        raise InputError(f"{path}: the trajectory has NaN or infinite values")
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"{path}: the time step is {dt:g} s, not a positive number of seconds")
    A, T = states.shape[:2]
    for key, want in (("velocities", None), ("headings", 1), ("gimbal", 2)):
        v = extras.get(key)
        if v is not None and (v.size == 0 or v.size % (A * T) or not np.all(np.isfinite(v))
                              or (want is not None and v.size != A * T * want)):
            raise InputError(f"{path}: '{key}' does not hold finite values for each of the {T} steps")
    extras = {k: v.reshape(A, T, -1) for k, v in extras.items()}
    if "headings" in extras:
        extras["headings"] = extras["headings"][..., 0]
    try:
        return Trajectory(kind, states, dt, **extras).normalized(), bw
    except InputError as err:
        raise InputError(f"{path}: {err}") from None


EXTRAS = ("velocities", "headings", "gimbal")  # a trajectory's optional arrays beside its states


def _read_trajectory_csv(path: str, text: str | None = None) -> tuple[str, np.ndarray, float, dict]:
    """Kind, states (A, T, w), seconds per step (from ``t``; 1 without) and the extra arrays (velocities
    from ``vx,vy[,vz]``, headings from ``heading``, gimbal from ``yaw,gimbal_pitch``) of a trajectory CSV:
    one header name per column, each once; every value finite; ``agent`` (when there) whole numbers."""
    source = source_name(path)
    lines = csv_lines(read_text(path) if text is None else text, source)
    if not lines:
        raise InputError(f"{source}: an empty trajectory CSV")
    header = header_names(lines[0])
    repeated = sorted({c for c in header if header.count(c) > 1})
    if repeated:
        raise InputError(f"{source}: repeated column names in the header ({', '.join(repeated)})")
    try:
        data = np.loadtxt(io.StringIO("\n".join(lines[1:])), delimiter=",", ndmin=2, dtype=float) \
            if len(lines) > 1 else np.zeros((0, 0))
    except ValueError as err:
        raise InputError(f"{source}: not a trajectory CSV ({err})") from None
    nd = sum(1 for c in header if c[:1] == "x" and c[1:].isdigit())
    if not ({"x", "y"} <= set(header) or nd >= 4) or data.size == 0 or data.shape[1] != len(header):
        raise InputError(f"{source}: a trajectory CSV needs a header with x,y[,z] (or x1..xd) and at least one row")
    kind = kind_of(header)
    if kind != "point" and not all(c in header for c in (*AXES, *QUATERNION)):
        raise InputError(f"{source}: camera poses need x,y,z,qw,qx,qy,qz")
    width = 3 if "z" in header else (2 if "x" in header else nd)
    if not set(columns(kind, width)) <= set(header):
        raise InputError(f"{source}: a {width}-dimensional point trajectory needs columns {','.join(axes(width))}")
    bad = [c for c, ok in zip(header, np.all(np.isfinite(data), axis=0)) if not ok]
    if bad:
        raise InputError(f"{source}: NaN or infinite values in column(s) {', '.join(bad)}")
    states = data[:, [header.index(c) for c in columns(kind, width)]]
    dt = float(data[1, header.index("t")] - data[0, header.index("t")]) if "t" in header and len(data) > 1 else 1.0
    groups = {"velocities": ["v" + a for a in axes(states.shape[1] if kind == "point" else 3)],
              "headings": ["heading"], "gimbal": ["yaw", "gimbal_pitch"]}
    extra = {key: data[:, [header.index(c) for c in cols]] for key, cols in groups.items() if set(cols) <= set(header)}
    if "agent" not in header:
        return kind, states[None], dt, {k: v[None] for k, v in extra.items()}
    agent = data[:, header.index("agent")]
    if np.any(agent != np.round(agent)) or np.any(agent < 0):
        raise InputError(f"{source}: the agent column must hold whole numbers 0, 1, 2, ...")
    agent = agent.astype(np.int64)
    ids = np.unique(agent)
    groups = [states[agent == a] for a in ids]
    if len({len(g) for g in groups}) != 1:
        raise InputError(f"{source}: agents have different numbers of steps")
    return kind, np.stack(groups), dt, {k: np.stack([v[agent == a] for a in ids]) for k, v in extra.items()}
