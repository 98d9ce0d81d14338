"""A three-tube, five-joint concentric tube robot with torsion (the shipped `fig5` robot).

`TubeRobot.from_toml("fig5")` (src/flexteleop/robots/fig5.toml, docs/tubes.md): tubes
innermost first, joints [alpha_1, alpha_2, alpha_3, beta_1, beta_23] (rad, then m; tubes 2
and 3 translate together). Shows

* aligned and unloaded (every alpha = 0): no tube twists, and the backbone is a chain of
  planar arcs in the x-z plane, of curvature k(s) = sum EI_i kappa_i(s) / sum EI_i over
  the tubes present at s (Rucker et al. 2010, eq. (10) with w_i = (0, kappa_i)); the
  tip against that closed form, integrated arc by arc in this script;
* loaded (a 0.06 N tip force, rotated joints): the loaded joint Jacobian (implicit
  function theorem in the solver) against central differences of full solves, and the
  tip compliance times a small force +-dF against half the difference of the two loaded
  tips (the second-order terms cancel);
* the Jacobi stability verdict and margin (min det U(s), 1 at the tip), over a sweep of
  tube 2 against tubes 1 and 3, and the outer pair's design number
  sqrt(c) L_s tan(sqrt(c) L_c) < 1 (snap-free, docs/tubes.md);
* a PNG: both backbones in 3-D, each tube drawn where it is present; the margin sweep.

SI units; the PNG shows mm. The first run compiles the solver (numba, up to a minute).
"""

import numpy as np
from _common import check, output_dir
from matplotlib.figure import Figure

from flexteleop.mechanics.tubes.torsional import TubeRobot

out = output_dir(__doc__)  # --out DIR (kept), or a temporary folder removed at exit

robot = TubeRobot.from_toml("fig5")
print(f"robot {robot.name}: {robot.n_tubes} tubes, joints {robot.joint_names}")
group_beta = np.array([-0.15, -0.12])  # m: tube 1 exposed 150 mm, tubes 2-3 80 mm
beta = robot.tube_translations(group_beta)  # per group -> per tube

# --- aligned, unloaded: planar piecewise-constant curvature -------------------------------
aligned = robot.solve(np.zeros(robot.n_tubes), beta)
EI = np.array([t.bending_stiffness for t in robot.tubes])  # N.m^2
events = {0.0}  # every s >= 0 where the set of tubes or their precurvature changes
pieces = []  # (start, end, kappa) of each tube's precurved sections, base frame s (m)
for t, b in zip(robot.tubes, beta, strict=True):
    events.add(b + t.length_m)
    for a0, a1, (ux, uy) in zip(*t.section_table(), strict=True):
        if ux != 0.0:
            raise SystemExit("the closed form below assumes precurvature in one plane")
        pieces.append((b + a0, b + a1, uy))
        events.update((b + a0, b + a1))
tip_s = beta[0] + robot.tubes[0].length_m
s_nodes = np.array(sorted(e for e in events if 0.0 <= e <= tip_s))
phi, x, z = 0.0, 0.0, 0.0  # tangent angle from +z towards +x (rad), tip position (m)
for s0, s1 in zip(s_nodes[:-1], s_nodes[1:], strict=True):
    mid = 0.5 * (s0 + s1)
    present = np.array([b <= mid <= b + t.length_m for t, b in zip(robot.tubes, beta,
                                                                    strict=True)])
    kap = np.zeros(robot.n_tubes)
    for i, t in enumerate(robot.tubes):
        for a0, a1, (_, uy) in zip(*t.section_table(), strict=True):
            if beta[i] + a0 <= mid <= beta[i] + a1:
                kap[i] = uy
    k = np.sum(EI * kap * present) / np.sum(EI * present)  # 1/m
    phi1 = phi + k * (s1 - s0)
    if k == 0.0:
        x, z = x + np.sin(phi) * (s1 - s0), z + np.cos(phi) * (s1 - s0)
    else:  # exact integral of (sin phi, cos phi) over an arc
        x, z = x + (np.cos(phi) - np.cos(phi1)) / k, z + (np.sin(phi1) - np.sin(phi)) / k
    phi = phi1
check("aligned tip x (piecewise arcs)", aligned.tip_position_m[0], x, "m", kind="abs")
check("aligned tip y (planar)", aligned.tip_position_m[1], 0.0, "m", kind="abs")
check("aligned tip z (piecewise arcs)", aligned.tip_position_m[2], z, "m", kind="abs")
twist = np.max(np.abs(aligned.tube_torsions_rad_per_m))
print(f"  aligned: max tube torsion {twist:.1e} rad/m (no twist), tip tangent angle "
      f"{np.degrees(phi):.2f} deg")

# --- loaded: joint Jacobian and compliance ------------------------------------------------
alpha = np.array([0.3, 0.5, 3.0])  # rad
force = np.array([0.03, 0.05, -0.02])  # N, base frame, dead


