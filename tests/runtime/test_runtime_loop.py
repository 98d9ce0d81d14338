"""The one fixed-rate loop on a simulated clock: the call order, and both systems.

* the loop's contract with a recording fake system (order of calls, n - 1 advances,
  progress, early stop, timing arrays);
* the wall clock's pacing logic with a fake monotonic clock (no catch-up burst);
* the 1-DOF digital controllers tick by tick against the fast matrix path of
  ``simulate_1dof`` (same model; the difference is rounding only);
* the CTR teleoperator through a slave that implements nothing but the ``Slave``
  Protocol gives the same run as the concrete ``CtrSlave``.
"""

import gc
import math
from pathlib import Path

import numpy as np
import pytest

from flexteleop.core.interfaces import MasterReading
from flexteleop.ctr import simulate_ctr_teleop
from flexteleop.errors import ParameterError
from flexteleop.onedof import (
    Constant,
    KelvinVoigt,
    LinearSpring,
    Ramp,
    Sinusoid,
    TeleoperatorParams,
    simulate_1dof,
)
from flexteleop.onedof.spec import LoopSpec
from flexteleop.onedof.tick import simulate_1dof_loop
from flexteleop.runtime import SimulatedClock, WallClock, run_loop
from flexteleop.runtime import clock as clock_module
from flexteleop.scenarios import load_scenario
from flexteleop.spatial.interfaces import Slave


class _Cmd:
    def __init__(self, k):
        self.master_force = np.array([float(k), 0.0, 0.0])
        self.slave_command = k


class _Fake:
    """Master, sensor, plant and controller in one, logging every call."""

    def __init__(self):
        self.log = []
        self.k = 0

    def read(self, plant=None):
        self.log.append("sensor" if plant is not None else "master")
        return MasterReading(0.0, np.zeros(3)) if plant is None else self.k

    def reset(self, reading, master):
        self.log.append("reset")

    def step(self, reading, master):
        self.log.append("step")
        return _Cmd(reading)

    def advance(self, command, dt):
        if isinstance(command, np.ndarray):
            self.log.append("master_advance")
        else:
            self.log.append("plant_advance")
            self.k += 1


def test_loop_order_advances_and_timing_arrays():
    fake = _Fake()
    seen = []
    res = run_loop(master=fake, sensor=fake, plant=fake, controller=fake,
                   clock=SimulatedClock(0.01), n_ticks=4,
                   progress=seen.append, progress_every=2)
    tick = ["sensor", "master", "step", "master_advance", "plant_advance"]
    assert fake.log == ["sensor", "master", "reset", "step", "master_advance",
                        "plant_advance"] + tick * 2 + ["sensor", "master", "step"]
    assert res.ticks == 4 and not res.stopped_early
    np.testing.assert_array_equal(res.t_s, [0.0, 0.01, 0.02, 0.03])
    assert res.timing.lateness_s.shape == (4,) and np.all(res.timing.lateness_s == 0.0)
    assert np.all(res.timing.compute_s >= 0.0) and res.timing.period_s[0] == 0.01
    assert seen == [0.25, 0.75, 1.0]  # progress(fraction)


def test_loop_stops_early_and_rejects_bad_tick_counts():
    fake = _Fake()
    res = run_loop(master=fake, sensor=fake, plant=fake, controller=fake,
                   clock=SimulatedClock(0.001), n_ticks=100, should_stop=lambda: fake.k >= 3)
    assert res.ticks == 3 and res.stopped_early and res.t_s.shape == (3,)
    for bad in (0, -1, 2.5, True, math.nan, math.inf, "5", None):
        with pytest.raises(ParameterError, match="n_ticks"):
            run_loop(master=fake, sensor=fake, plant=fake, controller=fake,
                     clock=SimulatedClock(0.001), n_ticks=bad)


def test_simulated_clock_rejects_bad_period():
    with pytest.raises(ParameterError, match="period_s"):
        SimulatedClock(0.0)


class _FakeTime:
    """Stands in for the ``time`` module: sleep advances the fake clock exactly."""

    def __init__(self):
        self.ns = 1_000_000
        self.sleeps = []

    def perf_counter_ns(self):
        self.ns += 1  # every read costs 1 ns
        return self.ns

    def sleep(self, s):
        self.sleeps.append(s)
        self.ns += round(s * 1e9)


