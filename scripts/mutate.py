"""Single-line mutation testing of the safety-critical code (not part of the test suite).

Each mutation replaces one exact line fragment in one source file, runs the tests that
should notice it (``pytest -x``, a fresh numba cache directory), records whether they
failed ("killed") or passed ("survived"), and restores the file. The file is restored
even on Ctrl-C. Run from the repository root::

    PYTHONPATH=$PWD/src python scripts/mutate.py            # all mutations
    PYTHONPATH=$PWD/src python scripts/mutate.py watchdog   # those whose name contains it
    PYTHONPATH=$PWD/src python scripts/mutate.py --list

Exit status 1 if a mutation survived (or no longer applies). docs/mutation-testing.md
lists the mutations and the last results.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "flexteleop"


@dataclass(frozen=True)
class Mutation:
    name: str
    path: str  # under src/flexteleop
    old: str
    new: str
    tests: tuple[str, ...]
    select: str = ""  # pytest -k expression ("" = all tests of the files)


_SAFETY = "tests/runtime/test_runtime_safety.py"
_PROTO = "tests/runtime/test_runtime_protocol.py"
_DASK = "tests/campaigns/test_campaign_dask.py"
_SIM = "tests/onedof/test_simulate_1dof.py"

MUTATIONS: tuple[Mutation, ...] = (
    # the safety layer
    Mutation("watchdog-enabled-only", "runtime/safety.py",
             "if self.state in (OperatingState.ENABLED, OperatingState.PAUSED):\n            age",
             "if self.state in (OperatingState.ENABLED,):\n            age",
             (_SAFETY,), "watchdog"),
    Mutation("watchdog-ge", "runtime/safety.py",
             "if age > self.config.watchdog_s:", "if age >= self.config.watchdog_s:",
             (_SAFETY,), "watchdog"),
    Mutation("pause-from-any-state", "runtime/safety.py",
             "            if st == S.ENABLED:\n                self._to(t, S.PAUSED, command)",
             "            if st != S.FAULT:\n                self._to(t, S.PAUSED, command)",
             (_SAFETY,), "transitions"),
    Mutation("resume-without-fresh-pose", "runtime/safety.py",
             "            elif not pose_fresh:", "            elif False:",
             (_SAFETY,), "refused or transitions"),
    Mutation("overrun-streak-off-by-one", "runtime/safety.py",
             "if self.streak == limit:", "if self.streak == limit + 1:",
             (_SAFETY,), "overrun"),
    # the datagram checks
    Mutation("datagram-size-ge", "runtime/devices/crtk.py",
             "if len(data) > MAX_DATAGRAM_BYTES:", "if len(data) >= MAX_DATAGRAM_BYTES:",
             (_PROTO,), "maximum or oversized or bad_datagram"),
    Mutation("udp-buffer-exact", "runtime/devices/udp.py",
             "self._bufsize = MAX_DATAGRAM_BYTES + 1", "self._bufsize = MAX_DATAGRAM_BYTES",
             (_PROTO,), "endpoint"),
    Mutation("stale-accepted", "runtime/devices/crtk.py",
             "            if seq < last:", "            if seq < last - 1:",
             (_PROTO, _SAFETY), "sequence or bad_messages"),
    # campaign resume
    Mutation("retry-failed-ignored", "campaigns/_execute.py",
             'retry_failed and existing[c.id]["status"] == "failed")]',
             'False and existing[c.id]["status"] == "failed")]', (_DASK,), "retry"),
    Mutation("retry-reruns-ok-rows", "campaigns/_execute.py",
             'retry_failed and existing[c.id]["status"] == "failed")]',
             'retry_failed and existing[c.id]["status"] == "ok")]', (_DASK,), "retry"),
    Mutation("resume-reruns-everything", "campaigns/_execute.py",
             "todo = [c for c in cases if c.id not in existing or (",
             "todo = [c for c in cases if True or (", (_DASK,), "resume or retry"),
    Mutation("duplicate-accepted", "runtime/devices/crtk.py",
             "            if seq == last:\n                raise",
             "            if False:\n                raise",
             (_PROTO, _SAFETY), "sequence or bad_messages"),
    Mutation("invalid-accepted", "runtime/devices/crtk.py",
             "    if invalid:\n        raise", "    if False:\n        raise",
             (_PROTO, _SAFETY), "bad_datagram or bad_messages"),
    Mutation("overrun-streak-never-reset", "runtime/safety.py",
             "        else:\n            self.streak = 0", "        else:\n            pass",
             (_SAFETY,), "overrun"),
    # the 1-DOF controllers and plant
    Mutation("eq3-kc2-sign", "onedof/controllers/position_exchange.py",
             "return -g.kc1 * (p - q2) - g.kc2 * (dp - dq2)  # eq. (3)",
             "return -g.kc1 * (p - q2) + g.kc2 * (dp - dq2)  # eq. (3)", (_SIM,), "solve_ivp"),
    Mutation("eq4-sign", "onedof/controllers/position_exchange.py",
             "qd1 = q2 - fm / self.kl  # eq. (4), sign re-derived (conventions.md)",
             "qd1 = q2 + fm / self.kl  # eq. (4), sign re-derived (conventions.md)",
             (_SIM,), "solve_ivp"),
    Mutation("fm-dot-drops-kc2", "onedof/controllers/position_exchange.py",
             "return -g.kc1 * (dp - dq2) - g.kc2 * (ddp - ddq2)",
             "return -g.kc1 * (dp - dq2)", (_SIM,), "solve_ivp"),
    Mutation("digital-qd1-derivative-dropped", "onedof/controllers/position_exchange.py",
             "        dqd1 = (qd1 - mem[-1]) / t", "        dqd1 = 0.0 * (qd1 - mem[-1]) / t",
             (_SIM,), "digital"),
    Mutation("conventional-kc2-on-p", "onedof/controllers/position_exchange.py",
             "        fm = -g.kc1 * (p - q1) - g.kc2 * (dp - dq1)",
             "        fm = -g.kc1 * (p - q1) - g.kc2 * (dp - 0.0 * dq1)", (_SIM,), "solve_ivp"),
    Mutation("conventional-digital-delay-ignored", "onedof/controllers/position_exchange.py",
             "        fm = -g.kc1 * (p - q1_del) - g.kc2 * (dp - (q1_del - q1_del_prev) / t)",
             "        fm = -g.kc1 * (p - q1) - g.kc2 * (dp - (q1_del - q1_del_prev) / t)",
             (_SIM,), "digital"),
    Mutation("plant-c1-doubled", "onedof/plant.py",
             "a[DQ1, DQ1] = -sl.c1 / sl.m1", "a[DQ1, DQ1] = -2 * sl.c1 / sl.m1",
             (_SIM,), "solve_ivp"),
    Mutation("plant-tip-link-1.5", "onedof/plant.py",
             "a[DQ2, Q1] = sl.kl / sl.m2", "a[DQ2, Q1] = 1.5 * sl.kl / sl.m2",
             ("tests/onedof/test_steady_state.py",), "oracle"),
)


def _run(m: Mutation, timeout_s: float) -> tuple[str, float]:
    path = SRC / m.path
    text = path.read_text(encoding="utf-8")
    if text.count(m.old) != 1:
        return "stale", 0.0  # the code changed: update the mutation
    t0 = time.perf_counter()
    try:
        path.write_text(text.replace(m.old, m.new), encoding="utf-8")
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                   *m.tests, *(["-k", m.select] if m.select else [])]
            try:
                rc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True,
                                    timeout=timeout_s, check=False).returncode
            except subprocess.TimeoutExpired:
                return "timeout", time.perf_counter() - t0
    finally:
        path.write_text(text, encoding="utf-8")
    # 1: a test failed (killed); 0: all passed (survived); 5: no test selected
    verdict = {0: "survived", 1: "killed", 5: "no-tests"}.get(rc, f"error({rc})")
    return verdict, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="run the mutations whose name contains these")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    ap.add_argument("--timeout-s", type=float, default=1800.0, help="per mutation")
    args = ap.parse_args(argv)
    chosen = [m for m in MUTATIONS if not args.names or any(n in m.name for n in args.names)]
    if args.list:
        for m in chosen:
            print(f"{m.name:28s} {m.path}: {m.old.strip().splitlines()[0]!r}")
        return 0
    bad = 0
    for m in chosen:
        verdict, dt = _run(m, args.timeout_s)
        bad += verdict != "killed"
        print(f"{m.name:28s} {verdict:9s} {dt:7.1f} s", flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
