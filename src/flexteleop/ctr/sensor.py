"""Moved to :mod:`flexteleop.spatial.sensor` (re-exported here for one release)."""

from flexteleop.spatial.sensor import (
    MAX_CHORD_DEVIATION,
    MIN_STATIONS_PAIR,
    BackboneShapeSensor,
    validate_reading,
)

MIN_STATIONS = MIN_STATIONS_PAIR

__all__ = ["MAX_CHORD_DEVIATION", "BackboneShapeSensor", "validate_reading"]
