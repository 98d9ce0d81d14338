"""Moved to :mod:`flexteleop.spatial.sensor` (re-exported here for one release)."""

from flexteleop.spatial.sensor import (
    MAX_CHORD_DEVIATION,
    MIN_STATIONS,
    BackboneShapeSensor,
    validate_reading,
)

__all__ = ["MAX_CHORD_DEVIATION", "MIN_STATIONS", "BackboneShapeSensor", "validate_reading"]
