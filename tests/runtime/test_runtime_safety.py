"""Safety of the served loop, on a simulated clock with a scripted master (no sockets).

Each test scripts the datagrams a master sends at given ticks and asserts on the log,
the events and the summary: the state machine with its explicit enable, the watchdog
(FAULT within one tick, zero force, the slave holds), bad datagrams counted by kind,
the limits, a controller exception and an overrun streak.
"""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from flexteleop.errors import ParameterError, SimulationDivergedError
from flexteleop.runtime import SimulatedClock
from flexteleop.runtime.devices.crtk import encode_master_message, encode_state_command
from flexteleop.runtime.safety import OperatingState, OverrunMonitor, SafetyConfig, Supervisor
from flexteleop.runtime.server import serve
from flexteleop.scenarios import load_scenario

H = 1e-3
S = OperatingState


class ScriptedMaster:
    """A transport: each tick the master's pose (while ``talking(k)``) plus scripted extras."""

    def __init__(self, clock, position=lambda t: (0.002, 0.0, 0.0), talking=lambda k: True,
                 extras=None):
        self.clock, self.position, self.talking = clock, position, talking
        self.extras = extras or {}
        self.seq = 0
        self.sent = []

    def poll(self, max_datagrams=64):
        k = round(self.clock.now() / H)
        out = []
        if self.talking(k):
            out.append((encode_master_message(self.seq, k * H, self.position(k * H)), "m"))
            self.seq += 1
        for item in self.extras.get(k, ()):
            if item == "DUP":  # the pose of this tick again
                out.append(out[0])
            elif isinstance(item, str):
                out.append((encode_state_command(self.seq, item), "m"))
                self.seq += 1
            else:
                out.append((item, "m"))
        return out

    def send(self, data, address):
        self.sent.append(json.loads(data))
        return True


def _run(extras=None, talking=lambda k: True, duration=0.3, config=None, scenario=None,
         position=lambda t: (0.002, 0.0, 0.0)):
    sc = scenario or load_scenario("teleop_1khz")
    clock = SimulatedClock(H)
    tr = ScriptedMaster(clock, position, talking, extras)
    run = serve(sc, tr, duration_s=duration, clock=clock, config=config, handle_signals=False)
    return run, tr


def _state(run):
    return run.log["state_1"].astype(int)


def test_starts_disabled_and_needs_an_explicit_enable():
    run, tr = _run(duration=0.1)
    assert np.all(_state(run) == S.DISABLED)
    assert np.all(run.log["fm_x_N"] == 0.0)  # no force while DISABLED
    assert np.allclose(run.log["q_x_m"], 0.0, atol=1e-12)  # the slave holds
    assert run.summary["state"] == "DISABLED" and run.summary["faults"] == []
    # one reply per tick to the sender, with the state
    assert len(tr.sent) == run.loop.ticks
    assert all(r["operating_state"] == "DISABLED" for r in tr.sent)
    assert [r["seq"] for r in tr.sent] == list(range(run.loop.ticks))


def test_state_machine_transitions():
    script = {10: ["enable"], 60: ["pause"], 80: ["resume"], 120: ["disable"],
              130: ["resume"], 140: ["pause"], 150: ["enable"]}
    run, tr = _run(extras=script, duration=0.2)
    st = _state(run)
    assert st[9] == S.DISABLED and st[10] == S.ENABLED and st[59] == S.ENABLED
    assert st[60] == S.PAUSED and st[79] == S.PAUSED and st[80] == S.ENABLED
    assert st[120] == S.DISABLED and st[130] == S.DISABLED  # resume needs PAUSED
    assert st[140] == S.DISABLED and st[150] == S.ENABLED
    kinds = [(e.kind, e.detail.split(" ")[0]) for e in run.events]
    assert ("ignored", "resume") in kinds and ("ignored", "pause") in kinds
    # force to the master only while ENABLED; teleoperation moved the slave then
    fm = run.log["fm_x_N"]
    assert np.all(fm[st != S.ENABLED] == 0.0) and np.any(fm[st == S.ENABLED] != 0.0)
    assert run.log["q_x_m"][59] > 1e-5


