"""Figure ``tubes-torsion``: what torsion changes (docs/tubes.md, "Figure").

Left: over a grid of the ``fig5`` robot's joints (unloaded), the distance between the tip
of the torsion-free model (torsionally rigid tubes, θ_i ≡ α_i: the paper's Sec. IV-B
assumption, here the same solver with GJ × 1e6) and the tip of the torsional model.
Right: a two-tube pair beyond the bifurcation (curvature 1.5 × the closed-form critical
value, 60 mm curved, 100 mm transmission), swept up and down in relative rotation with the
warm-started loop solver: the tip relative rotation follows the closed-form curve of the
pendulum ψ'' = c sin ψ, jumps at its fold (the snap) and shows hysteresis.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .registry import FigureConfig, FigureResult, register

__all__ = ["tubes_torsion"]

NU = 0.3
_LC, _LS = 0.06, 0.1


def _rigid(robot):  # type: ignore[no-untyped-def]
    from ..mechanics.tubes.torsional import TubeRobot

    tubes = tuple(dataclasses.replace(t, shear_modulus_Pa=t.shear_modulus * 1e6)
                  for t in robot.tubes)
    return TubeRobot(tubes, robot.translation_groups, robot.max_step_m, robot.name)


def _workspace(config: FigureConfig) -> dict[str, np.ndarray]:
    from ..mechanics.tubes.torsional import TubeRobot

    robot = dataclasses.replace(TubeRobot.from_toml("fig5"), max_step_m=3e-3)
    rigid = _rigid(robot)
    rng = np.random.default_rng(config.seed)
    loop, loop_r = robot.solver(), rigid.solver()
    rows: dict[str, list[float]] = {k: [] for k in (
        "alpha1_rad", "alpha2_rad", "alpha3_rad", "beta1_m", "beta23_m", "rel_rotation_rad",
        "inner_extension_m", "error_m")}
    for _ in range(240):
        a = rng.uniform(-np.pi, np.pi, 3)
        b23 = rng.uniform(-0.19, -0.10)
        ext = rng.uniform(0.0, 0.035)  # inner tube beyond the pair, up to its curved part
        b1 = b23 + 0.2 + ext - 0.3
        beta = np.array([b1, b23, b23])
        p = loop.solve(a, beta)
        pr = loop_r.solve(a, beta)
        rel = float(np.mod(a[1] - a[2] + np.pi, 2 * np.pi) - np.pi)
        vals = (*a, b1, b23, rel, ext, float(np.linalg.norm(p - pr)))
        for k, v in zip(rows, vals, strict=True):
            rows[k].append(float(v))
    return {k: np.array(v) for k, v in rows.items()}


def _snap() -> dict[str, np.ndarray]:
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    from ..mechanics.tubes.torsional import PrecurvedSection, Tube, TubeRobot

    def g(k: float) -> float:
        sc = np.sqrt(1 + NU) * k
        return float(sc * _LS * np.tan(sc * _LC) - 1.0)

    kc = brentq(g, 1e-6, np.pi / 2 / (np.sqrt(1 + NU) * _LC) * (1 - 1e-9))
    k = 1.5 * kc
    c = (1 + NU) * k * k
    tubes = tuple(Tube(outer_radius_m=ro, inner_radius_m=ri, length_m=_LC + _LS,
                       youngs_modulus_Pa=50e9, poisson_ratio=NU,
                       sections=(PrecurvedSection(_LC, (0.0, k)),))
                  for ro, ri in ((0.0005, 0.0004), (0.0006, 0.0005)))
    robot = TubeRobot(tubes, max_step_m=2e-3)
    beta = [-_LS, -_LS]
    out: dict[str, np.ndarray] = {}
    for name, sweep in (("up", np.linspace(0.0, 2 * np.pi, 181)),
                        ("down", np.linspace(2 * np.pi, 0.0, 181))):
        loop = robot.solver()
        psi = []
        for d in sweep:
            loop.solve([0.0, d], beta)
            x = loop._x  # unknowns: tube angles at the distal ends θ_i(L) (no extra pass)
            psi.append(float(x[4] - x[3]))
        out[f"d_alpha_{name}"] = sweep
        out[f"psi_{name}"] = np.array(psi)
    grid = np.linspace(1e-3, 2 * np.pi - 1e-3, 400)
    da = []
    for p in grid:
        s = solve_ivp(lambda s, y: [y[1], c * np.sin(y[0])], (_LC, 0.0), [p, 0.0],
                      rtol=1e-11, atol=1e-13)
        da.append(float(s.y[0, -1] - _LS * s.y[1, -1]))
    out["curve_d_alpha"] = np.array(da)
    out["curve_psi"] = grid
    out["kappa"] = np.array([k, kc])
    return out


@register("tubes-torsion", "Torsion-free vs torsional CTR model over fig5; two-tube snap")
def tubes_torsion(config: FigureConfig) -> FigureResult:
    """Tip error of the torsion-free model over fig5's workspace, and the snap curve."""
    from matplotlib.figure import Figure

    from ..plotting.tubes import plot_relative_rotation, plot_torsion_error

    ws = _workspace(config)
    sn = _snap()
    fig = Figure(figsize=(12.0, 4.6), layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    plot_torsion_error(ws["rel_rotation_rad"], ws["error_m"], ws["inner_extension_m"], a1)
    plot_relative_rotation(sn["d_alpha_up"], sn["psi_up"], sn["d_alpha_down"], sn["psi_down"],
                           sn["curve_d_alpha"], sn["curve_psi"], a2)
    jump_up = int(np.argmax(np.abs(np.diff(sn["psi_up"]))))
    snap_at = float(sn["d_alpha_up"][jump_up])
    lower = sn["curve_psi"] < np.pi
    fold = float(sn["curve_d_alpha"][lower].max())
    summary = {
        "workspace_samples": int(ws["error_m"].size),
        "torsion_free_error_median_m": float(np.median(ws["error_m"])),
        "torsion_free_error_max_m": float(ws["error_m"].max()),
        "snap_pair_curvature_per_m": float(sn["kappa"][0]),
        "snap_pair_critical_curvature_per_m": float(sn["kappa"][1]),
        "snap_delta_alpha_rad": snap_at,
        "closed_form_fold_delta_alpha_rad": fold,
    }
    report = f"""## tubes-torsion: what torsion changes

Over {summary['workspace_samples']} random unloaded configurations of `fig5.toml`, the
torsion-free model (θ_i ≡ α_i, the paper's Sec. IV-B assumption) misplaces the tip by a
median {summary['torsion_free_error_median_m'] * 1e3:.2f} mm and up to
{summary['torsion_free_error_max_m'] * 1e3:.2f} mm against the torsional model.

A two-tube pair at 1.5 × its critical curvature (κ = {sn['kappa'][0]:.2f} 1/m,
critical {sn['kappa'][1]:.2f} 1/m from √c L_s tan(√c L_c) = 1) snaps when rotated:
the sweep jumps after Δα = {snap_at:.3f} rad; the fold of the closed-form curve is at
{fold:.3f} rad.
"""
    table = {k: v for k, v in ws.items()}
    extra = {"snap": {"d_alpha_up_rad": sn["d_alpha_up"], "psi_up_rad": sn["psi_up"],
                      "d_alpha_down_rad": sn["d_alpha_down"], "psi_down_rad": sn["psi_down"]}}
    return FigureResult("tubes-torsion", fig, table, summary, report, extra)
