"""Digital-rate stability threshold and the force-displacement slopes of Figs. 3-4."""

import numpy as np
import pytest

from flexteleop import SimulationDivergedError, TeleoperatorParams
from flexteleop.onedof import LinearSpring, LoopSpec, Sinusoid, simulate_1dof
from flexteleop.onedof.analysis.digital_rate import closed_loop_spectral_radius, slowest_stable_rate
from flexteleop.onedof.analysis.force_displacement import (
    force_displacement,
    least_squares_slope,
    transient_time,
)
from flexteleop.onedof.analysis.steady_state import analytic_steady_state
from flexteleop.onedof.analysis.transparency import transmitted_impedance

PAPER = TeleoperatorParams.paper()


@pytest.mark.parametrize("controller", ["proposed", "conventional"])
def test_stability_threshold_is_sharp_and_confirmed_by_simulation(controller):
    found = slowest_stable_rate(PAPER, 500.0, controller, n_scan=25, rtol=1e-4)
    assert found.rate_hz / found.unstable_below_hz - 1 <= 1e-4
    assert closed_loop_spectral_radius(PAPER, 500.0, controller, found.rate_hz) < 1.0
    assert closed_loop_spectral_radius(PAPER, 500.0, controller, found.unstable_below_hz) >= 1.0
    # every scanned rate above the threshold is stable
    assert np.all(found.scan_spectral_radius[found.scan_rates_hz > found.rate_hz] < 1.0)
    op, env = Sinusoid(2.0, 0.5), LinearSpring(500.0)
    with pytest.raises(SimulationDivergedError):
        simulate_1dof(
            LoopSpec.from_options(
                PAPER,
                controller=controller,
                rate_hz=0.97 * found.rate_hz,
                environment=env,
            ),
            op, duration_s=3.0)
    r = simulate_1dof(
        LoopSpec.from_options(
            PAPER,
            controller=controller,
            rate_hz=1.03 * found.rate_hz,
            environment=env,
        ),
        op, duration_s=3.0, output_dt_s=None)
    assert np.max(np.abs(r.p_m)) < 0.05  # bounded, millimetres


def test_least_squares_slope_of_an_ellipse_is_the_in_phase_part():
    t = np.linspace(0, 2 * np.pi, 4001)[:-1]
    k = 300.0 + 40.0j
    p = 1e-3 * np.sin(t)
    fh = np.abs(k) * 1e-3 * np.sin(t + np.angle(k))  # Fh = K P
    assert least_squares_slope(p, fh)[0] == pytest.approx(k.real, rel=1e-9)


@pytest.mark.parametrize("controller", ["proposed", "conventional"])
def test_operator_slope_is_re_k_and_tends_to_static_kt_at_low_frequency(controller):
    env = LinearSpring(500.0)
    static = analytic_steady_state(PAPER, 500.0, controller).kt_N_per_m
    for f_hz, tol_static in ((0.5, None), (0.005, 2e-3)):
        omega = 2 * np.pi * f_hz
        t0, _, _ = transient_time(PAPER, 500.0, controller, omega)
        period = 1.0 / f_hz
        dt = period / 2000.0
        r = simulate_1dof(
            LoopSpec.from_options(PAPER, controller=controller, environment=env),
            Sinusoid(2.0, f_hz), duration_s=t0 + 2 * period, output_dt_s=dt)
        fd = force_displacement(r, t_start_s=t0)
        k = transmitted_impedance(LoopSpec(PAPER, controller), [omega], ke=500.0)[0]
        # Independent: least squares on the simulated loop vs a complex linear solve.
        # Tolerance: residual transient (1e-4 by construction of t0) and FOH error.
        assert fd.operator_slope_N_per_m == pytest.approx(k.real, rel=3e-4)
        assert fd.environment_slope_N_per_m == pytest.approx(500.0, rel=1e-9)
        if tol_static:
            assert fd.operator_slope_N_per_m == pytest.approx(static, rel=tol_static)
