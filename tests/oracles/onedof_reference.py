"""Independent reference: the continuous-time closed loop integrated by ``solve_ivp``.

It shares nothing with the fast path but the models: no matrices, no discretisation.
Each right-hand-side evaluation asks the environment for ``fe``, the sensor for a
:class:`Measurement` and the controller object for ``(fm, fs)``. Accelerations for the
exact ``ḟm`` are resolved by fixed-point passes: ``fm`` never uses an acceleration and
``fs`` does not act on ``p̈`` or ``q̈2``, so the second pass is exact (the loop is
nilpotent) and a third confirms it. Used by the tests and the benchmark only.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from flexteleop.errors import ConvergenceError
from flexteleop.onedof.controllers.base import make_controller
from flexteleop.onedof.environment import Environment1DOF
from flexteleop.onedof.params import TeleoperatorParams
from flexteleop.onedof.plant import DQ2, Q2, Plant1DOF
from flexteleop.onedof.sensor import measure
from flexteleop.operators import OperatorForce

__all__ = ["reference_rhs", "simulate_1dof_reference"]


def reference_rhs(
    params: TeleoperatorParams,
    environment: Environment1DOF,
    operator: OperatorForce,
    *,
    controller: str = "proposed",
    derivative: str = "exact",
    tau_d_s: float = 1e-3,
):  # type: ignore[no-untyped-def]
    """Return ``(rhs(t, z) -> ż, z0, outputs(t, z) -> (fm, fs, fe))`` of the closed loop."""
    plant = Plant1DOF(params)
    ctrl = make_controller(controller, params, derivative=derivative, tau_d_s=tau_d_s)
    a, b = plant.A, plant.B

    def forces(t: float, z: NDArray[np.float64]) -> tuple[float, float, float, float,
                                                           NDArray[np.float64]]:
        x, xi = z[:6], z[6:]
        fe = float(environment.force(x[Q2], x[DQ2]))
        fh = float(operator(t))
        u = (0.0, 0.0)
        for _ in range(3):
            xdot = a @ x + b @ np.array([u[0], u[1], fh, fe])
            u_new = ctrl.output(xi, measure(x, xdot))
            if np.allclose(u_new, u, rtol=1e-15, atol=0.0):
                return u_new[0], u_new[1], fh, fe, xdot
            u = u_new
        raise ConvergenceError("acceleration measurement loop did not settle")

    def rhs(t: float, z: NDArray[np.float64]) -> NDArray[np.float64]:
        fm, fs, fh, fe, xdot = forces(t, z)
        xi_dot = ctrl.state_derivative(z[6:], measure(z[:6], xdot))
        return np.concatenate([xdot, xi_dot])

    x0 = np.zeros(6)
    z0 = np.concatenate([x0, ctrl.initial_state(measure(x0, a @ x0))])
    return rhs, z0, forces


def simulate_1dof_reference(
    params: TeleoperatorParams,
    environment: Environment1DOF,
    operator: OperatorForce,
    *,
    controller: str = "proposed",
    duration_s: float,
    t_eval: NDArray[np.float64] | None = None,
    derivative: str = "exact",
    tau_d_s: float = 1e-3,
    method: str = "Radau",
    rtol: float = 1e-9,
    atol: float = 1e-12,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Integrate the continuous closed loop with ``solve_ivp``.

    Returns
    -------
    t : ndarray, shape (n,)
        Times, s.
    z : ndarray, shape (n, 6 + n_ξ)
        Closed-loop state ``[p, q1, q2, ṗ, q̇1, q̇2, ξ...]`` at ``t``.
    """
    rhs, z0, _ = reference_rhs(params, environment, operator, controller=controller,
                               derivative=derivative, tau_d_s=tau_d_s)
    sol = solve_ivp(rhs, (0.0, duration_s), z0, method=method, t_eval=t_eval, rtol=rtol,
                    atol=atol)
    if not sol.success:
        raise ConvergenceError(f"reference solve_ivp failed: {sol.message}")
    return sol.t, sol.y.T
