"""Benchmark suite ``rod-ctr``: the CTR controller's model step, piece by piece.

Rows (medians per call, each with a scipy reference timed in the same run):

* exact rod solve at 100 nodes, cold (Newton from the unloaded tip frame);
* exact rod solve, warm-started from the previous ticks (the 1 kHz loop's case: the
  load ramps by +0.1 % per call and jumps back every 8 calls);
* one-pass rod solve (paper's approximation);
* CTR inverse kinematics (``flexteleop.mechanics.tubes.pair.inverse_kinematics_fast``);
* full controller model step: measured shape → û → exact rod solve → IK;
* the real controller tick, ``PositionExchangeCtrController.step`` (Figs. 11-12 set-up:
  readings recorded from the first 200 ticks of the closed loop, 21-station noise-free
  sensor with frames, 41-node model, default settings, after 20 warm-up ticks). This
  row has no reference: the same tick with the scipy shooting rod takes seconds.

The rod is the paper's Sec. IV-E tube pair at its initial joints (tip at z = 42 mm),
loaded by a tip force of 0.05 N (load parameter |F| L²/EI ≈ 0.3). The exact solves use
the :class:`~flexteleop.mechanics.rod.RodSolver` default tolerance (1e-10 rad on the tip frame).
"""

from __future__ import annotations

import numpy as np

from flexteleop.bench.registry import BenchRow, register_suite, time_call

_SUITE = "rod-ctr"
_N = 100
_F = np.array([0.02, 0.01, 0.04]) * (0.05 / np.linalg.norm([0.02, 0.01, 0.04]))


def _setup():  # type: ignore[no-untyped-def]
    from flexteleop.mechanics.rod import CurvatureEstimator, Rod, RodSolver
    from flexteleop.mechanics.tubes.pair import PAPER_SEC4E_INITIAL_JOINTS, TubePair, backbone

    pair = TubePair.paper_sec4e()
    joints = np.asarray(PAPER_SEC4E_INITIAL_JOINTS, dtype=float)
    bb = backbone(pair, joints, n_nodes=_N)
    K = np.diag(pair.stiffness_matrix).copy()
    rod = Rod(float(bb.s[-1]), K, np.tile(bb.curvature, (_N, 1)), _N)
    est = CurvatureEstimator(bb.s, n_nodes=_N)
    return pair, joints, bb, rod, est, RodSolver, K


@register_suite(_SUITE, "the CTR controller's model step: rod solves, inverse kinematics, "
                        "the controller tick, against scipy shooting")
