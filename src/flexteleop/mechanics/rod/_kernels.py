"""Compiled kernels of the static Cosserat rod (paper Sec. IV-C, eqs. 14–18).

Everything here works on plain float64 arrays so that the 1 kHz controller can call it
without Python overhead per node. The public wrappers live in ``_solve.py``.

Model (body-frame form, integrated from the tip to the base as in Pai 2002)::

    dG/ds   = G [u]×                      eq. (15), G = R_Lᵀ R (frame relative to tip)
    dq/ds   = G e3                        eq. (15) with v = e3
    dn_b/ds = −u × n_b − f_b              eq. (16), body frame
    dm_b/ds = −u × m_b − e3 × n_b         eq. (16), body frame, no distributed moment
    u       = û + K⁻¹ m_b                 eq. (17)

with ``n_b = Rᵀ n``, ``m_b = Rᵀ m`` the internal force/moment that the distal part
exerts on the proximal part, in the body frame, and ``f_b = Rᵀ f`` the distributed
force per unit length. Boundary values at the tip, eq. (18): ``n(L) = F``,
``m(L) = M``.

Integrator: Runge–Kutta–Munthe-Kaas of order 4 (RKMK4) on SO(3) × R⁶ (frames and
body-frame loads), i.e. classical RK4 in the algebra coordinates with the truncated
inverse ``dexp`` (terms up to the B₂ Bernoulli term suffice for order 4 since B₃ = 0);
positions follow from the frames and curvatures at the nodes (corrected trapezoid).
Frames are updated by the exponential map (Rodrigues), so they stay orthonormal up to
round-off of the products.

The exact solve follows the equilibrium branch of the unloaded shape by load
continuation with a branch check (:func:`_trace`); :func:`stability_scan` and
:func:`stability_verdict` integrate the Jacobi fields of the second variation and count
conjugate points (the stability index). The derivations are in ``docs/rod.md``, "Branch
and stability checks".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flexteleop.mechanics._so3 import log_so3

#: Global order of the fixed-step integrator (checked by tests/mechanics/rod/test_rod_order.py).
INTEGRATOR_ORDER = 4

#: Column layout of the packed per-node output of the kernels, shape (n, 21).
OUT_COLUMNS = {"rotation": slice(0, 9), "position": slice(9, 12), "force": slice(12, 15),
               "moment": slice(15, 18), "curvature": slice(18, 21)}

STATUS_CONVERGED = 0
STATUS_MAX_ITER = 1
STATUS_NONFINITE = 2
STATUS_UNDER_RESOLVED = 3
STATUS_SINGULAR = 4
STATUS_BRANCH_LOST = 5
STATUS_JUMPED = 6
STATUS_BAD_INPUT = 7

#: Solve modes of :func:`solve_kernel`: the paper's one pass; Newton from the given tip
#: frame (warm start, with the jump check); the branch traced from the unloaded shape.
MODE_ONE_PASS = 0
MODE_NEWTON = 1
MODE_TRACE = 2

#: Largest rotation allowed across one element, rad. Beyond it the fixed-step scheme is
#: too coarse to be trusted and the solve is reported as failed (status 3).
MAX_ROTATION_PER_ELEMENT = 0.5

#: Largest shape change accepted per load-continuation step, rad: the bound
#: Φ = ∫₀ᴸ |u_new − u_old| ds on the rotation between the frames of the two shapes at
#: every node (and Φ·L on the distance between their nodes).
CONTINUATION_SHAPE_STEP = 0.4

#: Smallest load step of the continuation (fraction of the load) before it gives up.
CONTINUATION_MIN_STEP = 1e-5

#: Newton iterations allowed per continuation step (more: the step is halved).
CONTINUATION_STEP_ITER = 20

#: Largest tip-frame correction, rad, that a warm-started Newton solve may make from its
#: predictor; a larger one is treated as a possible jump to another equilibrium
#: (status 6) and ``RodSolver`` re-traces the branch from the unloaded shape.
WARM_MAX_CORRECTION = 0.2

#: Length of the ``info`` array of :func:`solve_kernel`: accepted continuation steps,
#: rejected steps, sign changes of det J along the branch, load fraction reached, why
#: the last step was rejected (a status code, or −1: the shape moved too far), load
#: fraction of the first sign change of det J (0 if none).
INFO_SIZE = 6

#: A sign change of det J is accepted (as a singular point crossed by the branch) only
#: on a load step at most this long (fraction of the load); a longer step is shortened,
#: so that a step across to a nearby branch is not taken for a bifurcation.
BIFURCATION_STEP = 1e-3

# No fastmath: with contraction (FMA) and reassociation LLVM may round a kernel
# differently from one compilation to the next (how it inlines and vectorises) and from
# one CPU to the next; a run that compiled the kernels and one that loaded them from
# numba's cache gave different ctr-palpation numbers and verdicts (issue 24). Without it
# every operation rounds as written. Cost: within noise (a 50-node rod solve, 115 µs).

#: Bound on |m_b| relative to the stiffness scale used to flag blow-up (1/m · N·m²).
_BLOWUP = 1e150


@njit(cache=True, inline="always", error_model="numpy")
def _cross(ax, ay, az, bx, by, bz):  # pragma: no cover - compiled
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True, inline="always", error_model="numpy")
def _ab(t2):  # pragma: no cover - compiled
    """a = sin t / t, b = (1 − cos t) / t² from t² (Horner series for t < 0.6 rad)."""
    if t2 < 0.36:
        # Truncation error < 1e-18 for t < 0.6 (next terms t^16/17!, t^16/18!);
        # Estrin's scheme keeps the dependency chain short.
        x2 = t2 * t2
        x4 = x2 * x2
        a = ((1.0 - t2 / 6.0) + (1.0 / 120.0 - t2 / 5040.0) * x2) + (
            (1.0 / 362880.0 - t2 / 39916800.0) + (1.0 / 6227020800.0 - t2 / 1307674368000.0) * x2
        ) * x4
        b = ((0.5 - t2 / 24.0) + (1.0 / 720.0 - t2 / 40320.0) * x2) + (
            (1.0 / 3628800.0 - t2 / 479001600.0)
            + (1.0 / 87178291200.0 - t2 / 20922789888000.0) * x2
        ) * x4
        return a, b
    t = math.sqrt(t2)
    return math.sin(t) / t, (1.0 - math.cos(t)) / t2


@njit(cache=True, inline="always", error_model="numpy")
def _rodrigues(wx, wy, wz):  # pragma: no cover - compiled
    """exp([w]×) as 9 scalars, row-major (Rodrigues' formula)."""
    a, b = _ab(wx * wx + wy * wy + wz * wz)
    r00 = 1.0 - b * (wy * wy + wz * wz)
    r11 = 1.0 - b * (wx * wx + wz * wz)
    r22 = 1.0 - b * (wx * wx + wy * wy)
    bxy = b * wx * wy
    bxz = b * wx * wz
    byz = b * wy * wz
    return (
        r00, bxy - a * wz, bxz + a * wy,
        bxy + a * wz, r11, byz - a * wx,
        bxz - a * wy, byz + a * wx, r22,
    )


@njit(cache=True, inline="always", error_model="numpy")
def _rot_vec(wx, wy, wz, vx, vy, vz):  # pragma: no cover - compiled
    """exp([w]×) v (Rodrigues applied to a vector)."""
    a, b = _ab(wx * wx + wy * wy + wz * wz)
    cx, cy, cz = _cross(wx, wy, wz, vx, vy, vz)
    ccx, ccy, ccz = _cross(wx, wy, wz, cx, cy, cz)
    return vx + a * cx + b * ccx, vy + a * cy + b * ccy, vz + a * cz + b * ccz


@njit(cache=True, inline="always", error_model="numpy")
def _dexpinv(tx, ty, tz, vx, vy, vz):  # pragma: no cover - compiled
    """Truncated dexp⁻¹_{−θ}(v) = v + ½ θ×v + (1/12) θ×(θ×v) (enough for order 4).

    For body-frame (right-trivialised) motion G' = G [u]×, writing G = G_n exp([Θ]×)
    gives Θ' = dexp⁻¹_{−Θ}(u), hence the + sign of the ½ term (the next non-zero
    Bernoulli term, B₄, is O(θ⁴) and beyond the method's order).
    """
    cx, cy, cz = _cross(tx, ty, tz, vx, vy, vz)
    ccx, ccy, ccz = _cross(tx, ty, tz, cx, cy, cz)
    return (
        vx + 0.5 * cx + ccx / 12.0,
        vy + 0.5 * cy + ccy / 12.0,
        vz + 0.5 * cz + ccz / 12.0,
    )


@njit(cache=True, error_model="numpy")
def refine_nodes_checked(u_nodes, out):  # pragma: no cover - compiled
    """:func:`refine_nodes`, returning False (and leaving ``out`` alone) on NaN/inf."""
    for i in range(u_nodes.shape[0]):
        for k in range(3):
            if not (abs(u_nodes[i, k]) < math.inf):
                return False
    refine_nodes(u_nodes, out)
    return True


@njit(cache=True, error_model="numpy")
def refine_nodes(u_nodes, out):  # pragma: no cover - compiled
    """Element samples (n−1, 3, 3) from node samples (n, 3): ends and cubic midpoint.

    The midpoint uses the 4-point Lagrange stencil (−1, 9, 9, −1)/16, one-sided
    (5, 15, −5, 1)/16 in the end elements, linear if n < 4 (error O(h⁴) for smooth data).
    """
    n = u_nodes.shape[0]
    for i in range(n - 1):
        for k in range(3):
            out[i, 0, k] = u_nodes[i, k]
            out[i, 2, k] = u_nodes[i + 1, k]
            if n < 4:
                out[i, 1, k] = 0.5 * (u_nodes[i, k] + u_nodes[i + 1, k])
            elif i == 0:
                out[0, 1, k] = (5.0 * u_nodes[0, k] + 15.0 * u_nodes[1, k]
                                - 5.0 * u_nodes[2, k] + u_nodes[3, k]) / 16.0
            elif i == n - 2:
                out[i, 1, k] = (5.0 * u_nodes[n - 1, k] + 15.0 * u_nodes[n - 2, k]
                                - 5.0 * u_nodes[n - 3, k] + u_nodes[n - 4, k]) / 16.0
            else:
                out[i, 1, k] = (-u_nodes[i - 1, k] + 9.0 * u_nodes[i, k]
                                + 9.0 * u_nodes[i + 1, k] - u_nodes[i + 2, k]) / 16.0


@njit(cache=True, inline="always", error_model="numpy")
def _curv(uf, e, q, kx, ky, kz, mx, my, mz):  # pragma: no cover - compiled
    """u = û + K⁻¹ m_b, eq. (17), with û the sample ``q`` (0 start, 1 mid, 2 end) of element e."""
    return uf[e, q, 0] + kx * mx, uf[e, q, 1] + ky * my, uf[e, q, 2] + kz * mz


@njit(cache=True, inline="always", error_model="numpy")
def _rhs(ux, uy, uz, nx, ny, nz, mx, my, mz, fx, fy, fz):  # pragma: no cover - compiled
    """Body-frame balance, eq. (16): (dn_b/ds, dm_b/ds) = (−u×n − f_b, −u×m − e3×n)."""
    cx, cy, cz = _cross(ux, uy, uz, nx, ny, nz)
    dnx, dny, dnz = -cx - fx, -cy - fy, -cz - fz
    cx, cy, cz = _cross(ux, uy, uz, mx, my, mz)
    return dnx, dny, dnz, -cx + ny, -cy - nx, -cz  # −e3 × n = (n_y, −n_x, 0)


@njit(cache=True, inline="always", error_model="numpy")
def _stage(c, nx, ny, nz, mx, my, mz, dnx, dny, dnz, dmx, dmy, dmz):  # pragma: no cover
    """Runge–Kutta stage state (n + c dn, m + c dm)."""
    return nx + c * dnx, ny + c * dny, nz + c * dnz, mx + c * dmx, my + c * dmy, mz + c * dmz


@njit(cache=True, inline="always", error_model="numpy")
def _rk4(h6, k1, k2, k3, k4):  # pragma: no cover - compiled
    """Classical RK4 increment h/6 (k1 + 2 k2 + 2 k3 + k4) of one component."""
    return h6 * (k1 + 2.0 * (k2 + k3) + k4)


@njit(cache=True, inline="always", error_model="numpy")
def _body_load(RL, ff, e, q, g00, g01, g02, g10, g11, g12, g20, g21, g22):  # pragma: no cover
    """Gᵀ R_Lᵀ f: sample ``q`` of the base-frame distributed force of element e, body frame."""
    fx, fy, fz = ff[e, q, 0], ff[e, q, 1], ff[e, q, 2]
    ax = RL[0, 0] * fx + RL[1, 0] * fy + RL[2, 0] * fz
    ay = RL[0, 1] * fx + RL[1, 1] * fy + RL[2, 1] * fz
    az = RL[0, 2] * fx + RL[1, 2] * fy + RL[2, 2] * fz
    return (g00 * ax + g10 * ay + g20 * az, g01 * ax + g11 * ay + g21 * az,
            g02 * ax + g12 * ay + g22 * az)


@njit(cache=True, inline="always", error_model="numpy")
def _matmul9(g00, g01, g02, g10, g11, g12, g20, g21, g22, e):  # pragma: no cover - compiled
    """G E for G given by its 9 entries and E a row-major 9-tuple."""
    return (
        g00 * e[0] + g01 * e[3] + g02 * e[6], g00 * e[1] + g01 * e[4] + g02 * e[7],
        g00 * e[2] + g01 * e[5] + g02 * e[8],
        g10 * e[0] + g11 * e[3] + g12 * e[6], g10 * e[1] + g11 * e[4] + g12 * e[7],
        g10 * e[2] + g11 * e[5] + g12 * e[8],
        g20 * e[0] + g21 * e[3] + g22 * e[6], g20 * e[1] + g21 * e[4] + g22 * e[7],
        g20 * e[2] + g21 * e[5] + g22 * e[8],
    )


@njit(cache=True, inline="always", error_model="numpy")
def _store_node(Gs, ws, us, k, g, nx, ny, nz, mx, my, mz, ux, uy, uz):  # pragma: no cover
    """Write node k: frame G (row-major 9-tuple), [n_b, m_b] and u."""
    Gs[k, 0, 0] = g[0]
    Gs[k, 0, 1] = g[1]
    Gs[k, 0, 2] = g[2]
    Gs[k, 1, 0] = g[3]
    Gs[k, 1, 1] = g[4]
    Gs[k, 1, 2] = g[5]
    Gs[k, 2, 0] = g[6]
    Gs[k, 2, 1] = g[7]
    Gs[k, 2, 2] = g[8]
    ws[k, 0] = nx
    ws[k, 1] = ny
    ws[k, 2] = nz
    ws[k, 3] = mx
    ws[k, 4] = my
    ws[k, 5] = mz
    us[k, 0] = ux
    us[k, 1] = uy
    us[k, 2] = uz


@njit(cache=True, inline="always", error_model="numpy")
def _later_stage(c, kx_, ky_, kz_, dnx, dny, dnz, dmx, dmy, dmz, nx, ny, nz, mx, my, mz,
                 uf, e, q, kx, ky, kz, has_f, bx, by, bz):  # pragma: no cover - compiled
    """Stage 2, 3 or 4 of RKMK4 from the previous stage's slopes ``k``, ``dn``, ``dm``.

    θ = c k (algebra coordinate of the stage frame), stage loads (n + c dn, m + c dm),
    curvature ``u`` from sample ``q`` of element ``e`` (eq. 17), the body load exp(−θ) b
    of the base-frame load ``b = Gᵀ R_Lᵀ f`` (``has_f``), the slopes of eq. (16) and the
    truncated dexp⁻¹_{−θ}(u). Returns (k, dn, dm) of this stage.
    """
    tx, ty, tz = c * kx_, c * ky_, c * kz_
    sx, sy, sz, rx, ry, rz = _stage(c, nx, ny, nz, mx, my, mz, dnx, dny, dnz, dmx, dmy, dmz)
    ux, uy, uz = _curv(uf, e, q, kx, ky, kz, rx, ry, rz)
    fx = fy = fz = 0.0
    if has_f:
        fx, fy, fz = _rot_vec(-tx, -ty, -tz, bx, by, bz)
    ax, ay, az, bmx, bmy, bmz = _rhs(ux, uy, uz, sx, sy, sz, rx, ry, rz, fx, fy, fz)
    ox, oy, oz = _dexpinv(tx, ty, tz, ux, uy, uz)
    return ox, oy, oz, ax, ay, az, bmx, bmy, bmz


@njit(cache=True, error_model="numpy")
def integrate_tip_to_base(uf, kinv, h, n, Fb, Mb, RL, ff, has_f, store,
                          Gs, ws, us, th):  # pragma: no cover - compiled
    """Integrate eqs. (15)–(17) from the tip (s = L) to the base (s = 0), RKMK4.

    Parameters
    ----------
    uf : (n−1, 3, 3) precurvature û per element [s_e, s_e+1] at its start (right
        limit), midpoint and end (left limit), 1/m.
    kinv : (3,) inverse diagonal stiffness, 1/(N·m²).
    h : element length L/(n−1), m.
    Fb, Mb : (3,) tip force, moment in the tip body frame, N, N·m.
    RL : (3, 3) tip frame (only used with a distributed force).
    ff : (n−1, 3, 3) distributed force in the base frame, same layout as ``uf``, N/m.
    has_f : whether ``ff`` is non-zero.
    store : write per-node output (G, [n_b, m_b], u) into Gs (n,3,3), ws (n,6),
        us (n,3) (positions follow in :func:`_write_output`); otherwise only
        the base frame is computed. ``th`` is unused (kept for a stable signature).

    Returns
    -------
    G0 : 9-tuple, frame of the base relative to the tip frame (row-major).
    max_rot : largest rotation across one element, rad.
    ok : False if the state became non-finite or blew up.
    """
    g00, g01, g02 = 1.0, 0.0, 0.0
    g10, g11, g12 = 0.0, 1.0, 0.0
    g20, g21, g22 = 0.0, 0.0, 1.0
    nx, ny, nz = Fb[0], Fb[1], Fb[2]
    mx, my, mz = Mb[0], Mb[1], Mb[2]
    kx, ky, kz = kinv[0], kinv[1], kinv[2]
    hs = -h
    hh = 0.5 * hs
    h6 = hs / 6.0
    max_rot = 0.0
    ok = True
    if store:
        ux, uy, uz = _curv(uf, n - 2, 2, kx, ky, kz, mx, my, mz)
        _store_node(Gs, ws, us, n - 1, (g00, g01, g02, g10, g11, g12, g20, g21, g22),
                    nx, ny, nz, mx, my, mz, ux, uy, uz)
    fbx1 = fby1 = fbz1 = 0.0
    bx = by = bz = 0.0
    for j in range(n - 1, 0, -1):
        e = j - 1  # element [s_{j-1}, s_j]
        # ---- stage 1 (s_j)
        u1x, u1y, u1z = _curv(uf, e, 2, kx, ky, kz, mx, my, mz)
        if has_f:
            # f_b = (R_L G)ᵀ f; the stage frames are G exp(θ_i), so f_b = exp(−θ_i) Gᵀ R_Lᵀ f.
            fbx1, fby1, fbz1 = _body_load(RL, ff, e, 2, g00, g01, g02, g10, g11, g12,
                                          g20, g21, g22)
        dn1x, dn1y, dn1z, dm1x, dm1y, dm1z = _rhs(u1x, u1y, u1z, nx, ny, nz, mx, my, mz,
                                                  fbx1, fby1, fbz1)
        # ---- stages 2, 3 (s_j − h/2; one body load) and 4 (s_j − h)
        if has_f:
            bx, by, bz = _body_load(RL, ff, e, 1, g00, g01, g02, g10, g11, g12, g20, g21, g22)
        k2x, k2y, k2z, dn2x, dn2y, dn2z, dm2x, dm2y, dm2z = _later_stage(
            hh, u1x, u1y, u1z, dn1x, dn1y, dn1z, dm1x, dm1y, dm1z, nx, ny, nz, mx, my, mz,
            uf, e, 1, kx, ky, kz, has_f, bx, by, bz)
        k3x, k3y, k3z, dn3x, dn3y, dn3z, dm3x, dm3y, dm3z = _later_stage(
            hh, k2x, k2y, k2z, dn2x, dn2y, dn2z, dm2x, dm2y, dm2z, nx, ny, nz, mx, my, mz,
            uf, e, 1, kx, ky, kz, has_f, bx, by, bz)
        if has_f:
            bx, by, bz = _body_load(RL, ff, e, 0, g00, g01, g02, g10, g11, g12, g20, g21, g22)
        k4x, k4y, k4z, dn4x, dn4y, dn4z, dm4x, dm4y, dm4z = _later_stage(
            hs, k3x, k3y, k3z, dn3x, dn3y, dn3z, dm3x, dm3y, dm3z, nx, ny, nz, mx, my, mz,
            uf, e, 0, kx, ky, kz, has_f, bx, by, bz)
        # ---- update
        tx = _rk4(h6, u1x, k2x, k3x, k4x)
        ty = _rk4(h6, u1y, k2y, k3y, k4y)
        tz = _rk4(h6, u1z, k2z, k3z, k4z)
        rot = math.sqrt(tx * tx + ty * ty + tz * tz)
        if rot > max_rot:
            max_rot = rot
        nx += _rk4(h6, dn1x, dn2x, dn3x, dn4x)
        ny += _rk4(h6, dn1y, dn2y, dn3y, dn4y)
        nz += _rk4(h6, dn1z, dn2z, dn3z, dn4z)
        mx += _rk4(h6, dm1x, dm2x, dm3x, dm4x)
        my += _rk4(h6, dm1y, dm2y, dm3y, dm4y)
        mz += _rk4(h6, dm1z, dm2z, dm3z, dm4z)
        g00, g01, g02, g10, g11, g12, g20, g21, g22 = _matmul9(
            g00, g01, g02, g10, g11, g12, g20, g21, g22, _rodrigues(tx, ty, tz))
        if store:
            ux, uy, uz = _curv(uf, e, 0, kx, ky, kz, mx, my, mz)
            _store_node(Gs, ws, us, j - 1, (g00, g01, g02, g10, g11, g12, g20, g21, g22),
                        nx, ny, nz, mx, my, mz, ux, uy, uz)
    mag = abs(mx) + abs(my) + abs(mz) + abs(nx) + abs(ny) + abs(nz)
    if not (mag < _BLOWUP) or not (max_rot < 1e300):
        ok = False
    return (g00, g01, g02, g10, g11, g12, g20, g21, g22), max_rot, ok


@njit(cache=True, error_model="numpy")
def _residual(uf, kinv, h, n, F, M, RL, ff, has_f, R0, store, Gs, ws, us, th, scratch):
    # pragma: no cover - compiled
    """Tip-frame mismatch ρ = log(R_Lᵀ R0 G0ᵀ), rad, for the tip-frame guess RL.

    ρ = 0 iff the tip frame implied by the base frame and the computed shape equals
    the guess used to express the base-frame tip load in the tip frame (note 9).
    ``scratch``: (4, 3, 3) work array.
    """
    Fb = scratch[0, 0]
    Mb = scratch[0, 1]
    for k in range(3):
        Fb[k] = RL[0, k] * F[0] + RL[1, k] * F[1] + RL[2, k] * F[2]
        Mb[k] = RL[0, k] * M[0] + RL[1, k] * M[1] + RL[2, k] * M[2]
    G0, max_rot, ok = integrate_tip_to_base(uf, kinv, h, n, Fb, Mb, RL, ff, has_f, store,
                                            Gs, ws, us, th)
    A = scratch[1]
    tmp = scratch[2]
    # implied tip frame A = R0 G0ᵀ, then tmp = RLᵀ A
    for r in range(3):
        for c in range(3):
            A[r, c] = R0[r, 0] * G0[3 * c] + R0[r, 1] * G0[3 * c + 1] + R0[r, 2] * G0[3 * c + 2]
    for r in range(3):
        for c in range(3):
            tmp[r, c] = RL[0, r] * A[0, c] + RL[1, r] * A[1, c] + RL[2, r] * A[2, c]
    rx, ry, rz = log_so3(tmp)
    if not ok:
        rx = ry = rz = math.inf
    return rx, ry, rz, max_rot, ok


@njit(cache=True, error_model="numpy")
def _apply_rot(RL, wx, wy, wz, out):  # pragma: no cover - compiled
    """out = RL exp([w]×)."""
    e = _rodrigues(wx, wy, wz)
    for r in range(3):
        for c in range(3):
            out[r, c] = RL[r, 0] * e[c] + RL[r, 1] * e[3 + c] + RL[r, 2] * e[6 + c]


@njit(cache=True, error_model="numpy")
def _fd_jacobian(uf, kinv, h, n, F, M, RL, ff, has_f, R0, rx, ry, rz, fd_step, J, RLt,
                 Gs, ws, us, th, scratch):  # pragma: no cover - compiled
    """Forward-difference Jacobian ∂ρ/∂ω (3, 3) of the tip-frame residual, 3 passes."""
    for k in range(3):
        wx = fd_step if k == 0 else 0.0
        wy = fd_step if k == 1 else 0.0
        wz = fd_step if k == 2 else 0.0
        _apply_rot(RL, wx, wy, wz, RLt)
        sx, sy, sz, _, _ = _residual(uf, kinv, h, n, F, M, RLt, ff, has_f, R0, False,
                                     Gs, ws, us, th, scratch)
        J[0, k] = (sx - rx) / fd_step
        J[1, k] = (sy - ry) / fd_step
        J[2, k] = (sz - rz) / fd_step


@njit(cache=True, error_model="numpy")
def _linear_jacobian(Gs, ws, us, kinv, h, n, J):  # pragma: no cover - compiled
    """Approximate ∂ρ/∂ω (3, 3) from the stored pass, by the linearised rod equations.

    Rotating the tip-frame guess by ω changes the body-frame tip load by
    δF_b = F_b × ω, δM_b = M_b × ω. The linearisation of eqs. (15)–(17) about the
    stored solution (body-frame perturbations, integrated from the tip to the base by
    Heun's method on the node values; distributed loads ignored)::

        η' = δu − u × η,  δn_b' = −δu × n_b − u × δn_b,
        δm_b' = −δu × m_b − u × δm_b − e3 × δn_b,  δu = K⁻¹ δm_b,

    gives the base-frame rotation η(0), and to first order J = −I − G(0) η(0)/ω. An
    O(h²) Jacobian only slows Newton's quadratic convergence to a fast linear one, and
    costs a fraction of the three extra passes of a difference Jacobian.
    """
    fx, fy, fz = ws[n - 1, 0], ws[n - 1, 1], ws[n - 1, 2]
    mx, my, mz = ws[n - 1, 3], ws[n - 1, 4], ws[n - 1, 5]
    kx, ky, kz = kinv[0], kinv[1], kinv[2]
    hs = -h
    # the three columns (ω = e_x, e_y, e_z) are independent: advance them together
    z0 = _lin_init(fx, fy, fz, mx, my, mz, 1.0, 0.0, 0.0)
    z1 = _lin_init(fx, fy, fz, mx, my, mz, 0.0, 1.0, 0.0)
    z2 = _lin_init(fx, fy, fz, mx, my, mz, 0.0, 0.0, 1.0)
    # Heun over pairs of elements (nodes j → j − 2): the Jacobian only steers Newton
    for j in range(n - 1, 0, -2):
        k = j - 2 if j >= 2 else j - 1
        hk = hs * (j - k)
        z0 = _lin_heun(ws, us, j, k, kx, ky, kz, hk, z0)
        z1 = _lin_heun(ws, us, j, k, kx, ky, kz, hk, z1)
        z2 = _lin_heun(ws, us, j, k, kx, ky, kz, hk, z2)
    # column: −e_col − G(0) η(0)
    _lin_column(Gs, J, 0, 1.0, 0.0, 0.0, z0)
    _lin_column(Gs, J, 1, 0.0, 1.0, 0.0, z1)
    _lin_column(Gs, J, 2, 0.0, 0.0, 1.0, z2)


@njit(cache=True, inline="always", error_model="numpy")
def _lin_init(fx, fy, fz, mx, my, mz, ex, ey, ez):  # pragma: no cover - compiled
    """Initial (η, δn_b, δm_b) = (0, F_b × ω, M_b × ω) for ω = e."""
    bx, by, bz = _cross(fx, fy, fz, ex, ey, ez)
    cx, cy, cz = _cross(mx, my, mz, ex, ey, ez)
    return (0.0, 0.0, 0.0, bx, by, bz, cx, cy, cz)


@njit(cache=True, inline="always", error_model="numpy")
def _lin_rhs(ws, us, k, kx, ky, kz, z):  # pragma: no cover - compiled
    """Right-hand side of the linearised rod equations at node k, for z = (η, δn_b, δm_b)."""
    ux, uy, uz = us[k, 0], us[k, 1], us[k, 2]
    dux, duy, duz = kx * z[6], ky * z[7], kz * z[8]
    t1x, t1y, t1z = _cross(ux, uy, uz, z[0], z[1], z[2])
    fax, fay, faz = dux - t1x, duy - t1y, duz - t1z
    t1x, t1y, t1z = _cross(dux, duy, duz, ws[k, 0], ws[k, 1], ws[k, 2])
    t2x, t2y, t2z = _cross(ux, uy, uz, z[3], z[4], z[5])
    fbx, fby, fbz = -t1x - t2x, -t1y - t2y, -t1z - t2z
    t1x, t1y, t1z = _cross(dux, duy, duz, ws[k, 3], ws[k, 4], ws[k, 5])
    t2x, t2y, t2z = _cross(ux, uy, uz, z[6], z[7], z[8])
    return (fax, fay, faz, fbx, fby, fbz, -t1x - t2x + z[4], -t1y - t2y - z[3], -t1z - t2z)


@njit(cache=True, inline="always", error_model="numpy")
def _lin_heun(ws, us, j, k, kx, ky, kz, hs, z):  # pragma: no cover - compiled
    """One Heun step (length hs < 0) of the linearised equations from node j to node k."""
    d = _lin_rhs(ws, us, j, kx, ky, kz, z)
    zp = (z[0] + hs * d[0], z[1] + hs * d[1], z[2] + hs * d[2], z[3] + hs * d[3],
          z[4] + hs * d[4], z[5] + hs * d[5], z[6] + hs * d[6], z[7] + hs * d[7],
          z[8] + hs * d[8])
    p = _lin_rhs(ws, us, k, kx, ky, kz, zp)
    hh = 0.5 * hs
    return (z[0] + hh * (d[0] + p[0]), z[1] + hh * (d[1] + p[1]), z[2] + hh * (d[2] + p[2]),
            z[3] + hh * (d[3] + p[3]), z[4] + hh * (d[4] + p[4]), z[5] + hh * (d[5] + p[5]),
            z[6] + hh * (d[6] + p[6]), z[7] + hh * (d[7] + p[7]), z[8] + hh * (d[8] + p[8]))


@njit(cache=True, inline="always", error_model="numpy")
def _lin_column(Gs, J, col, ex, ey, ez, z):  # pragma: no cover - compiled
    """Jacobian column −e − G(0) η(0)."""
    J[0, col] = -ex - (Gs[0, 0, 0] * z[0] + Gs[0, 0, 1] * z[1] + Gs[0, 0, 2] * z[2])
    J[1, col] = -ey - (Gs[0, 1, 0] * z[0] + Gs[0, 1, 1] * z[1] + Gs[0, 1, 2] * z[2])
    J[2, col] = -ez - (Gs[0, 2, 0] * z[0] + Gs[0, 2, 1] * z[1] + Gs[0, 2, 2] * z[2])


@njit(cache=True, error_model="numpy")
def _newton(uf, kinv, h, n, F, M, ff, has_f, R0, RL, J, have_J, rx, ry, rz, res, max_rot,
            tol, max_iter, fd_step, RLt, Gs, ws, us, th, scratch):  # pragma: no cover
    """Newton/Broyden iteration on the tip frame RL (updated in place) from residual ρ.

    Returns (iterations, n_integrations, residual, max_rot, status, stored_is_RL, have_J).
    ``stored_is_RL`` tells whether the per-node buffers hold the pass at the final RL.
    """
    status = STATUS_CONVERGED
    it = 0
    n_int = 0
    stored_is_RL = True
    fresh_J = False
    use_fd = False
    while res > tol:
        if it >= max_iter:
            status = STATUS_MAX_ITER
            break
        it += 1
        if not have_J:
            if stored_is_RL and not use_fd:
                _linear_jacobian(Gs, ws, us, kinv, h, n, J)
            else:
                _fd_jacobian(uf, kinv, h, n, F, M, RL, ff, has_f, R0, rx, ry, rz, fd_step, J,
                             RLt, Gs, ws, us, th, scratch)
                n_int += 3
            have_J = True
            fresh_J = True
        # Newton step: J d = −ρ (Cramer's rule)
        det = (J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1])
               - J[0, 1] * (J[1, 0] * J[2, 2] - J[1, 2] * J[2, 0])
               + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]))
        if not (abs(det) > 1e-300):
            if not fresh_J:
                have_J = False
                continue
            status = STATUS_SINGULAR
            break
        i00 = (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1]) / det
        i01 = (J[0, 2] * J[2, 1] - J[0, 1] * J[2, 2]) / det
        i02 = (J[0, 1] * J[1, 2] - J[0, 2] * J[1, 1]) / det
        i10 = (J[1, 2] * J[2, 0] - J[1, 0] * J[2, 2]) / det
        i11 = (J[0, 0] * J[2, 2] - J[0, 2] * J[2, 0]) / det
        i12 = (J[0, 2] * J[1, 0] - J[0, 0] * J[1, 2]) / det
        i20 = (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]) / det
        i21 = (J[0, 1] * J[2, 0] - J[0, 0] * J[2, 1]) / det
        i22 = (J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]) / det
        dx = -(i00 * rx + i01 * ry + i02 * rz)
        dy = -(i10 * rx + i11 * ry + i12 * rz)
        dz = -(i20 * rx + i21 * ry + i22 * rz)
        dn = math.sqrt(dx * dx + dy * dy + dz * dz)
        if dn > 1.0:  # trust region: at most 1 rad per step
            dx /= dn
            dy /= dn
            dz /= dn
        lam = 1.0
        accepted = False
        for _ in range(10):
            _apply_rot(RL, lam * dx, lam * dy, lam * dz, RLt)
            sx, sy, sz, mr, okk = _residual(uf, kinv, h, n, F, M, RLt, ff, has_f, R0, True,
                                            Gs, ws, us, th, scratch)
            n_int += 1
            stored_is_RL = False
            rn = math.sqrt(sx * sx + sy * sy + sz * sz)
            if okk and rn < res:
                accepted = True
                break
            lam *= 0.5
        if not accepted:
            if not fresh_J:
                # Broyden model went stale: a fresh Jacobian at this iterate.
                have_J = False
                continue
            if not use_fd:
                # the linearised Jacobian was not good enough: difference Jacobian
                use_fd = True
                have_J = False
                continue
            status = STATUS_MAX_ITER
            break
        fresh_J = False
        # Broyden (good) update: J += (Δρ − J δ) δᵀ / (δᵀ δ), δ = λ d.
        ddx = lam * dx
        ddy = lam * dy
        ddz = lam * dz
        yx = sx - rx - (J[0, 0] * ddx + J[0, 1] * ddy + J[0, 2] * ddz)
        yy = sy - ry - (J[1, 0] * ddx + J[1, 1] * ddy + J[1, 2] * ddz)
        yz = sz - rz - (J[2, 0] * ddx + J[2, 1] * ddy + J[2, 2] * ddz)
        dd = ddx * ddx + ddy * ddy + ddz * ddz
        if dd > 0.0:
            J[0, 0] += yx * ddx / dd
            J[0, 1] += yx * ddy / dd
            J[0, 2] += yx * ddz / dd
            J[1, 0] += yy * ddx / dd
            J[1, 1] += yy * ddy / dd
            J[1, 2] += yy * ddz / dd
            J[2, 0] += yz * ddx / dd
            J[2, 1] += yz * ddy / dd
            J[2, 2] += yz * ddz / dd
        for r in range(3):
            for c in range(3):
                RL[r, c] = RLt[r, c]
        stored_is_RL = True
        rx, ry, rz, res, max_rot = sx, sy, sz, rn, mr
    return it, n_int, res, max_rot, status, stored_is_RL, have_J


