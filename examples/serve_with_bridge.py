"""Serve a teleoperator over UDP and drive it from a device bridge written here.

`flexteleop serve teleop_1khz` (docs/devices.md) runs the digital 1-DOF proposed
controller and its simulated slave (pressing a 500 N/m spring) at 1 kHz on the wall
clock, in a subprocess bound to 127.0.0.1 on a free port. The bridge below is what a lab
would write for its own device: a plain UDP client speaking the CRTK JSON contract of
docs/devices.md (no flexteleop import). Its "device" is a stand-in for the hardware: the
master arm of eq. (2), m p'' + c p' = fm + fh, with the operator pushing fh = 1 N once
enabled. The bridge

1. sends poses until the server answers, then `enable`;
2. per reply (the force fm the device must apply, highest `seq` first), advances the
   device one server period with fm held (exact solution of eq. (2)) and sends the new
   pose: lock-step, so the device's time and the server's simulated slave stay in step
   even when the loaded machine cannot hold 1 kHz; one deliberately broken datagram (a
   NaN position) must be dropped and counted by the server, never acted on;
3. after 3 s of server time sends `disable`, which ends the session (`--until-disabled`).

At rest the operator holds fh = -fm and eq. (8) gives the rest of the loop: p = fh/kt,
1/kt = 1/kc1 + 1/(ke (1 + kl/kc3)), the tissue force fe = -fh/(1 + kl/kc3) and the tip
q2 = -fe/ke. The script checks the last reply and the server's log against these, and
the server's summary: every pose accepted once it listens, one datagram dropped
(`non_finite`), no fault. The spikes of fm in the PNG are ticks at which the bridge's
next pose had not arrived yet (a loaded machine): the server reuses the last pose, and
its backward difference sees p' = 0 for one tick.
"""

import json
import math
import socket
import subprocess
import sys
import time

import numpy as np
from _common import check, output_dir
from matplotlib.figure import Figure

from flexteleop.scenarios import load_scenario

SCENARIO = "teleop_1khz"
FH_N, SESSION_TICKS = 1.0, 3000  # operator force once enabled (N); server ticks to run

out = output_dir(__doc__)  # --out DIR (kept), or a temporary folder removed at exit
sc = load_scenario(SCENARIO)  # for the device's m, c and the analytic rest
m, c = sc.params.master.m, sc.params.master.c  # kg, N.s/m
h = 1.0 / sc.rate_hz  # s, one server period


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def advance_device(p: float, v: float, f: float) -> tuple[float, float]:
    """Eq. (2) over one period h with the total force f (N) held: exact (m, m/s)."""
    a = math.exp(-c * h / m)
    v_inf = f / c  # terminal velocity under f
    return p + v_inf * h + (v - v_inf) * m / c * (1.0 - a), v_inf + (v - v_inf) * a


class Bridge:
    """The UDP side of a device bridge: CRTK JSON datagrams out, servo replies in.

    docs/devices.md: one JSON object per datagram, ``seq`` strictly increasing, SI units
    in the master's base frame (a 1-DOF server reads the x components).
    """

    def __init__(self, server: tuple[str, int]) -> None:
        self.server = server
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.seq = 0  # datagrams sent so far
        self.last_seq = -1  # the newest server tick seen

    def send(self, msg: dict) -> None:
        self.sock.sendto(json.dumps({"seq": self.seq, **msg}).encode(), self.server)
        self.seq += 1  # json.dumps writes a NaN as the token NaN: the server refuses it

    def send_pose(self, p_x: float, v_x: float) -> None:
        """measured_cp (position, m) and measured_cv (velocity, m/s) in one datagram."""
        now = time.monotonic()
        self.send({"measured_cp": {"Timestamp": now, "Valid": True,
                                   "Position": {"Translation": [p_x, 0.0, 0.0]}},
                   "measured_cv": {"Timestamp": now, "Valid": True,
                                   "Velocity": [v_x, 0.0, 0.0]}})

    def send_command(self, command: str) -> None:
        self.send({"state_command": command})  # enable, disable, pause, resume

    def replies(self) -> list[dict]:
        """Every waiting reply newer than the last one, oldest first (never blocks)."""
        new = []
        while True:
            try:
                data, _ = self.sock.recvfrom(4097)
            except (BlockingIOError, ConnectionRefusedError):  # none left / not bound yet
                return new
            rep = json.loads(data)
            if rep["seq"] > self.last_seq:  # older ones arrived late: drop them
                self.last_seq = rep["seq"]
                new.append(rep)


