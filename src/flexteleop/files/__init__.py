"""File output: atomic writes, file groups, provenance and unit-checked CSV/NPZ/JSON tables."""

from flexteleop.files.atomic import (
    FileSet,
    atomic_path,
    check_output_dir,
    write_bytes_atomic,
    write_text_atomic,
)
from flexteleop.files.provenance import provenance
from flexteleop.files.tables import (
    NPZ_PROVENANCE_KEY,
    UNIT_SUFFIXES,
    csv_text,
    dumps_json,
    npz_bytes,
    write_csv,
    write_json,
    write_npz,
)

__all__ = [
    "NPZ_PROVENANCE_KEY",
    "UNIT_SUFFIXES",
    "FileSet",
    "atomic_path",
    "check_output_dir",
    "csv_text",
    "dumps_json",
    "npz_bytes",
    "provenance",
    "write_bytes_atomic",
    "write_csv",
    "write_json",
    "write_npz",
    "write_text_atomic",
]
