"""Plant equations (1)-(2), environments and operator profiles."""

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flexteleop import ParameterError, ScenarioError, TeleoperatorParams, UnknownNameError
from flexteleop.onedof import (
    Constant,
    FreeSpace1DOF,
    KelvinVoigt,
    LinearSpring,
    Plant1DOF,
    Ramp,
    SampledForce,
    Sinusoid,
    Step,
    UnilateralSpring,
    make_environment,
    make_operator,
)
from flexteleop.onedof import plant as plant_module
from flexteleop.onedof.plant import DP, DQ1, DQ2, Q1, Q2, STATE_NAMES, P

finite = st.floats(-10.0, 10.0)


@given(st.lists(finite, min_size=10, max_size=10))
def test_plant_matrices_are_equations_1_and_2(v):
    prm = TeleoperatorParams.paper().with_overrides({"c2": 0.7})
    p, dp, q1, dq1, q2, dq2, fm, fs, fh, fe = v
    # state order: positions, then velocities (docs/conventions.md)
    xdot = Plant1DOF(prm).derivative(np.array([p, q1, q2, dp, dq1, dq2]),
                                     np.array([fm, fs, fh, fe]))
    ms, sl = prm.master, prm.slave
    fl = sl.kl * (q1 - q2)
    expected = [dp, dq1, dq2,
                (fm + fh - ms.c * dp) / ms.m,  # eq. (2)
                (-fl + fs - sl.c1 * dq1) / sl.m1,  # eq. (1)
                (fl + fe - sl.c2 * dq2) / sl.m2]
    np.testing.assert_allclose(xdot, expected, rtol=1e-12, atol=1e-9)


def test_folding_a_linear_environment_equals_feeding_its_force():
    plant = Plant1DOF(TeleoperatorParams.paper())
    env = KelvinVoigt(400.0, 2.0, surface=0.003, unilateral=False)
    a, b, g = plant.with_environment(400.0, 2.0, 0.003)
    x = np.array([0.001, 0.002, 0.004, 0.1, -0.2, 0.3])  # p, q1, q2, ṗ, q̇1, q̇2
    u = np.array([0.5, -0.25, 1.0])
    fe = float(env.force(x[2], x[5]))
    np.testing.assert_allclose(a @ x + b @ u + g, plant.derivative(x, np.append(u, fe)))


def test_pressing_in_gives_negative_environment_force():
    assert LinearSpring(500.0).force(0.002) == pytest.approx(-1.0)
    assert LinearSpring(500.0).force(-0.002) == pytest.approx(1.0)  # bilateral: pulls back
    assert UnilateralSpring(500.0).force(-0.002) == 0.0  # unilateral: never pulls
    assert UnilateralSpring(500.0, surface=0.001).force(0.003) == pytest.approx(-1.0)


def test_kelvin_voigt_unilateral_pushes_but_never_pulls():
    env = KelvinVoigt(500.0, 10.0, surface=0.0)
    assert env.force(0.001, 0.1) == pytest.approx(-0.5 - 1.0)
    assert env.force(0.001, -1.0) == 0.0  # withdrawing faster than the tissue relaxes
    assert env.force(-0.001, 1.0) == 0.0
    bil = KelvinVoigt(500.0, 10.0, unilateral=False)
    assert bil.force(-0.001, -1.0) == pytest.approx(0.5 + 10.0)
    assert FreeSpace1DOF().force(np.array([1.0, -1.0])).tolist() == [0.0, 0.0]


@pytest.mark.parametrize(
    ("cls", "kwargs", "name"),
    [(LinearSpring, {"ke": 0.0}, "ke"), (UnilateralSpring, {"ke": math.nan}, "ke"),
     (KelvinVoigt, {"be": -1.0}, "be"), (LinearSpring, {"surface": math.inf}, "surface"),
     (KelvinVoigt, {"unilateral": 1}, "unilateral")],
)
def test_environment_validation_names_the_field(cls, kwargs, name):
    with pytest.raises(ParameterError, match=rf"^{name}:"):
        cls(**kwargs)


