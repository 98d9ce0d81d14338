"""Campaign runners for the fault tests (imported by the Dask workers by name).

``runner_options``: ``kill_ke`` - the case with this ``environment.ke`` kills its own
worker process the first time (``marker`` file absent); ``raise_ke`` - the case with
this ``environment.ke`` raises; ``raise_once_ke`` - the cases with this
``environment.ke`` raise while the ``marker`` file is absent (delete it to let them
pass); ``always_kill_ke`` - that case kills its worker every time; ``run_log`` - a
file to which every case appends its ``environment.ke`` and ``params.kc3`` when it
runs (one line each), so a test can tell which cases a rerun ran.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path
from typing import Any

from flexteleop.campaigns import METRICS, run_scenario


def runner(case: Any, data: dict[str, Any]) -> dict[str, Any]:
    opts = case.runner_options
    ov = dict(case.overrides)
    ke = ov["environment.ke"]
    if "run_log" in opts:
        with open(opts["run_log"], "a", encoding="utf-8") as fh:
            fh.write(f"{ke!r} {ov['params.kc3']!r}\n")
    if ke == opts.get("kill_ke"):
        marker = Path(opts["marker"])
        if not marker.exists():
            marker.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
    if ke == opts.get("always_kill_ke"):
        os.kill(os.getpid(), signal.SIGKILL)
    if ke == opts.get("raise_once_ke") and not Path(opts["marker"]).exists():
        raise RuntimeError("deliberate failure of this case, until the marker exists")
    if ke == opts.get("raise_ke"):
        raise RuntimeError("deliberate failure of this case")
    outcome = run_scenario(case, data)
    return {m: METRICS[m](outcome) for m in case.metrics}
