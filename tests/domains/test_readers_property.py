"""Property tests: the spec reader and the input readers either succeed or raise InputError, never anything else.

Any other exception would reach the CLI's catch-all and become "internal error" with exit code 1 instead of
a clean exit 2.
"""

from __future__ import annotations

import io
import math
import os
import zipfile

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from emmd_cli.domains import Domain
from emmd_cli.domains.load import load_input
from emmd_cli.domains.sample_files import read_csv, read_npy, read_npz
from emmd_cli.errors import InputError
from emmd_cli.spec import Spec, parse_spec

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

def _file(folder, name: str, data: bytes) -> str:
    """Write ``data`` to ``folder/name`` (the same file is overwritten by each Hypothesis example)."""
    path = os.path.join(str(folder), name)
    with open(path, "wb") as fh:
        fh.write(data)
    return path


def _must_be_input_error_or(fn, *args, expect=None):
    try:
        out = fn(*args)
    except InputError as err:
        assert str(err), "InputError without a message"
        return None
    if expect is not None:
        assert isinstance(out, expect), type(out)
    return out


# ------------------------------------------------------------------------------------------------- specs

SPEC_KEYS = ["domain", "utility", "sampling", "robot", "solver", "bandwidth", "horizon", "box", "mesh", "points",
             "lo", "hi", "type", "weight", "center", "sigma", "direction", "half_angle", "name", "count", "seed",
             "standoff", "start", "end", "max_step", "bounds", "agents", "max_iter", "tol", "smoothness", "beta",
             "schedule", "base_dir", "uniform", "gaussian", "cone", "region", "exclude", "field", "auto"]

floats = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -0.0, 1.0, -1.0, 0.5, 1e-300, 1e300, math.inf, -math.inf, math.nan])
scalars = (st.none() | st.booleans() | st.integers(-10**30, 10**30) | st.integers(-5, 5) | floats
           | st.text(max_size=12) | st.sampled_from(SPEC_KEYS + ["polak-ribiere", "auto", "", "1e3", "nan"]))
keys = st.sampled_from(SPEC_KEYS) | st.text(max_size=10) | st.integers(-3, 3) | st.booleans() | st.none() | floats
yamlish = st.recursive(
    scalars,
    lambda children: st.lists(children, max_size=4) | st.dictionaries(keys, children, max_size=5),
    max_leaves=25,
)


@st.composite
def spec_like(draw):
    """Mostly well-formed specs with a few values swapped for junk (reaches deep validators)."""
    vec = st.lists(floats | st.integers(-3, 3), min_size=0, max_size=4)
    term = st.fixed_dictionaries(
        {"type": st.sampled_from(["uniform", "gaussian", "cone", "region", "exclude", "field", "other"])},
        optional={"weight": floats | scalars, "center": vec | yamlish, "sigma": floats | scalars, "direction": vec,
                  "half_angle": floats, "lo": vec, "hi": vec, "name": st.text(max_size=5) | scalars},
    )
    box = st.fixed_dictionaries({}, optional={"lo": vec | yamlish, "hi": vec | yamlish})
    data = draw(st.fixed_dictionaries({}, optional={
        "domain": st.fixed_dictionaries({}, optional={"box": box | yamlish, "mesh": scalars, "points": scalars}),
        "utility": st.lists(term | yamlish, max_size=4) | yamlish,
        "sampling": st.fixed_dictionaries({}, optional={"count": scalars, "seed": scalars, "standoff": floats}),
        "robot": st.fixed_dictionaries({}, optional={
            "start": vec | st.lists(vec, max_size=3) | yamlish, "end": vec | st.lists(vec, max_size=3),
            "max_step": floats | scalars, "bounds": box | yamlish, "agents": scalars}),
        "solver": st.fixed_dictionaries({}, optional={"max_iter": scalars, "tol": floats, "smoothness": floats,
                                                      "beta": scalars, "schedule": scalars}),
        "bandwidth": floats | scalars, "horizon": scalars,
    }))
    extra = draw(st.dictionaries(keys, yamlish, max_size=2))
    if draw(st.booleans()):
        data.update(extra)
    return data


