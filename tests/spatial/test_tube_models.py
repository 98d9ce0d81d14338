"""The tube-model seams the spatial controllers use: the Protocols of
``mechanics/tubes/model.py`` and the public warm-start API of the loop solver."""

import numpy as np
import pytest

from flexteleop.errors import ParameterError
from flexteleop.mechanics.tubes.model import TubeControllerModel, TubePlantModel
from flexteleop.mechanics.tubes.torsional import TubeRobot

THETA = np.array([0.0, 0.3, 2.8132741228718345, -0.17, -0.12])


@pytest.fixture(scope="module")
def robot() -> TubeRobot:
    return TubeRobot.from_toml("fig5")


def _joints(robot: TubeRobot, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return theta[: robot.n_tubes], robot.tube_translations(theta[robot.n_tubes:])


def test_loop_solver_is_both_tube_models(robot: TubeRobot) -> None:
    solver = robot.solver()
    assert isinstance(solver, TubePlantModel)
    assert isinstance(solver, TubeControllerModel)


def test_tip_accessor_and_solved_at(robot: TubeRobot) -> None:
    solver = robot.solver()
    with pytest.raises(ParameterError):
        _ = solver.tip_position_m
    a, b = _joints(robot, THETA)
    tip = solver.solve(a, b)
    np.testing.assert_array_equal(solver.tip_position_m, tip)
    assert solver.is_solved_at(a, b)
    assert not solver.is_solved_at(a + 1e-3, b)
    solver.solve(a, b, np.array([0.0, 0.01, 0.0]))
    assert not solver.is_solved_at(a, b)          # loaded: not FK(θ, 0)
    assert solver.tube_angles_rad.shape == (robot.n_tubes,)


def test_snapshot_restore_returns_to_the_same_equilibrium(robot: TubeRobot) -> None:
    """A restored state warm-starts to the equilibrium of a cold solve at the same joints
    (the cold solve of a fresh solver is the independent reference)."""
    a, b = _joints(robot, THETA)
    ref = robot.solver().solve(a, b)
    solver = robot.solver()
    solver.solve(a, b)
    snap = solver.snapshot()
    a2, b2 = _joints(robot, THETA + np.array([0.2, -0.1, 0.1, 0.01, 0.01]))
    far = solver.solve(a2, b2)
    assert np.linalg.norm(far - ref) > 1e-4
    solver.restore(snap)
    assert not solver.is_solved_at(a, b)          # moved since the last solve
    np.testing.assert_allclose(solver.solve(a, b), ref, atol=1e-10)
    other = robot.solver()
    other.restore(snap)                           # another solver of the same robot
    np.testing.assert_allclose(other.solve(a, b), ref, atol=1e-10)


def test_restore_refuses_another_robots_snapshot(robot: TubeRobot) -> None:
    from flexteleop.mechanics.tubes.torsional import PrecurvedSection, Tube

    tubes = tuple(Tube(outer_radius_m=ro, inner_radius_m=ri, length_m=0.16,
                       youngs_modulus_Pa=50e9, poisson_ratio=0.3,
                       sections=(PrecurvedSection(0.06, (0.0, 10.0)),))
                  for ro, ri in ((0.0005, 0.0004), (0.0006, 0.0005)))
    pair = TubeRobot(tubes, translation_groups=((0, 1),), max_step_m=1e-3)
    s2 = pair.solver()
    s2.solve([0.0, 0.0], [-0.1, -0.1])
    with pytest.raises(ParameterError, match="snap"):
        robot.solver().restore(s2.snapshot())
