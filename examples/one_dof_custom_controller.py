"""A new 1-DOF controller variant, registered and simulated, driven by hand like a device.

The variant is the paper's proposed controller (eqs. 3-5, eq. 4 re-derived in
docs/conventions.md) with a *partial* feed-forward of the master force on the slave,
fs = -kc3 (q1 - qd1) - kc4 (dq1 - dqd1) - alpha fm. At rest fh = -fm, fs = fl = -fe and
q1 - qd1 = (fl + fm)/kl, so fh/(-fe) = (kl + kc3)/(kc3 + alpha kl) (alpha = 0: eq. 8's
1 + kl/kc3; alpha = 1: 1) and 1/kt = 1/kc1 + 1/(ke fh/(-fe)).

The controller only receives a `Measurement` (positions and, in continuous time, their
derivatives; no force). To show it, a digital copy runs in a hand-written device loop
(plant advanced by its exact ZOH map, scipy expm) calling controller.step(Measurement(p,
q1, q2)) each tick, and its output is compared with simulate_1dof. The frequency-domain
analysis (transparency, Llewellyn's eta) takes the registered name as well: its linear
model is derived from the controller's own per-sample formulas.
"""

import dataclasses

import numpy as np
from _common import check, output_dir
from matplotlib.figure import Figure
from scipy.linalg import expm

from flexteleop import ParameterError, register_controller, simulate_1dof
from flexteleop.onedof import Constant, LinearSpring, LoopSpec, Plant1DOF, TeleoperatorParams
from flexteleop.onedof.analysis import absolute_stability, transparency
from flexteleop.onedof.analysis.steady_state import measured_stiffness
from flexteleop.onedof.controllers import Measurement, ProposedController, make_controller
from flexteleop.onedof.plant import Q1, Q2, P  # state order: positions, then velocities


@register_controller
class PartialFeedforward(ProposedController):
    """Proposed controller + feed-forward of ``alpha * fm`` on the slave actuator."""

    name = "partial-feedforward"
    alpha = 0.5

    def _ct_output(self, xi, meas):  # continuous time: fs gets -alpha fm
        fm, fs = super()._ct_output(xi, meas)
        return fm, fs - self.alpha * fm

    def _tick(self, mem, y):  # digital, no delay: fm_k is known at the slave this tick
        if self.delay_samples:  # the slave would need fm_{k-N} (see FeedforwardController)
            raise ParameterError("delay_s", f"{self.name} is written for no delay")
        u, new = super()._tick(mem, y)
        return np.array([u[0], u[1] - self.alpha * u[0]]), new



out = output_dir(__doc__)  # --out DIR (kept), or a temporary folder removed at exit

params, ke, a = TeleoperatorParams.paper(), 500.0, PartialFeedforward.alpha
g, kl = params.gains, params.slave.kl
ratio = (kl + g.kc3) / (g.kc3 + a * kl)
static = measured_stiffness(
    LoopSpec.from_options(params, controller=PartialFeedforward.name, environment=LinearSpring(ke))
)
check("force ratio fh/(-fe)", static.force_ratio, ratio, "1")
check("kt", static.kt_N_per_m, 1.0 / (1.0 / g.kc1 + 1.0 / (ke * ratio)), "N/m")
# The frequency-domain tools take the registered name too: K is derived from the
# controller's own linear structure (docs/analysis-1dof.md, "Analysing your own controller").
tr = transparency(LoopSpec.from_options(params, controller=PartialFeedforward.name), ke=ke)
check("Zt(0) linear model", tr.kt_dc_N_per_m, 1.0 / (1.0 / g.kc1 + 1.0 / (ke * ratio)), "N/m")
llew = absolute_stability(LoopSpec.from_options(params, controller=PartialFeedforward.name))
print(f"transparency bandwidth (±{tr.tolerance_db:g} dB) {tr.bandwidth_rad_s:.4g} rad/s; "
      f"min eta {llew.min_eta:.3g} at {llew.omega_min_eta_rad_s:.3g} rad/s: "
      f"absolutely stable {llew.absolutely_stable}")
print("Measurement fields:", [f.name for f in dataclasses.fields(Measurement)])

rate_hz, duration_s, force_N = 10_000.0, 1.0, 1.0  # paper gains need > 5.3 kHz
ref = simulate_1dof(
    LoopSpec.from_options(
        params,
        controller=PartialFeedforward.name,
        rate_hz=rate_hz,
        environment=LinearSpring(ke),
    ),
    Constant(force_N), duration_s=duration_s)
a_env, b_env, _ = Plant1DOF(params).with_environment(ke)  # inputs [fm, fs, fh]
aug = np.zeros((9, 9))
aug[:6, :6], aug[:6, 6:] = a_env, b_env
phi = expm(aug / rate_hz)  # exact ZOH over one tick
ctrl = make_controller(PartialFeedforward.name, params, rate_hz=rate_hz)
x, p_hand = np.zeros(6), [0.0]
for _ in range(ref.t_s.size - 1):
    fm, fs = ctrl.step(Measurement(p=x[P], q1=x[Q1], q2=x[Q2]))  # positions only
    x = phi[:6, :6] @ x + phi[:6, 6:] @ np.array([fm, fs, force_N])
    p_hand.append(x[P])
dev = np.max(np.abs(ref.p_m - p_hand)) / np.max(np.abs(ref.p_m))
print(f"hand loop vs simulate_1dof: max |dp|/max |p| = {dev:.1e} over {ref.t_s.size - 1} "
      f"ticks at {rate_hz:g} Hz")

fig = Figure(figsize=(6.4, 4.0), layout="constrained")
ax = fig.add_subplot()
ax.plot(ref.t_s, ref.p_m * 1e3, label="simulate_1dof p")
ax.plot(ref.t_s, np.array(p_hand) * 1e3, "--", label="hand loop p")
ax.set(xlabel="time t [s]", ylabel="master position p [mm]", title=PartialFeedforward.name)
ax.legend()
fig.savefig(out / "one_dof_custom_controller.png", dpi=90)
print(f"wrote {out / 'one_dof_custom_controller.png'}")
