"""The paper's Fig. 11: a CTR tip following a sudden master step, z 42 -> 50 mm (Sec. IV-E).

Position exchange for the concentric tube robot (eq. 19 plus the rod model of Fig. 9):
the slave solves the Cosserat rod (eqs. 14-18) loaded with -fs and moves its joints to
the closed-form IK of the deflected tip. Setup as `flexteleop reproduce fig11`
(docs/ctr-teleop.md): TubePair.paper_sec4e(), CtrGains.paper_sec4e(), ideal position
master, massless joints, 1 kHz, noise-free shape sensor with 21 stations, 1.5 s.

Prints the final tip error and the settling time (|p - q| within 2 % of the step), and
checks the final joints against the arc through the target (eq. 13 inverted):
phi = 2 atan2(r, z), k = 2 r / c^2, l = c / sinc(phi/2) with c = |target|, and for the
balanced pair t1 = -t2 = arccos(k / kappa_bar).
"""

import numpy as np
from _common import check as _check
from _common import output_dir
from matplotlib.figure import Figure

from flexteleop.ctr import (
    BackboneShapeSensor,
    CtrGains,
    CtrSlave,
    PositionExchangeCtrController,
    PositionSourceMaster,
    settling_time,
    simulate_ctr_teleop,
    step_trajectory,
)
from flexteleop.mechanics.tubes.pair import (
    PAPER_SEC4E_INITIAL_JOINTS,
    PAPER_SEC4E_TARGET_Z,
    TubePair,
)
from flexteleop.plotting.ctr import plot_tip_z


def check(label: str, measured: float, analytic: float, unit: str) -> None:  # in SI units
    _check(label, measured, analytic, unit, kind="abs")


out = output_dir(__doc__)  # --out DIR (kept), or a temporary folder removed at exit

pair = TubePair.paper_sec4e()
slave = CtrSlave(pair, np.asarray(PAPER_SEC4E_INITIAL_JOINTS), n_nodes=41)  # tip z = 42 mm
q0 = slave.state().tip
target = np.array([q0[0], q0[1], PAPER_SEC4E_TARGET_Z])  # master jumps at t = 0
master = PositionSourceMaster(step_trajectory(q0, target, 0.0))
controller = PositionExchangeCtrController(pair, CtrGains.paper_sec4e(), rate_hz=1000.0)
res = simulate_ctr_teleop(slave, BackboneShapeSensor(21, seed=0), master, controller, 1.5)

step = np.linalg.norm(target - q0)
t_settle = settling_time(res.t_s, res.tip_error_m, 0.0, 0.02 * step)
print(f"step {step * 1e3:.3f} mm; final tip error {res.tip_error_m[-1]:.3e} m; settling time "
      f"(2 % band) {t_settle:.3f} s; {res.message}")
r, c = np.hypot(target[0], target[1]), np.linalg.norm(target)
phi, k = 2 * np.arctan2(r, target[2]), 2 * r / c**2
check("final extension l", res.joints_rad_m[-1, 2], c / np.sinc(phi / 2 / np.pi), "m")
check("final theta1", res.joints_rad_m[-1, 0], np.arccos(k / pair.tube1.precurvature), "rad")
check("final theta2", res.joints_rad_m[-1, 1], -np.arccos(k / pair.tube1.precurvature), "rad")
check("final tip z", res.tip_position_m[-1, 2], PAPER_SEC4E_TARGET_Z, "m")

fig = Figure(figsize=(6.4, 4.2), layout="constrained")
plot_tip_z(res, fig.add_subplot())
fig.savefig(out / "ctr_free_space_step.png", dpi=90)
print(f"wrote {out / 'ctr_free_space_step.png'}")
