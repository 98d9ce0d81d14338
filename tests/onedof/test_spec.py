"""The 1-DOF loop specification: validated once, picklable, options that do not apply refused."""

import pickle

import pytest

from flexteleop.errors import ParameterError, UnknownNameError
from flexteleop.onedof import (
    Continuous,
    Digital,
    LinearSpring,
    LoopSpec,
    TeleoperatorParams,
    delay_samples,
)
from flexteleop.onedof.controllers import ConventionalController, make_controller


def test_spec_is_picklable_and_equal_after_a_round_trip() -> None:
    spec = LoopSpec.from_options(controller="feedforward", rate_hz=2000.0, delay_s=1e-3,
                                 environment=LinearSpring(800.0))
    back = pickle.loads(pickle.dumps(spec))
    assert back == spec
    assert back.timing == Digital(2000.0, 2) and back.delay_s == pytest.approx(1e-3)


def test_a_class_names_the_controller_too() -> None:
    spec = LoopSpec(controller=ConventionalController)
    assert spec.controller_name == "conventional"
    assert pickle.loads(pickle.dumps(spec)).controller_class is ConventionalController


@pytest.mark.parametrize(
    ("options", "name"),
    [({"rate_hz": 1e3, "derivative": "filtered"}, "derivative"),
     ({"rate_hz": 1e3, "tau_d_s": 5e-3}, "tau_d_s"),
     ({"tau_d_s": 5e-3}, "tau_d_s"),
     ({"controller": "conventional", "derivative": "filtered"}, "derivative"),
     ({"rate_hz": 1e3, "delay_s": 1.5e-3}, "delay_s"),
     ({"rate_hz": -1.0}, "rate_hz")],
)
def test_options_that_do_not_apply_are_refused(options, name) -> None:
    with pytest.raises(ParameterError, match=f"^{name}:"):
        LoopSpec.from_options(**options)


def test_unknown_controller_and_bad_timing() -> None:
    with pytest.raises(UnknownNameError, match="magic"):
        LoopSpec(controller="magic")
    with pytest.raises(ParameterError, match="timing"):
        LoopSpec(timing=1000.0)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="delay_samples"):
        Digital(1000.0, delay_samples=1.5)  # type: ignore[arg-type]
    with pytest.raises(UnknownNameError, match="derivative"):
        Continuous("guess")  # type: ignore[arg-type]


def test_from_controller_reproduces_a_built_controller() -> None:
    params = TeleoperatorParams.paper()
    ctrl = make_controller("proposed", params.with_overrides({"kc3": 900.0}), rate_hz=4000.0,
                           delay_samples=3)
    spec = LoopSpec.from_controller(ctrl, params)
    assert spec.params.gains.kc3 == 900.0 and spec.timing == Digital(4000.0, 3)
    again = spec.make_controller()
    assert (again.gains, again.rate_hz, again.delay_samples) == (ctrl.gains, 4000.0, 3)
    with pytest.raises(ParameterError, match="^kl:"):
        LoopSpec.from_controller(ctrl, params.with_overrides({"kl": 400.0}))


def test_a_continuous_delay_is_for_the_frequency_domain_only() -> None:
    from flexteleop.onedof import Constant, simulate_1dof
    from flexteleop.onedof.analysis import transparency

    spec = LoopSpec.from_options(delay_s=1e-3, environment=LinearSpring(500.0))
    assert spec.delay_s == 1e-3 and not spec.is_digital
    assert transparency(spec, n_omega=20).kt_dc_N_per_m > 0  # exact e^{-jωτ}
    with pytest.raises(ParameterError, match="^delay_s:"):
        simulate_1dof(spec, Constant(1.0), duration_s=1.0)


def test_delay_conversion_is_one_function_with_one_tolerance() -> None:
    assert delay_samples(0.003, 1000.0) == 3
    with pytest.raises(ParameterError, match="whole number"):
        delay_samples(0.0031, 1000.0)
