"""Moved to :mod:`flexteleop.spatial.sensor` (re-exported here for one release)."""

from flexteleop.spatial.sensor import MIN_STATIONS_5 as MIN_STATIONS
from flexteleop.spatial.sensor import TubeShapeSensor, validate_reading5

__all__ = ["MIN_STATIONS", "TubeShapeSensor", "validate_reading5"]
