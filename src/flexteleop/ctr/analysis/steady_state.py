"""Steady states of the CTR teleoperator and the stiffness the operator feels.

At rest all velocities vanish, so the massless joint law (see :mod:`._plant`) reduces to
``Ks (θ − θd) = τ_load`` with ``θd`` the controller's target for the current reading.
:func:`steady_state` solves ``θ − θd(θ) − Ks⁻¹ τ_load(θ) = 0`` for the joints with
``scipy.optimize.root``, evaluating the *same* plant, sensor and controller code the
time simulation uses (the controller through its ``static_command``), so the time
simulation must converge to it (a test checks this).

:func:`transmitted_stiffness` differentiates the steady-state operator force
``fh = −fm`` with respect to the master position (forward differences), giving the
3×3 stiffness the operator feels at a palpation site.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import root

from flexteleop._validation import as_vector, check_positive
from flexteleop.core.reprs import short_repr
from flexteleop.ctr.plant import CtrSlave
from flexteleop.errors import ConvergenceError
from flexteleop.mechanics.tubes.pair import TubePair
from flexteleop.spatial.interfaces import Array, CtrCommand, Environment, ShapeReading
from flexteleop.spatial.sensor import BackboneShapeSensor

__all__ = [
    "ACCEPT_RESIDUAL", "CtrSteadyState", "StiffnessResult", "steady_state", "transmitted_stiffness",
]

#: Largest residual (rad, mm units) accepted when hybr stalls at the rod solver's precision.
ACCEPT_RESIDUAL = 1e-5


class _StaticController(Protocol):
    def static_command(self, reading: ShapeReading, master_position: ArrayLike) -> CtrCommand: ...


@short_repr
@dataclass(frozen=True)
class CtrSteadyState:
    """Rest configuration of the teleoperator for a fixed master position.

    Parameters
    ----------
    master_position_m : ndarray, shape (3,)
        ``p``, m.
    joints_rad_m, theta_d_rad_m : ndarray, shape (3,)
        Joints ``[θ1, θ2, l]`` and joint target, rad, rad, m.
    tip_m : ndarray, shape (3,)
        True tip, m.
    tip_force_N : ndarray, shape (3,)
        Tissue force on the tip ``fe``, N.
    master_force_N : ndarray, shape (3,)
        Force on the master ``fm`` (``fs`` for the proposed controller), N; the operator
        holds the master with ``fh = −fm``.
    residual : float
        Final ``|θ − θd − Ks⁻¹τ_load|`` with the components in rad, rad and mm (the
        solver's scaling): a convergence measure of mixed units, hence no suffix.
    nfev : int
        Steady-state map evaluations.
    saturated : bool
        The controller saturated its target at the steady state.
    """

    master_position_m: Array
    joints_rad_m: Array
    theta_d_rad_m: Array
    tip_m: Array
    tip_force_N: Array
    master_force_N: Array
    residual: float
    nfev: int
    saturated: bool

    @property
    def operator_force_N(self) -> Array:
        """``fh = −fm``, shape (3,), N."""
        return -self.master_force_N


def steady_state(
    pair: TubePair,
    controller: _StaticController,
    environment: Environment,
    master_position: ArrayLike,
    joints0: ArrayLike,
    *,
    n_nodes: int = 41,
    n_stations: int = 21,
    joint_load: bool = True,
    xtol: float = 1e-9,
) -> CtrSteadyState:
    """Solve for the rest configuration of slave + controller at a fixed master position.

    Parameters
    ----------
    pair : TubePair
        The slave's tube pair (plant).
    controller : PositionExchangeCtrController or ConventionalCtrController
        Anything with ``static_command(reading, master_position)``.
    environment : Environment
        Tissue.
    master_position : array_like, shape (3,)
        m.
    joints0 : array_like, shape (3,)
        Initial guess of the joints (e.g. the previous steady state), rad, rad, m.
    n_nodes, n_stations : int
        Plant rod nodes and (noise-free) sensor stations.
    joint_load : bool
        As for :class:`CtrSlave`.
    xtol : float
        Relative tolerance of ``scipy.optimize.root`` (hybr).

    Raises
    ------
    ConvergenceError
        The root finder did not converge.
    """
    p = as_vector("master_position", master_position, 3)
    x0 = as_vector("joints0", joints0, 3)
    check_positive("xtol", xtol)
    sensor = BackboneShapeSensor(n_stations)
    cache: dict[bytes, tuple[CtrSlave, CtrCommand, Array]] = {}
    scale = np.array([1.0, 1.0, 1e-3])  # unknowns in rad, rad, mm: well scaled for hybr

    def evaluate(z: Array) -> tuple[CtrSlave, CtrCommand, Array]:
        theta = z * scale
        key = theta.tobytes()
        if key not in cache:
            slave = CtrSlave(pair, theta, environment=environment, n_nodes=n_nodes,
                             joint_load=joint_load)
            cmd = controller.static_command(sensor.read(slave), p)
            load = slave._load()
            r = theta - cmd.joints.theta_d - np.linalg.solve(cmd.joints.stiffness, load)
            cache.clear()
            cache[key] = (slave, cmd, r / scale)
        return cache[key]

    sol = root(lambda z: evaluate(z)[2], x0 / scale, method="hybr",
               options={"xtol": xtol, "maxfev": 300})
    slave, cmd, r = evaluate(sol.x)
    res = float(np.linalg.norm(r))
    if not sol.success and res > ACCEPT_RESIDUAL:
        raise ConvergenceError(
            f"steady state at master position {np.round(p, 6)} m not found: {sol.message} "
            f"(residual {res:.3g})"
        )
    st = slave.state()
    return CtrSteadyState(p, st.joints, cmd.joints.theta_d, st.tip, st.tip_force,
                       cmd.master_force, res, int(sol.nfev), bool(cmd.saturated))


@short_repr
@dataclass(frozen=True)
class StiffnessResult:
    """Stiffness felt by the operator at one site.

    Parameters
    ----------
    base : CtrSteadyState
        Steady state at the site's master position.
    stiffness_N_per_m : ndarray, shape (3, 3)
        ``∂fh/∂p``, N/m (column j: response to a master displacement along axis j).
    delta_m : float
        Finite-difference step, m.
    """

    base: CtrSteadyState
    stiffness_N_per_m: Array
    delta_m: float

    def along(self, direction: ArrayLike) -> float:
        """Directional stiffness ``nᵀ K n`` for a unit vector ``n``, N/m."""
        n = np.asarray(direction, dtype=np.float64)
        n = n / np.linalg.norm(n)
        return float(n @ self.stiffness_N_per_m @ n)


def transmitted_stiffness(
    pair: TubePair,
    controller: _StaticController,
    environment: Environment,
    master_position: ArrayLike,
    joints0: ArrayLike,
    *,
    delta: float = 2e-4,
    **kwargs: object,
) -> StiffnessResult:
    """3×3 stiffness felt by the operator: forward differences of steady-state ``fh``.

    Parameters
    ----------
    pair, controller, environment, master_position, joints0
        As for :func:`steady_state`.
    delta : float
        Master displacement of each difference, m.
    **kwargs
        Passed to :func:`steady_state`.
    """
    delta = check_positive("delta", delta)
    p0 = as_vector("master_position", master_position, 3)
    base = steady_state(pair, controller, environment, p0, joints0, **kwargs)  # type: ignore[arg-type]
    k = np.zeros((3, 3))
    for j in range(3):
        dp = np.zeros(3)
        dp[j] = delta
        ss = steady_state(pair, controller, environment, p0 + dp, base.joints_rad_m, **kwargs)  # type: ignore[arg-type]
        k[:, j] = (ss.operator_force_N - base.operator_force_N) / delta
    return StiffnessResult(base, k, delta)
