"""``flexteleop analyze``: transparency, passivity, stability maps and palpation (1-DOF).

Continuous-time controller unless ``--rate-Hz`` selects the digital one (then
``--delay-s`` must be a whole number of periods). ``--param NAME=VALUE`` overrides a
paper parameter (``m, c, m1, c1, m2, c2, kl, kc1..kc4``; ``ke`` and ``be`` are the
environment's). ``--out DIR`` writes a PNG and the CSV data behind it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click
import numpy as np

from flexteleop._validation import check_nonnegative, check_positive
from flexteleop.cli._callback_progress import callback_progress
from flexteleop.cli._common import (
    check_out,
    cli_provenance,
    emit_json,
    is_quiet,
    parse_assignments,
    png_bytes,
)
from flexteleop.cli._options import (
    delay_option,
    json_option,
    option,
    plot_out_option,
    rate_option,
)
from flexteleop.errors import ParameterError
from flexteleop.onedof.spec import LoopSpec


def _spec(p: Any, controller: str, rate_hz: float | None, delay_s: float, derivative: str,
          tau_d_s: float) -> LoopSpec:
    # The one place the CLI's loose options become a validated loop specification.
    return LoopSpec.from_options(p, controller=controller, rate_hz=rate_hz, delay_s=delay_s,
                                 derivative=derivative, tau_d_s=tau_d_s)


def _builtin_controllers() -> tuple[str, ...]:
    # The default comparison set: the controllers that ship with flexteleop.
    from flexteleop.onedof.controllers import CONTROLLERS

    return tuple(n for n, c in CONTROLLERS.items() if c.__module__.startswith("flexteleop."))


def _controller_help() -> str:
    from flexteleop.onedof.controllers import CONTROLLERS

    return (f"Controller: {', '.join(CONTROLLERS)}, or a class of your own as "
            "package.module:ClassName.")


def _timing(rate_hz: float | None, delay_s: float) -> None:
    """Check --rate-Hz and --delay-s before they are used to pick defaults."""
    if rate_hz is not None:
        check_positive("--rate-Hz", rate_hz)
    check_nonnegative("--delay-s", delay_s)


def _setup(params: tuple[str, ...]) -> tuple[Any, float, float]:
    from flexteleop.onedof import TeleoperatorParams

    ov = parse_assignments(params)
    ke = ov.pop("ke", 500.0)
    be = ov.pop("be", 0.0)
    return TeleoperatorParams.paper().with_overrides(ov), ke, be


def _common(fn: Callable[..., Any]) -> Callable[..., Any]:
    opts = [
        click.option("--controller", default="proposed", show_default=True,
                     help=_controller_help()),
        click.option("--param", "params", multiple=True, metavar="NAME=VALUE",
                     help="Override a parameter (paper names, SI; ke, be: environment)."),
        rate_option("Digital controller rate, Hz (default: continuous time)."),
        delay_option("Communication delay, s."),
        click.option("--derivative", type=click.Choice(["exact", "filtered"]),
                     default="exact", show_default=True, help="Continuous-time form of dfm/dt."),
        click.option("--tau-d-s", type=float, default=1e-3, show_default=True,
                     help="Filtered-derivative time constant, s."),
        json_option(),
        plot_out_option(),
    ]
    for o in reversed(opts):
        fn = o(fn)
    return fn


def _omega_options(n_omega: int) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """``--omega-min-rad-s``, ``--omega-max-rad-s`` (rad/s) and ``--n-omega`` (default
    ``n_omega``) of a command over a frequency grid."""
    opts = [
        option("--omega-min-rad-s", "omega_min", aliases=("--omega-min",), type=float,
               default=None, help="Lowest frequency, rad/s."),
        option("--omega-max-rad-s", "omega_max", aliases=("--omega-max",), type=float,
               default=None, help="Highest frequency, rad/s."),
        click.option("--n-omega", type=int, default=n_omega, show_default=True,
                     help="Grid points."),
    ]

    def add(fn: Callable[..., Any]) -> Callable[..., Any]:
        for o in reversed(opts):
            fn = o(fn)
        return fn

    return add


def _check_tau(derivative: str) -> None:
    """``--tau-d-s`` given on the command line without ``--derivative filtered``: refused."""
    from click.core import ParameterSource

    ctx = click.get_current_context()
    if derivative != "filtered" and \
            ctx.get_parameter_source("tau_d_s") == ParameterSource.COMMANDLINE:
        raise ParameterError("--tau-d-s", "applies only with --derivative filtered")


class _Pending:
    """A plot and its table, staged until the JSON data of the sidecar is known."""

    def __init__(self, out: Path, name: str, fig: Any, table: dict[str, Any]) -> None:
        self.out, self.name, self.fig, self.table = out, name, fig, table


def _write(out: Path | None, name: str, fig: Any, table: dict[str, Any]) -> _Pending | None:
    # named after the command (analyze_palpation.*), never like `run palpation`'s files
    return None if out is None else _Pending(out, f"analyze_{name}", fig, table)


def _commit(pending: _Pending | None, data: dict[str, Any]) -> None:
    """Write ``analyze_<name>.png``, ``.csv`` and last the sidecar ``.json`` (the data
    and the provenance block) as one group."""
    if pending is None:
        return
    from flexteleop.files import FileSet, csv_text, dumps_json

    stem = pending.out / pending.name
    names = [f"{pending.name}{sfx}" for sfx in (".png", ".csv", ".json")]
    prov = cli_provenance(files=names)
    files = FileSet()
    files.add_bytes(stem.with_suffix(".png"), png_bytes(pending.fig, prov))
    files.add_text(stem.with_suffix(".csv"), csv_text(pending.table))
    files.add_text(stem.with_suffix(".json"), dumps_json({**data, "provenance": prov}))
    files.commit()
    if not is_quiet():
        click.echo(f"wrote {stem}.png, .csv and .json", err=True)


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@click.group()
def analyze() -> None:
    """Frequency-domain and stability analysis of the 1-DOF teleoperator."""


@analyze.command()
@_common
@_omega_options(n_omega=400)
@option("--tolerance-dB", "tolerance_db", aliases=("--tolerance-db",), type=float, default=3.0,
        show_default=True,
        help="Band for the transparency bandwidth, dB.")
def transparency(controller: str, params: tuple[str, ...], rate_hz: float | None,
                 delay_s: float, derivative: str, tau_d_s: float, as_json: bool,
                 out: Path | None, omega_min: float | None, omega_max: float | None,
                 n_omega: int, tolerance_db: float) -> None:
    """Transmitted impedance |Zt| = |fh/p|, ratio Zt/Ze and the transparency bandwidth."""
    _check_tau(derivative)
    from flexteleop.onedof.analysis.passivity import default_omega_range, frequency_grid
    from flexteleop.onedof.analysis.transparency import transparency as run

    _timing(rate_hz, delay_s)
    check_out(out)
    pending: _Pending | None = None
    p, ke, be = _setup(params)
    lo, hi = default_omega_range(rate_hz)
    w = frequency_grid(omega_min or lo, omega_max or hi, n_omega)
    r = run(_spec(p, controller, rate_hz, delay_s, derivative, tau_d_s), ke=ke, be=be, omega=w,
            tolerance_db=tolerance_db)
    if out is not None:
        from flexteleop.plotting.onedof_analysis import plot_transparency

        fig = plot_transparency([r])[0].figure
        pending = _write(out, "transparency", fig, {
            "omega_rad_s": r.omega_rad_s, "zt_magnitude_N_per_m": np.abs(r.zt_N_per_m),
            "ratio_magnitude_dB": r.ratio_db, "ratio_phase_deg": r.phase_deg})
    data = {
        "controller": controller, "rate_hz": rate_hz, "delay_s": delay_s,
        "ke_N_per_m": ke, "be_Ns_per_m": be,
        "kt_dc_N_per_m": r.kt_dc_N_per_m, "ratio_dc": r.ratio_dc,
        "bandwidth_rad_s": r.bandwidth_rad_s, "bandwidth_within_grid": r.bandwidth_within_grid,
        "tolerance_dB": r.tolerance_db, "stable": r.stable,
        "omega_rad_s": r.omega_rad_s, "zt_magnitude_N_per_m": np.abs(r.zt_N_per_m),
        "zt_phase_deg": np.degrees(np.unwrap(np.angle(r.zt_N_per_m))),
        "ratio_magnitude_dB": r.ratio_db, "ratio_phase_deg": r.phase_deg,
    }
    _commit(pending, data)
    if as_json:
        emit_json(data)
    else:
        click.echo(f"{controller}: kt(0) = {r.kt_dc_N_per_m:.6g} N/m (ke = {ke:g} N/m, "
                   f"ratio {r.ratio_dc:.4g}); transparency bandwidth "
                   f"{r.bandwidth_rad_s:.4g} rad/s (±{tolerance_db:g} dB); stable: {r.stable}")


@analyze.command()
@_common
@_omega_options(n_omega=600)
def passivity(controller: str, params: tuple[str, ...], rate_hz: float | None,
              delay_s: float, derivative: str, tau_d_s: float, as_json: bool,
              out: Path | None, omega_min: float | None, omega_max: float | None,
              n_omega: int) -> None:
    """Llewellyn's absolute stability criterion (eta) of the teleoperator two-port."""
    _check_tau(derivative)
    from flexteleop.onedof.analysis.passivity import absolute_stability

    _timing(rate_hz, delay_s)
    check_out(out)
    pending: _Pending | None = None
    p, _, _ = _setup(params)
    r = absolute_stability(_spec(p, controller, rate_hz, delay_s, derivative, tau_d_s),
                           omega_min=omega_min, omega_max=omega_max, n_omega=n_omega)
    if out is not None:
        from flexteleop.plotting.onedof_analysis import plot_eta

        fig = plot_eta([r])[0].figure
        pending = _write(out, "passivity", fig, {
            "omega_rad_s": r.omega_rad_s, "eta_1": r.eta,
            "re_y11_over_abs_1": r.re_y11 / np.abs(r.y11),
            "re_y22_over_abs_1": r.re_y22 / np.abs(r.y22),
            "eta_resolved_bool": r.eta_resolved})
    data = {
        "controller": controller, "rate_hz": rate_hz, "delay_s": delay_s,
        "immittance": "admittance Y: [dp/dt, dq2/dt] = Y [fh, fe]",
        "absolutely_stable": r.absolutely_stable, "open_port_stable": r.open_port_stable,
        "passive": r.passive, "min_eta": r.min_eta,
        "omega_min_eta_rad_s": _finite(r.omega_min_eta_rad_s),
        "violations": [[a, _finite(b)] for a, b in r.violations], "notes": r.notes,
        "method": r.method,
        "verdict_range_rad_s": [r.verdict_range_rad_s[0], _finite(r.verdict_range_rad_s[1])],
        "note_null": "null frequency: infinity (a band open to the top, or the infimum of "
                     "eta reached as w -> inf)",
        "omega_rad_s": r.omega_rad_s, "eta": r.eta, "eta_resolved": r.eta_resolved,
        "re_y11_m_per_Ns": r.re_y11, "re_y22_m_per_Ns": r.re_y22,
    }
    _commit(pending, data)
    if as_json:
        emit_json(data)
    else:
        bands = ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in r.violations) or "none"
        lo_v, hi_v = r.verdict_range_rad_s
        click.echo(f"{controller}: absolutely stable: {r.absolutely_stable} (open-port "
                   f"stable: {r.open_port_stable}); min eta = {r.min_eta:.4g} at "
                   f"{r.omega_min_eta_rad_s:.4g} rad/s; violations (rad/s): {bands}; "
                   f"verdict for w in [{lo_v:.4g}, {hi_v:.4g}] rad/s ({r.method})")


