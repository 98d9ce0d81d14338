"""``flexteleop serve SCENARIO``: run a scenario's controller and slave against a network master.

The master connects over UDP (CRTK messages, ``docs/devices.md``). The scenario, the
System that serves it and the rate are checked before the port is bound. The log is
written completely even when the run is stopped with Ctrl-C or SIGTERM (the loop stops
at the end of a tick, then the files are written atomically); the command then says what
it kept in one line and exits 130 (SIGINT) or 143 (SIGTERM).
"""

from __future__ import annotations

import sys
import threading
import warnings
from pathlib import Path

import click

from flexteleop.cli._common import cli_provenance, emit_json, exit_after_signal, signals_stop
from flexteleop.cli._options import json_option, option, rate_option


@click.command("serve")
@click.argument("scenario")
@click.option("--listen", default="127.0.0.1:47000", show_default=True,
              help="HOST:PORT to bind (port 0: any free port; the bound one is printed).")
@click.option("--allow-remote", is_flag=True,
              help="Allow a non-loopback --listen address (a warning is printed).")
@click.option("--duration-s", type=float, default=None,
              help="Loop time, s [default: the scenario's duration_s].")
@rate_option("Controller rate, Hz [default: the scenario's; required if continuous].")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Write serve_<file>_log.csv/.npz, _events.csv and _summary.json here.")
@json_option("Print the summary as JSON.")
@click.option("--watchdog-ms", type=float, default=30.0, show_default=True,
              help="FAULT after this long without a valid master message, ms.")
@option("--max-force-N", "max_force_n", aliases=("--max-force-n",), type=float, default=10.0,
        show_default=True, library_names=("max_master_force_N",),
        help="Limit of the force sent to the master, N.")
@click.option("--overrun-streak", type=int, default=20, show_default=True,
              help="Deadline misses in a row that make a FAULT.")
@click.option("--until-disabled", is_flag=True,
              help="End when the master sends 'disable' after having enabled.")
@click.option("--cpu", type=int, default=None, help="Pin to this CPU where allowed.")
@click.option("--rt-priority", type=int, default=None,
              help="Ask for SCHED_FIFO at this priority where allowed.")
def serve(scenario: str, listen: str, allow_remote: bool, duration_s: float | None,
          rate_hz: float | None, out_dir: str | None, as_json: bool, watchdog_ms: float,
          max_force_n: float, overrun_streak: int, until_disabled: bool, cpu: int | None,
          rt_priority: int | None) -> None:
    """Serve SCENARIO (a shipped name or a TOML file) to a master device over UDP."""
    from flexteleop.runtime.devices.udp import NonLoopbackWarning, UdpEndpoint, parse_address
    from flexteleop.runtime.safety import SafetyConfig
    from flexteleop.runtime.server import serve as run_server
    from flexteleop.scenarios import load_scenario
    from flexteleop.scenarios._reader import recording_scenario_reads

    if out_dir is not None:
        from flexteleop.files import check_output_dir

        check_output_dir(out_dir)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonLoopbackWarning)
        host, port = parse_address(listen, allow_remote=allow_remote)
    for w in caught:
        click.echo(f"warning: {w.message}", err=True)
    config = SafetyConfig(watchdog_s=watchdog_ms * 1e-3, max_master_force_N=max_force_n,
                          overrun_streak=overrun_streak)
    from flexteleop._validation import check_positive
    from flexteleop.core.system import check_served_rate
    from flexteleop.runtime.server import check_served

    # everything is checked before the port is bound: the option, the scenario (and its
    # robot), the System that serves it and the rate it is served at
    if rate_hz is not None:
        check_served_rate(rate_hz)
    with recording_scenario_reads() as reads:
        sc = load_scenario(scenario)
    check_served(sc, rate_hz)
    duration = sc.duration_s if duration_s is None else duration_s
    check_positive("duration_s", duration)
    stop = threading.Event()
    # handlers first: a signal at any time from now on is a safe stop with a full log
    with signals_stop(stop) as signals:
        with UdpEndpoint(host, port) as ep:
            h, p = ep.address
            click.echo(f"listening on {h}:{p}", err=True)
            sys.stderr.flush()
            run = run_server(sc, ep, duration_s=duration, rate_hz=rate_hz, config=config,
                             cpu=cpu, realtime_priority=rt_priority,
                             until_disabled=until_disabled, handle_signals=False,
                             stop_event=stop)
    kept = "the summary on stdout (no --out, no log written)"
    if out_dir is not None:
        prov = cli_provenance(scenario=reads[0] if reads else None)
        # named after the command and the input file (docs/outputs.md, "Names")
        stem = f"serve_{Path(scenario).name.removesuffix('.toml')}"
        paths = run.save(out_dir, stem, prov)
        kept = f"the complete log of {run.loop.ticks} ticks in {out_dir} ({len(paths)} files)"
        for path in paths:
            if not as_json:
                click.echo(f"wrote {path}", err=True)
    s = run.summary
    if as_json:
        emit_json(s)
    else:
        click.echo(
            f"{sc.name}: {s['ticks']} ticks at {s['rate_hz']:g} Hz (achieved "
            f"{s['achieved_rate_hz']:g} Hz), period p99 {s['period_us']['p99']:.1f} us, "
            f"max {s['period_us']['max']:.1f} us, {s['deadline_misses']} deadline misses; "
            f"{s['messages']['received']} messages, "
            f"{sum(s['messages']['dropped'].values())} dropped; "
            f"{len(s['faults'])} faults; final state {s['state']} ({run.stop_reason})")
    if signals:
        exit_after_signal(signals[0], kept)