@settings(max_examples=150, **SETTINGS)
@given(yamlish)
@example(None)
@example({"base_dir": "/"})
@example({"domain": {"box": {"lo": [0, 0], "hi": [1, 1]}}})
@example({"utility": [{"type": "region", "lo": [1, 1], "hi": [0, 0]}]})
@example({"bandwidth": math.nan})
@example({"robot": {"start": [[0.0, math.inf]]}})
def test_parse_spec_any_yaml(data):
    _must_be_input_error_or(parse_spec, data, expect=Spec)


@settings(max_examples=150, **SETTINGS)
@given(spec_like())
def test_parse_spec_structured(data):
    spec = _must_be_input_error_or(parse_spec, data, expect=Spec)
    if spec is not None:
        # what the planner relies on once a spec is accepted
        for t in spec.utility:
            assert t.type in {"uniform", "gaussian", "cone", "region", "exclude", "field"}
            if hasattr(t, "weight"):
                assert math.isfinite(t.weight) and t.weight >= 0
        if spec.bandwidth not in (None, "auto"):
            assert math.isfinite(spec.bandwidth) and spec.bandwidth > 0
        if spec.domain is not None and spec.domain.box is not None:
            assert all(h > l for l, h in zip(spec.domain.box.lo, spec.domain.box.hi))


@settings(max_examples=100, **SETTINGS)
@given(st.text(max_size=300))
def test_load_spec_any_text(tmp_path, text):
    """Through the YAML parser too: any text in a spec file."""
    from emmd_cli.spec import load_spec

    _must_be_input_error_or(load_spec, _file(tmp_path, "spec.yaml", text.encode("utf-8", "surrogatepass")), expect=Spec)


# --------------------------------------------------------------------------------------------- CSV samples

cell = (st.sampled_from(["0", "1", "-1", "0.5", "1e3", "nan", "inf", "-inf", "1e999", "", " ", "abc", "0x1f",
                         "1,5", "#", "\"1\"", "1e-400", "+2", "--1", "1_0", "True"])
        | st.floats(allow_nan=True, allow_infinity=True).map(repr) | st.integers(-10**20, 10**20).map(str))
header_names = st.sampled_from(["x", "y", "z", "nx", "ny", "nz", "w", "X", " y ", "quality", "", "x ", "t"])


@st.composite
def csv_text(draw):
    if draw(st.integers(0, 4)) == 0:
        return draw(st.text(max_size=200))
    names = draw(st.lists(header_names, min_size=0, max_size=8))
    if draw(st.booleans()):
        names = ["x", "y"] + draw(st.lists(header_names, max_size=5))
    width = len(names)
    nrows = draw(st.integers(0, 6))
    rows = []
    for _ in range(nrows):
        w = width if draw(st.integers(0, 5)) else draw(st.integers(0, width + 2))
        rows.append(",".join(draw(st.lists(cell, min_size=w, max_size=w))))
    lines = [",".join(names)] + rows
    if draw(st.booleans()):
        lines.insert(draw(st.integers(0, len(lines))), draw(st.sampled_from(["", "# comment", "   ", "\t"])))
    return draw(st.sampled_from(["\n", "\r\n"])).join(lines) + draw(st.sampled_from(["", "\n"]))


@settings(max_examples=150, **SETTINGS)
@given(csv_text())
@example("x,y\n0,0\n1,1\n")
@example("x,y\nnan,0\n1,1\n")
@example("x,y,z,nx,ny,nz,w\n0,0,0,0,0,1,1\n1,1,1,0,0,1,1\n")
@example("x,y,w\n0,0,1e308\n1,1,1e308\n")
def test_read_csv_any_text(tmp_path, text):
    path = _file(tmp_path, "s.csv", text.encode("utf-8", "surrogatepass"))
    dom = _must_be_input_error_or(read_csv, path, expect=Domain)
    if dom is not None:
        assert dom.surface.ndim == 2 and dom.surface.shape[1] in (2, 3) and len(dom.surface) >= 1
        assert np.all(np.isfinite(dom.surface))
        if dom.normals is not None:
            assert dom.normals.shape == (len(dom.surface), 3)
            np.testing.assert_allclose(np.linalg.norm(dom.normals, axis=1), 1, rtol=1e-9)
        if dom.weights is not None:
            assert dom.weights.shape == (len(dom.surface),) and np.all(dom.weights >= 0)


