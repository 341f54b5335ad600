"""Resuming from a flown trajectory (--flown): the history enters the time average exactly (against a plain
NumPy sum), the new steps continue from the last flown state, and the reported MMD^2 is of both."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.objective import EMMD
from emmd_cli.pipelines.point import uncovered, with_history
from emmd_cli.robots.panda import A_MAX, Q_MIN, V_MAX


def _rbf(A, B, s):
    return np.exp(-0.5 * np.sum((A[:, None] - B[None]) ** 2, axis=2) / s ** 2)


def test_history_objective_is_the_whole_average():
    """E_N of history + new points equals (n / N)^2 E_n with the augmented samples, up to a constant: the
    same differences and gradients (finite differences of the direct NumPy sum)."""
    rng = np.random.default_rng(0)
    W, H, X, s = rng.normal(size=(200, 3)), rng.normal(size=(30, 3)), rng.normal(size=(20, 3)), 0.6
    p = rng.random(200)
    p /= p.sum()

    def whole(X):
        Y = np.vstack([H, X])
        N = len(Y)
        return _rbf(Y, Y, s).sum() / N ** 2 - 2.0 / N * (_rbf(Y, W, s) @ p).sum()

    n, N = len(X), len(X) + len(H)
    obj = EMMD(*with_history(W, p, H, n), s)
    e0, g = obj.value_grad(X)
    D = 0.05 * rng.normal(size=X.shape)
    assert (n / N) ** 2 * (obj.value_grad(X + D)[0] - e0) == pytest.approx(whole(X + D) - whole(X), rel=1e-9)
    eps, fd = 1e-6, np.zeros_like(X)
    for i in range(n):
        for k in range(3):
            E = np.zeros_like(X)
            E[i, k] = eps
            fd[i, k] = (whole(X + E) - whole(X - E)) / (2 * eps)
    assert np.allclose((n / N) ** 2 * g, fd, atol=1e-8)


def test_uncovered_weights():
    rng = np.random.default_rng(1)
    W = rng.random((400, 2))
    p = np.full(400, 1 / 400)
    H = rng.random((50, 2)) * 0.5  # the lower-left quarter flown
    left = uncovered(W, p, H, 0.05, 50)
    assert left.sum() == pytest.approx(1.0) and np.all(left >= 0)
    assert left[np.all(W > 0.6, axis=1)].mean() > 2 * left[np.all(W < 0.4, axis=1)].mean()


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_resume_continues_the_flown_trajectory(tmp_path):
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    assert run("plan", "bunny", "-T", "30", "-M", "500", "-q", "-o", first).exit_code == 0
    r = run("plan", "bunny", "-T", "30", "-M", "500", "--flown", first, "--json", "-q", "-o", second)
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    assert m["feasible"] and m["history_steps"] == 30 and m["new_steps"] == 30
    a = np.loadtxt(first, delimiter=",", skiprows=1)
    b = np.loadtxt(second, delimiter=",", skiprows=1)
    assert len(b) == 30 and np.allclose(b[:, 0], 30 + np.arange(30))  # t continues
    assert np.linalg.norm(b[0, 1:] - a[-1, 1:]) <= m["max_step_bound"] * (1 + 1e-6)
    both = tmp_path / "ab.csv"
    both.write_text(first.read_text() + "".join(second.read_text().splitlines(True)[1:]))
    e = json.loads(run("evaluate", both, "bunny", "--count", "500", "--bandwidth", m["bandwidth"], "--json").stdout)
    assert e["mmd2"] == pytest.approx(m["mmd2"], rel=1e-4)  # the CSV holds 10 digits


@pytest.mark.parametrize("extra,needle", [(["--robot", "drone"], "a drone's trajectory"),
                                          (["--robot", "multirotor"], "a multirotor's trajectory"),
                                          (["--robot", "panda"], "a panda's trajectory"),
                                          (["--robot", "panda", "--agents", "2"], "--agents 1"),
                                          (["--robot", "drone", "--kernel", "se3"], "pose kernel"),
                                          (["--dynamics", "unicycle"], "kinematic"),
                                          (["--flown-missing"], "not found")])
def test_resume_refusals(tmp_path, extra, needle):
    flown = tmp_path / "a.csv"
    flown.write_text("t,x,y,z\n0,0,0,0\n1,0.01,0,0\n")
    args = ["--flown", tmp_path / "none.csv"] if extra == ["--flown-missing"] else ["--flown", flown, *extra]
    r = run("plan", "bunny", "-T", "10", "-M", "200", "-q", "-o", tmp_path / "b.csv", *args)
    assert r.exit_code == 2 and needle in r.output and "Traceback" not in r.output, r.output


def test_pose_history_objective_is_the_whole_average():
    """The same identity for the drone's pose kernel: flown poses (positions and views) as negative-weight
    targets give the whole average's differences and gradients, up to the factor (n / N)^2."""
    from emmd_cli.objective import PoseEMMD

    rng = np.random.default_rng(2)
    unit = lambda V: V / np.linalg.norm(V, axis=1, keepdims=True)  # noqa: E731
    W, V = rng.normal(size=(150, 3)), unit(rng.normal(size=(150, 3)))
    H, Hv = rng.normal(size=(25, 3)), unit(rng.normal(size=(25, 3)))
    X, Xv = rng.normal(size=(15, 3)), unit(rng.normal(size=(15, 3)))
    p = rng.random(150)
    p /= p.sum()
    n, N = len(X), len(X) + len(H)
    whole = PoseEMMD(W, V, p, 0.7, 0.8)
    Wa, pa = with_history(W, p, H, n)
    aug = PoseEMMD(Wa, np.vstack([V, Hv]), pa, 0.7, 0.8)
    e0, gp, gz = aug.value_grad(X, Xv)
    E0, GP, GZ = whole.value_grad(np.vstack([H, X]), np.vstack([Hv, Xv]))
    D = 0.05 * rng.normal(size=X.shape)
    e1 = aug.value_grad(X + D, Xv)[0]
    E1 = whole.value_grad(np.vstack([H, X + D]), np.vstack([Hv, Xv]))[0]
    assert (n / N) ** 2 * (e1 - e0) == pytest.approx(E1 - E0, rel=1e-9)
    assert np.allclose((n / N) ** 2 * gp, GP[len(H):], atol=1e-12)
    assert np.allclose((n / N) ** 2 * gz, GZ[len(H):], atol=1e-12)


