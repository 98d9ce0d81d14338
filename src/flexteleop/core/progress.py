"""One progress protocol for every long computation.

A long-running function takes ``progress`` (optional) and calls it with the completed
fraction in [0, 1], at least once at the end. The command line passes a rich progress
bar (``cli/_callback_progress.py``); a script may pass ``print`` or a list's ``append``;
``--quiet`` passes nothing. Computing code never imports a progress bar.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

__all__ = ["Progress"]


@runtime_checkable
class Progress(Protocol):
    """``progress(fraction)``: the completed fraction of the work, in [0, 1]."""

    def __call__(self, fraction: float, /) -> object: ...
