"""Figures of the 1-DOF frequency-domain, passivity and stability analysis.

Each figure sets what the paper claims beside what the linear analysis (and, where
available, the time simulator) measures. Names: ``transparency``, ``passivity``,
``gain-tradeoff``, ``stability-map``, ``digital-stability``, ``palpation``,
``force-scale-free``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from flexteleop.figures.registry import FigureConfig, FigureResult, register
from flexteleop.onedof.analysis.crosscheck import diverges, steady_sine_response, steady_stiffness
from flexteleop.onedof.analysis.palpation import palpation
from flexteleop.onedof.analysis.passivity import absolute_stability, frequency_grid, min_eta_batch
from flexteleop.onedof.analysis.stability import (
    rate_stability_threshold,
    stability_map,
    stable_batch,
    stiffness_limit_vs_rate,
)
from flexteleop.onedof.analysis.transparency import transparency
from flexteleop.onedof.linear import get_linear_controller, param_arrays
from flexteleop.onedof.params import TeleoperatorParams
from flexteleop.onedof.spec import LoopSpec

CONTROLLERS = ("proposed", "conventional", "feedforward")
KE = 500.0  # the paper's environment, N/m
PAPER_OMEGA = math.pi  # the paper's probe fh = 2 sin(πt), rad/s
#: Gains found by the trade-off search (gain-tradeoff figure) that make the proposed and
#: feed-forward controllers absolutely stable while keeping |kt/ke − 1| < 10 %.
PASSIVE_GAINS = {"kc1": 5000.0, "kc2": 2.5, "kc3": 20000.0, "kc4": 5000.0}


_HDR_T = ("| controller | kt(ω→0) N/m | formula N/m | kt/ke | 3-dB bandwidth rad/s "
          "| \\|Zt/Ze\\| at π rad/s vs DC |\n|---|---|---|---|---|---|\n")
_HDR_P = ("| controller | felt kt background N/m | felt kt inclusion N/m | felt contrast "
          "| detectable | smallest detectable ki/kb |\n|---|---|---|---|---|---|\n")


def _ff_rows(q: dict[str, Any], f: dict[str, Any], abs_gains: bool) -> str:
    rows = [
        "| | proposed | feed-forward |", "|---|---|---|",
        f"| force ratio fh/(−fe): formula / simulation | {_fmt(q['force_ratio_formula'])} / "
        f"{_fmt(q['force_ratio_sim'])} | {_fmt(f['force_ratio_formula'])} / "
        f"{_fmt(f['force_ratio_sim'])} |",
        f"| kt at ke = {KE:g} N/m: formula / simulation | {_fmt(q['kt_formula_N_per_m'], 6)} / "
        f"{_fmt(q['kt_sim_N_per_m'], 6)} | {_fmt(f['kt_formula_N_per_m'], 6)} / "
        f"{_fmt(f['kt_sim_N_per_m'], 6)} |",
        f"| 3-dB transparency bandwidth (rad/s) | {_fmt(q['bandwidth_rad_s'])} | "
        f"{_fmt(f['bandwidth_rad_s'])} |",
        f"| absolutely stable (paper gains) | {q['absolutely_stable']} | "
        f"{f['absolutely_stable']} |",
        f"| absolutely stable (gains {PASSIVE_GAINS}) | — | {abs_gains} |",
    ]
    return "\n".join(rows)


def _first_stable(rates: np.ndarray, kemax: np.ndarray) -> float:
    """Lowest rate of the list with a stable soft contact (``ke_max > 0``)."""
    ok = np.nonzero(np.asarray(kemax) > 0.0)[0]
    return float(rates[ok[0]]) if ok.size else math.inf


def _fmt(x: float, nd: int = 4) -> str:
    if isinstance(x, float) and not math.isfinite(x):
        return "∞" if x > 0 else "−∞"
    return f"{x:.{nd}g}"


@register("transparency", "|Zt/Ze| and phase over frequency; transparency bandwidth")
def figure_transparency(config: FigureConfig) -> FigureResult:
    """Bode plot of ``Zt/Ze`` for the three controllers (continuous and 20 kHz digital)."""
    from flexteleop.plotting.onedof_analysis import plot_transparency

    p = TeleoperatorParams.paper()
    w = frequency_grid(1e-2, 1e3, 300)
    res = [
        transparency(LoopSpec.from_options(p, controller=c), ke=KE, omega=w) for c in CONTROLLERS
    ]
    res.append(
        transparency(
            LoopSpec.from_options(p, controller="proposed", rate_hz=20000.0), ke=KE, omega=w
        )
    )
    res.append(
        transparency(
            LoopSpec.from_options(p.with_overrides(PASSIVE_GAINS), controller="proposed"),
            ke=KE,
            omega=w,
        )
    )
    fig = plot_transparency(res)[0].figure
    ax = fig.axes[0]
    ax.get_lines()[-3].set_label("proposed, absolutely-stable gains")
    ax.legend(fontsize=7)
    summary: dict[str, Any] = {}
    for key, r in zip([*CONTROLLERS, "proposed_20kHz", "proposed_passive_gains"], res,
                      strict=True):
        i = int(np.argmin(np.abs(w - PAPER_OMEGA)))
        formula = get_linear_controller(r.controller).kt_formula(
            param_arrays(p if key != "proposed_passive_gains"
                         else p.with_overrides(PASSIVE_GAINS)), KE)
        summary[key] = {
            "kt_dc_N_per_m": r.kt_dc_N_per_m, "kt_formula_N_per_m": float(formula),
            "ratio_dc": r.ratio_dc, "bandwidth_rad_s": r.bandwidth_rad_s,
            "ratio_at_pi_rad_s_over_dc": float(abs(r.ratio[i]) / r.ratio_dc),
            "stable": r.stable,
        }
    s = summary
    report = f"""## Transparency

