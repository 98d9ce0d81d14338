"""Same inputs, same numbers (issue 24): ``flexteleop reproduce`` run twice gives
identical ``summary.json`` numbers, bit for bit.

The first run compiles the numba kernels into a fresh ``NUMBA_CACHE_DIR``, the second
loads them from it; the two runs also differ in Python's string-hash seed (set and dict
orders of strings) and in the number of BLAS threads, which must change nothing. The
figures cover the three kinds of computing behind the numbers: the 1-DOF simulator's
numba kernel with its contact events (``fig3``, and ``transparency``'s time-domain
check), seeded global optimisation (``passivity``'s differential evolution) and the
all-frequency passivity test (``passivity``). Only the provenance blocks and wall times
may differ.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import flexteleop

FIGURES = ("fig3", "transparency", "passivity")


def _numbers(x: Any, path: str = "") -> dict[str, Any]:
    """Flatten a summary to ``path -> leaf``, without provenance and wall times."""
    if isinstance(x, dict):
        out: dict[str, Any] = {}
        for k, v in x.items():
            if k == "provenance" or "wall" in k:
                continue
            out.update(_numbers(v, f"{path}/{k}"))
        return out
    if isinstance(x, list):
        out = {}
        for i, v in enumerate(x):
            out.update(_numbers(v, f"{path}[{i}]"))
        return out
    return {path: x}


def _reproduce(out: Path, cache: Path, hash_seed: str, blas_threads: str | None) -> dict:
    env = dict(os.environ)
    src = str(Path(flexteleop.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [env.get("PYTHONPATH")])])
    env["NUMBA_CACHE_DIR"] = str(cache)
    env["PYTHONHASHSEED"] = hash_seed
    env["MPLBACKEND"] = "Agg"
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.pop(var, None)
        if blas_threads is not None:
            env[var] = blas_threads
    proc = subprocess.run(
        [sys.executable, "-m", "flexteleop.cli.main", "reproduce", "--out", str(out),
         *FIGURES], env=env, capture_output=True, text=True, timeout=900, check=False)
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "summary.json").read_text())


@pytest.mark.slow
def test_two_runs_one_with_a_fresh_numba_cache_give_identical_numbers(tmp_path):
    cache = tmp_path / "numba_cache"  # empty: the first run compiles every kernel
    first = _reproduce(tmp_path / "a", cache, "1", None)
    assert any(cache.rglob("*.nbi")), "the first run did not fill the fresh numba cache"
    second = _reproduce(tmp_path / "b", cache, "2", "1")  # kernels loaded from the cache
    a, b = _numbers(first), _numbers(second)
    assert set(a) == set(b)
    assert {k.split("/")[1] for k in a} == set(FIGURES)
    differ = {k: (a[k], b[k]) for k in a if a[k] != b[k]}
    assert not differ, f"{len(differ)} numbers differ, e.g. {list(differ.items())[:5]}"
    # the numbers compared are the computed ones (not only labels): the optimiser's
    # growth rate and the simulator's felt stiffness are among them
    assert isinstance(
        a["/passivity/proposed/worst_passive_termination/kh_max_1e4/growth_rate_1_per_s"],
        float)
    assert isinstance(a["/fig3/force_ratio_slope_1"], float)
