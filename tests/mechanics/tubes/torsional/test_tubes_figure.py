"""The ``tubes-torsion`` figure: registered, unit-suffixed columns, snap at the fold."""

from __future__ import annotations

import numpy as np

from flexteleop.figures.registry import FigureConfig, figure_names, get_figure


def test_tubes_torsion_figure(tmp_path) -> None:  # type: ignore[no-untyped-def]
    assert "tubes-torsion" in figure_names()
    res = get_figure("tubes-torsion")(FigureConfig(progress=False))
    for cols in (res.table, *res.extra_tables.values()):
        for k in cols:
            assert k.endswith(("_rad", "_m")), k
    from flexteleop.files import write_csv

    write_csv(tmp_path / "t.csv", res.table)  # units and finiteness enforced
    s = res.summary
    assert s["torsion_free_error_max_m"] > 1e-4  # torsion matters on fig5
    # the sweep snaps within one sweep step (2π/180) before the closed-form fold
    assert 0.0 <= s["closed_form_fold_delta_alpha_rad"] - s["snap_delta_alpha_rad"] \
        <= 2 * np.pi / 180 + 1e-9