def test_unknown_environment_and_operator_names():
    with pytest.raises(UnknownNameError, match="unknown environment 'jelly'"):
        make_environment("jelly")
    with pytest.raises(UnknownNameError, match="unknown operator 'wave'"):
        make_operator("wave")


def test_operator_profiles():
    t = np.array([0.0, 0.5, 1.0, 1.5, 3.0])
    np.testing.assert_allclose(Sinusoid(2.0, 0.5)(t), 2.0 * np.sin(np.pi * t), atol=1e-15)
    assert Step(3.0, time=1.0)(t).tolist() == [0.0, 0.0, 3.0, 3.0, 3.0]
    assert Ramp(slope=-2.0, final=-2.0, start=0.5)(t).tolist() == [0.0, 0.0, -1.0, -2.0, -2.0]
    assert Constant(1.5)(t).tolist() == [1.5] * 5
    with pytest.raises(ParameterError, match="^frequency_hz:"):
        Sinusoid(1.0, 0.0)
    with pytest.raises(ParameterError, match="^final:"):
        Ramp(slope=1.0, final=-1.0)


def test_samples_from_csv_interpolate_linearly(tmp_path):
    f = tmp_path / "fh.csv"
    f.write_text("t_s,fh_N\n0,0\n1,2\n3,0\n")
    op = make_operator("samples", csv=f)
    assert isinstance(op, SampledForce)
    np.testing.assert_allclose(op(np.array([0.5, 2.0, 5.0])), [1.0, 1.0, 0.0])


@pytest.mark.parametrize(
    ("text", "match"),
    [("t,fh_N\n0,1\n1,2\n", "missing column 't_s'"),
     ("t_s,fh_N\n0,1\n0,2\n", "strictly increasing"),
     ("t_s,fh_N\n0,1\n1,nan\n", "line 3: fh_N is nan"),
     ("t_s,fh_N\n0,1\n1,abc\n", "line 3: fh_N = 'abc' is not a number"),
     ("t_s,fh_N\n0,1\n", "at least two samples")],
)
def test_malformed_csv_raises_scenario_error_naming_file(tmp_path, text, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(ScenarioError, match=match) as info:
        SampledForce.from_csv(f)
    assert "bad.csv" in str(info.value)


def test_missing_csv_file(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        SampledForce.from_csv(tmp_path / "nope.csv")


_SYMBOL_NAMES = {"p": "p_m", "q1": "q1_m", "q2": "q2_m",
                 "ṗ": "v_m_s", "q̇1": "v1_m_s", "q̇2": "v2_m_s"}


def _documented_orders():
    """Every ``x = [...]`` state order written in the plant's docstring and the docs."""
    root = Path(__file__).parents[2]
    texts = {"onedof/plant.py": plant_module.__doc__ or ""}
    for name in ("conventions.md", "teleop-1dof.md"):
        texts[name] = (root / "docs" / name).read_text(encoding="utf-8")
    found = []
    for where, text in texts.items():
        for m in re.finditer(r"(?:x =|1-DOF state:) `?\[([^\]]+)\]", text):
            found.append((where, [s.strip() for s in m.group(1).split(",")]))
    return found


def test_the_documented_state_order_is_the_codes():
    orders = _documented_orders()
    assert {w for w, _ in orders} >= {"onedof/plant.py", "conventions.md", "teleop-1dof.md"}
    for where, symbols in orders:
        assert [_SYMBOL_NAMES[s] for s in symbols] == list(STATE_NAMES), where
    # and the code behaves in that order: the slots named ṗ, q̇1, q̇2 are the derivatives
    # of those named p, q1, q2, and fh / m lands on ṗ's derivative (eq. 2)
    plant = Plant1DOF(TeleoperatorParams.paper())
    assert (P, Q1, Q2, DP, DQ1, DQ2) == tuple(range(6))
    for pos, vel in ((P, DP), (Q1, DQ1), (Q2, DQ2)):
        x = np.zeros(6)
        x[vel] = 1.0
        assert plant.derivative(x, np.zeros(4))[pos] == 1.0
    xdot = plant.derivative(np.zeros(6), np.array([0.0, 0.0, 1.0, 0.0]))
    assert xdot[DP] == 1.0 / TeleoperatorParams.paper().master.m
    assert np.count_nonzero(xdot) == 1
