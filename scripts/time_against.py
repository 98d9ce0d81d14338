#!/usr/bin/env python3
"""Time ``make demo``'s reproduce and the test suite here against an earlier revision.

Usage (from the repository root, with the environment ``make`` built)::

    .venv/bin/python scripts/time_against.py main            # a git revision
    .venv/bin/python scripts/time_against.py /path/to/checkout --rounds 2
    .venv/bin/python scripts/time_against.py main --only demo

For a revision, a detached ``git worktree`` of it is made in a temporary folder (removed
at the end). Both trees run with *this* Python (``sys.executable``) and their own
sources first on ``PYTHONPATH``: the demo is ``python -m flexteleop.cli.main reproduce
--out <tmp>`` (what ``make demo`` runs, without its install step), the suite is
``python -m pytest -p no:cacheprovider`` in the tree's folder, with that tree's own
pytest settings. The runs alternate (old, new, then new, old in the next round ...), so
a change of machine load hits both sides alike. Wall and CPU time (this process's
children, user + system) are printed per run, and at the end the two ratios
new / old of the median wall times, with the load average before and after (a machine
busy with other work gives a ratio near 1 for anything parallel).

numba compiles its kernels on first use in a tree and caches them on disk: a fresh
worktree pays that once. ``--warmup`` (the default) runs the demo of each side once,
untimed, before timing; ``--no-warmup`` skips it when both trees have run before.

Only the standard library is used.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _cpu_s() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _load() -> str:
    try:
        return "/".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def _run(tree: Path, what: str, log: Path) -> tuple[float, float, int]:
    """Run ``what`` ("demo" or "test") in ``tree``; return wall s, CPU s, exit status."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    with tempfile.TemporaryDirectory(prefix="flexteleop-time-") as tmp:
        if what == "demo":
            cmd = [sys.executable, "-m", "flexteleop.cli.main", "reproduce", "--out",
                   str(Path(tmp) / "results")]
        else:
            cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"]
        c0, t0 = _cpu_s(), time.perf_counter()
        with log.open("ab") as fh:
            fh.write(f"\n$ cd {tree} && {' '.join(cmd)}\n".encode())
            fh.flush()
            status = subprocess.run(cmd, cwd=tree, env=env, stdout=fh, stderr=fh,
                                    check=False).returncode
        return time.perf_counter() - t0, _cpu_s() - c0, status


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("old", help="earlier revision (git rev) or the folder of a checkout")
    ap.add_argument("--rounds", type=int, default=1, help="timed runs per side and task")
    ap.add_argument("--only", choices=("demo", "test"), help="time one task only")
    ap.add_argument("--warmup", action=argparse.BooleanOptionalAction, default=True,
                    help="run each side's demo once, untimed, first (numba caches)")
    ap.add_argument("--log", type=Path,
                    default=Path(tempfile.gettempdir()) / "flexteleop-time-against.log",
                    help="the runs' output goes here [default: %(default)s]")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error("--rounds must be >= 1")
    tasks = [args.only] if args.only else ["demo", "test"]
    made: Path | None = None
    old = Path(args.old)
    if not (old / "src" / "flexteleop").is_dir():
        made = Path(tempfile.mkdtemp(prefix="flexteleop-old-")) / "tree"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(made),
                        args.old], check=True, stdout=subprocess.DEVNULL)
        old = made
    sides = {"old": old.resolve(), "new": ROOT}
    args.log.write_text("")
    print(f"old: {sides['old']}\nnew: {sides['new']}\nlog: {args.log}\n"
          f"cores: {os.cpu_count()}, load average before: {_load()}", flush=True)
    walls: dict[tuple[str, str], list[float]] = {}
    failed = False
    try:
        if args.warmup and "demo" in tasks:
            for side, tree in sides.items():
                print(f"warm-up: demo ({side}) ...", flush=True)
                _run(tree, "demo", args.log)
        for what in tasks:
            for r in range(args.rounds):
                order = ["old", "new"] if r % 2 == 0 else ["new", "old"]
                for side in order:
                    wall, cpu, status = _run(sides[side], what, args.log)
                    failed |= status != 0
                    walls.setdefault((what, side), []).append(wall)
                    print(f"{what:5s} {side}: {wall:8.1f} s wall, {cpu:8.1f} s CPU, "
                          f"exit {status}, load {_load()}", flush=True)
    finally:
        if made is not None:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(made)], check=False)
            shutil.rmtree(made.parent, ignore_errors=True)
    print(f"load average after: {_load()}")
    for what in tasks:
        o = statistics.median(walls[(what, "old")])
        n = statistics.median(walls[(what, "new")])
        print(f"ratio {what}: new/old = {n / o:.3f} ({n:.1f} s / {o:.1f} s, median wall)")
    if failed:
        print(f"some runs failed (non-zero exit): see {args.log}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
