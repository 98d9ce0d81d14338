"""IK/FK consistency of the ctr5 controller's DLS under load, and its limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexteleop.ctr5.controllers import Ctr5PositionExchange
from flexteleop.mechanics.tubes.pair import forward_kinematics, tip_jacobian
from flexteleop.mechanics.tubes.torsional import TubeRobot


@pytest.fixture(scope="module")
def fig5() -> TubeRobot:
    return TubeRobot.from_toml("fig5")


@pytest.fixture(scope="module")
def pair_rigid() -> TubeRobot:
    return TubeRobot.from_toml(Path(__file__).with_name("pair_rigid.toml"))


#: The ctr5 scenario's start (fig5 joints: α1, α2, α3 rad, β1, β23 m).
THETA0 = np.array([0.0, 0.3, 2.8132741228718345, -0.17, -0.12])


@pytest.mark.parametrize("force", [(0.0, 0.0, 0.0), (0.02, -0.03, 0.01)])
def test_ctr5_ik_fk_consistent_under_load(fig5, force):  # type: ignore[no-untyped-def]
    ctrl = Ctr5PositionExchange(fig5, max_step=0.2)
    n = fig5.n_tubes
    start = fig5.solve(THETA0[:n], fig5.tube_translations(THETA0[n:]), force).tip_position_m
    target = start + np.array([2e-3, 1.5e-3, -3e-3])
    th, tip, reached = ctrl.solve_ik(target, THETA0, force, tol=1e-8)
    assert reached
    # independent check: a cold solve of the torsional model at the IK joints, same load
    cold = fig5.solve(th[:n], fig5.tube_translations(th[n:]), force)
    assert cold.converged and cold.stable
    np.testing.assert_allclose(cold.tip_position_m, target, rtol=0, atol=1e-7)
    fig5.check_joints(th[:n], fig5.tube_translations(th[n:]))


def test_ctr5_rigid_pair_matches_pair_kinematics(pair_rigid):  # type: ignore[no-untyped-def]
    """The torsion-rigid two-tube file reproduces eqs. (12)-(13) of the tube pair
    (closed form, flexteleop.mechanics.tubes.pair): tip and Jacobian."""
    from flexteleop.scenarios import load_scenario

    pair = load_scenario("fig11").pair
    for th1, th2, ell in ((1.047, -1.047, 0.0427), (0.3, 1.2, 0.08), (-2.0, 0.5, 0.03)):
        sol = pair_rigid.solve([th1, th2], [ell - 0.1, ell - 0.1])
        fk = forward_kinematics(pair, [th1, th2, ell]).position
        np.testing.assert_allclose(sol.tip_position_m, fk, rtol=0, atol=1e-7)
        np.testing.assert_allclose(sol.joint_jacobian[:3], tip_jacobian(pair, [th1, th2, ell]),
                                   rtol=0, atol=1e-5)