port = free_udp_port()
cli = [sys.executable, "-m", "flexteleop.cli.main"]
# --watchdog-ms 250: the bridge is a Python loop on a shared machine, which may be
# descheduled for longer than the default 30 ms; a real 1 kHz device would keep 30 ms.
server = subprocess.Popen(
    [*cli, "serve", SCENARIO, "--listen", f"127.0.0.1:{port}", "--duration-s", "60",
     "--until-disabled", "--watchdog-ms", "250", "--out", str(out / "serve"), "--json"],
    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
bridge = Bridge(("127.0.0.1", port))
p, v, sent_poses, broken_sent = 0.0, 0.0, 0, False
log_bridge = []  # (server tick, p m, fm N) per lock-step
try:
    deadline = time.monotonic() + 120.0  # the server imports and binds
    while not bridge.replies():  # 1. poses at 20 Hz until the first reply
        if server.poll() is not None or time.monotonic() > deadline:
            raise SystemExit(f"server did not answer:\n{server.communicate()[1]}")
        bridge.send_pose(p, v)
        sent_poses += 1
        time.sleep(0.05)
    poses_before_ready = sent_poses
    bridge.send_command("enable")
    deadline = time.monotonic() + 300.0  # 3 s of server time, even at a crawl
    while len(log_bridge) < SESSION_TICKS and time.monotonic() < deadline:  # 2. lock-step
        reps = bridge.replies()
        for rep in reps:
            if rep["operating_state"] == "FAULT":
                raise SystemExit(f"server FAULT at tick {rep['seq']}")
            if rep["operating_state"] != "ENABLED":
                continue
            fm = rep["servo_cf"]["Force"][0]  # N, what the device's actuator applies
            p, v = advance_device(p, v, fm + FH_N)
            log_bridge.append((rep["seq"], p, fm))
        if not reps:
            time.sleep(2e-4)
            continue
        if len(log_bridge) > SESSION_TICKS // 2 and not broken_sent:
            bridge.send_pose(math.nan, v)  # a broken datagram: dropped and counted
            broken_sent = True
        bridge.send_pose(p, v)
        sent_poses += 1
    if len(log_bridge) < SESSION_TICKS:
        raise SystemExit(f"only {len(log_bridge)} ENABLED server ticks in 300 s")
    force_held = log_bridge[-1][2]  # the latest reply's force
    bridge.send_command("disable")  # 3.
    stdout, stderr = server.communicate(timeout=60)
finally:
    if server.poll() is None:
        server.kill()
        server.wait(timeout=10)
    bridge.sock.close()
if server.returncode != 0:
    raise SystemExit(f"serve failed ({server.returncode}):\n{stderr}")
summary = json.loads(stdout)
msgs = summary["messages"]
print(f"server: {summary['ticks']} ticks at {summary['achieved_rate_hz']:.1f} Hz, "
      f"{summary['deadline_misses']} deadline misses, faults {summary['faults']}, final "
      f"state {summary['state']}, stop {summary['stop']}")
sent = bridge.seq  # every datagram the bridge sent: poses, the broken one, enable, disable
print(f"bridge: {sent} datagrams sent ({sent_poses} valid poses, {poses_before_ready} of them "
      f"before the server answered), {len(log_bridge)} ENABLED replies; server: received "
      f"{msgs['received']}, accepted {msgs['accepted']}, dropped {msgs['dropped']}")
lost = sent - msgs["received"]
other = sum(v for kind, v in msgs["dropped"].items() if kind != "non_finite")
print(f"dropped other than non_finite {other}, non_finite "
      f"{msgs['dropped'].get('non_finite', 0)}; lost {lost} (only before the server "
      f"listened: lost <= {poses_before_ready})")

g, kl, ke = sc.params.gains, sc.params.slave.kl, sc.environment.ke
ratio = 1.0 + kl / g.kc3  # eq. (8): fh/(-fe) at rest
kt = 1.0 / (1.0 / g.kc1 + 1.0 / (ke * ratio))  # N/m
check("held master force fm (last reply)", force_held, -FH_N, "N")
check("held master position p (bridge)", p, FH_N / kt, "m")
log = np.load(out / "serve" / f"serve_{SCENARIO}_log.npz")
enabled = np.nonzero(log["state_1"] == 1)[0]
last = enabled[-1]  # the last ENABLED tick
check("held master position p (server log)", log["p_x_m"][last], FH_N / kt, "m")
check("held slave tip q2 (server log)", log["q2_m"][last], FH_N / (ke * ratio), "m")
check("held tissue force fe (server log)", log["fe_N"][last], -FH_N / ratio, "N")

fig = Figure(figsize=(9.0, 4.0), layout="constrained")
ax1, ax2 = fig.subplots(1, 2, sharex=True)
t_log = log["t_s"] - log["t_s"][enabled[0]]
ax1.plot(t_log, log["p_x_m"] * 1e3, label="master p (from the bridge's device)")
ax1.plot(t_log, log["q2_m"] * 1e3, label="slave tip q2")
for rest, name in ((FH_N / kt, "p"), (FH_N / (ke * ratio), "q2")):
    ax1.axhline(rest * 1e3, color="grey", ls=":", lw=0.8, label=f"{name} at rest (eq. 8)")
ax1.set(xlabel="time since enable [s]", ylabel="position [mm]", title=f"served {sc.name}")
ax1.legend(fontsize=8)
ax2.plot(t_log, log["fm_x_N"], label="fm sent to the device")
ax2.plot(t_log, log["fe_N"], label="tissue force fe")
ax2.axhline(-FH_N, color="grey", ls=":", lw=0.8, label="fm at rest: -fh")
ax2.set(xlabel="time since enable [s]", ylabel="force [N]", title="forces")
ax2.legend(fontsize=8)
fig.savefig(out / "serve_with_bridge.png", dpi=90)
print(f"wrote {out / 'serve_with_bridge.png'}")
