"""Concentric tube pair: forward kinematics -> closed-form inverse, both branches, limits.

The tube pair of the paper's Sec. IV-E (our reading, docs/ctr-kinematics.md: two
balanced tubes, EI = 1.5e-4 N.m^2, precurvature 15 1/m, length 100 mm). Shows

* eq. (12) + moment balance: kappa = a [-sin t1, cos t1] + b [-sin t2, cos t2], and the
  arc of eq. (13): tip r = (1 - cos k l)/k, z = sin(k l)/k, against forward_kinematics;
* inverse_kinematics: two branches t1 - t2 = +-gamma, cos gamma = (k^2 - a^2 - b^2)/(2ab),
  each mapped back by FK onto the target (round trip);
* unreachable targets: the reason, and the nearest reachable point against its
  analytic value (fully extended on the axis; on the maximum-curvature circle).
"""

import numpy as np
from _common import check as _check
from _common import output_dir
from matplotlib.figure import Figure

from flexteleop import UnreachableTargetError
from flexteleop.mechanics.tubes.pair import (
    TubePair,
    backbone,
    forward_kinematics,
    inverse_kinematics,
)


def check(label: str, measured: float, analytic: float, unit: str) -> None:  # in SI units
    _check(label, measured, analytic, unit, kind="abs", digits=12)


out = output_dir(__doc__)  # --out DIR (kept), or a temporary folder removed at exit

pair = TubePair.paper_sec4e()
a, b = pair.curvature_weights  # 1/m
t1, t2, ext = joints = np.array([0.9, -0.3, 0.06])  # rad, rad, m
kappa = a * np.array([-np.sin(t1), np.cos(t1)]) + b * np.array([-np.sin(t2), np.cos(t2)])
k = np.linalg.norm(kappa)
tip = forward_kinematics(pair, joints).position
check("FK tip radius", np.hypot(tip[0], tip[1]), (1 - np.cos(k * ext)) / k, "m")
check("FK tip z", tip[2], np.sin(k * ext) / k, "m")
gamma = np.arccos((k**2 - a**2 - b**2) / (2 * a * b))
res = inverse_kinematics(pair, tip, reference=joints)
for i, sol in enumerate(res.solutions_rad_m):
    d = np.angle(np.exp(1j * (sol[0] - sol[1])))  # t1 - t2 wrapped to (-pi, pi]
    check(f"IK branch {i} |t1 - t2|", abs(d), gamma, "rad")
    err = np.linalg.norm(forward_kinematics(pair, sol).position - tip)
    print(f"  joints {np.round(sol, 6)} -> FK round-trip error {err:.1e} m")

R = 1.0 / pair.curvature_range[1]  # radius of the tightest arc, m
centre = np.array([R, 0.0, 0.0])
cases = {"too long": (np.array([0.0, 0.0, 0.15]), np.array([0.0, 0.0, pair.limits.length_max])),
         "too curved": (np.array([0.02, 0.0, 0.02]), None)}
fig = Figure(figsize=(4.5, 6.5), layout="constrained")
ax = fig.add_subplot()
for name, (target, nearest) in cases.items():
    if nearest is None:  # closest point of the circle of radius R around `centre`
        nearest = centre + R * (target - centre) / np.linalg.norm(target - centre)
    try:
        inverse_kinematics(pair, target)
    except UnreachableTargetError as e:
        print(f"{name}: UnreachableTargetError reason={e.reason!r}")
    near = inverse_kinematics(pair, target, nearest=True)
    check(f"{name} nearest distance", near.error_m, np.linalg.norm(target - nearest), "m")
    check(f"{name} |nearest - analytic point|", np.linalg.norm(near.achieved_m - nearest), 0.0,
          "m")
    ax.plot(*target[[0, 2]] * 1e3, "kx")
    ax.plot(*near.achieved_m[[0, 2]] * 1e3, "o", label=f"nearest reachable ({name})")
L, kk = pair.limits.length_max, np.linspace(1e-9, 1.0 / R, 60)
for x, z in (((1 - np.cos(kk * L)) / kk, np.sin(kk * L) / kk),  # l = L, k in [0, kmax]
             (R * (1 - np.cos(kk * L)), R * np.sin(kk * L))):  # k = kmax, l <= L
    ax.plot(x * 1e3, z * 1e3, "k:", lw=0.8)
bb = backbone(pair, res.solutions_rad_m[0], n_nodes=50).positions
ax.plot(bb[:, 0] * 1e3, bb[:, 2] * 1e3, label="backbone, IK branch 0")
ax.set(xlabel="x [mm]", ylabel="z [mm]", aspect="equal", title="targets (x), workspace edge (:)")
ax.legend(fontsize=8, loc="lower right")
fig.savefig(out / "ctr_kinematics.png", dpi=90)
print(f"wrote {out / 'ctr_kinematics.png'}")
