"""AL-NCG on problems with known optima; NCG beta rules."""

import numpy as np
import pytest

from emmd_cli.solver import lagrangian
from emmd_cli.solver.problem import Problem
from emmd_cli.solver.settings import SolverSettings
from emmd_cli.solver.ncg import BETA_RULES, minimize


@pytest.mark.parametrize("beta", sorted(BETA_RULES))
def test_ncg_rosenbrock(beta):
    def fg(z):
        x, y = z
        f = (1 - x) ** 2 + 100 * (y - x * x) ** 2
        return f, np.array([-2 * (1 - x) - 400 * x * (y - x * x), 200 * (y - x * x)])

    res = minimize(fg, np.array([-1.2, 1.0]), max_iter=5000, gtol=1e-8, beta=beta)
    assert np.allclose(res.z, [1, 1], atol=1e-4), (beta, res)
    assert res.evaluations >= res.iterations


def test_al_active_inequality_and_equality():
    """min |z - (2, 2, 0)|^2  s.t.  z0 + z1 <= 1,  z2 = 0.5  ->  z* = (0.5, 0.5, 0.5)."""
    c = np.array([2.0, 2.0, 0.0])
    prob = Problem(
        cost=lambda z: (float((z - c) @ (z - c)), 2 * (z - c)),
        inequality=lambda z: (np.array([z[0] + z[1] - 1.0]), lambda v: np.array([v[0], v[0], 0.0])),
        equality=lambda z: (np.array([z[2] - 0.5]), lambda v: np.array([0.0, 0.0, v[0]])),
    )
    res = lagrangian.run(prob, np.zeros(3), SolverSettings(max_iter=2000, tol=1e-8, gtol=1e-10))
    assert np.allclose(res.z, [0.5, 0.5, 0.5], atol=1e-6)
    assert res.max_violation <= 1e-8
    assert res.multipliers.mu[0] == pytest.approx(3.0, rel=1e-4)  # KKT: 2(z - c) + mu = 0
    assert res.stop_reason == "converged"
    assert res.iterations > 0 and res.evaluations > res.iterations // 2


def test_al_inactive_constraint_is_ignored():
    prob = Problem(
        cost=lambda z: (float(z @ z), 2 * z),
        inequality=lambda z: (np.array([z[0] - 5.0]), lambda v: np.array([v[0], 0.0])),
    )
    res = lagrangian.run(prob, np.array([3.0, -2.0]), SolverSettings(max_iter=200, tol=1e-9, gtol=1e-10))
    assert np.allclose(res.z, 0, atol=1e-7)


def _stiff(z):
    """f = 1e10 z^2 / 2 from z = 1: SciPy's first trial (the unit step along -g) overshoots by 1e10."""
    return 0.5e10 * float(z @ z), 1e10 * z


def test_ncg_backtracking_takes_a_step_where_scipys_search_fails():
    stuck = minimize(_stiff, np.ones(2), max_iter=20, backtrack=False)
    assert stuck.reason == "line search failed" and stuck.iterations == 0
    moved = minimize(_stiff, np.ones(2), max_iter=20, backtrack=True, gtol=1e-3)
    assert moved.iterations > 0 and np.max(np.abs(moved.z)) < 1e-10


def test_al_backtracks_by_default_and_does_not_stall_on_a_stiff_cost():
    res = lagrangian.run(Problem(cost=_stiff), np.ones(2), SolverSettings(max_iter=100, gtol=1e-3))
    assert res.stop_reason == "converged" and np.max(np.abs(res.z)) < 1e-10


def test_al_does_not_call_a_failed_line_search_early_convergence():
    """A gradient that points uphill (f = |z|^2, grad = -2z): no step is ever accepted. The solve may stop with
    'no progress' only after STALLS outer iterations at the least, and here, before 10 % of the budget and away
    from a stationary point, it keeps trying until its outer iterations run out."""
    prob = Problem(cost=lambda z: (float(z @ z), -2.0 * z))
    res = lagrangian.run(prob, np.ones(2), SolverSettings(max_iter=1000, max_outer=12))
    assert res.stop_reason == "no progress" and res.iterations == 0
    assert res.outer_iterations == 12 > lagrangian.STALLS
    np.testing.assert_array_equal(res.z, np.ones(2))


def _stuck(reroute=None):
    """min z^2 s.t. 1 - z^2 <= 0 from z = 0: the constraint's gradient vanishes there, so the augmented
    Lagrangian cannot move (a stall); from z = 2 it converges to |z| = 1."""
    return Problem(cost=lambda z: (float(z @ z), 2 * z),
                   inequality=lambda z: (np.array([1.0 - z[0] ** 2]), lambda v: np.array([-2.0 * z[0] * v[0]])),
                   reroute=reroute)


def test_a_stall_enters_the_feasibility_phase_and_resumes_from_a_rerouted_iterate():
    res = lagrangian.run(_stuck(lambda z: z + 2.0), np.zeros(1), SolverSettings(max_iter=500, tol=1e-6, gtol=1e-8))
    assert res.trace.stalls >= 1 and res.trace.phases >= 1
    assert res.max_violation <= 1e-6 and abs(res.z[0]) == pytest.approx(1.0, abs=1e-4)
    assert res.stop_reason != "stalled"


def test_a_stall_no_phase_can_free_ends_the_solve_stalled():
    res = lagrangian.run(_stuck(), np.zeros(1), SolverSettings(max_iter=500, tol=1e-6))
    assert res.stop_reason == "stalled" and res.trace.stalls >= 1
    assert res.trace.worst is None  # no layout: the trace names no constraint


@pytest.mark.parametrize("z0", [0.0, 1e-12])
def test_the_longest_stall_counts_tiny_steps_until_a_phase_takes_over(z0):
    """From z = 0 no step is possible; from 1e-12 the steps are tiny (the constraint's gradient nearly vanishes):
    either way the trace's longest stall is at most STALL_PATIENCE tiny steps before a feasibility phase, and the
    plateau (iterations without a 10 % fall in the violation) is measured beside it."""
    res = lagrangian.run(_stuck(lambda z: z + 2.0), np.full(1, z0), SolverSettings(max_iter=500, tol=1e-6))
    assert res.trace.phases >= 1 and res.max_violation <= 1e-6
    assert res.trace.longest_stall <= lagrangian.STALL_PATIENCE
    assert res.trace.as_dict()["longest_plateau"] >= 0


def _valley(k):
    """Rosenbrock's function with the valley's walls k times as steep: the steps along it are tiny."""
    def fg(z):
        x, y = z
        r = y - x * x
        return (1 - x) ** 2 + k * r * r, np.array([-2 * (1 - x) - 4 * k * x * r, 2 * k * r])
    return fg


def test_ncg_counts_its_runs_of_tiny_steps():
    """In a steep valley NCG takes runs of steps below ``tiny``: the first, longest and last runs are counted;
    steeper still, its one step is tiny."""
    def run(k):
        return minimize(_valley(k), np.array([-1.2, 1.44]), max_iter=200, tiny=1e-7, patience=10, gtol=0.0,
                        backtrack=True)

    res = run(1e8)
    assert 1 <= res.tiny_longest <= res.iterations
    assert res.tiny_head <= res.tiny_longest and res.tiny_tail <= res.tiny_longest
    one = run(1e12)
    assert one.iterations == one.tiny_head == one.tiny_longest == one.tiny_tail == 1
