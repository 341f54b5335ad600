"""Bad input gives exit code 2, ``error: ...`` on stderr naming the problem, no traceback, and nothing written.

Every case runs the command with ``-o`` pointing into ``tmp_path`` and then checks that the output
file does not exist and that no other file (e.g. a stray ``.out.csv.*.tmp``) appeared.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from cli_run import run_recording_warnings


FAST = ["--horizon", "10", "--samples", "200", "--max-iter", "20", "--quiet"]
BOX = "domain: {box: {lo: [0, 0], hi: [1, 1]}}\n"

DEGENERATE_STL = """solid deg
facet normal 0 0 1
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 2 0 0
 endloop
endfacet
facet normal 0 0 1
 outer loop
  vertex 0 0 0
  vertex 3 0 0
  vertex 1 0 0
 endloop
endfacet
endsolid deg
"""
DEGENERATE_OFF = "OFF\n4 2 0\n0 0 0\n1 1 1\n2 2 2\n3 3 3\n3 0 1 2\n3 1 2 3\n"
DEGENERATE_OBJ = "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 2 3 4\n"
DEGENERATE_PLY = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                  "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 1 1\n2 2 2\n3 0 1 2\n")
GOOD_2D = "x,y\n" + "".join(f"{x:.4f},{y:.4f}\n" for x, y in np.random.default_rng(0).random((30, 2)))
FIELD_2D = "x,y,quality\n" + "".join(f"{x:.4f},{y:.4f},{q:.3f}\n"
                                     for x, y, q in np.random.default_rng(1).random((30, 3)))




def run(*args, input=None):
    """Invoke the CLI in-process; Python warnings a user would see are kept in ``result.shown_warnings``."""
    return run_recording_warnings(*args, input=input, action="default")


def listing(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


def assert_bad(result, tmp_path, before, out=None, needles=(), prefix="error:"):
    """Exit 2, a clear stderr message containing every needle, no traceback, nothing written."""
    info = f"exit {result.exit_code}\nstdout:\n{result.stdout}\nstderr:\n{result.stderr}\nexc: {result.exception!r}"
    assert "Traceback" not in result.output, info
    assert result.exit_code == 2, info
    err = result.stderr.strip()
    assert err, info
    if prefix:
        assert err.startswith(prefix), info
    for n in needles:
        assert n.lower() in err.lower(), f"{n!r} not named in the message\n{info}"
    assert "internal error" not in err, info
    # a Python warning would be printed on stderr before the message (with a source line)
    assert not result.shown_warnings, f"warnings leak to stderr: {result.shown_warnings}\n{info}"
    assert result.stdout == "", f"something was written to stdout\n{info}"
    if out is not None:
        assert not os.path.exists(out), f"{out} was written\n{info}"
    after = listing(tmp_path)
    assert after == before, f"files appeared: {sorted(set(after) - set(before))}\n{info}"


def write(tmp_path, name, content):
    p = tmp_path / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content)
    return p


# ------------------------------------------------------------------------------ missing / unreadable files


def test_missing_input_file(tmp_path):
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", tmp_path / "nope.stl", *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["nope.stl", "not found"])


def test_missing_spec_file(tmp_path):
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "bunny", "--spec", tmp_path / "nope.yaml", *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["nope.yaml"])


def test_missing_input_sample_command(tmp_path):
    out = tmp_path / "s.csv"
    before = listing(tmp_path)
    r = run("sample", tmp_path / "nope.ply", "-o", out)
    assert_bad(r, tmp_path, before, out, ["nope.ply"])


def test_missing_trajectory_evaluate(tmp_path):
    before = listing(tmp_path)
    r = run("evaluate", tmp_path / "nope.csv", "bunny", "--json")
    assert_bad(r, tmp_path, before, None, ["nope.csv"])


def test_input_is_a_folder(tmp_path):
    (tmp_path / "dir.stl").mkdir()
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", tmp_path / "dir.stl", *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["dir.stl"])


@pytest.mark.parametrize("suffix", [".stl", ".ply", ".obj", ".off"])
@pytest.mark.parametrize("content", [
    b"hello, this is not a mesh at all\nnot even close\n",
    bytes(range(256)) * 3,
    b"\x00" * 200,
], ids=["text", "binary", "zeros"])
def test_non_mesh_bytes(tmp_path, suffix, content):
    f = write(tmp_path, "junk" + suffix, content)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["junk" + suffix])


def test_non_mesh_bytes_message_is_not_an_environment_error(tmp_path):
    """Random bytes in an .stl should be reported as not an STL, not as a missing Python module."""
    f = write(tmp_path, "junk.stl", bytes(range(256)) * 3)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["junk.stl"])
    assert "ModuleNotFoundError" not in r.stderr, r.stderr


@pytest.mark.parametrize("name", ["empty.stl", "empty.ply", "empty.obj", "empty.off", "empty.csv", "empty.npy",
                                  "empty.npz"])
def test_empty_file(tmp_path, name):
    f = write(tmp_path, name, b"")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, [name])


def test_empty_stdin(tmp_path):
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "-", *FAST, "-o", out, input="")
    assert_bad(r, tmp_path, before, out, ["stdin"])


def test_empty_spec_file_is_fine_but_needs_input(tmp_path):
    spec = write(tmp_path, "empty.yaml", "")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["domain"])


@pytest.mark.parametrize("name,content", [
    ("deg.stl", DEGENERATE_STL), ("deg.off", DEGENERATE_OFF), ("deg.obj", DEGENERATE_OBJ), ("deg.ply", DEGENERATE_PLY),
])
def test_degenerate_mesh(tmp_path, name, content):
    f = write(tmp_path, name, content)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, [name, "degenerate"])


def test_mesh_with_nan_vertices(tmp_path):
    f = write(tmp_path, "nan.off", "OFF\n3 1 0\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["nan.off"])


def test_mesh_face_index_out_of_range(tmp_path):
    f = write(tmp_path, "idx.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["idx.off"])


@pytest.mark.parametrize("content", ["v \nf 0 0 0\n", "v 0 0\nv 1 0\nv 0 1\nf 1 2 3\n"],
                         ids=["no-coordinates", "2d-vertices"])
def test_obj_vertices_without_three_coordinates(tmp_path, content):
    f = write(tmp_path, "flat.obj", content)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["flat.obj"])


def test_unknown_input_extension(tmp_path):
    f = write(tmp_path, "data.xyz", "1 2 3\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["data.xyz", ".xyz"])


# --------------------------------------------------------------------------------------------- sample files


@pytest.mark.parametrize("bad", ["nan", "NaN", "inf", "-inf", "1e999"])
def test_non_finite_in_samples_csv(tmp_path, bad):
    f = write(tmp_path, "s.csv", f"x,y\n0,0\n{bad},1\n1,1\n0.5,0.2\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.csv", "NaN or infinite"])


@pytest.mark.parametrize("col", ["w", "nz", "quality"])
def test_non_finite_in_other_csv_columns(tmp_path, col):
    cols = ["x", "y", "z", "nx", "ny", "nz", "w", "quality"]
    rows = [[0, 0, 0, 0, 0, 1, 1, 1], [1, 0, 0, 0, 0, 1, 1, 1], [0, 1, 0, 0, 0, 1, 1, 1]]
    text = ",".join(cols) + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n"
    lines = text.splitlines()
    vals = lines[2].split(",")
    vals[cols.index(col)] = "nan"
    lines[2] = ",".join(vals)
    f = write(tmp_path, "s.csv", "\n".join(lines) + "\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.csv"])


def test_nan_on_stdin(tmp_path):
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "-", *FAST, "-o", out, input="x,y\n0,0\nnan,1\n1,1\n")
    assert_bad(r, tmp_path, before, out, ["stdin"])


def test_nan_in_samples_npy(tmp_path):
    arr = np.random.default_rng(0).random((20, 3))
    arr[3, 1] = np.nan
    np.save(tmp_path / "s.npy", arr)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", tmp_path / "s.npy", *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.npy"])


def test_inf_in_samples_npz(tmp_path):
    arr = np.random.default_rng(0).random((20, 2))
    arr[3, 1] = np.inf
    np.savez(tmp_path / "s.npz", samples=arr)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", tmp_path / "s.npz", *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.npz"])


@pytest.mark.parametrize("text,needle", [
    ("x,y\n", "no samples"),                        # header only
    ("a,b\n1,2\n3,4\n", "x,y"),                      # wrong header
    ("x,y\n1,2,3\n4,5,6\n", "header"),               # more values than names
    ("x,y\n1,abc\n2,3\n", "numeric"),                # not numeric
    ("x,y\n1,1\n1,1\n", "same point"),               # all samples identical
    ("x,y,w\n0,0,-1\n1,1,1\n", "weights"),           # negative weight
    ("x,y,w\n0,0,0\n1,1,0\n", "weights"),            # zero weights
    ("x,y,x\n0,0,0\n1,1,1\n", "repeated"),           # duplicate column
    ("x,y,z,nx\n0,0,0,1\n1,1,1,1\n", "nx,ny,nz"),    # partial normals
    ("x,y,z,nx,ny,nz\n0,0,0,0,0,0\n1,1,1,0,0,1\n", "zero"),  # zero normal
])
def test_malformed_samples_csv(tmp_path, text, needle):
    f = write(tmp_path, "s.csv", text)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.csv", needle])


def test_samples_csv_not_utf8(tmp_path):
    f = write(tmp_path, "s.csv", b"x,y\n\xff\xfe,1\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.csv"])


def test_npy_wrong_shape(tmp_path):
    np.save(tmp_path / "s.npy", np.zeros((4, 5)))
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", tmp_path / "s.npy", *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.npy", "columns"])


def test_npz_without_samples(tmp_path):
    np.savez(tmp_path / "s.npz", points=np.zeros((4, 2)))
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", tmp_path / "s.npz", *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.npz", "samples"])


def test_npz_normals_count_mismatch(tmp_path):
    """10 samples but 5 normals: must be rejected when reading, not crash later with a broadcast error."""
    rng = np.random.default_rng(0)
    np.savez(tmp_path / "s.npz", samples=rng.random((10, 3)), normals=rng.random((5, 3)) + 0.1)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", tmp_path / "s.npz", *FAST, "--standoff", "0.1", "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.npz", "normals"])


def test_npz_normals_wrong_width(tmp_path):
    rng = np.random.default_rng(0)
    np.savez(tmp_path / "s.npz", samples=rng.random((10, 3)), normals=rng.random((10, 2)) + 0.1)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", tmp_path / "s.npz", *FAST, "--standoff", "0.1", "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.npz", "normals"])


def test_npz_object_array(tmp_path):
    np.savez(tmp_path / "s.npz", samples=np.array([[1, "a"], [None, 2]], dtype=object))
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", tmp_path / "s.npz", *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.npz"])


@pytest.mark.parametrize("name", ["s.npz", "s.npy"])
def test_corrupt_zip_numpy_file(tmp_path, name):
    """A file that starts like a zip archive but is truncated/corrupt."""
    f = write(tmp_path, name, b"PK\x03\x04" + b"\x00" * 60)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, [name])


def test_corrupt_trajectory_npz_evaluate(tmp_path):
    f = write(tmp_path, "t.npz", b"PK\x03\x04" + b"\x00" * 60)
    s = write(tmp_path, "s.csv", GOOD_2D)
    before = listing(tmp_path)
    r = run("evaluate", f, "--samples", s, "--json")
    assert_bad(r, tmp_path, before, None, ["t.npz"])


# --------------------------------------------------------------------------------------------------- spec


def test_invalid_yaml(tmp_path):
    spec = write(tmp_path, "bad.yaml", "domain: {box: [0,\n  lo: ]]\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["bad.yaml", "YAML"])


def test_spec_top_level_not_mapping(tmp_path):
    spec = write(tmp_path, "list.yaml", "- 1\n- 2\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["list.yaml", "mapping"])


@pytest.mark.parametrize("extra,key", [
    ("domian: 3\n", "domian"),
    ("robot: {max_stp: 0.1}\n", "max_stp"),
    ("solver: {iterations: 3}\n", "iterations"),
    ("utility: [{type: uniform, wieght: 2}]\n", "wieght"),
    ("base_dir: /tmp\n", "base_dir"),
])
def test_unknown_spec_key(tmp_path, extra, key):
    spec = write(tmp_path, "s.yaml", BOX + extra)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.yaml", key, "unknown key"])


@pytest.mark.parametrize("extra,key", [
    ("horizon: ten\n", "horizon"),
    ("robot: {max_step: fast}\n", "max_step"),
    ("sampling: {count: [1, 2]}\n", "count"),
    ("bandwidth: wide\n", "bandwidth"),
    ("robot: {start: [0.5, .nan]}\n", "start"),
    ("utility: [{type: gaussian, center: [0.5, 0.5], sigma: -1}]\n", "sigma"),
    ("utility: [{type: blob}]\n", "utility"),
    ("solver: {beta: steepest}\n", "beta"),
    ("horizon: 0\n", "horizon"),
])
def test_wrong_type_in_spec(tmp_path, extra, key):
    spec = write(tmp_path, "s.yaml", BOX + extra)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.yaml", key])


def test_bad_box_in_spec(tmp_path):
    spec = write(tmp_path, "s.yaml", "domain: {box: {lo: [1, 1], hi: [0, 0]}}\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.yaml", "box"])


def test_spec_domain_mesh_missing(tmp_path):
    spec = write(tmp_path, "s.yaml", "domain: {mesh: nowhere.stl}\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["nowhere.stl"])


def test_start_outside_bounds(tmp_path):
    spec = write(tmp_path, "s.yaml", BOX + "robot: {start: [2, 2]}\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["start"])


def test_start_wrong_dimension(tmp_path):
    spec = write(tmp_path, "s.yaml", BOX + "robot: {start: [0.5, 0.5, 0.5]}\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["start"])


# --------------------------------------------------------------------------------------- numeric options


@pytest.mark.parametrize("value", ["0", "-1", "-5", "1"])
def test_bad_horizon(tmp_path, value):
    spec = write(tmp_path, "s.yaml", BOX)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, "--samples", "200", "--max-iter", "20", "-q", "--horizon", value, "-o", out)
    assert_bad(r, tmp_path, before, out, ["horizon"])


@pytest.mark.parametrize("value", ["0", "-3"])
def test_bad_samples(tmp_path, value):
    spec = write(tmp_path, "s.yaml", BOX)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, "--horizon", "10", "--max-iter", "20", "-q", "--samples", value, "-o", out)
    assert_bad(r, tmp_path, before, out, ["samples"])


def test_bad_samples_sample_command(tmp_path):
    spec = write(tmp_path, "s.yaml", BOX)
    out = tmp_path / "s.csv"
    before = listing(tmp_path)
    r = run("sample", "--spec", spec, "--samples", "0", "-o", out)
    assert_bad(r, tmp_path, before, out, ["samples"])


@pytest.mark.parametrize("value", ["0", "-1", "abc", "inf", "nan", ""])
def test_bad_bandwidth(tmp_path, value):
    spec = write(tmp_path, "s.yaml", BOX)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "--bandwidth", value, "-o", out)
    assert_bad(r, tmp_path, before, out, ["bandwidth"])


@pytest.mark.parametrize("opt,value", [
    ("--max-step", "0"), ("--max-step", "-0.1"), ("--max-step", "nan"),
    ("--agents", "0"), ("--agents", "-2"), ("--max-iter", "0"),
])
def test_bad_other_numbers(tmp_path, opt, value):
    spec = write(tmp_path, "s.yaml", BOX)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, opt, value, "-o", out)
    assert_bad(r, tmp_path, before, out, [opt.lstrip("-")])


@pytest.mark.parametrize("opt,value", [("--horizon", "abc"), ("--samples", "1.5"), ("--standoff", "far"),
                                       ("--seed", "x")])
def test_usage_error_unparsable_number(tmp_path, opt, value):
    """Click's own usage errors: exit 2, a message naming the option, no traceback, nothing written."""
    spec = write(tmp_path, "s.yaml", BOX)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    args = [a for a in FAST]
    r = run("plan", "--spec", spec, *args, opt, value, "-o", out)
    assert_bad(r, tmp_path, before, out, [opt], prefix=None)


