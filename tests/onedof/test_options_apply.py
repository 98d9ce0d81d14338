"""An option without effect is an error, not a silent record (issue 9, item 6)."""

from __future__ import annotations

import numpy as np
import pytest

from flexteleop.cli.main import main
from flexteleop.errors import ParameterError
from flexteleop.onedof import (
    Constant,
    LinearSpring,
    LoopSpec,
    TeleoperatorParams,
    simulate_1dof,
)
from flexteleop.onedof.analysis import absolute_stability, closed_loop_poles, transparency
from flexteleop.onedof.controllers.base import make_controller
from flexteleop.onedof.linear import closed_loop_eigenvalues, dynamic_stiffness

P = TeleoperatorParams.paper()


@pytest.mark.parametrize(
    "call",
    [
        lambda: LoopSpec.from_options(P, rate_hz=20000.0, derivative="filtered"),
        lambda: transparency(
            LoopSpec.from_options(P, controller="conventional", derivative="filtered"), ke=500.0
        ),
        lambda: closed_loop_poles(
            LoopSpec.from_options(P, controller="conventional", derivative="filtered"), ke=500.0
        ),
        lambda: absolute_stability(
            LoopSpec.from_options(P, controller="conventional", derivative="filtered"), n_omega=50
        ),
        lambda: dynamic_stiffness(
            LoopSpec.from_options(P, rate_hz=20000.0, derivative="filtered"), [1.0]
        ),
        lambda: closed_loop_eigenvalues(
            LoopSpec.from_options(P, rate_hz=20000.0, derivative="filtered")
        ),
        lambda: make_controller("proposed", P, rate_hz=1000.0, derivative="filtered"),
        lambda: make_controller("conventional", P, derivative="filtered"),
        lambda: simulate_1dof(
            LoopSpec.from_options(
                P, controller="conventional", derivative="filtered", environment=LinearSpring(500.0)
            ),
            Constant(1.0),
            duration_s=0.01,
        ),
    ],
)
def test_filtered_where_it_has_no_effect_is_refused(call):
    with pytest.raises(ParameterError, match="derivative"):
        call()


def test_filtered_still_works_where_it_applies():
    a = transparency(LoopSpec.from_options(P, derivative="filtered", tau_d_s=1e-7), ke=500.0,
                     omega=np.array([1.0, 10.0]))
    b = transparency(LoopSpec.from_options(P), ke=500.0, omega=np.array([1.0, 10.0]))
    np.testing.assert_allclose(a.zt_N_per_m, b.zt_N_per_m, rtol=1e-4)


@pytest.mark.parametrize("args", [
    ["analyze", "transparency", "--rate-hz", "20000", "--derivative", "filtered"],
    ["analyze", "passivity", "--controller", "conventional", "--derivative", "filtered"],
    ["analyze", "transparency", "--tau-d-s", "0.01"],
    ["stiffness", "--rate-hz", "20000", "--derivative", "filtered"],
])
def test_cli_refuses_options_without_effect(args, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--quiet", *args])
    assert exc.value.code == 1
    err = capsys.readouterr().err
    assert err.startswith("error:") and ("derivative" in err or "tau-d-s" in err)
    assert "Traceback" not in err
