"""Moved to :mod:`flexteleop.mechanics.tubes.model` (re-exported here for one release)."""

from flexteleop.mechanics.tubes.model import (
    IKChoice,
    kinematic_tip,
    solve_ik_nearest,
    solve_ik_nearest_fast,
)

__all__ = ["IKChoice", "kinematic_tip", "solve_ik_nearest", "solve_ik_nearest_fast"]
