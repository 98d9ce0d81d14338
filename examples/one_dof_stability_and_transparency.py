"""Transparency, Llewellyn's absolute stability and a (kc3, kc4) stability map (1-DOF).

For the proposed (paper eqs. 3-5), conventional (ref. [8]) and feed-forward controllers
with the paper's gains against ke = 500 N/m (docs/analysis-1dof.md):

* Zt(0) = kt against the closed forms 1/kt = 1/kc1 + 1/(ke (1 + kl/kc3)) (eq. 8),
  1/kc1 + 1/kl + 1/ke and 1/kc1 + 1/ke; the +-3 dB transparency bandwidth;
* Llewellyn's eta = 2 Re y11 Re y22 / |y12 y21| - cos(arg y12 y21) from the admittance
  Y, and again from Z = inv(Y) (eta does not depend on the immittance chosen); the
  paper's passivity claim (Sec. II-D) fails for the proposed controller;
* a stability map over (kc3, kc4), with the boundary on one row checked by simulation.
"""

import numpy as np
from _common import check, output_dir

from flexteleop import SimulationDivergedError
from flexteleop.onedof import Constant, LinearSpring, LoopSpec, TeleoperatorParams, simulate_1dof
from flexteleop.onedof.analysis import (
    absolute_stability,
    stability_map,
    transparency,
    twoport_response,
)
from flexteleop.plotting.onedof_analysis import new_figure, plot_stability_map


def eta(P: np.ndarray) -> float:  # Llewellyn's eta of a 2x2 immittance matrix
    prod = P[0, 1] * P[1, 0]
    return float((2.0 * P[0, 0].real * P[1, 1].real - prod.real) / abs(prod))


out = output_dir(__doc__)  # --out DIR (kept), or a temporary folder removed at exit

params, ke, w1 = TeleoperatorParams.paper(), 500.0, 1.0  # w1: probe frequency, rad/s
g, kl = params.gains, params.slave.kl
kt_formula = {"proposed": 1 / (1 / g.kc1 + 1 / (ke * (1 + kl / g.kc3))),
              "conventional": 1 / (1 / g.kc1 + 1 / kl + 1 / ke),
              "feedforward": 1 / (1 / g.kc1 + 1 / ke)}
for name, kt in kt_formula.items():
    tr = transparency(LoopSpec.from_options(params, controller=name), ke=ke)
    check(f"{name} Zt(0)", tr.kt_dc_N_per_m, kt, "N/m")
    ab = absolute_stability(LoopSpec.from_options(params, controller=name))
    Y = twoport_response(LoopSpec.from_options(params, controller=name), [w1]).Y[0]
    check(f"{name} eta({w1:g} rad/s) from Z", eta(np.linalg.inv(Y)), eta(Y), "1")
    print(f"  bandwidth {tr.bandwidth_rad_s:.3f} rad/s, closed loop stable {tr.stable}, "
          f"absolutely stable {ab.absolutely_stable}, eta_min {ab.min_eta:.3g}, "
          f"violations {[(round(a, 3), round(b, 3)) for a, b in ab.violations]} rad/s")

smap = stability_map(
    LoopSpec.from_options(params, controller="proposed"),
    ("kc3", np.logspace(2, 5, 31)),
    ("kc4", np.logspace(-1, 3, 41)),
    ke=ke,
    n_omega=100,
)
j = int(np.argmin(np.abs(smap.y_values - 2.0)))  # the row kc4 ~ 2 N.s/m
kc4, k_star = smap.y_values[j], smap.x_values[np.nonzero(~smap.stable[j])[0][0]]
print(f"map: stable fraction {smap.stable_fraction:.3f}; absolutely stable points "
      f"{int(smap.absolutely_stable.sum())}; row kc4 = {kc4:.3g}: first unstable kc3 = "
      f"{k_star:.4g} N/m")
for factor in (0.75, 1.3):
    trial = params.with_overrides({"kc3": factor * k_star, "kc4": kc4})
    try:
        r = simulate_1dof(
            LoopSpec.from_options(trial, environment=LinearSpring(ke)),
            Constant(1.0), duration_s=10.0)
        dev = np.abs(r.p_m - r.p_m[-1000:].mean())
        growth = dev[-1000:].max() / dev[1000:2000].max()  # last second / second one
    except SimulationDivergedError:
        growth = np.inf
    print(f"simulation at kc3 = {factor:g} k*: growth ratio {growth:.3g} "
          f"({'decays' if growth < 1 else 'grows'})")

fig, ax = new_figure(1, figsize=(5.5, 4.5))
plot_stability_map(smap, ax, marks=[(g.kc3, g.kc4, "paper")])
fig.savefig(out / "one_dof_stability_map.png", dpi=90)
print(f"wrote {out / 'one_dof_stability_map.png'}")
