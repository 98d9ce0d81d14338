"""Kinematics of a variable-curvature concentric tube pair (paper Sec. IV-B).

Public API: parameters (:class:`PairTube`, :class:`JointLimits`, :class:`TubePair`),
forward kinematics (:func:`resultant_curvature`, :func:`forward_kinematics`,
:func:`backbone`, :func:`tip_jacobian`), closed-form inverse kinematics
(:func:`inverse_kinematics`), and unvalidated fast paths for a 1 kHz control loop
(:func:`inverse_kinematics_fast`, :func:`tip_position_fast`, and the numba kernels
:func:`ik_core`, :func:`ik_select_core`, :func:`tip_position_core`,
:func:`tip_jacobian_core` taking :attr:`TubePair.kernel_params`).
Joint vectors are ``[θ1, θ2, l]`` (rad, rad, m). See ``docs/ctr-kinematics.md``.

Examples
--------
>>> from flexteleop.mechanics.tubes.pair import TubePair, forward_kinematics, inverse_kinematics
>>> from flexteleop.mechanics.tubes.pair import PAPER_SEC4E_INITIAL_JOINTS
>>> pair = TubePair.paper_sec4e()
>>> tip = forward_kinematics(pair, PAPER_SEC4E_INITIAL_JOINTS).position
>>> round(float(tip[2]), 12)
0.042
>>> res = inverse_kinematics(pair, tip + [0.0, 0.0, 0.008], reference=PAPER_SEC4E_INITIAL_JOINTS)
>>> res.reached
True
"""

from flexteleop.mechanics.tubes.pair._forward import (
    Backbone,
    TipPose,
    backbone,
    forward_kinematics,
    forward_kinematics_many,
    resultant_curvature,
    tip_jacobian,
    tip_position_fast,
)
from flexteleop.mechanics.tubes.pair._inverse import (
    IKResult,
    inverse_kinematics,
    inverse_kinematics_fast,
    inverse_kinematics_numeric,
)
from flexteleop.mechanics.tubes.pair._kernels import (
    IK_STATUS,
    ik_core,
    ik_select_core,
    tip_jacobian_core,
    tip_position_core,
)
from flexteleop.mechanics.tubes.pair._params import (
    NITI_POISSON_RATIO,
    PAPER_SEC4E_INITIAL_JOINTS,
    PAPER_SEC4E_INITIAL_TIP_Z,
    PAPER_SEC4E_TARGET_Z,
    JointLimits,
    PairTube,
    TubePair,
)

__all__ = [
    "IK_STATUS",
    "NITI_POISSON_RATIO",
    "PAPER_SEC4E_INITIAL_JOINTS",
    "PAPER_SEC4E_INITIAL_TIP_Z",
    "PAPER_SEC4E_TARGET_Z",
    "Backbone",
    "IKResult",
    "JointLimits",
    "TipPose",
    "PairTube",
    "TubePair",
    "backbone",
    "forward_kinematics",
    "forward_kinematics_many",
    "ik_core",
    "ik_select_core",
    "inverse_kinematics",
    "inverse_kinematics_fast",
    "inverse_kinematics_numeric",
    "resultant_curvature",
    "tip_jacobian",
    "tip_jacobian_core",
    "tip_position_core",
    "tip_position_fast",
]
