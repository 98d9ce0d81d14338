"""The layers of docs/architecture.md: no system imports another; mechanics import no system."""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src" / "flexteleop"
SYSTEMS = ("onedof", "ctr", "ctr5")


def _absolute(path: Path, node: ast.ImportFrom) -> str:
    """The absolute module of an ``from ... import``, relative imports resolved."""
    if node.level == 0:
        return node.module or ""
    package = ["flexteleop", *path.relative_to(SRC).parent.parts]
    base = package[: len(package) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(folder: Path) -> set[tuple[str, str]]:
    found = set()
    for path in folder.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                found.add((str(path.relative_to(SRC)), _absolute(path, node)))
            elif isinstance(node, ast.Import):
                found.update((str(path.relative_to(SRC)), a.name) for a in node.names)
    return found


@pytest.mark.parametrize("system", SYSTEMS)
def test_no_system_imports_another(system) -> None:
    others = [s for s in SYSTEMS if s != system]
    bad = {(f, m) for f, m in _imports(SRC / system)
           if any(m == f"flexteleop.{o}" or m.startswith(f"flexteleop.{o}.") for o in others)}
    assert not bad


@pytest.mark.parametrize("layer", ["mechanics", "core", "files", "spatial"])
def test_lower_layers_import_no_system(layer) -> None:
    bad = {(f, m) for f, m in _imports(SRC / layer)
           if any(m == f"flexteleop.{s}" or m.startswith(f"flexteleop.{s}.") for s in SYSTEMS)}
    assert not bad


#: The shared rooms of docs/architecture.md: they serve, run and list every system
#: through flexteleop.core.system, and never name one.
SHARED_ROOMS = ("runtime", "cli", "scenarios", "core", "files")
#: System packages: the three above and the spatial layer they are folding into.
SYSTEM_PACKAGES = (*SYSTEMS, "spatial")
#: Modules of the shared rooms that may still import one system, and why (each is a
#: known debt, not a pattern to follow).
ALLOWED = {
    # the 1-DOF system's own analysis commands, to move beside the system they analyse
    "cli/analyze.py": "onedof",
    "cli/stiffness.py": "onedof",
}


def _kinds() -> set[str]:
    from flexteleop.core.system import SYSTEMS as REGISTRY

    return {*REGISTRY.names(), "1dof", "ctr", "ctr5"}


@pytest.mark.parametrize("room", SHARED_ROOMS)
def test_shared_rooms_import_no_system(room) -> None:
    bad = set()
    for f, m in _imports(SRC / room):
        for s in SYSTEM_PACKAGES:
            if (m == f"flexteleop.{s}" or m.startswith(f"flexteleop.{s}.")) and (
                    ALLOWED.get(f) != s):
                bad.add((f, m))
    assert not bad


def _kind_comparisons(folder: Path) -> list[tuple[str, int]]:
    """Where a file under ``folder`` compares with a system's kind string: ``kind ==
    "ctr"``, ``sc.kind in ("1dof", ...)``, ``match kind: case "ctr5"``."""
    kinds = _kinds()
    bad = []
    for path in folder.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            consts: list[ast.AST] = []
            if isinstance(node, ast.Compare):
                consts = [node.left, *node.comparators]
                consts += [e for c in node.comparators
                           if isinstance(c, ast.Tuple | ast.List | ast.Set) for e in c.elts]
            elif isinstance(node, ast.MatchValue):
                consts = [node.value]
            bad += [(str(path.relative_to(folder)), c.lineno) for c in consts
                    if isinstance(c, ast.Constant) and c.value in kinds]
    return bad


@pytest.mark.parametrize("room", SHARED_ROOMS)
def test_shared_rooms_compare_no_kind_string(room) -> None:
    # dispatch goes through the System contract instead
    assert not _kind_comparisons(SRC / room)


def test_the_kind_check_can_fail(tmp_path) -> None:
    (tmp_path / "a.py").write_text('def f(sc):\n    return sc.kind == "ctr5"\n')
    (tmp_path / "b.py").write_text('def g(k):\n    return k in ("1dof", "x")\n')
    (tmp_path / "c.py").write_text('def h(k):\n    match k:\n        case "ctr":\n'
                                   '            return 1\n')
    (tmp_path / "ok.py").write_text('def ok(a):\n    return a.dtype.kind == "f"\n')
    assert sorted(f for f, _ in _kind_comparisons(tmp_path)) == ["a.py", "b.py", "c.py"]


_BUILTIN_TYPES = {"dict", "list", "str", "int", "float", "bool", "tuple", "Mapping"}


def _is_builtin_type_test(call: ast.Call) -> bool:
    """``isinstance(sc, dict)``: a check of a TOML table, not of a scenario's type."""
    return (getattr(call.func, "id", None) == "isinstance" and len(call.args) == 2
            and isinstance(call.args[1], ast.Name) and call.args[1].id in _BUILTIN_TYPES)


def _scenario_type_tests(folder: Path) -> list[tuple[str, int]]:
    """``hasattr(sc, ...)`` / ``isinstance(scenario, ...)`` on a scenario: a dispatch on
    what kind of scenario it is, which the System contract answers instead."""
    bad = []
    for path in folder.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                    and node.func.id in ("hasattr", "isinstance") and node.args
                    and isinstance(node.args[0], ast.Name)
                    and node.args[0].id in ("sc", "scenario")
                    and not _is_builtin_type_test(node)):
                bad.append((str(path.relative_to(folder)), node.lineno))
    return bad


@pytest.mark.parametrize("room", SHARED_ROOMS)
def test_shared_rooms_test_no_scenario_type(room) -> None:
    assert not _scenario_type_tests(SRC / room)


def test_the_scenario_type_check_can_fail(tmp_path) -> None:
    (tmp_path / "a.py").write_text('def f(sc):\n    return hasattr(sc, "compute_outputs")\n')
    (tmp_path / "b.py").write_text("def g(scenario, S):\n    return isinstance(scenario, S)\n")
    (tmp_path / "ok.py").write_text("def h(x, sc, S):\n    return isinstance(x, S) or "
                                    "isinstance(sc, dict)\n")
    assert sorted(f for f, _ in _scenario_type_tests(tmp_path)) == ["a.py", "b.py"]


def test_every_registered_system_lives_in_a_system_package() -> None:
    from flexteleop.core.system import SYSTEMS as REGISTRY

    homes = {type(REGISTRY[name]).__module__.split(".")[1] for name in REGISTRY}
    assert homes <= set(SYSTEM_PACKAGES)
