"""Structure of the CTR figures (axes, labels with units, table columns) and their claims."""

import numpy as np
import pytest

from flexteleop.figures import FigureConfig, figure_names, get_figure
from flexteleop.files import write_csv


@pytest.fixture(scope="module")
def fig11():
    return get_figure("fig11")(FigureConfig(progress=False))


def test_ctr_figures_are_registered():
    names = figure_names()
    for n in ("fig11", "fig12", "ctr-palpation"):
        assert n in names


def test_fig11_table_and_axes(fig11, tmp_path):
    assert list(fig11.table) == ["t_s", "p_x_m", "p_y_m", "p_z_m", "q_x_m", "q_y_m", "q_z_m",
                                 "theta1_rad", "theta2_rad", "l_m"]
    write_csv(tmp_path / "fig11.csv", fig11.table)  # units and finiteness enforced
    (ax,) = fig11.figure.axes
    assert "[s]" in ax.get_xlabel() and "[mm]" in ax.get_ylabel()
    assert len(ax.get_lines()) >= 2
    # master step 42 -> 50 mm, same x, y; the tip converges (paper: tip follows master)
    t = fig11.table
    assert t["p_z_m"][0] == pytest.approx(0.050) and t["q_z_m"][0] == pytest.approx(0.042)
    assert t["p_x_m"][0] == pytest.approx(t["q_x_m"][0])
    s = fig11.summary
    assert s["final_tip_error_m"] < s["settling_band_m"]
    assert 0.0 < s["settling_time_s"] < 1.5
    assert "Fig. 11" in fig11.report


def test_fig12_shape_trajectory(fig11):
    res = get_figure("fig12")(FigureConfig(progress=False))
    (ax,) = res.figure.axes
    assert ax.get_xlabel() == "x [mm]" and ax.get_ylabel() == "z [mm]"
    assert len(ax.get_lines()) >= 5
    tab = res.table
    assert set(tab) == {"t_s", "s_m", "x_m", "y_m", "z_m"}
    # every snapshot starts at the base (clamped at the origin)
    starts = tab["s_m"] == 0.0
    np.testing.assert_allclose(tab["z_m"][starts], 0.0, atol=1e-12)


def test_palpation_figure_structure_and_detection():
    res = get_figure("ctr-palpation")(FigureConfig(progress=False))
    (ax,) = res.figure.axes
    assert "[N/m]" in ax.get_ylabel() and "[mm]" in ax.get_xlabel()
    assert len(ax.containers) == 3  # tissue + two controllers
    s = res.summary
    assert s["threshold_1"] == pytest.approx(0.23)
    # the inclusion is 4x stiffer than the background: the proposed controller, which
    # keeps the tip under the master, must show a contrast above the threshold
    assert s["proposed"]["detectable_bool"]
    for key, table in res.extra_tables.items():
        assert key.startswith("stiffness_")
        assert all(name.endswith("_N_per_m") for name in table)
