"""A tiny campaign on a local Dask cluster: is the digital 1-DOF loop stable, case by case?

A campaign file written here (docs/campaigns.md) crosses the environment stiffness ke
(300, 3000, 10000 N/m) with the controller rate (1, 2 kHz) for the digital proposed
controller (paper eqs. (3)-(5), the softer gains of the shipped `digital-1dof` campaign),
10 s under a 1 N hold. `flexteleop campaign` runs the 6 cases on a LocalCluster (one
worker process: the cases take milliseconds) that it starts and stops itself (no
dashboard), into a results folder; the script reads `results.csv` back and checks every
row against

* the spectral radius of the sampled closed loop, built here from the plant of eq. (2)
  and Sec. II discretised exactly (ZOH, scipy expm) and the digital controller as
  docs/controllers-1dof.md writes it (backward differences): a 10-state map whose
  columns are one tick applied to each unit state;
* the verdict: simulated `stable_bool` against rho < 1 and against the analytic
  boundary `max_stable_stiffness` of `flexteleop analyze digital-stability`;
* for the stable cases that have settled (rho^n < 1e-8 over the n ticks), the rest of
  eqs. (3)-(5) under the hold F: |p - q2| = F / kc1 and |fe| = F / (1 + kl/kc3).

About 20-40 s, most of it starting the cluster. The diverged cases have no spectral
radius in the table (no metric of a diverged run); their verdict is checked.
"""

import csv
import json
import os
import shutil
import subprocess
import sys

import numpy as np
from _common import check, output_dir
from matplotlib.figure import Figure
from scipy.linalg import expm

from flexteleop.onedof import LoopSpec, TeleoperatorParams
from flexteleop.onedof.analysis.stability import max_stable_stiffness
from flexteleop.onedof.plant import Q1, Q2, P, Plant1DOF  # state order: positions, velocities

GAINS = {"kc1": 1000.0, "kc2": 20.0, "kc3": 30.0, "kc4": 30.0}  # N/m, N.s/m, N/m, N.s/m
F_N, DURATION_S = 1.0, 10.0
CAMPAIGN = f"""
[campaign]
name = "tiny-digital"
description = "digital proposed controller: ke x rate, 10 s under a 1 N hold"
scenario = "fig3"
metrics = ["stable_bool", "spectral_radius_1", "growth_ratio_1", "tracking_final_m",
           "final_tip_force_N"]

[fixed]
"scenario.duration_s" = {DURATION_S}
{chr(10).join(f'"params.{k}" = {v}' for k, v in GAINS.items())}
operator = {{ type = "constant", value = {F_N} }}

[axes]
"environment.ke" = [300.0, 3000.0, 10000.0]
"controller.rate_hz" = [1000.0, 2000.0]
"""

out = output_dir(__doc__)  # --out DIR (kept), or a temporary folder removed at exit
(out / "tiny-digital.toml").write_text(CAMPAIGN, encoding="utf-8")
scratch = out / "dask-scratch"  # the workers' scratch space (else left in the temp dir)
proc = subprocess.run(
    [sys.executable, "-m", "flexteleop.cli.main", "campaign", str(out / "tiny-digital.toml"),
     "--out", str(out / "campaign"), "--workers", "1", "--json"],
    capture_output=True, text=True, timeout=600,
    env={**os.environ, "DASK_TEMPORARY_DIRECTORY": str(scratch)})
shutil.rmtree(scratch, ignore_errors=True)
if proc.returncode != 0:
    raise SystemExit(f"campaign failed ({proc.returncode}):\n{proc.stderr}")
summary = json.loads(proc.stdout)
print(f"campaign: {summary['cases']} cases, {summary['done']} done, {summary['failed']} failed, "
      f"{summary['skipped']} skipped")
with open(out / "campaign" / "results.csv", newline="", encoding="utf-8") as f:
    rows = list(csv.DictReader(f))

params = TeleoperatorParams.paper().with_overrides(GAINS)
g, kl = params.gains, params.slave.kl


