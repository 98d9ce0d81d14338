"""The provenance block: what produced an output file (docs/outputs.md).

Every file the CLI writes carries one, or has a JSON sidecar that carries one: the
package version, the Python and numpy versions, the command and its parameters, the
seed, a copy of the scenario file, the time and the list of files written together.
"""

from __future__ import annotations

import datetime as _dt
import platform
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["PROVENANCE_FORMAT", "provenance"]

#: Version of the provenance block's layout; bumped when its keys change.
PROVENANCE_FORMAT = 1


def provenance(
    *,
    command: str | None = None,
    parameters: Mapping[str, Any] | None = None,
    seed: int | None = None,
    scenario: Mapping[str, Any] | None = None,
    files: Sequence[str] = (),
) -> dict[str, Any]:
    """Build the provenance block (JSON-serialisable).

    Parameters
    ----------
    command : str or None
        The command line, e.g. ``"flexteleop run"``.
    parameters : mapping or None
        Every parameter of the command or function, by name (as given, SI).
    seed : int or None
        The seed of all randomness (None: the output uses none).
    scenario : mapping or None
        ``{"source": file name, "toml": the file's text}`` for a scenario run.
    files : sequence of str
        Names of the files written together with this block.

    Returns
    -------
    dict
        Keys ``format, producer, version, python, numpy, created_utc, command,
        parameters, seed, scenario, files``.

    Examples
    --------
    >>> p = provenance(command="flexteleop stiffness", parameters={"rate_hz": 1e4}, seed=0)
    >>> p["producer"], p["parameters"], p["seed"]
    ('flexteleop', {'rate_hz': 10000.0}, 0)
    """
    import numpy as np

    from flexteleop import __version__

    return {
        "format": PROVENANCE_FORMAT,
        "producer": "flexteleop",
        "version": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "created_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "command": command,
        "parameters": dict(parameters or {}),
        "seed": seed,
        "scenario": None if scenario is None else dict(scenario),
        "files": list(files),
    }
