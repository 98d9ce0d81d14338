"""Campaign runners for the fault tests (imported by the Dask workers by name).

``runner_options``: ``kill_ke`` - the case with this ``environment.ke`` kills its own
worker process the first time (``marker`` file absent); ``raise_ke`` - the case with
this ``environment.ke`` raises; ``always_kill_ke`` - that case kills its worker every
time.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path
from typing import Any

from flexteleop.campaigns import METRICS, run_scenario


def runner(case: Any, data: dict[str, Any]) -> dict[str, Any]:
    opts = case.runner_options
    ke = dict(case.overrides)["environment.ke"]
    if ke == opts.get("kill_ke"):
        marker = Path(opts["marker"])
        if not marker.exists():
            marker.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
    if ke == opts.get("always_kill_ke"):
        os.kill(os.getpid(), signal.SIGKILL)
    if ke == opts.get("raise_ke"):
        raise RuntimeError("deliberate failure of this case")
    outcome = run_scenario(case, data)
    return {m: METRICS[m](outcome) for m in case.metrics}