@njit(cache=True, error_model="numpy")
def _write_output(Gs, ws, us, uf, h, R0, p0, n, out):  # pragma: no cover - compiled
    """Packed output (n, 21) from the tip-relative pass (see :func:`solve_kernel`).

    Positions q relative to the base node, accumulated from the base in the same loop:
    dq/ds = t = G e3 with dt/ds = G (u × e3) = G (u_y, −u_x, 0), both known at the
    nodes, so the corrected trapezoid rule (Euler–Maclaurin)
    ∫ t ds = h/2 (t_a + t_b) + h²/12 (t'_a − t'_b) + O(h⁵) keeps the scheme's order 4
    without re-evaluating the stage frames. ``us[k]`` holds u(s_k⁺) (element start);
    the end value u(s_b⁻) of an element differs only by the jump of û, taken from ``uf``.
    """
    # Concatenate with the base transform (Pai): tip frame T = R0 G0ᵀ, so R(0) = R0.
    # (Everything in scalars: the stores into ``out`` must not force reloads.)
    t00, t01, t02, t10, t11, t12, t20, t21, t22 = _matmul9(
        R0[0, 0], R0[0, 1], R0[0, 2], R0[1, 0], R0[1, 1], R0[1, 2], R0[2, 0], R0[2, 1],
        R0[2, 2], (Gs[0, 0, 0], Gs[0, 1, 0], Gs[0, 2, 0], Gs[0, 0, 1], Gs[0, 1, 1],
                   Gs[0, 2, 1], Gs[0, 0, 2], Gs[0, 1, 2], Gs[0, 2, 2]))
    px, py, pz = p0[0], p0[1], p0[2]
    c1 = 0.5 * h
    c2 = h * h / 12.0
    dx = dy = dz = 0.0
    for j in range(n):
        if j > 0:
            # q_j − q_{j−1} = ∫ t ds over element a = j − 1
            a = j - 1
            ux, uy = us[a, 0], us[a, 1]
            dax = Gs[a, 0, 0] * uy - Gs[a, 0, 1] * ux
            day = Gs[a, 1, 0] * uy - Gs[a, 1, 1] * ux
            daz = Gs[a, 2, 0] * uy - Gs[a, 2, 1] * ux
            ux, uy = us[j, 0], us[j, 1]
            if j < n - 1:
                ux += uf[a, 2, 0] - uf[j, 0, 0]
                uy += uf[a, 2, 1] - uf[j, 0, 1]
            dbx = Gs[j, 0, 0] * uy - Gs[j, 0, 1] * ux
            dby = Gs[j, 1, 0] * uy - Gs[j, 1, 1] * ux
            dbz = Gs[j, 2, 0] * uy - Gs[j, 2, 1] * ux
            dx += c1 * (Gs[a, 0, 2] + Gs[j, 0, 2]) + c2 * (dax - dbx)
            dy += c1 * (Gs[a, 1, 2] + Gs[j, 1, 2]) + c2 * (day - dby)
            dz += c1 * (Gs[a, 2, 2] + Gs[j, 2, 2]) + c2 * (daz - dbz)
        r = _matmul9(t00, t01, t02, t10, t11, t12, t20, t21, t22,
                     (Gs[j, 0, 0], Gs[j, 0, 1], Gs[j, 0, 2], Gs[j, 1, 0], Gs[j, 1, 1],
                      Gs[j, 1, 2], Gs[j, 2, 0], Gs[j, 2, 1], Gs[j, 2, 2]))
        fx, fy, fz = ws[j, 0], ws[j, 1], ws[j, 2]
        mx, my, mz = ws[j, 3], ws[j, 4], ws[j, 5]
        ux, uy, uz = us[j, 0], us[j, 1], us[j, 2]
        out[j, 0] = r[0]
        out[j, 1] = r[1]
        out[j, 2] = r[2]
        out[j, 3] = r[3]
        out[j, 4] = r[4]
        out[j, 5] = r[5]
        out[j, 6] = r[6]
        out[j, 7] = r[7]
        out[j, 8] = r[8]
        out[j, 9] = px + t00 * dx + t01 * dy + t02 * dz
        out[j, 10] = py + t10 * dx + t11 * dy + t12 * dz
        out[j, 11] = pz + t20 * dx + t21 * dy + t22 * dz
        out[j, 12] = r[0] * fx + r[1] * fy + r[2] * fz
        out[j, 13] = r[3] * fx + r[4] * fy + r[5] * fz
        out[j, 14] = r[6] * fx + r[7] * fy + r[8] * fz
        out[j, 15] = r[0] * mx + r[1] * my + r[2] * mz
        out[j, 16] = r[3] * mx + r[4] * my + r[5] * mz
        out[j, 17] = r[6] * mx + r[7] * my + r[8] * mz
        out[j, 18] = ux
        out[j, 19] = uy
        out[j, 20] = uz


