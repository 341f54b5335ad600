"""Sample files: CSV (header ``x,y[,z][,nx,ny,nz][,w]`` plus any extra numeric columns),
NPY, NPZ, and CSV on standard input (``-``); PLY point clouds (no faces). Files are bounded as
:mod:`emmd_cli.text` says (regular files of at most ``MAX_INPUT_BYTES``; CSV: ``MAX_CSV_ROWS`` lines).

Extra CSV columns and PLY vertex properties become per-point fields that a
spec's ``field`` utility term can use. Every value must be finite.
"""

from __future__ import annotations

import io

import numpy as np

from emmd_cli.domains import Domain
from emmd_cli.domains.surface import vertex_fields
from emmd_cli.errors import InputError
from emmd_cli.text import csv_lines, input_file, read_text, source_name, unquote

_COORDS = ("x", "y", "z")
_NORMALS = ("nx", "ny", "nz")


def _finite_or_fail(arr: np.ndarray, what: str, source: str) -> None:
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{source}: {what} contain NaN or infinite values")


def samples_domain(xyz, normals, weights, fields, source: str) -> Domain:
    """Validate arrays of given samples and wrap them as a Domain (kind ``samples``)."""
    xyz = np.asarray(xyz, dtype=float)
    if xyz.ndim != 2 or xyz.shape[1] not in (2, 3):
        raise InputError(f"{source}: samples must have 2 or 3 coordinates per row, got shape {xyz.shape}")
    if len(xyz) == 0:
        raise InputError(f"{source}: no samples")
    _finite_or_fail(xyz, "coordinates", source)
    if normals is not None:
        normals = np.asarray(normals, dtype=float)
        if xyz.shape[1] != 3:
            raise InputError(f"{source}: normals need 3-D samples")
        if normals.shape != xyz.shape:
            raise InputError(f"{source}: normals have shape {normals.shape}, expected {xyz.shape} (one nx,ny,nz per sample)")
        _finite_or_fail(normals, "normals", source)
        norm = np.linalg.norm(normals, axis=1, keepdims=True)
        if np.any(norm == 0):
            raise InputError(f"{source}: some normals are zero vectors")
        normals = normals / norm
    if weights is not None:
        weights = np.asarray(weights, dtype=float)
        if weights.ndim != 1:
            raise InputError(f"{source}: weights must be one value per sample, got shape {weights.shape}")
        _finite_or_fail(weights, "weights", source)
        if len(weights) != len(xyz):
            raise InputError(f"{source}: {len(weights)} weights for {len(xyz)} samples")
        if np.any(weights < 0) or weights.sum() <= 0:
            raise InputError(f"{source}: weights must be non-negative with a positive sum")
    for name, vals in fields.items():
        _finite_or_fail(vals, f"column '{name}'", source)
    if np.ptp(xyz, axis=0).max() <= 0:
        raise InputError(f"{source}: all samples are at the same point")
    return Domain(kind="samples", surface=xyz, normals=normals, weights=weights, fields=fields, source=source)


def _from_columns(names: list[str], data: np.ndarray, source: str) -> Domain:
    lower = [n.strip().lower() for n in names]
    if len(set(lower)) != len(lower):
        raise InputError(f"{source}: repeated column names in the header")
    if lower[:2] != ["x", "y"]:
        raise InputError(f"{source}: the header must start with x,y (got {','.join(names[:3])})")
    col = {n: i for i, n in enumerate(lower)}
    ncoord = 3 if "z" in col else 2
    xyz = data[:, [col[c] for c in _COORDS[:ncoord]]]
    normals = None
    if any(n in col for n in _NORMALS):
        if not all(n in col for n in _NORMALS):
            raise InputError(f"{source}: normals need all of nx,ny,nz")
        normals = data[:, [col[n] for n in _NORMALS]]
    weights = data[:, col["w"]] if "w" in col else None
    used = set(_COORDS[:ncoord]) | set(_NORMALS) | {"w"}
    fields = {names[i].strip(): data[:, i].copy() for i, n in enumerate(lower) if n not in used}
    return samples_domain(xyz, normals, weights, fields, source)


