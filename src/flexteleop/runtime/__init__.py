"""The fixed-rate loop: simulated clock or wall clock, and the devices it talks to.

* :func:`run_loop`, the one loop every system runs through (:mod:`.loop`);
* :class:`SimulatedClock` and :class:`WallClock` (:mod:`.clock`), and
  :class:`ClockStamped`, which stamps a part's readings with the clock's time;
* the runtime safety layer (:mod:`.safety`), the teleoperation server
  (:mod:`.server`, which serves any registered System, :mod:`flexteleop.core.system`)
  and master devices over UDP in the CRTK conventions (:mod:`.devices`).
  Documentation: ``docs/devices.md``.
"""

from flexteleop.runtime.clock import ClockStamped, SimulatedClock, WallClock
from flexteleop.runtime.loop import LoopResult, TickTiming, run_loop

__all__ = ["ClockStamped", "LoopResult", "SimulatedClock", "TickTiming", "WallClock", "run_loop"]
