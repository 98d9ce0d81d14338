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
from flexteleop.onedof.analysis.palpation import InclusionTissue, palpation
from flexteleop.onedof.analysis.passivity import (
    absolute_stability,
    frequency_grid,
    min_eta_batch,
    terminated_growth_rate,
    worst_passive_termination,
)
from flexteleop.onedof.analysis.stability import (
    rate_stability_threshold,
    stability_map,
    stiffness_limit_vs_rate,
)
from flexteleop.onedof.analysis.transparency import transparency
from flexteleop.onedof.linear import get_linear_controller, param_arrays
from flexteleop.onedof.params import TeleoperatorParams
from flexteleop.onedof.spec import LoopSpec

CONTROLLERS = ("proposed", "conventional", "feedforward")
KE = 500.0  # the paper's environment, N/m
PAPER_OMEGA = math.pi  # the paper's probe fh = 2 sin(πt), rad/s
#: Low-kc2 gains from an earlier trade-off search: |kt/ke − 1| < 10 % and η ≥ 1 on
#: 0.01–1.1e4 rad/s, but NOT absolutely stable: η falls like 1/ω above 1.13e4 rad/s
#: (the all-frequency verdict of the passivity figure).
LOW_KC2_GAINS = {"kc1": 5000.0, "kc2": 2.5, "kc3": 20000.0, "kc4": 5000.0}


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
        f"| absolutely stable, all ω (low-kc2 gains {LOW_KC2_GAINS}) | — | {abs_gains} |",
    ]
    return "\n".join(rows)


def _first_stable(rates: np.ndarray, kemax: np.ndarray) -> float:
    """Lowest rate of the list with a stable soft contact (``ke_max > 0``)."""
    ok = np.nonzero(np.asarray(kemax) > 0.0)[0]
    return float(rates[ok[0]]) if ok.size else math.inf


def _jf(x: float) -> float | None:
    """JSON-safe float: ``None`` for ±∞ (documented in the summary as infinity)."""
    return float(x) if math.isfinite(x) else None


def _band(a: float | None, b: float | None) -> str:
    """A frequency band, rad/s (``None``/∞ printed as ∞)."""
    hi = "∞" if b is None or not math.isfinite(b) else f"{b:.4g}"
    return f"[{a:.4g}, {hi}]"


def _fmt(x: float, nd: int = 4) -> str:
    if isinstance(x, float) and not math.isfinite(x):
        return "∞" if x > 0 else "−∞"
    return f"{x:.{nd}g}"


@register("transparency", "|Zt/Ze| and phase over frequency; transparency bandwidth")
def figure_transparency(config: FigureConfig) -> FigureResult:
    """Bode plot of ``Zt/Ze`` for the three controllers (continuous and 20 kHz digital)."""
    from flexteleop.plotting.onedof_analysis import plot_transparency

    p = TeleoperatorParams.paper()
    # π rad/s itself on the grid: "at the probe frequency" is read there, not at the
    # nearest log point (3.10 rad/s, where |Zt/Ze| is 0.746 instead of 0.745)
    w = np.union1d(frequency_grid(1e-2, 1e3, 300), [PAPER_OMEGA])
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
            LoopSpec.from_options(p.with_overrides(LOW_KC2_GAINS), controller="proposed"),
            ke=KE,
            omega=w,
        )
    )
    fig = plot_transparency(res)[0].figure
    ax = fig.axes[0]
    ax.get_lines()[-3].set_label("proposed, low-kc2 gains (not abs. stable)")
    ax.legend(fontsize=7)
    summary: dict[str, Any] = {}
    for key, r in zip([*CONTROLLERS, "proposed_20kHz", "proposed_passive_gains"], res,
                      strict=True):
        i = int(np.argmin(np.abs(w - PAPER_OMEGA)))
        formula = get_linear_controller(r.controller).kt_formula(
            param_arrays(p if key != "proposed_passive_gains"
                         else p.with_overrides(LOW_KC2_GAINS)), KE)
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
and widens the band to {_fmt(s['feedforward']['bandwidth_rad_s'])} rad/s. The low-kc2
gains {LOW_KC2_GAINS} give {_fmt(s['proposed_passive_gains']['bandwidth_rad_s'])} rad/s
(they are not absolutely stable: see passivity).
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
            f = steady_sine_response(
                LoopSpec.from_options(p, controller=c), om, ke=KE, settle_s=10.0, n_periods=3
            )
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


