"""The 5-DOF, three-tube robot (fig5) teleoperated by eq. (19): a master step in free space.

A `kind = "ctr5"` scenario written here as TOML (the shipped `ctr5` scenario without its
circle, docs/ctr5-teleop.md): the ideal position master jumps by (3, -2, 4) mm at t = 0
and holds; the controller is the paper's position exchange on the torsional N-tube model
(joints alpha_1..3, beta_1, beta_23), 1 kHz, noise-free shape sensor. Prints

* the final tip against the master target: in free space the tip force is zero, so the
  controller's rest is fs = -Kc1 (p - q) = 0, i.e. q = p;
* the final joints solved from rest (`TubeRobot.solve`, no load) against the target;
* the settling time (|p - q| within 2 % of the step) and the decay of the tip error in
  the tail against the free-space linear recursion of docs/ctr5-teleop.md,
  e_{k+1} = e_k - g C ((Kc1 + Kc2/h) e_k - (Kc2/h) e_{k-1}), g = 1 - exp(-h Kc3/Kc4)
  (massless joint drive over one tick), C the tip compliance at the final joints:
  its slowest eigenvalue, as a time constant.

SI units; the PNG shows mm. The first run compiles the solver (numba, up to a minute).
"""

import tomllib

import numpy as np
from _common import check, output_dir
from matplotlib.figure import Figure

from flexteleop.ctr import settling_time
from flexteleop.mechanics.tubes.torsional import TubeRobot
from flexteleop.scenarios import parse_scenario

SCENARIO = """
[scenario]
kind = "ctr5"
name = "ctr5_step"
description = "fig5 robot: master step (3, -2, 4) mm, free space"
duration_s = 1.0

[robot]
name = "fig5"
joints = [0.0, 0.3, 2.8132741228718345, -0.17, -0.12]   # rad x3, m x2

[controller]
name = "proposed"
rate_hz = 1000.0
kc1 = [8.0, 8.0, 80.0]                 # N/m
kc2 = [1e-3, 1e-3, 1e-3]               # N s/m
kc3 = [1e3, 1e3, 1e3, 1e6, 1e6]        # N m/rad x3, N/m x2
kc4 = [5.0, 5.0, 5.0, 5e3, 5e3]        # N m s/rad x3, N s/m x2: 5 ms joint lag

[sensor]
n_stations = 11

[master]
type = "step_circle"
step = [0.003, -0.002, 0.004]          # m
radius_m = 0.0                         # no circle: a step, then hold
t_circle_s = 10.0
"""

out = output_dir(__doc__)  # --out DIR (kept), or a temporary folder removed at exit
data = tomllib.loads(SCENARIO)
res = parse_scenario(data, "ctr5_step.toml").run()
t, e = res.t_s, res.tip_error_m
target = res.master_position_m[-1]
step = np.linalg.norm(target - res.tip_position_m[0])
t_settle = settling_time(t, e, 0.0, 0.02 * step)
print(f"{res.message}; status {res.status}")
print(f"step {step * 1e3:.3f} mm; settling time (2 % band) {t_settle:.3f} s; final tip error "
      f"{e[-1]:.3e} m")
for i, ax in enumerate("xyz"):
    check(f"final tip {ax} vs master", res.tip_position_m[-1, i], target[i], "m", kind="abs")

robot = TubeRobot.from_toml("fig5")
n = robot.n_tubes
final = res.joints_rad_m[-1]
rest = robot.solve(final[:n], robot.tube_translations(final[n:]))  # from rest, unloaded
check("solve(final joints) tip vs master", np.linalg.norm(rest.tip_position_m - target), 0.0,
      "m", kind="abs")
print("final joints " + ", ".join(f"{k} {v:.5f}" for k, v in zip(res.joint_names, final,
                                                                  strict=True)))

c = data["controller"]
h = 1.0 / c["rate_hz"]
g = 1.0 - np.exp(-h * np.array(c["kc3"][0]) / c["kc4"][0])  # same lag on every joint
assert np.allclose(np.array(c["kc4"]) / c["kc3"], c["kc4"][0] / c["kc3"][0])
C = rest.compliance[:3, :3]  # m/N
K1, K2 = np.diag(c["kc1"]), np.diag(c["kc2"]) / h
M = np.block([[np.eye(3) - g * C @ (K1 + K2), g * C @ K2], [np.eye(3), np.zeros((3, 3))]])
rho = np.max(np.abs(np.linalg.eigvals(M)))
print(f"g = {g:.4f}; eig(C Kc1) = {np.round(np.sort(np.linalg.eigvals(C @ K1).real), 4)}; "
      f"slowest |eig| of the recursion {rho:.6f} per tick")
tail = (t >= 0.5) & (t <= 0.9)  # faster modes (|eig| <= 0.82) are < 1e-40 of it by 0.5 s
slope = np.polyfit(t[tail], np.log(e[tail]), 1)[0]  # 1/s
check("tail time constant", -1.0 / slope, -h / np.log(rho), "s")

fig = Figure(figsize=(9.0, 4.0), layout="constrained")
ax1, ax2 = fig.subplots(1, 2)
for i, axn in enumerate("xyz"):
    ax1.plot(t, (res.tip_position_m[:, i] - res.tip_position_m[0, i]) * 1e3, f"C{i}",
             label=f"tip {axn}")
    ax1.plot(t, (res.master_position_m[:, i] - res.tip_position_m[0, i]) * 1e3, f"C{i}--",
             lw=0.8)
ax1.set(xlabel="time t [s]", ylabel="displacement from the start [mm]",
        title="tip (solid) and master (dashed)")
ax1.legend(fontsize=8)
ax2.semilogy(t, e * 1e3, label="|p - q|")
ax2.semilogy(t[tail], np.exp(np.polyval(np.polyfit(t[tail], np.log(e[tail]), 1), t[tail]))
             * 1e3, "k--", label="tail fit")
ax2.axhline(0.02 * step * 1e3, color="grey", lw=0.8, label="2 % band")
ax2.set(xlabel="time t [s]", ylabel="tip error [mm]", title=f"settling {t_settle:.3f} s")
ax2.legend(fontsize=8)
fig.savefig(out / "ctr5_step.png", dpi=90)
print(f"wrote {out / 'ctr5_step.png'}")