def test_wall_clock_sleeps_then_spins_and_never_bursts(monkeypatch):
    fake = _FakeTime()
    monkeypatch.setattr(clock_module, "time", fake)
    clk = WallClock(1e-3, spin_s=1e-4)
    clk.start()
    t0 = fake.ns
    assert clk.wait_tick(1) < 1e-6           # slept to within spin_s, then spun
    assert fake.sleeps and fake.sleeps[-1] == pytest.approx(0.9e-3, abs=1e-8)
    assert t0 + 1_000_000 <= fake.ns < t0 + 1_000_100
    fake.ns = t0 + 4_500_000                 # tick 2 starts 2.5 periods late
    assert clk.wait_tick(2) == pytest.approx(2.5e-3, abs=1e-8)
    assert clk.reanchors == 1
    before = fake.ns
    clk.wait_tick(3)                         # one full period later, not at once
    assert fake.ns - before >= 1_000_000 - 10
    assert clk.realtime and clk.now() > 0.0


def test_wall_clock_loop_disables_gc_and_restores_it():
    states = []

    class _GcProbe(_Fake):
        def step(self, reading, master):
            states.append(gc.isenabled())
            return super().step(reading, master)

    fake = _GcProbe()
    assert gc.isenabled()
    run_loop(master=fake, sensor=fake, plant=fake, controller=fake,
             clock=WallClock(1e-4), n_ticks=5)
    assert states == [False] * 5 and gc.isenabled()


def _rel_err(a, b):
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(a)), 1e-300))


# Positions agree to rounding (1e-12 relative is observed). The digital laws take
# backward differences of positions at 1/T and the proposed one re-differentiates fm
# through qd1 = q2 - fm/kl: rounding in the positions reaches fm amplified by about
# kc2/T and fs by a further kc4/(kl T) (about 5e7 and 1.5e4 at 10 kHz with the paper's
# gains), hence the looser bounds for that case (the slave velocity integrates fs).
@pytest.mark.parametrize(
    ("params", "env", "op", "ctrl", "rate", "delay", "tol_x", "tol_f"),
    [
        ("slow", LinearSpring(500.0), Sinusoid(2.0, 0.5), "proposed", 1000.0, 0.002, 1e-10, 1e-9),
        ("slow", LinearSpring(500.0), Constant(1.0), "conventional", 1000.0, 0.0, 1e-10, 1e-9),
        ("paper", LinearSpring(500.0), Sinusoid(2.0, 0.5), "proposed", 10000.0, 0.0003,
         1e-7, 1e-5),
    ],
)
def test_onedof_loop_agrees_with_fast_simulator(params, env, op, ctrl, rate, delay, tol_x,
                                                 tol_f):
    p = (TeleoperatorParams.paper() if params == "paper"
         else load_scenario("teleop_1khz").params)
    spec = LoopSpec.from_options(p, controller=ctrl, rate_hz=rate, delay_s=delay,
                                 environment=env)
    fast = simulate_1dof(spec, op, duration_s=1.0)
    loop = simulate_1dof_loop(spec, op, duration_s=1.0)
    a, b = fast.to_columns(), loop.to_columns()
    np.testing.assert_array_equal(a["t_s"], b["t_s"])
    np.testing.assert_array_equal(a["fh_N"], b["fh_N"])
    for col in ("p_m", "q1_m", "q2_m"):
        assert _rel_err(a[col], b[col]) < 1e-10, col
    for col in ("v_m_s", "v1_m_s", "v2_m_s", "fe_N"):
        assert _rel_err(a[col], b[col]) < tol_x, col
    for col in ("fm_N", "fs_N"):
        assert _rel_err(a[col], b[col]) < tol_f, col
    assert np.ptp(b["q2_m"]) > 1e-4  # the tip moved: not a trivial agreement


def test_onedof_loop_contact_switching_agrees():
    # unilateral tissue: the switching periods go through the same event-located solver
    p = TeleoperatorParams.paper()
    env = KelvinVoigt(500.0, 5.0, surface=0.001, unilateral=True)
    spec = LoopSpec.from_options(p, rate_hz=10000.0, environment=env)
    fast = simulate_1dof(spec, Ramp(0.5, 2.0), duration_s=1.0)
    loop = simulate_1dof_loop(spec, Ramp(0.5, 2.0), duration_s=1.0)
    assert fast.n_switch_intervals == loop.n_switch_intervals >= 1
    for col in ("p_m", "q1_m", "q2_m", "fe_N"):
        assert _rel_err(getattr(fast, col), getattr(loop, col)) < 1e-6, col


