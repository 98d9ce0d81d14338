"""Every script in examples/ runs headless, exits 0, writes its PNG, and its numbers hold.

Each script prints lines ``label: measured M unit | analytic A unit | ... diff`` where
the analytic value is computed in the script from a formula or an independent method
(eq. (8), FL³/3EI, the elastica's elliptic integrals, the arc of eq. (13), piecewise
arcs, central differences, a tick map's eigenvalues, ...). The tolerances below are set
here, per check, from what each comparison can achieve (integration tolerance,
neglected O(α²) terms, optimiser tolerance, the decay left at the end of a run), not
from the scripts' output; a check that disappears from a script's output fails the test
too. Without ``--out`` a script must leave nothing in the temporary directory.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

CHECK = re.compile(
    r"^(?P<label>.+?): measured (?P<m>\S+) \S+ \| analytic (?P<a>\S+) \S+ \| "
    r"(?P<kind>rel|abs)\. diff", re.M)

# script -> {label: tolerance}; relative for "rel. diff" lines, absolute (SI) for "abs."
TOLERANCES: dict[str, dict[str, float]] = {
    "one_dof_quickstart.py": {
        # steady state held until the slowest mode decayed by 1e-7
        "proposed kt static": 1e-6,
        "proposed force ratio fh/(-fe)": 1e-6,
        "conventional kt static": 1e-6,
        "conventional force ratio fh/(-fe)": 1e-6,
        # transient decayed by 1e-4 before the fit; FOH error of fh ~1e-6
        "proposed Fig. slope fh/p at 0.5 Hz": 1e-4,
        "conventional Fig. slope fh/p at 0.5 Hz": 1e-4,
    },
    "one_dof_custom_controller.py": {
        "force ratio fh/(-fe)": 1e-6,
        "kt": 1e-6,
        # linear algebra at omega = 0 on the bridged linear model
        "Zt(0) linear model": 1e-9,
    },
    "one_dof_stability_and_transparency.py": {
        # linear algebra at omega = 0; eta is invariant under Y -> Z = inv(Y)
        **{f"{c} Zt(0)": 1e-9 for c in ("proposed", "conventional", "feedforward")},
        **{f"{c} eta(1 rad/s) from Z": 1e-9
           for c in ("proposed", "conventional", "feedforward")},
    },
    "rod_cantilever.py": {
        # linear beam theory neglects O(alpha^2), alpha = 0.01
        "alpha=0.01 tip deflection": 1e-4,
        "alpha=0.01 tip slope": 1e-4,
        # 100 nodes, order 4, against the exact elliptic-integral solution
        "alpha=2 tip deflection (elastica)": 1e-6,
    },
    "ctr_kinematics_roundtrip.py": {
        "FK tip radius": 1e-12,  # m
        "FK tip z": 1e-12,  # m
        "IK branch 0 |t1 - t2|": 1e-9,  # rad
        "IK branch 1 |t1 - t2|": 1e-9,  # rad
        # nearest point: bounded optimisation, then snapped to the closed form
        "too long nearest distance": 1e-6,  # m
        "too long |nearest - analytic point|": 1e-6,  # m
        "too curved nearest distance": 1e-6,  # m
        "too curved |nearest - analytic point|": 1e-6,  # m
    },
    "ctr_free_space_step.py": {
        # after 1.5 s the tip error is below 1e-6 m (0.6 s past settling)
        "final extension l": 1e-6,  # m
        "final theta1": 1e-4,  # rad
        "final theta2": 1e-4,  # rad
        "final tip z": 1e-6,  # m
    },
    "tubes_fig5_robot.py": {
        # RK4 at the default 2 mm step: 1.1e-9 m on fig5 (docs/tubes.md, convergence)
        "aligned tip x (piecewise arcs)": 1e-8,  # m
        "aligned tip y (planar)": 1e-12,  # m, exactly planar: no torsion when aligned
        "aligned tip z (piecewise arcs)": 1e-8,  # m
        # IFT partials on a 2x coarser grid, ~(2h)^4 < 1e-6; central differences of
        # full solves O(h^2) = 1e-10 (docs/tubes.md: the project's bound is 1e-5)
        "joint Jacobian max |J - J_fd| / max |J|": 1e-5,  # 1
        # +-dF cancels the O(dF^2) term; O(alpha^2) ~ 2e-5 remains, alpha ~ 4e-3
        "compliance |C dF| vs loaded deflection": 1e-4,
        "compliance direction |C dF - deflection|": 1e-4 * 1.5e-4,  # m: 1e-4 of |C dF| ~ 1.5e-4 m
    },
    "ctr5_step.py": {
        # from the 2 % band (0.11 mm) at ~0.32 s the slow axial mode (tau ~ 69 ms) decays
        # by exp(-9.9) by 1 s: ~5e-9 m predicted, 20x room
        "final tip x vs master": 1e-7,  # m
        "final tip y vs master": 1e-7,  # m
        "final tip z vs master": 1e-7,  # m
        "solve(final joints) tip vs master": 1e-7,  # m
        # the recursion assumes J P = I: the DLS damping (lambda = 1e-4 against the
        # weighted axial singular value ~7.5e-3) shifts 1 - rho by ~2e-4 of itself;
        # the controller's coarse-grid Jacobian adds ~2e-6
        "tail time constant": 1e-3,
    },
    "serve_with_bridge.py": {
        # rest after 3000 server ticks of a loop with spectral radius 0.991 (0.993 with a
        # two-tick delay: scenarios/teleop_1khz.toml): 0.993^3000 ~ 1e-9 of the step; a
        # bridge that is late for a tick adds delay, so 1e-5 (0.996^3000 ~ 6e-6)
        "held master force fm (last reply)": 1e-5,
        "held master position p (bridge)": 1e-5,
        "held master position p (server log)": 1e-5,
        "held slave tip q2 (server log)": 1e-5,
        "held tissue force fe (server log)": 1e-5,
    },
    "campaign_digital_stability.py": {
        # a simple eigenvalue of two 10x10 formulations of the same tick: rounding only
        **{f"ke={ke} rate={r} spectral radius": 1e-10
           for ke, r in (("300", "1000"), ("300", "2000"), ("3000", "2000"))},
        # printed only where rho^n < 1e-8: the transient left is below 1e-8 of the step
        **{f"ke=300 rate={r} rest {q}": 1e-7 for r in ("1000", "2000")
           for q in ("|p - q2|", "|fe|")},
    },
}


def _run(name: str, *args: str, **env: str) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True,
                          text=True, env={**os.environ, "MPLBACKEND": "Agg", **env},
                          timeout=600)
    assert proc.returncode == 0, f"{name} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


def run_example(name: str, out: Path) -> str:
    proc = _run(name, "--out", str(out))
    assert "Warning" not in proc.stderr, proc.stderr
    pngs = list(out.glob("*.png"))
    assert len(pngs) == 1 and pngs[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    return proc.stdout


@pytest.mark.parametrize("name", ["ctr_kinematics_roundtrip.py", "serve_with_bridge.py",
                                  "campaign_digital_stability.py"])
def test_example_without_out_leaves_no_temporary_folder(name, tmp_path):
    # The shared helper (_common.output_dir) writes into a temporary folder and removes it
    # at exit; TMPDIR points the script's tempfile (and its subprocesses': the server, the
    # campaign's Dask workers) at an empty folder we can inspect.
    proc = _run(name, TMPDIR=str(tmp_path))
    assert "removed at exit" in proc.stdout
    assert not list(tmp_path.glob("flexteleop-*")), list(tmp_path.iterdir())
    assert not list(tmp_path.glob("dask-*")), list(tmp_path.iterdir())


def test_every_example_is_tested_and_listed():
    scripts = {p.name for p in EXAMPLES.glob("[!_]*.py")}  # _common.py is shared code
    assert scripts == set(TOLERANCES)
    readme = (EXAMPLES / "README.md").read_text(encoding="utf-8")
    assert all(f"`{s}`" in readme for s in scripts)


@pytest.mark.parametrize("name", sorted(TOLERANCES))
def test_example_runs_and_matches_its_formulas(name, tmp_path):
    for attempt in range(1, REAL_TIME_ATTEMPTS + 1 if name in REAL_TIME else 2):
        stdout = run_example(name, tmp_path / f"attempt{attempt}")
        failures = _failed_checks(name, stdout)
        if not failures or name not in REAL_TIME or _missed_fraction(stdout) <= MAX_MISSED:
            break
    assert not failures, f"{name}: {failures}\n{stdout}"
    extra = EXTRA_CHECKS.get(name)
    if extra is not None:
        extra(stdout)


#: Examples that run a session on the wall clock. On an overloaded machine (the suite's
#: other workers share its cores) the server misses deadlines and reuses stale poses, and
#: the 1-DOF loop then behaves like a slower, unstable one: such a session is no real-time
#: measurement. It is run again, at most REAL_TIME_ATTEMPTS times in all, but only while
#: it missed more than MAX_MISSED of its deadlines; with the deadlines kept, a wrong
#: number fails at once.
REAL_TIME = {"serve_with_bridge.py"}
REAL_TIME_ATTEMPTS = 3
MAX_MISSED = 0.02


def _missed_fraction(stdout: str) -> float:
    m = re.search(r"^server: (\d+) ticks at \S+ Hz, (\d+) deadline misses", stdout, re.M)
    assert m is not None, stdout
    return int(m[2]) / int(m[1])


def _failed_checks(name: str, stdout: str) -> list[str]:
    checks = {m["label"]: m for m in CHECK.finditer(stdout)}
    assert set(checks) == set(TOLERANCES[name]), stdout
    failed = []
    for label, tol in TOLERANCES[name].items():
        m = checks[label]
        measured, analytic = float(m["m"]), float(m["a"])
        scale = abs(analytic) if m["kind"] == "rel" else 1.0
        if not abs(measured - analytic) <= tol * scale:
            failed.append(label)
    return failed


def _custom_controller(stdout: str) -> None:
    # the hand-driven device loop and simulate_1dof run the same controller
    dev = float(re.search(r"max \|dp\|/max \|p\| = (\S+)", stdout)[1])
    assert dev < 1e-6
    assert "'fh'" not in stdout and "'fe'" not in stdout  # no force in a Measurement


def _stability(stdout: str) -> None:
    # Sec. II-D's passivity claim fails for the proposed controller, holds for ref. [8]
    verdicts = re.findall(r"absolutely stable (True|False)", stdout)
    assert verdicts == ["False", "True", "False"]
    decays, grows = re.findall(r"growth ratio (\S+)", stdout)
    assert float(decays) < 1.0 < float(grows)


def _ctr_step(stdout: str) -> None:
    err = float(re.search(r"final tip error (\S+) m", stdout)[1])
    settle = float(re.search(r"settling time \(2 % band\) (\S+) s", stdout)[1])
    assert err < 1e-6 and 0.0 < settle < 1.5


def _tubes(stdout: str) -> None:
    # every configuration is stable; the margin is 1 at the tip, so min det U <= 1, and it
    # falls (but stays > 0) as tube 2 turns against the other two
    assert "stable False" not in stdout
    sweep = [float(m) for m in re.findall(r"alpha_2 \S+ rad: stable True, margin (\S+)", stdout)]
    assert len(sweep) == 13 and all(0.0 < m <= 1.0 + 1e-6 for m in sweep)
    assert sweep[-1] < 0.9 < sweep[0]


def _ctr5_step(stdout: str) -> None:
    assert "status ok" in stdout
    settle = float(re.search(r"settling time \(2 % band\) (\S+) s", stdout)[1])
    assert 0.0 < settle < 0.9  # settled before the tail window the time constant is fit on


def _serve(stdout: str) -> None:
    # the server's own summary: no fault, stopped by the bridge's disable, the broken
    # datagram dropped as non_finite and nothing else; no loss once it listened
    assert "faults [], final state DISABLED, stop disabled" in stdout
    assert "dropped other than non_finite 0, non_finite 1;" in stdout
    lost, bound = map(int, re.search(r"lost (-?\d+) \(.*lost <= (\d+)\)", stdout).groups())
    assert 0 <= lost <= bound


def _campaign(stdout: str) -> None:
    assert "6 cases, 6 done, 0 failed, 0 skipped" in stdout
    # simulated stable_bool, rho < 1 and ke below max_stable_stiffness, case by case
    assert "verdicts agree (simulation, eigenvalues, analytic boundary): True" in stdout
    sim = re.findall(r"simulated stable (True|False)", stdout)
    assert sorted(sim) == ["False"] * 3 + ["True"] * 3  # both sides of the boundary


EXTRA_CHECKS = {
    "campaign_digital_stability.py": _campaign,
    "serve_with_bridge.py": _serve,
    "tubes_fig5_robot.py": _tubes,
    "ctr5_step.py": _ctr5_step,
    "one_dof_custom_controller.py": _custom_controller,
    "one_dof_stability_and_transparency.py": _stability,
    "ctr_free_space_step.py": _ctr_step,
}