def test_a_drone_resumes_from_its_last_pose(tmp_path):
    """A drone's plan, then --flown it: the new poses start one bounded step and turn from the last flown pose,
    t continues, and the reported scores are of everything flown (evaluate on the joined CSV agrees)."""
    from emmd_cli.geometry.lie import matrix_from_quat

    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    base = ["--robot", "drone", "-T", "20", "-M", "600", "--max-iter", "150", "-q", "--json"]
    m1 = json.loads(run("plan", "bunny", *base, "-o", first).stdout)
    r = run("plan", "bunny", *base, "--flown", first, "-o", second)
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    assert m1["feasible"] and m["feasible"] and m["history_steps"] == 20 and m["new_steps"] == 20
    a = np.loadtxt(first, delimiter=",", skiprows=1)
    b = np.loadtxt(second, delimiter=",", skiprows=1)
    assert len(b) == 20 and np.allclose(b[:, 0], 20 + np.arange(20))
    assert np.linalg.norm(b[0, 1:4] - a[-1, 1:4]) <= m["max_step_bound"] * (1 + 1e-3)
    Ra, Rb = matrix_from_quat(a[-1, 4:]), matrix_from_quat(b[0, 4:])
    assert np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1, 1)) <= m["max_turn_bound"] * (1 + 1e-3)
    assert m["seen_area_share"] > m1["seen_area_share"]
    both = tmp_path / "ab.csv"
    both.write_text(first.read_text() + "".join(second.read_text().splitlines(True)[1:]))
    e = json.loads(run("evaluate", both, "bunny", "--count", "600", "--bandwidth", m["bandwidth"], "--json").stdout)
    assert e["mmd2"] == pytest.approx(m["mmd2"], rel=1e-3)