@njit(cache=True, error_model="numpy")
def _shape_change(us, uref, h, n):  # pragma: no cover - compiled
    """Φ = ∫₀ᴸ |u − u_ref| ds (trapezoid on the nodes), rad.

    For two frame fields with R(0) equal, R' = R[u]×, R_ref' = R_ref[u_ref]×, the matrix
    Q = R R_refᵀ obeys Q' = [R (u − u_ref)]× Q, so the angle of R_refᵀ R at every node is
    at most Φ, and the distance between the nodes at most Φ·L.
    """
    acc = 0.0
    prev = 0.0
    for k in range(n):
        dx = us[k, 0] - uref[k, 0]
        dy = us[k, 1] - uref[k, 1]
        dz = us[k, 2] - uref[k, 2]
        cur = math.sqrt(dx * dx + dy * dy + dz * dz)
        if k > 0:
            acc += 0.5 * h * (prev + cur)
        prev = cur
    return acc


@njit(cache=True, inline="always", error_model="numpy")
def _det3(J):  # pragma: no cover - compiled
    return (J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1])
            - J[0, 1] * (J[1, 0] * J[2, 2] - J[1, 2] * J[2, 0])
            + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]))


@njit(cache=True, error_model="numpy")
def _trace(uf, kinv, h, n, F, M, ff, has_f, R0, RL, J, rx, ry, rz, res, max_rot, tol,
           max_iter, fd_step, RLt, Gs, ws, us, th, scratch, info, shape_step):
    # pragma: no cover - compiled
    """Follow the equilibrium branch from the unloaded shape to the full load.

    The load is λ (F, M, f) with λ stepped from 0 to 1; ``RL`` is the tip frame at λ = 0
    (the unloaded rod, an exact solution there) and ``(rx, ry, rz, res)`` the residual of
    the first trial step, λ = 1 from ``RL``. Each trial step starts from the secant
    predictor through the last two accepted points and is corrected by :func:`_newton`.
    A step is accepted (the branch check) only if Newton converges within
    :data:`CONTINUATION_STEP_ITER` iterations and the shape moved by at most
    Φ = ∫|u_new − u_old| ds <= ``shape_step`` rad (:data:`CONTINUATION_SHAPE_STEP`, see
    :func:`_shape_change`); otherwise the step is shortened. Steps grow again when the
    correction is easy. Sign changes of det J between accepted steps (a singular point
    of the branch: bifurcation) are counted in ``info[2]``.

    Returns (iterations, n_integrations, residual, max_rot, status, stored_is_RL).
    """
    u_acc = np.empty((n, 3))
    for k in range(n - 1):
        for c in range(3):
            u_acc[k, c] = uf[k, 0, c]
    for c in range(3):
        u_acc[n - 1, c] = uf[n - 2, 2, c]
    RLa = RL.copy()
    RLp = RL.copy()
    Fk = np.empty(3)
    Mk = np.empty(3)
    ffk = ff.copy() if has_f else ff
    tmp = np.empty((3, 3))
    lam = 0.0
    lam_prev = 0.0
    dlam = 1.0
    det_sign = -1.0  # det J at λ = 0: J = −G(0), a rotation times −1
    it = 0
    n_int = 0
    status = STATUS_CONVERGED
    stored_is_RL = True
    have_J = False
    first = True
    attempts = 0
    step_iter = min(max_iter, CONTINUATION_STEP_ITER)
    careful = shape_step < CONTINUATION_SHAPE_STEP
    tmp_out = np.empty((n, 21))
    xp = np.empty((2, 3, 3))
    while lam < 1.0:
        attempts += 1
        if attempts > 5000:
            status = STATUS_BRANCH_LOST
            break
        lt = lam + dlam
        if lt > 1.0 - 1e-12:
            lt = 1.0
        for c in range(3):
            Fk[c] = lt * F[c]
            Mk[c] = lt * M[c]
        if has_f:
            for e in range(ff.shape[0]):
                for q in range(3):
                    for c in range(3):
                        ffk[e, q, c] = lt * ff[e, q, c]
        ok = True
        if not first:
            if lam > 0.0:
                # secant predictor on SO(3): RL_a exp(σ log(RL_pᵀ RL_a))
                for r in range(3):
                    for c in range(3):
                        tmp[r, c] = RLp[0, r] * RLa[0, c] + RLp[1, r] * RLa[1, c] \
                            + RLp[2, r] * RLa[2, c]
                wx, wy, wz = log_so3(tmp)
                sg = (lt - lam) / (lam - lam_prev)
                _apply_rot(RLa, sg * wx, sg * wy, sg * wz, RL)
            else:
                for r in range(3):
                    for c in range(3):
                        RL[r, c] = RLa[r, c]
            rx, ry, rz, max_rot, ok = _residual(uf, kinv, h, n, Fk, Mk, RL, ffk, has_f, R0,
                                                True, Gs, ws, us, th, scratch)
            n_int += 1
            res = math.sqrt(rx * rx + ry * ry + rz * rz)
        if not first:
            have_J = False  # a fresh linearised J at each predictor (the old one is stale)
        first = False
        st = STATUS_NONFINITE
        ki = 0
        if ok:
            tol_k = tol if lt == 1.0 else max(tol, 1e-7)
            ki, kn, res, max_rot, st, stored_is_RL, have_J = _newton(
                uf, kinv, h, n, Fk, Mk, ffk, has_f, R0, RL, J, have_J, rx, ry, rz, res,
                max_rot, tol_k, step_iter, fd_step, RLt, Gs, ws, us, th, scratch)
            it += ki
            n_int += kn
        phi = math.inf
        if st == STATUS_CONVERGED:
            phi = _shape_change(us, u_acc, h, n)
        flips = False
        if st == STATUS_CONVERGED and phi <= shape_step:
            # det J of the converged point: Newton's (Broyden-updated) J when it iterated,
            # confirmed or replaced by the linearised J of the stored pass when it matters
            # (no iteration, a sign change, or the careful retrace)
            fresh = ki == 0 or careful
            if not fresh:
                flips = _det3(J) * det_sign < 0.0
                fresh = flips
            if fresh and stored_is_RL:
                # det J = −det X(0) (docs/rod.md), X from the O(h⁴) Jacobi fields: the
                # O(h²) linearised J would misplace the sign change by ~h² near it
                _write_output(Gs, ws, us, uf, h, R0, R0[0], n, tmp_out)
                stability_scan(tmp_out, uf, kinv, h, 1.0, xp)
                flips = -_det3(xp[0]) * det_sign < 0.0
            if flips and lt - lam > BIFURCATION_STEP:
                phi = math.inf  # shorten the step: a genuine crossing survives that
                st = -1
        if st == STATUS_CONVERGED and phi <= shape_step:
            if flips:
                info[2] += 1.0
                det_sign = -det_sign
                if info[5] == 0.0:
                    info[5] = lt
            for r in range(3):
                for c in range(3):
                    RLp[r, c] = RLa[r, c]
                    RLa[r, c] = RL[r, c]
            for k in range(n):
                for c in range(3):
                    u_acc[k, c] = us[k, c]
            lam_prev = lam
            lam = lt
            info[0] += 1.0
            # the shape change is about proportional to the step: aim at 0.8 of the limit
            grow = 2.0 if phi <= 0.0 else min(2.0, 0.8 * shape_step / phi)
            if ki > 8:
                grow = min(grow, 1.0)
            dlam = min(max(grow, 0.5) * (lt - lam_prev), 1.0)
        else:
            info[1] += 1.0
            for r in range(3):
                for c in range(3):
                    RL[r, c] = RLa[r, c]
            have_J = False
            stored_is_RL = False
            info[4] = -1.0 if st == STATUS_CONVERGED else float(st)
            if st == STATUS_CONVERGED:  # converged, but the shape moved too far
                dlam = (lt - lam) * max(0.1, min(0.5, 0.8 * shape_step / phi))
            elif st == -1:  # det J changed sign: localise the crossing
                info[4] = -2.0
                dlam = max(0.25 * (lt - lam), 0.5 * BIFURCATION_STEP)
            else:
                dlam = 0.5 * (lt - lam)
            if dlam < CONTINUATION_MIN_STEP:
                status = STATUS_BRANCH_LOST
                break
    info[3] = lam
    return it, n_int, res, max_rot, status, stored_is_RL