def test_unknown_option(tmp_path):
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "bunny", "--horizn", "10", "-o", out)
    assert_bad(r, tmp_path, before, out, ["--horizn"], prefix=None)


@pytest.mark.parametrize("opt,value", [("--bandwidth", "0"), ("--bandwidth", "-1"), ("--radius", "0"),
                                       ("--radius", "-2")])
def test_evaluate_bad_numbers(tmp_path, opt, value):
    t = write(tmp_path, "t.csv", "t,x,y\n0,0.1,0.1\n1,0.2,0.2\n")
    s = write(tmp_path, "s.csv", GOOD_2D)
    before = listing(tmp_path)
    r = run("evaluate", t, "--samples", s, opt, value, "--json")
    assert_bad(r, tmp_path, before, None, [opt.lstrip("-")])


def test_evaluate_both_or_neither_source(tmp_path):
    t = write(tmp_path, "t.csv", "t,x,y\n0,0.1,0.1\n1,0.2,0.2\n")
    s = write(tmp_path, "s.csv", GOOD_2D)
    before = listing(tmp_path)
    assert_bad(run("evaluate", t, "--json"), tmp_path, before, None, ["INPUT", "--samples"])
    assert_bad(run("evaluate", t, s, "--samples", s, "--json"), tmp_path, before, None, ["INPUT", "--samples"])


