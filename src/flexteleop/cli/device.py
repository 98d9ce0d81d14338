"""``flexteleop device sim SCENARIO``: the simulated haptic device, in its own process."""

from __future__ import annotations

import threading

import click

from flexteleop.cli._common import cli_provenance, emit_json, exit_after_signal, signals_stop
from flexteleop.cli._options import rate_option


@click.group("device")
def device() -> None:
    """Master devices (the protocol: docs/devices.md)."""


@device.command("sim")
@click.argument("scenario")
@click.option("--connect", default="127.0.0.1:47000", show_default=True,
              help="HOST:PORT of flexteleop serve.")
@click.option("--allow-remote", is_flag=True, help="Allow a non-loopback server address.")
@click.option("--duration-s", type=float, default=None,
              help="s [default: the scenario's duration_s].")
@rate_option("Device rate, Hz.", default=1000.0, show_default=True)
@click.option("--no-enable", is_flag=True, help="Do not send 'enable'.")
@click.option("--silent-after-s", type=float, default=None,
              help="Stop sending after this time, s (shows the server's watchdog).")
@click.option("--sync", is_flag=True,
              help="Lock-step: advance one period per server reply (for loaded machines).")
@click.option("--out", "out_csv", type=click.Path(dir_okay=False), default=None,
              help="Write the device log here (CSV, and a JSON sidecar of the same stem).")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON summary.")
def sim(scenario: str, connect: str, allow_remote: bool, duration_s: float | None,
        rate_hz: float, no_enable: bool, silent_after_s: float | None, sync: bool,
        out_csv: str | None, as_json: bool) -> None:
    """Play SCENARIO's master (and operator) against a server over UDP."""
    import warnings

    from flexteleop.runtime.devices.sim_device import SimDevice
    from flexteleop.runtime.devices.udp import NonLoopbackWarning, UdpEndpoint, parse_address
    from flexteleop.scenarios import load_scenario
    from flexteleop.scenarios._reader import recording_scenario_reads

    if out_csv is not None:  # before the run: its folder must be writable
        from pathlib import Path

        from flexteleop.files import check_output_dir

        check_output_dir(Path(out_csv).parent)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonLoopbackWarning)
        host, port = parse_address(connect, allow_remote=allow_remote, name="connect")
    for w in caught:
        click.echo(f"warning: {w.message}", err=True)
    from flexteleop._validation import check_positive
    from flexteleop.core.system import check_served_rate, system_of

    check_served_rate(rate_hz)
    with recording_scenario_reads() as reads:
        sc = load_scenario(scenario)
    system_of(sc)  # a kind no System serves fails here, before any socket
    duration = sc.duration_s if duration_s is None else duration_s
    check_positive("duration_s", duration)
    stop = threading.Event()
    with signals_stop(stop) as signals:
        with UdpEndpoint(_local_host(host), 0) as ep:
            dev = SimDevice(sc, ep, (host, port), rate_hz=rate_hz, duration_s=duration,
                            enable=not no_enable, silent_after_s=silent_after_s, sync=sync)
            run = dev.run(should_stop=stop.is_set)
    info = {"scenario": sc.name, **run.summary()}
    kept = "the summary on stdout (no --out, no log written)"
    if out_csv is not None:
        path = run.save_csv(out_csv, cli_provenance(scenario=reads[0] if reads else None),
                            {"scenario": sc.name})
        kept = f"the device log of {info['ticks']} ticks in {path} and its JSON sidecar"
    if as_json:
        emit_json(info)
    else:
        click.echo(f"{sc.name}: {info['ticks']} ticks, sent {run.sent}, "
                   f"{run.replies} replies, server state {run.final_state}")
    if signals:
        exit_after_signal(signals[0], kept)


def _local_host(server_host: str) -> str:
    """Where the device binds: loopback for a loopback server, else every interface (a
    socket bound to loopback cannot send to another machine)."""
    from flexteleop.runtime.devices.udp import is_loopback

    v6 = ":" in server_host
    if is_loopback(server_host):
        return "::1" if v6 else "127.0.0.1"
    return "::" if v6 else "0.0.0.0"