@njit(cache=True, error_model="numpy")
def solve_kernel(uf, kinv, h, n, F, M, ff, has_f, R0, p0, RL_io, mode, tol, max_iter,
                 fd_step, J_io, have_J_in, out, info, shape_step=CONTINUATION_SHAPE_STEP):
    # pragma: no cover - compiled
    """Solve the rod, eqs. (15)–(18), for a tip load given in the base frame.

    ``mode``:

    * :data:`MODE_TRACE`: the equilibrium on the branch connected to the unloaded shape,
      by load continuation from ``RL_io`` = the unloaded tip frame (:func:`_trace`).
    * :data:`MODE_NEWTON`: Newton from ``RL_io`` (a warm start); status
      :data:`STATUS_JUMPED` if the tip frame moved by more than
      :data:`WARM_MAX_CORRECTION` from it.
    * :data:`MODE_ONE_PASS`: the paper's one pass: the tip load is expressed in
      ``RL_io`` (the unloaded or previous tip frame), one integration.

    Newton's method (:func:`_newton`) iterates on the tip frame (3 unknowns, a rotation
    vector) with the Jacobian of the linearised rod equations (:func:`_linear_jacobian`,
    or ``J_io`` if ``have_J_in``), Broyden updates, backtracking, re-linearisation when
    Broyden stalls and a forward-difference Jacobian as the last resort.

    ``RL_io`` (3, 3) is the starting tip frame and receives the final one; ``J_io``
    (3, 3) receives the last Jacobian (for warm starts). Writes ``out`` (n, 21): per
    node the frame R (9, row-major), position (3), internal force n and moment m in the
    base frame (3 + 3) and body curvature u (3) (see :data:`OUT_COLUMNS`), and ``info``
    (:data:`INFO_SIZE`,): accepted and rejected continuation steps, sign changes of
    det J, load fraction reached, why the last step was rejected. ``shape_step`` (rad)
    is the branch check's largest shape change per step. Returns (iterations,
    residual_rad, n_integrations, max_rot_per_element, status).
    """
    Gs = np.empty((n, 3, 3))
    ws = np.empty((n, 6))
    us = np.empty((n, 3))
    th = np.empty((max(n - 1, 1), 9))
    scratch = np.empty((4, 3, 3))
    RL = RL_io
    RLt = np.empty((3, 3))
    J = J_io
    status = STATUS_CONVERGED
    n_int = 1
    it = 0
    info[0] = 0.0
    info[1] = 0.0
    info[2] = 0.0
    info[3] = 1.0
    info[4] = 0.0
    info[5] = 0.0
    rx, ry, rz, max_rot, ok = _residual(uf, kinv, h, n, F, M, RL, ff, has_f, R0, True,
                                        Gs, ws, us, th, scratch)
    res = math.sqrt(rx * rx + ry * ry + rz * rz)
    stored_is_RL = True
    if not ok:
        status = STATUS_NONFINITE
    elif mode == MODE_NEWTON:
        g00, g01, g02 = RL[0, 0], RL[0, 1], RL[0, 2]
        g10, g11, g12 = RL[1, 0], RL[1, 1], RL[1, 2]
        g20, g21, g22 = RL[2, 0], RL[2, 1], RL[2, 2]
        it, kn, res, max_rot, status, stored_is_RL, _ = _newton(
            uf, kinv, h, n, F, M, ff, has_f, R0, RL, J, have_J_in, rx, ry, rz, res, max_rot,
            tol, max_iter, fd_step, RLt, Gs, ws, us, th, scratch)
        n_int += kn
        # cos of the angle between the predictor and the result: (tr(Gᵀ RL) − 1) / 2
        tr = (g00 * RL[0, 0] + g10 * RL[1, 0] + g20 * RL[2, 0]
              + g01 * RL[0, 1] + g11 * RL[1, 1] + g21 * RL[2, 1]
              + g02 * RL[0, 2] + g12 * RL[1, 2] + g22 * RL[2, 2])
        if status == STATUS_CONVERGED and 0.5 * (tr - 1.0) < math.cos(WARM_MAX_CORRECTION):
            status = STATUS_JUMPED
    elif mode == MODE_TRACE:
        it, kn, res, max_rot, status, stored_is_RL = _trace(
            uf, kinv, h, n, F, M, ff, has_f, R0, RL, J, rx, ry, rz, res, max_rot, tol,
            max_iter, fd_step, RLt, Gs, ws, us, th, scratch, info, shape_step)
        n_int += kn
    if not stored_is_RL:
        rx, ry, rz, max_rot, ok = _residual(uf, kinv, h, n, F, M, RL, ff, has_f, R0, True,
                                            Gs, ws, us, th, scratch)
        res = math.sqrt(rx * rx + ry * ry + rz * rz) if ok else math.inf
        n_int += 1
    if status == STATUS_CONVERGED and max_rot > MAX_ROTATION_PER_ELEMENT:
        status = STATUS_UNDER_RESOLVED
    _write_output(Gs, ws, us, uf, h, R0, p0, n, out)
    return it, res, n_int, max_rot, status


