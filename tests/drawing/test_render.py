"""emmd render: PNG (shaded mesh, path by time), an offline HTML page (its data, no network references,
drawn by a headless Chromium when one is installed), GLB (mesh and path geometry), refusals with exit 2,
and plan --preview through the same renderer."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.planner import PlanRequest
from emmd_cli.sampling import build_samples
from emmd_cli.drawing.scene import MESH_GREY

T = 30
PLAN = ["--horizon", str(T), "--max-iter", "20", "-q"]
EX = Path(__file__).resolve().parents[2] / "examples"


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def ok(r):
    assert r.exit_code == 0, f"exit {r.exit_code}\nstdout:\n{r.stdout}\nstderr:\n{r.stderr}\nexc: {r.exception!r}"
    assert "Traceback" not in r.output
    return r


def refused(r, *needles):
    assert r.exit_code == 2, f"exit {r.exit_code}: {r.output}"
    assert "Traceback" not in r.output and r.stderr.startswith("error: "), r.stderr
    for n in needles:
        assert n in r.stderr, r.stderr
    return r


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    """A point and a drone plan on the bundled bunny (NPZ and CSV), cheap."""
    d = tmp_path_factory.mktemp("plans")
    out = {}
    for robot in ("point", "drone"):
        out[robot] = d / f"{robot}.npz"
        ok(run("plan", "bunny", "--robot", robot, *PLAN, "-o", out[robot]))
    out["csv"] = d / "point.csv"
    ok(run("plan", "bunny", *PLAN, "-o", out["csv"]))
    return out


@pytest.fixture(scope="module")
def bunny_mesh():
    return build_samples(PlanRequest(input="bunny", samples=200, standoff=0.0)).domain.mesh


def _image(path: Path) -> np.ndarray:
    import matplotlib.image as mpimg

    img = mpimg.imread(str(path))
    img = img[..., :3] if img.ndim == 3 else np.repeat(img[..., None], 3, axis=2)
    return np.rint(255 * img).astype(int) if img.dtype.kind == "f" else img.astype(int)


def _distinct(img: np.ndarray) -> int:
    return len(np.unique(img.reshape(-1, 3), axis=0))


def _share_unlike(img: np.ndarray, colour) -> float:
    return float(np.mean(np.any(np.abs(img - np.asarray(colour)) > 8, axis=-1)))


def _mesh_grey_share(img: np.ndarray) -> tuple[float, int]:
    """Share of pixels with the mesh's grey under some shade (a multiple 0.25..1 of MESH_GREY), and how
    many distinct shades of it there are (a shaded mesh has many)."""
    base = 255 * np.asarray(MESH_GREY)
    flat = img.reshape(-1, 3).astype(float)
    k = flat @ base / (base @ base)
    close = (k > 0.25) & (k < 1.02) & (np.max(np.abs(flat - k[:, None] * base), axis=1) < 6)
    return float(np.mean(close)), len(np.unique(np.round(k[close] * 50)))


# ------------------------------------------------------------------------------------------------- PNG


@pytest.mark.parametrize("robot", ["point", "drone"])
def test_png_shows_a_shaded_mesh_and_the_path(tmp_path, plans, robot):
    pytest.importorskip("matplotlib")
    png = tmp_path / "r.png"
    r = ok(run("render", plans[robot], "-o", png))
    assert f"wrote {png}" in r.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = _image(png)
    assert img.shape[0] > 300 and img.shape[1] > 600
    assert _distinct(img) > 200                       # not blank: a shaded mesh, a colour map, text
    assert _share_unlike(img, (255, 255, 255)) > 0.10
    share, shades = _mesh_grey_share(img)
    assert share > 0.02 and shades > 10               # the mesh, shaded (many shades of its grey)
    # the path coloured by time: the plasma map's purple start and yellow end are drawn
    purple = np.all(np.abs(img - np.array([13, 8, 135])) < 40, axis=-1).sum()
    yellow = np.all(np.abs(img - np.array([240, 249, 33])) < 40, axis=-1).sum()
    assert purple > 20 and yellow > 20


def test_png_with_input_from_csv_and_stdin(tmp_path, plans):
    pytest.importorskip("matplotlib")
    png = tmp_path / "c.png"
    ok(run("render", plans["csv"], "bunny", "-o", png))
    assert _mesh_grey_share(_image(png))[0] > 0.02
    png2 = tmp_path / "s.png"
    r = CliRunner().invoke(app, ["render", "-", "bunny", "-o", str(png2)], input=plans["csv"].read_text())
    ok(r)
    assert png2.stat().st_size > 10_000


def test_png_2d_box(tmp_path):
    pytest.importorskip("matplotlib")
    npz, png = tmp_path / "m.npz", tmp_path / "m.png"
    ok(run("plan", "--spec", EX / "mixture_box.yaml", "--horizon", "40", "--max-iter", "30", "--samples", "500",
           "-q", "-o", npz))
    ok(run("render", npz, "-o", png))
    img = _image(png)
    assert _distinct(img) > 100 and _share_unlike(img, (255, 255, 255)) > 0.05


# ------------------------------------------------------------------------------------------------ HTML


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.data, self._in_data = [], None, False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append((tag, attrs))
        if tag == "script" and attrs.get("id") == "emmd-data":
            assert attrs.get("type") == "application/json"
            self._in_data, self.data = True, ""

    def handle_endtag(self, tag):
        if tag == "script":
            self._in_data = False

    def handle_data(self, data):
        if self._in_data:
            self.data += data


def _page(path: Path) -> _Page:
    p = _Page()
    p.feed(path.read_text(encoding="utf-8"))
    assert p.data, "no <script type=application/json id=emmd-data>"
    p.json = json.loads(p.data)
    return p


@pytest.mark.parametrize("robot", ["point", "drone"])
def test_html_holds_mesh_and_path_and_needs_no_network(tmp_path, plans, bunny_mesh, robot):
    page = tmp_path / "r.html"
    ok(run("render", plans[robot], "-o", page))
    p = _page(page)
    d = p.json
    v, f = bunny_mesh
    assert len(d["mesh"]["vertices"]) == len(v) and len(d["mesh"]["faces"]) == len(f)
    assert np.allclose(np.array(d["mesh"]["vertices"]), v, atol=1e-6 * np.ptp(v))
    assert np.array_equal(np.array(d["mesh"]["faces"]), f)
    assert len(d["mesh"]["colors"]) == len(v) and len(d["mesh"]["face_colors"]) == len(f)
    assert d["path"]["agents"] == 1 and d["path"]["steps"] == T
    assert np.array(d["path"]["points"]).shape == (1, T, 3)
    cols = np.array(d["path"]["colors"])
    assert cols.shape == (1, T, 3) and not np.array_equal(cols[0, 0], cols[0, -1])  # coloured by time
    assert (len(d["frusta"]) > 0) == (robot == "drone")
    # offline: no external script, style, image or font; no URL outside the data
    for tag, attrs in p.tags:
        for key in ("src", "href"):
            assert key not in attrs or not attrs[key].lower().startswith(("http:", "https:", "//")), (tag, attrs)
        assert not (tag == "script" and "src" in attrs), attrs
        assert tag != "link", attrs
    text = page.read_text(encoding="utf-8")
    assert "http://" not in text and "https://" not in text
    assert "@import" not in text and "url(" not in text


def test_html_2d_holds_samples(tmp_path):
    npz, page = tmp_path / "m.npz", tmp_path / "m.html"
    ok(run("plan", "--spec", EX / "mixture_box.yaml", "--horizon", "20", "--max-iter", "20", "--samples", "300",
           "-q", "-o", npz))
    ok(run("render", npz, "-o", page))
    d = _page(page).json
    assert d["mesh"] is None and d["dim"] == 2 and len(d["samples"]["points"]) == 300
    assert np.array(d["path"]["points"]).shape == (1, 20, 3) and d["legend"]["utility"] is not None


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    return "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None


@pytest.mark.parametrize("robot", ["point", "drone"])
def test_html_draws_in_a_headless_browser(tmp_path, plans, robot):
    browser = _chromium()
    if browser is None:
        if os.environ.get("CI"):  # .ci/run installs it: the page is checked in a real browser on every CI run
            pytest.fail("Chromium not installed: .ci/run should have installed Debian's chromium")
        pytest.skip("Chromium not installed: apt-get install chromium (.ci/run installs it)")
    page, shot = tmp_path / "r.html", tmp_path / "shot.png"
    ok(run("render", plans[robot], "-o", page))
    try:
        subprocess.run([browser, "--headless=new", "--disable-gpu", "--no-sandbox", "--hide-scrollbars",
                        "--no-first-run", "--disable-background-networking", "--disable-component-update",
                        "--disable-sync",
                        f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=5000",
                        f"--screenshot={shot}", "--window-size=800,600", page.resolve().as_uri()],
                       capture_output=True, timeout=120, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail("Chromium did not finish the screenshot in 120 s")
    assert shot.exists(), "Chromium wrote no screenshot"
    img = _image(shot)
    assert img.shape[:2] == (600, 800)
    assert _distinct(img) > 50
    assert _share_unlike(img, (255, 255, 255)) > 0.05  # more than the text panels on the white page
    share, shades = _mesh_grey_share(img)
    assert share > 0.03 and shades > 10, (share, shades)  # the shaded mesh
    purple = np.all(np.abs(img - np.array([13, 8, 135])) < 50, axis=-1).sum()
    assert purple > 20  # the path's first steps (and the time legend)


# ------------------------------------------------------------------------------------------------- GLB


@pytest.mark.parametrize("robot", ["point", "drone"])
def test_glb_loads_back_with_mesh_and_path(tmp_path, plans, bunny_mesh, robot):
    import trimesh

    glb = tmp_path / "r.glb"
    ok(run("render", plans[robot], "-o", glb))
    assert glb.read_bytes()[:4] == b"glTF"
    scene = trimesh.load(io.BytesIO(glb.read_bytes()), file_type="glb")
    geo = scene.geometry
    v, f = bunny_mesh
    assert isinstance(geo["mesh"], trimesh.Trimesh)
    assert len(geo["mesh"].vertices) == len(v) and len(geo["mesh"].faces) == len(f)
    assert geo["mesh"].visual.kind == "vertex"
    tube = geo["path"]
    assert isinstance(tube, trimesh.Trimesh) and len(tube.faces) > 0 and tube.visual.kind == "vertex"
    c = tube.visual.vertex_colors[:, :3].astype(int)
    assert len(np.unique(c, axis=0)) > 5  # coloured by time
    line = geo["path_line"]
    assert isinstance(line, trimesh.path.Path3D)
    states = np.load(plans[robot])["trajectory"]
    waypoints = states[:, -7:-4] if robot == "drone" else states
    assert len(line.vertices) >= T and np.allclose(line.vertices.min(axis=0), waypoints.min(axis=0), atol=1e-6) \
        and np.allclose(line.vertices.max(axis=0), waypoints.max(axis=0), atol=1e-6)
    assert ("frusta" in geo) == (robot == "drone")


# ------------------------------------------------------------------------------------------- refusals


def test_refusals_are_exit_2_and_write_nothing(tmp_path, plans):
    before = set(tmp_path.iterdir())
    refused(run("render", plans["point"], "-o", tmp_path / "r.txt"), "unsupported extension", ".html", ".glb")
    refused(run("render", plans["point"], "-o", tmp_path / "none" / "r.png"), "does not exist")
    refused(run("render", plans["csv"], "-o", tmp_path / "r.png"), "holds no samples", "INPUT")
    refused(run("render", tmp_path / "missing.npz", "-o", tmp_path / "r.png"), "not found")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file")
    refused(run("render", bad, "-o", tmp_path / "r.html"), "bad.npz")
    refused(run("render", plans["csv"], "no_such_mesh", "-o", tmp_path / "r.png"), "no_such_mesh")
    refused(run("render", plans["point"], "-o", "-"), "not stdout")
    box = tmp_path / "box.csv"
    box.write_text("x,y\n0,0\n1,0\n0,1\n1,1\n")
    refused(run("render", plans["csv"], box, "-o", tmp_path / "r.png"), "3-D", "2-D")
    assert set(tmp_path.iterdir()) == before | {bad, box}


@pytest.mark.heavy
def test_panda_object_is_placed_by_its_spec(tmp_path):
    arm = tmp_path / "arm.npz"
    ok(run("plan", "--spec", "panda_box", "--robot", "panda", "--samples", "300", "--max-iter", "15",
           "--horizon", "12", "-q", "-o", arm))
    page = tmp_path / "a.html"
    r = ok(run("render", arm, "-o", page))  # the stored input's mesh is not where the spec put it
    assert "robot.object_pose" in r.stderr and _page(page).json["mesh"] is None
    ok(run("render", arm, "--spec", "panda_box", "-o", page))
    d = _page(page).json
    assert len(d["mesh"]["faces"]) == 12 and len(d["frusta"]) > 0
    lo = np.array(d["mesh"]["vertices"]).min(axis=0)
    assert lo[0] > 0.3  # moved to x = 0.55 in front of the robot


# ---------------------------------------------------------------------------------- plan --preview


def test_plan_preview_html_and_glb(tmp_path):
    page, glb, out = tmp_path / "p.html", tmp_path / "p.glb", tmp_path / "p.csv"
    ok(run("plan", "bunny", *PLAN, "-o", out, "--preview", page))
    d = _page(page).json
    assert d["path"]["steps"] == T and d["mesh"] is not None and out.exists()
    ok(run("plan", "bunny", *PLAN, "-o", out, "--preview", glb))
    assert glb.read_bytes()[:4] == b"glTF"


def test_cli_import_stays_light():
    code = "import sys, emmd_cli.cli.app; print(any(m in sys.modules for m in ('matplotlib', 'trimesh', 'emmd_cli.drawing.render')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
    help_text = ok(run("render", "--help")).stdout
    for word in (".png", ".html", ".glb", "offline", "--spec"):
        assert word in help_text
