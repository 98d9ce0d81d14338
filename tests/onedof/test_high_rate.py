"""High controller rates (issue 9, item 2): digital results tend to the continuous ones.

The analysis uses the delta form of the digital closed loop
(:func:`~flexteleop.onedof.linear.digital_delta_pencil`); the reference values are the
continuous closed-loop poles (python-control state space, an independent path) and the
paper's closed-form stiffness ``1/kt = 1/kc1 + 1/(ke (1 + kl/kc3))`` = 714.28… N/m.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexteleop.cli.main import main
from flexteleop.errors import ParameterError
from flexteleop.onedof import LinearSpring, LoopSpec, TeleoperatorParams
from flexteleop.onedof.analysis.stability import (
    rate_stability_threshold,
    stiffness_limit_vs_rate,
)
from flexteleop.onedof.analysis.steady_state import measured_stiffness
from flexteleop.onedof.linear import closed_loop_eigenvalues, continuous_model, digital_matrices

P = TeleoperatorParams.paper()
KT = 1.0 / (1.0 / 5000.0 + 1.0 / (500.0 * (1.0 + 200.0 / 300.0)))  # 714.2857 N/m


def continuous_poles(controller: str) -> np.ndarray:
    return np.asarray(
        continuous_model(LoopSpec.from_options(P, controller=controller), ke=500.0)
        .to_control()
        .poles()
    )


def slow_error(controller: str, rate: float) -> float:
    z, discrete = closed_loop_eigenvalues(
        LoopSpec.from_options(P, controller=controller, rate_hz=rate), ke=500.0
    )
    assert discrete
    lam = (z - 1.0) * rate
    s = continuous_poles(controller)
    # each continuous pole against its nearest delta eigenvalue (the others tend to −1/T)
    return max(float(np.min(np.abs(lam - si)) / abs(si)) for si in s)


@pytest.mark.parametrize("controller", ["proposed", "conventional", "feedforward"])
def test_delta_poles_tend_to_continuous_poles(controller):
    errs = [slow_error(controller, r) for r in (1e5, 1e6, 1e7, 1e8)]
    # ZOH and backward differences are first order: error ≈ |s| T (fastest pole ~1.5e4/s)
    assert errs[-1] < 1e-4
    for a, b in zip(errs, errs[1:], strict=False):  # first order in T: ÷10 per decade
        assert 3.0 < a / b < 30.0, errs


def test_delta_form_agrees_with_the_sample_form_at_moderate_rates():
    for rate, delay in ((5000.0, 0.0), (10000.0, 5e-4), (20000.0, 5e-4)):
        z_new, _ = closed_loop_eigenvalues(
            LoopSpec.from_options(P, rate_hz=rate, delay_s=delay), ke=500.0
        )
        A = digital_matrices(LoopSpec.from_options(P, rate_hz=rate, delay_s=delay), ke=500.0)[0]
        assert np.max(np.abs(z_new)) == pytest.approx(np.max(np.abs(np.linalg.eigvals(A))),
                                                      abs=1e-9)


def test_stiffness_limit_at_high_rates_is_the_continuous_one():
    lim = stiffness_limit_vs_rate(P, [1e6, 1e7, 1e8], controllers=("proposed",))
    assert math.isinf(lim.continuous_ke_max_N_per_m["proposed"])
    assert np.all(np.isinf(lim.ke_max_N_per_m["proposed"]))  # stable up to 1e8 N/m
    # the slowest stable rate does not move when the scan reaches 1e8 Hz
    assert rate_stability_threshold(P, rate_range=(50.0, 1e8)) == pytest.approx(
        rate_stability_threshold(P), rel=1e-5)


def test_simulated_stiffness_within_the_validated_range():
    for rate in (1e4, 1e5):
        spec = LoopSpec.from_options(P, rate_hz=rate, environment=LinearSpring(500.0))
        assert measured_stiffness(spec).kt_N_per_m == pytest.approx(KT, rel=2e-5)


def test_simulation_refuses_rates_above_its_accurate_range(capsys):
    spec = LoopSpec.from_options(P, rate_hz=1e7, environment=LinearSpring(500.0))
    with pytest.raises(ParameterError, match="rate_hz"):
        measured_stiffness(spec)
    with pytest.raises(SystemExit) as exc:
        main(["stiffness", "--rate-hz", "1e7"])
    assert exc.value.code == 1
    assert "error: --rate-hz 1e+07: " in capsys.readouterr().err


def test_sample_form_spectral_radius_is_bounded_to_its_accurate_range():
    from flexteleop.onedof.analysis.digital_rate import closed_loop_spectral_radius

    z, _ = closed_loop_eigenvalues(LoopSpec.from_options(P, rate_hz=1e6), ke=500.0)
    assert closed_loop_spectral_radius(P, 500.0, "proposed", 1e6) == pytest.approx(
        float(np.max(np.abs(z))), abs=1e-10)
    with pytest.raises(ParameterError, match="rate_hz"):
        closed_loop_spectral_radius(P, 500.0, "proposed", 1e7)