def _range(text: str, name: str) -> tuple[float, float]:
    from flexteleop.cli._common import parse_vector

    lo, hi = parse_vector(name, text, 2)
    if not 0.0 < lo < hi:
        raise ParameterError(name, f"must be 0 < low < high, got {text!r}")
    return float(lo), float(hi)


@analyze.command("stability-map")
@_common
@click.option("--x", "x_name", default="kc3", show_default=True, help="Horizontal parameter.")
@click.option("--x-range", default="10,1e5", show_default=True, help="LOW,HIGH (log axis).")
@click.option("--y", "y_name", default="kc4", show_default=True, help="Vertical parameter.")
@click.option("--y-range", default="1,1e5", show_default=True, help="LOW,HIGH (log axis).")
@click.option("--n", "n_points", type=int, default=100, show_default=True,
              help="Points per axis.")
@click.option("--no-absolute", is_flag=True, help="Skip Llewellyn's criterion (faster).")
@click.option("--n-omega", type=int, default=200, show_default=True,
              help="Frequencies for the absolute-stability map.")
def stability_map(controller: str, params: tuple[str, ...], rate_hz: float | None,
                  delay_s: float, derivative: str, tau_d_s: float, as_json: bool,
                  out: Path | None, x_name: str, x_range: str, y_name: str, y_range: str,
                  n_points: int, no_absolute: bool, n_omega: int) -> None:
    """Stable / absolutely stable regions over two parameters (e.g. kc3, kc4 or kc1, ke)."""
    _check_tau(derivative)
    from flexteleop.onedof.analysis.stability import stability_map as run

    if n_points < 2:
        raise ParameterError("--n", f"must be >= 2, got {n_points}")
    _timing(rate_hz, delay_s)
    check_out(out)
    pending: _Pending | None = None
    p, ke, be = _setup(params)
    xlo, xhi = _range(x_range, "--x-range")
    ylo, yhi = _range(y_range, "--y-range")
    xs = np.logspace(math.log10(xlo), math.log10(xhi), n_points)
    ys = np.logspace(math.log10(ylo), math.log10(yhi), n_points)
    with callback_progress("stability map") as cb:
        m = run(_spec(p, controller, rate_hz, delay_s, derivative, tau_d_s), (x_name, xs),
                (y_name, ys), ke=ke, be=be, absolute=not no_absolute, n_omega=n_omega,
                progress=cb)
    X, Y = np.meshgrid(m.x_values, m.y_values)
    table: dict[str, Any] = {
        f"{x_name}_{_unit(x_name)}": X.ravel(), f"{y_name}_{_unit(y_name)}": Y.ravel(),
        "stable_bool": m.stable.ravel(),
        ("spectral_abscissa_rad_s" if rate_hz is None else "spectral_radius_1"): m.margin.ravel()}
    if m.absolutely_stable is not None and m.min_eta is not None:
        table["absolutely_stable_bool"] = m.absolutely_stable.ravel()
        table["min_eta_1"] = m.min_eta.ravel()
    if out is not None:
        from flexteleop.plotting.onedof_analysis import plot_stability_map

        pending = _write(out, "stability_map", plot_stability_map(m)[0].figure, table)
    data = {
        "controller": controller, "rate_hz": rate_hz, "delay_s": delay_s,
        "ke_N_per_m": ke, "x_name": x_name, "x_values": m.x_values, "y_name": y_name,
        "y_values": m.y_values, "stable": m.stable.tolist(),
        "absolutely_stable": None if m.absolutely_stable is None
        else m.absolutely_stable.tolist(),
        "stable_fraction": m.stable_fraction,
        "absolutely_stable_fraction": None if m.absolutely_stable is None
        else float(m.absolutely_stable.mean()),
    }
    _commit(pending, data)
    if as_json:
        emit_json(data)
    else:
        abs_f = "n/a" if m.absolutely_stable is None else f"{m.absolutely_stable.mean():.3f}"
        click.echo(f"{controller}: stable fraction {m.stable_fraction:.3f}, absolutely "
                   f"stable fraction {abs_f} (grid screen of eta, not an all-frequency "
                   f"verdict: use 'analyze passivity') over {x_name} x {y_name} "
                   f"({n_points}x{n_points})")


