"""What the torsion-rigid assumption costs the ctr5 controller (first-order, at rest).

The plant is the torsional robot; the controller's model is either the same torsional
robot or its torsion-free variant (every shear modulus × 1e6, θ_i ≡ α_i: the paper's
Sec. IV-B assumption). At rest the controller's IK has converged, ``qd = FK_m(θ, 0)``,
so with ``qd = q + FK_m(θ, −fs) − FK_m(θ, 0)`` and ``q = FK_p(θ, fe)``, to first order
in the forces (position compliances ``C_m``, ``C_p``)::

    fs = M fe + C_m⁻¹ (FK_p(θ, 0) − FK_m(θ, 0)),      M = C_m⁻¹ C_p.

* **force ratio** along the tissue normal ``n``: ``nᵀ M n`` (1 is transparent);
* **spurious force** in free space: ``|C_m⁻¹ (FK_p − FK_m)|``, N — felt with no contact;
* **felt stiffness** of a tissue of stiffness ``k`` along ``n`` (master displacement vs
  felt force, the coupling ``Kc1`` in series): ``k nᵀMn / (1 + k nᵀ Kc1⁻¹ M n)``,
  against ``k / (1 + k nᵀ Kc1⁻¹ n)`` for the exact model;
* **static tip offset** in free space: ``|Kc1⁻¹ fs_spurious|``, m (the master at rest
  while the tip sits off it);
* **stability**: :func:`~flexteleop.ctr5.analysis.stability.loop_spectral_radius` with
  the model's Jacobian and compliance.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike

from flexteleop.ctr5.analysis.stability import (
    DEFAULT_GAINS,
    lateral_normal,
    loop_spectral_radius,
    operating_point,
)
from flexteleop.mechanics.tubes.torsional import TubeRobot

__all__ = ["scaled_torsion", "torsion_cost_point", "torsion_free"]


def scaled_torsion(robot: TubeRobot, factor: float) -> TubeRobot:
    """The robot with every tube's shear modulus (hence GJ) multiplied by ``factor``."""
    tubes = tuple(dataclasses.replace(t, shear_modulus_Pa=t.shear_modulus * factor)
                  for t in robot.tubes)
    return TubeRobot(tubes, robot.translation_groups, robot.max_step_m, robot.name)


def torsion_free(robot: TubeRobot) -> TubeRobot:
    """Torsion-rigid variant (GJ × 1e6), as the ``tubes-torsion`` figure."""
    return scaled_torsion(robot, 1e6)


def torsion_cost_point(plant: TubeRobot, model: TubeRobot, theta: ArrayLike, *,
                       kc1: ArrayLike = DEFAULT_GAINS.kc1, tissue_stiffness: float = 50.0,
                       rate_hz: float = 1000.0) -> dict[str, float]:
    """The first-order costs (module docstring) at joints ``theta`` (J,).

    Returns a dict: ``force_ratio_1``, ``spurious_force_N``, ``felt_stiffness_N_per_m``,
    ``felt_stiffness_exact_N_per_m``, ``static_offset_m``, ``rho_1``, ``plant_stable``.
    """
    op = operating_point(plant, theta, model=model)
    n_t = plant.n_tubes
    th = op.theta_rad_m
    fk_m = model.solve(th[:n_t], model.tube_translations(th[n_t:])).tip_position_m
    k1 = np.asarray(kc1, dtype=np.float64)
    cm_inv = np.linalg.inv(op.model_compliance_m_per_N)
    m = cm_inv @ op.compliance_m_per_N
    nrm = lateral_normal(op.tangent)
    ratio = float(nrm @ m @ nrm)
    spur = cm_inv @ (op.tip_m - fk_m)
    k = float(tissue_stiffness)
    felt = k * ratio / (1.0 + k * float(nrm @ (m @ nrm / k1)))
    felt_exact = k / (1.0 + k * float(nrm @ (nrm / k1)))
    rho = loop_spectral_radius(op, k1, rate_hz)
    return {"force_ratio_1": ratio, "spurious_force_N": float(np.linalg.norm(spur)),
            "felt_stiffness_N_per_m": felt, "felt_stiffness_exact_N_per_m": felt_exact,
            "static_offset_m": float(np.linalg.norm(spur / k1)), "rho_1": rho,
            "plant_stable": float(op.stable)}