def test_enable_is_refused_without_a_fresh_pose():
    run, _ = _run(extras={5: ["enable"]}, talking=lambda k: False, duration=0.05)
    assert np.all(_state(run) == S.DISABLED)
    assert any(e.kind == "refused" for e in run.events)


def test_watchdog_faults_within_one_tick_and_holds():
    cfg = SafetyConfig(watchdog_s=0.03)
    last = 100  # the master's last pose is at tick 100
    run, tr = _run(extras={5: ["enable"], 250: ["disable"], 260: ["resume"]},
                   talking=lambda k: k <= last, duration=1.2, config=cfg)
    st = _state(run)
    t = run.log["t_s"]
    fault_tick = int(np.argmax(st == S.FAULT))
    # the first tick more than 30 ms after the last valid message
    assert t[fault_tick] - t[last] > 0.03 and t[fault_tick - 1] - t[last] <= 0.03 + 1e-12
    assert np.all(st[fault_tick:] == S.FAULT)  # disable/resume do not leave FAULT
    assert np.all(run.log["fm_x_N"][fault_tick:] == 0.0)
    assert run.summary["faults"] == [{"t_s": pytest.approx(t[fault_tick]), "cause": "watchdog"}]
    # the slave holds its position: the actuator is pulled back to where it was at the
    # fault (a PD on its mass, the link force compensated: settled to 1e-3 after 1 s)
    q1 = run.log["q1_m"]
    assert abs(q1[-1] - q1[fault_tick]) < 1e-3 * abs(q1[fault_tick])
    assert np.ptp(q1[-100:]) < 1e-3 * abs(q1[fault_tick])
    assert tr.sent[-1]["operating_state"] == "FAULT"
    assert tr.sent[-1]["servo_cf"]["Force"] == [0.0, 0.0, 0.0]


def test_fault_is_left_only_by_an_explicit_enable():
    run, _ = _run(extras={5: ["enable"], 200: ["enable"]},
                  talking=lambda k: k <= 50 or k >= 190, duration=0.25)
    st = _state(run)
    assert st[100] == S.FAULT and st[199] == S.FAULT and st[200] == S.ENABLED
    # the master kept talking after the enable and nothing else was commanded: every
    # later tick is ENABLED, and the safe stop at the end of the run disables it
    # (docs/devices.md), so the summary's final state is DISABLED, not FAULT
    assert np.all(st[200:] == S.ENABLED)
    assert run.summary["state"] == "DISABLED"
    assert run.events[-1].kind == "state" and run.events[-1].detail.startswith(
        "ENABLED->DISABLED")
    assert [f["cause"] for f in run.summary["faults"]] == ["watchdog"]


def test_bad_messages_are_dropped_and_counted_by_kind():
    good = encode_master_message(0, 0.0, (0.0, 0.0, 0.0))
    bad = {
        20: [b"{nope"], 21: [good.replace(b"0.0", b"NaN", 1)],
        22: [b'{"seq": 999999, "measured_cp": {"Timestamp": 0, "Valid": true, '
             b'"Position": {"Translation": [0, 0]}}}'],
        23: [b'{"seq": 999999, "hello": 1}'], 24: [b"x" * 5000],
        25: [good],                                   # seq 0 again: stale
        26: ["DUP"],
    }
    run, _ = _run(extras={5: ["enable"], **bad}, duration=0.1)
    d = run.summary["messages"]["dropped"]
    assert d == {"malformed": 1, "non_finite": 1, "wrong_size": 1, "unknown_key": 1,
                 "oversized": 1, "stale": 1, "duplicate": 1, "invalid": 0}
    m = run.summary["messages"]
    assert m["received"] == m["accepted"] + sum(d.values())
    assert np.all(_state(run)[5:] == S.ENABLED)  # nothing bad reached the controller


def test_force_limit_saturates_and_counts():
    cfg = SafetyConfig(max_master_force_N=0.5)
    run, _ = _run(extras={5: ["enable"]}, duration=0.2, config=cfg,
                  position=lambda t: (0.01, 0.0, 0.0))  # 10 mm: |fm| up to about 10 N
    fm = run.log["fm_x_N"]
    assert np.max(np.abs(fm)) == pytest.approx(0.5)
    sat = run.log["force_saturated_bool"]
    assert run.summary["saturated"]["force"] == int(sat.sum()) > 0
    at_limit = np.isclose(np.abs(fm), 0.5, rtol=1e-12, atol=0.0)
    assert np.all(sat[at_limit] == 1)  # every tick at the limit is counted


