"""Result status: the one pass is an approximation; bad input names the parameter."""

import numpy as np
import pytest

from flexteleop.errors import ConvergenceError, ParameterError
from flexteleop.mechanics.rod import Rod, RodSolver, solve_rod, solve_rod_fast
from flexteleop.mechanics.rod._solve import STATUSES


def _rod(n=40):
    return Rod.straight(0.1, [3e-4, 3e-4, 2.3e-4], n_nodes=n)


def test_one_pass_under_load_is_approximate_not_converged():
    sol = solve_rod(_rod(), [0.5, 0.0, 0.0], method="one_pass")
    assert sol.status == "approximate" and not sol.converged
    assert sol.residual > 0.1 and f"{sol.residual:.3g}" in sol.message
    assert sol.stable is None


def test_one_pass_at_zero_load_is_exact():
    sol = solve_rod(_rod(), np.zeros(3), method="one_pass")
    assert sol.status == "converged" and sol.converged and sol.residual == 0.0


def test_statuses_are_from_the_documented_set():
    for f in ([0.1, 0, 0], [0, 0, -1.0]):
        for m in ("exact", "one_pass"):
            assert solve_rod(_rod(), f, method=m).status in STATUSES


def test_failure_status_and_finite_arrays():
    sol = solve_rod(_rod(20), [1e6, 0.0, 0.0], raise_on_failure=False)
    assert sol.status == "failed" and not sol.converged
    assert np.all(np.isfinite(sol.positions))


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(max_iter=2.5), "max_iter"),
        (dict(max_iter=-1), "max_iter"),
        (dict(max_iter=True), "max_iter"),
        (dict(tol=np.nan), "tol"),
        (dict(tol=-1e-9), "tol"),
        (dict(tip_rotation_guess=np.eye(3)), "tip_rotation_guess"),  # exact: not used
        (dict(tip_force=[np.nan, 0, 0]), "tip_force"),
        (dict(tip_force=[0, 0, np.inf]), "tip_force"),
        (dict(tip_force=[0, 0, 0], distributed_force=[0, np.nan, 0]), "distributed_force"),
        (dict(tip_force=[0, 0, 0], tip_rotation_guess=np.full((3, 3), np.nan),
              method="one_pass"), "tip_rotation_guess"),
    ],
)
def test_solve_rod_names_the_bad_parameter(kwargs, name):
    kwargs.setdefault("tip_force", [0.01, 0.0, 0.0])
    with pytest.raises(ParameterError) as exc:
        solve_rod(_rod(), **kwargs)
    assert exc.value.name == name


def test_rod_must_be_a_rod():
    with pytest.raises(ParameterError, match="rod"):
        solve_rod("rod", [0, 0, 0])  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="rod"):
        RodSolver(None)  # type: ignore[arg-type]


@pytest.mark.parametrize("stiffness", [[1e-320, 1.0, 1.0], [1.0, 1.0, 0.0]])
def test_stiffness_whose_inverse_overflows_is_rejected(stiffness):
    with pytest.raises(ParameterError, match="stiffness"):
        Rod(0.1, stiffness)


@pytest.mark.parametrize("kwargs, name", [(dict(tol=np.nan), "tol"), (dict(tol=0.0), "tol"),
                                          (dict(max_iter=-3), "max_iter"),
                                          (dict(max_iter=1.5), "max_iter")])
def test_rod_solver_names_the_bad_parameter(kwargs, name):
    with pytest.raises(ParameterError) as exc:
        RodSolver(_rod(), **kwargs)
    assert exc.value.name == name


@pytest.mark.parametrize("force", [[np.nan, 0.0, 0.0], [0.0, np.inf, 0.0]])
def test_rod_solver_tip_position_names_a_non_finite_force(force):
    solver = RodSolver(_rod(), warm_start=True)
    solver.tip_position([0.01, 0.0, 0.0])
    with pytest.raises(ParameterError, match="tip_force"):
        solver.tip_position(force)
    with pytest.raises(ParameterError, match="tip_force"):
        solver.tip_position([0.0, 1.0])
    # and the solver still works afterwards
    assert np.all(np.isfinite(solver.tip_position([0.01, 0.0, 0.0])))


def test_rod_solver_non_convergence_is_a_convergence_error():
    solver = RodSolver(_rod(20))
    with pytest.raises(ConvergenceError, match="n_nodes|non-finite|max_iter|branch"):
        solver.tip_position([1e6, 0.0, 0.0])


@pytest.mark.parametrize("what", ["length0", "lengthnan", "force", "u", "kinv"])
def test_solve_rod_fast_reports_bad_input(what):
    u = np.zeros((10, 3))
    kinv = np.ones(3)
    length = 0.1
    F = np.zeros(3)
    if what == "length0":
        length = 0.0
    elif what == "lengthnan":
        length = np.nan
    elif what == "force":
        F[1] = np.nan
    elif what == "u":
        u[3, 2] = np.inf
    else:
        kinv[0] = 0.0
    out = np.zeros((10, 21))
    res = solve_rod_fast(u, kinv, length, F, np.zeros(3), np.eye(3), np.zeros(3), True, 1e-10,
                         20, out)
    assert res[4] == 7 and not np.any(out)


def test_continuation_failure_names_the_cause():
    sol = solve_rod(_rod(), [1.0, 0.0, 0.0], max_iter=0, raise_on_failure=False)
    assert sol.status == "failed" and not sol.converged
    assert "continuation" in sol.message and "max_iter" in sol.message
    assert np.all(np.isfinite(sol.positions))
    with pytest.raises(ConvergenceError, match="max_iter"):
        solve_rod(_rod(), [1.0, 0.0, 0.0], max_iter=0)


def test_docs_quick_example_statuses():
    # the statuses quoted at the top of docs/rod.md
    rod = Rod.constant_curvature(0.0427, [3e-4, 3e-4, 3e-4], [0.0, 7.5, 0.0], n_nodes=100)
    sol = solve_rod(rod, [0.0, 0.0, -0.05])
    one = solve_rod(rod, [0.0, 0.0, -0.05], method="one_pass")
    assert (sol.status, sol.stable, sol.stability_index) == ("converged", True, 0)
    assert (one.status, one.converged) == ("approximate", False)


@pytest.mark.parametrize("n", [10**9, 1])
def test_grids_that_cannot_fit_are_refused(n):
    from flexteleop.mechanics.rod import CurvatureEstimator

    with pytest.raises(ParameterError, match="n_nodes"):
        Rod(0.1, [1.0, 1.0, 1.0], n_nodes=n)
    with pytest.raises(ParameterError, match="n_nodes"):
        CurvatureEstimator(np.linspace(0.0, 0.05, 21), n_nodes=n)


def test_curvature_estimator_rejects_fractional_nodes():
    from flexteleop.mechanics.rod import CurvatureEstimator

    with pytest.raises(ParameterError, match="n_nodes"):
        CurvatureEstimator(np.linspace(0.0, 0.05, 21), n_nodes=30.5)


@pytest.mark.parametrize("length", ["abc", np.nan, 0.0, -1.0, np.inf])
def test_set_precurvature_names_a_bad_length(length):
    solver = RodSolver(_rod(10))
    with pytest.raises(ParameterError, match="length"):
        solver.set_precurvature(np.zeros((10, 3)), length=length)
