"""Helpers shared by the CLI subcommands: JSON output, argument parsing, progress, output
folders and provenance."""

from __future__ import annotations

import contextlib
import io
import os
import signal
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn, TypeVar

import click
import numpy as np

from flexteleop._validation import as_vector, check_finite
from flexteleop.errors import ParameterError
from flexteleop.files import check_output_dir, dumps_json, provenance

__all__ = [
    "check_out",
    "cli_parameters",
    "cli_provenance",
    "emit_json",
    "is_quiet",
    "parse_assignments",
    "parse_vector",
    "png_bytes",
    "progress",
    "signals_call",
]

T = TypeVar("T")


def emit_json(obj: Any) -> None:
    """Print ``obj`` as one JSON document on stdout (NaN/inf raise instead)."""
    click.echo(dumps_json(obj), nl=False)


def is_quiet() -> bool:
    """True when the global ``--quiet`` flag was given."""
    ctx = click.get_current_context(silent=True)
    while ctx is not None:
        if ctx.obj and ctx.obj.get("quiet"):
            return True
        ctx = ctx.parent
    return False


def parse_assignments(items: Sequence[str], option: str = "--param") -> dict[str, float]:
    """Parse ``["kl=200", "ke=1e3"]`` into ``{"kl": 200.0, "ke": 1000.0}``.

    Raises
    ------
    ParameterError
        If an item is not ``NAME=VALUE`` or its value is not a finite number.
    """
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ParameterError(option, f"expected NAME=VALUE, got {item!r}")
        out[name] = check_finite(name, value.strip())
    return out


def parse_vector(name: str, text: str, length: int) -> np.ndarray:
    """Parse ``"1,2,3"`` into a finite float vector of the given length."""
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        msg = f"expected {length} comma-separated numbers, got {text!r}"
        raise ParameterError(name, msg) from None
    if len(values) != length:
        raise ParameterError(name, f"expected {length} comma-separated numbers, got {len(values)}")
    return as_vector(name, values, length)


def progress(
    items: Iterable[T], *, total: int | None = None, description: str = "working"
) -> Iterator[T]:
    """Iterate with a rich progress bar on stderr unless ``--quiet`` was given."""
    if is_quiet():
        yield from items
        return
    from rich.console import Console
    from rich.progress import Progress

    with Progress(console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(description, total=total)
        for item in items:
            yield item
            bar.advance(task)


def check_out(out: Path | None) -> Path | None:
    """Check the ``--out`` folder before any computing (see files.check_output_dir)."""
    return None if out is None else check_output_dir(out, "--out")


def _plain(value: Any) -> Any:
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


def cli_parameters() -> dict[str, Any]:
    """The parsed parameters of the running command, by option name (``{"rate_hz": ..}``).

    The global options (``quiet``) are left out; paths become strings.
    """
    ctx = click.get_current_context(silent=True)
    if ctx is None:
        return {}
    return {k: _plain(v) for k, v in ctx.params.items()}


def cli_provenance(*, seed: int | None = None, scenario: Mapping[str, Any] | None = None,
                   files: Sequence[str] = (), parameters: Mapping[str, Any] | None = None
                   ) -> dict[str, Any]:
    """The provenance block (flexteleop.files.provenance) of the running command."""
    ctx = click.get_current_context(silent=True)
    command = ctx.command_path if ctx is not None else None
    params = cli_parameters() if parameters is None else dict(parameters)
    return provenance(command=command, parameters=params, seed=seed, scenario=scenario,
                      files=files)


def png_bytes(fig: Any, prov: Mapping[str, Any] | None = None, dpi: int = 130) -> bytes:
    """PNG bytes of a matplotlib figure; ``prov`` goes into its text chunks as JSON."""
    from flexteleop import __version__

    meta = {"Software": f"flexteleop {__version__}"}
    if prov is not None:
        meta["Description"] = dumps_json(prov)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata=meta)
    return buf.getvalue()


@contextlib.contextmanager
def signals_call(handler: Callable[[int, Any], None]) -> Iterator[None]:
    """For the duration, SIGINT and SIGTERM call ``handler(signum, frame)``; off the main
    thread (where Python cannot set a handler) the dispositions are left as they are.
    The previous handlers are restored on the way out."""
    previous: dict[int, Any] = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    except ValueError:  # not the main thread
        pass
    try:
        yield
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)


@contextlib.contextmanager
def signals_stop(event: threading.Event) -> Iterator[list[int]]:
    """For the duration, SIGINT and SIGTERM set ``event`` (a safe stop at the end of the
    current tick, so the log stays complete) instead of unwinding; yields the list of the
    signals caught, for :func:`exit_after_signal`."""
    caught: list[int] = []

    def handler(signum: int, frame: object) -> None:
        caught.append(signum)
        event.set()

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield caught
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def exit_after_signal(signum: int, kept: str) -> NoReturn:
    """One line saying what a signal-stopped command kept, and the shell's status for the
    signal: 130 after SIGINT, 143 after SIGTERM (README, docs/outputs.md)."""
    what = "interrupted (SIGINT)" if signum == signal.SIGINT else "terminated (SIGTERM)"
    click.echo(f"error: {what}; kept {kept}", err=True)
    raise click.exceptions.Exit(128 + int(signum))