def test_velocity_limit_cuts_the_slave_force():
    cfg = SafetyConfig(max_slave_speed_m_s=0.01)
    run, _ = _run(extras={5: ["enable"]}, duration=0.3, config=cfg,
                  position=lambda t: (0.01, 0.0, 0.0))
    v1 = np.diff(run.log["q1_m"]) / H
    assert run.summary["saturated"]["velocity"] > 0
    assert np.max(np.abs(v1)) < 0.05  # without the limit the actuator goes > 0.1 m/s
    free, _ = _run(extras={5: ["enable"]}, duration=0.3, position=lambda t: (0.01, 0.0, 0.0))
    assert np.max(np.abs(np.diff(free.log["q1_m"]) / H)) > 0.1


class _Exploding:
    def __init__(self, inner, at):
        self.inner, self.at, self.n = inner, at, 0

    def reset(self, reading, master):
        self.n = 0  # counts the steps since the last reset (the enable)
        self.inner.reset(reading, master)

    def step(self, reading, master):
        self.n += 1
        if self.n == self.at:
            raise RuntimeError("boom")
        return self.inner.step(reading, master)


def test_controller_exception_is_a_fault_with_its_cause(monkeypatch):
    import flexteleop.runtime.server as srv

    real = srv.build_system

    def build(*a, **kw):
        system, clock = real(*a, **kw)
        system.controller = _Exploding(system.controller, 30)
        return system, clock

    monkeypatch.setattr(srv, "build_system", build)
    run, _ = _run(extras={5: ["enable"]}, duration=0.1)
    st = _state(run)
    assert st[5 + 29] == S.FAULT and st[5 + 28] == S.ENABLED
    assert run.summary["faults"][0]["cause"] == "controller"
    assert any("boom" in e.detail for e in run.events)
    assert np.all(run.log["fm_x_N"][5 + 29:] == 0.0)


def test_overrun_streak_is_a_fault():
    sup = Supervisor(SafetyConfig(overrun_streak=3))
    mon = OverrunMonitor(sup, 1e-3)
    for k, (late, comp) in enumerate([(0, 2e-3), (0, 0), (5e-4, 6e-4), (0, 2e-3),
                                      (0, 1.5e-3)]):
        mon.after_tick(k, k * 1e-3, late, comp)
    assert sup.state == S.FAULT and sup.faults[0].kind == "overrun"
    assert sup.faults[0].t_s == pytest.approx(4e-3) and mon.misses == 4


def test_ctr_served_on_a_simulated_clock_follows_the_master():
    sc = load_scenario(Path(__file__).parents[1] / "data" / "ctr_short.toml")
    sc = sc.with_duration(0.05)
    tip0 = sc.build().slave.backbone().positions[-1]
    target = tip0 + np.array([0.0, 0.0, 0.004])
    run, _ = _run(extras={2: ["enable"]}, duration=0.05, scenario=sc,
                  position=lambda t: tuple(target))
    st = _state(run)
    assert np.all(st[2:] == S.ENABLED)
    qz = run.log["q_z_m"]
    assert qz[-1] > tip0[2] + 1e-4  # the tip moved towards the master
    assert run.log["fe_z_N"].shape == qz.shape


class _Failing:
    def __init__(self, inner, at):
        self.inner, self.at, self.n = inner, at, 0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def advance(self, command, dt):
        self.n += 1
        if self.n == self.at:
            raise SimulationDivergedError("slave blew up", self.n * dt)
        self.inner.advance(command, dt)


def test_plant_failure_is_a_fault_and_a_safe_stop(monkeypatch):
    import flexteleop.runtime.server as srv

    real = srv.build_system

    def build(*a, **kw):
        system, clock = real(*a, **kw)
        system.plant = _Failing(system.plant, 40)
        return system, clock

    monkeypatch.setattr(srv, "build_system", build)
    run, tr = _run(extras={5: ["enable"]}, duration=1.0)
    assert run.stop_reason == "plant"
    assert run.summary["faults"][0]["cause"] == "plant"
    assert any("slave blew up" in e.detail for e in run.events)
    assert run.loop.ticks == 40 and run.log["t_s"].size == 40  # stopped at that tick
    assert tr.sent[-1]["operating_state"] == "FAULT"
    assert tr.sent[-1]["servo_cf"]["Force"] == [0.0, 0.0, 0.0]


