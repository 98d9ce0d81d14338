"""Independent slow reference for the N-tube torsional model (tests only).

Shooting from the base with scipy: ``solve_ivp`` (DOP853, adaptive, rtol 1e-12) in
**base-frame** variables ``(p, R, n, m, θ_i, u_iz)`` integrated **base to tip**, with
``optimize.root`` on the base unknowns ``(n(0), m_xy(0), u_iz(0))`` (the textbook
formulation of Rucker, Jones & Webster 2010, Sec. III, with the Bishop frame as the
backbone frame). It shares no code with ``flexteleop.mechanics.tubes.torsional``: the
library integrates body-frame loads from the tip with fixed-step RK4 and Newton on the
tip frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import root


@dataclass
class RefTube:
    EI: float
    GJ: float
    length: float
    # sections as (start, end, ux, uy) in tube-local arc length from the actuator
    sections: list[tuple[float, float, float, float]]
    lin_density: float = 0.0

    def uhat(self, sigma: float) -> tuple[float, float]:
        for a, b, ux, uy in self.sections:
            if a <= sigma < b:
                return ux, uy
        return 0.0, 0.0


def ref_tubes_from_robot(robot) -> list[RefTube]:  # type: ignore[no-untyped-def]
    """Translate a TubeRobot into plain reference tubes (geometry recomputed here)."""
    out = []
    for t in robot.tubes:
        I4 = np.pi * (t.outer_radius_m**4 - t.inner_radius_m**4) / 4.0
        G = t.youngs_modulus_Pa / (2 * (1 + t.poisson_ratio)) if t.shear_modulus_Pa is None \
            else t.shear_modulus_Pa
        end = t.length_m
        secs = []
        for sec in reversed(t.sections):
            secs.append((end - sec.length_m, end, *sec.precurvature_per_m))
            end -= sec.length_m
        rho_a = t.density_kg_m3 * np.pi * (t.outer_radius_m**2 - t.inner_radius_m**2)
        out.append(RefTube(t.youngs_modulus_Pa * I4, G * 2 * I4, t.length_m, secs, rho_a))
    return out


def _hat(u):  # type: ignore[no-untyped-def]
    return np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])


def solve_reference(tubes, alpha, beta, F, M, f_dist=(0, 0, 0), gravity=(0, 0, 0),
                    guess=None, rtol=1e-12):  # type: ignore[no-untyped-def]
    """Return (tip position (3,), tip rotation (3,3), base unknowns) of the reference."""
    N = len(tubes)
    alpha = np.asarray(alpha, float)
    beta = np.asarray(beta, float)
    F = np.asarray(F, float)
    M = np.asarray(M, float)
    f_dist = np.asarray(f_dist, float)
    gravity = np.asarray(gravity, float)
    ends = np.array([beta[i] + tubes[i].length for i in range(N)])
    L = ends[0]
    brk = {0.0, L}
    for i in range(N):
        if 0 < ends[i] < L:
            brk.add(float(ends[i]))
        for a, b, _, _ in tubes[i].sections:
            for v in (a, b):
                s = beta[i] + v
                if 0 < s < L:
                    brk.add(float(s))
    raw = sorted(brk)
    brk = [raw[0]]
    for v in raw[1:]:
        if v - brk[-1] > 1e-12:
            brk.append(v)
    brk[-1] = L
    ends = np.where(np.abs(ends - L) < 1e-12, L, ends)
    for i in range(N):  # snap ends onto the merged breakpoints
        j = int(np.argmin(np.abs(np.array(brk) - ends[i])))
        if abs(brk[j] - ends[i]) < 1e-12:
            ends[i] = brk[j]

    def rhs(s, y, present, uh):  # type: ignore[no-untyped-def]
        R = y[3:12].reshape(3, 3)
        n = y[12:15]
        m = y[15:18]
        th = y[18:18 + N]
        tau = y[18 + N:]
        mb = R.T @ m
        K = 0.0
        wsum = np.zeros(2)
        ws = np.zeros((N, 2))
        for i in range(N):
            if present[i]:
                c, sn = np.cos(th[i]), np.sin(th[i])
                ws[i] = [c * uh[i][0] - sn * uh[i][1], sn * uh[i][0] + c * uh[i][1]]
                K += tubes[i].EI
                wsum += tubes[i].EI * ws[i]
        u = np.array([(mb[0] + wsum[0]) / K, (mb[1] + wsum[1]) / K, 0.0])
        dens = sum(tubes[i].lin_density for i in range(N) if present[i])
        f = f_dist + dens * gravity
        dp = R[:, 2]
        dR = R @ _hat(u)
        dn = -f
        dm = -np.cross(dp, n)
        dth = np.where(present, tau, 0.0)
        dtau = np.zeros(N)
        for i in range(N):
            if present[i]:
                dtau[i] = tubes[i].EI / tubes[i].GJ * (u[0] * ws[i][1] - u[1] * ws[i][0])
        return np.concatenate([dp, dR.ravel(), dn, dm, dth, dtau])

    def shoot(z):  # type: ignore[no-untyped-def]
        n0 = z[0:3]
        tau0 = z[5:5 + N]
        m0 = np.array([z[3], z[4], sum(tubes[i].GJ * tau0[i] for i in range(N))])
        th0 = alpha - beta * tau0
        y = np.concatenate([np.zeros(3), np.eye(3).ravel(), n0, m0, th0, tau0])
        resid_end = []
        for a, b in zip(brk[:-1], brk[1:], strict=True):
            mid = 0.5 * (a + b)
            present = np.array([ends[i] >= b or i == 0 for i in range(N)])
            uh = [tubes[i].uhat(mid - beta[i]) for i in range(N)]
            sol = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=rtol, atol=1e-15,
                            args=(present, uh))
            y = sol.y[:, -1]
            for i in range(1, N):
                if ends[i] == b:
                    resid_end.append(y[18 + N + i])
        r = np.concatenate([(y[12:15] - F), (y[15:18] - M), np.array(resid_end)])
        return r, y

    z0 = np.zeros(5 + N) if guess is None else np.asarray(guess, float)
    scale = np.ones(5 + N)
    sol = root(lambda z: shoot(z)[0] * scale, z0, method="hybr", options={"xtol": 1e-14})
    r, y = shoot(sol.x)
    if np.max(np.abs(r)) > 1e-9:
        raise RuntimeError(f"reference did not converge: {np.max(np.abs(r))}")
    R = y[3:12].reshape(3, 3)
    c, sn = np.cos(y[18]), np.sin(y[18])
    Rtip = R @ np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]])
    return y[0:3], Rtip, sol.x


def guess_from_solution(sol) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Base unknowns (n(0), m_xy(0), u_iz(0)) read off a library solution."""
    n0 = sol.internal_force[0]
    m0 = sol.internal_moment[0]
    return np.concatenate([n0, m0[:2], sol.tube_torsions[0]])
