"""``flexteleop stiffness``: transmitted stiffness of the 1-DOF teleoperator.

Sets the closed form (conventions.md, flexteleop.onedof.analysis.steady_state) beside a
simulation that holds a constant operator force until steady state.
"""

from __future__ import annotations

import click

from flexteleop._validation import check_positive
from flexteleop.cli._callback_progress import callback_progress
from flexteleop.cli._common import emit_json, parse_assignments
from flexteleop.cli._options import delay_option, json_option, option, rate_option
from flexteleop.errors import ParameterError, UnknownNameError
from flexteleop.onedof.analysis.steady_state import (
    analytic_steady_state,
    linear_steady_state,
    measured_stiffness,
)
from flexteleop.onedof.controllers.base import get_controller_class
from flexteleop.onedof.environment import LinearSpring
from flexteleop.onedof.params import PAPER_PARAMETER_NAMES, TeleoperatorParams
from flexteleop.onedof.spec import LoopSpec


@click.command()
@click.option("--controller", default="proposed", show_default=True,
              help="Controller: a registered name (proposed, conventional, feedforward) or "
                   "your own class as package.module:ClassName.")
@click.option("--param", "params", multiple=True, metavar="NAME=VALUE",
              help="Override a parameter (SI): m, c, m1, c1, m2, c2, kl, ke, kc1..kc4. "
                   "Repeatable.")
@rate_option("Simulate the digital controller at this rate (Hz); default continuous.")
@delay_option("Communication delay (s), a whole number of periods (digital only).")
@click.option("--derivative", default="exact", show_default=True,
              help="Continuous proposed controller: exact | filtered q̇d1.")
@option("--force-N", "force_n", aliases=("--force-n",), library_names=("force_N",),
        type=float, default=1.0, show_default=True,
        help="Constant operator force held during the simulation (N).")
@json_option("Print one JSON object.")
def stiffness(controller: str, params: tuple[str, ...], rate_hz: float | None, delay_s: float,
              derivative: str, force_n: float, as_json: bool) -> None:
    """Analytic vs simulated transmitted stiffness kt = fh/p (spring environment ke)."""
    get_controller_class(controller)
    overrides = parse_assignments(params)
    for name in overrides:
        if name not in PAPER_PARAMETER_NAMES:
            raise UnknownNameError("parameter", name, PAPER_PARAMETER_NAMES)
    ke = overrides.pop("ke", 500.0)
    p = TeleoperatorParams.paper().with_overrides(overrides)
    env = LinearSpring(ke)
    if rate_hz is not None:
        rate_hz = check_positive("--rate-Hz", rate_hz)
    try:
        ss = analytic_steady_state(p, env.ke, controller)
        method = "closed form"
    except ParameterError:
        ss = linear_steady_state(p, env.ke, controller)
        method = "linear steady state"
    with callback_progress("simulating to steady state") as cb:
        spec = LoopSpec.from_options(p, controller=controller, rate_hz=rate_hz,
                                     delay_s=delay_s, derivative=derivative, environment=env)
        ms = measured_stiffness(spec, force_N=force_n, progress=cb)
    out = {
        "controller": controller,
        "rate_hz": rate_hz,
        "analytic_N_per_m": ss.kt_N_per_m,
        "simulated_N_per_m": ms.kt_N_per_m,
        "force_ratio": ms.force_ratio,
        "analytic_force_ratio": ss.force_ratio,
        "relative_difference": ms.kt_N_per_m / ss.kt_N_per_m - 1.0,
        "analytic_method": method,
        "simulated_duration_s": ms.duration_s,
        "params": {**p.as_dict(), "ke": env.ke},
    }
    if as_json:
        emit_json(out)
        return
    mode = "continuous" if rate_hz is None else f"digital {rate_hz:g} Hz"
    click.echo(f"controller        {controller} ({mode})")
    click.echo(f"environment       spring ke = {env.ke:g} N/m")
    click.echo(f"kt analytic       {ss.kt_N_per_m:.6g} N/m ({method})")
    click.echo(f"kt simulated      {ms.kt_N_per_m:.6g} N/m "
               f"(relative difference {out['relative_difference']:.2e})")
    click.echo(f"force ratio       {ms.force_ratio:.6g} simulated, {ss.force_ratio:.6g} analytic "
               "(fh / -fe)")
