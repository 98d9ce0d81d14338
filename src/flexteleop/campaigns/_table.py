"""The results table of a campaign folder: part files written as batches finish,
consolidated into one Parquet table with a CSV beside it.

Folder layout (``DIR``)::

    DIR/results.parquet     every finished case of the campaign, in case order
    DIR/results.csv         the same table as CSV
    DIR/campaign.json       the campaign that wrote it (axes, metrics, base scenario)
    DIR/summary.json        counters of the last run (batch size, overhead, times)
    DIR/boundary-cache.json analytic boundaries computed by ``campaign plot``
    DIR/<metric>__<x>__<y>.png   plots (``campaign plot``)

The Parquet files carry the provenance block of the run that wrote them in their
schema metadata (:data:`PARQUET_PROVENANCE_KEY`); ``campaign.json`` and
``summary.json`` carry it as a ``provenance`` key (the CSV's sidecars), and a plot in
its PNG text chunks.
    DIR/parts/part-<seq>-<tag>.parquet   rows as they arrived (the resume state)

Every file is written atomically (temporary name, then rename), so a crash leaves
whole part files only. Parts are read in sequence order and a case's later row
replaces an earlier one, so a part written twice (a crash between writing a compacted
part and deleting the parts it replaces) never duplicates a row.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from flexteleop.files import atomic_path

__all__ = ["PARQUET_PROVENANCE_KEY", "RESULTS_CSV", "RESULTS_PARQUET", "consolidate",
           "read_parts", "schema_for", "write_part"]

RESULTS_PARQUET = "results.parquet"
RESULTS_CSV = "results.csv"
#: Schema-metadata key of every Parquet file that holds the provenance block (JSON bytes):
#: ``json.loads(pq.read_schema(path).metadata[b"provenance"])``.
PARQUET_PROVENANCE_KEY = b"provenance"
_PART = re.compile(r"^part-(\d{8})-[0-9a-z]+\.parquet$")


def _arrow_type(values: Iterable[Any]) -> Any:
    import pyarrow as pa

    vals = [v for v in values if v is not None]
    if vals and all(isinstance(v, bool) for v in vals):
        return pa.bool_()
    if vals and all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
        return pa.int64()
    if vals and all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
        return pa.float64()
    return pa.string()


def schema_for(axes: Sequence[tuple[str, Sequence[Any]]], metrics: Sequence[tuple[str, type]]
               ) -> Any:
    """The Arrow schema of a campaign's rows (column order of the table).

    Parameters
    ----------
    axes : sequence of (key, values)
        Axis columns and the values they take (their type decides the column's).
    metrics : sequence of (name, dtype)
        ``bool`` or ``float``.
    """
    import pyarrow as pa

    fields = [pa.field("case_id", pa.string()), pa.field("index", pa.int64())]
    for key, values in axes:
        lists = any(isinstance(v, list | dict | tuple) for v in values)
        fields.append(pa.field(key, pa.string() if lists else _arrow_type(values)))
    fields.append(pa.field("seed", pa.int64()))
    for name, dtype in metrics:
        fields.append(pa.field(name, pa.bool_() if dtype is bool else pa.float64()))
    fields += [pa.field("status", pa.string()), pa.field("error", pa.string()),
               pa.field("wall_time_s", pa.float64()), pa.field("version", pa.string()),
               pa.field("worker", pa.string())]
    return pa.schema(fields)


def _coerce(row: dict[str, Any], schema: Any) -> dict[str, Any]:
    import pyarrow as pa

    out = {}
    for f in schema:
        v = row.get(f.name)
        if v is not None:
            if pa.types.is_floating(f.type) and not isinstance(v, bool):
                v = float(v)
            elif pa.types.is_string(f.type) and not isinstance(v, str):
                v = str(v)
        out[f.name] = v
    return out


def _parts_dir(out_dir: Path) -> Path:
    return out_dir / "parts"


def _part_files(out_dir: Path) -> list[tuple[int, Path]]:
    d = _parts_dir(out_dir)
    if not d.is_dir():
        return []
    found = []
    for p in d.iterdir():
        m = _PART.match(p.name)
        if m:
            found.append((int(m.group(1)), p))
    return sorted(found)


def next_sequence(out_dir: Path) -> int:
    """The sequence number for the next part file."""
    parts = _part_files(out_dir)
    return parts[-1][0] + 1 if parts else 0


def write_part(out_dir: Path, seq: int, rows: Sequence[dict[str, Any]], schema: Any,
               tag: str = "b") -> Path:
    """Write ``rows`` as part number ``seq`` atomically; return its path."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist([_coerce(r, schema) for r in rows], schema=schema)
    path = _parts_dir(out_dir) / f"part-{seq:08d}-{tag}.parquet"
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return path


def read_parts(out_dir: Path) -> tuple[dict[str, dict[str, Any]], list[Path]]:
    """All rows of the part files by case id (a later part's row wins) and the files."""
    import pyarrow.parquet as pq

    rows: dict[str, dict[str, Any]] = {}
    files = []
    for _, path in _part_files(out_dir):
        files.append(path)
        for r in pq.read_table(path).to_pylist():
            rows[str(r["case_id"])] = r
    return rows, files


def consolidate(out_dir: Path, case_ids: Sequence[str], schema: Any) -> tuple[Path, Path, int]:
    """Write the results table of the cases ``case_ids`` (in that order) from the parts.

    When every part holds cases of ``case_ids`` only, the parts are then compacted into
    one (written first, the old ones removed after). Parts with other cases (those of
    an earlier version of an edited campaign, which may be needed again) are left as
    they are, and so are the others.

    Returns
    -------
    parquet, csv : Path
    n_rows : int
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    rows, files = read_parts(out_dir)
    wanted = [_coerce(rows[c], schema) for c in case_ids if c in rows]
    table = pa.Table.from_pylist(wanted, schema=schema)
    pq_path, csv_path = out_dir / RESULTS_PARQUET, out_dir / RESULTS_CSV
    with atomic_path(pq_path) as tmp:
        pq.write_table(table, tmp)
    with atomic_path(csv_path) as tmp:
        pacsv.write_csv(table, tmp)
    wanted_set = set(case_ids)
    if len(files) > 1 and all(_only_cases(p, wanted_set) for p in files):
        # (rows of other cases may not fit this schema: they are never rewritten)
        write_part(out_dir, next_sequence(out_dir), wanted, schema, tag="compact")
        for p in files:
            os.unlink(p)
    return pq_path, csv_path, table.num_rows


def _only_cases(path: Path, ids: set[str]) -> bool:
    import pyarrow.parquet as pq

    col = pq.read_table(path, columns=["case_id"]).column("case_id").to_pylist()
    return all(c in ids for c in col)
