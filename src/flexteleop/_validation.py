"""Input checks used where data enters the library (scipy's ``check_arguments`` style).

Each function coerces, checks, and raises :class:`~flexteleop.errors.ParameterError`
naming the argument. ``assert`` is never used for this: ``python -O`` strips it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexteleop.errors import ParameterError

__all__ = [
    "as_finite_array",
    "as_vector",
    "check_finite",
    "check_nonnegative",
    "check_positive",
]


def check_finite(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise if it is not a finite real number."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ParameterError(name, f"must be finite, got {x}")
    return x


def check_positive(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise if it is not finite and > 0."""
    x = check_finite(name, value)
    if x <= 0.0:
        raise ParameterError(name, f"must be > 0, got {x}")
    return x


def check_nonnegative(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise if it is not finite and >= 0."""
    x = check_finite(name, value)
    if x < 0.0:
        raise ParameterError(name, f"must be >= 0, got {x}")
    return x


def as_finite_array(
    name: str, value: ArrayLike, shape: Sequence[int | None] | None = None
) -> NDArray[np.float64]:
    """Coerce to a float64 array, check its shape (``None`` = any size) and finiteness."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be numeric, got {value!r}") from None
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            want is None or got == want for got, want in zip(arr.shape, shape, strict=True)
        )
        if not ok:
            want_s = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise ParameterError(name, f"must have shape {want_s}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, "must contain only finite values")
    return arr


def as_vector(name: str, value: ArrayLike, length: int) -> NDArray[np.float64]:
    """Coerce to a finite 1-D float64 vector of the given length."""
    return as_finite_array(name, value, (length,))
