"""The worst passive termination (issue 9, item 8).

The optimiser's termination must be passive (every parameter >= 0, inside the box), and
its growth rate must match computations that share none of its code: python-control's
feedback interconnection of the open two-port with static terminations, and the growth
of a time simulation (simulate_1dof, its own exact discretisation).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexteleop.errors import ParameterError
from flexteleop.onedof import LinearSpring, LoopSpec, TeleoperatorParams
from flexteleop.onedof.analysis.passivity import (
    TERMINATION_BOUNDS,
    terminated_growth_rate,
    worst_passive_termination,
)
from flexteleop.onedof.linear import continuous_model

P = TeleoperatorParams.paper()
S = LoopSpec.from_options(P)


def growth_by_control(params, term, controller="proposed"):
    """max Re of the poles of control.feedback(two-port, static termination gain)."""
    import control

    pm = params.with_overrides({"m": params.master.m + term["mh"],
                                "c": params.master.c + term["bh"]})
    m = continuous_model(
        LoopSpec.from_options(pm, controller=controller)
    )  # tip port open: inputs [fh, fe]
    sys = control.ss(m.A, m.B, m.C, m.D)
    K = np.zeros((2, 8))  # u = -K y with y = [p, q1, q2, v, v1, v2, fm, fs]
    K[0, 0] = term["kh"]
    K[1, 2] = term["ke"]
    K[1, 5] = term["be"]
    # the static termination as a state space with no states (a bare array is not always
    # taken as a gain by every python-control/numpy pairing)
    gain = control.ss(np.zeros((0, 0)), np.zeros((0, 8)), np.zeros((2, 0)), K)
    cl = control.feedback(sys, gain)
    return float(np.max(control.poles(cl).real))


# python-control 0.10.2 sets the shape of an empty state array, which numpy 2.5 deprecates
@pytest.mark.filterwarnings("ignore:Setting the shape on a NumPy array:DeprecationWarning")
def test_worst_termination_is_passive_and_matches_control():
    w = worst_passive_termination(S, n_starts=1)
    for k, v in w.termination.items():
        lo, hi = TERMINATION_BOUNDS[k]
        assert lo <= v <= hi and v >= 0.0
    # far worse than the figure's grid counterexample (0.0029 1/s)
    g_grid, _ = terminated_growth_rate(S, {"mh": 7.08, "ke": 68.1})
    assert w.growth_rate_1_per_s > 100 * float(g_grid) > 0.0
    assert w.growth_rate_1_per_s == pytest.approx(growth_by_control(P, w.termination),
                                                  rel=1e-6)
    # the hand damping that removes it: stable just above, unstable just below
    b = w.damping_to_stabilise_Ns_per_m
    assert math.isfinite(b) and b > 0.0
    for f, sign in ((1.01, -1.0), (0.99, 1.0)):
        g = growth_by_control(P, {**w.termination, "bh": f * b})
        assert sign * g > 0.0


def test_mass_spring_termination_grows_in_simulation():
    """kh = 0 (operator mass and damping only): the simulator's growth rate agrees."""
    from flexteleop.onedof import Step, simulate_1dof

    w = worst_passive_termination(S, n_starts=1, bounds={"kh": (0.0, 0.0)})
    t = w.termination
    assert t["kh"] == 0.0 and w.growth_rate_1_per_s > 0.05
    pm = P.with_overrides({"m": P.master.m + t["mh"], "c": P.master.c + t["bh"]})
    assert t["be"] < 1e-6  # the optimum has no tissue damping; a spring suffices
    spec = LoopSpec.from_options(pm, environment=LinearSpring(ke=t["ke"]))
    r = simulate_1dof(spec, Step(amplitude=0.01), duration_s=40.0, output_dt_s=0.002)
    x = r.p_m - np.mean(r.p_m[r.t_s > 20.0])
    late = r.t_s > 10.0
    xs, ts = np.abs(x[late]), r.t_s[late]
    pk = np.nonzero((xs[1:-1] > xs[:-2]) & (xs[1:-1] >= xs[2:]))[0] + 1
    slope = np.polyfit(ts[pk], np.log(xs[pk]), 1)[0]
    assert slope == pytest.approx(w.growth_rate_1_per_s, rel=0.05)


def test_conventional_has_no_unstable_passive_termination():
    w = worst_passive_termination(LoopSpec.from_options(P, controller="conventional"),
                                  n_starts=1)
    assert w.growth_rate_1_per_s <= 1e-6


def test_bad_bounds():
    with pytest.raises(ParameterError, match="bounds"):
        worst_passive_termination(S, bounds={"kh": (-1.0, 10.0)})
    with pytest.raises(ParameterError, match="bounds"):
        worst_passive_termination(S, bounds={"xx": (0.0, 1.0)})
    with pytest.raises(ParameterError, match="ke"):
        terminated_growth_rate(S, {"ke": -1.0})
    with pytest.raises(ParameterError, match="spec"):
        terminated_growth_rate(LoopSpec.from_options(P, rate_hz=1000.0), {"ke": 1.0})


@pytest.mark.filterwarnings("ignore:Setting the shape on a NumPy array:DeprecationWarning")
def test_optimum_is_canonical_whatever_the_search_path():
    """Two seeds take differential evolution along different paths; the arguments on
    a bound are reported as that bound exactly, so the grip-stiffness corner (every
    argument on a bound) comes out bit-identical, and no snap lost growth rate against
    the plain optimiser's own best value."""
    a = worst_passive_termination(S, n_starts=1, seed=0)
    b = worst_passive_termination(S, n_starts=1, seed=7)
    assert a.at_bound == {"mh": "lower", "bh": "lower", "kh": "upper", "ke": "lower",
                          "be": "lower"}
    assert a.termination == {"mh": 0.0, "bh": 0.0, "kh": TERMINATION_BOUNDS["kh"][1],
                             "ke": 0.0, "be": 0.0}
    assert a.free_arguments == {}
    assert (a.termination, a.growth_rate_1_per_s, a.damping_to_stabilise_Ns_per_m) == (
        b.termination, b.growth_rate_1_per_s, b.damping_to_stabilise_Ns_per_m)
    # independent: the corner's growth rate from python-control's poles
    assert a.growth_rate_1_per_s == pytest.approx(growth_by_control(P, a.termination),
                                                  rel=1e-6)


def test_interior_argument_is_reported_free():
    """kh = 0: the operator mass sits on its bound, the tissue spring is interior (the
    growth rate has a maximum in ke), the box of zero width is 'fixed'."""
    w = worst_passive_termination(S, n_starts=1, bounds={"kh": (0.0, 0.0)})
    assert w.at_bound["kh"] == "fixed" and w.at_bound["mh"] == "upper"
    assert w.at_bound["ke"] == "interior" and set(w.free_arguments) == {"ke"}
    ke = w.free_arguments["ke"]
    g = lambda k: float(terminated_growth_rate(S, {**w.termination, "ke": k})[0])  # noqa: E731
    assert g(ke) >= max(g(0.99 * ke), g(1.01 * ke))  # a maximum, not a bound
