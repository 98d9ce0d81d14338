"""Tables of signals written as CSV or NPZ, with the unit in every column name.

Column names end in a unit suffix (``t_s``, ``p_m``, ``fh_N``, ``kt_N_per_m``); the
writer refuses a name without one, and refuses NaN/inf, so no file leaves the library
without units or with silent garbage. ``_1`` marks a dimensionless quantity and
``_bool`` a 0/1 flag.
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flexteleop.files.atomic import atomic_path, write_text_atomic

__all__ = [
    "NPZ_PROVENANCE_KEY",
    "UNIT_SUFFIXES",
    "csv_text",
    "dumps_json",
    "npz_bytes",
    "write_csv",
    "write_json",
    "write_npz",
]

#: Name of the one NPZ entry without a unit suffix: a 0-d string array holding the JSON
#: provenance block (docs/outputs.md). Read it with ``json.loads(str(npz[KEY]))``.
NPZ_PROVENANCE_KEY = "provenance"

#: Allowed column-name unit suffixes, longest first so that ``_N_per_m`` wins over ``_m``.
UNIT_SUFFIXES: tuple[str, ...] = tuple(
    sorted(
        {
            "_s", "_m", "_m_s", "_m_s2", "_N", "_Nm", "_N_per_m", "_Ns_per_m", "_Nm2",
            "_rad", "_rad_s", "_rad_per_m", "_per_m", "_Hz", "_dB", "_deg", "_kg",
            "_1", "_bool",
        },
        key=len,
        reverse=True,
    )
)


def _check_column_name(name: str) -> None:
    if not any(name.endswith(sfx) and len(name) > len(sfx) for sfx in UNIT_SUFFIXES):
        raise ValueError(
            f"column {name!r} has no unit suffix; use one of {', '.join(UNIT_SUFFIXES)}"
        )


def _columns(columns: Mapping[str, ArrayLike]) -> tuple[list[str], np.ndarray]:
    if not columns:
        raise ValueError("a table needs at least one column")
    names = list(columns)
    arrays = [np.asarray(columns[n], dtype=np.float64) for n in names]
    for n, a in zip(names, arrays, strict=True):
        _check_column_name(n)
        if a.ndim != 1:
            raise ValueError(f"column {n!r} must be 1-D, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"column {n!r} contains NaN or inf")
    lengths = {a.shape[0] for a in arrays}
    if len(lengths) != 1:
        raise ValueError(f"columns have different lengths: {sorted(lengths)}")
    return names, np.column_stack(arrays)


def csv_text(columns: Mapping[str, ArrayLike]) -> str:
    """The CSV text of equal-length 1-D columns (header line of names, 12 digits).

    Parameters
    ----------
    columns : mapping of str to array_like, each shape (n_rows,)
        Column name (with unit suffix, see :data:`UNIT_SUFFIXES`) to values.

    Raises
    ------
    ValueError
        A name without unit suffix, a column that is not 1-D, unequal lengths, NaN/inf.
    """
    names, data = _columns(columns)
    buf = io.StringIO()
    np.savetxt(buf, data, delimiter=",", header=",".join(names), comments="", fmt="%.12g")
    return buf.getvalue()


def write_csv(path: str | os.PathLike[str], columns: Mapping[str, ArrayLike]) -> Path:
    """Write equal-length 1-D columns to a CSV file atomically.

    Parameters
    ----------
    path : path-like
        Destination file.
    columns : mapping of str to array_like, each shape (n_rows,)
        Column name (with unit suffix, see :data:`UNIT_SUFFIXES`) to values.
    """
    return write_text_atomic(path, csv_text(columns))


def npz_bytes(columns: Mapping[str, ArrayLike], provenance: Mapping[str, Any] | None = None
              ) -> bytes:
    """A compressed NPZ of arrays (any shape, unit-suffixed names, finite).

    Parameters
    ----------
    columns : mapping of str to array_like
        Unit-suffixed name to array.
    provenance : mapping or None
        Stored as JSON text under :data:`NPZ_PROVENANCE_KEY` (docs/outputs.md).
    """
    arrays = {}
    for n, v in columns.items():
        _check_column_name(n)
        a = np.asarray(v)
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            raise ValueError(f"array {n!r} contains NaN or inf")
        arrays[n] = a
    if provenance is not None:
        arrays[NPZ_PROVENANCE_KEY] = np.array(dumps_json(provenance))
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
    return buf.getvalue()


def write_npz(path: str | os.PathLike[str], columns: Mapping[str, ArrayLike],
              provenance: Mapping[str, Any] | None = None) -> Path:
    """Write arrays (any shape, unit-suffixed names, finite) to a compressed NPZ atomically.

    ``provenance`` (optional) is stored as in :func:`npz_bytes`.
    """
    target = Path(path)
    data = npz_bytes(columns, provenance)
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)
    return target


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        if not math.isfinite(x):
            raise ValueError(f"refusing to write non-finite number {x} to JSON")
        return x
    return obj


def dumps_json(obj: Any) -> str:
    """Serialise to JSON, converting numpy types; NaN/inf raise instead of leaking out."""
    return json.dumps(_jsonable(obj), indent=2, allow_nan=False) + "\n"


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as JSON atomically (see :func:`dumps_json`)."""
    return write_text_atomic(path, dumps_json(obj))