# REPORT.md names a case for what it is; summary.json keeps its historical keys.
_CASE_LABELS = {"proposed_passive_gains": "proposed, low-kc2 gains"}


@register("passivity", "Llewellyn's eta(w) at the paper's gains and at low-kc2 gains "
                       "(neither absolutely stable)")
def figure_passivity(config: FigureConfig) -> FigureResult:
    """η(ω) for the three controllers; the paper's Sec. II-D passivity claim."""
    from flexteleop.plotting.onedof_analysis import plot_eta

    p = TeleoperatorParams.paper()
    res = [absolute_stability(LoopSpec.from_options(p, controller=c)) for c in CONTROLLERS]
    pp = p.with_overrides(LOW_KC2_GAINS)
    res.append(absolute_stability(LoopSpec.from_options(pp, controller="proposed")))
    res.append(absolute_stability(LoopSpec.from_options(p, controller="proposed", rate_hz=20000.0)))
    fig = plot_eta(res)[0].figure
    ax = fig.axes[0]
    lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
    lines[3].set_label("proposed, gains " + ", ".join(f"{k}={v:g}" for k, v in
                                                       LOW_KC2_GAINS.items())
                       + (" (abs. stable)" if res[3].absolutely_stable else ""))
    ax.legend(fontsize=7)
    keys = [*CONTROLLERS, "proposed_passive_gains", "proposed_20kHz"]
    summary: dict[str, Any] = {k: {"absolutely_stable": r.absolutely_stable, "passive": r.passive,
                   "open_port_stable": r.open_port_stable, "min_eta": r.min_eta,
                   "omega_min_eta_rad_s": _jf(r.omega_min_eta_rad_s),
                   "violations_rad_s": [[a, _jf(b)] for a, b in r.violations],
                   "verdict_range_rad_s": [r.verdict_range_rad_s[0],
                                           _jf(r.verdict_range_rad_s[1])],
                   "method": r.method}
               for k, r in zip(keys, res, strict=True)}
    # A passive load that destabilises the proposed loop: a stiff spring + the paper gains?
    rpro = res[0]
    re_neg = rpro.omega_rad_s[rpro.re_y11 < 0]
    summary["proposed"]["re_y11_negative_band_rad_s"] = (
        [float(np.min(re_neg)), float(np.max(re_neg))] if re_neg.size else [])
    # Independent evidence: the most destabilising passive termination, by optimisation
    # (operator mass-damper-spring on the master, spring-damper tissue on the tip).
    worst: dict[str, Any] = {}
    for tag, bounds, starts in (("kh_max_1e4", None, 2), ("kh_0", {"kh": (0.0, 0.0)}, 1),
                                ("kh_max_1e3", {"kh": (0.0, 1e3)}, 1),
                                ("kh_max_1e5", {"kh": (0.0, 1e5)}, 1)):
        wt = worst_passive_termination(LoopSpec.from_options(p), bounds=bounds,
                                       n_starts=starts, seed=config.seed)
        worst[tag] = {"termination": wt.termination,
                      "growth_rate_1_per_s": wt.growth_rate_1_per_s,
                      "frequency_rad_s": wt.frequency_rad_s,
                      "hand_damping_to_stabilise_Ns_per_m":
                          _jf(wt.damping_to_stabilise_Ns_per_m),
                      "bounds": {k: list(v) for k, v in wt.bounds.items()},
                      "growth_rate_per_start_1_per_s": wt.best_per_start_1_per_s,
                      # what the optimum fixes (interior) apart from what sits on a bound
                      "at_bound": wt.at_bound, "free_arguments": wt.free_arguments}
    wc = worst_passive_termination(LoopSpec.from_options(p, controller="conventional"),
                                   n_starts=1, seed=config.seed)
    worst["conventional_kh_max_1e4"] = {"termination": wc.termination,
                                        "growth_rate_1_per_s": wc.growth_rate_1_per_s,
                                        "at_bound": wc.at_bound}
    summary["proposed"]["worst_passive_termination"] = worst
    g_old, _ = terminated_growth_rate(LoopSpec.from_options(p), {"mh": 7.08, "ke": 68.1})
    w0 = worst["kh_max_1e4"]
    t0 = w0["termination"]
    rows_w = "\n".join(
        f"| {tag} | {v['termination']['mh']:.3g} | {v['termination']['bh']:.3g} | "
        f"{v['termination']['kh']:.4g} | {v['termination']['ke']:.4g} | "
        f"{v['termination']['be']:.3g} | {v['growth_rate_1_per_s']:.4g} | "
        f"{v['frequency_rad_s']:.4g} | "
        f"{_fmt(v['hand_damping_to_stabilise_Ns_per_m'] or math.inf)} |"
        for tag, v in worst.items() if tag.startswith("kh"))
    destab = f"""A concrete passive termination confirms it. Optimisation over passive terminations
(operator mass mh, damping bh and stiffness kh to ground on the master; tissue spring ke
and damper be on the tip; all ≥ 0; box mh ≤ 10 kg, bh ≤ 50 N·s/m, ke ≤ 10⁵ N/m,
be ≤ 100 N·s/m and the kh bound of each row; seeded differential evolution + L-BFGS-B,
the growth rate is the largest real part of the closed-loop poles, and a lower bound of
the worst case in the box):

| box | mh kg | bh N·s/m | kh N/m | ke N/m | be N·s/m | growth 1/s | ω rad/s \
| hand damping that removes it N·s/m |
|---|---|---|---|---|---|---|---|---|
{rows_w}

The worst case with kh ≤ 10⁴ N/m grows at {w0['growth_rate_1_per_s']:.3g} 1/s
(kh = {t0['kh']:.4g} N/m, tip free: ke = {t0['ke']:.2g} N/m), against
{float(g_old):.2g} 1/s for the earlier grid counterexample (7.08 kg on 68.1 N/m). Every
row's optimum lies on the bound of kh or mh (every argument but the kh = 0 rows' ke
sits on a bound: `at_bound` in summary.json), so the growth rate rises with the box
(it is not a property of the loop alone); an operator damping of
{_fmt(w0['hand_damping_to_stabilise_Ns_per_m'] or math.inf)} N·s/m (the other parameters
kept) removes this case. The starts agree to
{max(w0['growth_rate_per_start_1_per_s']) - min(w0['growth_rate_per_start_1_per_s']):.1g} 1/s.
The same search finds no unstable termination of the conventional loop (largest growth
{wc.growth_rate_1_per_s:.2g} 1/s, rounding level)."""
    bands = "; ".join(_band(a, b) for a, b in rpro.violations)
    lk = summary["proposed_passive_gains"]
    report = """## Passivity / absolute stability

**Paper (Sec. II-D):** "we use constant joint dampers kc3 and a force-tracking damper kc4
to make the one DOF teleoperator passive for a linear passive load. The passivity
condition ... can be obtained using the absolute stability theorem."

**Method.** Llewellyn's criterion on the admittance two-port `[ṗ, q̇2] = Y [fh, fe]`
(continuous time, exact ḟm). Continuous cases: **all frequencies** — the conditions are
signs of real polynomials in ω computed in exact rational arithmetic; outside their
Fujiwara root bounds the sign of the extreme coefficient decides, inside a refined
log grid (≥ 100 points per decade, minima polished, band edges by Brent's method to
1e-10 in log ω; η tolerance 1e-9). The 20 kHz digital case is checked on its grid only
(0.01 rad/s to 0.98 × Nyquist, sampled-data approximation). ∞ ends a band that never
closes; 0 starts one that reaches DC. Two-port passivity (`Y + Yᴴ ⪰ 0`) and the
`Re y11 < 0` band below are evaluated on the grid points only.

| case | absolutely stable | two-port passive | inf η | violated bands (rad/s) | range checked |
|---|---|---|---|---|---|
""" + "\n".join(
        f"| {_CASE_LABELS.get(k, k)} | {v['absolutely_stable']} | {v['passive']} | "
        f"{_fmt(v['min_eta'])} | "
        + ("; ".join(_band(a, b) for a, b in v["violations_rad_s"]) or "none")
        + f" | {_band(*v['verdict_range_rad_s'])} |" for k, v in summary.items()
        if "verdict_range_rad_s" in v) + f"""

**Verdict: the claim fails at the paper's gains.** The proposed two-port violates the
criterion in {bands} rad/s: η − 1 ≈ {_fmt(rpro.eta_minus_one_low[0] if
rpro.eta_minus_one_low else math.nan)}·ω² < 0 near DC (η → 1 only at ω = 0, where the
translation mode makes Y singular), and Re y11 < 0 (the master port is active with the
slave free) over
{_fmt(summary['proposed']['re_y11_negative_band_rad_s'][0] if re_neg.size else math.nan)}–
{_fmt(summary['proposed']['re_y11_negative_band_rad_s'][1] if re_neg.size else math.nan)} rad/s
(grid points). So some passive operator/environment pair destabilises it; the spring
ke = 500 N/m alone does not (closed loop stable). {destab} The conventional controller,
a passive mechanical network, is absolutely stable for all ω, as the paper says.
**The low-kc2 gains {LOW_KC2_GAINS} are not absolutely stable either:** they pass on
0.01–10⁴ rad/s, but η < 1 above {_fmt(lk['violations_rad_s'][0][0] if
lk['violations_rad_s'] else math.nan)} rad/s and η → 0 like 1/ω
(η ≈ {' + '.join(f"{c:.4g}·ω^{k:g}" for c, k in res[3].eta_high_terms)}). The
gain-tradeoff figure searches the gain family again with this all-frequency test.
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
        me[i : i + 500], ok[i : i + 500] = min_eta_batch(
            LoopSpec.from_options(p, controller="proposed"), w, sub
        )
    kt = get_linear_controller("proposed").kt_formula(param_arrays(p, g), KE)
    err = np.abs(kt / KE - 1.0)
    # The grid is a screen only: every set that passes it is re-checked for all ω.
    screen = ok.copy()
    n_high_fail = 0
    for i in (int(j) for j in np.nonzero(screen)[0]):
        ri = absolute_stability(LoopSpec.from_options(
            p.with_overrides({k: float(v[i]) for k, v in g.items()})), n_omega=200)
        ok[i] = ri.absolutely_stable
        n_high_fail += int(bool(ri.violations) and ri.violations[-1][1] == math.inf)
    ref = min_eta_batch(LoopSpec.from_options(p, controller="proposed"), w, {})
    pas = min_eta_batch(LoopSpec.from_options(p, controller="proposed"), w, LOW_KC2_GAINS)
    pas_all = absolute_stability(LoopSpec.from_options(p.with_overrides(LOW_KC2_GAINS)))
    kt_p = float(get_linear_controller("proposed").kt_formula(param_arrays(p), KE))
    kt_g = float(get_linear_controller("proposed").kt_formula(
        param_arrays(p.with_overrides(LOW_KC2_GAINS)), KE))
    # Second family: kc2 = 0 (with kc2 > 0 the exact high-frequency asymptote fails in
    # every sample: η ~ C/ω).
    fam = _kc2_zero_family(p, rng, 300)
    marks = [(abs(kt_p / KE - 1), float(ref[0]), "paper gains"),
             (abs(kt_g / KE - 1), float(pas[0]), "low-kc2 gains")]
    fig = plot_tradeoff(err, np.clip(me, -1.0, 1.2), ok, marks)[0].figure
    best = float(err[ok].min()) if ok.any() else math.inf
    i_best = int(np.nonzero(ok)[0][np.argmin(err[ok])]) if ok.any() else 0
    summary = {
        "n_samples": n, "log10_box": box,
        "fraction_pass_grid_screen": float(screen.mean()),
        "n_screen_pass_failing_to_infinity": n_high_fail,
        "fraction_absolutely_stable": float(ok.mean()),
        "best_transparency_error_absolutely_stable": _jf(best),
        "best_gains": {k: float(v[i_best]) for k, v in g.items()} if ok.any() else None,
        "paper_gains": {"transparency_error": marks[0][0], "min_eta": marks[0][1]},
        "low_kc2_gains": {**LOW_KC2_GAINS, "transparency_error": marks[1][0],
                          "min_eta_grid": marks[1][1], "pass_grid": bool(pas[1]),
                          "absolutely_stable_all_omega": pas_all.absolutely_stable,
                          "violations_rad_s": [[a, _jf(b)] for a, b in pas_all.violations]},
        "kc2_zero_family": fam,
    }
    fb = fam["best"]
    fam_txt = ("none passes" if fb is None else
               f"the best has |kt/ke − 1| = {_fmt(fb['transparency_error'])} "
               f"(kc1 = {fb['kc1']:.4g} N/m, kc3 = {fb['kc3']:.4g} N/m, "
               f"kc4 = {fb['kc4']:.4g} N·s/m)")
    verdict = ("**No gain set found in either family passes for all ω while keeping "
               "|kt/ke − 1| < 10 %.**" if (best >= 0.1 and (fb is None or
                                                               fb["transparency_error"] >= 0.1))
               else "Gain sets that pass for all ω with |kt/ke − 1| < 10 % exist (above).")
    report = f"""## Gain trade-off: transparency vs absolute stability (proposed controller)

