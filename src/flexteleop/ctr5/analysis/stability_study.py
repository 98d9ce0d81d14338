"""The ctr5 stability study behind the ``ctr5-stability`` figure: the map of the sampled
loop over ``Kc1 = s · Kc1_default`` and the rate at several operating points and tissue
stiffnesses, the boundary at the scenario start, and its independent checks (the FD tick
map and nonlinear simulations on both sides of the boundary). Gains other than ``Kc1``
are the controller's defaults (:data:`~flexteleop.ctr5.analysis.stability.DEFAULT_GAINS`),
as in every analysis of :mod:`flexteleop.ctr5.analysis.stability`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flexteleop.ctr5.analysis.stability import (
    DEFAULT_GAINS,
    RestState,
    boundary_bracket,
    contact_jacobian,
    contact_stability_map,
    joint_lag_factor,
    loaded_tip_jacobian,
    loop_spectral_radius,
    operating_point,
    rest_spectral_radius,
    simulate_from_rest,
    structured_tick_jacobian,
    tick_map_jacobian_fd,
    tip_modes,
    tissue_setup,
)
from flexteleop.errors import ConvergenceError
from flexteleop.mechanics.tubes.torsional import TubeRobot

__all__ = ["boundary_checks", "controller_jacobian_error", "rest_family_check",
           "rho_or_inf", "stability_study"]


def boundary_checks(robot: TubeRobot, theta0: ArrayLike,
                    checks: Sequence[tuple[float, float]]) -> list[dict[str, Any]]:
    """Both sides of the boundary at ``theta0``, 1 kHz, per ``(tissue N/m, Kc1 scale)`` of
    ``checks``: ρ at the contact rest state, the FD tick-map check of it, and a nonlinear
    simulation from that rest state after a 0.35 mm master step."""
    base = np.asarray(DEFAULT_GAINS.kc1, dtype=np.float64)
    out = []
    for k, s in checks:
        rho, rest = rest_spectral_radius(robot, theta0, s * base, [1000.0], tissue_stiffness=k)
        fd = tick_map_jacobian_fd(robot, rest.theta_rad_m, rest.tip_m, s * base, 1000.0,
                                  tissue_stiffness=k, theta_setup=theta0)
        nj = robot.n_joints
        rho_fd = tip_modes(fd, fd[nj:, :nj], robot.n_tubes)[0]
        c = simulate_from_rest(robot, rest, s * base, 1000.0, duration_s=0.2)
        out.append({"tissue_N_per_m": k, "scale": s, "rate_hz": 1000.0, "rho": float(rho[0]),
                    "rho_fd_tick_map": rho_fd, "predicted_stable": bool(rho[0] < 1.0),
                    "sim_stable": c.stable, "sim_tail_motion_m": c.final_error_m,
                    "sim_step_m": c.initial_error_m, "diverged": c.diverged,
                    "rest_tip_force_N": float(np.linalg.norm(rest.tip_force_N)),
                    "rest_master_force_N": float(np.linalg.norm(rest.master_force_N))})
    return out


def rest_family_check(robot: TubeRobot, theta0: ArrayLike, scale: float = 6.0, k: float = 200.0,
                  duration_s: float = 0.6) -> dict[str, Any]:
    """ρ at two rest states of one (Kc1, tissue): the one the simulated loop settles in
    from ``theta0`` (master 1 mm into the tissue, ``duration_s``) and :func:`rest_state`'s;
    structured and FD tick map at the simulated one."""
    from flexteleop.ctr5.plant import Ctr5Slave
    from flexteleop.ctr5.simulate import simulate_ctr5_teleop
    from flexteleop.spatial.controllers import Ctr5PositionExchange
    from flexteleop.spatial.master import PositionSourceMaster
    from flexteleop.spatial.sensor import TubeShapeSensor

    gains = DEFAULT_GAINS.scaled_kc1(scale)
    kc1 = np.asarray(gains.kc1, dtype=np.float64)
    env, p, _ = tissue_setup(robot, theta0, k)
    slave = Ctr5Slave(robot, theta0, environment=env)  # type: ignore[arg-type]
    res = simulate_ctr5_teleop(slave, TubeShapeSensor(5), PositionSourceMaster(p),
                               Ctr5PositionExchange(robot, gains),
                               duration_s)
    th, q, fe = res.joints_rad_m[-1], res.tip_position_m[-1], res.tip_force_N[-1]
    tail = res.tip_position_m[-res.t_s.size // 5:]
    sim_rest = RestState(th, q, fe, -kc1 * (p - q), p, contact_jacobian(env, q), env,
                         float("nan"), 0)
    a, mq = structured_tick_jacobian(robot, sim_rest, kc1, 1000.0)
    fd = tick_map_jacobian_fd(robot, th, q, kc1, 1000.0, tissue_stiffness=k,
                              theta_setup=theta0)
    nj = robot.n_joints
    rho_rest, rest = rest_spectral_radius(robot, theta0, kc1, [1000.0], tissue_stiffness=k)
    return {"tissue_N_per_m": k, "scale": scale, "rate_hz": 1000.0,
            "sim_tail_motion_m": float(np.max(np.linalg.norm(tail - tail[-1], axis=1))),
            "rho_structured_at_sim_rest": tip_modes(a, mq, robot.n_tubes)[0],
            "rho_fd_at_sim_rest": tip_modes(fd, fd[nj:, :nj], robot.n_tubes)[0],
            "rho_at_rest_state": float(rho_rest[0]),
            "joint_distance_between_rests": float(np.max(np.abs(th - rest.theta_rad_m))),
            "sim_rest_tip_force_N": float(np.linalg.norm(fe)),
            "sim_rest_master_force_N": float(np.linalg.norm(kc1 * (p - q))),
            "sim_rest_master_force_axial_N": float(abs(kc1[2] * (p - q)[2])),
            "old_free_space_6_state_rho": loop_spectral_radius(
                operating_point(robot, theta0), kc1, 1000.0, tissue_stiffness=k)}


def controller_jacobian_error(robot: TubeRobot, theta: ArrayLike) -> float:
    """Largest column error (m per joint unit) of the unloaded Jacobian the controller's
    solver returns against the exact one (:func:`loaded_tip_jacobian`) at ``theta``."""
    jac, _, jsolver = loaded_tip_jacobian(robot.solver(), robot, np.asarray(theta), np.zeros(3))
    return float(np.max(np.linalg.norm(jsolver - jac, axis=0)))


def rho_or_inf(robot: TubeRobot, theta: ArrayLike, kc1: ArrayLike, k: float) -> float:
    """ρ at 1 kHz at the rest state, inf where no rest state is found."""
    try:
        return float(rest_spectral_radius(robot, theta, kc1, [1000.0],
                                          tissue_stiffness=k)[0][0])
    except ConvergenceError:
        return float("inf")


def _grid_bracket(rho: np.ndarray, j: int, scales: np.ndarray) -> list[float | None]:
    """``[last grid scale with ρ < 1 below the first ρ >= 1, first with ρ >= 1]`` in column
    ``j`` (cells without a rest state, NaN, skipped); None where there is none."""
    col = rho[:, j]
    ok = np.isfinite(col)
    bad = np.nonzero(ok & (col >= 1.0))[0]
    if not bad.size:
        good = np.nonzero(ok)[0]
        return [float(scales[good[-1]]) if good.size else None, None]
    below = np.nonzero(ok[: bad[0]] & (col[: bad[0]] < 1.0))[0]
    return [float(scales[below[-1]]) if below.size else None, float(scales[bad[0]])]


def stability_study(robot: TubeRobot, points: Sequence[ArrayLike], scales: ArrayLike,
                    rates_hz: ArrayLike, tissues: Sequence[float],
                    checks_at: Sequence[tuple[float, float]]) -> dict[str, Any]:
    """The stability map and its checks (module docstring).

    Parameters
    ----------
    robot : TubeRobot
    points : sequence of array_like, shape (J,)
        Operating points (joints, rad and m); the first is the scenario start.
    scales : array_like, shape (S,)
        ``Kc1`` scales of the grid (1: the default gains).
    rates_hz : array_like, shape (R,)
        Controller rates, Hz.
    tissues : sequence of float
        Tissue stiffnesses, N/m (0: free space).
    checks_at : sequence of (tissue N/m, scale)
        Simulation checks at the scenario start, 1 kHz.

    Returns
    -------
    dict
        ``summary`` (the figure's JSON), ``maps`` (tissue -> (S, R) max ρ over the
        points), ``per_point`` (tissue -> list of (S, R) ρ per point).
    """
    scales = np.asarray(scales, dtype=np.float64)
    rates = np.asarray(rates_hz, dtype=np.float64)
    tissues = tuple(tissues)
    pts = [np.array(th, dtype=np.float64) for th in points]
    base = np.asarray(DEFAULT_GAINS.kc1, dtype=np.float64)
    maps: dict[float, np.ndarray] = {}
    used: dict[float, np.ndarray] = {}
    per_point: dict[float, list[np.ndarray]] = {}
    for k in tissues:
        got = [contact_stability_map(robot, [th], scales, rates, tissue_stiffness=k)
               for th in pts]
        per_point[k] = [g[0] for g in got]
        stack = np.array(per_point[k])
        has = np.isfinite(stack)
        maps[k] = np.where(has.any(axis=0), np.max(np.where(has, stack, -np.inf), axis=0),
                           np.nan)
        used[k] = np.sum([g[1] for g in got], axis=0)
    j1k = int(np.argmin(np.abs(rates - 1000.0)))

    def first_unstable(rho: np.ndarray, j: int) -> float | None:
        bad = np.nonzero(~(rho[:, j] < 1.0))[0]
        return float(scales[bad[0]]) if bad.size else None

    # the scenario start alone: grid bracket at 1 kHz, then bisection
    start: dict[str, Any] = {}
    for k in tissues:
        rho0 = np.array([rho_or_inf(robot, pts[0], s * base, k) for s in scales])
        bad = np.nonzero(~(rho0 < 1.0))[0]
        entry: dict[str, Any] = {"rho_1khz": [float(x) if np.isfinite(x) else None
                                              for x in rho0]}
        if bad.size and bad[0] > 0:
            lo, hi = boundary_bracket(robot, [pts[0]], float(scales[bad[0] - 1]),
                                      float(scales[bad[0]]), 1000.0, tissue_stiffness=k)
            entry.update(bracket=[lo, hi],
                         stable_again_above=bool(np.any(rho0[bad[0]:] < 1.0)))
        start[f"{k:g}"] = entry
    checks = boundary_checks(robot, pts[0], checks_at)
    family = rest_family_check(robot, pts[0])
    jac_err = [controller_jacobian_error(robot, th) for th in pts]
    worst = int(np.argmax(jac_err))
    rho_w, rest_w = rest_spectral_radius(robot, pts[worst], base, [1000.0])
    sim_w = simulate_from_rest(robot, rest_w, base, 1000.0, duration_s=0.2)
    worst_point = {"point": worst, "theta": pts[worst].tolist(), "scale": 1.0,
                   "rho_free_1khz": float(rho_w[0]), "sim_stable": sim_w.stable,
                   "sim_tail_motion_m": sim_w.final_error_m}
    agree = all(c["predicted_stable"] == c["sim_stable"] for c in checks)
    fd_dev = max(abs(c["rho"] - c["rho_fd_tick_map"]) for c in checks)
    # the tube-pair condition rho(I - gamma C Kc1) < 1 at the scenario start, free space
    op = operating_point(robot, pts[0])
    lam = float(np.max(np.abs(np.linalg.eigvals(op.compliance_m_per_N @ np.diag(base)))))
    gamma = float(np.max(joint_lag_factor(DEFAULT_GAINS, 1000.0)))
    summary: dict[str, Any] = {
        "rates_hz": rates.tolist(), "kc1_scales": scales.tolist(),
        "kc1_base_N_per_m": base.tolist(), "tissues_N_per_m": list(tissues),
        "n_operating_points": len(pts),
        "first_unstable_scale_max_over_points": {
            f"{k:g}": [first_unstable(maps[k], j) for j in range(rates.size)]
            for k in tissues},
        "first_unstable_scale_max_over_points_1khz": {
            f"{k:g}": first_unstable(maps[k], j1k) for k in tissues},
        "first_unstable_scale_per_point_1khz": {
            f"{k:g}": [first_unstable(np.where(np.isfinite(r), r, -1.0), j1k)
                       if np.any(np.isfinite(r[:, j1k])) else None for r in per_point[k]]
            for k in tissues},
        "grid_bracket_per_rate_per_point": {
            f"{k:g}": [[_grid_bracket(r, j, scales) for j in range(rates.size)]
                       for r in per_point[k]] for k in tissues},
        "family_check": family,
        "controller_jacobian_error_per_point": jac_err,
        "worst_jacobian_point_default_gains": worst_point,
        "rest_state_failures_per_point": {
            f"{k:g}": [int(np.sum(~np.isfinite(r[:, 0]))) for r in per_point[k]]
            for k in tissues},
        "rest_state_failures": {f"{k:g}": int(len(pts) * scales.size - used[k].sum())
                                for k in tissues},
        "points_with_rest_state_per_scale": {f"{k:g}": used[k].tolist()
                                             for k in tissues},
        "scenario_start": start,
        "checks": checks, "map_predicts_simulation": agree,
        "max_rho_deviation_structured_vs_fd": fd_dev,
        "tube_pair_condition": {"lambda_max_C_base": lam, "gamma_1khz": gamma,
                                "scale_limit_gamma_1": 2.0 / lam,
                                "scale_limit_1khz": 2.0 / (gamma * lam)},
    }
    return {"summary": summary, "maps": maps, "per_point": per_point}
