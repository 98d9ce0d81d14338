"""Every public name imports, and no name is exported twice with two meanings.

"Public" is every name in the ``__all__`` of every module and package of flexteleop
(the CLI modules aside: their names are commands). The same object re-exported by a
package and by the module that defines it is one meaning; two different objects under
one name are two meanings, and would make ``from X import name`` ambiguous to a reader.
"""

import importlib
import pkgutil

import flexteleop


def _public_modules() -> list[str]:
    names = ["flexteleop"]
    for info in pkgutil.walk_packages(flexteleop.__path__, "flexteleop."):
        if ".cli" in info.name or info.name.rsplit(".", 1)[-1].startswith("_"):
            continue
        names.append(info.name)
    return names


def test_every_public_name_of_every_module_resolves() -> None:
    missing = []
    for mod_name in _public_modules():
        mod = importlib.import_module(mod_name)
        for name in getattr(mod, "__all__", ()):
            if not hasattr(mod, name):
                missing.append(f"{mod_name}.{name}")
    assert not missing


def test_no_public_name_means_two_things() -> None:
    meanings: dict[str, dict[int, str]] = {}
    for mod_name in _public_modules():
        mod = importlib.import_module(mod_name)
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name)
            if isinstance(obj, int | float | str | tuple | frozenset) and not callable(obj):
                key = hash((type(obj), obj)) if not isinstance(obj, tuple) else id(obj)
            else:
                key = id(obj)
            meanings.setdefault(name, {}).setdefault(key, f"{mod_name}.{name}")
    clashes = {n: sorted(m.values()) for n, m in meanings.items() if len(m) > 1}
    assert not clashes, clashes
