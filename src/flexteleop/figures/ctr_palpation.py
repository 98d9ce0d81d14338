"""Beyond the paper: 3-D palpation with the CTR, proposed vs conventional controller.

A flat tissue surface z = 44 mm in front of the robot (tissue at z > 44 mm, outward
normal −z) has a soft background (20 N/m) and a hard inclusion (80 N/m, radius 1.5 mm)
centred under the initial tip (x = 6.79 mm, y = 0). The master presses 2 mm past the
surface at four sites; the felt 3×3 stiffness is obtained by finite differences of
the steady-state operator force (``docs/ctr-teleop.md``).
"""

from __future__ import annotations

import numpy as np

from flexteleop.ctr import (
    JONES_HUNTER_THRESHOLD,
    ConventionalCtrController,
    InclusionStiffness,
    PalpationSurvey,
    PlaneTissue,
    PositionExchangeCtrController,
    kinematic_tip,
    palpation_survey,
)
from flexteleop.figures.registry import FigureConfig, FigureResult, register
from flexteleop.mechanics.tubes.pair import PAPER_SEC4E_INITIAL_JOINTS, TubePair

__all__ = ["ctr_palpation", "palpation_run"]

K_SOFT = 20.0  # N/m
K_HARD = 80.0  # N/m
SURFACE_Z = 0.044  # m
INDENTATION = 2e-3  # m


def palpation_run() -> PalpationSurvey:
    """The survey behind the ``ctr-palpation`` figure."""
    pair = TubePair.paper_sec4e()
    j0 = np.asarray(PAPER_SEC4E_INITIAL_JOINTS)
    q0 = kinematic_tip(pair, j0)
    center = np.array([q0[0], 0.0, SURFACE_Z])
    env = PlaneTissue(center, [0.0, 0.0, -1.0],
                      InclusionStiffness(K_SOFT, K_HARD, center, 1.5e-3, edge=0.2e-3))
    sites = center + np.array([[-4e-3, 0, 0], [0, 0, 0], [3.5e-3, 0, 0], [0, 3.5e-3, 0]])
    controllers = {
        "proposed": PositionExchangeCtrController(pair),
        "conventional": ConventionalCtrController(pair),
    }
    return palpation_survey(pair, controllers, env, sites, [0.0, 0.0, -1.0], j0,
                            indentation=INDENTATION)


@register("ctr-palpation", "3-D palpation with the CTR: felt stiffness, proposed vs conventional")
def ctr_palpation(config: FigureConfig) -> FigureResult:
    """Felt normal stiffness at four sites, two controllers, against the tissue."""
    from matplotlib.figure import Figure

    from flexteleop.plotting.ctr import plot_ctr_palpation

    sv = palpation_run()
    fig = Figure(figsize=(7.2, 4.4), layout="constrained")
    plot_ctr_palpation(sv, fig.add_subplot())
    names = list(sv.felt_normal)
    table: dict[str, np.ndarray] = {
        "site_x_m": sv.sites[:, 0], "site_y_m": sv.sites[:, 1], "site_z_m": sv.sites[:, 2],
        "ke_N_per_m": sv.tissue_stiffness, "inclusion_bool": sv.inclusion.astype(float),
    }
    for name in names:
        table[f"kfelt_{name}_N_per_m"] = sv.felt_normal[name]
        table[f"force_ratio_{name}_1"] = sv.force_ratio[name]
        table[f"tip_offset_{name}_m"] = sv.tip_offset[name]
    extra = {}
    for name in names:
        k_rows = {f"k{i}{j}_N_per_m": np.array([r.stiffness[i, j] for r in sv.results[name]])
                  for i in range(3) for j in range(3)}
        extra[f"stiffness_{name}"] = k_rows
    summary: dict[str, object] = {
        "tissue_contrast_1": sv.tissue_contrast(),
        "threshold_1": JONES_HUNTER_THRESHOLD,
        "k_soft_N_per_m": K_SOFT, "k_hard_N_per_m": K_HARD,
        "indentation_m": INDENTATION,
    }
    for name in names:
        summary[name] = {
            "contrast_1": sv.contrast(name),
            "detectable_bool": bool(sv.detectable(name)),
            "felt_normal_N_per_m": [float(x) for x in sv.felt_normal[name]],
            "force_ratio_1": [float(x) for x in sv.force_ratio[name]],
            "tip_offset_m": [float(x) for x in sv.tip_offset[name]],
        }
    rows = "\n".join(
        f"| ({p[0] * 1e3:.1f}, {p[1] * 1e3:.1f}) mm{' (inclusion)' if inc else ''} | "
        f"{k:.1f} | " + " | ".join(
            f"{sv.felt_normal[n][i]:.1f} ({sv.force_ratio[n][i]:.2f}, "
            f"{sv.tip_offset[n][i] * 1e3:.2f} mm)" for n in names)
        + " |"
        for i, (p, inc, k) in enumerate(zip(sv.sites, sv.inclusion, sv.tissue_stiffness,
                                            strict=True))
    )
    verdict = "; ".join(
        f"{n}: contrast {100 * sv.contrast(n):+.0f} % → "
        f"{'detectable' if sv.detectable(n) else 'NOT detectable'}" for n in names)
    report = f"""## ctr-palpation: 3-D palpation through the CTR (beyond the paper)

**Paper (Sec. I, III, ref. [10]):** the operator can tell stiffness changes when the
teleoperator transmits the environment stiffness; the CTR section does not test it.

**Here:** plane tissue z = 44 mm (normal −z), background {K_SOFT:g} N/m, inclusion
{K_HARD:g} N/m (tissue contrast {100 * sv.tissue_contrast():.0f} %), master pressed
{INDENTATION * 1e3:g} mm past the surface, felt stiffness nᵀ(∂fh/∂p)n from forward
differences (0.2 mm) of steady states. Cells: felt normal stiffness N/m (force ratio
|fh|/|fe|, tangential tip-to-master offset).

| site | tissue k_e | {' | '.join(names)} |
|---|---|{'---|' * len(names)}
{rows}

Threshold 23 % (Jones & Hunter 1990): {verdict}.

The proposed controller servoes the *measured tip* onto the master, so it presses the
inclusion where the operator points; its force ratio exceeds 1 and grows with the load
(the loaded shape is reused as the rest shape: exact only to first order in the load,
plus the joint-servo compliance, the 3-D analogue of eq. (8)'s 1 + kl/kc3). The
conventional controller feels the series of Kc1, the rod and the tissue, and its tip
slides sideways under the axial load (tip offset above), so it can miss a small
inclusion entirely.
"""
    return FigureResult("ctr-palpation", fig, table, summary, report, extra)