@settings(max_examples=100, **SETTINGS)
@given(st.binary(max_size=300))
def test_read_csv_any_bytes(tmp_path, data):
    _must_be_input_error_or(read_csv, _file(tmp_path, "b.csv", data), expect=Domain)


# ------------------------------------------------------------------------------------------- NPY / NPZ

def _npy_bytes(arr) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=True)
    return buf.getvalue()


dtypes = st.sampled_from(["f8", "f4", "i4", "u1", "bool", "c16", "U3", "S2", "O", "f2", "V8", "<i8,<f4"])


@st.composite
def numpy_array(draw):
    dt = np.dtype(draw(dtypes))
    shape = tuple(draw(st.lists(st.integers(0, 8), min_size=0, max_size=3)))
    n = int(np.prod(shape)) if shape else 1
    if dt.kind in "fc":
        vals = draw(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=16 if dt.itemsize == 2 else 64),
                             min_size=n, max_size=n))
        with np.errstate(all="ignore"):
            arr = np.array(vals, dtype=float).astype(dt)
    elif dt.kind in "iub":
        arr = np.array(draw(st.lists(st.integers(0, 100), min_size=n, max_size=n))).astype(dt)
    elif dt.kind == "O":
        arr = np.array(draw(st.lists(st.integers(0, 3) | st.none(), min_size=n, max_size=n)) + [None],
                       dtype=object)[:n]
    else:
        arr = np.zeros(n, dtype=dt)
    return arr.reshape(shape)


@st.composite
def npy_file(draw):
    kind = draw(st.integers(0, 4))
    if kind == 0:
        return draw(st.binary(max_size=300))
    if kind == 1:  # a valid-looking prefix followed by junk, or a truncated valid file
        good = _npy_bytes(draw(numpy_array()))
        cut = draw(st.integers(0, len(good)))
        return good[:cut] + draw(st.binary(max_size=40))
    if kind == 2:
        return draw(st.sampled_from([b"PK\x03\x04", b"\x93NUMPY", b"\x93NUMPY\x01\x00", b"\x80\x04"])) + draw(
            st.binary(max_size=200))
    return _npy_bytes(draw(numpy_array()))


@settings(max_examples=150, **SETTINGS)
@given(npy_file())
@example(b"")
@example(b"PK\x03\x04" + b"\x00" * 40)
def test_read_npy_any_bytes(tmp_path, data):
    dom = _must_be_input_error_or(read_npy, _file(tmp_path, "s.npy", data), expect=Domain)
    if dom is not None:
        assert np.all(np.isfinite(dom.surface))


def _npz_bytes(arrays: dict) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


@st.composite
def npz_file(draw):
    kind = draw(st.integers(0, 5))
    if kind == 0:
        return draw(st.binary(max_size=300))
    if kind == 1:
        return b"PK\x03\x04" + draw(st.binary(max_size=200))
    names = st.sampled_from(["samples", "normals", "weights", "other"])
    arrays = draw(st.dictionaries(names, numpy_array(), max_size=4))
    if kind == 2:  # plausible shapes: M samples, normals and weights of possibly different lengths
        m = draw(st.integers(0, 6))
        d = draw(st.sampled_from([2, 3]))
        rng = np.random.default_rng(draw(st.integers(0, 100)))
        arrays = {"samples": rng.random((m, d))}
        if draw(st.booleans()):
            arrays["normals"] = rng.random((draw(st.integers(0, 7)), draw(st.sampled_from([2, 3, 4])))) + 0.1
        if draw(st.booleans()):
            arrays["weights"] = rng.random(draw(st.integers(0, 7)))
    good = _npz_bytes(arrays)
    if kind == 3:
        cut = draw(st.integers(0, len(good)))
        return good[:cut] + draw(st.binary(max_size=20))
    if kind == 4:  # a zip that is not numpy inside
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as zf:
            zf.writestr(draw(st.sampled_from(["samples.npy", "x.txt", "samples"])), draw(st.binary(max_size=60)))
        return buf.getvalue()
    return good


