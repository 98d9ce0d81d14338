"""Elliptic-integral solution of the cantilever elastica under a dead tip load.

K. E. Bisshopp and D. C. Drucker, "Large deflection of cantilever beams", Quarterly of
Applied Mathematics 3 (1945) 272–275. Independent of the rod solver (scipy.special only).
"""

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc


def elastica_tip(alpha: float) -> tuple[float, float, float]:
    """(δ_v/L, Δ_h/L, tip angle θ0 rad) for α = P L²/EI, load perpendicular to the rod.

    With k² = m = (1 + sin θ0)/2 and sin φ1 = 1/(√2 k):
    √α = K(m) − F(φ1, m);  δ_v/L = 1 − (2/√α) (E(m) − E(φ1, m));
    (L − Δ_h)/L = √(2 sin θ0 / α).
    """
    sa = np.sqrt(alpha)

    def eq(theta0: float) -> float:
        m = 0.5 * (1 + np.sin(theta0))
        phi1 = np.arcsin(1 / np.sqrt(2 * m))
        return float(ellipk(m) - ellipkinc(phi1, m) - sa)

    theta0 = brentq(eq, 1e-12, np.pi / 2 - 1e-12, xtol=1e-15, rtol=1e-15)
    m = 0.5 * (1 + np.sin(theta0))
    phi1 = np.arcsin(1 / np.sqrt(2 * m))
    dv = 1 - 2 / sa * (ellipe(m) - ellipeinc(phi1, m))
    dh = 1 - np.sqrt(2 * np.sin(theta0) / alpha)
    return float(dv), float(dh), float(theta0)