def _unit(name: str) -> str:
    if name in ("kc1", "kc3", "kl", "ke"):
        return "N_per_m"
    if name in ("m", "m1", "m2"):
        return "kg"
    return "Ns_per_m"


@analyze.command("digital-stability")
@click.option("--controller", "controllers", multiple=True,
              help="Controller(s) (default: all three).")
@click.option("--param", "params", multiple=True, metavar="NAME=VALUE",
              help="Override a parameter (paper names, SI; ke: environment).")
@option("--rates-Hz", "rates_hz", aliases=("--rates-hz",),
        default="1000,2000,5000,10000,20000,50000", show_default=True,
        help="Comma-separated controller rates, Hz.")
@delay_option("Communication delay, s (whole periods at every rate).")
@json_option()
@plot_out_option()
def digital_stability(controllers: tuple[str, ...], params: tuple[str, ...], rates_hz: str,
                      delay_s: float, as_json: bool, out: Path | None) -> None:
    """Largest stable environment stiffness vs controller rate; slowest stable rate."""
    from flexteleop.onedof.analysis.stability import (
        rate_stability_threshold,
        stiffness_limit_vs_rate,
    )

    check_out(out)
    pending: _Pending | None = None
    p, ke, be = _setup(params)
    try:
        rates = [float(v) for v in rates_hz.split(",")]
    except ValueError:
        raise ParameterError("--rates-Hz", f"expected comma-separated numbers, got {rates_hz!r}"
                             ) from None
    rates = [check_positive("--rates-Hz", r) for r in rates]
    check_nonnegative("--delay-s", delay_s)
    names = controllers or _builtin_controllers()
    # A delay that is no whole number of periods at some rate acts as the next whole
    # number (a sample arriving between ticks is used at the next one); reported below.
    with callback_progress("stiffness limits") as cb:
        lim = stiffness_limit_vs_rate(p, rates, controllers=tuple(names), delay_s=delay_s,
                                      progress=cb, delay_rounding="up")
    slow = {c: rate_stability_threshold(p, ke=ke, be=be, controller=c, delay_s=delay_s)
            for c in names}
    eff = lim.effective_delay_s if lim.effective_delay_s is not None else np.zeros(len(rates))
    if out is not None:
        from flexteleop.plotting.onedof_analysis import plot_stiffness_limit

        table = {"rate_Hz": lim.rate_hz}
        for c, v in lim.ke_max_N_per_m.items():
            table[f"ke_max_{c}_N_per_m"] = np.where(np.isfinite(v), v, lim.ke_range[1])
        pending = _write(out, "digital_stability", plot_stiffness_limit([lim])[0].figure, table)
    data = {
        "rate_hz": lim.rate_hz, "delay_s": delay_s, "ke_range_N_per_m": list(lim.ke_range),
        "ke_max_N_per_m": {c: [_finite(x) for x in v] for c, v in lim.ke_max_N_per_m.items()},
        "continuous_ke_max_N_per_m": {c: _finite(v) for c, v in
                                      lim.continuous_ke_max_N_per_m.items()},
        "effective_delay_s": [float(x) for x in eff],
        "slowest_stable_rate_hz": {c: _finite(v) for c, v in slow.items()},
        "slowest_stable_rate_ke_N_per_m": ke,
        "slowest_stable_rate_method": (
            "no delay: log scan 50 Hz-1 MHz + bisection" if delay_s == 0.0 else
            "rates N/delay_s (delay a whole number N of periods, N <= 50): the smallest "
            "from which all larger ones are stable"),
        "note": "null: stable up to the top of ke_range (or unstable at every rate scanned); "
                "effective_delay_s: delay_s rounded up to whole periods at each rate",
    }
    _commit(pending, data)
    if as_json:
        emit_json(data)
    else:
        if delay_s > 0.0:
            click.echo("delay per rate (whole periods, rounded up): " + ", ".join(
                f"{r:g} Hz: {d * 1e3:.4g} ms" for r, d in zip(lim.rate_hz, eff, strict=True)))
        for c in names:
            vals = ", ".join(f"{r:g} Hz: {v:.4g}" for r, v in
                             zip(lim.rate_hz, lim.ke_max_N_per_m[c], strict=True))
            where = "" if delay_s == 0.0 else f" with a {delay_s:g} s delay"
            click.echo(f"{c}: largest stable ke (N/m) {vals}; slowest stable rate at ke = "
                       f"{ke:g} N/m{where}: {slow[c]:.5g} Hz")


