"""Stability boundaries: eigenvalues vs Routh–Hurwitz vs time simulation."""

import math

import numpy as np
import pytest

from flexteleop.errors import ParameterError, UnknownNameError
from flexteleop.onedof import LoopSpec, TeleoperatorParams
from flexteleop.onedof.analysis.crosscheck import diverges, simulator_available
from flexteleop.onedof.analysis.stability import (
    closed_loop_poles,
    max_stable_stiffness,
    rate_stability_threshold,
    stability_map,
    stable_batch,
)
from flexteleop.onedof.linear import dynamic_stiffness

P = TeleoperatorParams.paper()


def char_poly(params, controller="proposed", ke=500.0):
    """Coefficients (highest power first) of det Dyn(s), by exact polynomial algebra.

    Dyn(s) is a 3×3 matrix polynomial of degree 2 (exact ḟm); its coefficient matrices
    are interpolated from three frequencies, then the determinant is expanded with
    numpy.polynomial products (no eigenvalues involved).
    """
    from numpy.polynomial import polynomial as Pn

    w = np.array([1.0, 2.0, 3.0])
    D = dynamic_stiffness(LoopSpec.from_options(params, controller=controller), w, ke=ke)
    sj = 1j * w
    V = np.stack([np.ones(3), sj, sj**2], axis=1)
    coef = np.real(np.linalg.solve(V, D.reshape(3, 9))).reshape(3, 3, 3)  # (k, i, j)
    e = [[coef[:, i, j] for j in range(3)] for i in range(3)]
    m = Pn.polymul
    sub, add = Pn.polysub, Pn.polyadd
    det = add(sub(m(e[0][0], sub(m(e[1][1], e[2][2]), m(e[1][2], e[2][1]))),
                  m(e[0][1], sub(m(e[1][0], e[2][2]), m(e[1][2], e[2][0])))),
              m(e[0][2], sub(m(e[1][0], e[2][1]), m(e[1][1], e[2][0]))))
    return det[::-1]


def routh_stable(c):
    """Textbook Routh array: all first-column entries of the same sign."""
    c = np.asarray(c, dtype=float)
    n = len(c)
    rows = [c[0::2].copy(), np.pad(c[1::2], (0, len(c[0::2]) - len(c[1::2])))]
    for _ in range(n - 2):
        a, b = rows[-2], rows[-1]
        new = np.zeros_like(a)
        for j in range(len(a) - 1):
            new[j] = (b[0] * a[j + 1] - a[0] * b[j + 1]) / b[0]
        rows.append(new)
    first = np.array([r[0] for r in rows])
    return bool(np.all(first > 0) or np.all(first < 0))


def test_routh_boundary_equals_eigenvalue_boundary():
    kc4 = 2.0
    def ok_eig(k):
        return bool(stable_batch(LoopSpec(P), ke=500.0, overrides={"kc3": k, "kc4": kc4})[0])

    ok_rh = lambda k: routh_stable(char_poly(P.with_overrides({"kc3": k, "kc4": kc4})))  # noqa: E731

    def boundary(ok, lo=1e3, hi=1e5):
        assert ok(lo) and not ok(hi)
        for _ in range(60):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        return lo

    b_eig, b_rh = boundary(ok_eig), boundary(ok_rh)
    np.testing.assert_allclose(b_eig, b_rh, rtol=1e-5)


def _simulated_growth(params, t_end=10.0):
    """Max |p| over the last second / over the first, for a 1 N push (continuous)."""
    if simulator_available():
        from flexteleop.errors import SimulationDivergedError
        from flexteleop.onedof import simulate_1dof
        from flexteleop.onedof.environment import LinearSpring
        from flexteleop.operators import Constant

        try:
            r = simulate_1dof(
                LoopSpec.from_options(params, environment=LinearSpring(500.0)),
                Constant(1.0), duration_s=t_end, output_dt_s=1e-3)
        except SimulationDivergedError:
            return math.inf
        t, p = r.t_s, r.p_m
    else:  # pragma: no cover - fallback until the simulator is installed
        import scipy.signal

        from flexteleop.onedof.linear import continuous_model

        m = continuous_model(LoopSpec.from_options(params), ke=500.0)
        t = np.arange(0.0, t_end, 1e-3)
        _, y, _ = scipy.signal.lsim((m.A, m.B, m.C[:1], m.D[:1]), np.ones_like(t), t)
        p = np.asarray(y).ravel()
    pss = 1.0 / (1 / 5000 + 1 / (500 * (1 + 200 / params.gains.kc3)))
    dev = np.abs(p - 1.0 / pss)
    return float(dev[t > t_end - 1].max() / max(dev[(t > 1) & (t < 2)].max(), 1e-15))