def tip(joints: np.ndarray, f: np.ndarray = force) -> np.ndarray:
    n = robot.n_tubes
    return robot.solve(joints[:n], robot.tube_translations(joints[n:]), tip_force_N=f
                       ).tip_position_m


q = np.concatenate([alpha, group_beta])
sol = robot.solve(alpha, beta, tip_force_N=force)
J = sol.joint_jacobian[:3]  # (3, 5) tip position rows: m/rad, m/m
h = 1e-5  # rad or m: central differences, truncation O(h^2) ~ 1e-10 of the entries
J_fd = np.column_stack([(tip(q + h * e) - tip(q - h * e)) / (2 * h) for e in np.eye(q.size)])
check("joint Jacobian max |J - J_fd| / max |J|", np.max(np.abs(J - J_fd)) / np.max(np.abs(J)),
      0.0, "1", kind="abs")
print("  J [m/rad | m/m] =\n" + np.array2string(J, precision=5, suppress_small=True))
dF = np.array([4e-4, -3e-4, 0.0])  # N, small: alpha = |dF| L^2 / EI_1 ~ 4e-3
C = sol.compliance[:3, :3]  # m/N, tip position per tip force
half_diff = 0.5 * (tip(q, force + dF) - tip(q, force - dF))
check("compliance |C dF| vs loaded deflection", np.linalg.norm(half_diff),
      np.linalg.norm(C @ dF), "m")
check("compliance direction |C dF - deflection|", np.linalg.norm(C @ dF - half_diff), 0.0, "m",
      kind="abs")

# --- stability --------------------------------------------------------------------------
t2, t3 = robot.tubes[1], robot.tubes[2]
c = (1 + t2.poisson_ratio) * t2.sections[-1].precurvature_per_m[1] \
    * t3.sections[-1].precurvature_per_m[1]  # 1/m^2 (Dupont 2010; Gilbert 2016)
Lc = t2.sections[-1].length_m
Ls = t2.length_m - Lc  # straight part behind the precurved one (transmission + exposed)
design = np.sqrt(c) * Ls * np.tan(np.sqrt(c) * Lc)
print(f"loaded: stable {sol.stable}, stability margin {sol.stability_margin:.4f} "
      f"(aligned: stable {aligned.stable}, margin {aligned.stability_margin:.4f}); outer pair "
      f"design number sqrt(c) Ls tan(sqrt(c) Lc) = {design:.3f} (< 1: snap-free pair)")
# Turning tube 2 against tubes 1 and 3 opposes their precurvatures. The margin is the
# smallest det U(s): it stays 1 (the tip value) while det U >= 1 along the backbone, then
# falls as tube 2 nears opposition, and stays > 0 (no conjugate point: no snap).
sweep = np.linspace(0.0, np.pi, 13)  # rad, alpha_2 with alpha_1 = alpha_3 = 0
margins = [robot.solve([0.0, a2, 0.0], beta, tip_force_N=force) for a2 in sweep]
for a2, m in zip(sweep, margins, strict=True):
    print(f"  alpha_2 {a2:.3f} rad: stable {m.stable}, margin {m.stability_margin:.4f}")
print(f"  loaded tip {np.round(sol.tip_position_m * 1e3, 3)} mm, "
      f"moved {np.linalg.norm(sol.tip_position_m - tip(q, np.zeros(3))) * 1e3:.3f} mm by "
      f"|F| = {np.linalg.norm(force):.3f} N")

fig = Figure(figsize=(11.0, 6.0), layout="constrained")
ax = fig.add_subplot(1, 2, 1, projection="3d")
for s_, style, label in ((aligned, ":", "aligned, unloaded"), (sol, "-", "rotated, loaded")):
    p = s_.positions_m * 1e3
    for i in reversed(range(robot.n_tubes)):  # outer (thick) first, inner on top
        m = s_.tube_present[:, i]
        ax.plot(p[m, 0], p[m, 1], p[m, 2], style, lw=1.0 + 1.5 * i, color=f"C{i}",
                label=f"tube {i + 1}, {label}")
tip_mm = sol.tip_position_m * 1e3
ax.quiver(*tip_mm, *(force / np.linalg.norm(force) * 20.0), color="k", label="tip force")
ax.set(xlabel="x [mm]", ylabel="y [mm]", zlabel="z [mm]", title="fig5 robot backbones")
ax.set_aspect("equal")
ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(-0.25, 1.0))
ax2 = fig.add_subplot(1, 2, 2)
ax2.plot(sweep, [m.stability_margin for m in margins], "o-")
ax2.axhline(0.0, color="k", lw=0.8)
ax2.set(xlabel="alpha_2 [rad] (alpha_1 = alpha_3 = 0)", ylabel="stability margin min det U [1]",
        title="Jacobi stability margin (> 0: stable)", ylim=(-0.05, 1.05))
fig.savefig(out / "tubes_fig5_robot.png", dpi=90)
print(f"wrote {out / 'tubes_fig5_robot.png'}")