def suite(repeats: int) -> list[BenchRow]:
    """Time the rod solves, the CTR IK and the full controller model step."""
    from flexteleop.bench._reference_rod import solve_rod_scipy
    from flexteleop.mechanics.rod import RodSolver
    from flexteleop.mechanics.tubes.pair import inverse_kinematics_fast, inverse_kinematics_numeric

    pair, joints, bb, rod, est, _, _ = _setup()
    ref_reps = max(3, repeats // 10)
    F = _F.copy()

    cold = RodSolver(rod)
    cold.solve_raw(F)
    t_scipy = time_call(lambda: solve_rod_scipy(rod, F), ref_reps, warmup=1)
    ref_name = "scipy shooting on the same rod (solve_ivp DOP853 + optimize.root)"
    rows = [
        BenchRow(_SUITE, "exact rod solve, 100 nodes (cold)", time_call(lambda: cold.solve_raw(F),
                 repeats), ref_name, t_scipy, 20e-6),
    ]

    warm = RodSolver(rod, warm_start=True)
    loads = [F * (1.0 + 1e-3 * k) for k in range(8)]
    state = {"k": 0}

    def warm_call() -> None:
        state["k"] = (state["k"] + 1) % 8
        warm.solve_raw(loads[state["k"]])

    warm_call()
    rows.append(BenchRow(_SUITE, "exact rod solve, 100 nodes (warm start)",
                         time_call(warm_call, repeats), ref_name, t_scipy, 20e-6))
    rows.append(BenchRow(_SUITE, "one-pass rod solve, 100 nodes",
                         time_call(lambda: cold.solve_raw(F, None, False), repeats), ref_name,
                         t_scipy, None))

    tip = bb.positions[-1] + np.array([0.0, 0.0, 0.002])
    t_ik = time_call(lambda: inverse_kinematics_fast(pair, tip, joints), repeats)
    t_ik_ref = time_call(lambda: inverse_kinematics_numeric(pair, tip, joints), ref_reps)
    rows.append(BenchRow(_SUITE, "CTR inverse kinematics (closed form)", t_ik,
                         "a numerical IK of the same pair (scipy least_squares)", t_ik_ref, None))

    # Full model step of the CTR controller (paper Sec. IV-D, Fig. 9): measured shape ->
    # curvature estimate -> rod loaded with -fs -> desired tip -> closed-form IK.
    positions = np.ascontiguousarray(bb.positions)
    step_solver = RodSolver(rod, warm_start=True)
    length = float(bb.s[-1])

    sstate = {"k": 0}

    def step() -> np.ndarray:
        # the load changes by 0.1 % per tick, as -fs does in the running loop
        sstate["k"] = (sstate["k"] + 1) % 8
        u = est.curvature(positions)
        step_solver.set_precurvature(u, length)
        step_solver.solve_raw(loads[sstate["k"]])
        return inverse_kinematics_fast(pair, step_solver.out_p[-1], joints)

    def step_ref() -> np.ndarray:
        from flexteleop.mechanics.rod import Rod

        u = est.curvature(positions).copy()
        sol = solve_rod_scipy(Rod(length, rod.stiffness, u, _N), F)
        return inverse_kinematics_numeric(pair, sol.positions[-1], joints)

    step()
    rows.append(BenchRow(_SUITE, "full model step (shape -> u -> rod -> IK)",
                         time_call(step, repeats),
                         "the same step with scipy's rod solve and a numerical IK",
                         time_call(step_ref, ref_reps, warmup=1), 50e-6))
    rows.append(_controller_step_row(repeats))
    return rows


def _record_closed_loop(n_ticks: int):  # type: ignore[no-untyped-def]
    """Readings of the Figs. 11-12 closed loop (the controller's inputs), first n ticks."""
    from flexteleop.ctr import (
        BackboneShapeSensor,
        CtrSlave,
        PositionExchangeCtrController,
        PositionSourceMaster,
        step_trajectory,
    )
    from flexteleop.mechanics.tubes.pair import (
        PAPER_SEC4E_INITIAL_JOINTS,
        PAPER_SEC4E_TARGET_Z,
        TubePair,
    )

    pair = TubePair.paper_sec4e()
    slave = CtrSlave(pair, np.asarray(PAPER_SEC4E_INITIAL_JOINTS), n_nodes=41)
    q0 = slave.state().tip
    master = PositionSourceMaster(
        step_trajectory(q0, np.array([q0[0], q0[1], PAPER_SEC4E_TARGET_Z]), 0.0))
    sensor = BackboneShapeSensor(21)
    ctrl = PositionExchangeCtrController(pair)
    log = []
    for k in range(n_ticks):
        reading, mr = sensor.read(slave), master.read()
        if k == 0:
            ctrl.reset(reading, mr)
        cmd = ctrl.step(reading, mr)
        log.append((reading, mr))
        master.advance(cmd.master_force, ctrl.dt)
        slave.advance(cmd.joints, ctrl.dt)
    return pair, log


def _controller_step_row(repeats: int) -> BenchRow:
    """Median of the real ``PositionExchangeCtrController.step`` over recorded readings."""
    from flexteleop.ctr import PositionExchangeCtrController

    pair, log = _record_closed_loop(200)
    ctrl = PositionExchangeCtrController(pair)
    warmup = 20
    state = {"k": 0}

    def tick() -> None:
        k = state["k"]
        if k == 0:  # (re)start the replay: reset and warm up (one slow sample per replay;
            # the median ignores it)
            ctrl.reset(*log[0])
            for reading, mr in log[:warmup]:
                ctrl.step(reading, mr)
            k = warmup
        ctrl.step(*log[k])
        state["k"] = (k + 1) % len(log)

    # No reference: the same tick with the scipy shooting rod (solve_ivp + root, loaded
    # and unloaded solves) took 2-46 s per tick on these readings (|F| L²/EI ≈ 4 at the
    # start of the step), too slow and erratic to time here (docs/ctr-teleop.md).
    return BenchRow(
        _SUITE, "controller tick: PositionExchangeCtrController.step (41 nodes, 21 frames)",
        time_call(tick, repeats), None, None, 50e-6)