def test_evaluate_dimension_mismatch(tmp_path):
    t = write(tmp_path, "t.csv", "t,x,y\n0,0.1,0.1\n1,0.2,0.2\n")
    before = listing(tmp_path)
    r = run("evaluate", t, "bunny", "--count", "200", "--json")
    assert_bad(r, tmp_path, before, None, ["2-D", "3-D"])


@pytest.mark.parametrize("text", ["", "t,x,y\n", "a,b\n1,2\n", "t,x,y\n0,1\n", "t,x,y\n0,nan,1\n",
                                  "agent,t,x,y\n0,0,0,0\n0,1,1,1\n1,0,0,0\n"])
def test_evaluate_bad_trajectory_csv(tmp_path, text):
    t = write(tmp_path, "t.csv", text)
    s = write(tmp_path, "s.csv", GOOD_2D)
    before = listing(tmp_path)
    r = run("evaluate", t, "--samples", s, "--json")
    assert_bad(r, tmp_path, before, None, ["t.csv"])


# ------------------------------------------------------------------------------------------------ output


def test_output_folder_missing(tmp_path):
    spec = write(tmp_path, "s.yaml", BOX)
    out = tmp_path / "no" / "such" / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["out.csv", "does not exist"])


def test_output_folder_not_writable(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root can write into read-only folders")
    spec = write(tmp_path, "s.yaml", BOX)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    out = ro / "out.csv"
    try:
        before = listing(tmp_path)
        r = run("plan", "--spec", spec, *FAST, "-o", out)
        assert_bad(r, tmp_path, before, out, ["out.csv", "not writable"])
    finally:
        ro.chmod(0o755)


def test_output_is_a_folder(tmp_path):
    spec = write(tmp_path, "s.yaml", BOX)
    (tmp_path / "out.csv").mkdir()
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", tmp_path / "out.csv")
    assert_bad(r, tmp_path, before, None, ["out.csv", "folder"])


@pytest.mark.parametrize("name", ["out.txt", "out", "out.json"])
def test_unsupported_output_extension(tmp_path, name):
    spec = write(tmp_path, "s.yaml", BOX)
    out = tmp_path / name
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, [name, "extension"])


