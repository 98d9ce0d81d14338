"""Hot loop of the simulator (numba, cached): a two-regime piecewise-affine recursion."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["run_piecewise_affine"]

DONE, SWITCH, DIVERGED = 0, 1, 2


@njit(cache=True)
def _regime(z, iq2, idq2, unilateral, ke, be, surface):  # pragma: no cover - jitted
    if not unilateral:
        return 1
    delta = z[iq2] - surface
    if delta > 0.0 and ke * delta + be * z[idq2] > 0.0:
        return 1
    return 0


@njit(cache=True)
def _out_of_bounds(z, n_plant, bound):  # pragma: no cover - jitted
    """True if a plant state ``z[:n_plant]`` exceeds ``bound`` in magnitude or any entry of
    ``z`` is NaN or ±inf."""
    for i in range(n_plant):
        if not abs(z[i]) <= bound:  # also catches NaN and ±inf
            return True
    for i in range(n_plant, z.shape[0]):
        if not math.isfinite(z[i]):
            return True
    return False


@njit(cache=True)
def _tick_status(
    znew, r, iq2, idq2, unilateral, ke, be, surface, bound, n_plant
):  # pragma: no cover - jitted
    """How tick k ends, from ``znew`` = z_{k+1} and the regime ``r`` of z_k: ``DIVERGED``
    (non-finite or beyond ``bound``), ``SWITCH`` (the regime of z_{k+1} differs), else
    ``DONE`` (row k+1 stands and the run goes on)."""
    if _out_of_bounds(znew, n_plant, bound):
        return DIVERGED
    if _regime(znew, iq2, idq2, unilateral, ke, be, surface) != r:
        return SWITCH
    return DONE


@njit(cache=True)
def run_piecewise_affine(
    phi, g0, g1, g, fh, z_out, k0, k1, iq2, idq2, unilateral, ke, be, surface, bound, n_plant
):  # pragma: no cover - jitted
    """Advance ``z_{k+1} = Φ[r] z_k + G0[r] fh_k + G1[r] fh_{k+1} + g[r]`` from k0 to k1.

    ``r`` is the contact regime (0 free, 1 linear contact) of ``z_k``. Rows of
    ``z_out`` (shape (n_steps + 1, n)) are filled in place. Returns ``(k, status)``:
    ``DONE`` (k = k1), ``SWITCH`` (regime of z_{k+1} differs from that of z_k; row k+1
    not written) or ``DIVERGED`` (row k+1 non-finite or beyond ``bound``).
    """
    n = z_out.shape[1]
    znew = np.empty(n)
    for k in range(k0, k1):
        z = z_out[k]
        r = _regime(z, iq2, idq2, unilateral, ke, be, surface)
        for i in range(n):
            acc = g0[r, i] * fh[k] + g1[r, i] * fh[k + 1] + g[r, i]
            for j in range(n):
                acc += phi[r, i, j] * z[j]
            znew[i] = acc
        status = _tick_status(znew, r, iq2, idq2, unilateral, ke, be, surface, bound, n_plant)
        if status != SWITCH:  # a diverged row is kept too (what the caller reports)
            z_out[k + 1] = znew
        if status != DONE:
            return k, status
    return k1, DONE


@njit(cache=True)
def run_piecewise_affine_t(
    phi_t, g0, g1, g, fh, z_out, k0, k1, iq2, idq2, unilateral, ke, be, surface, bound,
    n_plant
):  # pragma: no cover - jitted
    """:func:`run_piecewise_affine` with the maps given transposed, ``phi_t[r] = Φ[r]ᵀ``
    (shape (2, n, n), C order); the same statuses and the same numbers.

    The product is accumulated column by column, ``z_{k+1} += Φ[:, j] z_k[j]`` for
    j = 0, 1, …: every row adds the same terms in the same order as the row-by-row
    loop (so the same floating-point result), but the innermost loop runs over
    contiguous memory of a private buffer, which the compiler vectorises.
    """
    n = z_out.shape[1]
    znew = np.empty(n)
    zk = np.empty(n)
    zk[:] = z_out[k0]
    for k in range(k0, k1):
        r = _regime(zk, iq2, idq2, unilateral, ke, be, surface)
        f0 = fh[k]
        f1 = fh[k + 1]
        for i in range(n):
            znew[i] = g0[r, i] * f0 + g1[r, i] * f1 + g[r, i]
        for j in range(n):
            zj = zk[j]
            for i in range(n):
                znew[i] += phi_t[r, j, i] * zj
        status = _tick_status(znew, r, iq2, idq2, unilateral, ke, be, surface, bound, n_plant)
        if status != SWITCH:  # a diverged row is kept too (what the caller reports)
            z_out[k + 1] = znew
        if status != DONE:
            return k, status
        zk[:] = znew
    return k1, DONE
