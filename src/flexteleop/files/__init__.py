"""File output: atomic writes and unit-checked CSV/NPZ/JSON tables."""

from flexteleop.files.atomic import atomic_path, write_bytes_atomic, write_text_atomic
from flexteleop.files.tables import UNIT_SUFFIXES, dumps_json, write_csv, write_json, write_npz

__all__ = [
    "UNIT_SUFFIXES",
    "atomic_path",
    "dumps_json",
    "write_bytes_atomic",
    "write_csv",
    "write_json",
    "write_npz",
    "write_text_atomic",
]