The paper claims transparency "at low frequencies" (abstract, Sec. V) and, at steady
state, `1/kt = 1/kc1 + 1/(ke (1 + kl/kc3))` (proposed) and `1/kt = 1/kc1 + 1/kl + 1/ke`
(conventional). Zt = fh/p with the tip closed by ke = {KE:g} N/m, from the linear model.

""" + _HDR_T + "\n".join(
        f"| {k} | {_fmt(v['kt_dc_N_per_m'], 6)} | {_fmt(v['kt_formula_N_per_m'], 6)} | "
        f"{_fmt(v['ratio_dc'])} | {_fmt(v['bandwidth_rad_s'])} | "
        f"{_fmt(v['ratio_at_pi_rad_s_over_dc'])} |" for k, v in s.items()) + f"""

**Verdict.** At ω → 0 the model reproduces both steady-state formulas exactly. The
proposed controller is transparent only in a narrow band: |Zt/Ze| leaves ±3 dB of its
DC value at {_fmt(s['proposed']['bandwidth_rad_s'])} rad/s
({_fmt(s['proposed']['bandwidth_rad_s'] / (2 * math.pi))} Hz), because the slave's
actuator tracking (kc3 = kc4 = 300) has a 1 s time constant. At the paper's own probe
frequency π rad/s (fh = 2 sin πt) the felt stiffness is already
{_fmt(s['proposed']['ratio_at_pi_rad_s_over_dc'])} of its DC value, so the Fig. 3
force-displacement loop is not a steady-state measurement. DC transparency is also
off by the force scale (kt/ke = {_fmt(s['proposed']['ratio_dc'])}); the feed-forward
variant removes it (kt/ke = {_fmt(s['feedforward']['ratio_dc'])}, limited by kc1 only)
and widens the band to {_fmt(s['feedforward']['bandwidth_rad_s'])} rad/s. The
absolutely-stable gains of the gain-tradeoff figure give
{_fmt(s['proposed_passive_gains']['bandwidth_rad_s'])} rad/s.
"""
    table = {"omega_rad_s": w}
    for key, r in zip([*CONTROLLERS, "proposed_20kHz", "proposed_passive"], res, strict=True):
        table[f"ratio_{key}_dB"] = r.ratio_db
        table[f"phase_{key}_deg"] = r.phase_deg
        table[f"zt_{key}_N_per_m"] = np.abs(r.zt_N_per_m)
    # time-domain check at a few frequencies (steady sinusoid from the simulator)
    checks = []
    for c in ("proposed", "feedforward"):
        for om in (1.0, PAPER_OMEGA, 10.0):
            f = steady_sine_response(p, om, ke=KE, controller=c, settle_s=10.0, n_periods=3)
            zt = [r for r in res if r.controller == c and r.rate_hz is None][0]
            z_lin = complex(np.interp(om, w, zt.zt_N_per_m.real)
                            + 1j * np.interp(om, w, zt.zt_N_per_m.imag))
            checks.append((c, om, abs(f.zt_N_per_m), abs(z_lin), f.backend))
    summary["time_domain_check"] = [
        {"controller": c, "omega_rad_s": om, "zt_sim_N_per_m": a, "zt_linear_N_per_m": b,
         "backend": be} for c, om, a, b, be in checks]
    report += "\nTime-domain check (steady sinusoid, backend " + checks[0][4] + "): " + "; ".join(
        f"{c} at {om:.3g} rad/s |Zt| sim {a:.5g} vs linear {b:.5g}" for c, om, a, b, _ in checks
    ) + ".\n"
    return FigureResult("transparency", fig, table, summary, report)


@register("passivity", "Llewellyn's eta(w) at the paper's gains and at passive gains")
def figure_passivity(config: FigureConfig) -> FigureResult:
    """η(ω) for the three controllers; the paper's Sec. II-D passivity claim."""
    from flexteleop.plotting.onedof_analysis import plot_eta

    p = TeleoperatorParams.paper()
    res = [absolute_stability(LoopSpec.from_options(p, controller=c)) for c in CONTROLLERS]
    pp = p.with_overrides(PASSIVE_GAINS)
    res.append(absolute_stability(LoopSpec.from_options(pp, controller="proposed")))
    res.append(absolute_stability(LoopSpec.from_options(p, controller="proposed", rate_hz=20000.0)))
    fig = plot_eta(res)[0].figure
    ax = fig.axes[0]
    lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
    lines[3].set_label("proposed, gains " + ", ".join(f"{k}={v:g}" for k, v in
                                                       PASSIVE_GAINS.items())
                       + (" (abs. stable)" if res[3].absolutely_stable else ""))
    ax.legend(fontsize=7)
    keys = [*CONTROLLERS, "proposed_passive_gains", "proposed_20kHz"]
    summary: dict[str, Any] = {k: {"absolutely_stable": r.absolutely_stable, "passive": r.passive,
                   "open_port_stable": r.open_port_stable, "min_eta": r.min_eta,
                   "omega_min_eta_rad_s": r.omega_min_eta_rad_s,
                   "violations_rad_s": [list(b) for b in r.violations]}
               for k, r in zip(keys, res, strict=True)}
    # A passive load that destabilises the proposed loop: a stiff spring + the paper gains?
    rpro = res[0]
    re_neg = rpro.omega_rad_s[rpro.re_y11 < 0]
    summary["proposed"]["re_y11_negative_band_rad_s"] = (
        [float(re_neg.min()), float(re_neg.max())] if re_neg.size else [])
    # Independent evidence: a passive termination that destabilises the proposed loop.
    # Operator = extra mass mh on the master; environment = spring ke (both passive).
    mh = np.logspace(-1, 2, 61)
    kes = np.logspace(0, 5, 61)
    st_, _ = stable_batch(p, ke=kes[None, :], overrides={"m": p.master.m + mh[:, None]})
    bad_rows = np.nonzero(~st_.all(axis=1))[0]
    if bad_rows.size:
        i = int(bad_rows[0])
        j = int(np.nonzero(~st_[i])[0][0])
        summary["proposed"]["destabilising_passive_termination"] = {
            "operator_mass_kg": float(mh[i]), "ke_N_per_m": float(kes[j])}
        destab = (f"A concrete passive termination confirms it: an operator adding "
                  f"{mh[i]:.3g} kg to the master, pressing on a spring of {kes[j]:.3g} N/m, "
                  f"gives an unstable closed loop (eigenvalues).")
    else:  # pragma: no cover - not the case at the paper's gains
        destab = "No destabilising operator mass up to 100 kg was found on this grid."
    bands = "; ".join(f"[{a:.3g}, {b:.3g}]" for a, b in rpro.violations)
    report = """## Passivity / absolute stability

**Paper (Sec. II-D):** "we use constant joint dampers kc3 and a force-tracking damper kc4
to make the one DOF teleoperator passive for a linear passive load. The passivity
condition ... can be obtained using the absolute stability theorem."

**Evidence.** Llewellyn's criterion on the admittance two-port `[ṗ, q̇2] = Y [fh, fe]`
(continuous time, exact ḟm), 600 log-spaced frequencies 0.01–10⁴ rad/s, minima and band
edges refined:

| case | absolutely stable | two-port passive | min η | violated bands (rad/s) |
|---|---|---|---|---|
""" + "\n".join(
        f"| {k} | {v['absolutely_stable']} | {v['passive']} | {_fmt(v['min_eta'])} | "
        + ("; ".join(f"[{a:.3g}, {b:.3g}]" for a, b in v["violations_rad_s"]) or "none")
        + " |" for k, v in summary.items()) + f"""

**Verdict: the claim fails at the paper's gains.** The proposed two-port violates the
criterion in {bands} rad/s: η < 1 near DC (η → 1 only at ω = 0, where the force
scale 1 + kl/kc3 makes it a lossless force amplifier), and Re y11 < 0 (the master port
is active with the slave free) over
{_fmt(summary['proposed']['re_y11_negative_band_rad_s'][0] if re_neg.size else math.nan)}–
{_fmt(summary['proposed']['re_y11_negative_band_rad_s'][1] if re_neg.size else math.nan)} rad/s.
So some passive operator/environment pair destabilises it; the spring ke = 500 N/m
alone does not (closed loop stable). {destab} The conventional controller, a passive
mechanical network, is absolutely stable, as the paper says. Gains exist that satisfy
the criterion and keep low-frequency transparency ({', '.join(f'{k} = {v:g}' for k, v in
PASSIVE_GAINS.items())}: absolutely stable = {summary['proposed_passive_gains']
['absolutely_stable']}); the key changes are kc2 below the master's own damping
(c = 3 N·s/m) and a much stiffer, more damped actuator loop (see gain-tradeoff).
"""
    table = {"omega_rad_s": res[0].omega_rad_s,
             **{f"eta_{k}_1": np.interp(res[0].omega_rad_s, r.omega_rad_s, r.eta)
                for k, r in zip(keys[:4], res[:4], strict=True)}}
    return FigureResult("passivity", fig, table, summary, report)


