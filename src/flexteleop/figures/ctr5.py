"""Figures of the 5-DOF CTR teleoperator (``docs/ctr5-teleop.md``).

``ctr5-tracking``: the shipped ``ctr5`` scenario (step, then a 0.5 Hz circle in a plane
tilted 45° from the base axis) with the eq. (19) controller on the torsional model.
``ctr5-stability``: spectral radius of the linearised sampled loop over ``Kc1`` and the
controller rate (``flexteleop.ctr5.analysis.stability``), the loop linearised at its rest
state in free space and against 50 and 200 N/m tissue, checked by simulation on both sides
of the boundary.
``torsion-cost``: the controller with the torsion-free model inside vs the torsional
model inside, against the torsional plant.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import SimulationDivergedError
from .registry import FigureConfig, FigureResult, register

__all__ = ["ctr5_palpation", "ctr5_stability", "ctr5_tracking", "torsion_cost"]

#: Operating points of the stability map (fig5 joints α1, α2, α3 rad, β1, β23 m).
STABILITY_POINTS = (
    (0.0, 0.3, 2.8132741228718345, -0.17, -0.12),   # the ctr5 scenario's start
    (0.0, 0.0, np.pi, -0.10, -0.05),                # pair straight, long extension
    (1.0, 0.0, 2.0, -0.25, -0.19),                  # short, rotated
    (0.0, 0.0, 0.0, -0.15, -0.10),                  # pair curved, aligned
)
SCALES = np.geomspace(0.3, 30.0, 19)
RATES_HZ = np.geomspace(100.0, 1e4, 13)
#: Tissue stiffnesses of the stability map, N/m (0: free space).
TISSUES_N_PER_M = (0.0, 50.0, 200.0)


def _fmt(x: float, unit: str = "mm", scale: float = 1e3) -> str:
    return f"{x * scale:.3g} {unit}"


@register("ctr5-tracking", "5-DOF CTR: step then 0.5 Hz circle in an oblique plane")
def ctr5_tracking(config: FigureConfig) -> FigureResult:
    """Run the shipped ``ctr5`` scenario and summarise its tracking."""
    from ..ctr5.scenario import ctr5_metrics
    from ..plotting.ctr5 import plot_ctr5_tracking
    from ..scenarios import load_scenario

    sc = load_scenario("ctr5", kind="ctr5")
    res = sc.run()
    m = ctr5_metrics(res, sc.master["t_circle_s"], sc.settling_fraction)
    summary: dict[str, Any] = {
        "rms_tracking_error_m": m["rms_tracking_error_m"],
        "max_tracking_error_m": m["max_tracking_error_m"],
        "final_tip_error_m": m["final_tip_error_m"],
        "settling_time_s": m["settling_time_s"],
        "step_m": m["step_m"], "settling_band_m": m["settling_band_m"],
        "step_error_before_circle_m": m["step_error_m"],
        "saturated_ticks": m["saturated_ticks"],
        "unstable_limited_ticks": m["unstable_limited_ticks"],
        "rate_hz": sc.rate_hz, "duration_s": float(res.t_s[-1]), "counters": res.counters,
        "status": res.status,
    }
    if res.status != "ok":
        raise SimulationDivergedError(
            f"ctr5-tracking: the run-health monitor stopped the shipped scenario "
            f"({res.health.describe()}); no tracking numbers are reported for it",
            float(res.t_s[-1]))
    fig = plot_ctr5_tracking(res, title="ctr5-tracking: fig5 robot, eq. (19) on the "
                             "torsional model, free space")
    st = m["settling_time_s"]
    kc1_txt = ", ".join(f"{float(x):g}" for x in sc.gains["kc1"])
    report = f"""## ctr5-tracking: the 5-DOF robot follows a 3-D master

**Method.** `flexteleop run ctr5` (`scenarios/ctr5.toml`): the three-tube `fig5` robot
(torsionally compliant tubes, massless joint drives, 5 joints), the eq. (19) controller
with the torsional model inside (`Ctr5PositionExchange`, Kc1 = diag({kc1_txt}) N/m,
1 kHz), an ideal position-source master: a step of {_fmt(m['step_m'])} at t = 0, held
until t = {sc.master['t_circle_s']} s, then one 0.5 Hz circle of 5 mm radius in a plane
tilted 45° from the base axis, then held to t = {res.t_s[-1]:.2f} s. Noise-free sensor.

