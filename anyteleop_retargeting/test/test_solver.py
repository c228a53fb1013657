"""Box QP, losses and the Newton/trust-region solver: mathematical properties."""
import numpy as np
import pytest

from anyteleop_retargeting.box_qp import solve_box_qp
from anyteleop_retargeting.losses import HuberLoss, SquaredLoss, make_loss
from anyteleop_retargeting.solver import RobustGaussNewton, SolverOptions, projected_gradient_max


def kkt_ok(H, g, lo, hi, x, tol=1e-8):
    grad = H @ x + g
    inside = (x > lo + tol) & (x < hi - tol)
    return (np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12) and np.all(np.abs(grad[inside]) < 1e-7)
            and np.all(grad[x <= lo + tol] >= -1e-7) and np.all(grad[x >= hi - tol] <= 1e-7))


def _arm(target):
    """Two-link planar arm (unit links) reaching ``target``: residual function of the solver."""
    def fn(x):
        c1, s1 = np.cos(x[0]), np.sin(x[0])
        c12, s12 = np.cos(x[0] + x[1]), np.sin(x[0] + x[1])
        p = np.array([[c1 + c12, s1 + s12]])
        J = np.array([[[-s1 - s12, -s12], [c1 + c12, c12]]])
        return p - target, J, None
    return fn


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
    fn = _arm(np.array([[1.2, 0.9]]))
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


@pytest.mark.parametrize('seed', range(20))
def test_box_qp_with_many_active_bounds_satisfies_kkt(seed):
    """Unconstrained minimiser far outside the box on most variables (the working set starts from its clipping)."""
    rng = np.random.default_rng(100 + seed)
    n = 16
    M = rng.normal(size=(n, n))
    H = M @ M.T + 0.05 * np.eye(n)
    g = rng.normal(size=n) * 50
    lo = -rng.uniform(0, 0.2, n)
    hi = rng.uniform(0, 0.2, n)
    lo[:3] = 0.0                                  # variables sitting at a bound, as a joint at its limit
    x, _ = solve_box_qp(H, g, lo, hi)
    assert kkt_ok(H, g, lo, hi, x)


def test_box_qp_separable_problem_is_solved_by_clipping_in_one_iteration():
    """A diagonal H: the answer is the clipped unconstrained minimiser, which the solver starts from."""
    H = np.diag([1.0, 2.0, 3.0, 4.0])
    g = np.array([-5.0, 5.0, -0.1, 0.2])          # unconstrained minimiser (5, -2.5, 0.033, -0.05)
    lo, hi = -np.ones(4), np.ones(4)
    x, iterations = solve_box_qp(H, g, lo, hi)
    assert np.allclose(x, [1.0, -1.0, 0.1 / 3, -0.05])
    assert iterations == 1


def test_box_qp_releases_a_bound_of_the_clipped_start():
    """A coupled H where clipping the unconstrained minimiser puts a variable on a bound it must leave."""
    H = np.array([[1.0, 0.9], [0.9, 1.0]])
    g = np.array([-2.0, 0.0])                     # unconstrained (10.5, -9.5): both clipped at first
    lo, hi = -np.ones(2), np.ones(2)
    x, iterations = solve_box_qp(H, g, lo, hi)
    assert kkt_ok(H, g, lo, hi, x)
    assert x[0] == pytest.approx(1.0) and -1.0 < x[1] < 1.0 and x[1] == pytest.approx(-0.9)
    assert iterations >= 2


def test_projected_gradient_drops_only_components_pushing_against_their_bound():
    lo, hi = np.zeros(4), np.ones(4)
    x = np.array([0.0, 1.0, 0.0, 0.5])
    assert projected_gradient_max(np.array([3.0, -2.0, 0.0, 0.0]), x, lo, hi) == 0.0    # both held by bounds
    assert projected_gradient_max(np.array([-3.0, 0.0, 0.0, 0.0]), x, lo, hi) == 3.0    # pulls off its bound
    assert projected_gradient_max(np.array([0.0, 2.0, 0.0, 0.0]), x, lo, hi) == 2.0     # pulls off its bound
    assert projected_gradient_max(np.array([0.0, 0.0, 0.0, -0.25]), x, lo, hi) == 0.25  # free variable


@pytest.mark.parametrize('target, lo, hi', [
    (np.array([[1.2, 0.9]]), np.array([0.0, 0.2]), np.array([1.0, 1.0])),      # minimum on a bound
    (np.array([[1.2, 0.9]]), np.array([-2.0, -2.0]), np.array([2.0, 2.0])),    # interior minimum
])
def test_gradient_test_stops_earlier_at_the_same_minimum(target, lo, hi):
    """The default gradient tolerance ends the solve at most as late as without it, within 1e-9 of its cost,
    converged, with the projected gradient below the tolerance (or a negligible decrease)."""
    fn = _arm(target)
    x0, x_ref = np.array([0.5, 0.6]), np.array([0.4, 0.4])
    args = (lo, hi, np.ones(1), HuberLoss(0.5), 1e-3, x_ref)
    default = RobustGaussNewton(SolverOptions(max_iterations=100)).solve(fn, x0, *args)
    tight = RobustGaussNewton(SolverOptions(max_iterations=100, gradient_tolerance=0.0, cost_tolerance=1e-16,
                                            step_tolerance=1e-12)).solve(fn, x0, *args)
    assert default.converged and tight.converged
    assert default.iterations <= tight.iterations
    assert default.cost <= tight.cost + 1e-9
    r, J, _ = fn(default.x)
    s = np.linalg.norm(r, axis=1)
    drho = HuberLoss(0.5).terms(s)[1]
    g = (drho * (r / s[:, None]))[0] @ J[0] + 2e-3 * (default.x - x_ref)
    assert projected_gradient_max(g, default.x, lo, hi) < 1e-4


def test_huber_curvature_across_the_residual_at_zero_is_its_limit():
    rho, drho, a, b = HuberLoss(0.02).terms(np.array([0.0, 1e-9]))
    assert np.allclose(b, 1 / 0.02) and np.allclose(a, 1 / 0.02) and np.all(drho >= 0) and np.all(rho >= 0)