@register("gain-tradeoff", "low-frequency transparency error vs min eta over random gains")
def figure_gain_tradeoff(config: FigureConfig) -> FigureResult:
    """Random (seeded) gain family: DC transparency error against min η."""
    from flexteleop.plotting.onedof_analysis import plot_tradeoff

    p = TeleoperatorParams.paper()
    rng = np.random.default_rng(config.seed)
    n = 3000
    box = {"kc1": (1.0, 4.0), "kc2": (-2.0, 4.0), "kc3": (1.0, 5.0), "kc4": (-1.0, 4.0)}
    g = {k: 10.0 ** rng.uniform(lo, hi, n) for k, (lo, hi) in box.items()}
    w = frequency_grid(1e-2, 1e4, 200)
    me = np.empty(n)
    ok = np.empty(n, dtype=bool)
    for i in range(0, n, 500):
        sub = {k: v[i:i + 500] for k, v in g.items()}
        me[i:i + 500], ok[i:i + 500] = min_eta_batch(p, w, sub, controller="proposed")
    kt = get_linear_controller("proposed").kt_formula(param_arrays(p, g), KE)
    err = np.abs(kt / KE - 1.0)
    ref = min_eta_batch(p, w, {}, controller="proposed")
    pas = min_eta_batch(p, w, PASSIVE_GAINS, controller="proposed")
    kt_p = float(get_linear_controller("proposed").kt_formula(param_arrays(p), KE))
    kt_g = float(get_linear_controller("proposed").kt_formula(
        param_arrays(p.with_overrides(PASSIVE_GAINS)), KE))
    marks = [(abs(kt_p / KE - 1), float(ref[0]), "paper gains"),
             (abs(kt_g / KE - 1), float(pas[0]), "chosen gains")]
    fig = plot_tradeoff(err, np.clip(me, -1.0, 1.2), ok, marks)[0].figure
    best = float(err[ok].min()) if ok.any() else math.inf
    i_best = int(np.nonzero(ok)[0][np.argmin(err[ok])]) if ok.any() else 0
    summary = {
        "n_samples": n, "log10_box": box, "fraction_absolutely_stable": float(ok.mean()),
        "best_transparency_error_absolutely_stable": best,
        "best_gains": {k: float(v[i_best]) for k, v in g.items()},
        "paper_gains": {"transparency_error": marks[0][0], "min_eta": marks[0][1]},
        "chosen_gains": {**PASSIVE_GAINS, "transparency_error": marks[1][0],
                         "min_eta": marks[1][1], "absolutely_stable": bool(pas[1])},
    }
    report = f"""## Gain trade-off: transparency vs absolute stability (proposed controller)

{n} gain sets drawn log-uniformly (seed {config.seed}) in kc1 ∈ 10^[1,4] N/m,
kc2 ∈ 10^[−2,4] N·s/m, kc3 ∈ 10^[1,5] N/m, kc4 ∈ 10^[−1,4] N·s/m; for each, the DC
transparency error |kt/ke − 1| (ke = {KE:g} N/m) and min η over 200 frequencies.
{100 * ok.mean():.1f} % are absolutely stable; the best of them has
|kt/ke − 1| = {_fmt(best)}. Paper gains: error {_fmt(marks[0][0])}, min η
{_fmt(marks[0][1])} (not absolutely stable). Chosen gains {PASSIVE_GAINS}: error
{_fmt(marks[1][0])}, min η {_fmt(marks[1][1])}, absolutely stable {bool(pas[1])}.
Absolute stability needs a small master damping gain kc2 (≲ the master's c = 3 N·s/m;
cf. Colgate's passivity bound for sampled virtual couplings) and a stiff, heavily damped
actuator loop; transparency then is limited by kc1 in series with ke.
"""
    table = {"transparency_error_1": err, "min_eta_1": me, "absolutely_stable_bool": ok,
             **{f"{k}_{'N_per_m' if k in ('kc1', 'kc3') else 'Ns_per_m'}": v
                for k, v in g.items()}}
    return FigureResult("gain-tradeoff", fig, table, summary, report)


