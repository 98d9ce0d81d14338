"""The simulated device, in process, against a scripted server (no sockets)."""

import numpy as np

from flexteleop.onedof.tick import OneDofMaster
from flexteleop.runtime import SimulatedClock
from flexteleop.runtime.devices.crtk import decode_master_message, encode_servo_reply
from flexteleop.runtime.devices.sim_device import SimDevice
from flexteleop.scenarios import load_scenario


class ScriptedServer:
    """Answers every pose with the same force; records what the device sent."""

    def __init__(self, force, state="ENABLED"):
        self.force, self.state = force, state
        self.got, self.k, self.pending = [], 0, []

    def poll(self, max_datagrams=64):
        out, self.pending = self.pending, []
        return out

    def wait(self, timeout_s):
        return bool(self.pending)

    def send(self, data, address):
        self.got.append(decode_master_message(data))
        if self.got[-1].position is not None:
            self.pending.append((encode_servo_reply(self.k, 0.0, self.force, self.state), "s"))
            self.k += 1
        return True


def _reference(sc, force, n):
    """The same master driven directly: n - 1 periods with the force held."""
    clock = SimulatedClock(1e-3)
    m = OneDofMaster(sc.params, sc.operator, clock)
    p = [m.read().position[0]]
    for k in range(1, n):
        m.advance(np.array(force), 1e-3)
        clock.wait_tick(k)
        p.append(m.read().position[0])
    return np.array(p)


def test_free_running_device_speaks_the_protocol():
    sc = load_scenario("teleop_1khz")
    srv = ScriptedServer([-0.5, 0.0, 0.0])
    run = SimDevice(sc, srv, ("127.0.0.1", 1), rate_hz=1000.0, duration_s=0.03).run()
    seqs = [m.seq for m in srv.got]
    assert seqs == sorted(set(seqs))  # strictly increasing
    cmds = [m.state_command for m in srv.got if m.state_command]
    assert cmds[0] == "enable" and cmds[-1] == "disable"
    n = run.log["t_s"].size
    assert n == 31 and run.final_state == "ENABLED"
    # the force from tick 1 on is the server's; tick 0 ran with none yet
    p = run.log["p_x_m"]
    assert np.all(run.log["f_x_N"][1:] == -0.5)
    assert p[-1] > 0.0  # the 1 N operator beats the 0.5 N pull-back


def test_lock_step_device_advances_one_period_per_reply():
    sc = load_scenario("teleop_1khz")
    srv = ScriptedServer([-0.5, 0.0, 0.0])
    run = SimDevice(sc, srv, ("127.0.0.1", 1), rate_hz=1000.0, duration_s=0.05,
                    sync=True, max_wall_s=20.0).run()
    n = run.log["t_s"].size
    assert n == 51
    # each period was integrated with the reply's force: the same as driving the
    # master directly (the device's time is k / rate, whatever the wall clock did)
    np.testing.assert_allclose(run.log["p_x_m"], _reference(sc, [-0.5, 0, 0], n),
                               rtol=1e-12, atol=1e-15)
    assert np.all(run.log["state_1"] == 1)
