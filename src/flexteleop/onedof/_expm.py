"""Matrix exponential of the small matrices of the 1-DOF simulator, without scipy's BLAS.

``scipy.linalg.expm`` calls the OpenBLAS bundled with scipy, whose threads, woken for a
13x13 matrix after the simulator's numba kernel ran, cost 5-20 ms per call on a loaded
machine (against 15 µs single-threaded); that was most of a 16 ms simulation. This
is the same algorithm on numpy's small-matrix operations, which stay on the calling
thread (and LAPACK's balancing, ``dgebal``, which calls no threaded BLAS): balancing,
then scaling and squaring with a diagonal Padé approximant of degree 3, 5, 7, 9
or 13 chosen by the 1-norm (Higham, "The scaling and squaring method for the matrix
exponential revisited", SIAM J. Matrix Anal. Appl. 26(4), 2005, Algorithm 2.3; the
thresholds θ_m and coefficients b_j are its Table 2.3 and eq. (2.4)). Its backward
error is below the unit roundoff, like scipy's.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from flexteleop.core.types import FloatArray

__all__ = ["expm_small"]

# Higham (2005), Table 2.3: largest ||A||_1 for which the degree-m Padé approximant
# has backward error <= 2^-53.
_THETA = {3: 1.495585217958292e-2, 5: 2.539398330063230e-1, 7: 9.504178996162932e-1,
          9: 2.097847961257068e0, 13: 5.371920351148152e0}

# Coefficients b_j of the degree-m diagonal Padé approximant of exp (Higham 2005, (2.4)).
_B = {
    3: (120.0, 60.0, 12.0, 1.0),
    5: (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    7: (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
    9: (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0,
        110880.0, 3960.0, 90.0, 1.0),
    13: (64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
         1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
         33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0),
}


def expm_small(a: FloatArray) -> FloatArray:
    """``exp(a)`` of a small square float matrix (Higham 2005, Algorithm 2.3).

    Parameters
    ----------
    a : ndarray, shape (n, n)
        Finite.

    Returns
    -------
    ndarray, shape (n, n)

    Examples
    --------
    >>> float(expm_small(np.array([[0.0, 1.0], [0.0, 0.0]]))[0, 1])
    1.0
    """
    a = np.asarray(a, dtype=np.float64)
    if a.shape[0] < 2:
        return _expm_pade(a)
    # Balance first: exp(a) = D exp(D⁻¹ a D) D⁻¹ with D a diagonal of powers of 2 (exact).
    # The simulator's discretisation matrices are badly scaled (1-norm ~1e5 against
    # eigenvalues below 10: the input columns of the FOH augmentation), and scaling and
    # squaring on the raw matrix squares ~15 times and loses ~1e-8 relative (a change of
    # one unit in the last place of a gain moved the simulated |Zt| by 1e-7; issue 24).
    # Balanced, the norm is ~20 and the result agrees with scipy's expm to ~1e-14.
    b, (d, _) = scipy.linalg.matrix_balance(a, permute=False, separate=True)
    return _expm_pade(b) * d[:, None] / d[None, :]


def _expm_pade(a: FloatArray) -> FloatArray:
    """Scaling and squaring of the diagonal Padé approximants (Higham 2005, Alg. 2.3)."""
    n = a.shape[0]
    eye = np.eye(n)
    norm = float(np.max(np.sum(np.abs(a), axis=0))) if n else 0.0
    a2 = a @ a
    for m in (3, 5, 7, 9):
        if norm <= _THETA[m]:
            b = _B[m]
            powers = [eye, a2]
            for _ in range(2, m // 2 + 1):
                powers.append(powers[-1] @ a2)
            u = a @ sum(b[2 * j + 1] * powers[j] for j in range(m // 2 + 1))
            v = sum(b[2 * j] * powers[j] for j in range(m // 2 + 1))
            return np.asarray(np.linalg.solve(v - u, v + u), dtype=np.float64)
    s = max(0, math.ceil(math.log2(norm / _THETA[13])))
    if s:
        scale = 2.0 ** -s
        a = a * scale
        a2 = a2 * (scale * scale)
    b = _B[13]
    a4 = a2 @ a2
    a6 = a4 @ a2
    u = a @ (a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2)
             + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * eye)
    v = (a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2)
         + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * eye)
    r = np.linalg.solve(v - u, v + u)
    for _ in range(s):
        r = r @ r
    return np.asarray(r, dtype=np.float64)