@settings(max_examples=150, **SETTINGS)
@given(npz_file())
@example(b"")
@example(b"PK\x03\x04" + b"\x00" * 40)
@example(_npz_bytes({"samples": np.array([[1, None]], dtype=object)}))
@example(_npz_bytes({"samples": np.random.default_rng(0).random((10, 3)), "normals": np.ones((5, 3))}))
@example(_npz_bytes({"samples": np.random.default_rng(0).random((10, 3)), "normals": np.ones((10, 2))}))
@example(_npz_bytes({"samples": np.random.default_rng(0).random((10, 3)), "weights": np.ones(10)}))
def test_read_npz_any_bytes(tmp_path, data):
    dom = _must_be_input_error_or(read_npz, _file(tmp_path, "s.npz", data), expect=Domain)
    if dom is not None:
        assert np.all(np.isfinite(dom.surface))
        if dom.normals is not None:  # what the planner relies on (targets = surface + d * normals)
            assert dom.normals.shape == (len(dom.surface), 3), (dom.surface.shape, dom.normals.shape)
        if dom.weights is not None:
            assert dom.weights.shape == (len(dom.surface),)


# ----------------------------------------------------------------------------------------------- meshes

num = st.sampled_from(["0", "1", "-1", "0.5", "2", "nan", "inf", "1e308", "-1e308", "x", "", "1e-320"]) | st.floats(
    -10, 10, allow_nan=False).map(lambda v: f"{v:.3g}")


@st.composite
def stl_text(draw):
    lines = [draw(st.sampled_from(["solid s", "solid", "solid \xe9", "", "sol"]))]
    for _ in range(draw(st.integers(0, 4))):
        lines.append("facet normal " + " ".join(draw(st.lists(num, min_size=0, max_size=4))))
        lines.append(" outer loop")
        for _ in range(draw(st.integers(0, 4))):
            lines.append("  vertex " + " ".join(draw(st.lists(num, min_size=0, max_size=4))))
        if draw(st.integers(0, 5)):
            lines.append(" endloop")
            lines.append("endfacet")
    if draw(st.booleans()):
        lines.append("endsolid s")
    return ("\n".join(lines) + "\n").encode("utf-8")


