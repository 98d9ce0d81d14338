"""mkdocs hook: the API reference pages, generated from the packages' public tables.

Each public package lists its names once, in ``__all__`` or in its lazy-export table
(``_LAZY``, name -> defining module). This hook turns those lists into one reference page
per package, so the reference can never drift from what ``import flexteleop.X`` offers.
Importing a package ``__init__`` is cheap by design (lazy exports), so this loads no numba.
"""

from __future__ import annotations

import importlib
from functools import cache
from typing import Any

from mkdocs.structure.files import File, Files

# (package, title): the public packages, in the order a reader meets them.
PACKAGES: tuple[tuple[str, str], ...] = (
    ("flexteleop", "flexteleop (top level)"),
    ("flexteleop.onedof", "1-DOF teleoperator"),
    ("flexteleop.onedof.controllers", "1-DOF controllers"),
    ("flexteleop.onedof.analysis", "1-DOF analysis"),
    ("flexteleop.ctr", "Spatial teleoperator: tube pair"),
    ("flexteleop.ctr.controllers", "Spatial controllers: tube pair"),
    ("flexteleop.ctr5.controllers", "Spatial controllers: 5-DOF robot"),
    ("flexteleop.spatial.controllers", "Spatial controllers: the shared base and laws"),
    ("flexteleop.mechanics.rod", "Cosserat rod"),
    ("flexteleop.mechanics.tubes.pair", "Tube pair (torsion-free model)"),
    ("flexteleop.mechanics.tubes.torsional", "N-tube torsional model"),
    ("flexteleop.runtime", "Real-time runtime"),
    ("flexteleop.campaigns", "Campaigns"),
    ("flexteleop.scenarios", "Scenario files"),
    ("flexteleop.files", "Files and provenance"),
    ("flexteleop.figures", "Figures"),
    ("flexteleop.bench", "Benchmarks"),
)


@cache
def public_names(package: str) -> tuple[tuple[str, str, Any], ...]:
    """(name, defining module, object) for each public name of ``package``, by name.

    A class or function is documented where it is defined (``__module__``), which also
    follows a lazy table that points at another lazy package.
    """
    mod = importlib.import_module(package)
    names = getattr(mod, "__all__", None) or list(getattr(mod, "_LAZY", {}))
    out = []
    for name in names:
        if name.startswith("__"):
            continue
        obj = getattr(mod, name)
        home = getattr(obj, "__module__", None) if callable(obj) else None
        out.append((name, home or package, obj))
    return tuple(sorted(out, key=lambda item: item[0].lower()))


def home_package(name: str, module: str) -> str:
    """The page that documents ``name`` (defined in ``module``): of the listed packages
    that export it, the one ``module`` belongs to most specifically (else the first)."""
    exporters = [p for p, _ in PACKAGES if name in {n for n, _, _ in public_names(p)}]
    inside = [p for p in exporters if module == p or module.startswith(p + ".")]
    return max(inside, key=len) if inside else exporters[0]


def reference_page(package: str, title: str) -> str:
    """Markdown of one package's reference page (mkdocstrings directives)."""
    mod = importlib.import_module(package)
    summary = " ".join((mod.__doc__ or "").strip().split("\n\n")[0].split())
    lines = [f"# {title}", "", f"`{package}`: {summary}", ""]
    for name, module, obj in public_names(package):
        home = home_package(name, module)
        if callable(obj) and home != package:
            # Re-exported from a more specific package: documented once, there.
            lines += [f"- `{name}`: see [`{home}`]({home}.md)", ""]
            continue
        # Constants and registries are data: say where they live and what they are.
        if not callable(obj):
            lines += [f"## `{name}`", "", f"`{type(obj).__name__}`, defined in `{module}`.", ""]
            continue
        lines += [f"::: {module}.{name}", "    options:", "      heading_level: 2", ""]
    return "\n".join(lines)


def on_files(files: Files, config: Any) -> Files:
    """Add the generated reference pages (``reference/<package>.md``)."""
    for package, title in PACKAGES:
        files.append(File.generated(config, f"reference/{package}.md",
                                    content=reference_page(package, title)))
    return files