@analyze.command()
@click.option("--controller", "controllers", multiple=True,
              help="Controller(s) (default: all three).")
@click.option("--param", "params", multiple=True, metavar="NAME=VALUE",
              help="Override a teleoperator parameter (paper names, SI).")
@option("--background-N-per-m", "background", aliases=("--background",),
        type=float, default=500.0, show_default=True,
        help="Background tissue stiffness, N/m.")
@option("--inclusion-N-per-m", "inclusion", aliases=("--inclusion",),
        type=float, default=1000.0, show_default=True,
        help="Peak stiffness over the inclusion, N/m.")
@option("--radius-m", "radius", aliases=("--radius",),
        type=float, default=0.005, show_default=True,
        help="Inclusion half-width, m.")
@option("--center-m", "center", aliases=("--center",),
        type=float, default=0.0, show_default=True,
        help="Inclusion centre on the surface, m.")
@click.option("--profile", type=click.Choice(["gaussian", "flat-top"]), default="gaussian",
              show_default=True)
@click.option("--n-sites", type=int, default=41, show_default=True,
              help="Palpation sites over ±4 radii.")
@click.option("--weber-fraction", type=float, default=0.23, show_default=True,
              help="Stiffness discrimination threshold (Jones & Hunter 1990: 0.23).")