class _ProtocolOnlySlave:
    """A slave with the Slave Protocol's four members and nothing else."""

    def __init__(self, inner):
        self._inner = inner

    @property
    def time(self):
        return self._inner.time

    def backbone(self):
        return self._inner.backbone()

    def joint_positions(self):
        return self._inner.joint_positions()

    def advance(self, command, dt):
        self._inner.advance(command, dt)


def test_ctr_runs_through_the_protocol_seam():
    sc = load_scenario(Path(__file__).parents[1] / "data" / "ctr_short.toml")
    ref_setup = sc.build()
    ref = simulate_ctr_teleop(*ref_setup, sc.duration_s, snapshot_times_s=sc.snapshot_times_s)
    s = sc.build()
    bare = _ProtocolOnlySlave(s.slave)
    assert isinstance(bare, Slave) and not hasattr(bare, "state")
    res = simulate_ctr_teleop(bare, s.sensor, s.master, s.controller, sc.duration_s,
                              snapshot_times_s=sc.snapshot_times_s)
    for name in ("t_s", "master_position_m", "tip_position_m", "measured_tip_m", "joints_rad_m",
                 "theta_d_rad_m", "q_desired_m", "master_force_N", "snapshots_m"):
        np.testing.assert_array_equal(getattr(res, name), getattr(ref, name), err_msg=name)
    assert np.all(res.tip_force_N == 0.0) and np.any(ref.tip_force_N != 0.0)  # no ground truth
    assert res.t_s.shape == (11,) and np.ptp(res.tip_position_m[:, 2]) > 0.0


def test_teleop_1khz_scenario_is_stable_at_1khz_with_a_network_delay():
    # the numbers quoted in src/flexteleop/scenarios/teleop_1khz.toml
    sc = load_scenario("teleop_1khz")
    rho = [simulate_1dof(LoopSpec.from_options(sc.params, rate_hz=1000.0, delay_s=d,
                                               environment=sc.environment),
                         sc.operator, duration_s=0.01).spectral_radius for d in (0.0, 0.002)]
    assert rho[0] == pytest.approx(0.991, abs=5e-4) and rho[1] == pytest.approx(0.993, abs=5e-4)
    paper = simulate_1dof(LoopSpec.from_options(TeleoperatorParams.paper(), rate_hz=5000.0,
                                                environment=sc.environment),
                          sc.operator, duration_s=0.01)
    assert paper.spectral_radius > 1.0  # the paper's gains: unstable below ~5.3 kHz


def test_wall_clock_pins_the_cpu_where_allowed_and_restores_it():
    import os

    if not hasattr(os, "sched_getaffinity"):
        pytest.skip("no CPU affinity on this OS")
    before = os.sched_getaffinity(0)
    cpu = min(before)
    clk = WallClock(1e-3, cpu=cpu)
    try:
        clk.start()
        if clk.os_settings["affinity"].startswith("cpu"):
            assert os.sched_getaffinity(0) == {cpu}
        else:  # refused: recorded, not raised
            assert clk.os_settings["affinity"].startswith("refused")
    finally:
        clk.stop()
    assert os.sched_getaffinity(0) == before


def test_ctr_controller_sees_one_clock():
    sc = load_scenario(Path(__file__).parents[1] / "data" / "ctr_short.toml")
    s = sc.build()
    seen = []

    class Spy:
        rate_hz = s.controller.rate_hz

        def reset(self, reading, master):
            s.controller.reset(reading, master)

        def step(self, reading, master):
            seen.append((reading.t, master.t))
            return s.controller.step(reading, master)

    simulate_ctr_teleop(s.slave, s.sensor, s.master, Spy(), sc.duration_s)
    t = np.arange(len(seen)) / sc.rate_hz
    np.testing.assert_allclose(np.array(seen), np.c_[t, t], rtol=0, atol=1e-15)


def test_wall_clock_rejects_a_non_finite_spin():
    for bad in (-1e-4, math.nan, math.inf):
        with pytest.raises(ParameterError, match="spin_s"):
            WallClock(1e-3, spin_s=bad)


def test_the_old_import_path_of_the_1dof_loop_parts_still_works():
    # runtime/onedof.py moved to onedof/tick.py; the old path re-exports it for a release
    import flexteleop.onedof.tick as new
    import flexteleop.runtime.onedof as old

    for name in new.__all__:
        assert getattr(old, name) is getattr(new, name)
    assert set(new.__all__) <= set(dir(old))
