"""Independent reference for the 1-DOF teleoperator, written from the paper alone.

It imports nothing from flexteleop: the plant (eqs. (1)-(2)), the position-exchange
controller (eqs. (3)-(5), with eq. (4) re-derived under the sign convention of
docs/conventions.md: ``qd1 = q2 − fm/kl``), the conventional controller (paper ref. [8],
reading note 5) and the contact laws are typed here again from the paper's Sec. II and
docs/controllers-1dof.md, with their own right-hand side, their own state order and plain
numbers for the parameters. ``scipy.integrate.solve_ivp`` integrates it, piecewise
between the operator force's corners and the contact switches (located as events), so
that no step straddles a kink.

A changed coefficient in the code under test (``onedof/plant.py``, the controllers)
therefore changes only one side of a comparison with this module.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq

__all__ = ["PAPER_SEC_III", "Contact", "closed_loop_rhs", "digital_spectral_radius",
           "digital_stability_threshold_hz", "linear_model", "llewellyn_eta",
           "simulate_digital_reference", "simulate_reference", "transmitted_ratio"]

#: The paper's Sec. III values, typed from the paper (gain units read by dimension,
#: reading note 2): kg, N·s/m, N/m.
PAPER_SEC_III: dict[str, float] = {
    "m": 0.5, "c": 3.0,                                        # master, eq. (2)
    "m1": 1.0, "c1": 3.0, "m2": 0.1, "c2": 0.0, "kl": 200.0,   # slave, eq. (1)
    "kc1": 5000.0, "kc2": 5000.0, "kc3": 300.0, "kc4": 300.0,  # gains, eqs. (3), (5)
}

# This module's own state order (the paper's reading order, unlike the code's):
# [p, ṗ, q1, q̇1, q2, q̇2] (+ zf, the filter state of ḟm, N, when filtered).
_P, _V, _Q1, _V1, _Q2, _V2, _ZF = range(7)


@dataclass(frozen=True)
class Contact:
    """The force the environment applies to the tip, fe (N), positive into it.

    ``fe = −ke (q2 − surface) − be q̇2``; ``unilateral``: only while ``q2 > surface``
    and only pushing, ``fe = min(0, −ke δ − be q̇2)`` (a tissue in front of the tip).
    ke in N/m, be in N·s/m, surface in m.
    """

    ke: float
    be: float = 0.0
    surface: float = 0.0
    unilateral: bool = False

    def push(self, q2: float, v2: float) -> float:
        """``ke δ + be q̇2``, N: minus the force of the bilateral law."""
        return self.ke * (q2 - self.surface) + self.be * v2

    def in_contact(self, q2: float, v2: float) -> bool:
        return (not self.unilateral) or (q2 > self.surface and self.push(q2, v2) > 0.0)


def closed_loop_rhs(k: dict[str, float], contact: Contact, fh: Callable[[float], float],
                    controller: str, tau_d_s: float | None, *, ff: float | None = None,
                    fe_extra: Callable[[float], float] | None = None):  # type: ignore[no-untyped-def]
    """``rhs(t, y, touching) -> ẏ`` and ``forces(t, y, touching) -> (fm, fs, fe)``.

    ``touching`` fixes the contact mode of a segment, so each segment is smooth.
    ``tau_d_s`` None: the exact ḟm (accelerations measured); else the filtered
    derivative ``s/(τ s + 1)`` of fm. ``ff``: a feed-forward ``−ff·fm`` added to the
    proposed slave law (default 1 for "feedforward", 0 for "proposed").
    ``fe_extra(t)``: a force on the tip (N) added to the contact's, a port input.
    """
    m, c, m1, c1, m2, c2, kl = (k[n] for n in ("m", "c", "m1", "c1", "m2", "c2", "kl"))
    kc1, kc2, kc3, kc4 = (k[n] for n in ("kc1", "kc2", "kc3", "kc4"))
    if controller not in ("proposed", "feedforward", "conventional"):
        raise ValueError(controller)
    ff_gain = (1.0 if controller == "feedforward" else 0.0) if ff is None else ff

    def evaluate(t: float, y: np.ndarray, touching: bool):  # type: ignore[no-untyped-def]
        p, v, q1, v1, q2, v2 = y[:6]
        f_h = float(fh(t))
        fe = -contact.push(q2, v2) if touching else 0.0
        if fe_extra is not None:
            fe += float(fe_extra(t))
        fl = kl * (q1 - q2)                                  # eq. (1), last line
        if controller == "conventional":
            fm = -kc1 * (p - q1) - kc2 * (v - v1)            # ref. [8]: p against q1
            fs = -fm
            dzf = 0.0
        else:
            fm = -kc1 * (p - q2) - kc2 * (v - v2)            # eq. (3)
            a = (fm + f_h - c * v) / m                       # eq. (2)
            a2 = (fl + fe - c2 * v2) / m2                    # eq. (1), tip
            if tau_d_s is None:
                dfm = -kc1 * (v - v2) - kc2 * (a - a2)       # d/dt of eq. (3)
                dzf = 0.0
            else:
                dfm = dzf = (fm - y[_ZF]) / tau_d_s          # s/(τ s + 1) fm
            qd1 = q2 - fm / kl                               # eq. (4), re-derived
            vd1 = v2 - dfm / kl
            fs = -kc3 * (q1 - qd1) - kc4 * (v1 - vd1)        # eq. (5)
            fs -= ff_gain * fm
        ydot = [v, (fm + f_h - c * v) / m,
                v1, (-fl + fs - c1 * v1) / m1,
                v2, (fl + fe - c2 * v2) / m2]
        if tau_d_s is not None and controller != "conventional":
            ydot.append(dzf)
        return np.array(ydot), (fm, fs, fe)

    def rhs(t: float, y: np.ndarray, touching: bool) -> np.ndarray:
        return evaluate(t, y, touching)[0]

    def forces(t: float, y: np.ndarray, touching: bool) -> tuple[float, float, float]:
        return evaluate(t, y, touching)[1]

    return rhs, forces


def simulate_reference(
    k: dict[str, float],
    contact: Contact,
    fh: Callable[[float], float],
    t_eval: np.ndarray,
    *,
    controller: str = "proposed",
    tau_d_s: float | None = None,
    corners: Sequence[float] = (),
    rtol: float = 1e-10,
    atol: float = 1e-13,
) -> dict[str, np.ndarray]:
    """Integrate the closed loop from rest (all positions, velocities and forces zero).

    Parameters
    ----------
    k : dict
        ``m, c, m1, c1, m2, c2, kl, kc1, kc2, kc3, kc4`` (SI), e.g. :data:`PAPER_SEC_III`.
    contact : Contact
    fh : callable(t) -> float
        Operator force, N.
    t_eval : ndarray, shape (n,)
        Increasing output times from 0, s.
    controller : "proposed", "feedforward" or "conventional"
    tau_d_s : float or None
        Filter time constant of ḟm, s (None: exact ḟm).
    corners : sequence of float
        Times where ``fh`` has a kink, s (integration restarts there).

    Returns
    -------
    dict of ndarray, shape (n,)
        ``t_s, p_m, q1_m, q2_m, v_m_s, v1_m_s, v2_m_s, fm_N, fs_N, fe_N``.
    """
    t_eval = np.asarray(t_eval, dtype=np.float64)
    rhs, forces = closed_loop_rhs(k, contact, fh, controller, tau_d_s)
    n_state = 7 if (tau_d_s is not None and controller != "conventional") else 6
    y = np.zeros(n_state)
    t_end = float(t_eval[-1])
    stops = sorted({float(x) for x in corners if 0.0 < x < t_end} | {t_end})
    ts: list[float] = []
    ys: list[np.ndarray] = []
    modes: list[bool] = []
    t0, touching, i = 0.0, contact.in_contact(0.0, 0.0), 0
    for t1 in stops:
        while t0 < t1:
            want = t_eval[i:]
            grid = np.union1d(want[want <= t1], [t1])
            sol = solve_ivp(rhs, (t0, t1), y, method="Radau", t_eval=grid[grid >= t0],
                            events=_switch_events(contact, touching), args=(touching,),
                            rtol=rtol, atol=atol)
            if sol.status < 0:
                raise RuntimeError(f"reference solve_ivp failed: {sol.message}")
            for tt, yy in zip(sol.t, sol.y.T, strict=True):
                if i < len(t_eval) and tt == t_eval[i]:
                    ts.append(float(tt))
                    ys.append(yy)
                    modes.append(touching)
                    i += 1
            if sol.status == 1:  # a contact switch
                t0 = next(float(e[0]) for e in sol.t_events if len(e))
                y = next(e[0] for e in sol.y_events if len(e))
                # the mode an instant later (the crossing goes the way q̇2 points)
                now = contact.in_contact(y[_Q2] + 1e-12 * np.sign(y[_V2]), y[_V2])
                if now == touching:  # grazed a boundary without crossing it: step past
                    y = solve_ivp(rhs, (t0, t0 + 1e-9), y, method="Radau", args=(touching,),
                                  rtol=rtol, atol=atol).y[:, -1]
                    t0 += 1e-9
                touching = now
            else:
                t0, y = t1, sol.y[:, -1]
    if i != len(t_eval):
        raise RuntimeError("reference output grid lost a point")
    z = np.array(ys)
    f = np.array([forces(t, yy, mo) for t, yy, mo in zip(ts, ys, modes, strict=True)])
    return {"t_s": np.array(ts), "p_m": z[:, _P], "q1_m": z[:, _Q1], "q2_m": z[:, _Q2],
            "v_m_s": z[:, _V], "v1_m_s": z[:, _V1], "v2_m_s": z[:, _V2],
            "fm_N": f[:, 0], "fs_N": f[:, 1], "fe_N": f[:, 2]}


def linear_model(k: dict[str, float], ke: float, controller: str = "proposed", *,
                 be: float = 0.0, ff: float | None = None):  # type: ignore[no-untyped-def]
    """``(A, B, C)`` of the continuous closed loop with the exact ḟm, the tip on a
    bilateral spring-damper ``(ke, be)`` (``ke = 0``: an open port).

    The right-hand side is affine in the state and the inputs, so its columns at unit
    vectors are exact. Inputs ``[fh, fe]`` (N, ``fe`` on the tip on top of the spring),
    outputs ``[ṗ, q̇2]`` (m/s): ``C (sI − A)⁻¹ B`` is the teleoperator's admittance
    two-port, with both port powers ``fh ṗ`` and ``fe q̇2`` flowing in.
    """
    u = [0.0, 0.0]
    rhs, _ = closed_loop_rhs(k, Contact(ke, be), lambda t: u[0], controller, None, ff=ff,
                             fe_extra=lambda t: u[1])
    f0 = rhs(0.0, np.zeros(6), True)
    a = np.column_stack([rhs(0.0, e, True) - f0 for e in np.eye(6)])
    b = np.empty((6, 2))
    for j in range(2):
        u[j] = 1.0
        b[:, j] = rhs(0.0, np.zeros(6), True) - f0
        u[j] = 0.0
    c = np.zeros((2, 6))
    c[0, _V] = c[1, _V2] = 1.0
    return a, b, c


def llewellyn_eta(k: dict[str, float], omega: np.ndarray, controller: str = "proposed", *,
                  ff: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Llewellyn's η(ω) of the open-port two-port, and ``min(Re y11, Re y22)`` (m/(N·s)).

    η = (2 Re y11 Re y22 − Re(y12 y21)) / |y12 y21| from the admittance matrix
    (Llewellyn's criterion is the same in every immittance form).
    """
    a, b, c = linear_model(k, 0.0, controller, ff=ff)
    w = np.asarray(omega, dtype=np.float64)[:, None, None]
    y = c @ np.linalg.solve(1j * w * np.eye(6) - a, b)  # shape (n, 2, 2)
    prod = y[:, 0, 1] * y[:, 1, 0]
    eta = (2.0 * y[:, 0, 0].real * y[:, 1, 1].real - prod.real) / np.abs(prod)
    return eta, np.minimum(y[:, 0, 0].real, y[:, 1, 1].real)


