"""The paper's position exchange (Sec. IV-D, eq. (19), Fig. 9) on the two tube models.

Both controllers send the master ``fs = −Kc1 (p − q) − Kc2 (ṗ − q̇)`` (eq. (19),
:meth:`~flexteleop.spatial.controllers.base.SpatialController.master_force`, compiled
once in :mod:`~flexteleop.spatial.controllers._kernels`), load a model of the robot at
the tip with ``−fs`` and send the joints to the model's deformed tip:

* :class:`PositionExchangeCtrController`, the tube pair: the model is the *measured
  shape* taken as the rest shape of a Cosserat rod; the joint target is the closed-form
  IK of eq. (13);
* :class:`Ctr5PositionExchange`, the N-tube robot: the model is the torsional
  equilibrium at the measured joints (Rucker, Jones & Webster 2010); the joint target
  one damped-least-squares step (below).

They are built from gains, the tube model and sensor readings alone, keep their own
state (previous readings for backward differences, the last target) and never see the
plant.

N-tube law (:class:`Ctr5PositionExchange`):

1. ``fs`` of eq. (19), ``q`` the measured tip, backward differences at the rate;
2. ``qd = q + FK(θ, −fs) − FK(θ, 0)`` (the tube-pair controller's bias correction,
   ``docs/ctr-teleop.md``; ``FK(θ, F)`` the equilibrium under dead tip force ``F``;
   ``model_load = "plus_fs"`` is the variant ``q − (FK(θ, fs) − FK(θ, 0))``);
3. one damped-least-squares step on the loaded Jacobian ``J = ∂FK/∂θ (θ, −fs)``
   (Wampler 1986; Nakamura & Hanafusa 1986) from the measured joints,
   ``Δθ = W Jwᵀ (Jw Jwᵀ + λ² I)⁻¹ (qd − q) + (I − J⁺ J) Δθ₂`` with ``Jw = J W``
   (1 cm ~ 1 rad) and the secondary step ``Δθ₂ = −k₂ ∇H`` (Liégeois 1977): ``H`` keeps
   the translations away from their limits and, when the stability margin falls below
   ``margin_safe``, the relative tube rotations away from π (where two precurved tubes
   snap; Dupont et al. 2010, Gilbert et al. 2016);
4. ``θd = θ + Δθ`` projected into the joint limits; the drives follow with
   ``τ = −Kc3 (θ − θd) − Kc4 θ̇``.

A target the step cannot reach (a joint limit, the step cap) is **limited and flagged**
(``saturated``; ``q_desired`` is then the predicted tip ``q + J (θd − θ)``). Every
``stability_every`` ticks the model is solved at the commanded joints and the Jacobi
test is run; an unstable target is halved back towards the measured joints until
stable (``unstable_limited``), or held at the measured joints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from flexteleop._validation import as_vector, check_count, check_nonnegative, check_positive
from flexteleop.core.interfaces import MasterReading
from flexteleop.errors import ConvergenceError, ParameterError, SensorError
from flexteleop.mechanics.rod import CurvatureEstimator, Rod, RodSolver
from flexteleop.mechanics.tubes.model import (
    kinematic_tip,
    solve_ik_nearest,
    solve_ik_nearest_fast,
)
from flexteleop.mechanics.tubes.pair import TubePair
from flexteleop.mechanics.tubes.torsional import TubeRobot
from flexteleop.spatial.controllers._kernels import (
    eq19_backward,
    ik_step_kernel,
    interp_scale,
    joint_target,
    master_force_kernel,
    model_load,
    model_tip,
    same_layout,
)
from flexteleop.spatial.controllers.base import (
    Ctr5Command,
    Ctr5Counters,
    Ctr5Gains,
    CtrGains,
    PairController,
    TubeRobotController,
    master_position,
)
from flexteleop.spatial.interfaces import Array, CtrCommand, JointCommand, ShapeReading
from flexteleop.spatial.sensor import validate_reading, validate_reading5

__all__ = ["MAX_FORCE_FACTOR", "Ctr5PositionExchange", "PositionExchangeCtrController",
           "ik_choice"]

#: Cap of ``|−fs|`` applied to the model, in units of the compressive limit.
MAX_FORCE_FACTOR = 8.0


_NO_ROTATIONS = np.empty((0, 3, 3))


@dataclass(frozen=True, eq=False)
class _Layout:
    """Precomputed curvature estimator of one station layout (normalised arc length σ)."""

    sigma: Array  # (m,) station arc lengths / length
    estimator: CurvatureEstimator  # built on sigma with m output nodes
    s_est: Array  # (m,) estimator output nodes in units of the length
    interp: Array  # (n_model, m): linear interpolation of the m nodes onto the model grid


class PositionExchangeCtrController(PairController):
    """The paper's controller for the variable-curvature tube pair (Sec. IV-D, Fig. 9).

    Each tick:

    1. ``fs = −Kc1 (p − q) − Kc2 (ṗ − q̇)`` (eq. (19)); ``q`` is the measured tip,
       ``ṗ``, ``q̇`` backward differences at the controller rate. ``fs`` is the force sent
       to the master actuator.
    2. The measured shape is taken as the rest shape of a Cosserat rod (``û`` from
       :func:`flexteleop.mechanics.rod.estimate_curvature`, stiffness ``K`` of eq. (14)) and loaded
       at the tip with ``−fs`` (the force the environment would have to apply,
       ``docs/conventions.md``); its deformed tip gives ``qd``. With
       ``bias_correction`` the tip *displacement* is added to the measured tip,
       ``qd = q + (r1(L) − r0(L))`` with ``r0`` the rest shape re-integrated from ``û``,
       so that reconstruction errors of the curvature estimate do not shift ``qd``.
    3. Closed-form IK of ``qd``, branch closest to the measured joints, gives ``θd``;
       ``θ̇d`` is its backward difference. An unreachable ``qd`` is saturated to the
       nearest reachable point and flagged.
    4. Joint PD: ``τ = −Kc3 (θ − θd) − Kc4 (θ̇ − θ̇d)``.

    Parameters
    ----------
    pair : TubePair
        Tube model (stiffness ``K`` and kinematics); only model data, no plant state.
    gains : CtrGains
        ``Kc1 … Kc4``.
    rate_hz : float
        Controller rate, Hz.
    n_model_nodes : int
        Nodes of the controller's rod model.
    max_model_force : float or None
        Largest compressive component (N) along the measured tip tangent of the force
        applied to the rod model; a larger one scales the force down and is flagged
        (guard against buckling the model). The magnitude is also capped at
        ``MAX_FORCE_FACTOR`` (8) times that limit, e.g. for a far unreachable master.
        ``None``: half the Euler load :func:`~flexteleop.ctr.euler_buckling_load`
        at the measured length.
    bias_correction : bool
        See step 2.
    max_consecutive_rod_failures : int
        A failed model solve holds the previous ``θd`` and is counted; this many in a
        row raise :class:`~flexteleop.errors.ConvergenceError`.
    rod_method : str
        ``method`` passed to :func:`flexteleop.mechanics.rod.solve_rod`.

    Notes
    -----
    A tick costs about 70 µs (``docs/ctr-teleop.md``, "Cost per tick"): the rod model is
    one preallocated :class:`~flexteleop.mechanics.rod.RodSolver`, built on the first tick after
    :meth:`reset` and updated with ``set_precurvature``, warm-started from the previous
    tick (a failed solve drops it: the next tick starts cold); the curvature estimator
    and its interpolation onto the model grid are precomputed per station layout.
    :meth:`desired_tip` and :meth:`static_command` use a separate cold solver, so they
    are stateless.
    """

    def __init__(
        self,
        pair: TubePair,
        gains: CtrGains | None = None,
        *,
        rate_hz: float = 1000.0,
        n_model_nodes: int = 41,
        max_model_force: float | None = None,
        bias_correction: bool = True,
        max_consecutive_rod_failures: int = 5,
        rod_method: str = "exact",
    ) -> None:
        super().__init__(pair, gains if gains is not None else CtrGains.paper_sec4e(), rate_hz)
        if int(n_model_nodes) < 3:
            raise ParameterError("n_model_nodes", f"must be >= 3, got {n_model_nodes}")
        self.n_model_nodes = int(n_model_nodes)
        self.max_model_force = (
            None if max_model_force is None else check_positive("max_model_force", max_model_force)
        )
        self.bias_correction = bool(bias_correction)
        if int(max_consecutive_rod_failures) < 1:
            raise ParameterError("max_consecutive_rod_failures", "must be >= 1")
        self.max_consecutive_rod_failures = int(max_consecutive_rod_failures)
        self.rod_method = rod_method
        self._k = np.diag(np.asarray(pair.stiffness_matrix, dtype=np.float64)).copy()
        # π² EI_min (N·m²): the Euler load is this / (4 l²), euler_buckling_load
        self._pi2_kbend = float(math.pi**2 * min(self._k[0], self._k[1]))
        self._layouts: list[_Layout] = []
        # Preallocated rod models (RodSolver), built on the first solve so that they start
        # cold: the warm-started one of the running loop (key True, dropped by reset) and
        # a cold one for the stateless maps desired_tip / static_command (key False).
        self._solvers: dict[bool, RodSolver | None] = {True: None, False: None}
        self._u_model = np.empty((self.n_model_nodes, 3))  # û on the model grid, per tick

    def reset(self, reading: ShapeReading, master: MasterReading) -> None:
        """Initialise the backward differences; the next solve starts the model cold."""
        super().reset(reading, master)
        self._solvers[True] = None

    # -- the Fig. 9 computation ---------------------------------------------------------
    def desired_tip(self, reading: ShapeReading, fs: ArrayLike) -> tuple[Array, bool]:
        """Tip ``qd`` of the measured shape taken at rest and loaded with ``−fs`` (Fig. 9).

        Stateless (a cold rod solve, as :meth:`static_command`); :meth:`step` computes the
        same with a solver warm-started from the previous tick.

        Parameters
        ----------
        reading : ShapeReading
            Measured shape (validated).
        fs : array_like, shape (3,)
            Master force of eq. (19), N.

        Returns
        -------
        qd : ndarray, shape (3,)
            Desired tip, m.
        clipped : bool
            The model force was clipped to ``max_model_force``.

        Raises
        ------
        ConvergenceError
            The rod model could not be solved.
        """
        return self._desired_tip(reading, as_vector("fs", fs, 3), warm=False)

    def _desired_tip(self, reading: ShapeReading, fs: Array, *, warm: bool) -> tuple[Array, bool]:
        length = float(reading.s[-1] - reading.s[0])
        if self.max_model_force is not None:
            limit = self.max_model_force
        else:  # half the Euler load (euler_buckling_load)
            limit = 0.5 * (self._pi2_kbend / (4.0 * length**2))
        # The rod is solved in the measured base frame (origin at the base station, axes
        # of the measured base rotation R0): the model is frame-covariant, so the load
        # is rotated into it and the tip displacement back.
        pos = np.asarray(reading.positions, dtype=np.float64)
        rot = None if reading.rotations is None else np.asarray(reading.rotations,
                                                                 dtype=np.float64)
        f_model = np.empty(3)
        rot0 = np.empty((3, 3))
        code = model_load(fs, pos, _NO_ROTATIONS if rot is None else rot,
                           limit, MAX_FORCE_FACTOR, f_model, rot0)
        clipped = bool(code & 1)
        if code & 2:  # measured base frame not orthonormal: use its nearest rotation
            u_, _, vt = np.linalg.svd(rot0)
            rot0 = np.ascontiguousarray(u_ @ vt)
            f_model = rot0.T @ f_model
        u_hat = self._model_curvature(reading, length)
        exact = self.rod_method == "exact"
        qd = np.empty(3)
        try:
            solver = self._solvers[warm]
            if solver is None:
                solver = RodSolver(
                    Rod(length=length, stiffness=self._k, precurvature=u_hat.copy(),
                        n_nodes=self.n_model_nodes),
                    warm_start=warm,
                )
                self._solvers[warm] = solver
            else:
                solver.set_precurvature(u_hat, length)
            tip1 = solver.tip_position(f_model, exact=exact)  # raises ConvergenceError
            # unloaded tip r0(L) for the bias correction (= the exact solve at zero load)
            tip0 = solver.unloaded_tip_position() if self.bias_correction else tip1
            origin = pos[-1] if self.bias_correction else pos[0]
            if not model_tip(tip1, tip0, self.bias_correction, rot0, origin, qd):
                raise ConvergenceError("rod model returned a non-finite tip")
        except (ConvergenceError, ParameterError) as exc:
            self._solvers[warm] = None  # the next solve starts cold from a fresh model
            if isinstance(exc, ParameterError):
                raise ConvergenceError(f"rod model of the measured shape: {exc}") from exc
            raise
        return qd, clipped

    def _layout(self, s: Array, length: float) -> _Layout:
        """The precomputed estimator of this station layout (built on first sight).

        The estimator's regression operator depends on the station layout only; the
        layout is fixed in units of the current length, and the estimator is
        scale-equivariant (window = 10 % of the length), so it is built once on the
        normalised layout σ = s / L and fed positions / L: û = û_σ / L.
        """
        s = np.asarray(s, dtype=np.float64)
        for i, lay in enumerate(self._layouts):
            if same_layout(s, lay.sigma, length, 1e-12):
                if i:
                    self._layouts.insert(0, self._layouts.pop(i))
                return lay
        sigma = (s - s[0]) / length
        est = CurvatureEstimator(sigma, len(sigma))
        s_est = np.asarray(est.s, dtype=np.float64)
        grid = np.linspace(0.0, 1.0, self.n_model_nodes)
        eye = np.eye(len(sigma))
        interp = np.column_stack([np.interp(grid, s_est, eye[i]) for i in range(len(sigma))])
        lay = _Layout(sigma, est, s_est, np.ascontiguousarray(interp))
        self._layouts.insert(0, lay)
        del self._layouts[4:]
        return lay

    def _estimate(self, reading: ShapeReading, length: float) -> tuple[_Layout, Array]:
        """û_σ (curvature per unit normalised arc length) at the layout's nodes, (m, 3)."""
        lay = self._layout(reading.s, length)
        if reading.rotations is not None:
            try:
                return lay, lay.estimator.curvature_from_frames(reading.rotations)
            except SensorError:  # finite frames (validated) but a non-finite estimate
                raise ConvergenceError(
                    "curvature estimate of the measured shape is not finite") from None
        pos = np.asarray(reading.positions, dtype=np.float64)
        x = (pos - pos[0]) / length
        return lay, lay.estimator.curvature(np.ascontiguousarray(x, dtype=np.float64))

    def _curvature(self, reading: ShapeReading, length: float) -> tuple[Array, Array]:
        """û of the measured shape, (s (k,) m, curvature (k, 3) 1/m), by the rod package's
        estimator (see :meth:`_layout`)."""
        lay, u = self._estimate(reading, length)
        return lay.s_est * length, u / length

    def _model_curvature(self, reading: ShapeReading, length: float) -> Array:
        """û on the model grid (n_model_nodes, 3), 1/m: the estimate interpolated linearly."""
        lay, u = self._estimate(reading, length)
        interp_scale(lay.interp, u, length, self._u_model)
        return self._u_model

    def step(self, reading: ShapeReading, master: MasterReading) -> CtrCommand:
        """One controller tick (see the class docstring).

        Raises
        ------
        SensorError
            Unusable reading (NaN, too few stations...).
        ConvergenceError
            ``max_consecutive_rod_failures`` model solves failed in a row.
        """
        validate_reading(reading)
        mem = self._memory(reading, master)
        h = self.dt
        p = master_position(master)
        q = np.asarray(reading.tip, dtype=np.float64)
        theta = np.asarray(reading.joints, dtype=np.float64)
        fs = np.empty(3)
        # eq. (19) with backward-difference velocities (= master_force, compiled)
        eq19_backward(self._kc1, self._kc2, h, p, mem.p, q, mem.q, fs)
        self.counters.ticks += 1
        rod_failed = clipped = saturated = False
        try:
            qd, clipped = self._desired_tip(reading, fs, warm=True)
        except ConvergenceError as exc:
            rod_failed = True
            self.counters.rod_failures += 1
            self.counters.consecutive_rod_failures += 1
            if self.counters.consecutive_rod_failures >= self.max_consecutive_rod_failures:
                raise ConvergenceError(
                    f"controller rod model failed {self.counters.consecutive_rod_failures} "
                    f"ticks in a row (last at t = {reading.t:.6g} s, |fs| = "
                    f"{np.linalg.norm(fs):.4g} N): {exc}"
                ) from exc
        theta_d, theta_dot_d = np.empty(3), np.empty(3)
        if rod_failed:
            theta_d = mem.theta_d.copy()
            qd = kinematic_tip(self.pair, theta_d)
            theta_dot_d[:] = 0.0
        else:
            self.counters.consecutive_rod_failures = 0
            if not joint_target(self._P, qd, theta, mem.theta_d, h, theta_d, theta_dot_d):
                # unreachable qd: nearest reachable point (slow, rare)
                theta_d, saturated, qd = ik_choice(self.pair, qd, theta)
                theta_dot_d = (theta_d - mem.theta_d) / h
        self.counters.saturated += int(saturated)
        self.counters.model_force_clipped += int(clipped)
        cmd = JointCommand(theta_d, theta_dot_d, self._kc3_mat, self._kc4_mat)
        # (the drive evaluates the PD law with its own joint velocity)
        mem.p, mem.q, mem.theta, mem.theta_d = p.copy(), q.copy(), theta.copy(), theta_d.copy()
        return CtrCommand(reading.t, fs, cmd, qd, saturated, clipped, rod_failed)

    def static_command(self, reading: ShapeReading, master_position: ArrayLike) -> CtrCommand:
        """The command at rest (all velocities zero), without touching the controller state.

        This is the controller's steady-state map used by
        :func:`~flexteleop.ctr.steady_state`.
        """
        validate_reading(reading)
        p = as_vector("master_position", master_position, 3)
        fs = self.master_force(p, np.asarray(reading.tip, dtype=np.float64), np.zeros(3),
                               np.zeros(3))
        qd, clipped = self._desired_tip(reading, fs, warm=False)
        theta_d, saturated, qd = ik_choice(
            self.pair, qd, np.asarray(reading.joints, dtype=np.float64))
        cmd = JointCommand(theta_d, np.zeros(3), self._kc3_mat, self._kc4_mat)
        return CtrCommand(reading.t, fs, cmd, qd, saturated, clipped, False)


