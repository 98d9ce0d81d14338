"""Agreement with an independent scipy shooting solver, and the convergence order."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from flexteleop.mechanics.tubes.torsional import PrecurvedSection, Tube, TubeRobot
from flexteleop.mechanics.tubes.torsional._kernels import INTEGRATOR_ORDER

from .tubes_reference import guess_from_solution, ref_tubes_from_robot, solve_reference

_LOG: list[tuple[int, float]] = []


@st.composite
def robots(draw):  # type: ignore[no-untyped-def]
    n = draw(st.integers(1, 4))
    ri = draw(st.floats(0.2e-3, 0.35e-3))
    ends = [draw(st.floats(0.02, 0.06))]  # outermost first, then inward
    starts = [-draw(st.floats(0.0, 0.05))]
    for _ in range(n - 1):
        ends.append(ends[-1] + draw(st.floats(0.0, 0.04)))
        starts.append(starts[-1] - draw(st.floats(0.0, 0.03)))
    ends = ends[::-1]
    starts = starts[::-1]  # innermost first
    tubes = []
    for i in range(n):
        ro = ri + draw(st.floats(0.05e-3, 0.15e-3))
        L = ends[i] - starts[i]
        nsec = draw(st.integers(0, 2))
        secs = []
        left = L
        for _ in range(nsec):
            ln = draw(st.floats(0.2, 0.6)) * left
            secs.append(PrecurvedSection(ln, (draw(st.floats(-15, 15)), draw(st.floats(-15, 15)))))
            left -= ln
        tubes.append(Tube(outer_radius_m=ro, inner_radius_m=ri, length_m=L,
                          youngs_modulus_Pa=draw(st.floats(40e9, 80e9)),
                          poisson_ratio=draw(st.floats(0.25, 0.4)), sections=tuple(secs[::-1])))
        ri = ro + 0.02e-3
    alpha = [draw(st.floats(-np.pi, np.pi)) for _ in range(n)]
    F = [draw(st.floats(-0.05, 0.05)) for _ in range(3)]
    M = [draw(st.floats(-5e-4, 5e-4)) for _ in range(3)]
    g = draw(st.sampled_from([None, [0.0, -9.81, 0.0]]))
    # 1 mm steps: the 1e-9 m agreement must hold for large deflections too (docs)
    return TubeRobot(tuple(tubes), max_step_m=1e-3), alpha, starts, F, M, g


@settings(max_examples=8, derandomize=True, deadline=None)
@given(robots())
def test_tubes_agree_with_scipy_reference(case) -> None:  # type: ignore[no-untyped-def]
    robot, alpha, beta, F, M, g = case
    _LOG.append((robot.n_tubes, float(np.abs(F).max())))
    sol = robot.solve(alpha, beta, F, M, gravity_m_s2=g)
    assert sol.converged
    p, Rt, _ = solve_reference(ref_tubes_from_robot(robot), alpha, beta, F, M,
                               gravity=(0, 0, 0) if g is None else g,
                               guess=guess_from_solution(sol))
    np.testing.assert_allclose(sol.tip_position_m, p, atol=1e-9, rtol=0)
    np.testing.assert_allclose(sol.tip_rotation, Rt, atol=1e-8, rtol=0)


def test_tubes_convergence_order() -> None:
    """Fit log(tip error) against log(step): slope = INTEGRATOR_ORDER (= 4)."""
    def mk(ro, ri, L, pl, u):  # type: ignore[no-untyped-def]
        return Tube.with_precurved_tip(outer_radius_m=ro, inner_radius_m=ri, length_m=L,
                                       precurved_length_m=pl, precurvature_per_m=u,
                                       youngs_modulus_Pa=58e9, poisson_ratio=0.3)
    tubes = (mk(0.4e-3, 0.3e-3, 0.30, 0.08, [0, 12.0]), mk(0.6e-3, 0.45e-3, 0.22, 0.1, [0, 8.0]),
             mk(0.9e-3, 0.7e-3, 0.15, 0.06, [3, 5.0]))
    args = ([0.5, -1.0, 2.0], [-0.1, -0.07, -0.045], [0.02, -0.01, 0.03], [1e-4, -2e-4, 3e-4])
    ref = TubeRobot(tubes, max_step_m=1.25e-4).solve(*args).tip_position_m
    hs = np.array([1.6e-2, 8e-3, 4e-3, 2e-3, 1e-3, 5e-4])
    err = [np.linalg.norm(TubeRobot(tubes, max_step_m=h).solve(*args).tip_position_m - ref)
           for h in hs]
    slope = np.polyfit(np.log(hs[:4]), np.log(err[:4]), 1)[0]
    assert abs(slope - INTEGRATOR_ORDER) < 0.3
    # docs/tubes.md "Convergence" table is this case (two significant digits)
    doc = (Path(__file__).resolve().parents[4] / "docs" / "tubes.md").read_text("utf-8")
    row = next(line for line in doc.splitlines() if line.startswith("| tip error (m) |"))
    table = [float(c) for c in row.strip("|").split("|")[1:]]
    np.testing.assert_allclose(err, table, rtol=0.045)  # 2-digit rounding


def test_tubes_reference_cases_cover_n_and_loads() -> None:
    """The seeded examples above include several tube counts and nonzero loads."""
    if not _LOG:  # run alone: run the examples here (derandomized, so the same ones)
        test_tubes_agree_with_scipy_reference()
    assert _LOG
    assert len({n for n, _ in _LOG}) >= 3
    assert any(f > 0 for _, f in _LOG)


def test_tubes_four_tubes_sections_distributed_load_vs_reference() -> None:
    """Four tubes, two-section tubes (TOML form), uniform load and gravity together."""
    text = ""
    radii = [(0.00030, 0.00022), (0.00045, 0.00033), (0.00060, 0.00048), (0.00080, 0.00065)]
    lengths = [0.32, 0.26, 0.21, 0.16]
    for k, ((ro, ri), L) in enumerate(zip(radii, lengths, strict=True)):
        text += f"""
[[tube]]
outer_radius_m = {ro}
inner_radius_m = {ri}
length_m = {L}
youngs_modulus_Pa = 6.0e10
shear_modulus_Pa = 2.3e10
[[tube.section]]
length_m = 0.03
precurvature_per_m = [{2.0 + k}, {4.0 - k}]
[[tube.section]]
length_m = 0.02
precurvature_per_m = [0.0, {12.0 - 2 * k}]
"""
    robot = TubeRobot.from_toml_text(text, "four.toml")
    assert [len(t.sections) for t in robot.tubes] == [2, 2, 2, 2]
    alpha = [0.4, -1.2, 2.2, 0.1]
    beta = [-0.2, -0.17, -0.14, -0.11]
    F = [0.01, -0.02, 0.015]
    M = [2e-4, 1e-4, -3e-4]
    f = [0.0, 0.3, -0.1]
    g = [0.0, 0.0, -9.81]
    sol = robot.solve(alpha, beta, F, M, distributed_force_N_per_m=f, gravity_m_s2=g)
    p, Rt, _ = solve_reference(ref_tubes_from_robot(robot), alpha, beta, F, M, f_dist=f,
                               gravity=g, guess=guess_from_solution(sol))
    np.testing.assert_allclose(sol.tip_position_m, p, atol=1e-9, rtol=0)
    np.testing.assert_allclose(sol.tip_rotation, Rt, atol=1e-8, rtol=0)
    # the distal part of the backbone is carried by tube 1 alone
    assert sol.tube_present[-1].tolist() == [True, False, False, False]
    assert sol.tube_present[0].all()
