"""``flexteleop serve`` against a master written only from ``docs/devices.md``.

The master here shares no code with the project's device classes (its own socket and
JSON, the message tables of the protocol page): it is what a bridge author would write.
For one system of each kind (the 5-DOF robot ``ctr5``, the tube pair ``fig11``, the
1-DOF teleoperator ``teleop_1khz``) it drives ``serve`` for 3 s of loop time at 1 kHz on
127.0.0.1: it sends a pose every millisecond (velocity in the same object), ``enable``
until the server says ENABLED, and reads every reply. The checks are on behaviour, not
timing (the machine is loaded; watchdog and overrun limits are relaxed so a slow tick is
not a fault): the session enabled, every reply is well formed, the last one is the
documented stop (zero force, DISABLED, ``seq`` of the last tick), and the summary agrees
with what the master sent and saw. Every wait is bounded.
"""

import json
import math
import os
import selectors
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

SRC = Path(__file__).parents[2] / "src"
RATE_HZ = 1000.0
DURATION_S = 3.0
WALL_LIMIT_S = 400.0
STATES = {"DISABLED", "ENABLED", "PAUSED", "FAULT"}


def _initial_tip(name):
    """Where the slave's tip starts, m (the system's own answer, through its contract).

    One tick of its parts runs here too, so that numba's cache holds the kernels before
    the server loads them (a cold compile would otherwise eat the bounded waits).
    """
    from flexteleop.core.interfaces import MasterReading
    from flexteleop.core.system import system_of
    from flexteleop.runtime.clock import SimulatedClock
    from flexteleop.runtime.safety import SafetyConfig
    from flexteleop.scenarios import load_scenario

    sc = load_scenario(name)
    parts = system_of(sc).loop_parts(sc, SimulatedClock(1.0 / RATE_HZ), SafetyConfig())
    tip = np.asarray(parts.initial_position, dtype=float)
    reading = parts.sensor.read(parts.plant)
    master = MasterReading(0.0, tip.copy())
    parts.controller.reset(reading, master)
    parts.plant.advance(parts.controller.step(reading, master).slave_command, 1.0 / RATE_HZ)
    return tip