@njit(cache=True, error_model="numpy")
def solve_packed(uf, ff, vec, out, F, M, guess, guess_prev, predict, h, has_f, mode, tol,
                 max_iter, have_J_in, info):  # pragma: no cover - compiled
    """:func:`solve_kernel` with its small arrays packed (fewer arguments to unbox).

    ``vec`` (13, 3): rows F, M (overwritten from ``F``, ``M``), p0, kinv, R0 (3 rows),
    RL (3 rows, set from ``guess``, receives the final tip frame), J (3 rows, in/out).
    ``out`` (n, 21) and ``info`` as in :func:`solve_kernel`. With ``predict``, the
    starting tip frame is extrapolated linearly on SO(3) from the last two solutions,
    ``guess · exp(log(guess_prevᵀ guess))`` (a continuation predictor for a load that
    changes smoothly from tick to tick).
    """
    for c in range(3):
        vec[0, c] = F[c]
        vec[1, c] = M[c]
    if predict:
        tmp = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                tmp[r, c] = (guess_prev[0, r] * guess[0, c] + guess_prev[1, r] * guess[1, c]
                             + guess_prev[2, r] * guess[2, c])
        wx, wy, wz = log_so3(tmp)
        _apply_rot(guess, wx, wy, wz, tmp)
        for r in range(3):
            for c in range(3):
                vec[7 + r, c] = tmp[r, c]
    else:
        for r in range(3):
            for c in range(3):
                vec[7 + r, c] = guess[r, c]
    return solve_kernel(uf, vec[3], h, out.shape[0], vec[0], vec[1], ff, has_f, vec[4:7],
                        vec[2], vec[7:10], mode, tol, max_iter, 1e-6, vec[10:13], have_J_in,
                        out, info)


