"""Compiled per-tick kernels of the spatial controllers (numba; SI units throughout).

* :func:`eq19` / :func:`eq19_backward`: the master force of eq. (19),
  ``fs = −Kc1 (p − q) − Kc2 (ṗ − q̇)``, written once (every controller, compiled or not,
  calls these);
* the tube-pair controllers (:mod:`~flexteleop.spatial.controllers.position_exchange`,
  :mod:`~flexteleop.spatial.controllers.conventional`): model load and tip of the rod
  model of the measured shape, the closed-form joint target, the conventional law,
  the curvature interpolation onto the model grid;
* the N-tube controllers: the master force with the clipped model load
  (:func:`master_force_kernel`) and the limited DLS step (:func:`ik_step_kernel`;
  Wampler 1986 / Nakamura & Hanafusa 1986; the null-space secondary step, Liégeois
  1977; the step cap; the joint projection of
  :func:`flexteleop.mechanics.tubes.model.project_joints`), without NumPy temporaries (the
  Python version cost ~35 µs a tick, this one a few µs;
  ``tests/ctr5/test_ctr5_tick_kernel.py`` checks it against a NumPy transcription).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flexteleop.mechanics.tubes.model import ik_nearest_core
from flexteleop.mechanics.tubes.pair import tip_jacobian_core, tip_position_core

__all__ = ["conventional_law", "eq19", "eq19_backward", "ik_step_kernel", "interp_scale",
           "joint_target", "master_force_kernel", "model_load", "model_tip", "same_layout"]


@njit(cache=True)
def eq19(kc1, kc2, p, q, p_dot, q_dot, out):  # type: ignore[no-untyped-def]
    """``out = −Kc1 (p − q) − Kc2 (ṗ − q̇)``, eq. (19), N: gains (3,) N/m and N·s/m,
    positions (3,) m, velocities (3,) m/s."""
    for i in range(3):
        out[i] = -kc1[i] * (p[i] - q[i]) - kc2[i] * (p_dot[i] - q_dot[i])


@njit(cache=True)
def eq19_backward(kc1, kc2, h, p, p_prev, q, q_prev, out):  # type: ignore[no-untyped-def]
    """:func:`eq19` with backward-difference velocities ``ṗ = (p − p_prev)/h``,
    ``q̇ = (q − q_prev)/h`` (h in s)."""
    p_dot = np.empty(3)
    q_dot = np.empty(3)
    for i in range(3):
        p_dot[i] = (p[i] - p_prev[i]) / h
        q_dot[i] = (q[i] - q_prev[i]) / h
    eq19(kc1, kc2, p, q, p_dot, q_dot, out)


@njit(cache=True)
def rotation_error(R):  # pragma: no cover - compiled
    """max |RᵀR − I| of a 3×3 matrix, or inf if det R <= 0."""
    err = 0.0
    for i in range(3):
        for j in range(3):
            v = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
            if i == j:
                v -= 1.0
            err = max(err, abs(v))
    det = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
           - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
           + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
    return err if det > 0.0 else math.inf


@njit(cache=True)
def model_load(fs, positions, rotations, limit, factor, out_f, out_rot0):  # pragma: no cover
    """Tip load of the rod model: ``−fs`` (N), clipped, in the measured base frame.

    ``rotations`` (m, 3, 3) measured frames, or (0, 3, 3) for none. The tip tangent is
    the last frame's e3 (else the last chord of ``positions``). A compressive component
    along it above ``limit`` (N) scales the load down, and so does a magnitude above
    ``factor · limit``. ``out_rot0`` receives the base frame R0 (``rotations[0]``, or
    the identity) and ``out_f`` the load in it, ``R0ᵀ f``.

    Returns bit 0: the load was clipped; bit 1: ``rotations[0]`` is not a rotation to
    1e-12 (then the caller replaces R0 by its nearest rotation and ``out_f`` by R0ᵀ f,
    with f = ``out_f`` as written here in the base frame).
    """
    f0, f1, f2 = -fs[0], -fs[1], -fs[2]
    has_rot = rotations.shape[0] > 0
    if has_rot:
        m = rotations.shape[0] - 1
        t0, t1, t2 = rotations[m, 0, 2], rotations[m, 1, 2], rotations[m, 2, 2]
    else:
        m = positions.shape[0] - 1
        t0 = positions[m, 0] - positions[m - 1, 0]
        t1 = positions[m, 1] - positions[m - 1, 1]
        t2 = positions[m, 2] - positions[m - 1, 2]
    nrm = max(math.sqrt(t0 * t0 + t1 * t1 + t2 * t2), 1e-300)
    t0, t1, t2 = t0 / nrm, t1 / nrm, t2 / nrm
    # Only a compressive load along the tip tangent can buckle the model.
    compressive = -(f0 * t0 + f1 * t1 + f2 * t2)
    code = 0
    if compressive > limit:
        c = limit / compressive
        f0, f1, f2 = f0 * c, f1 * c, f2 * c
        code = 1
    # Any load far above the Euler load deforms the model beyond its grid: cap |f|.
    norm = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
    if norm > factor * limit:
        c = factor * limit / norm
        f0, f1, f2 = f0 * c, f1 * c, f2 * c
        code = 1
    for r in range(3):
        for c in range(3):
            out_rot0[r, c] = rotations[0, r, c] if has_rot else (1.0 if r == c else 0.0)
    if has_rot and not rotation_error(out_rot0) <= 1e-12:
        out_f[0], out_f[1], out_f[2] = f0, f1, f2
        return code | 2
    for r in range(3):
        out_f[r] = out_rot0[0, r] * f0 + out_rot0[1, r] * f1 + out_rot0[2, r] * f2
    return code


@njit(cache=True)
def model_tip(tip1, tip0, bias, rot0, origin, out):  # pragma: no cover - compiled
    """``out = origin + rot0 (tip1 − tip0)`` (``bias``) or ``origin + rot0 tip1``, m.

    Returns False if the result is not finite.
    """
    d0, d1, d2 = tip1[0], tip1[1], tip1[2]
    if bias:
        d0, d1, d2 = d0 - tip0[0], d1 - tip0[1], d2 - tip0[2]
    ok = True
    for r in range(3):
        out[r] = origin[r] + (rot0[r, 0] * d0 + rot0[r, 1] * d1 + rot0[r, 2] * d2)
        ok = ok and abs(out[r]) < math.inf
    return ok


@njit(cache=True)
def joint_target(P, qd, theta, theta_d_prev, h, out_theta_d, out_theta_dot_d):  # pragma: no cover
    """θd = closed-form IK of ``qd`` (branch nearest the measured ``theta``) and its
    backward difference ``(θd − θd_prev)/h``. Returns False if ``qd`` is unreachable."""
    status, t1, t2, ext = ik_nearest_core(P, qd, theta)
    if status != 0:
        return False
    out_theta_d[0], out_theta_d[1], out_theta_d[2] = t1, t2, ext
    for i in range(3):
        out_theta_dot_d[i] = (out_theta_d[i] - theta_d_prev[i]) / h
    return True


@njit(cache=True)
def conventional_law(P, theta, p, p_prev, fk_prev, static, h, kc1, kc2, kc4,
                      fk, fm, ks, ds):  # pragma: no cover - compiled
    """The conventional controller's coupling at the measured joints ``theta``.

    ``fk = FK(θ)`` (eq. (13)), ``J`` its analytic Jacobian, ``Ks = Jᵀ Kc1 J``,
    ``Ds = Jᵀ Kc2 J + Kc4`` and ``fm = −Kc1 (p − fk) − Kc2 (ṗ − d/dt fk)`` with backward
    differences over ``h`` from ``p_prev``, ``fk_prev`` (zero velocities if ``static``).
    """
    x, y, z = tip_position_core(P, theta[0], theta[1], theta[2])
    fk[0], fk[1], fk[2] = x, y, z
    jac = np.empty((3, 3))
    tip_jacobian_core(P, theta[0], theta[1], theta[2], jac)
    for i in range(3):
        for j in range(3):
            a = 0.0
            b = 0.0
            for k in range(3):
                a += jac[k, i] * kc1[k] * jac[k, j]
                b += jac[k, i] * kc2[k] * jac[k, j]
            ks[i, j] = a
            ds[i, j] = b + (kc4[i] if i == j else 0.0)
    if static:  # zero velocities: (p − p)/h = 0 exactly
        eq19_backward(kc1, kc2, h, p, p, fk, fk, fm)
    else:
        eq19_backward(kc1, kc2, h, p, p_prev, fk, fk_prev, fm)


@njit(cache=True)
def interp_scale(A, u, length, out):  # pragma: no cover - compiled
    """``out = (A u) / length``: (n, m) @ (m, 3), the estimate onto the model grid, 1/m."""
    for j in range(A.shape[0]):
        a0 = a1 = a2 = 0.0
        for i in range(A.shape[1]):
            c = A[j, i]
            if c != 0.0:
                a0 += c * u[i, 0]
                a1 += c * u[i, 1]
                a2 += c * u[i, 2]
        out[j, 0] = a0 / length
        out[j, 1] = a1 / length
        out[j, 2] = a2 / length


@njit(cache=True)
def same_layout(s, sigma, length, tol):  # pragma: no cover - compiled
    """True if the stations ``s`` (m) sit at ``sigma`` (fractions of ``length``) within tol."""
    if s.shape[0] != sigma.shape[0]:
        return False
    for i in range(s.shape[0]):
        if abs((s[i] - s[0]) / length - sigma[i]) > tol:
            return False
    return True


@njit(cache=True)
def ik_step_kernel(theta, q, qd, jac, w, lam, k2, lo, hi, band, margin, margin_safe,
                   max_step, sat_tol, n_tubes, tube_group, group_first, length, proj_margin,
                   theta_d, q_pred):  # type: ignore[no-untyped-def]
    """One limited DLS step; writes ``theta_d`` (J,) and ``q_pred`` (3,); returns saturated.

    ``Δθ = W Jwᵀ (Jw Jwᵀ + λ² I)⁻¹ e − k₂ (I − J⁺ J) ∇H``, ``Jw = J W``, ``e = qd − q``;
    capped to ``max_step`` (weighted max norm); projected into the joint limits
    (``project_joints``: per-tube β from the groups, ``β_i <= 0``, innermost
    ``β_1 + L_1 >= proj_margin``, ``β_{i-1} <= β_i <= β_{i-1} + L_{i-1} − L_i``,
    ``β_i >= −L_i``; each group takes its first tube's value); ``q_pred = q + J (θd − θ)``;
    saturated when ``|qd − q_pred| > sat_tol + 1e-3 |e|``. ``H``: the translation-limit
    band (weight 1e-2) and, when ``margin`` is finite and below ``margin_safe``,
    ``Σ w (1 + cos(α_i − α_{i+1}))`` with ``w = (margin_safe − max(margin, 0))/margin_safe``.
    Units: rad and m (joints), m (tips), ``jac`` (3, J) m/rad and m/m.
    """
    J = theta.shape[0]
    n = n_tubes
    e0 = qd[0] - q[0]
    e1 = qd[1] - q[1]
    e2 = qd[2] - q[2]
    # A = Jw Jwᵀ + λ² I (3 x 3, symmetric), inverted by its adjugate
    a = np.zeros((3, 3))
    for r in range(3):
        for c in range(r, 3):
            t = 0.0
            for k in range(J):
                t += jac[r, k] * jac[c, k] * w[k] * w[k]
            a[r, c] = t
            a[c, r] = t
    for r in range(3):
        a[r, r] += lam * lam
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    inv = np.empty((3, 3))
    inv[0, 0] = c00 / det
    inv[1, 0] = c01 / det
    inv[2, 0] = c02 / det
    inv[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) / det
    inv[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) / det
    inv[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) / det
    inv[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) / det
    inv[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) / det
    inv[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) / det
    # pinv = W Jwᵀ inv (J, 3)
    pinv = np.empty((J, 3))
    for k in range(J):
        ww = w[k] * w[k]
        for c in range(3):
            pinv[k, c] = ww * (jac[0, k] * inv[0, c] + jac[1, k] * inv[1, c]
                               + jac[2, k] * inv[2, c])
    dq = np.empty(J)
    for k in range(J):
        dq[k] = pinv[k, 0] * e0 + pinv[k, 1] * e1 + pinv[k, 2] * e2
    if k2 > 0.0:
        g = np.zeros(J)
        for k in range(J - n):
            j = n + k
            d = theta[j] - lo[j]
            if d < band:
                g[j] -= 2.0 * (band - d) / (band * band) * 1e-2
            d = hi[j] - theta[j]
            if d < band:
                g[j] += 2.0 * (band - d) / (band * band) * 1e-2
        if math.isfinite(margin) and margin < margin_safe:
            wm = (margin_safe - max(margin, 0.0)) / margin_safe
            for i in range(n - 1):
                d = math.sin(theta[i] - theta[i + 1])
                g[i] -= wm * d
                g[i + 1] += wm * d
        jg0 = 0.0
        jg1 = 0.0
        jg2 = 0.0
        for k in range(J):
            jg0 += jac[0, k] * g[k]
            jg1 += jac[1, k] * g[k]
            jg2 += jac[2, k] * g[k]
        for k in range(J):
            dq[k] -= k2 * (g[k] - (pinv[k, 0] * jg0 + pinv[k, 1] * jg1 + pinv[k, 2] * jg2))
    step = 0.0
    for k in range(J):
        s = abs(dq[k] / w[k])
        if s > step:
            step = s
    if step > max_step:
        f = max_step / step
        for k in range(J):
            dq[k] *= f
    for k in range(J):
        theta_d[k] = theta[k] + dq[k]
    # project_joints (flexteleop.ctr5.plant)
    beta = np.empty(n)
    for i in range(n):
        beta[i] = min(theta_d[tube_group[i]], 0.0)
    beta[0] = max(beta[0], -length[0] + proj_margin)
    for i in range(1, n):
        beta[i] = max(beta[i], beta[i - 1])
        beta[i] = min(beta[i], beta[i - 1] + length[i - 1] - length[i], 0.0)
        beta[i] = max(beta[i], -length[i])
    for k in range(group_first.shape[0]):
        theta_d[n + k] = beta[group_first[k]]
    ee = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    miss2 = 0.0
    for r in range(3):
        t = q[r]
        for k in range(J):
            t += jac[r, k] * (theta_d[k] - theta[k])
        q_pred[r] = t
        m = qd[r] - t
        miss2 += m * m
    return math.sqrt(miss2) > sat_tol + 1e-3 * ee


@njit(cache=True)
def master_force_kernel(p, q, p_prev, q_prev, h, kc1, kc2, sign, fmax, fs, f_model
                        ):  # type: ignore[no-untyped-def]
    """Eq. (19) ``fs = −Kc1 (p − q) − Kc2 (ṗ − q̇)`` with backward differences over ``h``
    (s) into ``fs`` (3,), N; the model load ``sign · fs`` scaled down to at most ``fmax``
    (N) into ``f_model``; ``p_prev``, ``q_prev`` (m) take ``p``, ``q``. Returns True when
    the model load was scaled down."""
    eq19_backward(kc1, kc2, h, p, p_prev, q, q_prev, fs)
    nf2 = 0.0
    for k in range(3):
        v = fs[k]
        f_model[k] = sign * v
        nf2 += v * v
        p_prev[k] = p[k]
        q_prev[k] = q[k]
    nf = math.sqrt(nf2)
    if nf > fmax:
        for k in range(3):
            f_model[k] = f_model[k] * (fmax / nf)
        return True
    return False