**Results (this run).** Settling to 2 % of the step ({_fmt(m['settling_band_m'])}):
{f'{st:.3f} s' if st is not None else 'not settled'}; error just before the circle
{_fmt(m['step_error_m'])}; during the circle RMS {_fmt(m['rms_tracking_error_m'])}, max
{_fmt(m['max_tracking_error_m'])} (a lag: the loop acts as a per-tick integrator through
the model compliance, slowest along the stiff tube axis); final error
{_fmt(m['final_tip_error_m'])} (< 0.1 mm, asserted by `tests/ctr5/test_ctr5_tracking.py`).
The step was limited by the per-tick step cap on {m['saturated_ticks']} ticks (flagged).

**Range.** One trajectory from one start; noise-free. The numbers are for this run only.
"""
    return FigureResult("ctr5-tracking", fig, res.to_columns(), summary, report)


#: ctr5-stability simulation checks at the scenario start, 1 kHz: (tissue N/m, Kc1 scale).
CHECKS = ((0.0, 3.5), (0.0, 5.5), (50.0, 4.5), (50.0, 7.0), (200.0, 5.5), (200.0, 7.0))


def _stability_report(summary: dict[str, Any], n_points: int) -> str:
    """The ``ctr5-stability`` report (markdown) from the study's summary."""
    checks, family, start = summary["checks"], summary["family_check"], summary["scenario_start"]
    jac_err, fd_dev = (summary["controller_jacobian_error_per_point"],
                       summary["max_rho_deviation_structured_vs_fd"])
    pts = range(n_points)
    lines = "\n".join(
        f"| {c['tissue_N_per_m']:g} | {c['scale']:g} | {c['rho']:.4f} | "
        f"{c['rho_fd_tick_map']:.4f} | {c['rest_tip_force_N'] * 1e3:.1f} | "
        f"{'stable' if c['predicted_stable'] else 'unstable'} | "
        f"{'stable' if c['sim_stable'] else 'unstable'} |" for c in checks)
    brk = "; ".join(
        f"{k:g} N/m: s ∈ ({start[f'{k:g}']['bracket'][0]:.3f}, "
        f"{start[f'{k:g}']['bracket'][1]:.3f})"
        + (" (ρ < 1 again at a larger grid scale)"
           if start[f"{k:g}"].get("stable_again_above") else "")
        if "bracket" in start[f"{k:g}"] else f"{k:g} N/m: no boundary on the grid"
        for k in TISSUES_N_PER_M)
    fu = summary["first_unstable_scale_max_over_points_1khz"]
    fpp = summary["first_unstable_scale_per_point_1khz"]
    def _g(x: float | None) -> str:
        return "None" if x is None else f"{x:.3g}"

    per_point_txt = "; ".join(
        f"point {i}: " + " / ".join(_g(fpp[f"{k:g}"][i]) for k in TISSUES_N_PER_M)
        for i in pts)
    gb = summary["grid_bracket_per_rate_per_point"]
    start_rates_txt = "; ".join(
        f"{k:g} N/m: " + ", ".join(f"[{_g(lo)}, {_g(hi)}]" for lo, hi in gb[f"{k:g}"][0])
        for k in TISSUES_N_PER_M)
    jac_txt = ", ".join(f"{e:.3g}" for e in jac_err)
    wp = summary["worst_jacobian_point_default_gains"]
    if max(jac_err) > 1e-3:
        jac_verdict = (
            f"At point {wp['point']} (largest error) the default gains (s = 1) give "
            f"ρ = {wp['rho_free_1khz']:.3f} in free space and the simulation from rest is "
            f"{'stable' if wp['sim_stable'] else 'unstable'} (tail motion "
            f"{wp['sim_tail_motion_m']:.2g} m): the structured and FD models both contain the "
            "controller's own (solver) Jacobian in its DLS step, so where that column is "
            "wrong the loop itself is affected, and the max-over-points map with it.")
    else:
        jac_verdict = "The controller's Jacobian is exact to that level."
    fails_pp = summary["rest_state_failures_per_point"]
    fails_txt = "; ".join(f"{k:g} N/m: {fails_pp[f'{k:g}']}" for k in TISSUES_N_PER_M)
    tp = summary["tube_pair_condition"]
    kc1_txt = ", ".join(f"{x:g}" for x in summary["kc1_base_N_per_m"])
    report = f"""## ctr5-stability: where the sampled 3-D loop is stable

**Method.** `flexteleop.ctr5.analysis.stability`. For each operating point (joints of
`fig5`, `STABILITY_POINTS`), tissue stiffness k ∈ {{{', '.join(f'{k:g}' for k in
TISSUES_N_PER_M)}}} N/m (a plane 0.2 mm beside the tip, the master 1 mm into it; k = 0:
free space, master at the tip) and Kc1 = s · diag({kc1_txt}) N/m: the **rest state** of the
loop (`rest_state`: the controller's IK error vanishes with the plant in contact), then the
Jacobian of one whole tick in the loop's state [θ (5), q_(k−1) (3)] built from the loaded
plant Jacobian and compliance at fe*, the contact stiffness ∂fe/∂x, the model's Jacobians
unloaded and loaded with −fs*, its loaded compliance and the controller's own DLS inverse
(`structured_tick_jacobian`), and the spectral radius of its tip modes (the J − 3 = 2
modes tangent to the family of rest states have eigenvalue 1 and are not counted).
Grid: s ∈ [{SCALES[0]:g}, {SCALES[-1]:g}] ({SCALES.size} log-spaced), rate ∈
[{RATES_HZ[0]:g}, {RATES_HZ[-1]:g}] Hz ({RATES_HZ.size} log-spaced); the map is the max
over the points with a rest state. Independent check: the central-difference Jacobian of
one tick of the real `Ctr5Slave` + `TubeShapeSensor` + `Ctr5PositionExchange`
(`tick_map_jacobian_fd`); largest |ρ_structured − ρ_FD| over the checks {fd_dev:.1e}.

**Results.** First unstable grid scale at 1 kHz, max over the points: free
{_g(fu['0'])}, 50 N/m {_g(fu['50'])}, 200 N/m {_g(fu['200'])} (None: none on the grid).
Grid scales without a rest state (`rest_state` found none; left out of the max), per
point: {fails_txt}. At the
scenario start alone, boundary at 1 kHz by bisection: {brk}.

Simulation checks at the scenario start, 1 kHz (full nonlinear loop from the rest state,
master step 0.35 mm, 0.2 s; stable = tip motion over the last 20 % below 5 % of the step):

| tissue (N/m) | s | ρ | ρ (FD tick map) | rest |fe| (mN) | predicted | simulated |
|---|---|---|---|---|---|---|
{lines}

At the scenario start (point 0), grid bracket [last stable, first unstable] of s per rate
({', '.join(f'{r:.0f}' for r in RATES_HZ)} Hz):
{start_rates_txt}.

**Per point** (first unstable grid scale at 1 kHz, free / 50 / 200 N/m, None: none on the
grid or no rest state): {per_point_txt}.
The Jacobian the controller's solver returns differs from the exact one (central
differences of the tip in the translation joints) by up to {jac_txt} (per point,
largest column error, m per joint unit). {jac_verdict}

**The 200 N/m disagreement of the free-space linearisation.** At s = {family['scale']:g},
{family['tissue_N_per_m']:g} N/m, 1 kHz the former 6-state model linearised at the
free-space point gives ρ = {family['old_free_space_6_state_rho']:.3f}; the loop
simulated from the scenario start settles (tail motion
{family['sim_tail_motion_m']:.1e} m) at a rest state where the full-state tick Jacobian
gives ρ = {family['rho_structured_at_sim_rest']:.4f} (structured) and
{family['rho_fd_at_sim_rest']:.4f} (FD of the real tick): stable, as simulated. There
|fs| = {family['sim_rest_master_force_N'] * 1e3:.0f} mN
({family['sim_rest_master_force_axial_N'] * 1e3:.0f} mN along the base axis) against
|fe| = {family['sim_rest_tip_force_N'] * 1e3:.1f} mN: the model is loaded very differently from the
plant. `rest_state`
from the same start finds another rest state of the family (joints up to
{family['joint_distance_between_rests']:.3f} rad / m apart) with ρ =
{family['rho_at_rest_state']:.4f}.

**Relation to the tube pair.** In free space the loop reduces to the tube pair's
ρ(I − γ C Kc1) < 1 with γ = 1 − e^(−h Kc3/Kc4) = {tp['gamma_1khz']:.3f} at 1 kHz
(`test_ctr5_free_space_limit_matches_tube_pair_formula`); at the scenario start
λmax(C · diag({kc1_txt})) = {tp['lambda_max_C_base']:.3f}, so the tube-pair bound (γ = 1)
is s < {tp['scale_limit_gamma_1']:.3f} and with the joint lag s < {tp['scale_limit_1khz']:.2f}
(the full model: the bracket above). Against tissue the tube pair's scalar compliance
along one axis becomes the 3-D loaded compliance with the contact in series and the model
loaded with −fs ≠ −fe (at rest fs is mostly axial, hundreds of mN, while fe is tens of mN).

**Range and limits.** {n_points} operating points, not the workspace; the grid only
(bisection at the scenario start and 1 kHz only); the rest state is one of a
2-dimensional family (found by least-norm Newton steps from the point) and ρ varies along
the family, so a loop that settles elsewhere on it can have another ρ; the map ignores
the step cap, the secondary objective, the stability check's halving and the joint-limit
projection; simulation checks at one point and 1 kHz.
"""
    return report


