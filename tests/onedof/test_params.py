import math

import pytest

from flexteleop import ParameterError, TeleoperatorParams, UnknownNameError
from flexteleop.onedof import PAPER_PARAMETER_NAMES


def test_defaults_are_the_papers_section_iii_values():
    p = TeleoperatorParams.paper().as_dict()
    assert p == {
        "m": 0.5, "c": 3.0, "m1": 1.0, "c1": 3.0, "m2": 0.1, "c2": 0.0, "kl": 200.0,
        "kc1": 5000.0, "kc2": 5000.0, "kc3": 300.0, "kc4": 300.0,
    }


def test_every_paper_name_but_ke_can_be_overridden():
    base = TeleoperatorParams.paper()
    for name in PAPER_PARAMETER_NAMES:
        if name == "ke":
            continue
        assert base.with_overrides({name: 7.0}).as_dict()[name] == 7.0


@pytest.mark.parametrize(
    ("name", "value"),
    [("m", 0.0), ("kl", -1.0), ("kc1", math.nan), ("c", -0.1), ("kc2", math.inf), ("m2", "x")],
)
def test_non_physical_values_name_the_parameter(name, value):
    with pytest.raises(ParameterError, match=rf"^{name}:"):
        TeleoperatorParams.paper().with_overrides({name: value})


def test_unknown_name_lists_known_ones():
    with pytest.raises(UnknownNameError, match="unknown parameter 'kx'.*kc1"):
        TeleoperatorParams.paper().with_overrides({"kx": 1.0})
