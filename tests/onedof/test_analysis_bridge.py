"""The bridge from the time-domain controller registry to the frequency-domain analysis.

Two independent implementations of each built-in controller must agree: the
hand-written operator form (``ControllerBase.operator_form``) and the matrices derived by probing
the time-domain controller's own per-sample formulas (``linear_structure()``). A
user-defined variant, known only to ``CONTROLLERS``, must then be analysable, and its
linear DC stiffness must match a time simulation and its own closed form.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.oracles.onedof_paper import PAPER_SEC_III, linear_model

from flexteleop.errors import ParameterError, UnknownNameError
from flexteleop.onedof import LinearSpring, LoopSpec, TeleoperatorParams
from flexteleop.onedof.analysis.passivity import absolute_stability
from flexteleop.onedof.analysis.stability import closed_loop_poles, stability_map
from flexteleop.onedof.analysis.steady_state import measured_stiffness
from flexteleop.onedof.analysis.transparency import transparency
from flexteleop.onedof.analysis.twoport import twoport_response
from flexteleop.onedof.controllers import CONTROLLERS, ProposedController, register_controller
from flexteleop.onedof.linear import (
    bridged_controller_matrix,
    continuous_matrices,
    controller_fir,
    controller_matrix,
    digital_matrices,
    get_linear_controller,
    param_arrays,
)

OMEGA = np.array([0.0, 0.7, 13.0, 250.0, 1900.0])  # rad/s, below π·1 kHz
BUILTIN = ("proposed", "conventional", "feedforward")
CASES = [
    {},  # continuous, exact ḟm
    {"derivative": "filtered", "tau_d_s": 2e-3},
    {"rate_hz": 1000.0},
    {"rate_hz": 1000.0, "delay_s": 0.003},
]
ALPHA = 0.5


@register_controller
class BridgeTestPartialFF(ProposedController):
    """Proposed + feed-forward ``−α fm`` on the slave (α = 0.5), any delay."""

    name = "test-bridge-partial-ff"

    def _ct_output(self, xi, meas):  # type: ignore[no-untyped-def]
        fm, fs = super()._ct_output(xi, meas)
        return fm, fs - ALPHA * fm

    def _tick(self, mem, y):  # type: ignore[no-untyped-def]
        n = self.delay_samples
        u, new = super()._tick(mem, y)
        fm_del = u[0] if n == 0 else mem[self._slices()[1]][n - 1]  # fm_{k−N} at the slave
        return np.array([u[0], u[1] - ALPHA * fm_del]), new


USER = BridgeTestPartialFF.name


def _partial_ff_kt(p: TeleoperatorParams, ke: float) -> tuple[float, float]:
    # fh/(−fe) = (kl + kc3)/(kc3 + α kl), 1/kt = 1/kc1 + 1/(ke fh/(−fe))
    g, kl = p.gains, p.slave.kl
    ratio = (kl + g.kc3) / (g.kc3 + ALPHA * kl)
    return 1.0 / (1.0 / g.kc1 + 1.0 / (ke * ratio)), ratio


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("controller", BUILTIN)
@pytest.mark.parametrize("case", CASES, ids=["exact", "filtered", "digital", "digital-delay"])
def test_bridged_K_equals_operator_form(controller: str, case: dict) -> None:
    p = TeleoperatorParams.paper()
    if controller == "conventional" and case.get("derivative") == "filtered":
        # the option has no effect there: both paths refuse it (issue 9)
        with pytest.raises(ParameterError, match="derivative"):
            LoopSpec.from_options(p, controller=controller, **case)
        return
    spec = LoopSpec.from_options(p, controller=controller, **case)
    a = controller_matrix(spec, OMEGA)
    b = bridged_controller_matrix(spec, OMEGA)
    # entrywise, relative to each frequency's largest entry; a digital K sums FIR terms
    # of size Σ|G_j| that cancel at low frequency, so that sum is the rounding scale.
    scale = np.max(np.abs(a), axis=(-2, -1), keepdims=True)
    if "rate_hz" in case:
        G = controller_fir(
            LoopSpec.from_options(
                p, controller=controller, rate_hz=case["rate_hz"], delay_s=case.get("delay_s", 0.0)
            )
        )
        scale = np.maximum(scale, np.max(np.sum(np.abs(G), axis=0)))
    assert np.all(np.abs(a - b) <= 1e-10 * scale)


@pytest.mark.parametrize("controller", BUILTIN)
def test_bridged_K_broadcasts_over_overrides(controller: str) -> None:
    p = TeleoperatorParams.paper()
    ov = {"kc1": np.array([[1e3], [4e3]]), "kc4": np.array([0.0, 50.0, 300.0])}
    a = controller_matrix(
        LoopSpec.from_options(p, controller=controller, rate_hz=2000.0), OMEGA, overrides=ov
    )
    b = bridged_controller_matrix(
        LoopSpec.from_options(p, controller=controller, rate_hz=2000.0), OMEGA, overrides=ov
    )
    assert a.shape == b.shape == (2, 3, OMEGA.size, 2, 3)
    assert _rel(b, a) < 1e-10


@pytest.mark.parametrize("controller", BUILTIN)
@pytest.mark.parametrize("derivative", ["exact", "filtered"])
def test_bridged_continuous_closed_loop_matches(controller: str, derivative: str) -> None:
    # The bridged state space ([x, ẋ, ξ]) and the operator-form one have the same poles.
    p = TeleoperatorParams.paper()
    if controller == "conventional" and derivative == "filtered":
        with pytest.raises(ParameterError, match="derivative"):
            continuous_matrices(
                LoopSpec.from_options(p, controller=controller, derivative=derivative), ke=500.0
            )
        return
    op = continuous_matrices(
        LoopSpec.from_options(p, controller=controller, derivative=derivative), ke=500.0
    )[0]
    import dataclasses

    import flexteleop.onedof.linear as lin
    model = dataclasses.replace(lin.get_linear_controller(controller),
                                derived_from=CONTROLLERS[controller])
    br = lin._bridged_continuous_matrices(model, param_arrays(p, ke=500.0), derivative,
                                          1e-3)[0]
    ev_op = np.sort_complex(np.linalg.eigvals(op))
    ev_br = np.sort_complex(np.linalg.eigvals(br))
    assert np.allclose(ev_br, ev_op, rtol=1e-8, atol=1e-8 * np.max(np.abs(ev_op)))


@pytest.mark.parametrize("controller", BUILTIN)
@pytest.mark.parametrize("n_delay", [0, 2])
def test_bridged_fir_matches(controller: str, n_delay: int) -> None:
    import dataclasses

    import flexteleop.onedof.linear as lin
    p = TeleoperatorParams.paper()
    G_op = controller_fir(
        LoopSpec.from_options(p, controller=controller, rate_hz=1000.0, delay_s=n_delay * 1e-3)
    )
    model = dataclasses.replace(lin.get_linear_controller(controller),
                                derived_from=CONTROLLERS[controller])
    G_br = lin._bridged_fir(model, param_arrays(p), 1000.0, n_delay * 1e-3)
    assert G_br.shape == G_op.shape
    assert _rel(G_br, G_op) < 1e-12


def test_user_controller_transparency_matches_simulation_and_closed_form() -> None:
    p, ke = TeleoperatorParams.paper(), 500.0
    kt, ratio = _partial_ff_kt(p, ke)
    model = get_linear_controller(USER)
    assert not model.closed_form and model.derived_from is BridgeTestPartialFF
    r = transparency(LoopSpec.from_options(p, controller=USER), ke=ke)
    assert r.stable is True and r.bandwidth_rad_s > 0.0
    sim = measured_stiffness(
        LoopSpec.from_options(p, controller=USER, environment=LinearSpring(ke))
    )
    assert abs(r.kt_dc_N_per_m - sim.kt_N_per_m) <= 1e-6 * sim.kt_N_per_m
    assert abs(r.kt_dc_N_per_m - kt) <= 1e-10 * kt
    pa = param_arrays(p)
    assert abs(float(model.kt_formula(pa, ke)) - kt) <= 1e-10 * kt
    assert abs(float(model.force_ratio_formula(pa)) - ratio) <= 1e-10 * ratio
    rd = transparency(
        LoopSpec.from_options(p, controller=USER, rate_hz=20_000.0, delay_s=1e-4), ke=ke
    )
    assert abs(rd.kt_dc_N_per_m - kt) <= 1e-9 * kt  # z = 1 is s = 0


def test_user_controller_passivity_and_stability() -> None:
    p = TeleoperatorParams.paper()
    res = absolute_stability(LoopSpec.from_options(p, controller=USER), n_omega=150)
    assert res.controller == USER and np.all(np.isfinite(res.eta))
    # α interpolates proposed (α = 0) and feedforward (α = 1): the operator form of
    # K is linear in α, so K_user = (K_proposed + K_feedforward)/2 exactly.
    for case in CASES:
        if "delay_s" in case:
            continue
        ku, kp, kf = (controller_matrix(LoopSpec.from_options(p, controller=c, **case), OMEGA)
                      for c in (USER, "proposed", "feedforward"))
        assert _rel(ku, 0.5 * (kp + kf)) < 1e-10
    tp = twoport_response(LoopSpec.from_options(p, controller=USER), OMEGA[1:])
    assert tp is not None
    poles = closed_loop_poles(
        LoopSpec.from_options(p, controller=USER, rate_hz=20_000.0, delay_s=1e-4)
    )
    assert poles.discrete
    A = digital_matrices(
        LoopSpec.from_options(p, controller=USER, rate_hz=20_000.0, delay_s=1e-4), ke=500.0
    )[0]
    assert A.shape[-1] == 6 + 3 * (2 * 2 + 2)


def test_user_controller_stability_map_per_parameter_set() -> None:
    # A (kc3, kc4) grid across the stability boundary (a stiff, underdamped actuator loop
    # is unstable); each point against the eigenvalues of the paper-only oracle's loop
    # with the same feed-forward fraction (tests/oracles/onedof_paper.py).
    p = TeleoperatorParams.paper()
    kc3, kc4 = np.logspace(1, 5, 6), np.logspace(0, 5, 6)
    for controller, ff in ((USER, ALPHA), ("feedforward", 1.0), ("proposed", 0.0)):
        m = stability_map(LoopSpec.from_options(p, controller=controller), ("kc3", kc3),
                          ("kc4", kc4), absolute=False)
        assert m.stable.shape == (6, 6)  # (ny, nx)
        # the spectral abscissa, 1/s: it tells the feed-forward fractions apart where the
        # stable/unstable verdict alone hardly does
        want = np.array([[np.linalg.eigvals(linear_model(
            {**PAPER_SEC_III, "kc3": x, "kc4": y}, 500.0, "proposed", ff=ff)[0]).real.max()
            for x in kc3] for y in kc4])
        assert (want < 0).any() and not (want < 0).all(), controller
        np.testing.assert_array_equal(m.stable, want < 0, err_msg=controller)
        # (atol: eigenvalues near zero of a matrix with entries up to ~1e6 are good to ~1e-8)
        np.testing.assert_allclose(m.margin, want, rtol=1e-6, atol=1e-7, err_msg=controller)


def test_unknown_controller_still_raises() -> None:
    p = TeleoperatorParams.paper()
    with pytest.raises(UnknownNameError):
        controller_matrix(LoopSpec.from_options(p, controller="no-such-controller"), OMEGA)
    with pytest.raises(UnknownNameError):
        transparency(LoopSpec.from_options(p, controller="no-such-controller"))
    with pytest.raises(UnknownNameError):
        bridged_controller_matrix(LoopSpec.from_options(p, controller="no-such-controller"), OMEGA)


def test_bridged_continuous_delay_is_refused() -> None:
    with pytest.raises(ParameterError, match="delay_s"):
        controller_matrix(
            LoopSpec.from_options(TeleoperatorParams.paper(), controller=USER, delay_s=1e-3), OMEGA
        )


@register_controller
class BridgeTestAbsoluteMaster(ProposedController):
    """Adds a pull of the master towards the origin: no translation mode (open port)."""

    name = "test-bridge-absolute-master"

    def _ct_output(self, xi, meas):  # type: ignore[no-untyped-def]
        fm, fs = super()._ct_output(xi, meas)
        return fm - 10.0 * meas.p, fs


def test_open_port_analysis_refuses_controller_without_translation_mode() -> None:
    p = TeleoperatorParams.paper()
    with pytest.raises(ParameterError, match="translation"):
        absolute_stability(
            LoopSpec.from_options(p, controller=BridgeTestAbsoluteMaster.name), n_omega=50
        )
    # closing the port with a spring is fine
    assert closed_loop_poles(
        LoopSpec.from_options(p, controller=BridgeTestAbsoluteMaster.name)
    ).stable