def test_simulation_on_both_sides_of_the_map_boundary():
    kc4 = 2.0
    m = stability_map(
        LoopSpec.from_options(P),
        ("kc3", np.logspace(3.5, 5, 120)),
        ("kc4", [kc4, 3.0]),
        absolute=False,
    )
    row = m.stable[0]
    k_star = m.x_values[np.nonzero(~row)[0][0]]
    inside = P.with_overrides({"kc3": 0.75 * k_star, "kc4": kc4})
    outside = P.with_overrides({"kc3": 1.3 * k_star, "kc4": kc4})
    assert (
        closed_loop_poles(LoopSpec.from_options(inside)).stable
        and not closed_loop_poles(LoopSpec.from_options(outside)).stable
    )
    assert _simulated_growth(inside) < 1.0    # transient decays
    assert _simulated_growth(outside) > 1e3   # grows (or the simulator reports divergence)


def test_digital_slowest_rate_checked_by_simulation():
    r0 = rate_stability_threshold(P, ke=500.0, controller="conventional")
    assert closed_loop_poles(
        LoopSpec.from_options(P, controller="conventional", rate_hz=1.02 * r0)
    ).stable
    assert not closed_loop_poles(
        LoopSpec.from_options(P, controller="conventional", rate_hz=0.98 * r0)
    ).stable
    assert diverges(
        LoopSpec.from_options(P, controller="conventional", rate_hz=0.9 * r0), 500.0, duration_s=1.0
    )[0]
    assert not diverges(
        LoopSpec.from_options(P, controller="conventional", rate_hz=1.1 * r0), 500.0, duration_s=1.0
    )[0]


@pytest.mark.parametrize("rate_hz", [None, 20000.0])
def test_map_matches_pointwise_poles(rate_hz):
    xs, ys = np.logspace(2, 5, 7), np.logspace(0, 3, 5)
    m = stability_map(
        LoopSpec.from_options(P, rate_hz=rate_hz), ("kc3", xs), ("kc4", ys), absolute=False
    )
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            pr = closed_loop_poles(
                LoopSpec.from_options(P.with_overrides({"kc3": x, "kc4": y}), rate_hz=rate_hz)
            )
            assert m.stable[j, i] == pr.stable
            np.testing.assert_allclose(m.margin[j, i], pr.margin, rtol=1e-6, atol=1e-9)


def test_ke_axis_map_matches_pointwise_poles():
    kes = np.logspace(0, 7, 6)
    m = stability_map(
        LoopSpec.from_options(P, rate_hz=10000.0),
        ("ke", kes),
        ("kc1", [1000.0, 5000.0]),
        absolute=False,
    )
    for i, k in enumerate(kes):
        assert (
            m.stable[1, i]
            == closed_loop_poles(LoopSpec.from_options(P, rate_hz=10000.0), ke=k).stable
        )


def test_max_stable_stiffness_is_a_boundary():
    k = max_stable_stiffness(LoopSpec.from_options(P, rate_hz=10000.0))
    assert 0 < k < math.inf
    assert closed_loop_poles(LoopSpec.from_options(P, rate_hz=10000.0), ke=0.99 * k).stable
    assert not closed_loop_poles(LoopSpec.from_options(P, rate_hz=10000.0), ke=1.01 * k).stable


def test_stability_bad_inputs():
    with pytest.raises(ParameterError, match="delay_s"):
        closed_loop_poles(LoopSpec.from_options(P, delay_s=0.001))
    with pytest.raises(UnknownNameError):
        stability_map(LoopSpec.from_options(P), ("kzz", [1, 2]), ("kc4", [1, 2]))
    with pytest.raises(ParameterError, match="kc4"):
        stability_map(LoopSpec.from_options(P), ("kc4", [1, 2]), ("kc4", [1, 2]))
    with pytest.raises(ParameterError, match="ke_range"):
        max_stable_stiffness(LoopSpec.from_options(P), ke_range=(10.0, 1.0))


@pytest.mark.parametrize("controller", ["proposed", "conventional"])
def test_slowest_rate_agrees_with_simulation_engineers_scan(controller):
    # independent implementation (controllers' own linear structure + simulator's
    # discretisation) in flexteleop.onedof.analysis.digital_rate
    from flexteleop.onedof.analysis import digital_rate

    theirs = digital_rate.slowest_stable_rate(P, 500.0, controller)
    mine = rate_stability_threshold(P, ke=500.0, controller=controller)
    np.testing.assert_allclose(mine, theirs.rate_hz, rtol=1e-3)