def _multirotor_seam(first, second, m):
    """The flown log's last row then the new rows: columns by name; speeds, rates and accelerations across."""
    header = first.read_text().splitlines()[0].split(",")
    col = {k: i for i, k in enumerate(header)}
    a = np.loadtxt(first, delimiter=",", skiprows=1, ndmin=2)
    b = np.loadtxt(second, delimiter=",", skiprows=1)
    seam = np.vstack([a[-1:], b])
    V = seam[:, [col["vx"], col["vy"], col["vz"]]]
    assert np.linalg.norm(V[:, :2], axis=1).max() <= m["max_speed_bound"] * (1 + 1e-3)
    assert np.linalg.norm(np.diff(V, axis=0), axis=1).max() <= m["max_accel_bound"] * (1 + 1e-3)  # dt = 1 s
    assert np.abs(np.diff(np.unwrap(seam[:, col["yaw"]]))).max() <= m["max_yaw_rate_bound"] * (1 + 1e-3)
    assert np.abs(np.diff(seam[:, col["gimbal_pitch"]])).max() <= m["max_pitch_rate_bound"] * (1 + 1e-3)
    return a, b, col


def test_a_multirotor_resumes_from_its_last_pose_and_velocity(tmp_path):
    """A multirotor resumes at the last flown pose, with its yaw and gimbal pitch and its velocity there: every
    bound kept across the seam (speed, acceleration, yaw and pitch rates), t continuing. A log cut while moving
    (its last velocity not zero) is continued at that velocity; one faster than the bounds is refused."""
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    base = ["wind_turbine", "--robot", "multirotor", "-T", "15", "-M", "300", "-q", "--json"]
    m1 = json.loads(run("plan", *base, "-o", first).stdout)
    r = run("plan", *base, "--flown", first, "-o", second)
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    assert m1["feasible"] and m["feasible"] and m["history_steps"] == 15 and m["new_steps"] == 15
    a, b, col = _multirotor_seam(first, second, m)
    assert np.allclose(b[:, 0], 15 + np.arange(15)) and m["seen_area_share"] > m1["seen_area_share"]
    cut = tmp_path / "cut.csv"  # the log cut at step 8, moving
    cut.write_text("\n".join(first.read_text().splitlines()[:10]) + "\n")
    assert np.linalg.norm(np.loadtxt(cut, delimiter=",", skiprows=1)[-1, [col["vx"], col["vy"], col["vz"]]]) > 0
    r = run("plan", *base, "--flown", cut, "-o", tmp_path / "c.csv")
    assert r.exit_code == 0, r.output
    mc = json.loads(r.stdout)
    assert mc["feasible"]
    _multirotor_seam(cut, tmp_path / "c.csv", mc)
    fast = tmp_path / "fast.csv"
    lines = first.read_text().splitlines()
    last = lines[-1].split(",")
    last[col["vx"]] = str(10 * m["max_speed_bound"])
    fast.write_text("\n".join(lines[:-1] + [",".join(last)]) + "\n")
    r = run("plan", *base, "--flown", fast, "-o", tmp_path / "d.csv")
    assert r.exit_code == 2 and "beyond --max-speed" in r.output


PANDA_BOX = Path(__file__).resolve().parents[2] / "examples" / "panda_box.yaml"


def _panda_seam(first, second, dt=0.1):
    """The joint angles of the flown log and the resumed plan joined (the plan's rows after the log's), with
    every step's and every second difference's largest ratio to Franka's velocity and acceleration limits."""
    a = np.loadtxt(first, delimiter=",", skiprows=1)
    b = np.loadtxt(second, delimiter=",", skiprows=1)
    assert np.allclose(b[:, 0], a[-1, 0] + dt * (1 + np.arange(len(b))))  # t continues
    Q = np.vstack([a[:, 1:8], b[:, 1:8]])
    return Q, len(a), np.abs(np.diff(Q, axis=0)) / (V_MAX * dt), np.abs(np.diff(Q, n=2, axis=0)) / (A_MAX * dt * dt)