#: Rows of the state array of :func:`solver_solve` (``RodSolver``), shape (25, 3).
#: 0 F, 1 M, 2 p0, 3 kinv, 4–6 R0, 7–9 RL (result), 10–12 J, 13–15 previous tip frame,
#: 16–18 the one before, 19–21 unloaded tip frame, 22 (h, tol, max_iter),
#: 23 (warm_start, number of previous converged warm solves, previous J usable),
#: 24 (unloaded tip frame valid, –, –).
SOLVER_STATE_ROWS = 25


@njit(cache=True, error_model="numpy")
def solver_solve(uf, vec, out, F, M, exact, info, u_prev):  # pragma: no cover - compiled
    """One ``RodSolver`` solve: :func:`solve_packed` plus the warm-start bookkeeping.

    ``vec`` (:data:`SOLVER_STATE_ROWS`, 3) holds the solver's small arrays and state
    (layout above) so that a call from Python unboxes few arguments. Recomputes the
    unloaded tip frame if it was invalidated and is needed. Cold (or without warm
    starts) the exact solve traces the branch from the unloaded shape
    (:data:`MODE_TRACE`). With warm starts, Newton starts from the previous tip frame
    (extrapolated after two converged solves) with the previous Jacobian
    (:data:`MODE_NEWTON`); if that fails, or moves the tip frame by more than
    :data:`WARM_MAX_CORRECTION` (a possible jump to another equilibrium), the branch is
    traced from the unloaded shape instead (the counters add up). The warm result is
    also rejected if the shape moved by more than :data:`CONTINUATION_SHAPE_STEP`
    (Φ = ∫|u − u_prev| ds, see :func:`_shape_change`) from the previous solution
    ``u_prev`` (n, 3), 1/m, which receives the curvature of every converged exact solve.
    Returns the kernel's 5-tuple; ``info`` as in :func:`solve_kernel`.
    """
    n = out.shape[0]
    h = vec[22, 0]
    warm_start = vec[23, 0] != 0.0
    n_prev = int(vec[23, 1])
    warm = warm_start and exact and n_prev >= 1
    ff = np.zeros((1, 3, 3))
    tol = vec[22, 1]
    max_iter = int(vec[22, 2])
    it0 = 0
    n0 = 0
    res = (0, 0.0, 0, 0.0, STATUS_JUMPED)
    traced = True
    if warm:
        traced = False
        res = solve_packed(uf, ff, vec, out, F, M, vec[13:16], vec[16:19], n_prev >= 2, h,
                           False, MODE_NEWTON, tol, max_iter, vec[23, 2] != 0.0, info)
        it0 = res[0]
        n0 = res[2]
        if res[4] == STATUS_CONVERGED and _shape_change(out[:, 18:21], u_prev, h, n) \
                > CONTINUATION_SHAPE_STEP:
            res = (res[0], res[1], res[2], res[3], STATUS_JUMPED)
    if not warm or (res[4] != STATUS_CONVERGED and res[4] != STATUS_UNDER_RESOLVED):
        if vec[24, 0] == 0.0:  # the unloaded tip frame only when it is needed
            unloaded_tip_frame(uf, h, n, vec[4:7], vec[19:22])
            vec[24, 0] = 1.0
        res = solve_packed(uf, ff, vec, out, F, M, vec[19:22], vec[19:22], False, h, False,
                           MODE_TRACE if exact else MODE_ONE_PASS, tol, max_iter, False, info)
        res = (res[0] + it0, res[1], res[2] + n0, res[3], res[4])
        traced = True
    if exact and res[4] == STATUS_CONVERGED:
        for k in range(n):
            for c in range(3):
                u_prev[k, c] = out[k, 18 + c]
    if warm_start and exact:
        ok = res[4] == STATUS_CONVERGED
        if ok:
            for r in range(3):
                for c in range(3):
                    vec[16 + r, c] = vec[13 + r, c]
                    vec[13 + r, c] = vec[7 + r, c]
            # after a re-trace the previous solution is not a smooth predecessor
            vec[23, 1] = 1.0 if traced else n_prev + 1.0
        else:
            vec[23, 1] = 0.0
        vec[23, 2] = 1.0 if (ok and res[0] > 0) else 0.0
    return res