def test_limits_contain_an_unstable_controller():
    # the paper's gains at 1 kHz are unstable (spectral radius > 1): the limits keep the
    # served slave bounded (a bang-bang within +-100 N) instead of letting it diverge
    sc = load_scenario("palpation")
    clock = SimulatedClock(H)
    tr = ScriptedMaster(clock, lambda t: (0.002, 0.0, 0.0), lambda k: True, {5: ["enable"]})
    run = serve(sc, tr, duration_s=0.5, rate_hz=1000.0, clock=clock, handle_signals=False)
    cfg = SafetyConfig()
    assert np.max(np.abs(run.log["fs_N"])) == pytest.approx(cfg.max_slave_force_N)
    assert np.max(np.abs(run.log["fm_x_N"])) <= cfg.max_master_force_N * (1 + 1e-12)
    assert run.summary["saturated"]["force"] > 0.5 * run.loop.ticks
    assert np.max(np.abs(run.log["q1_m"])) < 0.05


class _FailingSensor:
    def __init__(self, inner, at):
        self.inner, self.at, self.n = inner, at, 0

    def read(self, plant):
        self.n += 1
        if self.n == self.at:
            from flexteleop.errors import SensorError

            raise SensorError("fibre broke")
        return self.inner.read(plant)


def test_sensor_failure_is_a_fault_and_a_safe_stop(monkeypatch):
    import flexteleop.runtime.server as srv

    real = srv.build_system

    def build(*a, **kw):
        system, clock = real(*a, **kw)
        system.sensor = _FailingSensor(system.sensor, 31)  # the warm-up read is the 1st
        return system, clock

    monkeypatch.setattr(srv, "build_system", build)
    run, tr = _run(extras={5: ["enable"]}, duration=1.0)
    assert run.stop_reason == "sensor" and run.summary["faults"][0]["cause"] == "sensor"
    assert run.loop.ticks == 30 and tr.sent[-1]["operating_state"] == "FAULT"


@pytest.mark.parametrize(("kw", "name"), [
    ({"overrun_streak": 0}, "overrun_streak"),
    ({"overrun_streak": 2.5}, "overrun_streak"),
    ({"overrun_streak": math.nan}, "overrun_streak"),
    ({"overrun_streak": "3"}, "overrun_streak"),
    ({"max_joint_speed": 5.0}, "max_joint_speed"),
    ({"max_joint_speed": (1.0, 2.0)}, "max_joint_speed"),
    ({"max_joint_speed": (1.0, 2.0, "a")}, "max_joint_speed"),
    ({"max_joint_speed": (1.0, 2.0, math.nan)}, "max_joint_speed"),
])
def test_safety_config_refuses_bad_values_naming_them(kw, name):
    with pytest.raises(ParameterError, match=name):
        SafetyConfig(**kw)


class _NanSlave(_Exploding):
    """From step ``at`` on, the slave command is NaN (the master force stays finite)."""

    def step(self, reading, master):
        self.n += 1
        cmd = self.inner.step(reading, master)
        return replace(cmd, fs=math.nan) if self.n >= self.at else cmd


def test_non_finite_slave_command_is_a_controller_fault_not_full_force(monkeypatch):
    # a NaN fs used to pass the limits as a saturated +max_slave_force_N
    import flexteleop.runtime.server as srv

    real = srv.build_system

    def build(*a, **kw):
        system, clock = real(*a, **kw)
        system.controller = _NanSlave(system.controller, 30)
        return system, clock

    monkeypatch.setattr(srv, "build_system", build)
    run, _ = _run(extras={5: ["enable"]}, duration=0.1)
    st = _state(run)
    assert st[5 + 29] == S.FAULT and st[5 + 28] == S.ENABLED
    assert run.summary["faults"][0]["cause"] == "controller"
    assert np.all(np.isfinite(run.log["fs_N"]))
    assert np.max(np.abs(run.log["fs_N"])) < SafetyConfig().max_slave_force_N