def test_unsupported_output_extension_sample(tmp_path):
    spec = write(tmp_path, "s.yaml", BOX)
    out = tmp_path / "s.txt"
    before = listing(tmp_path)
    r = run("sample", "--spec", spec, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.txt", "extension"])


def test_output_folder_missing_sample(tmp_path):
    spec = write(tmp_path, "s.yaml", BOX)
    out = tmp_path / "nodir" / "s.csv"
    before = listing(tmp_path)
    r = run("sample", "--spec", spec, "-o", out)
    assert_bad(r, tmp_path, before, out, ["s.csv"])


@pytest.mark.parametrize("preview", ["p.txt", "nodir/p.png"])
def test_bad_preview_path_writes_nothing(tmp_path, preview):
    spec = write(tmp_path, "s.yaml", BOX)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out, "--preview", tmp_path / preview)
    assert_bad(r, tmp_path, before, out, ["preview", "p."])


def test_json_and_stdout_conflict(tmp_path):
    spec = write(tmp_path, "s.yaml", BOX)
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", "-", "--json")
    assert_bad(r, tmp_path, before, None, ["--json"])


# ----------------------------------------------------------------------------------------- problem setup


def test_no_input_no_domain(tmp_path):
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["INPUT"])


@pytest.mark.parametrize("robot", ["submarine", "tank"])
def test_robot_not_available(tmp_path, robot):
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "bunny", *FAST, "--robot", robot, "-o", out)
    assert_bad(r, tmp_path, before, out, [robot])


