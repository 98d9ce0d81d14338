"""Bad input raises a named error; huge loads are reported, never NaN."""

import numpy as np
import pytest

from flexteleop.errors import ConvergenceError, ParameterError, UnknownNameError
from flexteleop.mechanics.rod import Rod, solve_rod


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(length=0.0, stiffness=[1, 1, 1]), "length"),
        (dict(length=-1.0, stiffness=[1, 1, 1]), "length"),
        (dict(length=np.nan, stiffness=[1, 1, 1]), "length"),
        (dict(length=1.0, stiffness=[1, 0, 1]), "stiffness"),
        (dict(length=1.0, stiffness=[1, 1]), "stiffness"),
        (dict(length=1.0, stiffness=[1, np.inf, 1]), "stiffness"),
        (dict(length=1.0, stiffness=[1, 1, 1], n_nodes=1), "n_nodes"),
        (dict(length=1.0, stiffness=[1, 1, 1], n_nodes=2.5), "n_nodes"),
        (dict(length=1.0, stiffness=[1, 1, 1], precurvature=[0, np.nan, 0]), "precurvature"),
        (dict(length=1.0, stiffness=[1, 1, 1], precurvature=np.zeros((5, 3))), "precurvature"),
        (dict(length=1.0, stiffness=[1, 1, 1], precurvature=lambda s: [np.nan, 0, 0]),
         "precurvature"),
    ],
)
def test_rod_rejects_bad_parameters(kwargs, name):
    with pytest.raises(ParameterError) as exc:
        Rod(**kwargs)
    assert exc.value.name == name


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(tip_force=[0, np.nan, 0]), "tip_force"),
        (dict(tip_force=[0, 1]), "tip_force"),
        (dict(tip_force=[0, 0, 0], tip_moment=[np.inf, 0, 0]), "tip_moment"),
        (dict(tip_force=[0, 0, 0], base_rotation=2 * np.eye(3)), "base_rotation"),
        (dict(tip_force=[0, 0, 0], base_position=[0, 0]), "base_position"),
        (dict(tip_force=[0, 0, 0], distributed_force=np.zeros((7, 3))), "distributed_force"),
        (dict(tip_force=[0, 0, 0], tol=0.0), "tol"),
        (dict(tip_force=[0, 0, 0], force_frame="tip", distributed_force=[1, 0, 0]),
         "force_frame"),
    ],
)
def test_solve_rejects_bad_input(kwargs, name):
    rod = Rod.straight(0.1, [1.0, 1.0, 1.0], n_nodes=10)
    with pytest.raises(ParameterError) as exc:
        solve_rod(rod, **kwargs)
    assert exc.value.name == name


def test_unknown_method_is_named():
    rod = Rod.straight(0.1, [1.0, 1.0, 1.0], n_nodes=10)
    with pytest.raises(UnknownNameError, match="one_pass"):
        solve_rod(rod, [0, 0, 0], method="two-pass")


def test_absurd_load_is_reported_not_nan():
    rod = Rod.straight(0.05, [3e-4, 3e-4, 3e-4], n_nodes=20)
    with pytest.raises(ConvergenceError, match="under-resolved|non-finite|converge"):
        solve_rod(rod, [1e6, 0.0, 0.0])
    sol = solve_rod(rod, [1e6, 0.0, 0.0], raise_on_failure=False)
    assert not sol.converged and sol.message
    for a in (sol.positions, sol.rotations, sol.internal_force, sol.internal_moment):
        assert np.all(np.isfinite(a))


def test_under_resolved_grid_is_reported():
    # the rod wraps ~6 times: 10 elements cannot resolve it
    rod = Rod.straight(1.0, [1.0, 1.0, 1.0], n_nodes=11)
    sol = solve_rod(rod, [0, 0, 0], tip_moment=[40.0, 0, 0], raise_on_failure=False)
    assert not sol.converged and "n_nodes" in sol.message


def test_fast_solver_rejects_non_finite_precurvature_and_length():
    from flexteleop.mechanics.rod import RodSolver

    solver = RodSolver(Rod.straight(0.05, [3e-4, 3e-4, 3e-4], n_nodes=20))
    u = np.zeros((20, 3))
    u[3, 1] = np.inf
    with pytest.raises(ParameterError, match="precurvature"):
        solver.set_precurvature(u)
    with pytest.raises(ParameterError, match="length"):
        solver.set_precurvature(np.zeros((20, 3)), length=-1.0)