@json_option()
@plot_out_option()
def palpation(controllers: tuple[str, ...], params: tuple[str, ...], background: float,
              inclusion: float, radius: float, center: float, profile: str, n_sites: int,
              weber_fraction: float, as_json: bool, out: Path | None) -> None:
    """Felt stiffness across a tissue with a stiff inclusion; is it detectable?"""
    from flexteleop.onedof.analysis.palpation import InclusionTissue
    from flexteleop.onedof.analysis.palpation import palpation as run

    check_out(out)
    pending: _Pending | None = None
    p, _, _ = _setup(params)
    if n_sites < 1:
        raise ParameterError("--n-sites", f"must be >= 1, got {n_sites}")
    tissue = InclusionTissue(background, inclusion, center, radius, profile)  # type: ignore[arg-type]
    sites = center + radius * np.linspace(-4.0, 4.0, n_sites)
    r = run(p, tissue, sites, controllers=tuple(controllers or _builtin_controllers()),
            weber_fraction=weber_fraction)
    if out is not None:
        from flexteleop.plotting.onedof_analysis import plot_palpation

        table = {"site_m": r.sites_m, "ke_N_per_m": r.ke_N_per_m}
        for c, v in r.kt_N_per_m.items():
            table[f"kt_{c}_N_per_m"] = v
        pending = _write(out, "palpation", plot_palpation(r)[0].figure, table)
    data = {
        "tissue": {"background_N_per_m": background, "inclusion_N_per_m": inclusion,
                   "radius_m": radius, "center_m": center, "profile": profile},
        "weber_fraction": r.weber_fraction, "tissue_contrast": r.tissue_contrast,
        "felt_contrast": r.felt_contrast, "detectable": r.detectable,
        "felt_direction": r.felt_direction,
        "detectable_rule": "|felt_contrast| >= weber_fraction",
        "max_detectable_soft_ratio": r.max_detectable_soft_ratio,
        "kt_background_N_per_m": r.kt_background_N_per_m,
        "kt_inclusion_N_per_m": r.kt_inclusion_N_per_m,
        "min_detectable_ratio": {c: _finite(v) for c, v in r.min_detectable_ratio.items()},
        "sites_m": r.sites_m, "ke_N_per_m": r.ke_N_per_m, "kt_N_per_m": r.kt_N_per_m,
    }
    _commit(pending, data)
    if as_json:
        emit_json(data)
    else:
        for c in r.kt_N_per_m:
            verdict = (f"detectable ({r.felt_direction[c]})" if r.detectable[c]
                       else "NOT detectable")
            click.echo(f"{c}: felt contrast {r.felt_contrast[c]:+.3f} (tissue "
                       f"{r.tissue_contrast:+.3f}, threshold |contrast| >= "
                       f"{r.weber_fraction:g}) -> {verdict}")
