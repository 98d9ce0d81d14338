"""Compiled kernels of the N-tube torsional Cosserat model (see ``docs/tubes.md``).

Everything here works on bare float64 arrays so that the 1 kHz loop pays no Python
overhead. The model is integrated from the tip of the innermost tube to the base
(s = 0) in the backbone's *Bishop* frame (zero twist about the tangent), with classical
fourth-order Runge-Kutta on a grid whose nodes include every discontinuity (tube ends,
precurved-section boundaries), so the scheme keeps order 4.

Packed layouts (named offsets below):

* state ``y`` (length ``17 + 4N``): ``G`` (relative frame ``R_Lᵀ R(s)``, row-major 3x3),
  ``P`` (``R_Lᵀ (p(s) - p(L))``), ``n_b`` (body-frame internal force), ``m_b,xy``
  (body-frame bending moment), ``θ_i`` (tube angles w.r.t. the Bishop frame), ``τ_i``
  (tube torsions ``u_iz = θ_i'``), ``cos θ_i``, ``sin θ_i`` (integrated too, so the
  inner loop needs no trigonometry; consistent to the scheme's order). The body-frame
  torsional moment is not a state: it is ``Σ_present GJ_i τ_i`` (its balance law is
  implied by the torsion equations).
* unknowns ``x`` (length ``N + 3``): rotation vector ω of the tip backbone frame
  (``R_L = R_L0 exp([ω]×)``) and the angles ``θ_i`` at each tube's distal end.
* residual ``r`` (length ``N + 3``): ``log(R_L G(0))`` (the backbone frame at the base
  must be the identity) and the transmission conditions
  ``θ_i(0) + β_i τ_i(0) - α_i`` (tube i is straight and twists freely on [β_i, 0]).
* node record (width ``NODE_WIDTH_BASE + 2N``): ``s``, ``G``, ``P``, ``n_b``, ``m_b``
  (3, with the z part), ``u_x``, ``u_y``, then ``θ_i`` and ``τ_i``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flexteleop.mechanics._so3 import log_so3 as _log_so3

INTEGRATOR_ORDER = 4

# ---- state layout -------------------------------------------------------------------
Y_G = 0  # 9 entries, row-major
Y_P = 9  # 3
Y_N = 12  # 3
Y_M = 15  # 2 (x, y)
Y_TH = 17  # N angles, then N torsions
Y_BASE = 17

# ---- node record layout ---------------------------------------------------------------
NODE_S = 0
NODE_G = 1  # 9
NODE_P = 10  # 3
NODE_N = 13  # 3
NODE_M = 16  # 3
NODE_U = 19  # 2 (u_x, u_y); u_z = 0 in the Bishop frame
NODE_TH = 21  # N angles, then N torsions
NODE_WIDTH_BASE = 21

# ---- tip output layout (from one pass) -----------------------------------------------
TIP_P = 0  # 3: tip position, base frame
TIP_R = 3  # 9: tip rotation (innermost tube's material frame), row-major
TIP_WIDTH = 12

# ---- status codes -------------------------------------------------------------------
STATUS_CONVERGED = 0
STATUS_MAX_ITER = 1
STATUS_NONFINITE = 2
STATUS_SINGULAR = 4
STATUS_UNDER_RESOLVED = 3

# No fastmath: with contraction (FMA) and reassociation LLVM may round a kernel
# differently from one compilation to the next (how it inlines and vectorises) and from
# one CPU to the next; a run that compiled the kernels and one that loaded them from
# numba's cache gave different ctr-palpation numbers and verdicts (issue 24). Without it
# every operation rounds as written. Cost: within noise (a 50-node rod solve, 115 µs).

#: Largest frame rotation accepted across one step, rad (resolution diagnostic).
MAX_ROTATION_PER_STEP = 0.5


@njit(cache=True)
def rodrigues(w0, w1, w2, out):  # type: ignore[no-untyped-def]
    """out = exp([w]×) (3x3)."""
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    if t2 < 1e-8:
        a = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
        b = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
    else:
        t = math.sqrt(t2)
        a = math.sin(t) / t
        b = (1.0 - math.cos(t)) / t2
    out[0, 0] = 1.0 - b * (w1 * w1 + w2 * w2)
    out[1, 1] = 1.0 - b * (w0 * w0 + w2 * w2)
    out[2, 2] = 1.0 - b * (w0 * w0 + w1 * w1)
    out[0, 1] = -a * w2 + b * w0 * w1
    out[1, 0] = a * w2 + b * w0 * w1
    out[0, 2] = a * w1 + b * w0 * w2
    out[2, 0] = -a * w1 + b * w0 * w2
    out[1, 2] = -a * w0 + b * w1 * w2
    out[2, 1] = a * w0 + b * w1 * w2


@njit(cache=True)
def log_so3(R, out):  # type: ignore[no-untyped-def]
    """out = vee(log R), rad (rotation vector); accurate near the identity."""
    out[0], out[1], out[2] = _log_so3(R)


@njit(cache=True)
def build_segments(beta, length, sec_a, sec_b, sec_u, nsec, lin_density, f_dist, gravity,
                   h_max, seg_s, seg_n, seg_pres, seg_u, seg_f, ref_n, n_ref):  # type: ignore[no-untyped-def]
    """Split [0, tip] at every discontinuity; return the number of segments.

    ``sec_a/sec_b`` (N, S) are the tube-local arc lengths (from the actuator) where each
    precurved section starts/ends, ``sec_u`` (N, S, 2) its precurvature (tube frame).
    A segment gets ``ceil(len / h_max)`` equal RK4 steps (at least 1). With ``n_ref > 0``
    the step counts are taken in order from ``ref_n`` instead (segments shorter than
    ``1e-4 h_max`` get one step): finite differences in β then see a smooth map, not a
    step count that jumps when a segment length crosses a multiple of ``h_max``.
    """
    N = beta.shape[0]
    tip = beta[0] + length[0]
    nb = 0
    cap = seg_s.shape[0]
    pts = np.empty(cap)
    pts[0] = 0.0
    pts[1] = tip
    nb = 2
    for i in range(1, N):
        e = beta[i] + length[i]
        if 0.0 < e < tip and nb < cap:
            pts[nb] = e
            nb += 1
    for i in range(N):
        for k in range(nsec[i]):
            for v in (sec_a[i, k], sec_b[i, k]):
                s = beta[i] + v
                if 0.0 < s < tip and nb < cap:
                    pts[nb] = s
                    nb += 1
    # insertion sort (few points)
    for a in range(1, nb):
        v = pts[a]
        b = a - 1
        while b >= 0 and pts[b] > v:
            pts[b + 1] = pts[b]
            b -= 1
        pts[b + 1] = v
    ns = 0
    seg_s[0] = 0.0
    for a in range(1, nb):
        if pts[a] - seg_s[ns] > 1e-13 * (1.0 + tip):
            ns += 1
            seg_s[ns] = pts[a]
    seg_s[ns] = tip  # the last break is the tip exactly
    used = 0
    for k in range(ns):
        sa = seg_s[k]
        sb = seg_s[k + 1]
        ln = sb - sa
        n = int(math.ceil(ln / h_max - 1e-9))
        seg_n[k] = n if n >= 1 else 1
        if n_ref > 0:
            if ln < 1e-4 * h_max:
                seg_n[k] = 1
            elif used < n_ref:
                seg_n[k] = ref_n[used]
                used += 1
        mid = 0.5 * (sa + sb)
        dens = 0.0
        for i in range(N):
            e = beta[i] + length[i]
            if i == 0 or e >= sb - 1e-13 * (1.0 + tip):
                seg_pres[k, i] = 1
                dens += lin_density[i]
            else:
                seg_pres[k, i] = 0
            seg_u[k, i, 0] = 0.0
            seg_u[k, i, 1] = 0.0
            sig = mid - beta[i]
            for j in range(nsec[i]):
                if sec_a[i, j] <= sig < sec_b[i, j]:
                    seg_u[k, i, 0] = sec_u[i, j, 0]
                    seg_u[k, i, 1] = sec_u[i, j, 1]
        for c in range(3):
            seg_f[k, c] = f_dist[c] + dens * gravity[c]
    return ns


@njit(cache=True, inline="always")
def _rhs(y, dy, N, pres, useg, fL, kb, kt, w, kr, iK):  # type: ignore[no-untyped-def]
    """d/ds of the state (Rucker et al. 2010, eqs. 6-12, in the Bishop frame).

    ``kr = kb / kt`` per tube and ``iK = 1 / Σ kb`` over the tubes present (the
    segment's constants, hoisted out of the integration loop)."""
    mz = 0.0
    wxs = 0.0
    wys = 0.0
    for i in range(N):
        if pres[i]:
            # cos θ_i, sin θ_i are carried as states (no trigonometry in the loop)
            c = y[Y_TH + 2 * N + i]
            s = y[Y_TH + 3 * N + i]
            ux0 = useg[i, 0]
            uy0 = useg[i, 1]
            wx = c * ux0 - s * uy0
            wy = s * ux0 + c * uy0
            w[i, 0] = wx
            w[i, 1] = wy
            wxs += kb[i] * wx
            wys += kb[i] * wy
            mz += kt[i] * y[Y_TH + N + i]
    # Bending: m_b,xy = Σ EI_i (u - R(θ_i) û_i)  (Rucker 2010 eq. 10, Dupont 2010 eq. 7)
    ux = (y[Y_M] + wxs) * iK
    uy = (y[Y_M + 1] + wys) * iK
    for r in range(3):
        g0 = y[3 * r]
        g1 = y[3 * r + 1]
        g2 = y[3 * r + 2]
        dy[3 * r] = -g2 * uy
        dy[3 * r + 1] = g2 * ux
        dy[3 * r + 2] = g0 * uy - g1 * ux
    dy[Y_P] = y[2]
    dy[Y_P + 1] = y[5]
    dy[Y_P + 2] = y[8]
    # distributed dead load in the body frame: f_b = Gᵀ (R_Lᵀ f)
    fbx = y[0] * fL[0] + y[3] * fL[1] + y[6] * fL[2]
    fby = y[1] * fL[0] + y[4] * fL[1] + y[7] * fL[2]
    fbz = y[2] * fL[0] + y[5] * fL[1] + y[8] * fL[2]
    nx = y[Y_N]
    ny = y[Y_N + 1]
    nz = y[Y_N + 2]
    # n_b' = -u × n_b - f_b ;  m_b' = -u × m_b - e3 × n_b   (u_z = 0)
    dy[Y_N] = -uy * nz - fbx
    dy[Y_N + 1] = ux * nz - fby
    dy[Y_N + 2] = -(ux * ny - uy * nx) - fbz
    dy[Y_M] = -uy * mz + ny
    dy[Y_M + 1] = ux * mz - nx
    # Torsion: GJ_i u_iz' = EI_i (u_i × û_i)_z  (Rucker 2010 eq. 12; Dupont 2010 eq. 11)
    for i in range(N):
        if pres[i]:
            tau = y[Y_TH + N + i]
            dy[Y_TH + i] = tau
            dy[Y_TH + N + i] = kr[i] * (ux * w[i, 1] - uy * w[i, 0])
            dy[Y_TH + 2 * N + i] = -y[Y_TH + 3 * N + i] * tau
            dy[Y_TH + 3 * N + i] = y[Y_TH + 2 * N + i] * tau
        else:
            dy[Y_TH + i] = 0.0
            dy[Y_TH + N + i] = 0.0
            dy[Y_TH + 2 * N + i] = 0.0
            dy[Y_TH + 3 * N + i] = 0.0
    return ux, uy


@njit(cache=True, inline="always")
def _inv_bending(pres, kb, N):  # type: ignore[no-untyped-def]
    """1 / Σ kb_i over the tubes present (the summation order of the former per-step
    sum)."""
    Kb = 0.0
    for i in range(N):
        if pres[i]:
            Kb += kb[i]
    return 1.0 / Kb


@njit(cache=True)
def _store(node, k, s, y, N, ux, uy, kt, pres):  # type: ignore[no-untyped-def]
    node[k, NODE_S] = s
    for j in range(15):
        node[k, NODE_G + j] = y[j]
    node[k, NODE_M] = y[Y_M]
    node[k, NODE_M + 1] = y[Y_M + 1]
    mz = 0.0
    for i in range(N):
        if pres[i]:
            mz += kt[i] * y[Y_TH + N + i]
    node[k, NODE_M + 2] = mz
    node[k, NODE_U] = ux
    node[k, NODE_U + 1] = uy
    for j in range(2 * N):
        node[k, NODE_TH + j] = y[Y_TH + j]


@njit(cache=True)
def run_pass(x, RL0, alpha, beta, F, M, kb, kt, seg_s, seg_n, seg_pres, seg_u, seg_f, nseg,
             res, tip, store, node):  # type: ignore[no-untyped-def]
    """One tip-to-base integration for unknowns ``x``; fills ``res`` and ``tip``.

    Returns ``(n_nodes, max_rotation_per_step, status)``; with ``store`` the node records
    (tip first, base last) are written into ``node``.
    """
    N = kb.shape[0]
    ny = Y_BASE + 4 * N
    y = np.empty(ny)
    y1 = np.empty(ny)
    k1 = np.empty(ny)
    k2 = np.empty(ny)
    k3 = np.empty(ny)
    k4 = np.empty(ny)
    w = np.empty((N, 2))
    E = np.empty((3, 3))
    RL = np.empty((3, 3))
    rodrigues(x[0], x[1], x[2], E)
    for a in range(3):
        for b in range(3):
            RL[a, b] = RL0[a, 0] * E[0, b] + RL0[a, 1] * E[1, b] + RL0[a, 2] * E[2, b]
    # tip state: loads given in the base frame -> body frame of the tip backbone frame
    for j in range(ny):
        y[j] = 0.0
    y[0] = 1.0
    y[4] = 1.0
    y[8] = 1.0
    mb = np.empty(3)
    fL = np.empty(3)
    for a in range(3):
        y[Y_N + a] = RL[0, a] * F[0] + RL[1, a] * F[1] + RL[2, a] * F[2]
        mb[a] = RL[0, a] * M[0] + RL[1, a] * M[1] + RL[2, a] * M[2]
    y[Y_M] = mb[0]
    y[Y_M + 1] = mb[1]
    for i in range(N):
        y[Y_TH + i] = x[3 + i]
        y[Y_TH + N + i] = 0.0
        y[Y_TH + 2 * N + i] = math.cos(x[3 + i])
        y[Y_TH + 3 * N + i] = math.sin(x[3 + i])
    # The torsional part of the tip moment loads the innermost tube only.
    y[Y_TH + N] = mb[2] / kt[0]
    k = 0
    maxrot = 0.0
    kr = np.empty(N)
    for i in range(N):
        kr[i] = kb[i] / kt[i]
    for sg in range(nseg - 1, -1, -1):
        pres = seg_pres[sg]
        useg = seg_u[sg]
        iK = _inv_bending(pres, kb, N)
        for a in range(3):
            fL[a] = RL[0, a] * seg_f[sg, 0] + RL[1, a] * seg_f[sg, 1] + RL[2, a] * seg_f[sg, 2]
        n = seg_n[sg]
        sa = seg_s[sg]
        sb = seg_s[sg + 1]
        h = -(sb - sa) / n
        s = sb
        for st in range(n):
            ux, uy = _rhs(y, k1, N, pres, useg, fL, kb, kt, w, kr, iK)
            if store:
                _store(node, k, s, y, N, ux, uy, kt, pres)
            k += 1
            rot = abs(h) * math.sqrt(ux * ux + uy * uy)
            if rot > maxrot:
                maxrot = rot
            for j in range(ny):
                y1[j] = y[j] + 0.5 * h * k1[j]
            _rhs(y1, k2, N, pres, useg, fL, kb, kt, w, kr, iK)
            for j in range(ny):
                y1[j] = y[j] + 0.5 * h * k2[j]
            _rhs(y1, k3, N, pres, useg, fL, kb, kt, w, kr, iK)
            for j in range(ny):
                y1[j] = y[j] + h * k3[j]
            _rhs(y1, k4, N, pres, useg, fL, kb, kt, w, kr, iK)
            for j in range(ny):
                y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            s = sb + (st + 1) * h
    # base node (s = 0) with the first segment's presence
    ux, uy = _rhs(y, k1, N, seg_pres[0], seg_u[0], fL, kb, kt, w, kr,
                  _inv_bending(seg_pres[0], kb, N))
    if store:
        _store(node, k, 0.0, y, N, ux, uy, kt, seg_pres[0])
    k += 1
    # residuals: R(0) = R_L G(0) must be I; transmission θ_i(0) + β_i τ_i(0) = α_i
    R0 = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            R0[a, b] = RL[a, 0] * y[b] + RL[a, 1] * y[3 + b] + RL[a, 2] * y[6 + b]
    v = np.empty(3)
    log_so3(R0, v)
    res[0] = v[0]
    res[1] = v[1]
    res[2] = v[2]
    for i in range(N):
        res[3 + i] = y[Y_TH + i] + beta[i] * y[Y_TH + N + i] - alpha[i]
    # tip outputs: p(L) = -R_L P(0); tip frame = R_L R_z(θ_1(L))
    for a in range(3):
        tip[TIP_P + a] = -(RL[a, 0] * y[Y_P] + RL[a, 1] * y[Y_P + 1] + RL[a, 2] * y[Y_P + 2])
    c = math.cos(x[3])
    sn = math.sin(x[3])
    for a in range(3):
        tip[TIP_R + 3 * a] = RL[a, 0] * c + RL[a, 1] * sn
        tip[TIP_R + 3 * a + 1] = -RL[a, 0] * sn + RL[a, 1] * c
        tip[TIP_R + 3 * a + 2] = RL[a, 2]
    status = STATUS_CONVERGED
    for j in range(ny):
        if not math.isfinite(y[j]):
            status = STATUS_NONFINITE
    if maxrot > MAX_ROTATION_PER_STEP:
        status = STATUS_UNDER_RESOLVED
    return k, maxrot, status


@njit(cache=True, inline="always")
def _pivot(W, c):  # type: ignore[no-untyped-def]
    """Partial pivoting: the row r >= c with the largest |W[r, c]|, and that value."""
    p = c
    mx = abs(W[c, c])
    for r in range(c + 1, W.shape[0]):
        if abs(W[r, c]) > mx:
            mx = abs(W[r, c])
            p = r
    return p, mx


@njit(cache=True)
def lu_solve(A, b, out):  # type: ignore[no-untyped-def]
    """Solve A out = b by Gaussian elimination with partial pivoting; False if singular."""
    n = b.shape[0]
    W = A.copy()
    v = b.copy()
    for c in range(n):
        p, mx = _pivot(W, c)
        if mx < 1e-300:
            return False
        if p != c:
            for j in range(n):
                t = W[c, j]
                W[c, j] = W[p, j]
                W[p, j] = t
            t = v[c]
            v[c] = v[p]
            v[p] = t
        for r in range(c + 1, n):
            f = W[r, c] / W[c, c]
            for j in range(c, n):
                W[r, j] -= f * W[c, j]
            v[r] -= f * v[c]
    for r in range(n - 1, -1, -1):
        t = v[r]
        for j in range(r + 1, n):
            t -= W[r, j] * out[j]
        out[r] = t / W[r, r]
    return True


@njit(cache=True)
def det(A):  # type: ignore[no-untyped-def]
    """Determinant by elimination with partial pivoting."""
    return _det_ws(A, np.empty_like(A))


@njit(cache=True)
def _det_ws(A, W):  # type: ignore[no-untyped-def]
    """:func:`det` with a caller's workspace ``W`` (shape of ``A``; overwritten)."""
    n = A.shape[0]
    for a in range(n):
        for b in range(n):
            W[a, b] = A[a, b]
    d = 1.0
    for c in range(n):
        p, mx = _pivot(W, c)
        if mx == 0.0:
            return 0.0
        if p != c:
            for j in range(n):
                t = W[c, j]
                W[c, j] = W[p, j]
                W[p, j] = t
            d = -d
        d *= W[c, c]
        for r in range(c + 1, n):
            f = W[r, c] / W[c, c]
            for j in range(c, n):
                W[r, j] -= f * W[c, j]
    return d


@njit(cache=True)
def _norm(v):  # type: ignore[no-untyped-def]
    t = 0.0
    for j in range(v.shape[0]):
        t += v[j] * v[j]
    return math.sqrt(t)


@njit(cache=True)
def fd_jacobian(x, r, RL0, alpha, beta, F, M, kb, kt, seg_s, seg_n, seg_pres, seg_u, seg_f,
                nseg, J, eps):  # type: ignore[no-untyped-def]
    """Forward-difference ∂r/∂x into J (n+3 passes' worth: one per unknown)."""
    n = x.shape[0]
    xp = x.copy()
    rp = np.empty(n)
    tip = np.empty(TIP_WIDTH)
    dummy = np.empty((1, 1))
    for c in range(n):
        xp[c] = x[c] + eps
        run_pass(xp, RL0, alpha, beta, F, M, kb, kt, seg_s, seg_n, seg_pres, seg_u, seg_f,
                 nseg, rp, tip, False, dummy)
        for a in range(n):
            J[a, c] = (rp[a] - r[a]) / eps
        xp[c] = x[c]
    return n


@njit(cache=True)
def newton(x, RL0, alpha, beta, F, M, kb, kt, seg_s, seg_n, seg_pres, seg_u, seg_f, nseg,
           J, have_J, tol, max_iter, res, tip):  # type: ignore[no-untyped-def]
    """Solve r(x) = 0 by Newton/Broyden with backtracking; x, J, res, tip updated in place.

    Returns ``(status, iterations, passes, residual_norm)``. The Jacobian is a forward
    difference one when ``have_J`` is False or Broyden stalls, else the one passed in
    (warm start) updated by Broyden's rule after every step.
    """
    n = x.shape[0]
    dummy = np.empty((1, 1))
    passes = 1
    _, _, st = run_pass(x, RL0, alpha, beta, F, M, kb, kt, seg_s, seg_n, seg_pres, seg_u,
                        seg_f, nseg, res, tip, False, dummy)
    if st == STATUS_NONFINITE:
        return STATUS_NONFINITE, 0, passes, np.inf
    rn = _norm(res)
    fresh = False
    if not have_J:
        passes += fd_jacobian(x, res, RL0, alpha, beta, F, M, kb, kt, seg_s, seg_n, seg_pres,
                              seg_u, seg_f, nseg, J, 1e-7)
        fresh = True
    dx = np.empty(n)
    xn = np.empty(n)
    rnew = np.empty(n)
    tipn = np.empty(TIP_WIDTH)
    mrhs = np.empty(n)
    it = 0
    while rn > tol and it < max_iter:
        it += 1
        for a in range(n):
            mrhs[a] = -res[a]
        fail = 0
        if not lu_solve(J, mrhs, dx):
            fail = STATUS_SINGULAR
        else:
            # at most 1 rad per step on any unknown (keeps the tip-frame update sensible)
            big = 0.0
            for a in range(n):
                if abs(dx[a]) > big:
                    big = abs(dx[a])
            if big > 1.0:
                for a in range(n):
                    dx[a] /= big
            t = 1.0
            ok = False
            for _ls in range(6):
                for a in range(n):
                    xn[a] = x[a] + t * dx[a]
                _, _, st = run_pass(xn, RL0, alpha, beta, F, M, kb, kt, seg_s, seg_n,
                                    seg_pres, seg_u, seg_f, nseg, rnew, tipn, False, dummy)
                passes += 1
                rnn = _norm(rnew)
                if st != STATUS_NONFINITE and rnn < (1.0 - 1e-4 * t) * rn:
                    ok = True
                    break
                t *= 0.5
            if not ok:
                fail = STATUS_MAX_ITER
        if fail != 0:
            # a stale Jacobian: refresh it by differences once, else give up
            if fresh:
                return fail, it, passes, rn
            passes += fd_jacobian(x, res, RL0, alpha, beta, F, M, kb, kt, seg_s, seg_n,
                                  seg_pres, seg_u, seg_f, nseg, J, 1e-7)
            fresh = True
            continue
        # Broyden's rank-one update with the step actually taken
        ss = 0.0
        for a in range(n):
            dx[a] = xn[a] - x[a]
            ss += dx[a] * dx[a]
        if ss > 0.0:
            for a in range(n):
                jd = 0.0
                for b in range(n):
                    jd += J[a, b] * dx[b]
                cf = (rnew[a] - res[a] - jd) / ss
                for b in range(n):
                    J[a, b] += cf * dx[b]
        fresh = False
        for a in range(n):
            x[a] = xn[a]
            res[a] = rnew[a]
        for a in range(TIP_WIDTH):
            tip[a] = tipn[a]
        rn = rnn
    if rn <= tol:
        return STATUS_CONVERGED, it, passes, rn
    return STATUS_MAX_ITER, it, passes, rn


@njit(cache=True)
def rebase(x, RL0):  # type: ignore[no-untyped-def]
    """Fold ω into R_L0 (R_L0 <- R_L0 exp([ω]×), ω <- 0): keeps ω small for warm starts."""
    E = np.empty((3, 3))
    rodrigues(x[0], x[1], x[2], E)
    T = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            T[a, b] = RL0[a, 0] * E[0, b] + RL0[a, 1] * E[1, b] + RL0[a, 2] * E[2, b]
    for a in range(3):
        for b in range(3):
            RL0[a, b] = T[a, b]
    x[0] = 0.0
    x[1] = 0.0
    x[2] = 0.0


@njit(cache=True)
def tip_rotvec_delta(Rp, R, eps, out):  # type: ignore[no-untyped-def]
    """out = vee(log(Rp Rᵀ)) / eps: base-frame rotation from R to Rp (per unit eps)."""
    _rotvec_delta_ws(Rp, R, eps, out, np.empty((3, 3)))


@njit(cache=True, inline="always")
def _rotvec_delta_ws(Rp, R, eps, out, A):  # type: ignore[no-untyped-def]
    """:func:`tip_rotvec_delta` with a caller's (3, 3) workspace ``A`` (no allocation)."""
    for a in range(3):
        for b in range(3):
            A[a, b] = Rp[a, 0] * R[b, 0] + Rp[a, 1] * R[b, 1] + Rp[a, 2] * R[b, 2]
    v0, v1, v2 = _log_so3(A)
    out[0] = v0 / eps
    out[1] = v1 / eps
    out[2] = v2 / eps


@njit(cache=True)
def _frame_at(node, k, RL, out):  # type: ignore[no-untyped-def]
    """R(s_k) = R_L G(s_k) from a node record."""
    for a in range(3):
        for b in range(3):
            out[a, b] = (RL[a, 0] * node[k, NODE_G + b] + RL[a, 1] * node[k, NODE_G + 3 + b]
                         + RL[a, 2] * node[k, NODE_G + 6 + b])


@njit(cache=True)
def _rl(x, RL0, out):  # type: ignore[no-untyped-def]
    E = np.empty((3, 3))
    rodrigues(x[0], x[1], x[2], E)
    for a in range(3):
        for b in range(3):
            out[a, b] = RL0[a, 0] * E[0, b] + RL0[a, 1] * E[1, b] + RL0[a, 2] * E[2, b]


@njit(cache=True)
def _angle_sum(U, V, lam, Z1, Z2):  # type: ignore[no-untyped-def]
    """Σ arg of the eigenvalues of W = (U − iλV)⁻¹ (U + iλV) (each in (−π, π])."""
    n = U.shape[0]
    for a in range(n):
        for b in range(n):
            if not (math.isfinite(U[a, b]) and math.isfinite(V[a, b])):
                return math.nan
            Z1[a, b] = complex(U[a, b], -lam * V[a, b])
            Z2[a, b] = complex(U[a, b], lam * V[a, b])
    W = np.linalg.solve(Z1, Z2)
    ev = np.linalg.eigvals(W)
    t = 0.0
    for j in range(n):
        t += math.atan2(ev[j].imag, ev[j].real)
    return t


@njit(cache=True)
def _wrap(a):  # type: ignore[no-untyped-def]
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


@njit(cache=True)
def _det_phase2(U, V, lam, Z):  # type: ignore[no-untyped-def]
    """2 arg det(U + iλV) (mod 2π), i.e. arg det W of :func:`_angle_sum`'s W.

    ``det W = det(U + iλV) / det(U − iλV) = d / conj(d)`` for real U, V, so the sum of the
    eigenvalue arguments of W equals ``2 arg d`` modulo 2π: one complex elimination
    instead of a solve and an eigendecomposition. nan when non-finite or singular (U + iλV
    is invertible for a Lagrangian frame).
    """
    n = U.shape[0]
    for a in range(n):
        for b in range(n):
            if not (math.isfinite(U[a, b]) and math.isfinite(V[a, b])):
                return math.nan
            Z[a, b] = complex(U[a, b], lam * V[a, b])
    ph = 0.0
    for c in range(n):
        p, mx = _pivot(Z, c)
        if not mx > 0.0:
            return math.nan
        if p != c:  # a row swap flips the sign of d: 2 arg changes by 2π, nothing
            for j in range(c, n):
                t = Z[c, j]
                Z[c, j] = Z[p, j]
                Z[p, j] = t
        piv = Z[c, c]
        ph += math.atan2(piv.imag, piv.real)
        for r in range(c + 1, n):
            f = Z[r, c] / piv
            for j in range(c, n):
                Z[r, j] -= f * Z[c, j]
    return 2.0 * ph


@njit(cache=True)
def stability_dets(x, RL0, alpha, beta, F, M, kb, kt, seg_s, seg_n, seg_pres, seg_u, seg_f,
                   nseg, eps, n_trans, dets, s_out, lam):  # type: ignore[no-untyped-def]
    """Conjugate points along s from the Jacobi fields of the tip (docs/tubes.md).

    Column c of ``U(s)`` is the derivative of the state ``(rotation of R(s) in the base
    frame, θ_1(s) .. θ_N(s))`` with respect to the free tip data ``x_c`` (dead loads held
    fixed, so the natural boundary conditions at the tips stay satisfied); ``V(s)`` holds
    the conjugate variables ``(δm + ½ m × δφ, GJ_i δu_iz)`` (base frame), for which
    ``UᵀV`` is symmetric (a Lagrangian plane). A conjugate point is an s where ``U`` is
    singular; the equilibrium is stable iff there is none down to every actuator
    (Jacobi's condition; Gilbert, Hendrick & Webster 2016 for CTRs). Conjugate points are
    counted with their multiplicity as eigenvalues of the unitary
    ``W = (U − iλV)⁻¹(U + iλV)`` passing through −1 (the Maslov index), which also
    catches the double crossings of symmetric problems that a sign change of det U misses.
    The count only needs the eigenvalues at the first and last station: in between, the
    continuous change of their argument sum is tracked through ``2 arg det(U + iλV)``
    (:func:`_det_phase2`; the same < π-per-station sampling assumption as tracking the sum
    itself), and the crossings are (continuous change − change of the principal sum) / 2π.
    On [β_i, 0] the row of tube i continues as ``θ_i(0) + s τ_i(0)`` (straight tube,
    constant torque) and freezes below β_i.

    Returns ``(stations written, number of conjugate points)`` (−1: non-finite Jacobi
    fields, no verdict); ``dets`` gets det U(s).
    """
    n = x.shape[0]
    N = n - 3
    cap = dets.shape[0]
    nn = 0
    for sg in range(nseg):
        nn += seg_n[sg]
    nn += 1
    width = NODE_WIDTH_BASE + 2 * N
    base = np.empty((nn, width))
    pert = np.empty((n, nn, width))
    res = np.empty(n)
    tip = np.empty(TIP_WIDTH)
    run_pass(x, RL0, alpha, beta, F, M, kb, kt, seg_s, seg_n, seg_pres, seg_u, seg_f, nseg,
             res, tip, True, base)
    xp = x.copy()
    RLs = np.empty((n + 1, 3, 3))
    _rl(x, RL0, RLs[n])
    for c in range(n):
        xp[c] = x[c] + eps
        run_pass(xp, RL0, alpha, beta, F, M, kb, kt, seg_s, seg_n, seg_pres, seg_u, seg_f,
                 nseg, res, tip, True, pert[c])
        _rl(xp, RL0, RLs[c])
        xp[c] = x[c]
    Ux = np.empty((n, n))
    Vx = np.empty((n, n))
    Z1 = np.empty((n, n), dtype=np.complex128)
    Z2 = np.empty((n, n), dtype=np.complex128)
    R = np.empty((3, 3))
    Rp = np.empty((3, 3))
    A_ws = np.empty((3, 3))
    W_ws = np.empty((n, n))
    v = np.empty(3)
    m0 = np.empty(3)
    m1 = np.empty(3)
    m = 0
    prev = 0.0
    cont = 0.0  # continuous change of the eigenvalue argument sum since the tip
    first = 0.0
    for k in range(nn):
        _frame_at(base, k, RLs[n], R)
        for a in range(3):
            m0[a] = (R[a, 0] * base[k, NODE_M] + R[a, 1] * base[k, NODE_M + 1]
                     + R[a, 2] * base[k, NODE_M + 2])
        for c in range(n):
            _frame_at(pert[c], k, RLs[c], Rp)
            _rotvec_delta_ws(Rp, R, eps, v, A_ws)
            for a in range(3):
                m1[a] = (Rp[a, 0] * pert[c, k, NODE_M] + Rp[a, 1] * pert[c, k, NODE_M + 1]
                         + Rp[a, 2] * pert[c, k, NODE_M + 2])
            Ux[0, c] = v[0]
            Ux[1, c] = v[1]
            Ux[2, c] = v[2]
            # δm + ½ m × δφ
            Vx[0, c] = (m1[0] - m0[0]) / eps + 0.5 * (m0[1] * v[2] - m0[2] * v[1])
            Vx[1, c] = (m1[1] - m0[1]) / eps + 0.5 * (m0[2] * v[0] - m0[0] * v[2])
            Vx[2, c] = (m1[2] - m0[2]) / eps + 0.5 * (m0[0] * v[1] - m0[1] * v[0])
            for i in range(N):
                Ux[3 + i, c] = (pert[c, k, NODE_TH + i] - base[k, NODE_TH + i]) / eps
                Vx[3 + i, c] = kt[i] * (pert[c, k, NODE_TH + N + i]
                                        - base[k, NODE_TH + N + i]) / eps
        ph = _det_phase2(Ux, Vx, lam, Z1)
        if not math.isfinite(ph):
            return m, -1
        if k == 0:
            first = _angle_sum(Ux, Vx, lam, Z1, Z2)
            if not math.isfinite(first):
                return m, -1
        else:
            cont += _wrap(ph - prev)
        prev = ph
        if m < cap:
            dets[m] = _det_ws(Ux, W_ws)
            s_out[m] = base[k, NODE_S]
            m += 1
    # transmission region: rows of tube i move as θ_i(0) + s τ_i(0) down to s = β_i
    bmin = 0.0
    for i in range(N):
        if beta[i] < bmin:
            bmin = beta[i]
    if bmin < 0.0:
        k = nn - 1
        U0 = Ux.copy()  # the matrices at s = 0
        for j in range(1, n_trans + 1):
            s0 = bmin * j / n_trans
            for i in range(N):
                sc = s0 if s0 > beta[i] else beta[i]
                for c in range(n):
                    dth = (pert[c, k, NODE_TH + i] - base[k, NODE_TH + i]) / eps
                    dta = (pert[c, k, NODE_TH + N + i] - base[k, NODE_TH + N + i]) / eps
                    U0[3 + i, c] = dth + sc * dta
            ph = _det_phase2(U0, Vx, lam, Z1)
            if not math.isfinite(ph):
                return m, -1
            cont += _wrap(ph - prev)
            prev = ph
            if m < cap:
                dets[m] = _det_ws(U0, W_ws)
                s_out[m] = s0
                m += 1
        Ux[:, :] = U0
    # principal argument sum at the last station (Ux holds its matrices)
    last = _angle_sum(Ux, Vx, lam, Z1, Z2)
    if not math.isfinite(last):
        return m, -1
    crossings = int(round((cont - (last - first)) / (2.0 * math.pi)))
    return m, crossings


@njit(cache=True)
def _fd_column(rp, tp, r0, t0, R0t, de, c, Rout, Yout):  # type: ignore[no-untyped-def]
    """Column ``c`` of ``∂r`` (n rows) and ``∂y`` (6 rows: tip position, base-frame tip
    rotation vector) from a pass perturbed by ``de`` (``rp``, ``tp``) and the base pass
    (``r0``, ``t0``; ``R0t`` its tip frame): forward differences."""
    n = r0.shape[0]
    for a in range(n):
        Rout[a, c] = (rp[a] - r0[a]) / de
    for a in range(3):
        Yout[a, c] = (tp[TIP_P + a] - t0[TIP_P + a]) / de
    Rp = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            Rp[a, b] = tp[TIP_R + 3 * a + b]
    v = np.empty(3)
    tip_rotvec_delta(Rp, R0t, de, v)
    for a in range(3):
        Yout[3 + a, c] = v[a]


@njit(cache=True)
def sensitivities(x, RL0, alpha, beta, F, M, kb, kt, length, sec_a, sec_b, sec_u, nsec,
                  lin_density, f_dist, gravity, h_max, eps, bdir, with_moment, Jx, Yx, Rq,
                  Yq):  # type: ignore[no-untyped-def]
    """Forward-difference partials at a converged state for the implicit-function theorem.

    ``Jx = ∂r/∂x`` (n, n), ``Yx = ∂y/∂x`` (6, n), ``Rq = ∂r/∂q`` and ``Yq = ∂y/∂q``
    (n, Q) / (6, Q), with ``y = (tip position, tip rotation vector in the base frame)``
    and ``q = (β directions, F, M)``: the ``nb`` columns of ``bdir`` (N, nb) are
    directions in β (the identity: per tube; the robot's translation groups: per joint),
    then F (3) and, with ``with_moment``, M (3); Q = nb + 3 (+ 3). (α enters r only, as
    ``−θ`` rows: no pass.) One pass per column of ``q`` and one per tube angle; the three
    ω columns need no pass when there is no distributed load and ``x`` has ω = 0 (and
    M = 0 if the M columns are not computed). Passes on the grid of step ``h_max``.
    """
    n = x.shape[0]
    N = n - 3
    nb = bdir.shape[1]
    cap = 4 + N + 2 * int(nsec.sum())
    seg_s2 = np.empty(cap)
    seg_n2 = np.empty(cap - 1, dtype=np.int64)
    seg_p2 = np.empty((cap - 1, N), dtype=np.uint8)
    seg_u2 = np.empty((cap - 1, N, 2))
    seg_f2 = np.empty((cap - 1, 3))
    no_ref = np.zeros(1, dtype=np.int64)
    ns = build_segments(beta, length, sec_a, sec_b, sec_u, nsec, lin_density, f_dist, gravity,
                        h_max, seg_s2, seg_n2, seg_p2, seg_u2, seg_f2, no_ref, 0)
    ref_counts = seg_n2[:ns].copy()
    r0 = np.empty(n)
    t0 = np.empty(TIP_WIDTH)
    dummy = np.empty((1, 1))
    run_pass(x, RL0, alpha, beta, F, M, kb, kt, seg_s2, seg_n2, seg_p2, seg_u2, seg_f2, ns,
             r0, t0, False, dummy)
    R0t = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            R0t[a, b] = t0[TIP_R + 3 * a + b]
    rp = np.empty(n)
    tp = np.empty(TIP_WIDTH)
    xp = x.copy()
    # Without distributed loads the tip frame enters a pass only through the tip loads
    # expressed in it and through explicit factors R_L: the ω columns then follow from
    # the load columns (no pass; see the end). Requires ω = 0 (rebased x).
    shortcut = True
    for a in range(3):
        if f_dist[a] != 0.0 or gravity[a] != 0.0 or x[a] != 0.0:
            shortcut = False
        if not with_moment and M[a] != 0.0:
            shortcut = False
    for c in range(n):
        if shortcut and c < 3:
            continue
        xp[c] = x[c] + eps
        run_pass(xp, RL0, alpha, beta, F, M, kb, kt, seg_s2, seg_n2, seg_p2, seg_u2, seg_f2,
                 ns, rp, tp, False, dummy)
        xp[c] = x[c]
        _fd_column(rp, tp, r0, t0, R0t, eps, c, Jx, Yx)
    bp = beta.copy()
    Fp = F.copy()
    Mp = M.copy()
    nq = nb + 3 + (3 if with_moment else 0)
    for c in range(nq):
        if c < nb:
            # the tip of the model moves with β_1; a longer tube needs no extra care
            for i in range(N):
                bp[i] = beta[i] + eps * bdir[i, c]
            ns2 = build_segments(bp, length, sec_a, sec_b, sec_u, nsec, lin_density, f_dist,
                                 gravity, h_max, seg_s2, seg_n2, seg_p2, seg_u2, seg_f2,
                                 ref_counts, ns)
            run_pass(x, RL0, alpha, bp, Fp, Mp, kb, kt, seg_s2, seg_n2, seg_p2, seg_u2,
                     seg_f2, ns2, rp, tp, False, dummy)
            for i in range(N):
                bp[i] = beta[i]
        else:
            j = c - nb
            if j == 0:  # back to the nominal grid after the β columns
                ns = build_segments(beta, length, sec_a, sec_b, sec_u, nsec, lin_density,
                                    f_dist, gravity, h_max, seg_s2, seg_n2, seg_p2, seg_u2,
                                    seg_f2, ref_counts, ns)
            if j < 3:
                Fp[j] = F[j] + eps
            else:
                Mp[j - 3] = M[j - 3] + eps
            run_pass(x, RL0, alpha, beta, Fp, Mp, kb, kt, seg_s2, seg_n2, seg_p2, seg_u2,
                     seg_f2, ns, rp, tp, False, dummy)
            if j < 3:
                Fp[j] = F[j]
            else:
                Mp[j - 3] = M[j - 3]
        _fd_column(rp, tp, r0, t0, R0t, eps, c, Rq, Yq)
    if shortcut:
        # ω_k rotates R_L to R_L (I + [e_k]×): the same pass as the load change
        # δF = −a_k × F, δM = −a_k × M (a_k = R_L e_k), plus the explicit factors:
        # δ log(R_L G(0)) = a_k (G(0) = R_Lᵀ at the solution), δp_tip = a_k × p_tip,
        # δφ_tip = a_k.
        ak = np.empty(3)
        dF = np.empty(3)
        dM = np.empty(3)
        cr = np.empty(3)
        for k in range(3):
            _tip_axis_load(RL0, k, F, ak, dF)
            _cross(ak, M, dM)
            _cross(ak, t0[TIP_P:TIP_P + 3], cr)
            _load_change(Rq, nb, dF, dM, with_moment, Jx, k)
            _load_change(Yq, nb, dF, dM, with_moment, Yx, k)
            for a in range(3):
                Jx[a, k] += ak[a]
                Yx[a, k] += cr[a]
                Yx[3 + a, k] += ak[a]


@njit(cache=True)
def _load_change(Q, nb, dF, dM, with_moment, out, k):  # type: ignore[no-untyped-def]
    """out[:, k] = −(∂/∂F) (a_k × F) − (∂/∂M) (a_k × M): the load columns of Q (F at
    nb.., M at nb + 3..) along the load change ``(dF, dM) = (a_k × F, a_k × M)``."""
    for a in range(Q.shape[0]):
        t = 0.0
        for j in range(3):
            t -= Q[a, nb + j] * dF[j]
            if with_moment:
                t -= Q[a, nb + 3 + j] * dM[j]
        out[a, k] = t


@njit(cache=True, inline="always")
def _cross(a, b, out):  # type: ignore[no-untyped-def]
    """out = a × b (3-vectors)."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True, inline="always")
def _tip_axis_load(RL0, k, F, ak, dF):  # type: ignore[no-untyped-def]
    """``ak`` = the k-th tip-frame axis ``R_L e_k`` and ``dF = ak × F``: a rotation ``ω_k``
    of the tip frame turns the dead tip force ``F`` (base frame) by ``−ak × F``."""
    for a in range(3):
        ak[a] = RL0[a, k]
    _cross(ak, F, dF)


@njit(cache=True)
def joint_position_jacobian(Jx, Yx, Rq, Yq, nb, out):  # type: ignore[no-untyped-def]
    """Tip-position Jacobian in (α_1..α_N, the ``nb`` β directions) from the partials of
    :func:`sensitivities`, by the implicit-function theorem
    ``J = Y_θ − Y_x R_x⁻¹ R_θ`` (``R_α = [0; −I]``, ``Y_α = 0``): out (3, N + nb).
    Returns False when ``R_x`` is singular."""
    n = Jx.shape[0]
    N = n - 3
    col = np.empty(n)
    z = np.empty(n)
    for c in range(N + nb):
        for a in range(n):
            col[a] = 0.0
        if c < N:
            col[3 + c] = -1.0
        else:
            for a in range(n):
                col[a] = Rq[a, c - N]
        if not lu_solve(Jx, col, z):
            return False
        for a in range(3):
            t = Yq[a, c - N] if c >= N else 0.0
            for b in range(n):
                t -= Yx[a, b] * z[b]
            out[a, c] = t
    return True


@njit(cache=True)
def position_force_compliance(Jx, Yx, Rq, Yq, nb, out):  # type: ignore[no-untyped-def]
    """``∂p_tip/∂F = Y_F − Y_x R_x⁻¹ R_F`` (3, 3) from the partials of
    :func:`sensitivities` (F columns at ``nb``..``nb + 2``): out (3, 3). Returns False
    when ``R_x`` is singular."""
    n = Jx.shape[0]
    col = np.empty(n)
    z = np.empty(n)
    for c in range(3):
        for a in range(n):
            col[a] = Rq[a, nb + c]
        if not lu_solve(Jx, col, z):
            return False
        for a in range(3):
            t = Yq[a, nb + c]
            for b in range(n):
                t -= Yx[a, b] * z[b]
            out[a, c] = t
    return True


@njit(cache=True)
def joints_ok(beta, length, group, tol):  # type: ignore[no-untyped-def]
    """True when β satisfies the joint limits (see ``TubeRobot.check_joints``)."""
    N = beta.shape[0]
    for i in range(N):
        if not math.isfinite(beta[i]) or beta[i] > tol or beta[i] + length[i] < -tol:
            return False
    if beta[0] + length[0] <= tol:
        return False
    for i in range(1, N):
        if beta[i - 1] > beta[i] + tol:
            return False
        if beta[i - 1] + length[i - 1] < beta[i] + length[i] - tol:
            return False
    for i in range(N):
        for j in range(i + 1, N):
            if group[i] == group[j] and abs(beta[i] - beta[j]) > tol:
                return False
    return True


@njit(cache=True)
def _omega_columns(x, RL0, J, F, M, f_dist, gravity, Rq, fc):  # type: ignore[no-untyped-def]
    """Set the three ω columns of the Newton matrix ``J`` to ``∂r/∂ω`` at the tip force
    ``F`` without a pass (the shortcut of :func:`sensitivities`: ω rotates the tip frame,
    i.e. the tip load, plus the explicit factor), from the force partials
    ``Rq[:, fc:fc + 3] = ∂r/∂F``; exact at ``F = 0``, else to first order in the change of
    state since ``Rq`` was computed. Only with ω = 0, no distributed load, ``M = 0`` and
    (for ``F != 0``) nonzero force partials; otherwise ``J`` is left alone. The ω columns
    depend strongly on ``F`` (a few mN change them by ~1 %: the lever of the tip load),
    which a Broyden-updated matrix follows slowly."""
    n = x.shape[0]
    fz = True
    for a in range(3):
        if x[a] != 0.0 or f_dist[a] != 0.0 or gravity[a] != 0.0 or M[a] != 0.0:
            return
        if F[a] != 0.0:
            fz = False
    if not fz:
        have = False
        for a in range(n):
            for j in range(3):
                if Rq[a, fc + j] != 0.0:
                    have = True
        if not have:
            return
    ak = np.empty(3)
    dF = np.empty(3)
    for k in range(3):
        _tip_axis_load(RL0, k, F, ak, dF)
        for a in range(n):
            t = 0.0
            if not fz:
                for j in range(3):
                    t -= Rq[a, fc + j] * dF[j]
            J[a, k] = t
        for a in range(3):
            J[a, k] += ak[a]


@njit(cache=True)
def loop_step(x, RL0, J, have_J, alpha, beta, F, M, kb, kt, length, sec_a, sec_b, sec_u, nsec,
              lin_density, f_dist, gravity, h_max, seg_s, seg_n, seg_pres, seg_u, seg_f,
              no_ref, tol, max_iter, res, tip, alpha_prev, Rq, q, q_prev, x_ref, dq,
              hist):  # type: ignore[no-untyped-def]
    """One warm-started control-loop solve in a single compiled call.

    ``dq = q − q_prev`` when ``x`` is the state the last call left (``x == x_ref``), else
    zero (a state written from outside: predict from α only, no second-order term); on
    success ``q_prev <- q`` and ``x_ref <- x``.

    Builds the grid, predicts the change of the unknowns due to the change of the actuator
    angles (the residual depends on α only through ``−α`` in the transmission rows, so
    ``δx = J⁻¹ [0; δα]`` costs no pass) and of further inputs ``q`` with known partials
    ``Rq = ∂r/∂q`` (n, m) and change ``dq`` (m,) (``δx = −J⁻¹ Rq dq``; zero partials: no
    prediction), runs :func:`newton` from ``(x, R_L0, J)`` and, on success, folds ω into
    ``R_L0`` and stores α in ``alpha_prev``. Returns
    ``(status, iterations, passes, n_segments)``; ``tip`` holds the tip of the solution.

    ``hist`` (n + N + m + 1) carries the last call's error of the linear prediction
    ``e = x_converged − x_linear`` (second order in the input change), that change
    ``du = (δα, dq)`` and a valid flag (last entry, 0: none). Inputs that keep moving
    along ``du`` repeat that error: ``s² e`` with ``s = du·du_prev / |du_prev|²``
    (clipped to [0, 1.5]) is added to the prediction (a second-order extrapolation). Only
    Newton's start changes; the solution is converged to ``tol`` either way.
    """
    n = x.shape[0]
    N = n - 3
    m = dq.shape[0]
    same = True
    for a in range(n):
        if x[a] != x_ref[a]:
            same = False
    for j in range(m):
        dq[j] = q[j] - q_prev[j] if same else 0.0
    if not same:
        hist[n + N + m] = 0.0
    if have_J and m >= 3:
        _omega_columns(x, RL0, J, F, M, f_dist, gravity, Rq, m - 3)
    rhs = np.zeros(n)
    du = np.empty(N + m)
    moved = False
    for i in range(N):
        rhs[3 + i] = alpha[i] - alpha_prev[i]
        du[i] = rhs[3 + i]
        if rhs[3 + i] != 0.0:
            moved = True
    for j in range(m):
        du[N + j] = dq[j]
        if dq[j] != 0.0:
            moved = True
            for a in range(n):
                rhs[a] -= Rq[a, j] * dq[j]
    x_lin = x.copy()
    predicted = False
    if moved:
        dx = np.empty(n)
        if lu_solve(J, rhs, dx):
            big = 0.0
            for a in range(n):
                if abs(dx[a]) > big:
                    big = abs(dx[a])
            if big < 0.5:  # only small, trustworthy predictions
                predicted = True
                for a in range(n):
                    x[a] += dx[a]
                    x_lin[a] = x[a]
                if hist[n + N + m] != 0.0:
                    uu = 0.0
                    up = 0.0
                    for j in range(N + m):
                        uu += du[j] * hist[n + j]
                        up += hist[n + j] * hist[n + j]
                    sc = min(max(uu / up, 0.0), 1.5) if up > 0.0 else 0.0
                    for a in range(n):
                        x[a] += sc * sc * hist[a]
    ns = build_segments(beta, length, sec_a, sec_b, sec_u, nsec, lin_density, f_dist, gravity,
                        h_max, seg_s, seg_n, seg_pres, seg_u, seg_f, no_ref, 0)
    st, it, passes, rn = newton(x, RL0, alpha, beta, F, M, kb, kt, seg_s, seg_n, seg_pres,
                                seg_u, seg_f, ns, J, have_J, tol, max_iter, res, tip)
    hist[n + N + m] = 0.0
    if st == STATUS_CONVERGED:
        if predicted:
            for a in range(n):
                hist[a] = x[a] - x_lin[a]
            for j in range(N + m):
                hist[n + j] = du[j]
            hist[n + N + m] = 1.0
        rebase(x, RL0)
        for i in range(N):
            alpha_prev[i] = alpha[i]
        for j in range(m):
            q_prev[j] = q[j]
        for a in range(n):
            x_ref[a] = x[a]
    return st, it, passes, ns


@njit(cache=True)
def loop_inputs(a, b, F, length, group, g0, tol, alpha, beta, Fout, q):  # type: ignore[no-untyped-def]
    """Fast path of the loop solver's input checks: True when α and F are finite and β
    satisfies the joint limits (:func:`joints_ok`); then copies them into ``alpha``,
    ``beta``, ``Fout`` and ``q = (β[g0], F)``. False: nothing is written."""
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    for i in range(3):
        if not math.isfinite(F[i]):
            return False
    if not joints_ok(b, length, group, tol):
        return False
    for i in range(a.shape[0]):
        alpha[i] = a[i]
        beta[i] = b[i]
    G = g0.shape[0]
    for k in range(G):
        q[k] = b[g0[k]]
    for i in range(3):
        Fout[i] = F[i]
        q[G + i] = F[i]
    return True