def transmitted_ratio(k: dict[str, float], ke: float, controller: str,
                      omega: np.ndarray) -> np.ndarray:
    """``Zt/Ze`` at ``omega`` (rad/s): ``Zt = fh/p`` (N/m) with the tip on the spring
    ``Ze = ke``, from the transfer fh -> p of :func:`linear_model`; complex, shape (n,)."""
    a, b, _ = linear_model(k, ke, controller)
    w = np.atleast_1d(np.asarray(omega, dtype=np.float64))[:, None, None]
    g = np.linalg.solve(1j * w * np.eye(6) - a, np.broadcast_to(b[:, :1], (w.shape[0], 6, 1)))
    return 1.0 / (g[:, _P, 0] * ke)


def _plant_matrices(k: dict[str, float], ke: float) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. (1)-(2) with the tip on a spring ``ke``: ``A`` (6, 6) in this module's order
    and ``B`` (6, 3) for the inputs ``[fm, fs, fh]``."""
    m, c, m1, c1, m2, c2, kl = (k[n] for n in ("m", "c", "m1", "c1", "m2", "c2", "kl"))
    a = np.zeros((6, 6))
    a[_P, _V] = a[_Q1, _V1] = a[_Q2, _V2] = 1.0
    a[_V, _V] = -c / m                                                   # eq. (2)
    a[_V1, _Q1], a[_V1, _Q2], a[_V1, _V1] = -kl / m1, kl / m1, -c1 / m1  # eq. (1)
    a[_V2, _Q1], a[_V2, _Q2], a[_V2, _V2] = kl / m2, -(kl + ke) / m2, -c2 / m2
    b = np.zeros((6, 3))
    b[_V, 0], b[_V1, 1], b[_V, 2] = 1.0 / m, 1.0 / m1, 1.0 / m           # fm, fs, fh
    return a, b


def simulate_digital_reference(k: dict[str, float], ke: float, fh: Callable[[float], float],
                               rate_hz: float, n_ticks: int, *, controller: str = "proposed",
                               delay_samples: int = 0) -> dict[str, np.ndarray]:
    """The digital loop of docs/controllers-1dof.md, tick by tick, from rest.

    Zero-order hold on ``fm, fs``; ``fh`` linear between ticks (first-order hold);
    the plant advanced exactly over each period (``expm`` of an augmented matrix).
    Velocities are backward differences; a delay of ``N = delay_samples`` periods on
    every signal crossing between the sites; indices below 0 take the value at 0.

    Returns
    -------
    dict of ndarray, shape (n_ticks + 1,)
        ``t_s, p_m, q1_m, q2_m`` at the ticks and ``fm_N, fs_N`` held from each.
    """
    kc1, kc2, kc3, kc4, kl = (k[n] for n in ("kc1", "kc2", "kc3", "kc4", "kl"))
    t, n = 1.0 / rate_hz, int(delay_samples)
    a, b = _plant_matrices(k, ke)
    # state [x (6), fm, fs, f, g]: u held, f' = g (the FOH slope), g' = 0
    big = np.zeros((10, 10))
    big[:6, :6], big[:6, 6:9] = a, b
    big[8, 9] = 1.0
    e = expm(big * t)
    phi, gam = e[:6, :6], e[:6, 6:10]
    ps, q1s, q2s, qd1s, fms, fss = [], [], [], [], [], []

    def at(hist: list[float], i: int) -> float:
        return hist[max(i, 0)]

    x = np.zeros(6)
    for i in range(n_ticks + 1):
        ps.append(float(x[_P]))
        q1s.append(float(x[_Q1]))
        q2s.append(float(x[_Q2]))

        def vel(hist: list[float], j: int) -> float:
            return (at(hist, j) - at(hist, j - 1)) / t

        if controller == "conventional":
            fm = -kc1 * (ps[i] - at(q1s, i - n)) - kc2 * (vel(ps, i) - vel(q1s, i - n))
            fs = -kc1 * (q1s[i] - at(ps, i - n)) - kc2 * (vel(q1s, i) - vel(ps, i - n))
            qd1s.append(0.0)
        else:
            fm = -kc1 * (ps[i] - at(q2s, i - n)) - kc2 * (vel(ps, i) - vel(q2s, i - n))
            fms.append(fm)
            qd1s.append(q2s[i] - at(fms, i - n) / kl)
            fs = -kc3 * (q1s[i] - qd1s[i]) - kc4 * (vel(q1s, i) - vel(qd1s, i))
            if controller == "feedforward":
                fs -= at(fms, i - n)
            fms.pop()
        fms.append(fm)
        fss.append(fs)
        f0, f1 = float(fh(i * t)), float(fh((i + 1) * t))
        x = phi @ x + gam @ np.array([fm, fs, f0, (f1 - f0) / t])
    return {"t_s": np.arange(n_ticks + 1) * t, "p_m": np.array(ps), "q1_m": np.array(q1s),
            "q2_m": np.array(q2s), "fm_N": np.array(fms), "fs_N": np.array(fss)}


def digital_spectral_radius(k: dict[str, float], ke: float, rate_hz: float,
                            controller: str = "proposed") -> float:
    """Spectral radius of the digital loop without delay (docs/controllers-1dof.md).

    The plant of eqs. (1)-(2) with the tip on a spring ``ke`` (N/m), its forces held
    over each period ``T`` (zero-order hold, ``expm`` of the augmented matrix), and the
    controller at the ticks with backward-difference velocities. State
    ``[x_k (6), p_{k−1}, q1_{k−1}, q2_{k−1}, qd1_{k−1}]``; < 1 is stable.
    """
    kc1, kc2, kc3, kc4, kl = (k[n] for n in ("kc1", "kc2", "kc3", "kc4", "kl"))
    t = 1.0 / rate_hz
    a, b = _plant_matrices(k, ke)
    big = np.zeros((8, 8))
    big[:6, :6], big[:6, 6:] = a * t, b[:, :2] * t  # fm, fs held
    e = expm(big)
    phi, gam = e[:6, :6], e[:6, 6:]

    def tick(z: np.ndarray) -> np.ndarray:
        x, (p_old, q1_old, q2_old, qd1_old) = z[:6], z[6:]
        p, q1, q2 = x[_P], x[_Q1], x[_Q2]
        v, v1, v2 = (p - p_old) / t, (q1 - q1_old) / t, (q2 - q2_old) / t
        if controller == "conventional":
            fm = -kc1 * (p - q1) - kc2 * (v - v1)
            fs = -fm
            qd1 = 0.0
        else:
            fm = -kc1 * (p - q2) - kc2 * (v - v2)
            qd1 = q2 - fm / kl
            fs = -kc3 * (q1 - qd1) - kc4 * (v1 - (qd1 - qd1_old) / t)
            if controller == "feedforward":
                fs -= fm
        return np.concatenate([phi @ x + gam @ np.array([fm, fs]), [p, q1, q2, qd1]])

    trans = np.column_stack([tick(e_j) for e_j in np.eye(10)])  # linear, no constant
    return float(np.max(np.abs(np.linalg.eigvals(trans))))


def digital_stability_threshold_hz(k: dict[str, float], ke: float, controller: str, *,
                                   lo: float = 500.0, hi: float = 40000.0) -> float:
    """Lowest rate (Hz) from which :func:`digital_spectral_radius` stays below 1: a scan
    of 300 rates over ``[lo, hi]`` (``hi`` must be stable), then ``brentq`` on the last
    unstable-to-stable crossing."""
    rates = np.linspace(lo, hi, 300)
    rho = np.array([digital_spectral_radius(k, ke, f, controller) for f in rates])
    if rho[-1] >= 1.0:
        raise ValueError("unstable at the top of the scan")
    bad = np.nonzero(rho >= 1.0)[0]
    if bad.size == 0:
        return lo
    i = int(bad.max())
    return float(brentq(lambda f: digital_spectral_radius(k, ke, f, controller) - 1.0,
                        rates[i], rates[i + 1], xtol=1e-4))


def _switch_events(contact: Contact, touching: bool) -> list:  # type: ignore[type-arg]
    """Terminal events where a unilateral contact starts or ends (none if bilateral)."""
    if not contact.unilateral:
        return []

    def depth(t: float, y: np.ndarray, touching: bool) -> float:
        return float(y[_Q2] - contact.surface)

    def push(t: float, y: np.ndarray, touching: bool) -> float:
        return contact.push(y[_Q2], y[_V2])

    out = []
    for g in ((depth, push) if contact.be > 0 else (depth,)):
        g.terminal = True  # type: ignore[attr-defined]
        g.direction = -1.0 if touching else 1.0  # type: ignore[attr-defined]
        out.append(g)
    return out
