"""The ctr5 controllers are built from the robot model and the sensor readings alone."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from flexteleop.core.interfaces import MasterReading
from flexteleop.ctr5.controllers import Ctr5Conventional, Ctr5PositionExchange
from flexteleop.ctr5.plant import Ctr5Slave
from flexteleop.ctr5.sensor import TubeShapeSensor
from flexteleop.errors import ParameterError, SensorError
from flexteleop.mechanics.tubes.torsional import TubeRobot
from flexteleop.spatial.interfaces import ShapeReading, SlaveBackbone


@pytest.fixture(scope="module")
def fig5() -> TubeRobot:
    return TubeRobot.from_toml("fig5")


#: The ctr5 scenario's start (fig5 joints: α1, α2, α3 rad, β1, β23 m).
THETA0 = np.array([0.0, 0.3, 2.8132741228718345, -0.17, -0.12])


class _RecordedSlave:
    """Only what a sensor can read: a backbone and encoders (no forces, no model)."""

    def __init__(self, bb: SlaveBackbone, joints: np.ndarray) -> None:
        self._bb, self._j, self.time = bb, joints, 0.0

    def backbone(self) -> SlaveBackbone:
        return self._bb

    def joint_positions(self) -> np.ndarray:
        return self._j.copy()

    def advance(self, command: object, dt: float) -> None:  # pragma: no cover
        raise AssertionError("the controller must not drive the plant")


def test_ctr5_controller_from_sensor_alone(fig5):  # type: ignore[no-untyped-def]
    # the controller's constructor takes no plant, and step() only readings
    params = inspect.signature(Ctr5PositionExchange.__init__).parameters
    assert "slave" not in params and "plant" not in params
    plant = Ctr5Slave(fig5, THETA0)
    rec = _RecordedSlave(plant.backbone(), plant.joint_positions())
    sensor = TubeShapeSensor(7, position_noise=1e-6, encoder_noise=1e-5, seed=3)
    reading = sensor.read(rec)
    p = reading.tip + np.array([1e-3, 0.0, 0.0])
    for cls in (Ctr5PositionExchange, Ctr5Conventional):
        ctrl = cls(fig5)
        ctrl.reset(reading, MasterReading(0.0, p))
        cmd = ctrl.step(reading, MasterReading(0.0, p))
        assert cmd.joints.theta_d.shape == (5,)
        assert np.all(np.isfinite(cmd.joints.theta_d)) and np.all(np.isfinite(cmd.master_force))
        # the master is pulled towards the tip: fs . (p - q) < 0
        assert float(np.dot(cmd.master_force, p - reading.tip)) < 0.0
    # a hand-made reading (no plant at all) gives the same command as the sensor's
    hand = ShapeReading(reading.t, reading.s.copy(), reading.positions.copy(), None,
                        reading.joints.copy())
    a, b = Ctr5PositionExchange(fig5), Ctr5PositionExchange(fig5)
    ca = a.step(reading, MasterReading(0.0, p))
    cb = b.step(hand, MasterReading(0.0, p))
    np.testing.assert_allclose(ca.joints.theta_d, cb.joints.theta_d, rtol=0, atol=1e-12)


def test_ctr5_controller_rejects_bad_readings(fig5):  # type: ignore[no-untyped-def]
    plant = Ctr5Slave(fig5, THETA0)
    r = TubeShapeSensor(5).read(plant)
    ctrl = Ctr5PositionExchange(fig5)
    m = MasterReading(0.0, r.tip.copy())
    pos = r.positions.copy()
    pos[2, 1] = np.nan
    with pytest.raises(SensorError, match="NaN"):
        ctrl.step(ShapeReading(0.0, r.s, pos, None, r.joints), m)
    with pytest.raises(SensorError, match="5 finite"):
        ctrl.step(ShapeReading(0.0, r.s, r.positions, None, r.joints[:3]), m)
    with pytest.raises(ParameterError, match="kc3"):
        from flexteleop.ctr5.controllers import Ctr5Gains

        Ctr5PositionExchange(fig5, Ctr5Gains(kc3=(1.0, 1.0, 1.0), kc4=(1.0, 1.0, 1.0)))


def test_ctr5_unreachable_target_is_limited_and_flagged(fig5):  # type: ignore[no-untyped-def]
    plant = Ctr5Slave(fig5, THETA0)
    r = TubeShapeSensor(5).read(plant)
    ctrl = Ctr5PositionExchange(fig5)
    far = r.tip + np.array([0.0, 0.0, 0.5])   # 0.5 m ahead: beyond the tubes' length
    cmd = ctrl.step(r, MasterReading(0.0, far))
    assert cmd.saturated
    assert cmd.model_force_clipped
    # the target sent is the predicted tip of the limited step, not the raw one
    assert float(np.linalg.norm(cmd.q_desired - r.tip)) < 0.05
    beta = fig5.tube_translations(cmd.joints.theta_d[3:])
    fig5.check_joints(cmd.joints.theta_d[:3], beta)   # inside the joint limits


def test_ctr5_unstable_target_is_limited_and_flagged(monkeypatch) -> None:
    """A target whose model equilibrium is unstable is never sent: the step is halved
    until the model is stable, else the joints are held, and the tick is flagged.

    The torsional solver now returns the stable branch wherever one exists (it searches
    for it when Newton lands on an unstable one), so a real supercritical pair near
    Δα = π no longer gives an unstable target here; the verdict is injected instead, as
    "unstable everywhere except at the measured joints".
    """
    from flexteleop.ctr5.controllers import Ctr5Gains
    from flexteleop.mechanics.tubes.torsional import PrecurvedSection, Tube, TubeRobot

    lc, ls, kappa = 0.06, 0.1, 16.5
    tubes = tuple(Tube(outer_radius_m=ro, inner_radius_m=ri, length_m=lc + ls,
                       youngs_modulus_Pa=50e9, poisson_ratio=0.3,
                       sections=(PrecurvedSection(lc, (0.0, kappa)),))
                  for ro, ri in ((0.0005, 0.0004), (0.0006, 0.0005)))
    robot = TubeRobot(tubes, translation_groups=((0, 1),), max_step_m=1e-3)
    theta = np.array([0.0, 3.0, -ls])
    sol = robot.solve(theta[:2], [-ls, -ls])
    s = np.linspace(0.0, float(sol.s[-1]), 6)
    pos = np.stack([np.interp(s, sol.s, sol.positions[:, k]) for k in range(3)], axis=1)
    reading = ShapeReading(0.0, s, pos, None, theta)
    ctrl = Ctr5PositionExchange(robot, Ctr5Gains(kc3=(1e3, 1e3, 1e6), kc4=(5.0, 5.0, 5e3)),
                                stability_every=1)
    monkeypatch.setattr(ctrl._check, "stability", lambda: (False, -0.5))
    m = MasterReading(0.0, pos[-1] + np.array([0.0, 1e-3, 0.0]))
    ctrl.reset(reading, m)
    cmd = ctrl.step(reading, m)
    assert cmd.unstable_limited and ctrl.counters.unstable_limited == 1
    assert cmd.stability_margin <= 0.0
    np.testing.assert_array_equal(cmd.joints.theta_d, theta)   # held, not passed through