@njit(cache=True, error_model="numpy")
def unloaded_tip_frame(uf, h, n, R0, out):  # pragma: no cover - compiled
    """Tip frame of the unloaded rod (u = û), same integrator, written into ``out``."""
    z3 = np.zeros(3)
    kinv = np.zeros(3)
    eye = np.eye(3)
    ff = np.zeros((1, 3, 3))
    Gs = np.empty((1, 3, 3))
    ws = np.empty((1, 6))
    us = np.empty((1, 3))
    th = np.empty((1, 9))
    G0, _, _ = integrate_tip_to_base(uf, kinv, h, n, z3, z3, eye, ff, False, False,
                                     Gs, ws, us, th)
    for r in range(3):
        for c in range(3):
            out[r, c] = R0[r, 0] * G0[3 * c] + R0[r, 1] * G0[3 * c + 1] + R0[r, 2] * G0[3 * c + 2]


@njit(cache=True, error_model="numpy")
def solve_rod_fast(u_nodes, kinv, length, F, M, R0, p0, exact, tol, max_iter, out):
    # pragma: no cover - compiled
    """All-array entry point for compiled callers (e.g. a numba control loop).

    Parameters
    ----------
    u_nodes : (n, 3) precurvature at the nodes s_i = i L/(n−1), body frame, 1/m.
    kinv : (3,) 1 / [K_bend_x, K_bend_y, K_torsion], 1/(N·m²).
    length : L, m.
    F, M : (3,) tip force (N) and moment (N·m) in the base frame.
    R0 : (3, 3) base frame; p0 : (3,) base position, m.
    exact : True for the equilibrium on the branch of the unloaded shape (load
        continuation + Newton), False for the paper's one pass (tip frame of the
        unloaded rod).
    tol : residual tolerance on the tip frame, rad; max_iter : Newton iterations.
    out : (n, 21) written in place, columns :data:`OUT_COLUMNS`: frame R (9, row-major),
        position (3) m, internal force (3) N and moment (3) N·m in the base frame, body
        curvature (3) 1/m.

    Returns
    -------
    (iterations, residual_rad, n_integrations, max_rotation_per_element_rad, status)
    with status 0 = converged, 1 = no convergence, 2 = non-finite, 3 = under-resolved,
    4 = singular Jacobian, 5 = the load continuation lost the branch (limit point),
    7 = invalid input (non-finite or non-positive length, stiffness, tol, loads or û;
    ``out`` then untouched). The exact solve traces the branch from the unloaded shape.
    """
    n = u_nodes.shape[0]
    info = np.zeros(INFO_SIZE)
    bad = not (length > 0.0 and length < math.inf) or n < 2 or not (tol > 0.0)
    for c in range(3):
        if not (abs(F[c]) < math.inf and abs(M[c]) < math.inf and 0.0 < kinv[c] < math.inf):
            bad = True
    for i in range(n):
        for c in range(3):
            if not (abs(u_nodes[i, c]) < math.inf):
                bad = True
    if bad or out.shape[0] != n:
        return 0, math.inf, 0, 0.0, STATUS_BAD_INPUT
    uf = np.empty((n - 1, 3, 3))
    refine_nodes(u_nodes, uf)
    h = length / (n - 1)
    RLg = np.empty((3, 3))
    unloaded_tip_frame(uf, h, n, R0, RLg)
    ff = np.zeros((1, 3, 3))
    J = np.zeros((3, 3))
    return solve_kernel(uf, kinv, h, n, F, M, ff, False, R0, p0, RLg,
                        MODE_TRACE if exact else MODE_ONE_PASS, tol, max_iter, 1e-6, J, False,
                        out, info)


@njit(cache=True, inline="always", error_model="numpy")
def _jacobi_rhs(kx, ky, kz, ux, uy, uz, nx, ny, nz, mx, my, mz, z, o):  # pragma: no cover
    """Linearised equilibrium (Jacobi) equations, body frame, one column z = (ξ, δm).

    δu = K⁻¹ δm, ξ' = δu − u × ξ, δn = n × ξ (dead loads: the base-frame force does not
    change), δm' = −δu × m − u × δm − e3 × δn. Written into o[0:6].
    """
    dux, duy, duz = kx * z[3], ky * z[4], kz * z[5]
    cx, cy, cz = _cross(ux, uy, uz, z[0], z[1], z[2])
    o[0] = dux - cx
    o[1] = duy - cy
    o[2] = duz - cz
    dnx, dny, dnz = _cross(nx, ny, nz, z[0], z[1], z[2])
    ax, ay, az = _cross(dux, duy, duz, mx, my, mz)
    bx, by, bz = _cross(ux, uy, uz, z[3], z[4], z[5])
    o[3] = -ax - bx + dny  # −e3 × δn = (δn_y, −δn_x, 0)
    o[4] = -ay - by - dnx
    o[5] = -az - bz