@register("ctr5-stability", "5-DOF CTR: stable region over Kc1 and rate, checked by simulation")
def ctr5_stability(config: FigureConfig) -> FigureResult:
    """Stability map of the sampled loop linearised at its rest states, with checks."""
    from ..ctr5.analysis.stability_study import stability_study
    from ..mechanics.tubes.torsional import TubeRobot
    from ..plotting.ctr5 import plot_ctr5_stability

    robot = TubeRobot.from_toml("fig5")
    pts = [np.array(th) for th in STABILITY_POINTS]
    study = stability_study(robot, pts, SCALES, RATES_HZ, TISSUES_N_PER_M, CHECKS)
    summary: dict[str, Any] = study["summary"]
    maps, per_point = study["maps"], study["per_point"]
    grid = np.meshgrid(SCALES, RATES_HZ, indexing="ij")
    ok = np.all([np.isfinite(m).ravel() for k in TISSUES_N_PER_M
                 for m in (maps[k], per_point[k][0])], axis=0)
    table: dict[str, Any] = {"kc1_scale_1": grid[0].ravel()[ok],
                             "rate_Hz": grid[1].ravel()[ok]}   # cells with a rest state
    for k in TISSUES_N_PER_M:
        table[f"rho_k{k:g}_1"] = maps[k].ravel()[ok]
    for k in TISSUES_N_PER_M:
        table[f"rho_start_k{k:g}_1"] = per_point[k][0].ravel()[ok]
    grid_data = {"scale": SCALES, "rate_hz": RATES_HZ, "maps": maps,
                 "start": {k: per_point[k][0] for k in TISSUES_N_PER_M}}
    fig = plot_ctr5_stability(grid_data, summary["checks"],
                              title="ctr5-stability: sampled loop linearised at its rest "
                              f"states, fig5, max over {len(pts)} operating points")
    report = _stability_report(summary, len(pts))
    return FigureResult("ctr5-stability", fig, table, summary, report)


