"""Result attributes carry their unit in the name, as the columns of a data file do.

Every dataclass field and public property of the public simulation results of both
systems (and of the CTR analysis and kinematics results) ends in one of
:data:`flexteleop.files.tables.UNIT_SUFFIXES` or ``_hz``, and every ``to_columns()`` key
in one of :data:`~flexteleop.files.tables.UNIT_SUFFIXES` (``t_s``,
``master_position_m``, ``joints_rad_m`` for a joint vector of rad and m, ...) or is in
the short allow-list of its class: names that are dimensionless, non-numeric or of
mixed units (with the reason). Adding a field ``t`` or ``tip_force`` fails here
(docs/conventions.md, "Units").
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexteleop.ctr.analysis.steady_state import CtrSteadyState, StiffnessResult
from flexteleop.ctr.kinematics import IKChoice
from flexteleop.ctr.simulate import CtrSimulationResult
from flexteleop.ctr5.analysis.palpation import Ctr5PalpationScan
from flexteleop.ctr5.analysis.stability import OperatingPoint, SimulationCheck
from flexteleop.ctr5.simulate import Ctr5SimulationResult
from flexteleop.files.tables import UNIT_SUFFIXES
from flexteleop.mechanics.rod import RodSolution
from flexteleop.mechanics.tubes.pair import IKResult
from flexteleop.mechanics.tubes.torsional.solver import TubeSolution
from flexteleop.onedof.simulate import SimulationResult
from flexteleop.runtime.loop import LoopResult, TickTiming

#: Names without a unit suffix, per class, each dimensionless / non-numeric / mixed.
ALLOWED: dict[type, frozenset[str]] = {
    CtrSimulationResult: frozenset({
        "saturated",      # bool per tick
        "counters",       # event counts
        "message",        # text
        "health",         # RunHealth verdict
        "status",         # text (property)
    }),
    Ctr5SimulationResult: frozenset({
        "saturated", "unstable_limited",  # bool per tick
        "stability_margin",               # dimensionless (1 at the tip, <= 0 unstable)
        "joint_names", "counters", "message",
        "health", "status",               # RunHealth verdict, text (property)
    }),
    SimulationResult: frozenset({
        "status", "message", "controller", "derivative", "extra",  # codes, text, dict
        "success",                                                  # bool (property)
        "spectral_radius",                                           # dimensionless
        "n_steps", "n_switch_intervals", "n_events", "nfev",        # counts
    }),
    LoopResult: frozenset({"ticks", "timing", "deadline_misses", "stopped_early"}),
    TickTiming: frozenset(),
    CtrSteadyState: frozenset({
        "residual",  # norm of rad, rad and mm components (mixed units)
        "nfev", "saturated",
    }),
    StiffnessResult: frozenset({"base"}),  # a CtrSteadyState
    IKResult: frozenset({"reached", "reason"}),
    IKChoice: frozenset({"saturated", "reason"}),
    OperatingPoint: frozenset({
        "jacobian", "model_jacobian",  # columns m/rad or m/m by joint (mixed)
        "stable", "margin",            # bool, dimensionless
        "tangent",                     # unit vector
    }),
    SimulationCheck: frozenset({"stable", "diverged", "message", "health"}),
    Ctr5PalpationScan: frozenset({"scan", "converged"}),  # a PalpationScan; bool per site
    TubeSolution: frozenset({
        "rotations", "tip_rotation", "stability_det", "stability_margin",  # dimensionless
        "tube_present", "converged", "stable",                            # bool
        "iterations", "n_integrations", "message", "_ctx",                # counts, text
        "compliance", "jacobian",                                         # mixed units
        # deprecated aliases of the unit-suffixed fields (kept for one release)
        "s", "positions", "tube_angles", "tube_torsions", "curvature", "internal_force",
        "internal_moment", "residual", "stability_s",
    }),
    RodSolution: frozenset({
        "rotations", "tip_rotation",                                      # dimensionless
        "converged", "stable", "iterations", "n_integrations", "method", "message",
        "status", "stability_index", "n_continuation_steps", "n_rejected_steps",
        "n_bifurcations", "bifurcation_load_fraction",                   # load ratio
        # deprecated aliases of the unit-suffixed fields (kept for one release)
        "s", "positions", "internal_force", "internal_moment", "curvature", "residual",
        "max_rotation_per_element", "tip_position", "internal_force_body",
        "internal_moment_body", "n", "m", "u",
    }),
}


#: The column suffixes, plus ``_hz``: the package spells rates ``rate_hz`` (``--rate-hz``).
SUFFIXES = (*UNIT_SUFFIXES, "_hz")


def _has_unit(name: str, suffixes: tuple[str, ...] = SUFFIXES) -> bool:
    return any(name.endswith(sfx) and len(name) > len(sfx) for sfx in suffixes)


def _public_names(cls: type) -> list[str]:
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    names += [n for klass in cls.__mro__ for n, v in vars(klass).items()
              if isinstance(v, property) and not n.startswith("_")]  # inherited too
    return names


@pytest.mark.parametrize("cls", list(ALLOWED), ids=lambda c: c.__name__)
def test_every_result_attribute_carries_its_unit(cls: type) -> None:
    bad = [n for n in _public_names(cls) if not _has_unit(n) and n not in ALLOWED[cls]]
    assert not bad, f"{cls.__name__}: no unit suffix on {bad}"


@pytest.mark.parametrize("cls", list(ALLOWED), ids=lambda c: c.__name__)
def test_allow_list_names_exist(cls: type) -> None:
    """A stale allow-list entry would silently admit a future field of that name."""
    assert ALLOWED[cls] <= set(_public_names(cls))


def test_the_check_fails_on_a_field_without_unit() -> None:
    @dataclasses.dataclass
    class Bad:
        t: float
        tip_position: float
        t_s: float

    assert [n for n in _public_names(Bad) if not _has_unit(n)] == ["t", "tip_position"]


def _ctr_result(n: int = 4) -> CtrSimulationResult:
    v = np.zeros((n, 3))
    return CtrSimulationResult(np.arange(n) * 1e-3, v, v, v, v, v, v, v, v,
                               np.zeros(n, dtype=bool), np.zeros(1), np.zeros((1, 5, 3)),
                               {}, "")


def _ctr5_result(n: int = 4) -> Ctr5SimulationResult:
    v = np.zeros((n, 3))
    j = np.zeros((n, 5))
    names = ["alpha_1", "alpha_2", "alpha_3", "beta_1", "beta_2_3"]
    return Ctr5SimulationResult(np.arange(n) * 1e-3, v, v, v, v, j, j, v, v,
                                np.zeros(n, dtype=bool), np.zeros(n, dtype=bool),
                                np.full(n, np.nan), names, {}, "")


@pytest.mark.parametrize("make", [_ctr_result, _ctr5_result], ids=["ctr", "ctr5"])
def test_columns_carry_units_and_match_the_attributes(make) -> None:  # type: ignore[no-untyped-def]
    res = make()
    cols = res.to_columns()
    assert all(_has_unit(k, UNIT_SUFFIXES) for k in cols), cols.keys()
    # the attribute and the column of the same quantity share name and unit
    assert cols["t_s"] is res.t_s
    for key, attr in (("p", "master_position_m"), ("q", "tip_position_m"),
                      ("qm", "measured_tip_m"), ("qd", "q_desired_m")):
        np.testing.assert_array_equal(cols[f"{key}_x_m"], getattr(res, attr)[:, 0])
    for key, attr in (("fs", "master_force_N"), ("fe", "tip_force_N")):
        np.testing.assert_array_equal(cols[f"{key}_z_N"], getattr(res, attr)[:, 2])