def ik_choice(pair: TubePair, target: Array, reference: Array) -> tuple[Array, bool, Array]:
    """Joints for ``target`` (branch nearest ``reference``), saturated flag, tip sent to.

    The compiled closed form when reachable (the tip is ``target``); otherwise the
    nearest reachable point (:func:`solve_ik_nearest`, slow but rare) and its tip.
    """
    joints = solve_ik_nearest_fast(pair, target, reference)
    if joints is not None:
        return joints, False, target
    choice = solve_ik_nearest(pair, target, reference)
    return choice.joints_rad_m, choice.saturated, choice.achieved_m


class Ctr5PositionExchange(TubeRobotController):
    """The paper's controller on the N-tube torsional model (module docstring).

    Parameters
    ----------
    robot : TubeRobot
        The controller's model (only model data; e.g. the torsion-free variant for the
        torsion-cost study).
    gains : Ctr5Gains
    rate_hz : float
        Hz.
    damping : float
        DLS damping ``λ`` (m, on the 1 cm ~ 1 rad weighted Jacobian).
    max_step : float
        Cap of the weighted joint step per tick (rad, or 1 cm per rad); a larger step
        is scaled down and flagged ``saturated``.
    secondary_gain : float
        ``k₂`` of the secondary step (per tick).
    limit_band : float
        Translation-limit band of ``H``, m.
    margin_safe : float
        Below this stability margin the relative-rotation term of ``H`` is switched on
        (weight grows linearly to ``secondary_gain`` at margin 0).
    stability_every : int
        Jacobi test of the commanded target every this many ticks (0: never).
    jacobian_every : int
        Recompute the loaded Jacobian every this many ticks (1: every tick).
    max_model_force : float
        Largest ``|fs|`` applied to the model, N; larger is scaled down and flagged.
    linear_displacement : bool
        Use ``qd = q + C(θ, −fs) (−fs)`` with the model's loaded compliance ``C`` (one
        warm solve per tick instead of two; first order in ``fs``) instead of the exact
        ``FK(θ, −fs) − FK(θ, 0)``; forces the Jacobian every tick.
    model_load : {"minus_fs", "plus_fs"}
        ``"minus_fs"`` (default, the paper's Fig. 9): ``qd = q + FK(θ, −fs) − FK(θ, 0)``.
        ``"plus_fs"``: ``qd = q − (FK(θ, fs) − FK(θ, 0))``, the same to first order in
        ``fs``; at rest (``qd = FK(θ, 0)``) it gives ``FK(θ, fe) = FK(θ, fs)``, i.e.
        ``fe = fs`` exactly when the model is the plant, but it loads the model in
        compression when the master leads the tip axially (a 5 mm step buckles the
        fig5 model). ``"minus_fs"`` loads it in tension and leaves a second-order force
        error at rest that the stiff axial direction amplifies (docs/ctr5-teleop.md,
        "Which load").
    velocity_feedforward : bool
        Send ``θ̇d = (θd − θd_prev)/h`` (backward difference, as the tube-pair controller
        of ``flexteleop.ctr`` does) instead of ``θ̇d = 0``. Default False: the ctr5
        stability analysis assumes ``θ̇d = 0``.
    saturation_tol : float
        A step whose predicted tip misses ``qd`` by more than this (m) is flagged
        ``saturated``.
    ik_iterations : int
        DLS steps per tick (default 1: the law above). ``n > 1``: after the first step
        (loaded Jacobian, from the measured joints) ``n − 1`` Newton steps on the
        unloaded model ``FK(θd, 0) = qd`` from the last iterate (unloaded Jacobian, no
        secondary step); ``max_step`` then caps the tick's whole step ``θd − θ``. This
        is the exact IK of the tube-pair controller of ``flexteleop.ctr``, which
        ``velocity_feedforward`` needs: one capped step from the measured joints plus the
        feedforward feeds the measured joint velocity back (a period-2 chatter on the
        torsion-rigid pair, ``docs/ctr5-teleop.md``). Each extra step costs one model
        solve.
    """

    def __init__(self, robot: TubeRobot, gains: Ctr5Gains | None = None, *,
                 rate_hz: float = 1000.0, damping: float = 1e-4, max_step: float = 0.05,
                 secondary_gain: float = 0.02, limit_band: float = 0.01,
                 margin_safe: float = 0.2, stability_every: int = 100,
                 jacobian_every: int = 1, max_model_force: float = 1.0,
                 linear_displacement: bool = False, model_load: str = "minus_fs",
                 velocity_feedforward: bool = False,
                 saturation_tol: float = 1e-6, ik_iterations: int = 1) -> None:
        super().__init__(robot, gains if gains is not None else Ctr5Gains(), rate_hz)
        self.damping = check_positive("damping", damping)
        self.max_step = check_positive("max_step", max_step)
        self.secondary_gain = check_nonnegative("secondary_gain", secondary_gain)
        self.limit_band = check_positive("limit_band", limit_band)
        self.margin_safe = check_positive("margin_safe", margin_safe)
        self.stability_every = check_count("stability_every", stability_every, 0)
        self.jacobian_every = check_count("jacobian_every", jacobian_every, 1)
        self.max_model_force = check_positive("max_model_force", max_model_force)
        self.saturation_tol = check_positive("saturation_tol", saturation_tol)
        self.velocity_feedforward = bool(velocity_feedforward)
        self.ik_iterations = check_count("ik_iterations", ik_iterations, 1)
        self.linear_displacement = bool(linear_displacement)
        if model_load not in ("minus_fs", "plus_fs"):
            raise ParameterError("model_load", f'must be "minus_fs" or "plus_fs", got '
                                 f"{model_load!r}")
        self.model_load = model_load
        self._load_sign = -1.0 if model_load == "minus_fs" else 1.0
        if self.linear_displacement:
            self.jacobian_every = 1
        self._thd_prev: Array | None = None
        # data of project_joints for the compiled IK step: each group's first tube, the
        # tube lengths (m)
        self._group_first = np.array([grp[0] for grp in robot.translation_groups],
                                     dtype=np.int64)
        self._lengths = np.array([t.length_m for t in robot.tubes], dtype=np.float64)
        self._free = robot.solver()     # FK(θ, 0)
        self._loaded = robot.solver()   # FK(θ, −fs)
        self._check = robot.solver()    # stability of the commanded target
        self._jac: Array | None = None
        self._margin = math.nan

    def reset(self, reading: ShapeReading, master: MasterReading, *,
              previous_tip: ArrayLike | None = None) -> None:
        """Initialise the differences (``previous_tip``: :meth:`TubeRobotController.reset`);
        the model solvers start cold."""
        super().reset(reading, master, previous_tip=previous_tip)
        for s in (self._free, self._loaded, self._check):
            s.reset()
        self._jac = None
        self._margin = math.nan
        # θd_prev of the first feedforward difference: the measured joints (as the
        # tube-pair controller's reset), so a first-tick jump is fed forward too
        self._thd_prev = np.array(reading.joints, dtype=np.float64)
        self.counters = Ctr5Counters()

    def model_tips(self, theta: Array, force: Array) -> tuple[Array, Array]:
        """``FK(θ, 0)`` and ``FK(θ, force)`` of the model (warm), each (3,), m."""
        a, b = theta[: self.n_tubes], self._beta(theta)
        return self._free.solve(a, b), self._loaded.solve(a, b, force)

    def _grad_h(self, theta: Array) -> Array:
        """Gradient of the secondary cost H at ``theta`` (J,)."""
        g = np.zeros(self.n_joints)
        n = self.n_tubes
        band = self.limit_band
        for k in range(self.n_joints - n):
            j = n + k
            for d, sgn in ((theta[j] - self._lo[j], 1.0), (self._hi[j] - theta[j], -1.0)):
                if d < band:
                    g[j] -= sgn * 2.0 * (band - d) / band**2 * 1e-2
        if math.isfinite(self._margin) and self._margin < self.margin_safe:
            w = (self.margin_safe - max(self._margin, 0.0)) / self.margin_safe
            for i in range(n - 1):  # H = Σ w (1 + cos(α_i − α_{i+1})), largest at Δα = π
                d = math.sin(theta[i] - theta[i + 1])
                g[i] -= w * d
                g[i + 1] += w * d
        return g

    def ik_step(self, theta: Array, q: Array, qd: Array, jac: Array, *,
                secondary: bool = True) -> tuple[Array, Array, bool]:
        """One limited DLS step from measured ``theta`` towards ``qd`` (with the
        secondary step unless ``secondary`` is False).

        Returns
        -------
        theta_d : ndarray, shape (J,)
        q_pred : ndarray, shape (3,)
            Tip predicted for ``theta_d``, ``q + J (θd − θ)``, m.
        saturated : bool
            The step was capped or limited by a joint limit, and misses ``qd``.
        """
        theta_d = np.empty(self.n_joints)
        q_pred = np.empty(3)
        saturated = ik_step_kernel(
            theta, q, qd, jac, self._w, self.damping,
            self.secondary_gain if secondary else 0.0, self._lo,
            self._hi, self.limit_band, self._margin, self.margin_safe, self.max_step,
            self.saturation_tol, self.n_tubes, self._tube_group, self._group_first,
            self._lengths, 1e-4, theta_d, q_pred)
        return theta_d, q_pred, bool(saturated)

    #: Branch test of :meth:`_stable_target`: a model tip may miss its linear prediction
    #: by at most this fraction of the predicted motion (+ ``BRANCH_ABS_M``); a larger
    #: miss is a jump to another branch or a fold in between (where the branch's
    #: Jacobian and compliance diverge). In the ``ctr5`` scenario the misses on one branch
    #: reach 0.51 of the motion (the first tick of the 5.4 mm step, 1 N model load) and
    #: ≤ 0.25 afterwards; the snap of ``tests/ctr5/test_ctr5_snap.py`` moves the tip
    #: > 10 mm for a predicted motion of a few mm.
    BRANCH_REL = 1.0
    BRANCH_ABS_M = 1e-5

    def _same_branch(self, y: Array, y_pred: Array, motion: Array) -> bool:
        miss = float(np.linalg.norm(y - y_pred))
        return (not self._check.last_fell_back
                and miss <= self.BRANCH_REL * float(np.linalg.norm(motion)) + self.BRANCH_ABS_M)

    def _stable_target(self, theta: Array, theta_d: Array, force: Array,
                       jac_loaded: Array | None = None) -> tuple[Array, bool]:
        """Halve ``θd − θ`` until the model at ``θd`` (load ``force``) is stable **on the
        branch the robot is on**, else hold the measured joints.

        The branch is the unloaded model at the measured joints (``FK(θ, 0)``, followed
        warm since the reset). From it the check solver is loaded at ``θ`` and then moved
        to each candidate, warm; a step is accepted only if (a) each warm Newton
        converged (a fall-back solve from rest means the followed branch ended: a fold
        lies between, the robot would snap), (b) each tip agrees with the linear
        prediction (``FK(θ, 0) + C f``, then ``FK(θ, f) + J (θd − θ)``) within
        ``BRANCH_REL`` of the predicted motion + ``BRANCH_ABS_M`` (a converged solution
        on another branch, or the steep approach to a fold), and (c) the Jacobi test
        passes. A solver that returns "a stable branch wherever one exists" would
        otherwise pass a target beyond the fold: the snapped configuration is stable, but
        reaching it is the snap. If the load itself fails (a) or (b) at ``θ`` the
        joints are held.

        Cost: position-only sensitivities (``C`` of the free solver by
        ``position_sensitivity``; the loaded Jacobian of this tick, ``jac_loaded``, when
        the check solver arrives at the loaded solver's equilibrium — same tube angles to
        1e-9 rad and tip to 1e-12 m — else ``position_jacobian`` of the check solver),
        and the first candidate warm-started from the loaded solver in that case.
        """
        self.counters.stability_checks += 1
        chk, free = self._check, self._free
        n = self.n_tubes
        a, b = theta[:n], self._beta(theta)
        try:
            if free.is_solved_at(a, b):
                y_free = free.tip_position_m   # this tick's FK(θ, 0), already converged
            else:
                y_free = free.solve(a, b)
            comp0 = free.position_sensitivity()[1]
            # from the free solution, with its partials: the load's change is predicted
            chk.warm_start_from(free)
            y_load = chk.solve(a, b, force)
            d_load = comp0 @ force
            if not self._same_branch(y_load, y_free + d_load, d_load):
                self._margin = -1.0
                return theta.copy(), True
            ld = self._loaded
            same_as_loaded = (jac_loaded is not None and ld.last_status == 0
                              and np.abs(chk.tube_angles_rad - ld.tube_angles_rad).max() <= 1e-9
                              and np.abs(y_load - ld.tip_position_m).max() <= 1e-12)
            # the check solver reached the loaded solver's equilibrium (same tube angles
            # and tip): its loaded Jacobian is the tick's
            jac: Array = (jac_loaded if same_as_loaded and jac_loaded is not None
                          else chk.position_jacobian())
            ref = chk.snapshot()
        except ConvergenceError:
            self._margin = -1.0
            return theta.copy(), True
        for k in range(6):
            cand = theta + (theta_d - theta) * 0.5**k
            if k == 0 and same_as_loaded:
                # the same equilibrium, with the partials of this tick's Jacobian: the
                # step to the candidate is predicted (fewer Newton passes)
                chk.warm_start_from(ld)
            else:
                chk.restore(ref)
            try:
                y = chk.solve(cand[:n], self._beta(cand), force)
                dy = jac @ (cand - theta)
                same = self._same_branch(y, y_load + dy, dy)
                stable, margin = chk.stability()
                if not same:
                    stable, margin = False, min(margin, 0.0)
            except ConvergenceError:
                stable, margin = False, -1.0
            if k == 0:
                self._margin = margin
            if stable:
                return cand, k > 0
        return theta.copy(), True

    def step(self, reading: ShapeReading, master: MasterReading) -> Ctr5Command:
        """One tick (module docstring).

        Raises
        ------
        SensorError
            Unusable reading.
        """
        validate_reading5(reading, self.n_joints)
        if self._p_prev is None or self._q_prev is None:
            self.reset(reading, master)
        assert self._p_prev is not None and self._q_prev is not None
        h = self.dt
        p = np.asarray(master.position, dtype=np.float64)
        q = np.asarray(reading.tip, dtype=np.float64)
        theta = np.asarray(reading.joints, dtype=np.float64)
        # eq. (19) and the model load (master_force, then −fs or +fs, clipped), compiled
        fs = np.empty(3)
        f_model = np.empty(3)
        clipped = bool(master_force_kernel(p, q, self._p_prev, self._q_prev, h, self._kc1,
                                            self._kc2, self._load_sign, self.max_model_force,
                                            fs, f_model))
        c = self.counters
        c.ticks += 1
        if clipped:
            c.model_force_clipped += 1
        failed = saturated = limited = False
        disp = np.zeros(3)
        y0: Array | None = None
        try:
            if self.linear_displacement:
                self._loaded.solve(theta[: self.n_tubes], self._beta(theta), f_model)
                jac6, comp6 = self._loaded.sensitivity()
                self._jac = jac6[:3]
                disp = -self._load_sign * (comp6[:3, :3] @ f_model)
            else:
                y0, y1 = self.model_tips(theta, f_model)
                disp = -self._load_sign * (y1 - y0)
                if self._jac is None or c.ticks % self.jacobian_every == 0:
                    self._jac = self._loaded.position_jacobian()
        except (ConvergenceError, ParameterError):
            failed = True
            c.rod_failures += 1
        if failed or self._jac is None:
            theta_d, qd = theta.copy(), q.copy()
        else:
            qd = q + disp
            # IK of qd on the model's kinematic map θ -> FK(θ, 0), from the measured joints
            # (the tube-pair controller's closed-form IK of eq. (13)): the error is taken
            # from the model's unloaded tip y0, so that in contact the tissue deflection
            # q − y0 is kept and fe = fs at rest (docs/ctr5-teleop.md).
            y_ref = y0 if y0 is not None else q
            theta_d, q_pred, saturated = self.ik_step(theta, y_ref, qd, self._jac)
            # ik_iterations > 1: Newton on FK(θd, 0) = qd from there (the tube-pair
            # controller's exact IK; a failed model solve keeps the last iterate)
            for _ in range(self.ik_iterations - 1):
                try:
                    tip = self._free.solve(theta_d[: self.n_tubes], self._beta(theta_d))
                    jac_free = self._free.position_jacobian()
                except (ConvergenceError, ParameterError):
                    break
                theta_d, q_pred, saturated = self.ik_step(theta_d, tip, qd, jac_free,
                                                          secondary=False)
            if self.ik_iterations > 1:  # max_step caps the whole tick's step
                step = float(np.abs((theta_d - theta) / self._w).max())
                if step > self.max_step:
                    theta_d = theta + (theta_d - theta) * (self.max_step / step)
                    q_pred, saturated = y_ref + self._jac @ (theta_d - theta), True
            q_pred = q_pred + (q - y_ref)
            if self.stability_every and (c.ticks - 1) % self.stability_every == 0:
                theta_d, limited = self._stable_target(
                    theta, theta_d, f_model, None if self.linear_displacement or
                    self.jacobian_every != 1 else self._jac)
                if limited:
                    q_pred = q + self._jac @ (theta_d - theta)
                    c.unstable_limited += 1
            if saturated or limited:
                qd = q_pred
        c.saturated += int(saturated)
        theta_dot_d = self._zero_j
        if self.velocity_feedforward and self._thd_prev is not None:
            theta_dot_d = (theta_d - self._thd_prev) / h
        self._thd_prev = theta_d.copy()
        cmd = JointCommand(theta_d, theta_dot_d, self._kc3_mat, self._kc4_mat)
        return Ctr5Command(reading.t, fs, cmd, qd, saturated, clipped, failed,
                           limited, self._margin)

    def solve_ik(self, target: ArrayLike, theta0: ArrayLike, force: ArrayLike | None = None,
                 *, tol: float = 1e-7, max_iter: int = 200) -> tuple[Array, Array, bool]:
        """Iterate :meth:`ik_step` on the model to convergence (stateless use, tests).

        Parameters
        ----------
        target : array_like, shape (3,), m
        theta0 : array_like, shape (J,)
        force : array_like, shape (3,), N, optional — dead tip load of the model.

        Returns
        -------
        theta : ndarray, shape (J,)
        tip : ndarray, shape (3,), m — ``FK(θ, force)``.
        reached : bool — ``|tip − target| <= tol``.
        """
        tgt = as_vector("target", target, 3)
        th = as_vector("theta0", theta0, self.n_joints).copy()
        f = np.zeros(3) if force is None else as_vector("force", force, 3)
        solver = self.robot.solver()
        tip = solver.solve(th[: self.n_tubes], self._beta(th), f)
        for _ in range(max_iter):
            if float(np.linalg.norm(tgt - tip)) <= tol:
                return th, tip, True
            jac = solver.position_jacobian()
            th, _, _ = self.ik_step(th, tip, tgt, jac)
            tip = solver.solve(th[: self.n_tubes], self._beta(th), f)
        return th, tip, bool(np.linalg.norm(tgt - tip) <= tol)