@register("stability-map", "stable / absolutely stable regions over (kc3, kc4) and (kc1, kc2)")
def figure_stability_map(config: FigureConfig) -> FigureResult:
    """Two maps for the proposed controller with ke = 500 N/m."""
    from matplotlib.figure import Figure

    from flexteleop.plotting.onedof_analysis import plot_stability_map

    p = TeleoperatorParams.paper()
    n = 60
    m1 = stability_map(
        LoopSpec.from_options(p),
        ("kc3", np.logspace(1, 5, n)),
        ("kc4", np.logspace(0, 5, n)),
        ke=KE,
        n_omega=150,
    )
    p2 = p.with_overrides({"kc3": PASSIVE_GAINS["kc3"], "kc4": PASSIVE_GAINS["kc4"]})
    m2 = stability_map(
        LoopSpec.from_options(p2),
        ("kc1", np.logspace(1, 5, n)),
        ("kc2", np.logspace(-2, 4, n)),
        ke=KE,
        n_omega=150,
    )
    fig = Figure(figsize=(11.0, 4.5), layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    plot_stability_map(m1, a1, [(300.0, 300.0, "paper")])
    plot_stability_map(m2, a2, [(5000.0, 5000.0, "paper"),
                                (PASSIVE_GAINS["kc1"], PASSIVE_GAINS["kc2"], "chosen")])
    a2.set_title(f"proposed, kc3={PASSIVE_GAINS['kc3']:g}, kc4={PASSIVE_GAINS['kc4']:g}",
                 fontsize=9)
    summary = {
        "kc3_kc4": {"stable_fraction": m1.stable_fraction,
                    "absolutely_stable_fraction": float(m1.absolutely_stable.mean())},  # type: ignore[union-attr]
        "kc1_kc2": {"stable_fraction": m2.stable_fraction,
                    "absolutely_stable_fraction": float(m2.absolutely_stable.mean())},  # type: ignore[union-attr]
    }
    X, Y = np.meshgrid(m1.x_values, m1.y_values)
    table = {"kc3_N_per_m": X.ravel(), "kc4_Ns_per_m": Y.ravel(),
             "stable_bool": m1.stable.ravel(),
             "absolutely_stable_bool": m1.absolutely_stable.ravel()}  # type: ignore[union-attr]
    X2, Y2 = np.meshgrid(m2.x_values, m2.y_values)
    extra = {"kc1_kc2": {"kc1_N_per_m": X2.ravel(), "kc2_Ns_per_m": Y2.ravel(),
                         "stable_bool": m2.stable.ravel(),
                         "absolutely_stable_bool": m2.absolutely_stable.ravel()}}  # type: ignore[union-attr]
    report = f"""## Stability maps (proposed controller, ke = {KE:g} N/m, continuous time)

Batched closed-loop eigenvalues ({n}×{n} grids) and Llewellyn's criterion (150
frequencies per point). Over (kc3, kc4) with the paper's kc1 = kc2 = 5000:
stable fraction {m1.stable_fraction:.3f}, absolutely stable fraction
{summary['kc3_kc4']['absolutely_stable_fraction']:.3f} — no choice of the slave gains alone
makes the paper's design absolutely stable (kc2 = 5000 N·s/m is the obstacle). The
spring-loaded loop is unstable only for a stiff, underdamped actuator loop (large kc3,
small kc4). Over (kc1, kc2) with kc3 = {PASSIVE_GAINS['kc3']:g}, kc4 = {PASSIVE_GAINS['kc4']:g}:
absolutely stable fraction {summary['kc1_kc2']['absolutely_stable_fraction']:.3f},
all of it at small kc2.
"""
    return FigureResult("stability-map", fig, table, summary, report, extra)


@register("digital-stability", "largest stable ke vs controller rate and delay; simulation check")
def figure_digital_stability(config: FigureConfig) -> FigureResult:
    """Stiffness limit vs rate (exact discrete poles) and a simulation on both sides."""
    from flexteleop.plotting.onedof_analysis import plot_stiffness_limit

    p = TeleoperatorParams.paper()
    rates = np.array([2000.0, 4000.0, 6000.0, 8000.0, 10000.0, 20000.0, 40000.0])
    lim0 = stiffness_limit_vs_rate(p, rates, delay_s=0.0)
    lim1 = stiffness_limit_vs_rate(p, rates, delay_s=0.0005)
    fig = plot_stiffness_limit([lim0, lim1])[0].figure
    slow = {c: rate_stability_threshold(p, ke=KE, controller=c) for c in CONTROLLERS}
    pp = p.with_overrides(PASSIVE_GAINS)
    slow_passive = {c: rate_stability_threshold(pp, ke=KE, controller=c)
                    for c in ("proposed", "feedforward")}
    # simulation on both sides of the slowest stable rate (proposed, ke = 500 N/m)
    sim = {}
    for c in ("proposed", "conventional"):
        r0 = slow[c]
        inside, be = diverges(p, KE, controller=c, rate_hz=1.05 * r0, duration_s=1.0)
        outside, _ = diverges(p, KE, controller=c, rate_hz=0.95 * r0, duration_s=1.0)
        sim[c] = {"rate_just_inside_hz": 1.05 * r0, "diverged_inside": inside,
                  "rate_just_outside_hz": 0.95 * r0, "diverged_outside": outside,
                  "backend": be}
    summary = {
        "rate_hz": rates,
        "ke_max_N_per_m_delay0": {c: [x if math.isfinite(x) else None for x in v]
                                  for c, v in lim0.ke_max_N_per_m.items()},
        "ke_max_N_per_m_delay0p5ms": {c: [x if math.isfinite(x) else None for x in v]
                                      for c, v in lim1.ke_max_N_per_m.items()},
        "slowest_stable_rate_hz_ke500": slow,
        "slowest_stable_rate_hz_ke500_passive_gains": slow_passive,
        "simulation_check": sim,
    }
    table = {"rate_Hz": rates}
    for lim, tag in ((lim0, "d0"), (lim1, "d0p5ms")):
        for c, v in lim.ke_max_N_per_m.items():
            table[f"ke_max_{c}_{tag}_N_per_m"] = np.where(np.isfinite(v), v, lim.ke_range[1])
    rows = "\n".join(
        f"| {c} | " + " | ".join(_fmt(x) for x in lim0.ke_max_N_per_m[c]) + " |"
        for c in CONTROLLERS)
    rows1 = "\n".join(
        f"| {c}, 0.5 ms | " + " | ".join(_fmt(x) for x in lim1.ke_max_N_per_m[c]) + " |"
        for c in CONTROLLERS)
    simtxt = "; ".join(
        f"{c}: {v['rate_just_inside_hz']:.5g} Hz diverged = {v['diverged_inside']}, "
        f"{v['rate_just_outside_hz']:.5g} Hz diverged = {v['diverged_outside']}"
        for c, v in sim.items())
    report = """## Digital control: rate and delay

The paper simulates continuous-time control only. Exact discrete closed loop (ZOH plant
+ the digital controller of docs/controllers-1dof.md, backward differences): largest
ke (N/m) for which the loop is stable from 1 N/m up (0 = unstable even on a soft
contact, ∞ = stable up to 10⁸ N/m):

| controller | """ + " | ".join(f"{r:g} Hz" for r in rates) + " |\n|" + "---|" * (len(rates) + 1) \
        + "\n" + rows + "\n" + rows1 + f"""

**Slowest stable rate** with ke = {KE:g} N/m and no delay: proposed
{_fmt(slow['proposed'], 5)} Hz, conventional {_fmt(slow['conventional'], 5)} Hz,
feed-forward {_fmt(slow['feedforward'], 5)} Hz. The paper's gains (kc2 = 5000 N·s/m on a
0.5 kg master: kc2·T/m must stay small) are **unstable at the common 1 kHz servo rate**.
With the absolutely-stable gains: proposed {_fmt(slow_passive['proposed'], 5)} Hz,
feed-forward {_fmt(slow_passive['feedforward'], 5)} Hz. A 0.5 ms delay (whole
samples at every rate shown) lowers the proposed loop's limit to
{_fmt(lim1.ke_max_N_per_m['proposed'][-1])} N/m at {rates[-1]:g} Hz (from
{_fmt(lim0.ke_max_N_per_m['proposed'][-1])} N/m) and makes it unstable below
{_fmt(_first_stable(rates, lim1.ke_max_N_per_m['proposed']))} Hz; the conventional loop
needs {_fmt(_first_stable(rates, lim1.ke_max_N_per_m['conventional']))} Hz with it.

Simulation on both sides of the slowest stable rate (1 N push, 1 s,
backend {sim['proposed']['backend']}): {simtxt}.
"""
    return FigureResult("digital-stability", fig, table, summary, report)


@register("palpation", "felt stiffness over a tissue with a stiff inclusion; detectability")
def figure_palpation(config: FigureConfig) -> FigureResult:
    """Palpation sites over a Gaussian inclusion; Weber fraction 0.23."""
    from flexteleop.plotting.onedof_analysis import plot_palpation

    p = TeleoperatorParams.paper()
    r = palpation(p)
    fig = plot_palpation(r)[0].figure
    checks = []
    for x in (r.sites_m[0], r.tissue.center + r.tissue.radius, r.tissue.center):
        ke = float(r.tissue.stiffness(x))
        for c in ("proposed", "feedforward"):
            kt, ratio, be = steady_stiffness(p, ke, controller=c)
            checks.append({"site_m": float(x), "ke_N_per_m": ke, "controller": c,
                           "kt_sim_N_per_m": kt,
                           "kt_formula_N_per_m": float(
                               get_linear_controller(c).kt_formula(param_arrays(p), ke)),
                           "backend": be})
    summary = {
        "tissue": {"background_N_per_m": r.tissue.background,
                   "inclusion_N_per_m": r.tissue.inclusion, "radius_m": r.tissue.radius},
        "weber_fraction": r.weber_fraction, "tissue_contrast": r.tissue_contrast,
        "felt_contrast": r.felt_contrast, "detectable": r.detectable,
        "min_detectable_ratio": {c: (v if math.isfinite(v) else None)
                                 for c, v in r.min_detectable_ratio.items()},
        "simulation_check": checks,
    }
    table = {"site_m": r.sites_m, "ke_N_per_m": r.ke_N_per_m,
             **{f"kt_{c}_N_per_m": v for c, v in r.kt_N_per_m.items()}}
    rows = "\n".join(
        f"| {c} | {_fmt(r.kt_background_N_per_m[c])} | {_fmt(r.kt_inclusion_N_per_m[c])} | "
        f"{_fmt(r.felt_contrast[c], 3)} | {r.detectable[c]} | "
        f"{_fmt(r.min_detectable_ratio[c], 3)} |" for c in r.kt_N_per_m)
    report = f"""## Palpation of a stiff inclusion

**Paper:** conventional position exchange "does not allow the user to detect a hard spot"
(Sec. I); the proposed controller "could be used to differentiate changes in stiffness
... during palpation" (Sec. III).

Tissue: background {r.tissue.background:g} N/m (the paper's ke), Gaussian inclusion
peaking at {r.tissue.inclusion:g} N/m (σ = {r.tissue.radius * 1e3:g} mm), 41 sites.
Threshold: Weber fraction {r.weber_fraction:g} for stiffness (Jones & Hunter 1990, the
paper's ref. [10]).

{_HDR_P}{rows}

**Verdict: the paper's palpation claim holds.** The tissue contrast is
{r.tissue_contrast:.2f}; the conventional controller compresses it to
{r.felt_contrast['conventional']:.3f} (< {r.weber_fraction:g}: not detectable; the link
kl = 200 N/m dominates the series stiffness), the proposed keeps
{r.felt_contrast['proposed']:.3f} and the feed-forward variant
{r.felt_contrast['feedforward']:.3f}. Steady states checked by simulation at three
sites (backend {checks[0]['backend']}): """ + "; ".join(
        f"{c['controller']} ke={c['ke_N_per_m']:.4g}: kt sim {c['kt_sim_N_per_m']:.5g} vs "
        f"formula {c['kt_formula_N_per_m']:.5g}" for c in checks) + ".\n"
    return FigureResult("palpation", fig, table, summary, report)


@register("force-scale-free", "feed-forward variant: force ratio 1, transparency, passivity")
def figure_force_scale_free(config: FigureConfig) -> FigureResult:
    """Proposed vs feed-forward: steady force ratio and kt over ke, by formula and sim."""
    from flexteleop.plotting.onedof_analysis import new_figure

    p = TeleoperatorParams.paper()
    kes = np.logspace(1, 4, 40)
    pa = param_arrays(p)
    fig, ax = new_figure(1, (6.5, 4.0))
    artists = []
    table: dict[str, Any] = {"ke_N_per_m": kes}
    for c in CONTROLLERS:
        kt = get_linear_controller(c).kt_formula(pa, kes)
        table[f"kt_{c}_N_per_m"] = kt
        artists.append(ax.loglog(kes, kt, label=f"{c}: kt")[0])
    ax.loglog(kes, kes, "k:", label="kt = ke")
    ax.set_xlabel("environment stiffness ke (N/m)")
    ax.set_ylabel("transmitted stiffness kt (N/m)")
    ax.set_title("Steady-state transmitted stiffness (feed-forward: no force scale)")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    sims = {c: steady_stiffness(p, KE, controller=c) for c in ("proposed", "feedforward")}
    ab = {
        c: absolute_stability(LoopSpec.from_options(p, controller=c))
        for c in ("proposed", "feedforward")
    }
    abg = absolute_stability(
        LoopSpec.from_options(p.with_overrides(PASSIVE_GAINS), controller="feedforward")
    )
    tr = {
        c: transparency(LoopSpec.from_options(p, controller=c), ke=KE)
        for c in ("proposed", "feedforward")
    }
    summary: dict[str, Any] = {
        c: {"kt_formula_N_per_m": float(get_linear_controller(c).kt_formula(pa, KE)),
            "kt_sim_N_per_m": sims[c][0],
            "force_ratio_formula": float(get_linear_controller(c).force_ratio_formula(pa)),
            "force_ratio_sim": sims[c][1], "backend": sims[c][2],
            "bandwidth_rad_s": tr[c].bandwidth_rad_s,
            "absolutely_stable": ab[c].absolutely_stable, "min_eta": ab[c].min_eta}
        for c in ("proposed", "feedforward")}
    summary["feedforward"]["absolutely_stable_with_passive_gains"] = abg.absolutely_stable
    f, q = summary["feedforward"], summary["proposed"]
    report = f"""## A controller without the force scale

Proposed law (eq. 8): fh = −(1 + kl/kc3) fe, the operator feels
{_fmt(q['force_ratio_formula'])}× the tip force. **Feed-forward variant:**
`fs = −kc3 (q1 − qd1) − kc4 (q̇1 − q̇d1) − fm` (the actuator also supplies the desired
link force −fm). At steady state fs = fl and fl(1 + kc3/kl) = −fm(1 + kc3/kl), so
fl = −fm = fh = −fe: **force ratio 1** and **1/kt = 1/kc1 + 1/ke**.

{_ff_rows(q, f, abg.absolutely_stable)}

Simulation backend: {q['backend']}. The variant keeps the paper's measurements (no force
sensor): fm is already sent to the slave for qd1.
"""
    return FigureResult("force-scale-free", fig, table, summary, report)
