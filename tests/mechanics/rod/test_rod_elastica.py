"""Large deflection of a cantilever under a dead tip load perpendicular to it.

References
----------
K. E. Bisshopp and D. C. Drucker, "Large deflection of cantilever beams",
Quarterly of Applied Mathematics 3 (1945) 272–275: table of the vertical and
horizontal tip deflections against the load parameter α = P L² / (E I). The
closed-form elliptic-integral solution derived there is evaluated independently below
with scipy.special, and the 5-digit table values are checked at their rounding.
"""

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

from flexteleop.bench._reference_rod import solve_rod_scipy
from flexteleop.mechanics.rod import Rod, solve_rod

# α = P L²/EI : (vertical deflection δ_v / L, horizontal deflection Δ_h / L), as tabulated
# by Bisshopp & Drucker (1945) (the values commonly reproduced from their table).
BISSHOPP_DRUCKER_1945 = {
    1.0: (0.30172, 0.05643),
    2.0: (0.49346, 0.16064),
    5.0: (0.71379, 0.38763),
    10.0: (0.81061, 0.55500),
}


def elastica_tip(alpha):
    """(δ_v/L, Δ_h/L, tip angle) from the elliptic-integral solution (Bisshopp & Drucker).

    With k² = m = (1 + sin θ0)/2 and sin φ1 = 1/(√2 k):
    √α = K(m) − F(φ1, m);  δ_v/L = 1 − (2/√α) (E(m) − E(φ1, m));
    (L − Δ_h)/L = √(2 sin θ0 / α).
    """
    sa = np.sqrt(alpha)

    def eq(theta0):
        m = 0.5 * (1 + np.sin(theta0))
        phi1 = np.arcsin(1 / np.sqrt(2 * m))
        return ellipk(m) - ellipkinc(phi1, m) - sa

    theta0 = brentq(eq, 1e-12, np.pi / 2 - 1e-12, xtol=1e-15, rtol=1e-15)
    m = 0.5 * (1 + np.sin(theta0))
    phi1 = np.arcsin(1 / np.sqrt(2 * m))
    dv = 1 - 2 / sa * (ellipe(m) - ellipeinc(phi1, m))
    dh = 1 - np.sqrt(2 * np.sin(theta0) / alpha)
    return dv, dh, theta0


@pytest.mark.parametrize("alpha", [0.5, 1.0, 2.0, 5.0, 10.0, 15.0])
def test_cantilever_elastica_matches_elliptic_solution(alpha):
    L, EI = 0.5, 2.0
    rod = Rod.straight(L, [EI, EI, 1.5], n_nodes=100)
    P = alpha * EI / L**2
    sol = solve_rod(rod, [P, 0.0, 0.0])  # dead load along +x, rod along +z
    assert sol.converged
    dv, dh, theta0 = elastica_tip(alpha)
    assert sol.tip_position[0] / L == pytest.approx(dv, rel=1e-6)
    assert (L - sol.tip_position[2]) / L == pytest.approx(dh, rel=1e-6)
    tip_angle = np.arctan2(sol.tip_rotation[0, 2], sol.tip_rotation[2, 2])
    assert tip_angle == pytest.approx(theta0, rel=1e-6)


@pytest.mark.parametrize("alpha", sorted(BISSHOPP_DRUCKER_1945))
def test_cantilever_elastica_matches_published_table(alpha):
    dv_tab, dh_tab = BISSHOPP_DRUCKER_1945[alpha]
    rod = Rod.straight(1.0, [1.0, 1.0, 1.0], n_nodes=100)
    sol = solve_rod(rod, [0.0, alpha, 0.0])  # same problem in the y–z plane
    # table rounded to 5 decimals: |error| <= 0.5e-5 (+ margin for the last digit)
    assert abs(sol.tip_position[1] - dv_tab) <= 1e-5
    assert abs((1.0 - sol.tip_position[2]) - dh_tab) <= 1e-5
    # and to 1e-4 relative, as the brief asks
    assert sol.tip_position[1] == pytest.approx(dv_tab, rel=1e-4)
    assert 1.0 - sol.tip_position[2] == pytest.approx(dh_tab, rel=1e-4)


def test_elliptic_reference_agrees_with_table():
    # guards the reference itself against a transcription error in either
    for alpha, (dv_tab, dh_tab) in BISSHOPP_DRUCKER_1945.items():
        dv, dh, _ = elastica_tip(alpha)
        assert abs(dv - dv_tab) <= 6e-6 and abs(dh - dh_tab) <= 6e-6


def test_scipy_shooting_reference_agrees_on_the_elastica():
    # the independent solve_ivp reference reproduces the closed form too
    rod = Rod.straight(1.0, [1.0, 1.0, 1.0], n_nodes=20)
    ref = solve_rod_scipy(rod, [2.0, 0.0, 0.0], load_steps=2)
    dv, dh, _ = elastica_tip(2.0)
    assert ref.positions[-1, 0] == pytest.approx(dv, rel=1e-8)
    assert 1 - ref.positions[-1, 2] == pytest.approx(dh, rel=1e-8)
