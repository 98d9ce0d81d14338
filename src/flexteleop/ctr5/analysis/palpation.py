"""3-D palpation with the ctr5 teleoperator: felt stiffness along a scan of a tissue with
a stiff inclusion (figure ``ctr5-palpation``).

Tissue: the conservative (energy-based) plane of :mod:`flexteleop.spatial.environment`,
``U = ½ k(x_s) d²``, ``f = −∇U`` (normal spring plus the tangential part where ``k``
varies), with :class:`~flexteleop.spatial.environment.InclusionStiffness`; the 5-DOF plant
solves the full 3-D contact fixed point ``f = −∇U(tip(f))`` (``ctr5.plant``).

Felt stiffness: the measure of the tube-pair palpation,
:func:`flexteleop.spatial.palpation.felt_stiffness` — central differences of the
steady-state operator force ``fh = −fs`` at master offsets ``±δ`` and ``±δ/2`` along the
normal and one Richardson step, with ``|value − D(δ/2)|`` as its error estimate — on
steady states reached by **simulation** (the 5-DOF rest state is not unique: the two
null-space joint modes are marginal, so the state the loop actually reaches is used):
one continuous run per controller, the master (ideal position source) pressed ``depth``
past the surface above each site, held ``t_settle``, then at ``p ± δ n``, ``p ± δ/2 n``
for ``t_probe`` each, then moved on to the next site (the tip slides on the frictionless
tissue). The force of a phase is taken from the means ``w0 … w3`` of ``fs`` over its
last four windows of ``n_avg`` ticks, extrapolated to rest by Aitken's Δ² on the last
three (one dominant exponential mode — the slow axial one —, ratio ``r = Δ2·n / Δ1·n``
per window, accepted for ``0 <= r < 0.9``; a phase whose force changes by at most
1e-6 N per window counts as settled): ``w3 + Δ3 r / (1 − r)``. The **drift** of a
site is the difference between the felt stiffness from this extrapolation and from the
same one a window earlier (``w0 … w2``): the error estimate of the extrapolation. A
site's felt stiffness is **converged** when the Richardson error estimate and the drift
are each within 5 % (+ 0.1 N/m) — the tube-pair ``reliable`` criterion — and every probe
phase decays (``0 <= r < 0.9``); detection, contrast and localisation use converged sites
only
(:class:`~flexteleop.spatial.palpation.PalpationScan`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flexteleop._validation import (
    as_finite_array,
    as_vector,
    check_count,
    check_positive,
    unit_vector,
)
from flexteleop.core.reprs import short_repr
from flexteleop.ctr5.analysis.stability import lateral_normal
from flexteleop.errors import ParameterError
from flexteleop.mechanics.tubes.torsional import TubeRobot
from flexteleop.spatial.environment import PlaneTissue, StiffnessMap
from flexteleop.spatial.interfaces import Array
from flexteleop.spatial.master import PositionSourceMaster
from flexteleop.spatial.palpation import FeltStiffness, PalpationScan, felt_stiffness

__all__ = ["Ctr5PalpationScan", "palpation_scan5", "scan_geometry"]

#: Offsets of the probe phases, in units of δ (the order :func:`felt_stiffness` asks).
_PROBES = (1.0, -1.0, 0.5, -0.5)


def scan_geometry(robot: TubeRobot, theta0: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(tip q0 (m), outward normal n, scan direction u ⟂ n) at joints ``theta0``, base
    frame; n = :func:`~flexteleop.ctr5.analysis.stability.lateral_normal`, u = n × t."""
    from flexteleop.ctr5.plant import Ctr5Slave

    sl = Ctr5Slave(robot, theta0)
    q0 = sl.backbone().positions[-1].copy()
    n = lateral_normal(sl.backbone().rotations[-1][:, 2])
    u = np.cross(n, sl.backbone().rotations[-1][:, 2])
    return q0, n, u / np.linalg.norm(u)


@short_repr
@dataclass(frozen=True)
class Ctr5PalpationScan:
    """Result of :func:`palpation_scan5` for one controller.

    Attributes
    ----------
    scan : PalpationScan
        Felt stiffness per site (``felt``, ``reliable`` = converged), contrast,
        detection (Weber fraction), localisation (``located_at``, m along the scan),
        ``force_ratio`` = ``fs·n / fe·n`` at the pressed steady state (1). Not checked
        for bistability (``bistable`` all False).
    tissue_stiffness_N_per_m : ndarray, shape (k,)
        Local tissue stiffness at the steady contact point of each site, N/m.
    drift_N_per_m : ndarray, shape (k,)
        Error estimate of the extrapolation to rest (module docstring), N/m.
    converged : ndarray of bool, shape (k,)
        The felt stiffness converged (module docstring).
    tip_force_N : ndarray, shape (k, 3)
        Tissue force at the pressed steady state, N.
    master_force_N : ndarray, shape (k, 3)
        ``fs`` there, N.
    depth_m : ndarray, shape (k,)
        Tip penetration there, m.
    """

    scan: PalpationScan
    tissue_stiffness_N_per_m: Array
    drift_N_per_m: Array
    converged: np.ndarray
    tip_force_N: Array
    master_force_N: Array
    depth_m: Array

    @property
    def felt_N_per_m(self) -> Array:
        """Felt normal stiffness per site, N/m."""
        return self.scan.stiffness

    @property
    def uncertainty_N_per_m(self) -> Array:
        """Richardson error estimate per site, N/m."""
        return self.scan.uncertainty


