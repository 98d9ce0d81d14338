"""Moved to :mod:`flexteleop.spatial.controllers._kernels` and
:mod:`flexteleop.spatial.sensor` (re-exported here for one release)."""

from flexteleop.spatial.controllers._kernels import ik_step_kernel, master_force_kernel
from flexteleop.spatial.sensor import reading_ok

__all__ = ["ik_step_kernel", "master_force_kernel", "reading_ok"]
