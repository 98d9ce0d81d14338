"""Benchmark suite ``tubes``: the N-tube torsional model at loop rate.

Load case: the shipped ``fig5`` robot (three tubes, five joints) with a loaded
tip (|F| = 0.06 N, base frame), integration step chosen so that the tip is within 1e-8 m
of a converged (fine-grid) solution; the row names report the measured error.

Rows (medians per call), each with a scipy reference timed in the same run:

* loop solve warm-started from the previous tick (``TubeLoopSolver.solve``; joints move by
  ~1 mrad per tick, the load by 0.1 %, jumping back every 8 ticks);
* solve from rest (the same call after ``reset()``);
* Jacobian (6 x 2N) and compliance (6 x 6) together at a converged state.

The reference is the same model solved by scipy: ``solve_ivp`` (RK45, rtol 1e-10) from the
tip with ``optimize.root`` on the same boundary unknowns; for the Jacobian row, forward
differences of that reference solve's tip position (1 + 2N + 3 solves).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .registry import BenchRow, register_suite, time_call

_SUITE = "tubes"
_STEP_M = 3.0e-3
_ALPHA = np.array([0.3, 0.5, 3.0])
_BETA_GROUPS = np.array([-0.15, -0.12])
_F = np.array([0.03, 0.05, -0.02])


def _scipy_solve(robot, alpha, beta, F):  # type: ignore[no-untyped-def]
    """Reference: the model's equations in NumPy, solve_ivp + optimize.root (slow)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import root
    from scipy.spatial.transform import Rotation

    n = robot.n_tubes
    kb = np.array([t.bending_stiffness for t in robot.tubes])
    kt = np.array([t.torsional_stiffness for t in robot.tubes])
    ends = np.array([beta[i] + robot.tubes[i].length_m for i in range(n)])
    tables = [t.section_table() for t in robot.tubes]
    tip = ends[0]
    brk = sorted({0.0, tip, *[e for e in ends if 0 < e < tip],
                  *[beta[i] + v for i in range(n) for v in np.concatenate(tables[i][:2])
                    if 0 < beta[i] + v < tip]})

    def uhat(i: int, s: float) -> np.ndarray:
        a, b, u = tables[i]
        for j in range(len(a)):
            if a[j] <= s - beta[i] < b[j]:
                return u[j]
        return np.zeros(2)

    def rhs(s, y, pres, uh):  # type: ignore[no-untyped-def]
        G = y[:9].reshape(3, 3)
        nb, m = y[12:15], y[15:17]
        th, tau = y[17:17 + n], y[17 + n:]
        w = np.array([[np.cos(th[i]) * uh[i][0] - np.sin(th[i]) * uh[i][1],
                       np.sin(th[i]) * uh[i][0] + np.cos(th[i]) * uh[i][1]] for i in range(n)])
        K = kb[pres].sum()
        u = (m + (kb[pres, None] * w[pres]).sum(axis=0)) / K
        mz = (kt[pres] * tau[pres]).sum()
        U = np.array([[0, 0, u[1]], [0, 0, -u[0]], [-u[1], u[0], 0]])
        d = np.zeros_like(y)
        d[:9] = (G @ U).ravel()
        d[9:12] = G[:, 2]
        d[12:15] = -np.cross([u[0], u[1], 0.0], nb)
        d[15] = -u[1] * mz + nb[1]
        d[16] = u[0] * mz - nb[0]
        d[17:17 + n] = np.where(pres, tau, 0.0)
        d[17 + n:] = np.where(pres, kb / kt * (u[0] * w[:, 1] - u[1] * w[:, 0]), 0.0)
        return d

    def shoot(z):  # type: ignore[no-untyped-def]
        RL = Rotation.from_rotvec(z[:3]).as_matrix()
        y = np.zeros(17 + 2 * n)
        y[:9] = np.eye(3).ravel()
        y[12:15] = RL.T @ F
        y[17:17 + n] = z[3:]
        for a, b in zip(brk[-2::-1], brk[:0:-1], strict=True):
            pres = np.array([i == 0 or ends[i] >= b - 1e-13 for i in range(n)])
            uh = [uhat(i, 0.5 * (a + b)) for i in range(n)]
            y = solve_ivp(rhs, (b, a), y, rtol=1e-10, atol=1e-13, args=(pres, uh)).y[:, -1]
        R0 = RL @ y[:9].reshape(3, 3)
        r = np.concatenate([Rotation.from_matrix(R0).as_rotvec(),
                            y[17:17 + n] + beta * y[17 + n:] - alpha])
        return r, -RL @ y[9:12]

    z = root(lambda z: shoot(z)[0], np.concatenate([np.zeros(3), alpha]), tol=1e-12).x
    return shoot(z)[1]


@register_suite(_SUITE, "the N-tube torsional model at loop rate: warm and cold solves, "
                        "Jacobian and compliance, against scipy")
def suite(repeats: int) -> list[BenchRow]:
    """Time the warm and cold loop solves and the Jacobian + compliance."""
    from ..mechanics.tubes.torsional import TubeRobot
    from ..mechanics.tubes.torsional.solver import _sensitivity

    fine = TubeRobot.from_toml("fig5")
    robot = dataclasses.replace(fine, max_step_m=_STEP_M)
    beta = robot.tube_translations(_BETA_GROUPS)
    ref_tip = dataclasses.replace(fine, max_step_m=1e-4).solve(_ALPHA, beta, _F).tip_position_m
    loop = robot.solver(tol=1e-10)
    err = float(np.linalg.norm(loop.solve(_ALPHA, beta, _F) - ref_tip))
    ref_reps = max(2, repeats // 25)
    t_ref = time_call(lambda: _scipy_solve(robot, _ALPHA, beta, _F), ref_reps, warmup=0)
    ref_name = "scipy on the same equations (solve_ivp RK45 + optimize.root)"
    state = {"k": 0}

    def warm() -> None:
        state["k"] = (state["k"] + 1) % 8
        k = state["k"]
        loop.solve(_ALPHA + 1e-3 * k, beta, _F * (1.0 + 1e-3 * k))

    def cold() -> None:
        loop.reset()
        loop.solve(_ALPHA, beta, _F)

    rows = [
        BenchRow(_SUITE, f"fig5 loaded, warm-started loop solve (tip error {err:.1e} m)",
                 time_call(warm, repeats), ref_name, t_ref, 100e-6),
        BenchRow(_SUITE, "fig5 loaded, solve from rest", time_call(cold, repeats), ref_name,
                 t_ref, 300e-6),
    ]
    sol = robot.solve(_ALPHA, beta, _F)
    ctx = sol._ctx

    def ref_jac() -> None:
        # positions only, forward differences: 1 + 2N + 3 reference solves (a lower bound
        # on the reference cost of the full 6 x (2N + 6) set)
        _scipy_solve(robot, _ALPHA, beta, _F)
        for k in range(robot.n_tubes):
            d = np.zeros(robot.n_tubes)
            d[k] = 1e-6
            _scipy_solve(robot, _ALPHA + d, beta, _F)
            _scipy_solve(robot, _ALPHA, beta - d, _F)
        for k in range(3):
            _scipy_solve(robot, _ALPHA, beta, _F + 1e-6 * np.eye(3)[k])

    rows.append(BenchRow(_SUITE, "fig5 loaded, Jacobian (6x6) + compliance (6x6)",
                         time_call(lambda: _sensitivity(*ctx), repeats),
                         "finite differences of scipy solves (1 + 2N + 3 of them)",
                         time_call(ref_jac, 1, warmup=0), 200e-6))
    return rows
