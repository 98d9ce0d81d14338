"""A progress bar driven by a ``callback(fraction)`` (for library functions that take one)."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

from flexteleop.cli._common import is_quiet

__all__ = ["callback_progress"]


@contextlib.contextmanager
def callback_progress(description: str) -> Iterator[Callable[[float], None] | None]:
    """Yield ``callback(fraction)`` updating a rich bar on stderr, or None if ``--quiet``."""
    if is_quiet():
        yield None
        return
    from rich.console import Console
    from rich.progress import Progress

    with Progress(console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(description, total=1.0)

        def update(fraction: float) -> None:
            bar.update(task, completed=min(max(fraction, 0.0), 1.0))

        yield update
