"""Stability of the sampled 3-D loop of the ctr5 position exchange (linearised).

About an operating point (joints ``θ*``, tip force ``fe*``) the plant tip is
``q = FK(θ, fe)`` with ``fe = −Ke (q − q_s)`` (``Ke = k n nᵀ`` for a plane of stiffness
``k`` and outward normal ``n``; 0 in free space). With the plant's loaded Jacobian ``J``
and tip compliance ``C`` (position rows, ``TubeSolution.joint_jacobian`` /
``compliance``), ``δq = G δθ``, ``G = (I + C Ke)⁻¹ J`` and ``δfe = −Ke G δθ``.

The controller (``Ctr5PositionExchange``, one tick of ``h = 1/rate``) steps the model's
kinematic tip ``FK_m(θ, 0)`` towards ``qd = q − C_m fs``:
``δθd = δθ + P (δq − J_m δθ − C_m δfs)``; with ``J_m = J`` in that bracket (exact when
the model is the plant; for the torsion-free model only ``C_m`` and ``P`` differ)
``δq − J δθ = −C Ke z``. Here ``δfs = Kc1 δq_k + Kc2 (δq_k − δq_{k−1})/h`` (eq. (19),
backward difference, master fixed), ``C_m`` the **model's** compliance and ``P`` the
weighted DLS pseudo-inverse of the **model's** Jacobian. The massless joint drives
(``flexteleop.ctr5.plant``) integrate exactly to
``δθ_{k+1} = E δθ_k + (I − E)(δθd + Kc3⁻¹ Jᵀ δfe)``, ``E = exp(−Kc4⁻¹ Kc3 h)``.
Everything depends on ``δθ`` only through ``z = G δθ``, so the tip obeys the closed
6-state recursion on ``[z_k, z_{k−1}]``::

    z_{k+1} = (I − G(I−E)[P C Ke + P C_m (Kc1 + Kc2/h) + Kc3⁻¹ Jᵀ Ke]) z_k
              + G(I−E) P C_m (Kc2/h) z_{k−1}

whose spectral radius ``ρ`` decides (``ρ < 1``: the tip converges). The J − 3 null-space
joint modes are marginal in this linearisation (eigenvalue 1: the secondary objective
alone moves them) and are not counted. In free space with ``P J ≈ I`` and ``Kc2 = 0``
this is ``ρ(I − γ C Kc1)``, ``γ = 1 − e^{−h Kc3/Kc4}``: the tube-pair condition
``ρ(I − C Kc1) < 1`` of ``docs/ctr-teleop.md`` with the joint lag per tick ``γ`` in front.
This 6-state model (:func:`loop_spectral_radius`) assumes the plant's and the model's
Jacobians coincide and no load: it holds at the free-space point only.

At the contact rest state
-------------------------
:func:`rest_state` finds the rest of the loop with the master held (the controller's IK
error ``e(θ) = q − σ (FK_m(θ, σ fs) − FK_m(θ, 0)) − FK_m(θ, 0) = 0``, ``σ = −1`` for the
paper's −fs load, the plant in contact); :func:`structured_tick_jacobian` linearises one
whole tick in the loop's state ``x = [θ (J), q_{k−1} (3)]`` there::

    M_q = (I − C_p D)⁻¹ J_p                  (plant tip per joint, contact in series)
    L   = M_q − σ (J_mL − J_m0) − J_m0 − C_mL (Kc1 + Kc2/h) M_q       (∂e/∂θ)
    θ_{k+1} = E θ_k + (I − E)(θ_k + P L θ_k + P C_mL (Kc2/h) q_{k−1}
                              + Kc3⁻¹ J_pᵀ D M_q θ_k),      q_k = M_q θ_k

with ``J_p, C_p`` the plant's loaded Jacobian and compliance at ``fe*``, ``D = ∂fe/∂x``
the conservative tissue's stiffness (normal and tangential), ``J_m0`` / ``J_mL, C_mL`` the
model unloaded / loaded with ``σ fs*`` and ``P`` the controller's DLS inverse of its own
(solver) Jacobian. The physical Jacobians take their translation columns by central
differences (:func:`loaded_tip_jacobian`). The J − 3 modes tangent to the family of rest states
have eigenvalue 1 and are split off by :func:`tip_modes`. The independent check is
:func:`tick_map_jacobian_fd`, the central-difference Jacobian of one tick of the real
plant, sensor and controller objects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from flexteleop._validation import as_vector, check_nonnegative, check_positive, unit_vector
from flexteleop.core.reprs import short_repr
from flexteleop.errors import ConvergenceError, ParameterError
from flexteleop.mechanics.tubes.torsional import TubeRobot
from flexteleop.spatial.controllers.base import Ctr5Gains, SpatialGains
from flexteleop.spatial.interfaces import Array

#: The controller's default gains: the analyses' defaults (never restated as numbers).
DEFAULT_GAINS = Ctr5Gains()

__all__ = ["DEFAULT_GAINS", "FD_TRANSLATION_STEP_M", "LoopMatrices", "OperatingPoint",
           "RestState", "SimulationCheck", "boundary_bracket", "contact_jacobian",
           "contact_stability_map", "ctr5_stability_map", "joint_lag_factor", "lateral_normal",
           "loaded_tip_jacobian", "loop_matrices", "loop_spectral_radius", "operating_point",
           "rest_spectral_radius", "rest_state", "simulate_check", "simulate_from_rest",
           "structured_tick_jacobian", "tick_map_jacobian_fd", "tip_modes", "tissue_setup"]


@short_repr
@dataclass(frozen=True)
class OperatingPoint:
    """Linearisation data at joints ``theta_rad_m`` (J,).

    Attributes
    ----------
    theta_rad_m : (J,) joints in the order of ``TubeRobot.joint_names``: rad for the
        rotations, m for the translations
    tip_m : (3,) m
    jacobian : (3, J) loaded position Jacobian (plant); column units follow the joint:
        m/rad for a rotation, m/m for a translation (mixed, hence no suffix)
    compliance_m_per_N : (3, 3) m/N tip-force compliance (plant)
    model_jacobian, model_compliance_m_per_N : the same for the controller's model
    stable : bool — Jacobi verdict of the plant equilibrium
    margin : float — plant stability margin, dimensionless
    tangent : (3,) unit tip tangent, dimensionless
    """

    theta_rad_m: Array
    tip_m: Array
    jacobian: Array
    compliance_m_per_N: Array
    model_jacobian: Array
    model_compliance_m_per_N: Array
    stable: bool
    margin: float
    tangent: Array


def operating_point(robot: TubeRobot, theta: ArrayLike, *, model: TubeRobot | None = None,
                    tip_force: ArrayLike | None = None) -> OperatingPoint:
    """Loaded Jacobian and compliance of the plant (``robot``) and the controller's model
    (``model``, default the same robot) at joints ``theta`` under ``tip_force`` (N)."""
    th = as_vector("theta", theta, robot.n_joints)
    f = np.zeros(3) if tip_force is None else as_vector("tip_force", tip_force, 3)
    n = robot.n_tubes
    sol = robot.solve(th[:n], robot.tube_translations(th[n:]), f)
    m = model if model is not None else robot
    msol = sol if model is None else m.solve(th[:n], m.tube_translations(th[n:]), f)
    return OperatingPoint(th, np.array(sol.tip_position_m), np.array(sol.joint_jacobian[:3]),
                          np.array(sol.compliance[:3, :3]), np.array(msol.joint_jacobian[:3]),
                          np.array(msol.compliance[:3, :3]), bool(sol.stable),
                          float(sol.stability_margin), np.array(sol.tip_rotation[:, 2]))


def lateral_normal(tangent: ArrayLike) -> Array:
    """Unit outward tissue normal perpendicular to the tip tangent, in the plane of the
    tangent and the base x axis, pointing towards −x: tissue beside the tip, pushed
    sideways (a tissue ahead of the tip loads it axially and buckles the inner tube
    beyond ≈ 0.14 N, ``π² EI_1 / (4 L²)`` with L ≈ 0.1 m)."""
    t = unit_vector("tangent", tangent)
    x = np.array([1.0, 0.0, 0.0]) - t[0] * t
    if not float(np.linalg.norm(x)) > 1e-12:
        raise ParameterError("tangent", "must not be parallel to the base x axis (the "
                             "lateral normal is undefined there)")
    return np.asarray(x / np.linalg.norm(x), dtype=np.float64)


def joint_lag_factor(gains: SpatialGains, rate_hz: float) -> Array:
    """``γ = 1 − exp(−h Kc3/Kc4)`` per joint, shape (J,): the fraction of a joint error the
    massless PD drives remove in one tick of ``h = 1/rate_hz`` s (the joint lag of the
    tube-pair condition ``ρ(I − γ C Kc1) < 1``)."""
    h = 1.0 / check_positive("rate_hz", rate_hz)
    k3 = np.asarray(gains.kc3, dtype=np.float64)
    k4 = np.asarray(gains.kc4, dtype=np.float64)
    return np.asarray(1.0 - np.exp(-h * (k3 / k4)), dtype=np.float64)


def _weights(robot_n_tubes: int, n_joints: int) -> Array:
    w = np.ones(n_joints)
    w[robot_n_tubes:] = 0.01
    return w


def loop_spectral_radius(op: OperatingPoint, kc1: ArrayLike, rate_hz: float, *,
                         kc2: ArrayLike = DEFAULT_GAINS.kc2,
                         kc3: ArrayLike = DEFAULT_GAINS.kc3,
                         kc4: ArrayLike = DEFAULT_GAINS.kc4,
                         tissue_stiffness: float = 0.0, tissue_normal: ArrayLike | None = None,
                         damping: float = 1e-4, n_tubes: int = 3) -> float:
    """Spectral radius of the tip recursion (module docstring) at ``op``.

    Parameters
    ----------
    op : OperatingPoint
    kc1, kc2 : array_like, shape (3,)
        N/m, N·s/m.
    rate_hz : float
        Controller rate, Hz.
    kc3, kc4 : array_like, shape (J,)
        Joint PD gains.
    tissue_stiffness : float
        ``k``, N/m (0: free space).
    tissue_normal : array_like, shape (3,), optional
        Outward normal; default :func:`lateral_normal` of the operating point.
    damping : float
        DLS damping of the controller.
    n_tubes : int
        Rotation joints (the IK weighting 1 cm ~ 1 rad applies to the rest).
    """
    h = 1.0 / check_positive("rate_hz", rate_hz)
    k = check_nonnegative("tissue_stiffness", tissue_stiffness)
    nj = op.jacobian.shape[1]
    k1 = np.diag(as_vector("kc1", kc1, 3))
    k2 = np.diag(as_vector("kc2", kc2, 3))
    k3 = np.diag(as_vector("kc3", kc3, nj))
    k4 = np.diag(as_vector("kc4", kc4, nj))
    for name, km in (("kc3", k3), ("kc4", k4)):
        if np.any(np.diag(km) <= 0):
            raise ParameterError(name, f"must be > 0, got {np.diag(km).tolist()}")
    damping = check_nonnegative("damping", damping)
    nvec = (lateral_normal(op.tangent) if tissue_normal is None
            else unit_vector("tissue_normal", tissue_normal))
    ke = k * np.outer(nvec, nvec)
    jp, cp = op.jacobian, op.compliance_m_per_N
    g = np.linalg.solve(np.eye(3) + cp @ ke, jp)
    w = _weights(n_tubes, nj)
    jw = op.model_jacobian * w
    pinv = w[:, None] * (jw.T @ np.linalg.inv(jw @ jw.T + damping**2 * np.eye(3)))
    e = expm(-np.linalg.solve(k4, k3) * h)
    ie = np.eye(nj) - e
    cm = op.model_compliance_m_per_N
    a1 = np.eye(3) - g @ ie @ (pinv @ cp @ ke + pinv @ cm @ (k1 + k2 / h)
                               + np.linalg.solve(k3, jp.T @ ke))
    a2 = g @ ie @ pinv @ cm @ (k2 / h)
    big = np.zeros((6, 6))
    big[:3, :3], big[:3, 3:], big[3:, :3] = a1, a2, np.eye(3)
    return float(np.max(np.abs(np.linalg.eigvals(big))))


def ctr5_stability_map(points: list[OperatingPoint], scales: ArrayLike, rates_hz: ArrayLike, *,
                  base_kc1: ArrayLike = DEFAULT_GAINS.kc1, tissue_stiffness: float = 0.0,
                  **kw: object) -> Array:
    """Largest spectral radius over ``points`` on the grid ``Kc1 = scale · base_kc1`` ×
    ``rate``; shape (len(scales), len(rates_hz))."""
    sc = np.asarray(scales, dtype=np.float64)
    rt = np.asarray(rates_hz, dtype=np.float64)
    b = as_vector("base_kc1", base_kc1, 3)
    out = np.zeros((sc.size, rt.size))
    for i, s in enumerate(sc):
        for j, r in enumerate(rt):
            out[i, j] = max(loop_spectral_radius(p, s * b, float(r),
                                                 tissue_stiffness=tissue_stiffness,
                                                 **kw)  # type: ignore[arg-type]
                            for p in points)
    return out


@dataclass(frozen=True)
class SimulationCheck:
    """Outcome of :func:`simulate_check`.

    Attributes
    ----------
    stable : bool
        The run finished, the run-health monitor (:mod:`flexteleop.spatial.health`) did
        not stop it, and its tail settled (see :func:`simulate_check`).
    initial_error_m, final_error_m : float
        ``|p − q|`` at the first and last tick (inf if the run diverged).
    diverged : bool
        The simulation raised (unbounded, no equilibrium, or the plant snapped).
    message : str
    health : str
        The monitor's verdict, ``"ok"``, ``"diverging"`` or ``"oscillating"``; a run it
        stopped is not stable, however settled its truncated tail looks.
    """

    stable: bool
    initial_error_m: float
    final_error_m: float
    diverged: bool
    message: str
    health: str = "ok"


def simulate_check(robot: TubeRobot, theta: ArrayLike, kc1: ArrayLike, rate_hz: float, *,
                   step_m: ArrayLike = (2e-4, -2e-4, 2e-4), duration_s: float = 0.25,
                   tissue_stiffness: float = 0.0, model: TubeRobot | None = None
                   ) -> SimulationCheck:
    """Simulate a small master step from ``theta`` with ``Kc1`` at ``rate_hz`` (the full
    nonlinear loop: ``Ctr5Slave``, ``TubeShapeSensor``, ``Ctr5PositionExchange``).

    With ``tissue_stiffness > 0`` a plane of that stiffness (N/m) is placed 0.2 mm beside
    the tip (outward normal ``n`` = :func:`lateral_normal`) and the master target 1 mm
    into it (``−n``) plus ``step_m``, so that the tip presses into it.

    Stable: the run finishes and the largest tip motion over its last 20 % (tissue) or
    the largest tip error over its last 20 % (free space) is below 5 % of the initial
    error (the points checked have ρ <= 0.95 or ρ >= 1.05; 200 ticks at ρ = 0.95 decay
    by 3.5e-5); a limit cycle bounded by the step cap counts as unstable.
    """
    from flexteleop.ctr5.plant import Ctr5Slave
    from flexteleop.ctr5.simulate import simulate_ctr5_teleop
    from flexteleop.errors import FlexTeleopError
    from flexteleop.spatial.controllers import Ctr5PositionExchange
    from flexteleop.spatial.environment import CtrFreeSpace, PlaneTissue
    from flexteleop.spatial.master import PositionSourceMaster
    from flexteleop.spatial.sensor import TubeShapeSensor

    th = as_vector("theta", theta, robot.n_joints)
    probe = Ctr5Slave(robot, th)
    q0 = probe.backbone().positions[-1].copy()
    nrm = lateral_normal(probe.backbone().rotations[-1][:, 2])
    target = q0 + as_vector("step_m", step_m, 3)
    env: object = CtrFreeSpace()
    if tissue_stiffness > 0.0:
        env = PlaneTissue(q0 - 2e-4 * nrm, nrm, float(tissue_stiffness))
        target = target - 1e-3 * nrm
    slave = Ctr5Slave(robot, th, environment=env)  # type: ignore[arg-type]
    ctrl = Ctr5PositionExchange(model if model is not None else robot,
                                DEFAULT_GAINS.with_kc1(kc1), rate_hz=rate_hz)
    master = PositionSourceMaster(target)
    e0 = float(np.linalg.norm(target - slave.backbone().positions[-1]))
    try:
        res = simulate_ctr5_teleop(slave, TubeShapeSensor(5), master, ctrl, duration_s)
    except FlexTeleopError as exc:
        return SimulationCheck(False, e0, float("inf"), True, str(exc))
    n_tail = max(5, res.t_s.size // 5)
    if tissue_stiffness > 0.0:  # at rest the tip sits where the force balances: use motion
        tail = res.tip_position_m[-n_tail:]
        ef = float(np.max(np.linalg.norm(tail - tail[-1], axis=1)))
    else:
        ef = float(np.max(res.tip_error_m[-n_tail:]))
    ok = ef < 0.05 * e0 and res.status == "ok"
    return SimulationCheck(ok, e0, ef, False, res.message, res.status)


# --------------------------------------------------------------------------------------
# Linearisation at the contact rest state (full loop state)
# --------------------------------------------------------------------------------------

@short_repr
@dataclass(frozen=True)
class RestState:
    """Rest state of the loop with a fixed master (:func:`rest_state`).

    Attributes
    ----------
    theta_rad_m : (J,) rad and m — joints at rest
    tip_m : (3,) m — plant tip ``q*``
    tip_force_N : (3,) N — tissue force on the tip ``fe*``
    master_force_N : (3,) N — ``fs* = −Kc1 (p − q*)``
    master_m : (3,) m — master position ``p``
    contact_stiffness_N_per_m : (3, 3) N/m — ``∂fe/∂x`` at ``q*`` (central differences,
        1e-7 m)
    environment : the tissue (or free space)
    residual_m : float — ``|e|`` of the controller's IK error at the returned state
    iterations : int
    """

    theta_rad_m: Array
    tip_m: Array
    tip_force_N: Array
    master_force_N: Array
    master_m: Array
    contact_stiffness_N_per_m: Array
    environment: object
    residual_m: float
    iterations: int


def tissue_setup(robot: TubeRobot, theta: ArrayLike, tissue_stiffness: float
                 ) -> tuple[object, Array, Array]:
    """The tissue and master of an operating point: a plane of ``tissue_stiffness`` (N/m)
    0.2 mm beside the unloaded tip at ``theta``, outward normal :func:`lateral_normal`,
    and the master 1 mm into it; free space and the master at the tip for ``k = 0``.

    Returns
    -------
    environment, master position (3,) m, unloaded tip (3,) m
    """
    from flexteleop.spatial.environment import CtrFreeSpace, PlaneTissue

    th = as_vector("theta", theta, robot.n_joints)
    k = check_nonnegative("tissue_stiffness", tissue_stiffness)
    n = robot.n_tubes
    sol = robot.solve(th[:n], robot.tube_translations(th[n:]))
    q0 = np.array(sol.tip_position_m)
    if k == 0.0:
        return CtrFreeSpace(), q0.copy(), q0
    nrm = lateral_normal(np.array(sol.tip_rotation[:, 2]))
    return PlaneTissue(q0 - 2e-4 * nrm, nrm, k), q0 - 1e-3 * nrm, q0


def contact_jacobian(env: object, x: Array, hx: float = 1e-7) -> Array:
    force = getattr(env, "force", None)
    d = np.zeros((3, 3))
    if force is None:
        return d
    for i in range(3):
        e = np.zeros(3)
        e[i] = hx
        d[:, i] = (np.asarray(force(x + e)) - np.asarray(force(x - e))) / (2.0 * hx)
    return d


#: Central-difference step of :func:`loaded_tip_jacobian` for the translation joints, m.
FD_TRANSLATION_STEP_M = 1e-6


def loaded_tip_jacobian(loop: object, robot: TubeRobot, theta: Array, force: Array
                 ) -> tuple[Array, Array, Array]:
    """Tip position Jacobian (3, J) and compliance (3, 3) of ``robot`` at joints ``theta``
    under the dead tip load ``force`` (N), from a warm loop solver.

    The rotation columns and the compliance are the solver's implicit-function-theorem
    sensitivities (``TubeLoopSolver.sensitivity``); the translation columns are central
    differences of the tip (step :data:`FD_TRANSLATION_STEP_M`), independent of the solver's
    translation-group derivative (which was wrong where tubes 2 and 3 end together before
    the ``tick`` merge: β23 column (0.413, −0.168, −0.066) vs (0.029, −0.200, 0.021) by
    differences at the ``ctr5`` start). Unloaded, the β1 and β23 columns sum to the
    base-axis translation (0, 0, 1) (``test_tip_jacobian_translation_columns``). The
    solver's ``position_jacobian`` is returned too: it is what the controller's DLS step
    uses.

    Returns
    -------
    jac : (3, J) m per joint unit; comp : (3, 3) m/N; jac_solver : (3, J)
    """
    n = robot.n_tubes
    solve = loop.solve  # type: ignore[attr-defined]
    solve(theta[:n], robot.tube_translations(theta[n:]), force)
    j6, c6 = loop.sensitivity()  # type: ignore[attr-defined]
    jac_solver = np.array(loop.position_jacobian())  # type: ignore[attr-defined]
    jac = np.array(j6[:3])
    hx = FD_TRANSLATION_STEP_M
    for j in range(n, robot.n_joints):
        tips = []
        for sgn in (1.0, -1.0):
            th = theta.copy()
            th[j] += sgn * hx
            tips.append(solve(th[:n], robot.tube_translations(th[n:]), force))
        jac[:, j] = (tips[0] - tips[1]) / (2.0 * hx)
    solve(theta[:n], robot.tube_translations(theta[n:]), force)
    return jac, np.array(c6[:3, :3]), jac_solver


def _plant_contact(loop: object, robot: TubeRobot, theta: Array, env: object, f0: Array
                   ) -> tuple[Array, Array, Array, Array]:
    """Tip, force, loaded Jacobian (3, J) and compliance (3, 3) of the plant at ``theta``
    in contact: ``f = F(FK(θ, f))`` by Newton (Jacobian ``I − D C``)."""
    n = robot.n_tubes
    a, b = theta[:n], robot.tube_translations(theta[n:])
    force = getattr(env, "force", None)
    f = np.zeros(3) if force is None else f0.copy()
    for _ in range(30):
        x = loop.solve(a, b, f)  # type: ignore[attr-defined]
        r = np.zeros(3) if force is None else f - np.asarray(force(x))
        if float(np.linalg.norm(r)) <= 1e-12 + 1e-10 * float(np.linalg.norm(f)):
            jac, comp, _ = loaded_tip_jacobian(loop, robot, theta, f)
            return x, f, jac, comp
        comp = loop.sensitivity()[1][:3, :3]  # type: ignore[attr-defined]
        d = contact_jacobian(env, x)
        f = f + np.linalg.solve(np.eye(3) - d @ comp, -r)
    raise ConvergenceError("plant contact fixed point did not converge")


def rest_state(robot: TubeRobot, theta0: ArrayLike, kc1: ArrayLike, *,
               tissue_stiffness: float = 0.0, model: TubeRobot | None = None,
               model_load: str = "minus_fs", damping: float = 1e-4,
               tol_m: float = 1e-11, max_iter: int = 60) -> RestState:
    """Rest state of the loop (fixed master, :func:`tissue_setup`) reached from ``theta0``.

    At rest ``θd = θ`` up to the drive offset ``Kc3⁻¹ Jᵀ fe`` (≈ 1e-6 rad here, neglected:
    the FD check of :func:`tick_map_jacobian_fd` is made at simulated rest states that
    include it), i.e. the controller's IK error vanishes:
    ``e(θ) = q(θ) − σ (FK_m(θ, σ fs) − FK_m(θ, 0)) − FK_m(θ, 0) = 0`` with
    ``q(θ)`` the plant tip in contact, ``fs = −Kc1 (p − q)`` and ``σ = −1`` (``minus_fs``)
    or ``+1``. Three equations in J joints: the rest states form a (J − 3)-dimensional
    family (the marginal null-space modes) along which ρ varies. This one is reached from
    ``theta0`` by Gauss–Newton steps of least weighted norm (1 cm ~ 1 rad, the
    controller's weighting), ``Δθ = L_w⁺ (−e)``, ``L = ∂e/∂θ`` (exact Jacobians,
    :func:`loaded_tip_jacobian`), with step halving on ``|e|``. The loop's own path (lag,
    ``Kc2``, step cap, its solver Jacobian, the secondary objective) may end elsewhere on
    the family (docs/ctr5-teleop.md quotes ρ at both for one case).

    Raises
    ------
    ConvergenceError
        No rest state within ``max_iter`` steps (or a tube solve failed).
    """

    th = as_vector("theta0", theta0, robot.n_joints).copy()
    k1 = as_vector("kc1", kc1, 3)
    if model_load not in ("minus_fs", "plus_fs"):
        raise ParameterError("model_load", f"must be minus_fs or plus_fs, got {model_load!r}")
    sig = -1.0 if model_load == "minus_fs" else 1.0
    env, p, _ = tissue_setup(robot, th, tissue_stiffness)
    k = float(tissue_stiffness)
    m = model if model is not None else robot
    n = robot.n_tubes
    w = _weights(n, robot.n_joints)
    pl, mf, ml = robot.solver(), m.solver(), m.solver()
    zero = np.zeros(3)

    def evaluate(th_: Array, f_: Array) -> tuple[Array, Array, Array, Array, Array]:
        """IK error e (3,), plant tip, force, master force, and the restricted step."""
        q, f2, jp, cp = _plant_contact(pl, robot, th_, env, f_)
        d = contact_jacobian(env, q)
        c = env.contact(q)  # type: ignore[attr-defined]
        if c.depth <= 0.0 and k > 0.0:  # out of contact: step as if in it (no kink)
            d = contact_jacobian(env, q - (1e-6 - c.depth) * np.asarray(c.normal))
        fs = -k1 * (p - q)
        a, b = th_[:n], m.tube_translations(th_[n:])
        y0 = mf.solve(a, b)
        y1 = ml.solve(a, b, sig * fs)
        e = q - sig * (y1 - y0) - y0
        return e, q, f2, fs, np.concatenate([jp.ravel(), cp.ravel(), d.ravel()])

    def newton_step(th_: Array, e: Array, mats: Array, fs: Array) -> Array:
        nj = robot.n_joints
        jp = mats[:3 * nj].reshape(3, nj)
        cp = mats[3 * nj:3 * nj + 9].reshape(3, 3)
        d = mats[3 * nj + 9:].reshape(3, 3)
        jm0 = loaded_tip_jacobian(mf, m, th_, zero)[0]
        jml, cml, _ = loaded_tip_jacobian(ml, m, th_, sig * fs)
        mq = np.linalg.solve(np.eye(3) - cp @ d, jp)
        lt = mq - sig * (jml - jm0) - jm0 - cml @ (k1[:, None] * mq)
        step = _dls_pinv(lt, w, damping) @ (-e)
        big = float(np.max(np.abs(step / w)))
        return step * (0.3 / big) if big > 0.3 else step

    e, q, f, fs, mats = evaluate(th, zero)
    err = float(np.linalg.norm(e))
    for it in range(max_iter):
        if err <= tol_m:
            return RestState(th, q, f, fs, p, contact_jacobian(env, q), env, err, it)
        step = newton_step(th, e, mats, fs)
        lam = 1.0
        for _ in range(10):
            cand = th + lam * step
            try:
                got = evaluate(cand, f)
            except ConvergenceError:
                got = None
            if got is not None and float(np.linalg.norm(got[0])) < err:
                break
            lam *= 0.5
        else:
            raise ConvergenceError(f"no rest state from {th.tolist()}: no descent "
                                   f"(|e| = {err:.3g} m)")
        th = cand
        e, q, f, fs, mats = got  # type: ignore[misc]
        err = float(np.linalg.norm(e))
    raise ConvergenceError(f"no rest state from {th.tolist()} (|e| = {err:.3g} m after "
                           f"{max_iter} steps)")


def _dls_pinv(jac: Array, w: Array, damping: float) -> Array:
    jw = jac * w
    return np.asarray(w[:, None] * (jw.T @ np.linalg.inv(jw @ jw.T + damping**2 * np.eye(3))))


@short_repr
@dataclass(frozen=True)
class LoopMatrices:
    """Sensitivities of the loop at a rest state (:func:`loop_matrices`).

    Attributes
    ----------
    sigma : float — ``−1`` (``minus_fs``) or ``+1``: the model is loaded with ``σ fs``
    plant_jacobian : (3, J) — ``J_p = ∂FK_p/∂θ`` at ``fe*`` (exact, :func:`loaded_tip_jacobian`)
    plant_compliance_m_per_N : (3, 3) m/N — ``C_p`` at ``fe*``
    contact_stiffness_N_per_m : (3, 3) N/m — ``D = ∂fe/∂x`` (normal and tangential parts)
    tip_map : (3, J) — ``M_q = (I − C_p D)⁻¹ J_p``
    model_jacobian_free : (3, J) — ``J_m0 = ∂FK_m/∂θ`` at 0
    model_jacobian_loaded : (3, J) — ``J_mL`` at ``σ fs*``
    model_compliance_loaded_m_per_N : (3, 3) m/N — ``C_mL`` at ``σ fs*``
    controller_jacobian : (3, J) — the Jacobian the controller's DLS step uses (the
        solver's, at ``σ fs*``)
    """

    sigma: float
    plant_jacobian: Array
    plant_compliance_m_per_N: Array
    contact_stiffness_N_per_m: Array
    tip_map: Array
    model_jacobian_free: Array
    model_jacobian_loaded: Array
    model_compliance_loaded_m_per_N: Array
    controller_jacobian: Array


def loop_matrices(robot: TubeRobot, rest: RestState, *, model: TubeRobot | None = None,
                  model_load: str = "minus_fs") -> LoopMatrices:
    """The loaded plant and model sensitivities at ``rest`` (rate- and gain-free)."""
    if model_load not in ("minus_fs", "plus_fs"):
        raise ParameterError("model_load", f"must be minus_fs or plus_fs, got {model_load!r}")
    sig = -1.0 if model_load == "minus_fs" else 1.0
    m = model if model is not None else robot
    th = rest.theta_rad_m
    jp, cp, _ = loaded_tip_jacobian(robot.solver(), robot, th, rest.tip_force_N)
    jm0 = loaded_tip_jacobian(m.solver(), m, th, np.zeros(3))[0]
    jml, cml, jctrl = loaded_tip_jacobian(m.solver(), m, th, sig * rest.master_force_N)
    d = rest.contact_stiffness_N_per_m
    mq = np.asarray(np.linalg.solve(np.eye(3) - cp @ d, jp), dtype=np.float64)
    return LoopMatrices(sig, jp, cp, d, mq, jm0, jml, cml, jctrl)


def structured_tick_jacobian(robot: TubeRobot, rest: RestState, kc1: ArrayLike,
                             rate_hz: float, *, kc2: ArrayLike = DEFAULT_GAINS.kc2,
                             kc3: ArrayLike = DEFAULT_GAINS.kc3,
                             kc4: ArrayLike = DEFAULT_GAINS.kc4,
                             model: TubeRobot | None = None, model_load: str = "minus_fs",
                             damping: float = 1e-4,
                             matrices: LoopMatrices | None = None) -> tuple[Array, Array]:
    """Jacobian of one loop tick ``x_{k+1} = Φ(x_k)`` at ``rest``, built from the loaded
    Jacobians and compliances (module docstring, "At the contact rest state").

    State ``x = [θ (J), q_{k−1} (3)]`` (joints; the controller's memory of the last measured
    tip for the backward difference; the master is fixed, ``θ̇d = 0``, massless drives).
    ``matrices``: :func:`loop_matrices` at ``rest`` (computed if not given; they do not
    depend on the rate or ``Kc2``, so a map over rates reuses them).

    Returns
    -------
    A : ndarray, shape (J + 3, J + 3)
    tip_map : ndarray, shape (3, J) — ``M_q = ∂q/∂θ = (I − C_p D)⁻¹ J_p``, m per joint unit
    """
    h = 1.0 / check_positive("rate_hz", rate_hz)
    nj, n = robot.n_joints, robot.n_tubes
    k1 = np.diag(as_vector("kc1", kc1, 3))
    k2 = np.diag(as_vector("kc2", kc2, 3))
    k3 = as_vector("kc3", kc3, nj)
    k4 = as_vector("kc4", kc4, nj)
    if np.any(k3 <= 0) or np.any(k4 <= 0):
        raise ParameterError("kc3", "kc3 and kc4 must be > 0")
    mt = matrices if matrices is not None else loop_matrices(robot, rest, model=model,
                                                             model_load=model_load)
    sig, jp, d, mq = mt.sigma, mt.plant_jacobian, mt.contact_stiffness_N_per_m, mt.tip_map
    jm0, jml, cml, jctrl = (mt.model_jacobian_free, mt.model_jacobian_loaded,
                            mt.model_compliance_loaded_m_per_N, mt.controller_jacobian)
    kk = k1 + k2 / h
    lt = mq - sig * (jml - jm0) - jm0 - cml @ kk @ mq          # ∂e/∂θ
    pinv = _dls_pinv(jctrl, _weights(n, nj), damping)   # the controller's own Jacobian
    e = np.diag(np.exp(-h * k3 / k4))
    ie = np.eye(nj) - e
    big = np.zeros((nj + 3, nj + 3))
    big[:nj, :nj] = e + ie @ (np.eye(nj) + pinv @ lt + (jp.T @ d @ mq) / k3[:, None])
    big[:nj, nj:] = ie @ pinv @ cml @ (k2 / h)
    big[nj:, :nj] = mq
    return big, mq


def tick_map_jacobian_fd(robot: TubeRobot, theta: ArrayLike, tip_prev: ArrayLike,
                         kc1: ArrayLike, rate_hz: float, *, tissue_stiffness: float = 0.0,
                         theta_setup: ArrayLike | None = None, model: TubeRobot | None = None,
                         step_rad: float = 1e-5) -> Array:
    """Central-difference Jacobian of one tick of the real loop objects (``Ctr5Slave`` +
    ``TubeShapeSensor`` + ``Ctr5PositionExchange``, default gains but ``kc1``, the
    stability check off) in the state ``[θ (J), q_{k−1} (3)]`` at ``(theta, tip_prev)``.

    Independent of :func:`structured_tick_jacobian` (no Jacobian or compliance formula:
    each column is two fresh ticks). Steps: ``step_rad`` for rotations, ``step_rad/100`` m
    for translations and ``q_{k−1}``. Tissue and master from :func:`tissue_setup` at
    ``theta_setup`` (default ``theta``). Shape (J + 3, J + 3).
    """
    from flexteleop.core.interfaces import MasterReading
    from flexteleop.ctr5.plant import Ctr5Slave
    from flexteleop.spatial.controllers import Ctr5PositionExchange
    from flexteleop.spatial.sensor import TubeShapeSensor

    th0 = as_vector("theta", theta, robot.n_joints)
    qp0 = as_vector("tip_prev", tip_prev, 3)
    env, p, _ = tissue_setup(robot, th0 if theta_setup is None else theta_setup,
                             tissue_stiffness)
    gains = DEFAULT_GAINS.with_kc1(kc1)
    h = 1.0 / check_positive("rate_hz", rate_hz)
    sensor = TubeShapeSensor(5)
    nj = robot.n_joints

    def tick(x: Array) -> Array:
        sl = Ctr5Slave(robot, x[:nj], environment=env,  # type: ignore[arg-type]
                       stability_every=0)
        c = Ctr5PositionExchange(model if model is not None else robot, gains,
                                 rate_hz=rate_hz, stability_every=0)
        rd = sensor.read(sl)
        mr = MasterReading(0.0, p)
        c.reset(rd, mr, previous_tip=x[nj:])
        cmd = c.step(rd, mr)
        sl.advance(cmd.joints, h)
        return np.concatenate([sl.joint_positions(), rd.tip])

    x0 = np.concatenate([th0, qp0])
    steps = np.full(nj + 3, step_rad / 100.0)
    steps[:robot.n_tubes] = step_rad
    out = np.zeros((nj + 3, nj + 3))
    for i in range(nj + 3):
        dx = np.zeros(nj + 3)
        dx[i] = steps[i]
        out[:, i] = (tick(x0 + dx) - tick(x0 - dx)) / (2.0 * steps[i])
    return out


def tip_modes(a: Array, tip_map: Array, n_tubes: int = 3
              ) -> tuple[float, float, NDArray[np.complex128]]:
    """Split the eigenvalues of a tick Jacobian ``a`` (J + 3 square) into tip modes and the
    J − 3 null-space modes: among the eigenvalues within 0.05 of 1, the J − 3 whose
    eigenvectors move the tip least per weighted joint motion, ``|M_q v_θ| / |W⁻¹ v_θ|``
    (tangent to the family of rest states; their eigenvalue is 1 to ~1e-6, reported as
    ``null_drift``).

    Returns
    -------
    rho : float — spectral radius of the tip modes
    null_drift : float — ``max |λ − 1|`` over the null-space modes (≈ 0: marginal)
    eigenvalues : ndarray (complex), tip modes, by decreasing modulus
    """
    nj = tip_map.shape[1]
    ev, vec = np.linalg.eig(a)
    w = _weights(n_tubes, nj)
    vt = vec[:nj]
    ratio = np.linalg.norm(tip_map @ vt, axis=0) / np.maximum(
        np.linalg.norm(vt / w[:, None], axis=0), 1e-300)
    # only eigenvalues near 1 can be the marginal modes (the q_{k-1} memory modes, λ ≈ 0,
    # have small joint parts and would otherwise look tip-free)
    ratio[np.abs(ev - 1.0) > 0.05] = np.inf
    null = np.argsort(ratio)[: nj - 3]
    keep = np.setdiff1d(np.arange(ev.size), null)
    tip = ev[keep][np.argsort(-np.abs(ev[keep]))]
    drift = float(np.max(np.abs(ev[null] - 1.0))) if null.size else 0.0
    return float(np.abs(tip[0])), drift, tip


def rest_spectral_radius(robot: TubeRobot, theta0: ArrayLike, kc1: ArrayLike,
                         rates_hz: ArrayLike, *, tissue_stiffness: float = 0.0,
                         model: TubeRobot | None = None) -> tuple[Array, RestState]:
    """Tip-mode spectral radius of the full-state tick Jacobian at the rest state
    (:func:`rest_state` from ``theta0``, :func:`structured_tick_jacobian`,
    :func:`tip_modes`) for each rate; shape (len(rates_hz),), and the rest state.

    Raises
    ------
    ConvergenceError
        No rest state (see :func:`rest_state`).
    """
    rest = rest_state(robot, theta0, kc1, tissue_stiffness=tissue_stiffness, model=model)
    mt = loop_matrices(robot, rest, model=model)
    rates = np.atleast_1d(np.asarray(rates_hz, dtype=np.float64))
    out = np.empty(rates.size)
    for j, r in enumerate(rates):
        a, mq = structured_tick_jacobian(robot, rest, kc1, float(r), matrices=mt)
        out[j] = tip_modes(a, mq, robot.n_tubes)[0]
    return out, rest


def contact_stability_map(robot: TubeRobot, thetas: list[ArrayLike], scales: ArrayLike,
                          rates_hz: ArrayLike, *, base_kc1: ArrayLike = DEFAULT_GAINS.kc1,
                          tissue_stiffness: float = 0.0,
                          model: TubeRobot | None = None
                          ) -> tuple[Array, NDArray[np.int64]]:
    """Largest tip-mode spectral radius over the operating points ``thetas`` at their
    rest states (:func:`rest_spectral_radius`) on the grid ``Kc1 = scale · base_kc1`` ×
    ``rate``: shape (len(scales), len(rates_hz)), and the number of points with a rest
    state per scale, shape (len(scales),). A point without a rest state at a scale is
    left out there; ρ is NaN where no point has one."""
    sc = np.asarray(scales, dtype=np.float64)
    rt = np.asarray(rates_hz, dtype=np.float64)
    b = as_vector("base_kc1", base_kc1, 3)
    out = np.full((sc.size, rt.size), -np.inf)
    used = np.zeros(sc.size, dtype=np.int64)
    for th in thetas:
        for i, s in enumerate(sc):
            try:
                rho, _ = rest_spectral_radius(robot, th, s * b, rt,
                                              tissue_stiffness=tissue_stiffness, model=model)
            except ConvergenceError:
                continue
            used[i] += 1
            out[i] = np.maximum(out[i], rho)
    out[used == 0] = np.nan
    return out, used


def boundary_bracket(robot: TubeRobot, thetas: list[ArrayLike], lo: float, hi: float,
                     rate_hz: float, *, base_kc1: ArrayLike = DEFAULT_GAINS.kc1,
                     tissue_stiffness: float = 0.0, n_bisect: int = 7
                     ) -> tuple[float, float]:
    """Bisect the Kc1 scale between ``lo`` (max ρ over ``thetas`` < 1) and ``hi``
    (ρ >= 1) at ``rate_hz``; returns the final bracket ``(lo, hi)`` (geometric
    bisection: the bracket ratio is ``(hi/lo)^(2^-n_bisect)``)."""
    b = as_vector("base_kc1", base_kc1, 3)

    def rho(s: float) -> float:
        vals = []
        for th in thetas:
            try:
                vals.append(float(rest_spectral_radius(robot, th, s * b, [rate_hz],
                                                       tissue_stiffness=tissue_stiffness)[0][0]))
            except ConvergenceError:
                vals.append(np.inf)
        return max(vals)

    for _ in range(n_bisect):
        mid = float(np.sqrt(lo * hi))
        if rho(mid) < 1.0:
            lo = mid
        else:
            hi = mid
    return lo, hi


def simulate_from_rest(robot: TubeRobot, rest: RestState, kc1: ArrayLike, rate_hz: float, *,
                       step_m: ArrayLike = (2e-4, -2e-4, 2e-4), duration_s: float = 0.25,
                       model: TubeRobot | None = None) -> SimulationCheck:
    """Simulate the full nonlinear loop (``Ctr5Slave``, ``TubeShapeSensor``,
    ``Ctr5PositionExchange`` with default gains but ``kc1``) from the rest state ``rest``
    (its joints, tissue and master) after a master step ``step_m`` (m) at t = 0.

    Stable: the run finishes and the largest tip motion over its last 20 % is below 5 %
    of ``|step|`` (the new rest lies near; a growing or limit-cycling mode, or a
    divergence, fails it). ``initial_error_m`` is ``|step|``.
    """
    from flexteleop.ctr5.plant import Ctr5Slave
    from flexteleop.ctr5.simulate import simulate_ctr5_teleop
    from flexteleop.errors import FlexTeleopError
    from flexteleop.spatial.controllers import Ctr5PositionExchange
    from flexteleop.spatial.master import PositionSourceMaster
    from flexteleop.spatial.sensor import TubeShapeSensor

    step = as_vector("step_m", step_m, 3)
    e0 = float(np.linalg.norm(step))
    try:
        slave = Ctr5Slave(robot, rest.theta_rad_m, environment=rest.environment)  # type: ignore[arg-type]
        ctrl = Ctr5PositionExchange(model if model is not None else robot,
                                    DEFAULT_GAINS.with_kc1(kc1), rate_hz=rate_hz)
        res = simulate_ctr5_teleop(slave, TubeShapeSensor(5),
                                   PositionSourceMaster(rest.master_m + step), ctrl, duration_s)
    except FlexTeleopError as exc:
        return SimulationCheck(False, e0, float("inf"), True, str(exc))
    n_tail = max(5, res.t_s.size // 5)
    tail = res.tip_position_m[-n_tail:]
    ef = float(np.max(np.linalg.norm(tail - tail[-1], axis=1)))
    return SimulationCheck(ef < 0.05 * e0 and res.status == "ok", e0, ef, False, res.message,
                           res.status)
