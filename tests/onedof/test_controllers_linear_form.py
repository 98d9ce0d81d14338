"""Each controller class holds its time-domain law and its operator form: they must agree.

The operator form (``ControllerBase.operator_form``) and the law (``_ct_output`` /
``_tick``) are two writings of one controller. ``bridged_controller_matrix`` derives
``K`` from the law alone (by probing it), ``controller_matrix`` evaluates the form.
"""

import numpy as np
import pytest

from flexteleop.onedof import LoopSpec, TeleoperatorParams
from flexteleop.onedof.controllers import CONTROLLERS, ProposedController
from flexteleop.onedof.linear import (
    bridged_controller_matrix,
    controller_matrix,
    get_linear_controller,
)

P = TeleoperatorParams.paper()
W = np.array([0.0, 0.4, 3.0, 40.0, 700.0])
WITH_FORM = [n for n in CONTROLLERS if CONTROLLERS[n].has_operator_form()]


def test_every_builtin_controller_has_an_operator_form() -> None:
    assert {"proposed", "conventional", "feedforward"} <= set(WITH_FORM)


@pytest.mark.parametrize("name", WITH_FORM)
@pytest.mark.parametrize(("rate_hz", "delay_s"), [(None, 0.0), (2000.0, 0.0), (2000.0, 0.0015)])
def test_operator_form_agrees_with_the_time_domain_law(name, rate_hz, delay_s) -> None:
    form = controller_matrix(
        LoopSpec.from_options(P, controller=name, rate_hz=rate_hz, delay_s=delay_s), W
    )
    law = bridged_controller_matrix(
        LoopSpec.from_options(P, controller=name, rate_hz=rate_hz, delay_s=delay_s), W
    )
    assert np.max(np.abs(form - law)) <= 1e-9 * np.max(np.abs(form))


def test_a_subclass_that_changes_the_law_does_not_inherit_the_form() -> None:
    class Louder(ProposedController):  # changes fs; must not be analysed as "proposed"
        name = "test-louder"

        def _tick(self, mem, y):
            u, new = super()._tick(mem, y)
            return 2.0 * u, new

    assert not Louder.has_operator_form()
    model = get_linear_controller(Louder)
    assert not model.closed_form
    form = controller_matrix(LoopSpec.from_options(P, controller="proposed", rate_hz=2000.0), W[1:])
    law = bridged_controller_matrix(
        LoopSpec.from_options(P, controller=Louder, rate_hz=2000.0), W[1:]
    )
    assert np.allclose(law, 2.0 * form, rtol=1e-9)
