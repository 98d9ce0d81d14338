"""The CTR controllers in closed loop: convergence, contact forces, isolation, bad input."""

import numpy as np
import pytest

from flexteleop.ctr import (
    BackboneShapeSensor,
    ConventionalCtrController,
    CtrGains,
    CtrSlave,
    MasterReading,
    PlaneTissue,
    PositionExchangeCtrController,
    PositionSourceMaster,
    ShapeReading,
    kinematic_tip,
    simulate_ctr_teleop,
    steady_state,
    step_trajectory,
)
from flexteleop.errors import ConvergenceError, ParameterError, SensorError
from flexteleop.mechanics.tubes.pair import backbone
from flexteleop.spatial.controllers import position_exchange as controller_module


def _run(pair, j0, target, duration, *, env=None, sensor=None, ctrl=None):
    slave = CtrSlave(pair, j0, environment=env, n_nodes=21)
    q0 = slave.state().tip
    master = PositionSourceMaster(step_trajectory(q0, target, 0.0))
    ctrl = ctrl or PositionExchangeCtrController(pair, n_model_nodes=21)
    sensor = sensor or BackboneShapeSensor(11)
    return simulate_ctr_teleop(slave, sensor, master, ctrl, duration), ctrl


@pytest.mark.parametrize("offset_mm", [(0.0, 3.0, 0.0), (-2.0, 0.0, 1.0), (1.5, -1.5, 1.0)])
def test_free_space_tip_converges_to_master(pair, joints0, offset_mm):
    q0 = kinematic_tip(pair, joints0)
    target = q0 + np.array(offset_mm) * 1e-3
    res, ctrl = _run(pair, joints0, target, 0.8)
    assert res.tip_error_m[-1] < 2e-5  # 0.02 mm
    # independent check: the unloaded kinematics of the final joints reach the master
    np.testing.assert_allclose(kinematic_tip(pair, res.joints_rad_m[-1]), target, atol=2e-5)
    assert ctrl.counters.saturated == 0
    assert np.all(np.isfinite(res.master_force_N))
    np.testing.assert_allclose(res.master_force_N[-1], 0.0, atol=8 * 2e-5 * 10)


def test_time_simulation_converges_to_the_steady_state_solver(pair, joints0):
    # Two independent routes to the contact rest state: time stepping and root finding.
    q0 = kinematic_tip(pair, joints0)
    env = PlaneTissue(q0 + [0, 0, 0.001], [0, 0, -1], 30.0)
    target = q0 + [0, 0, 0.002]
    res, ctrl = _run(pair, joints0, target, 1.2, env=env)
    ss = steady_state(pair, PositionExchangeCtrController(pair, n_model_nodes=21), env, target,
                      joints0, n_nodes=21, n_stations=11)
    np.testing.assert_allclose(res.tip_force_N[-1], ss.tip_force_N, rtol=2e-3, atol=1e-6)
    np.testing.assert_allclose(res.master_force_N[-1], ss.master_force_N, rtol=2e-3, atol=1e-6)
    assert ss.tip_force_N[2] < 0.0  # the tissue pushes the tip back


def test_contact_force_matches_master_force_to_first_order(pair, joints0):
    # Documented scale: with ideal joints fs -> fe as the load -> 0 (the paper's "fs
    # converges to fe"); the error grows with the load (loaded shape reused as rest shape).
    q0 = kinematic_tip(pair, joints0)
    env = PlaneTissue(q0 + [0, 0, 0.001], [0, 0, -1], 20.0)
    ctrl = PositionExchangeCtrController(pair, n_model_nodes=21)
    errs = []
    for depth in (0.1e-3, 0.4e-3, 1.6e-3):
        ss = steady_state(pair, ctrl, env, q0 + [0, 0, 0.001 + depth], joints0, n_nodes=21,
                          n_stations=11, joint_load=False)
        errs.append(abs(ss.master_force_N[2] / ss.tip_force_N[2] - 1.0))
        # fs is along the tissue force (the master feels the push-back)
        assert ss.master_force_N[2] < 0.0
    assert errs[0] < 0.03
    assert errs[0] < errs[1] < errs[2]
    # and the ratio extrapolates linearly to 1 at zero load
    assert errs[0] == pytest.approx(errs[1] / 4, rel=0.35)


def test_conventional_controller_transmits_the_tip_force(pair, joints0):
    q0 = kinematic_tip(pair, joints0)
    env = PlaneTissue(q0 + [0, 0, 0.001], [0, 0, -1], 20.0)
    ss = steady_state(pair, ConventionalCtrController(pair), env, q0 + [0, 0, 0.003], joints0,
                      n_nodes=21, n_stations=11)
    np.testing.assert_allclose(ss.master_force_N, ss.tip_force_N, rtol=0.01, atol=1e-4)


def _reading_from_kinematics(pair, joints, n=11, t=0.0):
    bb = backbone(pair, joints, n_nodes=n)
    return ShapeReading(t, bb.s, bb.positions, bb.rotations, np.asarray(joints, dtype=float))


def test_controller_needs_only_gains_model_and_readings(pair, joints0):
    # No plant exists here: the controller is built from gains + tube model, fed readings.
    ctrl = PositionExchangeCtrController(pair, CtrGains(kc1=5.0), n_model_nodes=21)
    reading = _reading_from_kinematics(pair, joints0)
    p = reading.tip + [0, 0, 0.001]
    ctrl.reset(reading, MasterReading(0.0, p))
    cmd = ctrl.step(reading, MasterReading(0.0, p))
    np.testing.assert_allclose(cmd.master_force, [0, 0, -5.0 * 0.001])
    # qd moves towards p (Fig. 10) and the joint target reaches qd (closed-form IK)
    assert cmd.q_desired[2] > reading.tip[2]
    np.testing.assert_allclose(kinematic_tip(pair, cmd.joints.theta_d), cmd.q_desired, atol=1e-12)