def test_a_panda_resumes_from_its_last_joint_angles_and_velocity(tmp_path):
    """A Panda resumes at the last flown joint angles moving as the log ended: every joint step and every second
    difference within Franka's limits across the seam (from the CSVs alone), the flown camera poses history of
    the time average; a log cut while the arm moves too; a last step faster than the limits is refused."""
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    base = ["--spec", PANDA_BOX, "--robot", "panda", "-T", "20", "-M", "500", "-q", "--json"]
    assert run("plan", *base, "-o", first).exit_code == 0
    r = run("plan", *base, "--flown", first, "-o", second)
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    assert m["feasible"] and m["history_steps"] == 20 and m["new_steps"] == 20
    Q, h, speed, accel = _panda_seam(first, second)
    assert speed.max() <= 1 + 1e-6 and accel.max() <= 1 + 1e-3 and np.all(Q >= Q_MIN - 1e-9)
    cut = tmp_path / "cut.csv"  # the log cut at step 8, the arm moving
    cut.write_text("\n".join(first.read_text().splitlines()[:10]) + "\n")
    r = run("plan", *base, "--flown", cut, "-o", tmp_path / "c.csv")
    assert r.exit_code == 0, r.output
    Q, h, speed, accel = _panda_seam(cut, tmp_path / "c.csv")
    assert speed[h - 2].max() > 0.05  # the log's last step moves
    assert json.loads(r.stdout)["feasible"] and speed.max() <= 1 + 1e-6 and accel.max() <= 1 + 1e-3
    fast = tmp_path / "fast.csv"
    lines = first.read_text().splitlines()
    last = lines[-1].split(",")
    last[1] = str(float(lines[-2].split(",")[1]) + 2.0 * V_MAX[0] * 0.1)
    fast.write_text("\n".join(lines[:-1] + [",".join(last)]) + "\n")
    r = run("plan", *base, "--flown", fast, "-o", tmp_path / "d.csv")
    assert r.exit_code == 2 and "velocity limit" in r.output, r.output


def test_resume_refuses_another_dimension(tmp_path):
    flown = tmp_path / "a.csv"
    flown.write_text("t,x,y\n0,0,0\n1,0.01,0\n")
    r = run("plan", "bunny", "-T", "10", "-M", "200", "-q", "-o", tmp_path / "b.csv", "--flown", flown)
    assert r.exit_code == 2 and "2-D" in r.output


def write_ulog(path, t, ned, ref=(47.4, 8.5, 400.0)):
    """A minimal PX4 ULog (header, flag bits, one format, one subscription, data) with vehicle_local_position
    samples: t (n,) seconds, ned (n, 3) metres; the format as PX4's logger writes it (pyulog reads it)."""
    import struct

    def message(kind, payload):
        return struct.pack("<HB", len(payload), ord(kind)) + payload

    fmt = (b"vehicle_local_position:uint64_t timestamp;float x;float y;float z;double ref_lat;double ref_lon;"
           b"float ref_alt;")
    out = b"ULog\x01\x12\x35" + b"\x01" + struct.pack("<Q", 0)
    out += message("B", bytes(16) + bytes(24))
    out += message("F", fmt)
    out += message("A", struct.pack("<BH", 0, 1) + b"vehicle_local_position")
    for ti, (x, y, z) in zip(t, ned):
        out += message("D", struct.pack("<H", 1) + struct.pack("<Qfffddf", int(ti * 1e6), x, y, z, *ref))
    path.write_bytes(out)


def test_resume_from_a_px4_log(tmp_path):
    """A PX4 log's NED positions (100 Hz) become ENU states every dt: its last state is where the plan starts."""
    t = np.arange(0, 20.0, 0.01)
    ned = np.stack([0.05 * np.sin(t / 5), 0.05 * np.cos(t / 5) - 0.05, -0.01 * t / 20], axis=1)  # metres
    log = tmp_path / "flight.ulg"
    write_ulog(log, t, ned)
    from emmd_cli.exchange.readers import read_ulog

    traj = read_ulog(str(log), None, 1.0)
    P = traj.positions[0]
    assert traj.horizon == 20 and traj.dt == 1.0
    k = np.arange(20) * 100
    assert np.allclose(P, np.stack([ned[k, 1], ned[k, 0], -ned[k, 2]], axis=1), atol=1e-6)  # ENU from NED
    r = run("plan", "bunny", "-T", "10", "-M", "300", "--flown", log, "--json", "-q", "-o", tmp_path / "b.csv")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["history_steps"] == 20
    from emmd_cli.exchange.georef import LocalTangent

    moved = read_ulog(str(log), LocalTangent(47.4, 8.5, 400.0), 1.0).positions[0]  # the same origin: no change
    assert np.allclose(moved, P, atol=1e-6)
    bad = tmp_path / "bad.ulg"
    bad.write_bytes(b"not a log")
    r = run("plan", "bunny", "-T", "10", "--flown", bad, "-q", "-o", tmp_path / "c.csv")
    assert r.exit_code == 2 and "Traceback" not in r.output