def spectral_radius(ke: float, rate_hz: float) -> float:
    """max |eig| of one tick of the sampled loop, state [x (6), p, q1, q2, qd1 at k-1]."""
    T = 1.0 / rate_hz
    a, b, _ = Plant1DOF(params).with_environment(ke)  # inputs [fm, fs, fh]
    aug = np.zeros((9, 9))
    aug[:6, :6], aug[:6, 6:] = a, b
    phi = expm(aug * T)  # exact ZOH over one tick
    Phi, Gam = phi[:6, :6], phi[:6, 6:8]

    def tick(z: np.ndarray) -> np.ndarray:  # docs/controllers-1dof.md, delay N = 0, fh = 0
        x, (p1, q11, q21, qd11) = z[:6], z[6:]
        p, q1, q2 = x[P], x[Q1], x[Q2]
        fm = -g.kc1 * (p - q2) - g.kc2 * ((p - p1) - (q2 - q21)) / T
        qd1 = q2 - fm / kl
        fs = -g.kc3 * (q1 - qd1) - g.kc4 * ((q1 - q11) - (qd1 - qd11)) / T
        return np.concatenate([Phi @ x + Gam @ [fm, fs], [p, q1, q2, qd1]])

    M = np.column_stack([tick(e) for e in np.eye(10)])
    return float(np.max(np.abs(np.linalg.eigvals(M))))


boundary = {}
verdicts = []  # (ke, rate, simulated stable, rho < 1, ke < boundary)
for r in sorted(rows, key=lambda r: (float(r["controller.rate_hz"]), float(r["environment.ke"]))):
    ke, rate = float(r["environment.ke"]), float(r["controller.rate_hz"])
    if rate not in boundary:
        boundary[rate] = max_stable_stiffness(
            LoopSpec.from_options(params, controller="proposed", rate_hz=rate))
    rho = spectral_radius(ke, rate)
    tag = f"ke={ke:g} rate={rate:g}"
    if r["spectral_radius_1"]:  # empty for a diverged run (no metric of a diverged run)
        check(f"{tag} spectral radius", float(r["spectral_radius_1"]), rho, "1", kind="abs")
    simulated = r["stable_bool"] == "true"
    verdicts.append((ke, rate, simulated, rho < 1.0, ke < boundary[rate]))
    print(f"  {tag}: status {r['status']}, simulated stable {simulated} "
          f"({r['error'] or 'growth ratio ' + r['growth_ratio_1']}); rho = {rho:.6f}: "
          f"rho < 1 {rho < 1.0}; ke < boundary {boundary[rate]:.1f} N/m {ke < boundary[rate]}")
    n_ticks = DURATION_S * rate
    if rho < 1.0 and rho**n_ticks < 1e-8:  # settled: the transient is below 1e-8 of it
        check(f"{tag} rest |p - q2|", float(r["tracking_final_m"]), F_N / g.kc1, "m")
        check(f"{tag} rest |fe|", float(r["final_tip_force_N"]), F_N / (1 + kl / g.kc3), "N")
agree = all(s == e == b for _, _, s, e, b in verdicts)
print(f"verdicts agree (simulation, eigenvalues, analytic boundary): {agree}")

fig = Figure(figsize=(6.0, 4.2), layout="constrained")
ax = fig.add_subplot()
ke_line = np.logspace(2, 4.3, 60)
for i, rate in enumerate(sorted(boundary)):
    ax.semilogx(ke_line, [spectral_radius(k, rate) for k in ke_line], f"C{i}",
                label=f"{rate:g} Hz: rho (this script)")
    ax.axvline(boundary[rate], color=f"C{i}", ls=":", lw=0.8)
    for ke, r_, s, _, _ in verdicts:
        if r_ == rate:
            ax.plot(ke, spectral_radius(ke, rate), "o" if s else "x", color=f"C{i}", ms=8)
ax.axhline(1.0, color="k", lw=0.8)
ax.set(xlabel="environment stiffness ke [N/m]", ylabel="spectral radius rho [1]",
       title="cases: o stable, x unstable (simulated); dotted: boundary")
ax.legend(fontsize=8)
fig.savefig(out / "campaign_digital_stability.png", dpi=90)
print(f"wrote {out / 'campaign_digital_stability.png'}")
