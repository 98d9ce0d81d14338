"""``flexteleop serve`` and ``flexteleop device sim`` as two processes over 127.0.0.1.

The server binds an ephemeral port and prints it; the device connects, enables, plays
the scenario's master for a short time and disables; the server then stops
(``--until-disabled``) and writes its log. The device runs in lock-step with the
server's replies (``--sync``): on a loaded 2-core machine neither process holds 1 kHz,
and two free-running simulations would then drift apart in simulated time. Assertions
are on the log only (never on timing; the watchdog and overrun limits are relaxed so
that a loaded machine cannot turn a slow tick into a fault): the logged tip follows the
master as in simulation. Every wait is bounded.
"""

import json
import os
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from flexteleop.onedof import simulate_1dof
from flexteleop.scenarios import load_scenario

SRC = Path(__file__).parents[2] / "src"
TIMEOUT_S = 90.0


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = f"{SRC}{os.pathsep}{env.get('PYTHONPATH', '')}"
    return env


def _cli(*args):
    return [sys.executable, "-m", "flexteleop.cli.main", *args]


def _start_server(scenario, out, *extra):
    proc = subprocess.Popen(
        _cli("serve", str(scenario), "--listen", "127.0.0.1:0", "--out", str(out), "--json",
             *extra),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    deadline = time.monotonic() + 60.0
    line = b""
    while time.monotonic() < deadline:  # bounded wait for "listening on HOST:PORT"
        if sel.select(timeout=1.0):
            line = proc.stderr.readline()
            if line.startswith(b"listening on ") or not line:
                break
    sel.close()
    if not line.startswith(b"listening on "):
        proc.kill()
        out_, err = proc.communicate(timeout=10)
        pytest.fail(f"server did not start: {line!r} {err!r}")
    return proc, line.split()[-1].decode()


def _serve_with_device(scenario, tmp_path, device_s, *server_extra):
    out = tmp_path / "out"
    server, address = _start_server(
        scenario, out, "--duration-s", "60", "--until-disabled", "--watchdog-ms", "2000",
        "--overrun-streak", "100000000", *server_extra)
    try:
        dev = subprocess.run(
            _cli("device", "sim", str(scenario), "--connect", address, "--duration-s",
                 str(device_s), "--sync", "--json"),
            capture_output=True, env=_env(), timeout=TIMEOUT_S)
        assert dev.returncode == 0, dev.stderr
        stdout, stderr = server.communicate(timeout=TIMEOUT_S)
    finally:
        if server.poll() is None:
            server.kill()
            server.communicate(timeout=10)
    assert server.returncode == 0, stderr
    summary = json.loads(stdout)
    name = summary["scenario"]
    log = dict(np.load(out / f"serve_{name}_log.npz"))
    return summary, json.loads(dev.stdout), log, out


def test_two_processes_teleoperate_the_1dof_system(tmp_path):
    sc = load_scenario("teleop_1khz")
    summary, device, log, out = _serve_with_device("teleop_1khz", tmp_path, 2.5)
    assert summary["stop"] == "disabled" and summary["faults"] == []
    assert summary["messages"]["received"] >= device["ticks"] * 0.9  # loopback loses little
    assert sum(summary["messages"]["dropped"].values()) == 0
    on = log["state_1"] == 1
    assert on.sum() > 500
    # In simulation the operator's constant 1 N settles the master and tip at the static
    # equilibrium; the networked run must reach the same (statics do not depend on timing).
    sim = simulate_1dof(sc.spec, sc.operator, duration_s=5.0)
    # Medians over the last 300 ticks: on a loaded machine a pose sometimes arrives a
    # tick late, and the proposed law's differences turn that into a one-tick spike.
    last = np.nonzero(on)[0][-300:]
    p, q2, fm = (float(np.median(log[c][last])) for c in ("p_x_m", "q_x_m", "fm_x_N"))
    info = (p, q2, fm, sim.p_m[-1], sim.q2_m[-1], summary)
    assert p == pytest.approx(sim.p_m[-1], rel=0.05), info
    assert q2 == pytest.approx(sim.q2_m[-1], rel=0.05), info
    assert fm == pytest.approx(sim.fm_N[-1], rel=0.05), info
    # the files: a CSV with the same rows as the NPZ, unit-suffixed columns, events
    header = (out / "serve_teleop_1khz_log.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["t_s", "wall_s", "state_1"] and "q2_m" in header
    assert "ENABLED->DISABLED" in (out / "serve_teleop_1khz_events.csv").read_text()


def test_two_processes_teleoperate_the_ctr(tmp_path):
    sc = load_scenario("fig11")
    summary, device, log, _ = _serve_with_device("fig11", tmp_path, 1.5)
    assert summary["stop"] == "disabled" and summary["faults"] == []
    on = np.nonzero(log["state_1"] == 1)[0]
    p = np.c_[log["p_x_m"], log["p_y_m"], log["p_z_m"]]
    q = np.c_[log["q_x_m"], log["q_y_m"], log["q_z_m"]]
    step = float(np.linalg.norm(p[on[0]] - q[on[0]]))
    assert step == pytest.approx(0.008, rel=1e-6)  # fig11: the master 8 mm above the tip
    # as in simulation (fig11: settled within 2 % of the step well before 1 s of ticks)
    sim = sc.with_duration(1.0).run()
    assert sim.tip_error_m[-1] < 0.02 * step
    err = np.linalg.norm(p[on[-1]] - q[on[-1]])
    assert len(on) > 1000 and err < 0.02 * step


def test_two_processes_teleoperate_ctr5(tmp_path):
    # the 5-DOF robot: its master steps by (3, -2, 4) mm from the initial tip at t = 0
    # and holds until the circle starts at 0.7 s; the device plays 0.6 s of it
    sc = load_scenario("ctr5")
    # simulated first: it also compiles the kernels (numba's cache) before the two
    # processes load them, so neither spends its bounded wait compiling
    sim = sc.with_duration(0.4).run()
    summary, device, log, _ = _serve_with_device("ctr5", tmp_path, 0.6)
    assert summary["stop"] == "disabled" and summary["faults"] == []
    assert summary["scenario"] == "ctr5" and device["bad_replies"] == 0
    on = np.nonzero(log["state_1"] == 1)[0]
    p = np.c_[log["p_x_m"], log["p_y_m"], log["p_z_m"]]
    q = np.c_[log["q_x_m"], log["q_y_m"], log["q_z_m"]]
    step = float(np.linalg.norm(p[on[0]] - q[on[0]]))
    assert step == pytest.approx(np.linalg.norm(sc.master["step"]), rel=1e-6)
    # the robot's own joints are logged, with their units
    assert {"alpha_1_rad", "alpha_3_rad", "beta_1_m", "beta_2_3_m", "fe_z_N"} <= set(log)
    # as in simulation: within 2 % of the step after 0.4 s of ticks
    assert sim.tip_error_m[-1] < 0.02 * step
    err = np.linalg.norm(p[on[-1]] - q[on[-1]])
    assert len(on) > 400 and err < 0.02 * step, (len(on), err, step)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_safely_with_a_complete_log(tmp_path, sig):
    out = tmp_path / "out"
    server, _ = _start_server("teleop_1khz", out, "--duration-s", "60")
    try:
        time.sleep(0.5)
        server.send_signal(sig)
        stdout, stderr = server.communicate(timeout=TIMEOUT_S)
    finally:
        if server.poll() is None:
            server.kill()
            server.communicate(timeout=10)
    # the shell's status for the signal, one line saying what was kept, no traceback
    assert server.returncode == {signal.SIGINT: 130, signal.SIGTERM: 143}[sig], stderr
    err = stderr.decode().strip().splitlines()
    what = "interrupted (SIGINT)" if sig == signal.SIGINT else "terminated (SIGTERM)"
    assert err[-1].startswith(f"error: {what}; kept the complete log of ")
    assert str(out) in err[-1] and "Traceback" not in stderr.decode()
    summary = json.loads(stdout)
    assert summary["stop"] == "signal" and summary["state"] == "DISABLED"
    assert 1 <= summary["ticks"] < 60_000
    log = np.load(out / "serve_teleop_1khz_log.npz")
    rows = (out / "serve_teleop_1khz_log.csv").read_text().splitlines()
    assert log["t_s"].size == summary["ticks"] == len(rows) - 1
    np.testing.assert_allclose(np.diff(log["t_s"]), 1e-3, rtol=1e-9)  # no tick missing
    assert "stop" in (out / "serve_teleop_1khz_events.csv").read_text()
    saved = json.loads((out / "serve_teleop_1khz_summary.json").read_text())
    assert saved["ticks"] == summary["ticks"]
    # the summary file has what stdout has, and the provenance of the run
    assert saved["scenario"] == "teleop_1khz" and saved["stop"] == "signal"
    assert {k: v for k, v in saved.items() if k != "provenance"} == summary
    prov = saved["provenance"]
    assert prov["command"] == "flexteleop serve" and prov["parameters"]["duration_s"] == 60.0
    assert sorted(prov["files"]) == sorted(p.name for p in out.iterdir())
    assert "teleop_1khz" in prov["scenario"]["toml"]
    assert json.loads(str(log["provenance"])) == prov


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_device_sim_exits_130_or_143_with_its_log_and_provenance(tmp_path, sig):
    # a silent "server": a socket that only waits for the device's first pose, so the
    # signal arrives while the device runs
    import socket

    csv = tmp_path / "dev.csv"
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(60.0)
    port = sock.getsockname()[1]
    dev = subprocess.Popen(
        _cli("device", "sim", "teleop_1khz", "--connect", f"127.0.0.1:{port}",
             "--duration-s", "60", "--out", str(csv), "--json"),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
    try:
        sock.recvfrom(4097)  # the device is in its loop
        dev.send_signal(sig)
        stdout, stderr = dev.communicate(timeout=TIMEOUT_S)
    finally:
        sock.close()
        if dev.poll() is None:
            dev.kill()
            dev.communicate(timeout=10)
    assert dev.returncode == {signal.SIGINT: 130, signal.SIGTERM: 143}[sig], stderr
    err = stderr.decode().strip().splitlines()
    assert err[-1].startswith("error: ") and "kept the device log of " in err[-1]
    assert "Traceback" not in stderr.decode()
    info = json.loads(stdout)
    rows = csv.read_text().splitlines()
    assert rows[0].split(",")[:2] == ["t_s", "p_x_m"] and len(rows) - 1 == info["ticks"]
    side = json.loads(csv.with_suffix(".json").read_text())
    assert side["ticks"] == info["ticks"] and side["scenario"] == "teleop_1khz"
    assert side["provenance"]["command"] == "flexteleop device sim"
    assert side["provenance"]["files"] == ["dev.csv", "dev.json"]