def palpation_scan5(robot: TubeRobot, theta0: ArrayLike, sites: ArrayLike, normal: ArrayLike,
                    stiffness: StiffnessMap | float, controller: str, *,
                    center: ArrayLike | None = None, depth: float = 1.5e-3,
                    delta: float = 4e-4, t_settle: float = 0.2, t_probe: float = 0.1,
                    t_first: float | None = None, n_avg: int = 10,
                    options: dict[str, Any] | None = None) -> Ctr5PalpationScan:
    """Press at each site with ``controller`` and measure the felt stiffness (module
    docstring).

    Parameters
    ----------
    robot : TubeRobot
        Plant and the controller's model.
    theta0 : array_like, shape (J,)
        Joints near the first site (IK start), rad and m.
    sites : array_like, shape (k, 3)
        Surface points in scan order, m (on the plane ``sites[0]``, ``normal``).
    normal : array_like, shape (3,)
        Outward surface normal.
    stiffness : float or StiffnessMap
        Tissue stiffness, N/m.
    controller : {"proposed", "conventional"}
        :class:`~flexteleop.ctr5.controllers.Ctr5PositionExchange` or
        :class:`~flexteleop.ctr5.controllers.Ctr5Conventional` (default gains, 1 kHz).
    center : array_like, shape (3,), optional
        Inclusion centre for the offsets along the scan, m (default the first site).
    depth : float
        Master press depth past the surface, m.
    delta : float
        Coarse probe step δ, m.
    t_settle, t_probe : float
        Hold time at each site's press point and at each probe offset, s.
    t_first : float, optional
        Hold at the first site (the approach from 0.2 mm off the surface), default
        ``2 t_settle``.
    n_avg : int
        Ticks averaged at the end of each phase.
    options : dict, optional
        Keyword arguments of the controller (e.g. ``model_load="plus_fs"``).

    Raises
    ------
    SimulationDivergedError
        The scan's run diverged, or the run-health monitor stopped it (diverging or
        oscillating: :mod:`flexteleop.spatial.health`), naming the verdict and the time.
    """
    from flexteleop.ctr5.plant import Ctr5Slave
    from flexteleop.ctr5.simulate import simulate_ctr5_teleop
    from flexteleop.spatial.controllers import Ctr5Conventional, Ctr5PositionExchange
    from flexteleop.spatial.sensor import TubeShapeSensor

    pts = as_finite_array("sites", sites, (None, 3))
    if len(pts) == 0:
        raise ParameterError("sites", "must hold at least one site")
    n = unit_vector("normal", normal)
    d = check_positive("depth", depth)
    dl = check_positive("delta", delta)
    ts, tp = check_positive("t_settle", t_settle), check_positive("t_probe", t_probe)
    tf = 2.0 * ts if t_first is None else check_positive("t_first", t_first)
    if controller not in ("proposed", "conventional"):
        raise ParameterError("controller", f'must be "proposed" or "conventional", got '
                             f"{controller!r}")
    n_avg = check_count("n_avg", n_avg, 2)
    k = len(pts)
    c = pts[0] if center is None else as_vector("center", center, 3)
    ik = Ctr5PositionExchange(robot, max_step=0.2)
    th, _, _ = ik.solve_ik(pts[0] + 2e-4 * n, as_vector("theta0", theta0, robot.n_joints),
                           tol=1e-8)
    env = PlaneTissue(pts[0], n, stiffness)
    slave = Ctr5Slave(robot, th, environment=env)
    opts = dict(options or {})
    ctrl: Any = (Ctr5PositionExchange(robot, **opts) if controller == "proposed"
                 else Ctr5Conventional(robot, **opts))
    # the schedule: (end time, master position, site index, probe index or -1)
    sched: list[tuple[float, Array, int, int]] = []
    t = 0.0
    for i, pt in enumerate(pts):
        press = pt - d * n
        t += tf if i == 0 else ts
        sched.append((t, press, i, -1))
        for j, o in enumerate(_PROBES):
            t += tp
            sched.append((t, press + o * dl * n, i, j))
    ends = np.array([s[0] for s in sched])
    targets = np.array([s[1] for s in sched])

    def traj(time: float) -> Array:
        idx = min(int(np.searchsorted(ends, time, side="right")), len(sched) - 1)
        return np.asarray(targets[idx], dtype=np.float64)

    res = simulate_ctr5_teleop(slave, TubeShapeSensor(5), PositionSourceMaster(traj), ctrl,
                               float(ends[-1]))
    if res.status != "ok":  # a stopped run has no phases left to read
        from flexteleop.errors import SimulationDivergedError

        raise SimulationDivergedError(f"ctr5 palpation scan: {res.health.describe()}",
                                      float(res.t_s[-1]))
    rate = float(ctrl.rate_hz)
    m = int(n_avg)
    if tp * rate < 5 * m or ts * rate < 5 * m:
        raise ParameterError("n_avg", f"4 windows of {m} ticks need t_probe, t_settle >= "
                             f"{5 * m / rate:g} s")

    def aitken(w: list[Array]) -> tuple[Array, bool]:
        d1, d2 = float((w[1] - w[0]) @ n), float((w[2] - w[1]) @ n)
        r = d2 / d1 if d1 != 0.0 else 0.0
        if 0.0 <= r < 0.9:
            return w[2] + (w[2] - w[1]) * (r / (1.0 - r)), True
        return w[2], abs(d2) <= 1e-6     # settled (N; probe force steps are ~1e-4 N)

    fs_ph = np.zeros((len(sched), 3))
    fs_prev = np.zeros((len(sched), 3))
    fe_ph = np.zeros((len(sched), 3))
    q_ph = np.zeros((len(sched), 3))
    decays = np.zeros(len(sched), dtype=bool)
    for s_i, (t_end, _, _, _) in enumerate(sched):
        end = min(int(round(t_end * rate)), res.t_s.size)   # ticks before the switch
        w = [res.master_force_N[end - (4 - a) * m:end - (3 - a) * m].mean(axis=0)
             for a in range(4)]
        (fs_prev[s_i], ok_a), (fs_ph[s_i], ok_b) = aitken(w[:3]), aitken(w[1:])
        decays[s_i] = ok_a and ok_b
        fe_ph[s_i] = res.tip_force_N[end - m:end].mean(axis=0)
        q_ph[s_i] = res.tip_position_m[end - m:end].mean(axis=0)
    felt: list[FeltStiffness | None] = []
    drift = np.zeros(k)
    conv = np.zeros(k, dtype=bool)
    tip = np.zeros((k, 3))
    fe_site = np.zeros((k, 3))
    fs_site = np.zeros((k, 3))
    dep = np.zeros(k)
    k_tis = np.zeros(k)
    for i in range(k):
        rows = [s_i for s_i, s in enumerate(sched) if s[2] == i]
        base = rows[0]
        probe = {sched[s_i][3]: s_i for s_i in rows[1:]}
        press = targets[base]

        def fh(p: Array, probe: dict[int, int] = probe, press: Array = press,
               table: Array = fs_ph) -> Array:
            off = float((np.asarray(p) - press) @ n) / dl
            j = int(np.argmin([abs(off - o) for o in _PROBES]))
            return -table[probe[j]]

        f = felt_stiffness(fh, press, n, dl)
        def fh_prev(p: Array, fh: Any = fh) -> Array:
            return np.asarray(fh(p, table=fs_prev))

        f_prev = felt_stiffness(fh_prev, press, n, dl)
        felt.append(f)
        drift[i] = abs(f.value - f_prev.value)
        tol = 0.05 * abs(f.value) + 0.1
        ok_decay = all(decays[s_i] for s_i in rows[1:])
        conv[i] = bool(f.uncertainty <= tol and drift[i] <= tol and ok_decay)
        tip[i], fe_site[i], fs_site[i] = q_ph[base], fe_ph[base], fs_ph[base]
        dep[i] = max(0.0, float(-(q_ph[base] - pts[0]) @ n))
        k_tis[i] = float(env.contact(q_ph[base]).stiffness)
    direction = pts[-1] - pts[0]
    direction = direction / max(float(np.linalg.norm(direction)), 1e-300)
    offsets = (pts - c) @ direction
    rel = tip - (pts - d * n)
    tip_off = np.linalg.norm(rel - np.outer(rel @ n, n), axis=1)
    fen = fe_site @ n
    ratio = np.where(np.abs(fen) > 0.0, (fs_site @ n) / np.where(fen == 0.0, 1.0, fen), 0.0)
    scan = PalpationScan(pts, offsets, felt, tip, tip_off, ratio,
                         np.zeros(k, dtype=bool), conv, np.zeros(k, dtype=bool))
    return Ctr5PalpationScan(scan, k_tis, drift, conv, fe_site, fs_site, dep)
