"""A user's own System, defined outside the package, served by the same server.

The module below is written to a temporary folder on ``sys.path``: a point slave that
follows its commanded target with a first-order lag (time constant ``TAU_S``, exact over
a held period), a controller that sends the master position as the target and feeds
back ``KF (q − p)``, and a safety binding. Its scenario names the system by
``package.module:Name`` as its ``kind``; nothing in flexteleop knows it. The served log
is checked against the closed form of the lag, ``q_k = p (1 − exp(−(k − k_on) h / τ))``.
"""

import sys
import textwrap
from dataclasses import dataclass

import numpy as np
import pytest
from tests.runtime.test_runtime_safety import ScriptedMaster

from flexteleop.core.system import SYSTEMS, System, system_of
from flexteleop.errors import UnknownNameError
from flexteleop.runtime import SimulatedClock
from flexteleop.runtime.devices.sim_device import device_master
from flexteleop.runtime.safety import OperatingState
from flexteleop.runtime.server import serve

H = 1e-3
TAU_S = 0.02
KF = 100.0  # N/m
P = (0.0, 0.0, 0.01)  # m, the master's pose
K_ON, K_OFF = 5, 100  # ticks of the enable and the disable

USER_MODULE = textwrap.dedent(f'''
    """A user's system: a first-order point slave (kept outside flexteleop)."""
    import math
    from dataclasses import dataclass

    import numpy as np

    TAU_S = {TAU_S!r}
    KF = {KF!r}


    @dataclass(frozen=True)
    class Reading:
        t: float
        x: np.ndarray


    @dataclass(frozen=True)
    class Command:
        t: float
        master_force: np.ndarray
        slave_command: np.ndarray


    class Plant:
        def __init__(self):
            self.x = np.zeros(3)
            self.t = 0.0

        def advance(self, target, dt):
            a = math.exp(-dt / TAU_S)
            self.x = target + (self.x - target) * a
            self.t += dt


    class Sensor:
        def __init__(self, clock):
            self.clock = clock

        def read(self, plant):
            return Reading(self.clock.now(), plant.x.copy())


    class Controller:
        def reset(self, reading, master):
            pass

        def step(self, reading, master):
            p = np.asarray(master.position, dtype=float)
            return Command(reading.t, KF * (reading.x - p), p.copy())


    class Binding:
        def __init__(self, limits):
            self.limits = limits

        def observe(self, reading):
            pass

        def hold_reference(self, reading):
            return reading.x.copy()

        def hold_command(self, reading, reference):
            return Command(reading.t, np.zeros(3), reference)

        def limit(self, command):
            f = np.asarray(command.master_force)
            n = float(np.linalg.norm(f))
            cap = self.limits.max_master_force_N
            if n > cap:
                return Command(command.t, f * (cap / n), command.slave_command), True, False
            return command, False, False

        def columns(self):
            return {{"x_user_m": 0, "y_user_m": 1, "z_user_m": 2}}

        def log_row(self, row, reading, command, plant):
            row[0:3] = reading.x

        def tip(self, reading):
            return reading.x


    class Master:
        def read(self):
            raise NotImplementedError

        def advance(self, force, dt):
            pass


    class PointSystem:
        name = "point"
        description = "a user's first-order point slave"

        def served_rate(self, scenario, rate_hz):
            return float(scenario.rate_hz if rate_hz is None else rate_hz)

        def loop_parts(self, scenario, clock, limits):
            from flexteleop.core.system import LoopParts

            return LoopParts(Plant(), Sensor(clock), Controller(), Binding(limits),
                             1.0 / clock.period_s, np.zeros(3))

        def device_master(self, scenario, time_source):
            return Master()

        def run(self, scenario, progress=None):
            raise NotImplementedError
''')


@dataclass(frozen=True)
class UserScenario:
    name: str
    kind: str
    rate_hz: float = 1000.0
    duration_s: float = 0.2


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    (tmp_path / "user_point_system.py").write_text(USER_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "user_point_system"
    sys.modules.pop("user_point_system", None)


def _serve(sc):
    clock = SimulatedClock(H)
    tr = ScriptedMaster(clock, lambda t: P, lambda k: True,
                        {K_ON: ["enable"], K_OFF: ["disable"]})
    return serve(sc, tr, duration_s=0.2, clock=clock, handle_signals=False), tr


def _check_log(run):
    log = run.log
    k = np.arange(log["t_s"].size)
    st = log["state_1"].astype(int)
    assert np.all(st[K_ON:K_OFF] == OperatingState.ENABLED)
    assert np.all(st[:K_ON] == OperatingState.DISABLED)
    assert np.all(st[K_OFF:] == OperatingState.DISABLED)
    # the closed form of the lag while ENABLED (the target is held from tick K_ON on)
    on = (k >= K_ON) & (k <= K_OFF)
    expected = P[2] * (1.0 - np.exp(-(k[on] - K_ON) * H / TAU_S))
    np.testing.assert_allclose(log["q_z_m"][on], expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(log["z_user_m"], log["q_z_m"], rtol=0, atol=0)
    # the force the master felt: KF (q − p) while ENABLED, zero otherwise
    en = (k >= K_ON) & (k < K_OFF)
    np.testing.assert_allclose(log["fm_z_N"][en], KF * (log["q_z_m"][en] - P[2]),
                               rtol=1e-12, atol=1e-15)
    assert np.all(log["fm_z_N"][~en] == 0.0)
    # DISABLED again: the binding holds the slave where it was
    assert np.all(log["q_z_m"][K_OFF:] == log["q_z_m"][K_OFF])
    assert 0.0 < log["q_z_m"][K_OFF] < P[2]
    assert run.summary["faults"] == [] and run.summary["scenario"] == "mine"


def test_a_users_system_named_by_its_module_path_is_served(user_module):
    sc = UserScenario("mine", f"{user_module}:PointSystem")
    system = system_of(sc)
    assert isinstance(system, System) and type(system).__module__ == user_module
    run, tr = _serve(sc)
    _check_log(run)
    assert tr.sent[-1]["operating_state"] == "DISABLED"
    assert tr.sent[-1]["servo_cf"]["Force"] == [0.0, 0.0, 0.0]
    # the simulated device asks the same System for its master
    assert type(device_master(sc, SimulatedClock(H))).__module__ == user_module


def test_a_users_system_registered_by_name_is_served(user_module):
    import importlib

    mod = importlib.import_module(user_module)
    SYSTEMS.add("user-point", mod.PointSystem())
    try:
        assert "user-point" in SYSTEMS.names()
        run, _ = _serve(UserScenario("mine", "user-point"))
        _check_log(run)
    finally:
        SYSTEMS.remove("user-point")


def test_a_kind_that_names_no_system_is_refused_before_serving(user_module):
    with pytest.raises(UnknownNameError, match="no-such-kind"):
        system_of(UserScenario("x", "no-such-kind"))
    with pytest.raises(UnknownNameError, match="failed"):
        system_of(UserScenario("x", f"{user_module}:Reading"))  # needs arguments
    with pytest.raises(UnknownNameError, match="System"):
        system_of(UserScenario("x", f"{user_module}:Master"))  # not a System
    with pytest.raises(UnknownNameError, match="system"):
        system_of(UserScenario("x", "no_such_module_xyz:Thing"))
