"""Helpers shared by the CLI subcommands: JSON output, argument parsing, progress."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import Any, TypeVar

import click
import numpy as np

from flexteleop._validation import as_vector, check_finite
from flexteleop.errors import ParameterError
from flexteleop.files import dumps_json

__all__ = [
    "emit_json",
    "is_quiet",
    "parse_assignments",
    "parse_vector",
    "progress",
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