def test_saved_run_is_one_group_and_its_events_csv_parses(tmp_path, monkeypatch):
    import csv

    import flexteleop.files as files
    from flexteleop.runtime.safety import Event

    run, _ = _run(extras={5: ["enable"]}, duration=0.02)
    run.events.append(Event(0.5, "fault", 'a, "quoted"\nsecond line'))
    names = [p.name for p in run.save(tmp_path / "ok", "x")]
    assert names == ["x_log.csv", "x_log.npz", "x_events.csv", "x_summary.json"]
    with (tmp_path / "ok" / "x_events.csv").open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t_s", "kind", "detail"] and len(rows) == len(run.events) + 1
    assert rows[-1] == ["0.5", "fault", 'a, "quoted"\nsecond line']

    def broken(*a, **kw):
        raise OSError("disk full")

    monkeypatch.setattr(files, "npz_bytes", broken)
    monkeypatch.setattr(files, "write_npz", broken)
    with pytest.raises(OSError, match="disk full"):
        run.save(tmp_path / "bad", "x")
    assert not (tmp_path / "bad").exists() or not list((tmp_path / "bad").iterdir())


def test_watchdog_faults_while_paused_too():
    # docs/devices.md and the module docstring: the watchdog runs in ENABLED *and* PAUSED.
    # The master falls silent at tick 100 while the loop is PAUSED (since tick 50).
    cfg = SafetyConfig(watchdog_s=0.03)
    last = 100
    run, tr = _run(extras={5: ["enable"], 50: ["pause"]}, talking=lambda k: k <= last,
                   duration=0.3, config=cfg)
    st = _state(run)
    t = run.log["t_s"]
    assert np.all(st[50:last + 1] == S.PAUSED)
    fault_tick = int(np.argmax(st == S.FAULT))
    assert fault_tick > last
    assert t[fault_tick] - t[last] > 0.03 and t[fault_tick - 1] - t[last] <= 0.03 + 1e-12
    assert np.all(st[fault_tick:] == S.FAULT)
    assert run.summary["faults"] == [{"t_s": pytest.approx(t[fault_tick]), "cause": "watchdog"}]
    assert tr.sent[-1]["operating_state"] == "FAULT"


@pytest.mark.parametrize(("state", "faults"), [
    (S.DISABLED, False), (S.ENABLED, True), (S.PAUSED, True), (S.FAULT, False)])
def test_supervisor_watchdog_runs_in_enabled_and_paused_only(state, faults):
    sup = Supervisor(SafetyConfig(watchdog_s=0.03), state=state)
    sup.check_watchdog(0.03, 0.0)  # exactly the limit: not yet
    assert sup.faults == []
    sup.check_watchdog(0.0301, 0.0)
    assert [f.kind for f in sup.faults] == (["watchdog"] if faults else [])
    assert sup.state == (S.FAULT if faults or state == S.FAULT else state)
    # no message ever: infinitely old
    sup2 = Supervisor(SafetyConfig(), state=state)
    sup2.check_watchdog(0.0, None)
    assert len(sup2.faults) == int(faults)


def test_served_loop_accepts_a_maximum_size_datagram_and_drops_one_byte_more():
    def sized(seq, n_bytes):
        data = encode_master_message(seq, 0.0, (0.002, 0.0, 0.0))
        return data + b" " * (n_bytes - len(data))  # trailing JSON whitespace

    # the scripted master falls silent at tick 20 and the two sized poses follow, with
    # seqs above its counter: neither is stale, and the 4096-byte one (a valid pose)
    # keeps the watchdog quiet until the end
    run, _ = _run(extras={5: ["enable"], 20: [sized(10_000, 4096)],
                          21: [sized(10_001, 4097)]}, talking=lambda k: k < 20,
                  duration=0.04)
    m = run.summary["messages"]
    assert m["dropped"]["oversized"] == 1
    assert sum(m["dropped"].values()) == 1  # the 4096-byte one was accepted
    assert m["received"] == m["accepted"] + 1
    assert np.all(_state(run)[5:] == S.ENABLED)
