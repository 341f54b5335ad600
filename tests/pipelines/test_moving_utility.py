"""A utility that moves: the centre along its path, the time-binned objectives (points, camera poses, with a flown
history) against direct NumPy sums and their finite differences, clairvoyant plans (point robot, drone,
multirotor) and replanned loops that follow the hot spot, a resume that continues its clock, bad specs."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from emmd_cli.cli.app import app
from emmd_cli.errors import InputError
from emmd_cli.geometry import lie
from emmd_cli.objective import EMMD, SE3EMMD, PoseEMMD, TimeVaryingEMMD
from emmd_cli.pipelines.point import binned_history
from emmd_cli.planner import PlanRequest, plan
from emmd_cli.spec import load_spec
from emmd_cli.utility import centre_at

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "drifting_hotspot.yaml"
BUNNY = Path(__file__).resolve().parents[2] / "examples" / "bunny_moving_hotspot.yaml"
BUNNY_PATH, BUNNY_SPEED = [[0.05, 0.10, -0.02], [-0.01, 0.17, 0.0], [-0.07, 0.15, 0.02]], 0.0016


def test_centre_moves_along_the_path_and_stops():
    path = [[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]]
    assert np.allclose(centre_at(path, 0.5, 0.0), [0, 0])
    assert np.allclose(centre_at(path, 0.5, 1.0), [0.5, 0])
    assert np.allclose(centre_at(path, 0.5, 4.0), [1.0, 1.0])
    assert np.allclose(centre_at(path, 0.5, 100.0), [1.0, 2.0])


def test_time_binned_objective_is_the_direct_sum():
    rng = np.random.default_rng(0)
    W, X, s = rng.random((200, 2)), rng.random((30, 2)), 0.2
    P = rng.random((3, 200))
    P /= P.sum(axis=1, keepdims=True)
    bins = np.repeat(np.arange(3), 10)
    obj = TimeVaryingEMMD.points(W, P, bins, s)

    def direct(X):
        k = lambda A, B: np.exp(-0.5 * np.sum((A[:, None] - B[None]) ** 2, axis=2) / s ** 2)  # noqa: E731
        n = len(X)
        return k(X, X).sum() / n ** 2 - 2.0 / n * sum((k(X[bins == b], W) @ P[b]).sum() for b in range(3))

    e, g, none = obj.value_grad_poses(X)
    assert none is None and e == pytest.approx(direct(X), rel=1e-12)
    eps, fd = 1e-6, np.zeros_like(X)
    for i in range(len(X)):
        for k in range(2):
            E = np.zeros_like(X)
            E[i, k] = eps
            fd[i, k] = (direct(X + E) - direct(X - E)) / (2 * eps)
    assert np.allclose(g, fd, atol=1e-8)
    same = TimeVaryingEMMD.points(W, np.tile(P[:1], (3, 1)), bins, s)  # one utility for all: the plain E-MMD
    assert same.value_grad_poses(X)[0] == pytest.approx(EMMD(W, P[0], s).value_grad(X)[0], rel=1e-12)


def _pose_kernel(P, Z, Q, V, sp, sr):
    """The pose kernel exp(-|p - q|^2 / (2 sp^2) - (1 - z . v) / sr^2) (n, m), in NumPy."""
    return np.exp(-0.5 * np.sum((P[:, None] - Q[None]) ** 2, axis=2) / sp ** 2 - (1.0 - Z @ V.T) / sr ** 2)


def _rotations(rng, n):
    return np.stack([lie.so3_exp(v) for v in rng.normal(size=(n, 3))])


def test_time_binned_pose_objective_is_the_direct_sum():
    """Camera poses against per-bin target weights: the value against the pose kernel's direct sum, the
    gradients in positions and in body rotation increments (R -> R Exp(d)) against finite differences."""
    rng = np.random.default_rng(3)
    Q, V = rng.normal(size=(150, 3)), rng.normal(size=(150, 3))
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    P0, R0 = rng.normal(size=(24, 3)), _rotations(rng, 24)
    W = rng.random((3, 150))
    W /= W.sum(axis=1, keepdims=True)
    bins, sp, sr = np.repeat(np.arange(3), 8), 0.9, 0.7
    obj = TimeVaryingEMMD(PoseEMMD(Q[:1], V[:1], np.zeros(1), sp, sr),
                          [PoseEMMD(Q, V, w, sp, sr) for w in W], bins)

    def direct(P, R):
        Z, n = R[:, :, 2], len(P)
        cross = sum((_pose_kernel(P[bins == b], Z[bins == b], Q, V, sp, sr) @ W[b]).sum() for b in range(3))
        return _pose_kernel(P, Z, P, Z, sp, sr).sum() / n ** 2 - 2.0 / n * cross

    e, gP, gD = obj.value_grad_poses(P0, R0)
    assert e == pytest.approx(direct(P0, R0), rel=1e-10)
    eps = 1e-6
    for i in range(0, 24, 5):
        for k in range(3):
            E = np.zeros((24, 3))
            E[i, k] = eps
            assert gP[i, k] == pytest.approx((direct(P0 + E, R0) - direct(P0 - E, R0)) / (2 * eps), abs=1e-7)
            turned = [R0.copy(), R0.copy()]
            turned[0][i] = R0[i] @ lie.so3_exp(E[i])
            turned[1][i] = R0[i] @ lie.so3_exp(-E[i])
            assert gD[i, k] == pytest.approx((direct(P0, turned[0]) - direct(P0, turned[1])) / (2 * eps), abs=1e-7)


def test_se3_cross_term_is_what_the_whole_objective_adds():
    """The SE(3) kernel with a roll bandwidth: E = (self term alone) - 2 / n (cross term), values and gradients."""
    rng = np.random.default_rng(4)
    Q, RQ, P, R = rng.normal(size=(80, 3)), _rotations(rng, 80), rng.normal(size=(12, 3)), _rotations(rng, 12)
    w = rng.random(80)
    w /= w.sum()
    whole, alone = SE3EMMD(Q, RQ, w, 0.8, 0.6, 0.9), SE3EMMD(Q[:1], RQ[:1], np.zeros(1), 0.8, 0.6, 0.9)
    c, gpc, gdc = whole.cross_grad_poses(P, R)
    (e, gp, gd), (s, gps, gds) = whole.value_grad(P, R), alone.value_grad(P, R)
    assert e == pytest.approx(s - 2.0 * c / 12, rel=1e-12)
    assert np.allclose(gp, gps - 2.0 * gpc / 12, atol=1e-14) and np.allclose(gd, gds - 2.0 * gdc / 12, atol=1e-14)


def test_flown_history_counts_once_in_the_time_binned_average():
    """:func:`binned_history`: the time-binned E-MMD of history H and new points X in one average equals
    (n / N)^2 E_n over X with the augmented samples, up to a constant (differences and gradients)."""
    rng = np.random.default_rng(5)
    W, H, X, s = rng.normal(size=(120, 2)), rng.normal(size=(15, 2)), rng.normal(size=(20, 2)), 0.7
    P = rng.random((2, 120))
    P /= P.sum(axis=1, keepdims=True)
    bins = np.repeat(np.arange(2), 10)  # the new points' bins; the history's are constants of the objective
    k = lambda A, B: np.exp(-0.5 * np.sum((A[:, None] - B[None]) ** 2, axis=2) / s ** 2)  # noqa: E731

    def whole(X):
        Y, N = np.vstack([H, X]), len(H) + len(X)
        return k(Y, Y).sum() / N ** 2 - 2.0 / N * sum((k(X[bins == b], W) @ P[b]).sum() for b in range(2))

    n, N = len(X), len(X) + len(H)
    obj = TimeVaryingEMMD.points(*binned_history(W, P, H, n), bins, s)
    e0, g, _ = obj.value_grad_poses(X)
    D = 0.05 * rng.normal(size=X.shape)
    assert (n / N) ** 2 * (obj.value_grad_poses(X + D)[0] - e0) == pytest.approx(whole(X + D) - whole(X), rel=1e-9)
    eps, fd = 1e-6, np.zeros_like(X)
    for i in range(n):
        for j in range(2):
            E = np.zeros_like(X)
            E[i, j] = eps
            fd[i, j] = (whole(X + E) - whole(X - E)) / (2 * eps)
    assert np.allclose((n / N) ** 2 * g, fd, atol=1e-8)


def _hot_spot_x(t):
    return 0.15 + min(0.00175 * t, 0.7)


def test_clairvoyant_plan_follows_the_hot_spot():
    res = plan(PlanRequest(spec=str(EXAMPLE), horizon=200, samples=800))
    X = res.trajectory.states[0]
    assert res.metrics["feasible"] and res.metrics["mmd2_windowed"] > 0
    for a in range(0, 200, 50):
        assert abs(X[a:a + 50, 0].mean() - _hot_spot_x(a + 25)) < 0.1


@pytest.mark.heavy
def test_replanned_loop_follows_the_hot_spot(tmp_path):
    out = tmp_path / "online.csv"
    r = CliRunner().invoke(app, ["replan", "--spec", EXAMPLE, "--simulate", "150", "--execute", "10", "-W", "30",
                                 "-M", "600", "--iterations", "20", "-o", out, "--json"])
    assert r.exit_code == 0, r.output
    X = np.loadtxt(out, delimiter=",", skiprows=1)[:, 1:3]
    for a in range(0, 150, 50):
        assert abs(X[a:a + 50, 0].mean() - _hot_spot_x(a + 25)) < 0.12


@pytest.mark.parametrize("term,needle", [("{type: gaussian, sigma: 0.1, path: [[0, 0], [1, 1]]}", "both path and speed"),
                                         ("{type: gaussian, sigma: 0.1, speed: 1}", "both path and speed"),
                                         ("{type: gaussian, sigma: 0.1}", "center"),
                                         ("{type: gaussian, sigma: 0.1, path: [[0, 0]], speed: 1}", "path")])
def test_bad_moving_terms(tmp_path, term, needle):
    f = tmp_path / "s.yaml"
    f.write_text(f"domain: {{box: {{lo: [0, 0], hi: [1, 1]}}}}\nutility:\n  - {term}\n")
    with pytest.raises(InputError, match=needle):
        load_spec(str(f))


def test_a_resume_continues_the_clock(tmp_path):
    """--flown on a moving utility: the new steps are held against the utility of their own time (after the
    flown steps), so they go where the hot spot is then, not where it was at the start."""
    first, more = tmp_path / "first.csv", tmp_path / "more.csv"
    for extra, out in (([], first), (["--flown", first], more)):
        r = CliRunner().invoke(app, ["plan", "--spec", EXAMPLE, "-T", "100", "-M", "600", *extra, "-o", out, "-q"])
        assert r.exit_code == 0, r.output
    X = np.loadtxt(more, delimiter=",", skiprows=1)
    assert X[0, 0] == 100
    for a in range(0, 100, 25):
        assert abs(X[a:a + 25, 1].mean() - _hot_spot_x(X[a + 12, 0])) < 0.08


def _distance_to_hot_spot(csv):
    """Each camera position's distance to the bunny's moving hot spot at the pose's time (NumPy, the spec's
    polyline and speed)."""
    X = np.loadtxt(csv, delimiter=",", skiprows=1)
    return np.array([np.linalg.norm(x[1:4] - centre_at(BUNNY_PATH, BUNNY_SPEED, x[0])) for x in X])


@pytest.mark.parametrize("robot", ["drone", "multirotor"])
def test_camera_robots_follow_a_moving_hot_spot(tmp_path, robot):
    """The clairvoyant camera plan looks at the hot spot as it moves: each quarter of the flight near where it is
    then (the stand-off is a tenth of the 0.15 m bunny), feasible, the windowed MMD^2 reported."""
    out = tmp_path / "plan.csv"
    r = CliRunner().invoke(app, ["plan", "--spec", BUNNY, "--robot", robot, "-M", "800", "-o", out, "--json", "-q"])
    assert r.exit_code == 0, r.output
    metrics = json.loads(r.stdout)
    assert metrics["feasible"] and metrics["mmd2_windowed"] > 0
    d = _distance_to_hot_spot(out)
    assert all(np.median(d[a:a + 25]) < 0.045 for a in range(0, 100, 25)), d
    assert np.mean(d < 0.05) > 0.75


@pytest.mark.heavy
@pytest.mark.parametrize("robot", ["drone", "multirotor"])
def test_camera_loops_follow_a_moving_hot_spot(tmp_path, robot):
    """``emmd replan --robot drone|multirotor`` in the moving world: every window feasible by its exact verdict,
    the executed cameras near the hot spot where it is."""
    out = tmp_path / "online.csv"
    r = CliRunner().invoke(app, ["replan", "--spec", BUNNY, "--robot", robot, "--simulate", "100", "--execute", "10",
                                 "-W", "30", "-M", "800", "-o", out, "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["all_feasible"]
    d = _distance_to_hot_spot(out)
    assert np.mean(d < 0.05) > 0.6, d


def test_the_panda_refuses_a_moving_utility(tmp_path):
    r = CliRunner().invoke(app, ["plan", "--spec", BUNNY, "--robot", "panda", "-T", "10", "-o", tmp_path / "p.csv"])
    assert r.exit_code == 2 and "not yet for the Panda" in r.output
