"""Every public dataclass that holds arrays has a short repr (< 2 kB at realistic sizes)."""

import dataclasses
import importlib
import pkgutil
import typing

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import flexteleop
from flexteleop.core.reprs import brief, short_repr

LIMIT = 2048


def _modules():
    for info in pkgutil.walk_packages(flexteleop.__path__, "flexteleop."):
        if ".bench" in info.name or info.name.endswith("__main__"):
            continue
        yield importlib.import_module(info.name)


def _holds_arrays(cls) -> bool:
    text = " ".join(str(f.type) for f in dataclasses.fields(cls))
    return any(k in text for k in ("NDArray", "Array", "ndarray"))


def array_dataclasses():
    seen = {}
    for mod in _modules():
        for name, obj in vars(mod).items():
            if (isinstance(obj, type) and dataclasses.is_dataclass(obj)
                    and obj.__module__ == mod.__name__ and not name.startswith("_")
                    and _holds_arrays(obj)):
                seen[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return seen


CLASSES = array_dataclasses()


def test_the_scan_finds_the_result_classes():
    names = {k.rsplit(".", 1)[1] for k in CLASSES}
    assert {"SimulationResult", "CtrSimulationResult", "RodSolution", "IKResult",
            "TransparencyResult", "AbsoluteStabilityResult", "StabilityMap"} <= names


def test_every_array_dataclass_uses_short_repr():
    missing = [k for k, cls in CLASSES.items() if not getattr(cls.__repr__, "__short_repr__",
                                                               False)]
    assert not missing, f"apply @short_repr (flexteleop.core.reprs) to: {missing}"


def _fill(cls, n_rows: int):
    """An instance with every field set, arrays of n_rows rows (no __init__ checks)."""
    obj = object.__new__(cls)
    hints = {f.name: str(f.type) for f in dataclasses.fields(cls)}
    for f in dataclasses.fields(cls):
        t = hints[f.name]
        if any(k in t for k in ("NDArray", "Array", "ndarray")):
            value = np.random.default_rng(0).standard_normal((n_rows, 3))
        elif "dict" in t or "Mapping" in t:
            value = {f"k{i}": np.zeros(n_rows) for i in range(20)}
        elif "list" in t or "tuple" in t or "Sequence" in t:
            value = [np.zeros((n_rows, 3))] * 50
        elif "str" in t:
            value = "x" * 5000
        elif "bool" in t:
            value = True
        else:
            value = 1.0
        object.__setattr__(obj, f.name, value)
    return obj


@settings(max_examples=15)
@given(n_rows=st.integers(min_value=1, max_value=200_000))
def test_reprs_are_short_at_any_size(n_rows):
    for key, cls in CLASSES.items():
        text = repr(_fill(cls, n_rows))
        assert len(text) < LIMIT, (key, len(text))


def test_a_real_simulation_result_repr_is_short():
    import flexteleop as ft

    loop = ft.LoopSpec(ft.TeleoperatorParams.paper(), environment=ft.LinearSpring(500.0))
    r = ft.simulate_1dof(loop, ft.Sinusoid(2.0, 0.5), duration_s=24.0)
    text = repr(r)
    assert len(text) < LIMIT
    assert "t_s=array(shape=(24001,), dtype=float64)" in text
    assert "message='success'" in text


def test_short_repr_shows_scalars_and_nested_results():
    @short_repr
    @dataclasses.dataclass
    class Inner:
        x_m: np.ndarray

    @short_repr
    @dataclasses.dataclass
    class Outer:
        inner: Inner
        n: int
        hidden: float = dataclasses.field(default=0.0, repr=False)

    text = repr(Outer(Inner(np.zeros((5, 3))), 7))
    assert text == "Outer(inner=Inner(x_m=array(shape=(5, 3), dtype=float64)), n=7)"
    assert brief(np.float64(2.5)) == "2.5"
    typing.assert_type(Outer, type[Outer])
