"""Box QP, losses and the Newton/trust-region solver: mathematical properties."""
import numpy as np
import pytest

from anyteleop_retargeting.box_qp import solve_box_qp
from anyteleop_retargeting.losses import HuberLoss, SquaredLoss, make_loss
from anyteleop_retargeting.solver import RobustGaussNewton, SolverOptions


def kkt_ok(H, g, lo, hi, x, tol=1e-8):
    grad = H @ x + g
    inside = (x > lo + tol) & (x < hi - tol)
    return (np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12) and np.all(np.abs(grad[inside]) < 1e-7)
            and np.all(grad[x <= lo + tol] >= -1e-7) and np.all(grad[x >= hi - tol] <= 1e-7))


@pytest.mark.parametrize('seed', range(40))
def test_box_qp_satisfies_kkt(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 20))
    M = rng.normal(size=(n, n))
    H = M @ M.T + 0.1 * np.eye(n)
    g = rng.normal(size=n) * 5
    lo = -rng.uniform(0, 1, n)
    hi = rng.uniform(0, 1, n)
    x, _ = solve_box_qp(H, g, lo, hi)
    assert kkt_ok(H, g, lo, hi, x)


def test_box_qp_interior_is_unconstrained_minimiser():
    H = np.diag([2.0, 4.0])
    g = np.array([-1.0, 2.0])
    x, _ = solve_box_qp(H, g, np.array([-10.0, -10.0]), np.array([10.0, 10.0]))
    assert np.allclose(x, [0.5, -0.5])


@pytest.mark.parametrize('loss', [HuberLoss(0.02), SquaredLoss()])
def test_loss_derivatives_match_finite_differences(loss):
    s = np.array([0.001, 0.01, 0.019, 0.021, 0.05, 0.3])
    rho, drho, a, b = loss.terms(s)
    h = 1e-7
    num = (loss.value(s + h) - loss.value(s - h)) / (2 * h)
    assert np.allclose(drho, num, atol=1e-6)
    assert np.all(a >= 0) and np.all(b >= 0)
    assert np.allclose(b, drho / s)


def test_huber_is_smooth_l1():
    loss = HuberLoss(0.02)
    assert loss.value(np.array([0.01]))[0] == pytest.approx(0.5 * 0.01 ** 2 / 0.02)
    assert loss.value(np.array([0.1]))[0] == pytest.approx(0.1 - 0.01)
    with pytest.raises(ValueError):
        make_loss('cauchy')
    with pytest.raises(ValueError):
        HuberLoss(0.0)


@pytest.mark.parametrize('curvature', ['newton', 'gauss_newton', 'irls'])
def test_solver_finds_box_constrained_minimum_of_a_nonlinear_problem(curvature):
    """Two-link planar arm reaching a point: compare with a dense grid search."""
    target = np.array([[1.2, 0.9]])

    def fn(x):
        c1, s1 = np.cos(x[0]), np.sin(x[0])
        c12, s12 = np.cos(x[0] + x[1]), np.sin(x[0] + x[1])
        p = np.array([[c1 + c12, s1 + s12]])
        J = np.array([[[-s1 - s12, -s12], [c1 + c12, c12]]])
        return p - target, J, None

    lo, hi = np.array([0.0, 0.2]), np.array([1.0, 1.0])
    solver = RobustGaussNewton(SolverOptions(curvature=curvature, max_iterations=100))
    res = solver.solve(fn, np.array([0.5, 0.6]), lo, hi, np.ones(1), SquaredLoss(), 0.0, np.zeros(2))
    grid = np.stack(np.meshgrid(np.linspace(0, 1, 401), np.linspace(0.2, 1, 401)), -1).reshape(-1, 2)
    costs = [0.5 * float(np.sum(fn(x)[0] ** 2)) for x in grid]
    assert res.cost <= min(costs) + 1e-6
    assert np.all(res.x >= lo) and np.all(res.x <= hi)


def test_solver_options_are_checked():
    with pytest.raises(ValueError):
        SolverOptions(curvature='bfgs')
    with pytest.raises(ValueError):
        SolverOptions(max_iterations=0)


def test_box_qp_singular_hessian_gives_a_feasible_minimiser():
    H = np.diag([1.0, 0.0])
    g = np.array([-1.0, 0.0])
    x, _ = solve_box_qp(H, g, np.array([-2.0, -1.0]), np.array([2.0, 1.0]))
    assert np.allclose(x, [1.0, 0.0])