#: torsion-cost grid: GJ scale factors, transmission lengths of tube 1 (m, = −β1),
#: relative rotations α1 − α2 (rad). The inner tube extends 50 mm beyond the pair.
GJ_FACTORS = (0.5, 1.0, 2.0)
TRANSMISSIONS_M = (0.10, 0.15, 0.20, 0.24)
REL_ROTATIONS = tuple(np.linspace(-np.pi, np.pi, 9)[:-1])


@register("torsion-cost", "5-DOF CTR: torsion-free vs torsional model inside the controller")
def torsion_cost(config: FigureConfig) -> FigureResult:
    """First-order costs of the torsion-rigid model over the workspace grid."""
    from ..ctr5.analysis.torsion_cost import scaled_torsion, torsion_cost_point, torsion_free
    from ..mechanics.tubes.torsional import TubeRobot
    from ..plotting.ctr5 import plot_torsion_cost

    base = TubeRobot.from_toml("fig5")
    cols: dict[str, list[float]] = {k: [] for k in (
        "gj_factor_1", "gj_over_ei_inner_1", "transmission_m", "rel_rotation_rad",
        "force_ratio_rigid_1", "force_ratio_error_rigid_1", "force_ratio_error_torsional_1",
        "spurious_force_rigid_N", "felt_stiffness_rigid_N_per_m",
        "felt_stiffness_exact_N_per_m", "tracking_error_rigid_m",
        "tracking_error_torsional_m", "rho_rigid_1", "rho_torsional_1", "plant_stable_bool")}
    for f in GJ_FACTORS:
        plant = scaled_torsion(base, f)
        rigid = torsion_free(plant)
        t0 = plant.tubes[0]
        for tr in TRANSMISSIONS_M:
            for rel in REL_ROTATIONS:
                th = np.array([0.3 + rel, 0.3, 0.3 + 0.8 * np.pi, -tr, -tr + 0.05])
                r = torsion_cost_point(plant, rigid, th)
                e = torsion_cost_point(plant, plant, th)
                vals = (f, t0.torsional_stiffness / t0.bending_stiffness, tr, rel,
                        r["force_ratio_1"], abs(r["force_ratio_1"] - 1.0),
                        abs(e["force_ratio_1"] - 1.0), r["spurious_force_N"],
                        r["felt_stiffness_N_per_m"], r["felt_stiffness_exact_N_per_m"],
                        r["static_offset_m"], e["static_offset_m"], r["rho_1"], e["rho_1"],
                        r["plant_stable"])
                for k, v in zip(cols, vals, strict=True):
                    cols[k].append(float(v))
    tab = {k: np.asarray(v) for k, v in cols.items()}
    summary: dict[str, Any] = {"n_points": int(tab["gj_factor_1"].size),
                               "gj_factors_1": list(GJ_FACTORS),
                               "transmissions_m": list(TRANSMISSIONS_M),
                               "rel_rotations_rad": [float(x) for x in REL_ROTATIONS]}
    for f in GJ_FACTORS:
        sel = tab["gj_factor_1"] == f
        key = f"gj_x{f:g}"
        fre = tab["force_ratio_error_rigid_1"][sel]
        summary[key] = {
            "force_ratio_error_rigid_median_1": float(np.median(fre)),
            "force_ratio_error_rigid_max_1": float(np.max(tab["force_ratio_error_rigid_1"][sel])),
            "force_ratio_error_torsional_max_1":
                float(np.max(tab["force_ratio_error_torsional_1"][sel])),
            "spurious_force_rigid_median_N": float(np.median(tab["spurious_force_rigid_N"][sel])),
            "spurious_force_rigid_max_N": float(np.max(tab["spurious_force_rigid_N"][sel])),
            "tracking_error_rigid_median_m": float(np.median(tab["tracking_error_rigid_m"][sel])),
            "tracking_error_torsional_max_m":
                float(np.max(tab["tracking_error_torsional_m"][sel])),
            "rho_rigid_max_1": float(np.max(tab["rho_rigid_1"][sel])),
            "rho_torsional_max_1": float(np.max(tab["rho_torsional_1"][sel])),
        }
    by_tr = {f"{tr:g}": float(np.median(tab["spurious_force_rigid_N"][
        (tab["transmission_m"] == tr) & (tab["gj_factor_1"] == 1.0)])) for tr in TRANSMISSIONS_M}
    summary["spurious_force_rigid_median_by_transmission_N"] = by_tr
    by_rel = {f"{rel:.3f}": float(np.median(tab["spurious_force_rigid_N"][
        (np.abs(tab["rel_rotation_rad"] - rel) < 1e-9) & (tab["gj_factor_1"] == 1.0)]))
        for rel in REL_ROTATIONS}
    summary["spurious_force_rigid_median_by_rel_rotation_N"] = by_rel
    summary["rho_max_pointwise_difference_1"] = float(
        np.max(np.abs(tab["rho_rigid_1"] - tab["rho_torsional_1"])))
    fig = plot_torsion_cost(tab, title="torsion-cost: torsion-free model inside the controller, "
                            "torsional plant (fig5; colour: relative rotation)")
    s1 = summary["gj_x1"]
    report = f"""## torsion-cost: what the torsion-rigid model costs the controller

**Method.** `flexteleop.ctr5.analysis.torsion_cost`, first order at rest: plant = the
torsional `fig5` robot with every shear modulus scaled by {list(GJ_FACTORS)} (inner tube
GJ/EI = {', '.join(f'{v:.2f}' for v in sorted(set(tab['gj_over_ei_inner_1'])))}); model
inside the controller = the same robot (torsional) or its torsion-free variant (GJ × 1e6,
θ_i ≡ α_i). Grid: transmission length of tube 1 −β1 ∈ {list(TRANSMISSIONS_M)} m (inner
tube 50 mm beyond the pair), α1 − α2 ∈ [−π, π) in 8 steps, α2 = 0.3, α3 = 0.3 + 0.8π rad;
{summary['n_points']} points. At rest `fs = M fe + C_m⁻¹ (FK_p − FK_m)`, `M = C_m⁻¹ C_p`:
force ratio `nᵀMn` along a lateral tissue normal, spurious free-space force
`|C_m⁻¹ (FK_p − FK_m)|`, static tip offset `|Kc1⁻¹ fs|`, felt stiffness of a 50 N/m
tissue, and the spectral radius of the loop (1 kHz, default gains).

**Results (nominal GJ).** Torsion-free model: force-ratio error median
{s1['force_ratio_error_rigid_median_1']:.2f}, max {s1['force_ratio_error_rigid_max_1']:.2f};
spurious force median {s1['spurious_force_rigid_median_N'] * 1e3:.0f} mN, max
{s1['spurious_force_rigid_max_N'] * 1e3:.0f} mN; static tip offset median
{s1['tracking_error_rigid_median_m'] * 1e3:.1f} mm; ρ ≤ {s1['rho_rigid_max_1']:.4f}.
Torsional model: force-ratio error ≤ {s1['force_ratio_error_torsional_max_1']:.1e},
offset ≤ {s1['tracking_error_torsional_max_m']:.1e} m, ρ ≤ {s1['rho_torsional_max_1']:.4f}.
Median spurious force by transmission length (nominal GJ):
{', '.join(f'{k} m: {v * 1e3:.0f} mN' for k, v in by_tr.items())}; by relative rotation
α1 − α2: {', '.join(f'{float(k):.2f} rad: {v * 1e3:.0f} mN' for k, v in by_rel.items())}.
Stability is not at stake: the largest ρ is the same to about 1e-4 for both models and
all stay below 1 (pointwise ρ differs by up to
{summary['rho_max_pointwise_difference_1']:.3f}, a change in the convergence rate of the
slowest mode); the cost is in force fidelity and position:
the model's tip error is multiplied by the model's tip stiffness `C_m⁻¹`, which is large
along the tube axis.

**Range and limits.** First-order (linear in the forces, at fixed joints): where the
spurious force exceeds ~0.1 N or the offset ~1 mm the numbers are qualitative (the
real loop moves the joints). One set of outer-pair angles; the grid is coarse and the
verdict holds only on it. Not checked by closed-loop simulation.
"""
    return FigureResult("torsion-cost", fig, tab, summary, report)


