"""The ctr5 figures are registered; torsion-cost runs and its identities hold."""

from __future__ import annotations

import numpy as np

from flexteleop.figures.registry import FigureConfig, figure_names, get_figure


def test_ctr5_figures_registered() -> None:
    assert {"ctr5-tracking", "ctr5-stability", "torsion-cost", "ctr5-palpation"} <= set(
        figure_names())


def test_ctr5_torsion_cost_identities() -> None:
    res = get_figure("torsion-cost")(FigureConfig(progress=False))
    tab = res.table
    assert all(k.rsplit("_", 1)[-1] in {"m", "1", "N", "rad", "bool"} or k.endswith("_N_per_m")
               for k in tab)
    # model = plant: M = C_m^-1 C_p = I exactly, no spurious force
    assert float(np.max(tab["force_ratio_error_torsional_1"])) < 1e-9
    assert float(np.max(tab["tracking_error_torsional_m"])) < 1e-12
    # the torsion-free model is not the plant: its error falls as GJ grows (stiffer torsion
    # is closer to the rigid assumption)
    med = [res.summary[f"gj_x{f:g}"]["spurious_force_rigid_median_N"] for f in (0.5, 1.0, 2.0)]
    assert med[0] > med[1] > med[2] > 0.0
