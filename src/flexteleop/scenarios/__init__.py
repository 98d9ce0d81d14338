"""Scenario files: the shipped TOML files, the checked reader and one loader for all kinds.

Each system's ``scenario`` module parses its own kind and registers the parser in
:data:`SCENARIO_KINDS` under the value of ``[scenario] kind`` (``"1dof"``, the default,
and ``"ctr"``). :func:`load_scenario` and :func:`parse_scenario` dispatch on it, so a new
system adds a kind without touching the others. Nothing heavy loads until a scenario is
read.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from typing import Any

from flexteleop.core.registry import Registry
from flexteleop.errors import ScenarioError
from flexteleop.scenarios._reader import (
    ScenarioReader,
    did_you_mean,
    read_scenario_file,
    scenario_kind,
    shipped_scenarios,
)

__all__ = ["SCENARIO_KINDS", "ScenarioReader", "did_you_mean", "load_scenario",
           "parse_scenario", "shipped_scenarios"]

#: ``[scenario] kind`` -> ``parser(data, source, base_dir) -> scenario``.
SCENARIO_KINDS: Registry[Callable[..., Any]] = Registry(
    "scenario kind", ("flexteleop.onedof.scenario", "flexteleop.ctr.scenario",
                      "flexteleop.ctr5.scenario"))


def parse_scenario(data: Mapping[str, Any], source: str = "<string>",
                   base_dir: str | os.PathLike[str] | None = None, *,
                   kind: str | None = None) -> Any:
    """Validate a parsed TOML mapping of any registered kind (``[scenario] kind``).

    Parameters
    ----------
    data : mapping
        Parsed TOML.
    source : str
        File name for messages.
    base_dir : path, optional
        Folder against which relative data files (``csv``) resolve.
    kind : str, optional
        Require this kind (a file of another kind is a ScenarioError).

    Returns
    -------
    Scenario, CtrScenario, ...
        The parsed scenario of the file's kind; each has ``run()``.

    Raises
    ------
    ScenarioError
        Unknown kind, or the file fails validation.
    """
    found = scenario_kind(data, source, tuple(SCENARIO_KINDS))
    if kind is not None and found != kind:
        raise ScenarioError(f"{source}: [scenario] kind: expected a {kind} scenario, "
                            f"got {found!r}")
    return SCENARIO_KINDS[found](data, source, base_dir)


def load_scenario(path_or_name: str | os.PathLike[str], *, kind: str | None = None) -> Any:
    """Load and validate a scenario file, or a shipped one by name (``"fig3"``).

    Parameters
    ----------
    path_or_name : str or path
        A TOML file, or the name of a shipped scenario (:func:`shipped_scenarios`).
    kind : str, optional
        Require this kind.

    Raises
    ------
    ScenarioError
        If the file is missing, is not valid TOML, or fails validation.

    Examples
    --------
    >>> load_scenario("fig3").controller
    'proposed'
    """
    data, source, base = read_scenario_file(path_or_name)
    return parse_scenario(data, source, base, kind=kind)