#: ctr5-palpation: scan positions along u (m), the inclusion (centre on the scan line).
SCAN_M = (-4e-3, -1e-3, 2e-3, 5e-3, 8e-3)
INCLUSION_CENTER_M = 2e-3
#: Soft tissue comparable to the lateral coupling (Kc1_x = 8 N/m) and the robot's lateral
#: tip stiffness (~10 N/m): a much stiffer tissue is masked by them in series.
INCLUSION = {"k_soft": 5.0, "k_hard": 20.0, "radius": 2e-3, "edge": 5e-4}
#: Controllers compared: name -> (kind, controller options, t_settle s, t_probe s).
PALPATION_CONTROLLERS = {
    "proposed": ("proposed", {}, 0.2, 0.15),
    "proposed_plus_fs": ("proposed", {"model_load": "plus_fs"}, 0.2, 0.15),
    "conventional": ("conventional", {}, 0.1, 0.06),
}
PRESS_DEPTH_M, PROBE_DELTA_M = 1.5e-3, 4e-4


@register("ctr5-palpation", "5-DOF CTR: palpation of a stiff inclusion, proposed vs conventional")
def ctr5_palpation(config: FigureConfig) -> FigureResult:
    """Felt stiffness (converging measure) along a 5-site scan of the conservative
    tissue; detection (Weber fraction), localisation, force ratio."""
    from ..ctr5.analysis.palpation import palpation_scan5, scan_geometry
    from ..mechanics.tubes.torsional import TubeRobot
    from ..plotting.ctr5 import plot_ctr5_palpation
    from ..spatial.environment import InclusionStiffness
    from ..spatial.palpation import JONES_HUNTER_THRESHOLD

    robot = TubeRobot.from_toml("fig5")
    th0 = np.array(STABILITY_POINTS[0])
    q0, n, u = scan_geometry(robot, th0)
    center = q0 + INCLUSION_CENTER_M * u
    stiff = InclusionStiffness(center=center, **INCLUSION)
    sites = np.array([q0 + x * u for x in SCAN_M])
    tab: dict[str, np.ndarray] = {"scan_m": np.asarray(SCAN_M)}
    summary: dict[str, Any] = {
        "scan_m": list(SCAN_M), "inclusion_center_m": INCLUSION_CENTER_M,
        **{f"inclusion_{k}{'_N_per_m' if k.startswith('k_') else '_m'}": v
           for k, v in INCLUSION.items()},
        "press_depth_m": PRESS_DEPTH_M, "probe_delta_m": PROBE_DELTA_M,
        "weber_threshold_1": JONES_HUNTER_THRESHOLD}
    for name, (kind, opts, ts, tp) in PALPATION_CONTROLLERS.items():
        sc = palpation_scan5(robot, th0, sites, n, stiff, kind, center=center,
                             depth=PRESS_DEPTH_M, delta=PROBE_DELTA_M, t_settle=ts,
                             t_probe=tp, options=opts)
        if "tissue_stiffness_N_per_m" not in tab:
            tab["tissue_stiffness_N_per_m"] = sc.tissue_stiffness_N_per_m
        tab[f"felt_{name}_N_per_m"] = sc.felt_N_per_m
        tab[f"felt_uncertainty_{name}_N_per_m"] = sc.uncertainty_N_per_m
        tab[f"felt_drift_{name}_N_per_m"] = sc.drift_N_per_m
        tab[f"converged_{name}_bool"] = sc.converged.astype(np.float64)
        tab[f"force_ratio_{name}_1"] = sc.scan.force_ratio
        tab[f"tip_force_normal_{name}_N"] = sc.tip_force_N @ n
        tab[f"depth_{name}_m"] = sc.depth_m
        detected = bool(sc.scan.detectable())
        loc = sc.scan.located_at() if detected else None
        summary[name] = {
            "controller": kind, "options": opts, "t_settle_s": ts, "t_probe_s": tp,
            "felt_stiffness_N_per_m": sc.felt_N_per_m.tolist(),
            "felt_uncertainty_N_per_m": sc.uncertainty_N_per_m.tolist(),
            "converged_bool": sc.converged.tolist(),
            "n_converged": int(sc.converged.sum()),
            "background_N_per_m": sc.scan.background(),
            "contrast_1": sc.scan.contrast(), "detected_bool": detected,
            "detection": sc.scan.detection(),
            "located_at_m": loc, "localisation_error_m": None if loc is None else abs(loc),
            "force_ratio_1": sc.scan.force_ratio.tolist(),
            "force_ratio_median_1": float(np.median(sc.scan.force_ratio))}
    tis = tab["tissue_stiffness_N_per_m"]
    summary["tissue_stiffness_N_per_m"] = tis.tolist()
    summary["tissue_contrast_1"] = float(np.max(tis) / (0.5 * (tis[0] + tis[-1])) - 1.0)
    fig = plot_ctr5_palpation(tab, list(PALPATION_CONTROLLERS), title=(
        "ctr5-palpation: fig5 robot pressing a conservative tissue beside the tip (soft "
        f"{INCLUSION['k_soft']:g} N/m, inclusion {INCLUSION['k_hard']:g} N/m)"))

    def row(name: str) -> str:
        s = summary[name]
        le = s["localisation_error_m"]
        loc_txt = "—" if le is None else f"{le * 1e3:.2f} mm"
        felt = ", ".join(f"{v:.2f}{'' if c else '*'}" for v, c in
                         zip(s["felt_stiffness_N_per_m"], s["converged_bool"], strict=True))
        return (f"| {name} | {felt} | {s['contrast_1']:+.2f} | "
                f"{s['detection']} | "
                f"{loc_txt} | {s['force_ratio_median_1']:.2f} |")

    rows = "\n".join(row(k) for k in PALPATION_CONTROLLERS)
    report = f"""## ctr5-palpation: finding a stiff inclusion with the 5-DOF robot

**Method.** `flexteleop.ctr5.analysis.palpation.palpation_scan5`: the conservative
(energy-based) plane tissue of `spatial.environment` beside the tip of the `fig5` robot (ctr5
scenario start; outward normal perpendicular to the tip tangent), stiffness
{INCLUSION['k_soft']:g} N/m with a {INCLUSION['k_hard']:g} N/m inclusion of radius 2 mm
(logistic edge 0.5 mm); the plant solves the full 3-D contact fixed point f = −∇U(tip(f)),
tangential part included. Five sites along a line ({', '.join(f'{x * 1e3:g}' for x in SCAN_M)}
mm; inclusion centre at {INCLUSION_CENTER_M * 1e3:g} mm), one continuous run per controller
(1 kHz): the master presses {PRESS_DEPTH_M * 1e3:g} mm past the surface, holds, then probes
±{PROBE_DELTA_M * 1e3:g} mm and ±{PROBE_DELTA_M * 0.5e3:g} mm along the normal, then slides to
the next site. Felt stiffness: the tube-pair measure (`spatial.palpation.felt_stiffness`,
central differences + one Richardson step) on steady forces extrapolated to rest (Aitken Δ²);
**converged** when its error estimate and the extrapolation's change are each within 5 %
(+0.1 N/m). Contrast, detection (|contrast| ≥ {JONES_HUNTER_THRESHOLD:g}, Jones & Hunter 1990)
and localisation (felt extreme, parabola) use converged sites only (`PalpationScan`).

**Results (this run; * = not converged).** Tissue stiffness at the contact points:
{', '.join(f'{v:.2f}' for v in tis)} N/m.

| controller | felt stiffness along the scan (N/m) | contrast | detected | \
localisation error | force ratio (median) |
|---|---|---|---|---|---|
{rows}

`proposed` is eq. (19) with the paper's −fs model load; `proposed_plus_fs` loads the model
with +fs (fe = fs exactly at rest; `docs/ctr5-teleop.md`, "Which load"); on a homogeneous
plane the latter's felt stiffness equals the series stiffness 1/(1/k + nᵀKc1⁻¹n) within
0.5 % (`tests/ctr5/test_ctr5_palpation.py`). The conventional coupling feels the robot's
lateral compliance (≈ 0.1 m/N) in series with the tissue and the joint servo.

**Range and limits.** One scan line, 5 sites, one start configuration, one press depth;
frictionless tissue; the rest state is not unique (two marginal null-space joint modes):
the state the loop reaches is used, and bistability is not checked.
"""
    return FigureResult("ctr5-palpation", fig, tab, summary, report)