@pytest.mark.parametrize("value", ["-1", "-0.001", "nan", "inf"])
def test_bad_standoff(tmp_path, value):
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "bunny", *FAST, "--standoff", value, "-o", out)
    assert_bad(r, tmp_path, before, out, ["standoff"])


def test_bad_standoff_sample(tmp_path):
    out = tmp_path / "s.csv"
    before = listing(tmp_path)
    r = run("sample", "bunny", "--samples", "100", "--standoff", "-1", "-o", out)
    assert_bad(r, tmp_path, before, out, ["standoff"])


def test_standoff_without_normals(tmp_path):
    f = write(tmp_path, "s2d.csv", GOOD_2D)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "--standoff", "0.1", "-o", out)
    assert_bad(r, tmp_path, before, out, ["stand-off", "normals"])


def test_standoff_on_box(tmp_path):
    spec = write(tmp_path, "s.yaml", BOX)
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "--standoff", "0.1", "-o", out)
    assert_bad(r, tmp_path, before, out, ["stand-off", "normals"])


def test_unknown_utility_field(tmp_path):
    f = write(tmp_path, "q.csv", FIELD_2D)
    spec = write(tmp_path, "s.yaml", "utility: [{type: field, name: nosuch}]\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["nosuch", "quality"])


def test_unknown_utility_field_on_mesh(tmp_path):
    spec = write(tmp_path, "s.yaml", "utility: [{type: field, name: temperature}]\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "bunny", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["temperature"])


def test_cone_utility_without_normals(tmp_path):
    f = write(tmp_path, "s2d.csv", GOOD_2D)
    spec = write(tmp_path, "s.yaml", "utility: [{type: cone, direction: [0, 0, 1], half_angle: 0.5}]\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["cone", "normals"])


def test_utility_dimension_mismatch(tmp_path):
    spec = write(tmp_path, "s.yaml", BOX + "utility: [{type: gaussian, center: [0.5, 0.5, 0.5], sigma: 0.1}]\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["gaussian", "2-D"])


def test_utility_zero_everywhere(tmp_path):
    spec = write(tmp_path, "s.yaml", BOX + "utility: [{type: exclude, lo: [-1, -1], hi: [2, 2]}]\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["utility is zero"])


def test_utility_zero_everywhere_sample(tmp_path):
    spec = write(tmp_path, "s.yaml", BOX + "utility: [{type: uniform, weight: 0}]\n")
    out = tmp_path / "s.csv"
    before = listing(tmp_path)
    r = run("sample", "--spec", spec, "-o", out)
    assert_bad(r, tmp_path, before, out, ["utility is zero"])


def test_negative_field_values(tmp_path):
    f = write(tmp_path, "q.csv", "x,y,quality\n0,0,1\n1,0,-2\n0,1,3\n1,1,4\n")
    spec = write(tmp_path, "s.yaml", "utility: [{type: field, name: quality}]\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, "--spec", spec, *FAST, "-o", out)
    assert_bad(r, tmp_path, before, out, ["quality", "non-negative"])


def test_weights_whose_sum_overflows(tmp_path):
    """Finite but huge weights are valid: they are scaled before summing, so no overflow, no warning."""
    f = write(tmp_path, "big.csv", "x,y,w\n0,0,1e308\n1,1,1e308\n0,1,1\n")
    out = tmp_path / "out.npz"
    r = run("plan", f, *FAST, "-o", out)
    assert r.exit_code == 0, r.output
    assert "Warning" not in r.output
    w = np.load(out)["weights"]
    assert np.allclose(w, [0.5, 0.5, 0.5e-308])


@pytest.mark.parametrize("args,needle", [
    (["--robot", "drone", "--standoff", "0"], "standoff"),
    (["--robot", "drone", "--standoff", "-0.01"], "standoff"),
    (["--robot", "drone", "--standoff", "0.01", "--clearance", "0.02"], "clearance"),
    (["--robot", "drone", "--max-turn", "0"], "max-turn"),
    (["--robot", "drone", "--kernel", "quaternion"], "kernel"),
    (["--robot", "drone", "--agents", "2", "--min-separation", "-1"], "min-separation"),
])
def test_bad_drone_options(tmp_path, args, needle):
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", "bunny", *FAST, *args, "-o", out)
    assert_bad(r, tmp_path, before, out, [needle])


def test_drone_on_a_2d_domain(tmp_path):
    f = write(tmp_path, "s.csv", "x,y\n0,0\n1,0\n0,1\n1,1\n")
    out = tmp_path / "out.csv"
    before = listing(tmp_path)
    r = run("plan", f, *FAST, "--robot", "drone", "-o", out)  # default stand-off: needs normals
    assert_bad(r, tmp_path, before, out, ["normals"])