@njit(cache=True, error_model="numpy")
def stability_scan(out, uf, kinv, h, scale, xp):  # pragma: no cover - compiled
    """Jacobi fields of the second variation along a solved rod, from the tip to the base.

    ``out`` (n, 21) is a solved rod (:data:`OUT_COLUMNS`); ``uf`` its element
    precurvature; ``scale`` (m/(N·m²), e.g. L / mean K) makes ``scale · p`` dimensionless.
    Integrates (classical RK4 on the node grid; mid-element coefficients by the cubic
    stencil of :func:`refine_nodes`) the three Jacobi fields with ξ(L) = e_j (a rotation
    of the free tip) and the dead tip load unchanged, δm(L) = m(L) × e_j. With
    p = δm − ½ m × ξ (the momentum conjugate to ξ of the second variation, see
    ``docs/rod.md``), X = [ξ_j], P = [p_j] form a Lagrangian frame and
    Z = X + i·scale·P is tracked through ψ = arg det Z, unwrapped node by node.

    Writes X(0), scale·P(0) into ``xp`` (2, 3, 3). Returns (ψ(0) rad, largest change of ψ
    between two nodes rad, smallest |det X| / |det Z| over the nodes).
    """
    n = out.shape[0]
    nb = np.empty((n, 3))
    mb = np.empty((n, 3))
    for k in range(n):
        for i in range(3):
            nb[k, i] = out[k, i] * out[k, 12] + out[k, 3 + i] * out[k, 13] \
                + out[k, 6 + i] * out[k, 14]
            mb[k, i] = out[k, i] * out[k, 15] + out[k, 3 + i] * out[k, 16] \
                + out[k, 6 + i] * out[k, 17]
    nbf = np.empty((max(n - 1, 1), 3, 3))
    mbf = np.empty((max(n - 1, 1), 3, 3))
    refine_nodes(nb, nbf)
    refine_nodes(mb, mbf)
    kx, ky, kz = kinv[0], kinv[1], kinv[2]
    z = np.zeros((3, 6))
    for j in range(3):
        z[j, j] = 1.0
        ex = 1.0 if j == 0 else 0.0
        ey = 1.0 if j == 1 else 0.0
        ez = 1.0 if j == 2 else 0.0
        a, b, c = _cross(mb[n - 1, 0], mb[n - 1, 1], mb[n - 1, 2], ex, ey, ez)
        z[j, 3] = a
        z[j, 4] = b
        z[j, 5] = c
    k1 = np.empty(6)
    k2 = np.empty(6)
    k3 = np.empty(6)
    k4 = np.empty(6)
    zt = np.empty(6)
    zc = np.empty(6)
    Zr = np.empty((3, 3))
    Zi = np.empty((3, 3))
    hs = -h
    psi = 0.0
    max_dpsi = 0.0
    min_ratio = 1.0
    for node in range(n - 1, -1, -1):
        if node < n - 1:
            e = node  # element [s_node, s_node+1], integrated from its end to its start
            for j in range(3):
                for q in range(6):
                    zc[q] = z[j, q]
                # stage coefficients: end (q=2), mid (q=1), start (q=0) of element e
                for st in range(4):
                    qq = 2 if st == 0 else (1 if st < 3 else 0)
                    mx, my, mz = mbf[e, qq, 0], mbf[e, qq, 1], mbf[e, qq, 2]
                    ux = uf[e, qq, 0] + kx * mx
                    uy = uf[e, qq, 1] + ky * my
                    uz = uf[e, qq, 2] + kz * mz
                    if st == 0:
                        for q in range(6):
                            zt[q] = zc[q]
                        _jacobi_rhs(kx, ky, kz, ux, uy, uz, nbf[e, qq, 0], nbf[e, qq, 1],
                                    nbf[e, qq, 2], mx, my, mz, zt, k1)
                    elif st == 1:
                        for q in range(6):
                            zt[q] = zc[q] + 0.5 * hs * k1[q]
                        _jacobi_rhs(kx, ky, kz, ux, uy, uz, nbf[e, qq, 0], nbf[e, qq, 1],
                                    nbf[e, qq, 2], mx, my, mz, zt, k2)
                    elif st == 2:
                        for q in range(6):
                            zt[q] = zc[q] + 0.5 * hs * k2[q]
                        _jacobi_rhs(kx, ky, kz, ux, uy, uz, nbf[e, qq, 0], nbf[e, qq, 1],
                                    nbf[e, qq, 2], mx, my, mz, zt, k3)
                    else:
                        for q in range(6):
                            zt[q] = zc[q] + hs * k3[q]
                        _jacobi_rhs(kx, ky, kz, ux, uy, uz, nbf[e, qq, 0], nbf[e, qq, 1],
                                    nbf[e, qq, 2], mx, my, mz, zt, k4)
                for q in range(6):
                    z[j, q] = zc[q] + hs / 6.0 * (k1[q] + 2.0 * (k2[q] + k3[q]) + k4[q])
        # Z = X + i scale P, columns j, p = δm − ½ m × ξ
        mx, my, mz = mb[node, 0], mb[node, 1], mb[node, 2]
        for j in range(3):
            cx, cy, cz = _cross(mx, my, mz, z[j, 0], z[j, 1], z[j, 2])
            Zr[0, j] = z[j, 0]
            Zr[1, j] = z[j, 1]
            Zr[2, j] = z[j, 2]
            Zi[0, j] = scale * (z[j, 3] - 0.5 * cx)
            Zi[1, j] = scale * (z[j, 4] - 0.5 * cy)
            Zi[2, j] = scale * (z[j, 5] - 0.5 * cz)
        a00 = complex(Zr[0, 0], Zi[0, 0])
        a01 = complex(Zr[0, 1], Zi[0, 1])
        a02 = complex(Zr[0, 2], Zi[0, 2])
        a10 = complex(Zr[1, 0], Zi[1, 0])
        a11 = complex(Zr[1, 1], Zi[1, 1])
        a12 = complex(Zr[1, 2], Zi[1, 2])
        a20 = complex(Zr[2, 0], Zi[2, 0])
        a21 = complex(Zr[2, 1], Zi[2, 1])
        a22 = complex(Zr[2, 2], Zi[2, 2])
        dz = (a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20)
              + a02 * (a10 * a21 - a11 * a20))
        ang = math.atan2(dz.imag, dz.real)
        d = ang - psi
        d -= 2.0 * math.pi * math.floor((d + math.pi) / (2.0 * math.pi))
        psi += d
        if abs(d) > max_dpsi:
            max_dpsi = abs(d)
        adz = abs(dz)
        if adz > 0.0:
            ratio = abs(_det3(Zr)) / adz
            if ratio < min_ratio:
                min_ratio = ratio
        else:
            min_ratio = 0.0
    for r in range(3):
        for c in range(3):
            xp[0, r, c] = Zr[r, c]
            xp[1, r, c] = Zi[r, c]
    return psi, max_dpsi, min_ratio


@njit(cache=True, error_model="numpy")
def stability_verdict(out, uf, kinv, h):  # pragma: no cover - compiled
    """Conjugate-point count of a solved rod (``out`` (n, 21), see :func:`stability_scan`).

    The momentum scale is 1/√(K q), q = max(K/L², max|n| + max|m| max|u|) (N), so that
    the phases turn by about h √(q/K) per element. With U = Z Z̄⁻¹ (unitary for a
    Lagrangian frame; eigenvalue −1 exactly where X is singular) the count is
    (2ψ − Σ principal eigenphases of U(0)) / 2π.

    Returns (count (≈ an integer), distance of the eigenphases of U(0) from π rad,
    largest phase step between nodes rad, relative asymmetry of XᵀP at the base).
    """
    n = out.shape[0]
    length = h * (n - 1)
    kmean = 3.0 / (kinv[0] + kinv[1] + kinv[2])
    fmax = 0.0
    mmax = 0.0
    umax = 0.0
    for k in range(n):
        fmax = max(fmax, abs(out[k, 12]) + abs(out[k, 13]) + abs(out[k, 14]))
        mmax = max(mmax, abs(out[k, 15]) + abs(out[k, 16]) + abs(out[k, 17]))
        umax = max(umax, abs(out[k, 18]) + abs(out[k, 19]) + abs(out[k, 20]))
    q = max(kmean / (length * length), fmax + mmax * umax)
    scale = 1.0 / math.sqrt(kmean * q)
    xp = np.empty((2, 3, 3))
    psi, max_dpsi, _ = stability_scan(out, uf, kinv, h, scale, xp)
    X = xp[0]
    P = xp[1]
    xm = 0.0
    pm = 0.0
    asym = 0.0
    for r in range(3):
        for c in range(3):
            xm = max(xm, abs(X[r, c]))
            pm = max(pm, abs(P[r, c]))
            a = 0.0
            for k in range(3):
                a += X[k, r] * P[k, c] - P[k, r] * X[k, c]
            asym = max(asym, abs(a))
    asym /= max(1.0, xm * pm)
    Z = np.empty((3, 3), dtype=np.complex128)
    Zc = np.empty((3, 3), dtype=np.complex128)
    for r in range(3):
        for c in range(3):
            Z[r, c] = complex(X[r, c], P[r, c])
            Zc[r, c] = complex(X[r, c], -P[r, c])
    ok = math.isfinite(psi) and math.isfinite(xm) and math.isfinite(pm)
    if not ok:
        return math.nan, 0.0, math.inf, math.inf
    U = Z @ np.linalg.inv(Zc)
    ev = np.linalg.eigvals(U)
    tsum = 0.0
    margin = math.pi
    for k in range(3):
        t = math.atan2(ev[k].imag, ev[k].real)
        tsum += t
        margin = min(margin, math.pi - abs(t))
    return (2.0 * psi - tsum) / (2.0 * math.pi), margin, max_dpsi, asym