def read_csv(path: str) -> Domain:
    """CSV samples with a header line (names may be quoted; a UTF-8 byte-order mark and CRLF line ends
    are fine); ``-`` reads standard input."""
    source = source_name(path)
    lines = [ln for ln in csv_lines(read_text(path), source) if not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"{source}: empty sample file")
    names = [unquote(n) for n in lines[0].split(",")]
    if len(lines) < 2:
        raise InputError(f"{source}: a header but no samples")
    try:
        data = np.loadtxt(io.StringIO("\n".join(lines[1:])), delimiter=",", ndmin=2, dtype=float)
    except ValueError as err:
        raise InputError(f"{source}: not numeric CSV ({err})") from None
    if data.shape[1] != len(names):
        raise InputError(f"{source}: {data.shape[1]} values per row but {len(names)} header names")
    return _from_columns(names, data, source)


def read_npy(path: str) -> Domain:
    """NPY array (M, 2|3) of positions, (M, 6) with normals, or (M, 7) with normals and weights."""
    arr = _load_numpy(path)
    if not isinstance(arr, np.ndarray) or arr.ndim != 2:
        raise InputError(f"{path}: expected a 2-D array of samples")
    cols = {2: ["x", "y"], 3: ["x", "y", "z"], 6: ["x", "y", "z", "nx", "ny", "nz"],
            7: ["x", "y", "z", "nx", "ny", "nz", "w"]}.get(arr.shape[1])
    if cols is None:
        raise InputError(f"{path}: {arr.shape[1]} columns; expected 2, 3, 6 or 7")
    return _from_columns(cols, _as_float(arr, path), path)


def read_npz(path: str) -> Domain:
    """NPZ with ``samples`` (M, 2|3) and optional ``normals`` (M, 3) and ``weights`` (M,)."""
    z = _load_numpy(path)
    if not hasattr(z, "files"):
        raise InputError(f"{path}: not an NPZ archive")
    if "samples" not in z.files:
        raise InputError(f"{path}: no 'samples' array (has: {', '.join(z.files) or 'nothing'})")
    arrays = {}
    for key in ("samples", "normals", "weights"):
        if key in z.files:
            try:
                arrays[key] = _as_float(z[key], path)
            except InputError:
                raise
            except Exception as err:  # corrupt member: zip, header or pickled-object errors
                raise InputError(f"{path}: cannot read array '{key}' ({type(err).__name__}: {err})") from None
    return samples_domain(arrays["samples"], arrays.get("normals"), arrays.get("weights"), {}, path)


def _load_numpy(path: str):
    input_file(path)  # NumPy opens it by name: a regular file within the size limit
    try:
        return np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise InputError(f"file not found: {path}") from None
    except Exception as err:  # numpy raises ValueError, BadZipFile, SyntaxError, TokenError... on bad headers
        raise InputError(f"{path}: not a readable NumPy file ({type(err).__name__}: {err})") from None


def _as_float(arr, path: str) -> np.ndarray:
    kind = np.asarray(arr).dtype.kind
    if kind not in "fiu":  # booleans, complex numbers, dates, durations, strings, objects
        what = {"b": "booleans", "c": "complex numbers", "M": "dates", "m": "durations"}.get(
            kind, f"{np.asarray(arr).dtype} values")
        raise InputError(f"{path}: the array holds {what}, not real coordinates")
    try:
        return np.asarray(arr, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{path}: the array is not numeric") from None


def cloud_domain(cloud, path: str) -> Domain:
    """A trimesh PointCloud (PLY without faces) with its vertex properties as fields."""
    xyz = np.asarray(cloud.vertices, dtype=float)
    if len(xyz) == 0:
        raise InputError(f"{path}: the point cloud has no points")
    raw = (cloud.metadata or {}).get("_ply_raw", {}).get("vertex", {}).get("data", {})
    normals = None
    if isinstance(raw, dict) and all(k in raw for k in _NORMALS):
        cols = [np.asarray(raw[k]) for k in _NORMALS]
        if not all(c.size == len(xyz) and c.dtype.kind in "fiu" for c in cols):
            raise InputError(f"{path}: the nx, ny, nz properties need one number per point")
        normals = np.column_stack([c.reshape(-1).astype(float) for c in cols])
    dom = samples_domain(xyz, normals, None, vertex_fields(cloud, len(xyz)), path)
    return Domain(kind="cloud", surface=dom.surface, normals=dom.normals, fields=dom.fields, source=path)