def _start_server(name, out):
    env = dict(os.environ)
    env["PYTHONPATH"] = f"{SRC}{os.pathsep}{env.get('PYTHONPATH', '')}"
    proc = subprocess.Popen(
        [sys.executable, "-m", "flexteleop.cli.main", "serve", name, "--listen",
         "127.0.0.1:0", "--rate-hz", str(RATE_HZ), "--duration-s", str(DURATION_S),
         "--watchdog-ms", "5000", "--overrun-streak", "100000000", "--json", "--out",
         str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    deadline = time.monotonic() + 120.0
    line = b""
    while time.monotonic() < deadline:
        if sel.select(timeout=1.0):
            line = proc.stderr.readline()
            if line.startswith(b"listening on ") or not line:
                break
    sel.close()
    if not line.startswith(b"listening on "):
        proc.kill()
        pytest.fail(f"server did not start: {line!r} {proc.communicate(timeout=10)!r}")
    host, port = line.split()[-1].decode().rsplit(":", 1)
    return proc, (host, int(port))


def _pose(seq, t, position):
    """``measured_cp`` and ``measured_cv`` in one object (docs/devices.md tables)."""
    return {"seq": seq,
            "measured_cp": {"Timestamp": t, "Valid": True,
                            "Position": {"Translation": [float(x) for x in position],
                                         "Rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}},
            "measured_cv": {"Timestamp": t, "Valid": True, "Velocity": [0.0, 0.0, 0.0]}}


def _check_reply(obj):
    """One reply as the protocol page defines it: ``(seq, force, state)``."""
    assert set(obj) == {"seq", "servo_cf", "operating_state"}, obj
    seq, cf, state = obj["seq"], obj["servo_cf"], obj["operating_state"]
    assert isinstance(seq, int) and seq >= 0
    assert {"Timestamp", "Valid", "Force"} <= set(cf) and cf["Valid"] is True
    force = cf["Force"]
    assert len(force) == 3 and all(math.isfinite(f) for f in force)
    assert state in STATES
    return seq, force, state


def _session(server, proc, position):
    """Play the master until the server's last reply; return what was sent and seen."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    seq = sent = 0
    replies = []
    enabled_seen = False
    t0 = time.monotonic()
    last_enable = -math.inf
    try:
        while time.monotonic() - t0 < WALL_LIMIT_S:
            now = time.monotonic() - t0
            msgs = [_pose(seq, now, position)]
            seq += 1
            if not enabled_seen and now - last_enable > 0.05:
                msgs.append({"seq": seq, "state_command": "enable"})
                seq += 1
                last_enable = now
            for m in msgs:
                sock.sendto(json.dumps(m).encode(), server)
                sent += 1
            while True:
                try:
                    data, _ = sock.recvfrom(4097)
                except BlockingIOError:
                    break
                replies.append(_check_reply(json.loads(data)))
                enabled_seen = enabled_seen or replies[-1][2] == "ENABLED"
            if enabled_seen and replies[-1][2] == "DISABLED":
                break  # the last reply: the server has stopped
            if proc.poll() is not None:
                break
            # a pose every millisecond once the server answers, every 10 ms before
            time.sleep(1e-3 if replies else 1e-2)
    finally:
        sock.close()
    return sent, replies


@pytest.mark.parametrize("name", ["ctr5", "fig11", "teleop_1khz"])
def test_an_independent_master_drives_serve_for_3_s_at_1_khz(tmp_path, name):
    tip0 = _initial_tip(name)
    target = tip0 + np.array([5e-4, 0.0, 1e-3])  # 1-DOF: the x component only
    proc, server = _start_server(name, tmp_path)
    try:
        sent, replies = _session(server, proc, target)
        stdout, stderr = proc.communicate(timeout=WALL_LIMIT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=10)
    assert proc.returncode == 0, stderr
    s = json.loads(stdout)
    seqs = [r[0] for r in replies]
    states = [r[2] for r in replies]
    # the session enabled, and the documented stop: a last reply with zero force and
    # the final state, its seq that of the last tick
    assert "ENABLED" in states
    assert replies[-1][2] == "DISABLED" and replies[-1][1] == [0.0, 0.0, 0.0]
    assert seqs == sorted(set(seqs))
    n_ticks = round(DURATION_S * RATE_HZ) + 1
    assert s["ticks"] == n_ticks and seqs[-1] == n_ticks - 1
    assert s["stop"] == "duration" and s["state"] == "DISABLED" and s["faults"] == []
    assert s["scenario"] == name and s["rate_hz"] == RATE_HZ
    # outside ENABLED the force is zero
    assert all(f == [0.0, 0.0, 0.0] for _, f, st in replies if st != "ENABLED")
    # the messages: none dropped, none invented
    m = s["messages"]
    assert sum(m["dropped"].values()) == 0 and m["accepted"] == m["received"]
    assert 0 < m["received"] <= sent
    # the force felt: within the documented 10 N limit, and not nothing while ENABLED
    forces = np.array([f for _, f, st in replies if st == "ENABLED"])
    assert np.max(np.linalg.norm(forces, axis=1)) <= 10.0 * (1 + 1e-12)
    assert np.any(forces != 0.0)
    # the log agrees: the master pose the server used is the one sent
    log = np.load(tmp_path / f"serve_{name}_log.npz")
    on = np.nonzero(log["state_1"] == 1)[0]
    assert on.size > 0 and log["t_s"].size == n_ticks
    p = np.c_[log["p_x_m"], log["p_y_m"], log["p_z_m"]]
    np.testing.assert_allclose(p[on], np.broadcast_to(target, (on.size, 3)), rtol=0,
                               atol=1e-12)
    if name != "teleop_1khz":
        # a tube robot's master is a position source by design: its tip follows the
        # held pose. (The 1-DOF law needs the master's own mass-damper, eq. (2), which
        # a held pose is not, so its tip is not expected to settle there.)
        q = np.c_[log["q_x_m"], log["q_y_m"], log["q_z_m"]]
        err = np.linalg.norm(p - q, axis=1)
        assert err[on[-1]] < 0.5 * err[on[0]]
