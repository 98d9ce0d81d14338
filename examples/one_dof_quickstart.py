"""Quick start: the paper's Fig. 3 (proposed) and Fig. 4 (conventional) 1-DOF runs.

Simulates the flexible 1-DOF teleoperator of Secs. II-III with the paper's parameters,
fh = 2 sin(pi t) N pressing on a ke = 500 N/m spring, and prints

* the transmitted stiffness kt = fh/p at steady state (constant 1 N push) against
  eq. (8)'s 1/kt = 1/kc1 + 1/(ke (1 + kl/kc3)) (proposed) and the conventional
  controller's 1/kt = 1/kc1 + 1/kl + 1/ke (reading note 5);
* the force ratio fh/(-fe) against eq. (8)'s 1 + kl/kc3 (conventional: 1);
* the Fig. 3/4 slope of fh against p at 0.5 Hz against Re Zt(j pi) from the frequency
  response (docs/teleop-1dof.md: 0.5 Hz is not quasi-static, so slope < kt).

SI units throughout; the PNG shows mm. Run: python examples/one_dof_quickstart.py
"""

import math

from _common import check, output_dir
from matplotlib.figure import Figure

from flexteleop.onedof import LinearSpring, LoopSpec, Sinusoid, TeleoperatorParams, simulate_1dof
from flexteleop.onedof.analysis import transmitted_impedance
from flexteleop.onedof.analysis.force_displacement import force_displacement
from flexteleop.onedof.analysis.steady_state import measured_stiffness
from flexteleop.plotting.onedof_teleop import plot_force_displacement

out = output_dir(__doc__)  # --out DIR (kept), or a temporary folder removed at exit

params = TeleoperatorParams.paper()  # Sec. III values, SI (kc1 = 5000 N/m, kl = 200 N/m, ...)
g, kl, ke = params.gains, params.slave.kl, 500.0
env, fh = LinearSpring(ke), Sinusoid(amplitude=2.0, frequency_hz=0.5)  # fh = 2 sin(pi t) N
formulas = {
    "proposed": (1.0 / (1.0 / g.kc1 + 1.0 / (ke * (1.0 + kl / g.kc3))), 1.0 + kl / g.kc3),
    "conventional": (1.0 / (1.0 / g.kc1 + 1.0 / kl + 1.0 / ke), 1.0),
}
fig = Figure(figsize=(11.0, 4.2), layout="constrained")
for ax, (name, (kt, ratio)) in zip(fig.subplots(1, 2), formulas.items(), strict=True):
    static = measured_stiffness(
        LoopSpec.from_options(params, controller=name, environment=env), force_N=1.0
    )
    check(f"{name} kt static", static.kt_N_per_m, kt, "N/m")
    check(f"{name} force ratio fh/(-fe)", static.force_ratio, ratio, "1")

    run = simulate_1dof(
        LoopSpec.from_options(params, controller=name, environment=env),
        fh, duration_s=24.0)
    fd = force_displacement(run, t_start_s=12.0)  # 6 whole periods after the transient
    zt = transmitted_impedance(LoopSpec.from_options(params, controller=name), [fh.omega], ke=ke)[0]
    check(f"{name} Fig. slope fh/p at 0.5 Hz", fd.operator_slope_N_per_m, zt.real, "N/m")
    plot_force_displacement(fd, ax, kt_analytic_N_per_m=kt,
                            title=f"{name} (paper Fig. {3 if name == 'proposed' else 4})")

print(f"proposed kt/ke = {formulas['proposed'][0] / ke:.3f} (> 1: the operator feels a "
      f"stiffer tissue); conventional kt/kl = {formulas['conventional'][0] / kl:.3f} (< 1)")
print(f"0.5 Hz vs slave pole kc3/kc4 = {g.kc3 / g.kc4:g} rad/s (pi rad/s is "
      f"{math.pi / (g.kc3 / g.kc4):.1f}x faster): why the slope is below kt")
path = out / "one_dof_quickstart.png"
fig.savefig(path, dpi=90)
print(f"wrote {path}")
