"""Robot description files shipped with flexteleop (TOML; see ``docs/tubes.md``).

Load one by name with ``TubeRobot.from_toml("fig5")``. Each file starts with a comment
naming its source: ``rucker2010`` and ``timclab_3tube`` are published tube sets,
``fig5`` and ``three_tube`` use representative (not published) gauges.

This package only lists and reads the files (no numpy), so the CLI can name them in its
help without loading the model.
"""

from __future__ import annotations

import importlib.resources

__all__ = ["robot_file_text", "shipped_robots"]


def shipped_robots() -> list[str]:
    """Names of the shipped robot files (without ``.toml``), sorted."""
    root = importlib.resources.files(__name__)
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def robot_file_text(name: str) -> str:
    """The text of the shipped robot file ``name`` (one of :func:`shipped_robots`)."""
    return (importlib.resources.files(__name__) / f"{name}.toml").read_text(encoding="utf-8")
