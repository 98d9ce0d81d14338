"""Static Cosserat rod (paper Sec. IV-C, eqs. 14-18) as a cantilever under a tip load.

A straight rod along z with the paper's K = diag(300, 300, 300) N.mm^2 = 3e-4 N.m^2
(eq. 14), L = 50 mm, clamped at the base, dead tip force F along x (base frame):

* small load: tip deflection against Euler-Bernoulli's F L^3 / (3 EI) and tip slope
  against F L^2 / (2 EI) (their error is O(alpha^2), alpha = F L^2 / EI);
* large load, alpha = 2: tip deflection against the elastica of Bisshopp & Drucker
  (1945), evaluated here with scipy's elliptic integrals;
* the paper's one-pass approximation (load expressed in the unloaded tip frame, one
  tip-to-base integration) against the exact solve, at both loads (docs/rod.md).
"""

import numpy as np
from _common import check, output_dir
from matplotlib.figure import Figure
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

from flexteleop.mechanics.rod import Rod, solve_rod


def elastica_deflection(alpha: float) -> float:
    """Tip deflection / L of the elastica (Bisshopp & Drucker 1945), k^2 = (1 + sin t0)/2."""
    def phi1(t0: float) -> float:
        return np.arcsin(1.0 / np.sqrt(1.0 + np.sin(t0)))

    t0 = brentq(lambda t: ellipk((1 + np.sin(t)) / 2) - ellipkinc(phi1(t), (1 + np.sin(t)) / 2)
                - np.sqrt(alpha), 1e-12, np.pi / 2 - 1e-12, xtol=1e-15)
    m = (1 + np.sin(t0)) / 2
    return 1.0 - 2.0 / np.sqrt(alpha) * (ellipe(m) - ellipeinc(phi1(t0), m))


out = output_dir(__doc__)  # --out DIR (kept), or a temporary folder removed at exit

L, EI = 0.05, 3e-4  # m, N.m^2
rod = Rod.straight(L, [EI, EI, EI], n_nodes=100)
fig = Figure(figsize=(6.0, 4.5), layout="constrained")
ax = fig.add_subplot()
for alpha in (0.01, 2.0):
    F = alpha * EI / L**2  # N
    exact = solve_rod(rod, [F, 0.0, 0.0])  # tip force in the base frame, method="exact"
    one = solve_rod(rod, [F, 0.0, 0.0], method="one_pass")
    dx = exact.tip_position[0]
    if alpha < 0.1:
        check(f"alpha={alpha:g} tip deflection", dx, F * L**3 / (3 * EI), "m")
        slope = np.arctan2(exact.tip_rotation[0, 2], exact.tip_rotation[2, 2])
        check(f"alpha={alpha:g} tip slope", slope, F * L**2 / (2 * EI), "rad")
    else:
        check(f"alpha={alpha:g} tip deflection (elastica)", dx, L * elastica_deflection(alpha),
              "m")
    gap = np.linalg.norm(one.tip_position - exact.tip_position)
    print(f"  F = {F:.4g} N: exact {exact.iterations} Newton iterations (residual "
          f"{exact.residual:.1e} rad); one pass off by {gap:.3g} m = {gap / dx:.1e} of the "
          f"deflection (frame error {one.residual:.3g} rad)")
    for sol, style in ((exact, "-"), (one, "--")):
        ax.plot(sol.positions[:, 0] * 1e3, sol.positions[:, 2] * 1e3, style,
                label=f"alpha = {alpha:g}, {sol.method}")
ax.set(xlabel="x [mm]", ylabel="z [mm]", aspect="equal", title="cantilever, tip force along x")
ax.legend(fontsize=8)
fig.savefig(out / "rod_cantilever.png", dpi=90)
print(f"wrote {out / 'rod_cantilever.png'}")