def test_controller_output_depends_only_on_the_reading(pair, joints0):
    slave = CtrSlave(pair, joints0, n_nodes=21)
    sensor = BackboneShapeSensor(11)
    r_plant = sensor.read(slave)
    r_kin = _reading_from_kinematics(pair, joints0)
    p = MasterReading(0.0, r_plant.tip + [0.001, 0, 0.001])
    out = []
    for reading in (r_plant, r_kin):
        ctrl = PositionExchangeCtrController(pair, n_model_nodes=21)
        ctrl.reset(reading, p)
        out.append(ctrl.step(reading, p))
    np.testing.assert_allclose(out[0].joints.theta_d, out[1].joints.theta_d, atol=1e-9)


def test_unreachable_master_target_is_saturated_and_flagged(pair, joints0):
    target = np.array([0.0, 0.0, 0.2])  # beyond length_max = 0.1 m
    res, ctrl = _run(pair, joints0, target, 0.03,
                     ctrl=ConventionalCtrController(pair))
    assert res.saturated.all() and ctrl.counters.saturated == len(res.t_s)
    assert np.all(np.isfinite(res.joints_rad_m)) and np.all(np.isfinite(res.master_force_N))
    res2, ctrl2 = _run(pair, joints0, target, 0.05)
    assert np.all(np.isfinite(res2.joints_rad_m))
    assert res2.joints_rad_m[:, 2].max() <= pair.limits.length_max + 1e-12


class _NaNSensor(BackboneShapeSensor):
    def read(self, slave):
        r = super().read(slave)
        if slave.time > 0.0025:
            pos = r.positions.copy()
            pos[3, 1] = np.nan
            return ShapeReading(r.t, r.s, pos, r.rotations, r.joints)
        return r


def test_nan_from_the_shape_sensor_raises_sensor_error(pair, joints0):
    q0 = kinematic_tip(pair, joints0)
    with pytest.raises(SensorError, match=r"t = 0\.003"):
        _run(pair, joints0, q0 + [0, 0, 0.001], 0.01, sensor=_NaNSensor(11))


def test_too_few_stations_raise_sensor_error(pair, joints0):
    q0 = kinematic_tip(pair, joints0)
    with pytest.raises(SensorError, match="stations"):
        _run(pair, joints0, q0, 0.01, sensor=BackboneShapeSensor(3))


def test_rod_failure_holds_then_raises_convergence_error(pair, joints0, monkeypatch):
    class Failing:
        def __init__(self, *a, **k):
            pass

        def tip_position(self, *a, **k):
            raise ConvergenceError("forced failure")

    ctrl = PositionExchangeCtrController(pair, n_model_nodes=21, max_consecutive_rod_failures=3)
    reading = _reading_from_kinematics(pair, joints0)
    p = MasterReading(0.0, reading.tip + [0, 0, 0.001])
    ctrl.reset(reading, p)
    monkeypatch.setattr(controller_module, "RodSolver", Failing)
    for _ in range(2):
        cmd = ctrl.step(reading, p)
        assert cmd.rod_failed
        np.testing.assert_allclose(cmd.joints.theta_d, joints0)  # previous target held
    with pytest.raises(ConvergenceError, match="3 ticks in a row"):
        ctrl.step(reading, p)


def test_compressive_model_force_is_clipped_and_flagged(pair, joints0):
    ctrl = PositionExchangeCtrController(pair, n_model_nodes=21, max_model_force=0.01)
    reading = _reading_from_kinematics(pair, joints0)
    p = MasterReading(0.0, reading.tip - [0, 0, 0.01])  # pulls the model tip backwards
    ctrl.reset(reading, p)
    cmd = ctrl.step(reading, p)
    assert cmd.model_force_clipped and ctrl.counters.model_force_clipped == 1
    assert np.all(np.isfinite(cmd.joints.theta_d))


def test_bad_gains_raise_parameter_error():
    with pytest.raises(ParameterError, match="kc1"):
        CtrGains(kc1=-1.0)
    with pytest.raises(ParameterError, match="kc3"):
        CtrGains(kc3=(1.0, np.nan, 1.0))


@pytest.mark.parametrize("with_frames", [True, False])
def test_cached_curvature_estimate_equals_the_direct_estimate(pair, joints0, with_frames):
    from flexteleop.mechanics.rod import estimate_curvature

    slave = CtrSlave(pair, joints0 + [0.1, 0.3, 0.0], n_nodes=41)
    r = BackboneShapeSensor(21, position_noise=1e-5, rotation_noise=1e-3,
                            measure_rotations=with_frames, seed=1).read(slave)
    ctrl = PositionExchangeCtrController(pair)
    s1, u1 = ctrl._curvature(r, r.s[-1])
    direct = estimate_curvature(r.positions, r.rotations, s=r.s)
    np.testing.assert_allclose(u1, direct.curvature, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(s1, direct.s - direct.s[0], atol=1e-15)


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"snapshot_times_s": [float("nan")]}, "snapshot_times_s"),
    ({"divergence_bound": float("nan")}, "divergence_bound"),
    ({"divergence_bound": -1.0}, "divergence_bound"),
])
def test_simulate_refuses_bad_snapshot_times_and_bounds(pair, joints0, kwargs, name):
    slave = CtrSlave(pair, joints0, n_nodes=21)
    master = PositionSourceMaster(slave.state().tip)
    ctrl = PositionExchangeCtrController(pair, n_model_nodes=21)
    with pytest.raises(ParameterError, match=name):
        simulate_ctr_teleop(slave, BackboneShapeSensor(11), master, ctrl, 0.002, **kwargs)