**Family 1:** {n} gain sets drawn log-uniformly (seed {config.seed}) in kc1 ∈ 10^[1,4] N/m,
kc2 ∈ 10^[−2,4] N·s/m, kc3 ∈ 10^[1,5] N/m, kc4 ∈ 10^[−1,4] N·s/m; for each, the DC
transparency error |kt/ke − 1| (ke = {KE:g} N/m) and min η over 200 frequencies
(0.01–10⁴ rad/s, a screen: {100 * screen.mean():.1f} % pass it). Every set passing the
screen is re-checked **for all ω** (exact asymptotes + refined grid, passivity figure):
{100 * ok.mean():.2f} % ({int(ok.sum())} sets) are absolutely stable; best error among
them {_fmt(best)}. Paper gains: error {_fmt(marks[0][0])}, min η {_fmt(marks[0][1])}.
Low-kc2 gains {LOW_KC2_GAINS}: error {_fmt(marks[1][0])}, pass the grid screen
({bool(pas[1])}), absolutely stable for all ω: {pas_all.absolutely_stable} (η < 1 in
{'; '.join(_band(a, b) for a, b in pas_all.violations) or 'none'} rad/s).

**Why kc2 > 0 fails.** With the exact ḟm, kc2 reaches the actuator as an acceleration
feedback (kc4·kc2/kl·s²), and η decays like 1/ω at high frequency: of the
{int(screen.sum())} sets passing the screen, {n_high_fail} fail in a band reaching
ω → ∞. **Family 2:** kc2 = 0, {fam['n_samples']} sets (same box for
kc1, kc3, kc4): {fam['n_absolutely_stable']} are absolutely stable for all ω; {fam_txt}.
Master stiffness kc1 is then limited to about {_fmt(fam['max_kc1_absolutely_stable'])} N/m,
so transparency is limited by kc1 in series with ke. {verdict} The searches are random
samples (not a proof over the whole box); each verdict in them is exact in ω.
"""
    table = {"transparency_error_1": err, "min_eta_1": me, "absolutely_stable_bool": ok,
             "pass_grid_screen_bool": screen,
             **{f"{k}_{'N_per_m' if k in ('kc1', 'kc3') else 'Ns_per_m'}": v
                for k, v in g.items()}}
    return FigureResult("gain-tradeoff", fig, table, summary, report)


def _kc2_zero_family(p: TeleoperatorParams, rng: np.random.Generator, n: int) -> dict[str, Any]:
    """Seeded search with kc2 = 0: absolutely stable for all ω, best DC transparency."""
    from flexteleop.onedof.analysis._rational import (
        asymptotic_verdict,
        dyn_polynomials,
        rational_twoport,
    )

    box = {"kc1": (1.0, 4.0), "kc3": (1.0, 5.0), "kc4": (-1.0, 4.0)}
    best: dict[str, float] | None = None
    n_ok = 0
    kc1_max = 0.0
    for _ in range(n):
        g = {k: float(10.0 ** rng.uniform(lo, hi)) for k, (lo, hi) in box.items()}
        pg = p.with_overrides({**g, "kc2": 0.0})
        dyn = dyn_polynomials(pg, "proposed", "exact", 1e-3)
        assert dyn is not None
        v = asymptotic_verdict(rational_twoport(dyn))
        if not (v.low_ok and v.high_ok):
            continue
        if not absolute_stability(LoopSpec.from_options(pg), n_omega=200).absolutely_stable:
            continue
        n_ok += 1
        kc1_max = max(kc1_max, g["kc1"])
        e = abs(float(get_linear_controller("proposed").kt_formula(param_arrays(pg), KE)) / KE
                - 1.0)
        if best is None or e < best["transparency_error"]:
            best = {**g, "kc2": 0.0, "transparency_error": e}
    return {"n_samples": n, "log10_box": box, "n_absolutely_stable": n_ok,
            "max_kc1_absolutely_stable": kc1_max, "best": best}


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
    p2 = p.with_overrides({"kc3": LOW_KC2_GAINS["kc3"], "kc4": LOW_KC2_GAINS["kc4"]})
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
                                (LOW_KC2_GAINS["kc1"], LOW_KC2_GAINS["kc2"], "chosen")])
    a2.set_title(f"proposed, kc3={LOW_KC2_GAINS['kc3']:g}, kc4={LOW_KC2_GAINS['kc4']:g}",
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

Batched closed-loop eigenvalues ({n}×{n} grids) and Llewellyn's criterion on 150
frequencies per point (0.01–10⁴ rad/s, no refinement, no asymptote): the "absolutely
stable" fractions below are a **grid screen**, an upper bound of the all-ω verdict
(the passivity and gain-tradeoff figures: with kc2 > 0 every set failed above the
grid). Over (kc3, kc4) with the paper's kc1 = kc2 = 5000:
stable fraction {m1.stable_fraction:.3f}, screen-passing fraction
{summary['kc3_kc4']['absolutely_stable_fraction']:.3f} — no choice of the slave gains alone
passes even the screen at the paper's kc2 = 5000 N·s/m. The
spring-loaded loop is unstable only for a stiff, underdamped actuator loop (large kc3,
small kc4). Over (kc1, kc2) with kc3 = {LOW_KC2_GAINS['kc3']:g}, kc4 = {LOW_KC2_GAINS['kc4']:g}:
screen-passing fraction {summary['kc1_kc2']['absolutely_stable_fraction']:.3f},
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
    slow_delay = {c: rate_stability_threshold(p, ke=KE, controller=c, delay_s=0.0005)
                  for c in CONTROLLERS}
    pp = p.with_overrides(LOW_KC2_GAINS)
    slow_passive = {c: rate_stability_threshold(pp, ke=KE, controller=c)
                    for c in ("proposed", "feedforward")}
    # simulation on both sides of the slowest stable rate (proposed, ke = 500 N/m)
    sim = {}
    for c in ("proposed", "conventional"):
        r0 = slow[c]
        inside, be = diverges(
            LoopSpec.from_options(p, controller=c, rate_hz=1.05 * r0), KE, duration_s=1.0
        )
        outside, _ = diverges(
            LoopSpec.from_options(p, controller=c, rate_hz=0.95 * r0), KE, duration_s=1.0
        )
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
        "slowest_stable_rate_hz_ke500_delay0p5ms": {c: _jf(v) for c, v in slow_delay.items()},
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
With the low-kc2 gains {LOW_KC2_GAINS}: proposed {_fmt(slow_passive['proposed'], 5)} Hz,
feed-forward {_fmt(slow_passive['feedforward'], 5)} Hz. A 0.5 ms delay (whole
samples at every rate shown) lowers the proposed loop's limit to
{_fmt(lim1.ke_max_N_per_m['proposed'][-1])} N/m at {rates[-1]:g} Hz (from
{_fmt(lim0.ke_max_N_per_m['proposed'][-1])} N/m) and makes it unstable below
{_fmt(_first_stable(rates, lim1.ke_max_N_per_m['proposed']))} Hz; the conventional loop
needs {_fmt(_first_stable(rates, lim1.ke_max_N_per_m['conventional']))} Hz with it.
With that delay and ke = {KE:g} N/m the slowest stable rate is proposed
{_fmt(slow_delay['proposed'], 5)} Hz, conventional {_fmt(slow_delay['conventional'], 5)} Hz,
feed-forward {_fmt(slow_delay['feedforward'], 5)} Hz (tested at the rates N/0.5 ms where
the delay is a whole number N ≤ 50 of periods: the smallest from which all larger ones
are stable; in between, rounding the delay up to whole periods destabilises a
saw-tooth of rates).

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
            kt, ratio, be = steady_stiffness(LoopSpec.from_options(p, controller=c), ke)
            checks.append({"site_m": float(x), "ke_N_per_m": ke, "controller": c,
                           "kt_sim_N_per_m": kt,
                           "kt_formula_N_per_m": float(
                               get_linear_controller(c).kt_formula(param_arrays(p), ke)),
                           "backend": be})
    soft = palpation(p, InclusionTissue(r.tissue.background, 0.4 * r.tissue.background),
                     sites=[0.0])
    summary = {
        "softer_inclusion": {"inclusion_N_per_m": soft.tissue.inclusion,
                             "felt_contrast": soft.felt_contrast,
                             "detectable": soft.detectable,
                             "max_detectable_soft_ratio": soft.max_detectable_soft_ratio},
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
paper's ref. [10]). Method: felt stiffness kt from the linear model at steady state
(exact, equal to the closed forms); detectable when |kt(ki)/kt(kb) − 1| reaches the
threshold, for a harder or a softer inclusion. A softer inclusion of
{soft.tissue.inclusion:g} N/m is felt at """ + ", ".join(
    f"{c} {soft.felt_contrast[c]:+.3f} ({'detectable' if soft.detectable[c] else 'not detectable'})"
    for c in soft.felt_contrast) + f""". The threshold itself is the one
uncertain number (Jones & Hunter's 23 %; 19–34 % in the companion viscosity study).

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
    sims = {
        c: steady_stiffness(LoopSpec.from_options(p, controller=c), KE)
        for c in ("proposed", "feedforward")
    }
    ab = {
        c: absolute_stability(LoopSpec.from_options(p, controller=c))
        for c in ("proposed", "feedforward")
    }
    abg = absolute_stability(
        LoopSpec.from_options(p.with_overrides(LOW_KC2_GAINS), controller="feedforward")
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