@st.composite
def binary_stl(draw):
    n = draw(st.integers(0, 4))
    declared = n if draw(st.integers(0, 3)) else draw(st.integers(0, 2**32 - 1))
    body = np.zeros(n, dtype=[("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    vals = draw(st.lists(st.floats(width=32, allow_nan=True, allow_infinity=True), min_size=9 * n, max_size=9 * n))
    body["v"] = np.array(vals, dtype=np.float32).reshape(n, 3, 3)
    data = draw(st.binary(min_size=80, max_size=80)) + np.uint32(declared).tobytes() + body.tobytes()
    if draw(st.booleans()):
        data = data[:draw(st.integers(0, len(data)))]
    return data


@st.composite
def off_text(draw):
    nv, nf = draw(st.integers(0, 5)), draw(st.integers(0, 3))
    dv, df = (draw(st.integers(0, 6)) if draw(st.booleans()) else nv), (draw(st.integers(0, 4)) if draw(st.booleans()) else nf)
    lines = [draw(st.sampled_from(["OFF", "COFF", "NOFF", "OFF 1", "", "off"])), f"{dv} {df} 0"]
    lines += [" ".join(draw(st.lists(num, min_size=2, max_size=4))) for _ in range(nv)]
    for _ in range(nf):
        k = draw(st.integers(0, 5))
        idx = draw(st.lists(st.integers(-2, nv + 2).map(str) | st.sampled_from(["a", "1.5"]), min_size=k, max_size=k))
        lines.append(" ".join([str(k)] + idx))
    return ("\n".join(lines) + "\n").encode()


@st.composite
def obj_text(draw):
    lines = []
    nv = draw(st.integers(0, 5))
    for _ in range(nv):
        lines.append("v " + " ".join(draw(st.lists(num, min_size=0, max_size=4))))
    for _ in range(draw(st.integers(0, 2))):
        lines.append("vn " + " ".join(draw(st.lists(num, min_size=0, max_size=3))))
    for _ in range(draw(st.integers(0, 3))):
        idx = draw(st.lists(st.integers(-nv - 2, nv + 2).map(str) | st.sampled_from(["1/1", "1//1", "x", "0"]),
                            min_size=0, max_size=5))
        lines.append("f " + " ".join(idx))
    lines += draw(st.lists(st.sampled_from(["o obj", "g g", "usemtl m", "mtllib missing.mtl", "s 1", "# c", "l 1 2"]),
                           max_size=3))
    return ("\n".join(lines) + "\n").encode()


@st.composite
def ply_text(draw):
    nv = draw(st.integers(0, 5))
    nf = draw(st.integers(0, 3))
    props = draw(st.lists(st.sampled_from(["x", "y", "z", "nx", "ny", "nz", "red", "quality", "intensity"]),
                          unique=True, max_size=8))
    if draw(st.booleans()):
        props = ["x", "y", "z"] + [p for p in props if p not in ("x", "y", "z")]
    head = ["ply", draw(st.sampled_from(["format ascii 1.0", "format binary_little_endian 1.0", "format junk"])),
            f"element vertex {nv if draw(st.integers(0, 3)) else draw(st.integers(0, 9))}"]
    head += [f"property {draw(st.sampled_from(['float', 'double', 'uchar', 'int', 'list uchar int']))} {p}"
             for p in props]
    if nf or draw(st.booleans()):
        head += [f"element face {nf}", "property list uchar int vertex_indices"]
    head.append("end_header")
    body = [" ".join(draw(st.lists(num, min_size=len(props), max_size=len(props) + 1))) for _ in range(nv)]
    for _ in range(nf):
        k = draw(st.integers(0, 4))
        body.append(" ".join([str(k)] + [str(draw(st.integers(-1, nv + 1))) for _ in range(k)]))
    return ("\n".join(head + body) + "\n").encode()


def _mesh_case(folder, suffix, data):
    path = _file(folder, "m" + suffix, data)
    dom = _must_be_input_error_or(load_input, path, 50, np.random.default_rng(0), expect=Domain)
    if dom is not None:
        assert np.all(np.isfinite(dom.surface))
        if dom.normals is not None:
            assert dom.normals.shape == (len(dom.surface), 3)
            assert np.all(np.isfinite(dom.normals))


@settings(max_examples=100, **SETTINGS)
@given(suffix=st.sampled_from([".stl", ".ply", ".obj", ".off"]), data=st.binary(max_size=400))
def test_mesh_random_bytes(tmp_path, suffix, data):
    _mesh_case(tmp_path, suffix, data)


@settings(max_examples=100, **SETTINGS)
@given(st.one_of(stl_text(), binary_stl()))
def test_mesh_stl_structured(tmp_path, data):
    _mesh_case(tmp_path, ".stl", data)


@settings(max_examples=100, **SETTINGS)
@given(off_text())
@example(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
def test_mesh_off_structured(tmp_path, data):
    _mesh_case(tmp_path, ".off", data)


@settings(max_examples=100, **SETTINGS)
@given(obj_text())
@example(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
@example(b"v \nf 0 0 0\n")          # a vertex without coordinates
@example(b"v 0 0\nf 0 0 0\n")       # 2-D vertices
def test_mesh_obj_structured(tmp_path, data):
    _mesh_case(tmp_path, ".obj", data)


@settings(max_examples=100, **SETTINGS)
@given(ply_text())
def test_mesh_ply_structured(tmp_path, data):
    _mesh_case(tmp_path, ".ply", data)
