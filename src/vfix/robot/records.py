"""The robot's compiled records: numpy structured dtypes built per joint count n.

The kernels of :mod:`vfix.robot.kinematics_kernels` read and write these records by field name
(``out.J[i, j]``, ``model[0].params.viscous[j]``, ``model[0].chain[j].axis``); the controllers
embed the output record in their workspaces (``("robot", robot_state_dtype(n))``).

* :func:`robot_state_dtype` — the output of one robot pass (what :class:`vfix.robot.RobotState`
  views): TCP pose, Euler angles, J_g (48), J̇_g q̇, D and n of (14), ẏ = J_g q̇, a finiteness
  flag. All fields float64, so a workspace holding it keeps a flat float64 view.
* :func:`robot_params_dtype` — the per-robot constants of the pass: friction of n (14), the TCP
  placement in its parent joint, which joints move the TCP.
* :data:`CHAIN_JOINT` — one joint of the compiled forward kinematics (type, parent, axis,
  placement), :func:`robot_model_dtype` — the whole model the kernels read: parameters, the
  joint chain and the scratch the forward kinematics writes.

Shapes use n = number of joints (columns of J); 6 is the number of task rows [ṗ; ω] of a TCP
twist (and of a wrench), not a joint count.
"""

from __future__ import annotations

import enum
import functools

import numpy as np

__all__ = [
    "CHAIN_JOINT",
    "TASK_ROWS",
    "JointType",
    "robot_model_dtype",
    "robot_params_dtype",
    "robot_state_dtype",
]

TASK_ROWS = 6  # rows of a TCP twist [ṗ (3); ω (3)] and of a wrench [f; m]
_F8 = np.float64
_I8 = np.int64


class JointType(enum.IntEnum):
    """Joint type of a :data:`CHAIN_JOINT` record (``type`` field)."""

    REVOLUTE = 0  # rotation about the unit axis u of the joint frame
    PRISMATIC = 1  # translation along u


# module-level ints for the kernels (numba folds them as constants)
REVOLUTE = int(JointType.REVOLUTE)
PRISMATIC = int(JointType.PRISMATIC)


@functools.cache
def robot_state_dtype(n: int) -> np.dtype:
    """The output of one robot pass for n joints (all fields float64).

    Fields (world frame = robot base; SPEC §2):

    * ``p`` (3,) [m]: TCP position; ``R`` (3, 3): TCP axes in world coordinates;
    * ``euler_zyx`` (3,) [rad]: ZYX angles φ_e of R (R = Rz(φ) Ry(ϑ) Rx(ψ));
    * ``Jdot_qdot`` (6,) [m/s²; rad/s²]: J̇_g q̇, the TCP's classical acceleration at q̈ = 0;
    * ``D`` (n, n) [kg m²]: the joint-space mass matrix D(q) of (14), symmetric;
    * ``nle`` (n,) [N m]: n(q, q̇) = C q̇ + g + τ_f(q̇) of (14);
    * ``bad``: 1.0 if q or q̇ had a non-finite entry (the pass then is not valid), else 0.0;
    * ``J`` (6, n): the geometric Jacobian J_g (48), rows [ṗ; ω];
    * ``y_dot`` (6,): J_g q̇ = [ṗ; ω] [m/s; rad/s];
    * ``q`` (n,) [rad], ``dq`` (n,) [rad/s]: the joint state of the pass (the null-space
      behaviour of a redundant arm's laws reads them, :mod:`vfix.control.redundancy`).

    The kinematic pass (:func:`vfix.robot.kinematics_kernels.chain_kinematics_into`) writes
    ``p, R, euler_zyx, J, y_dot, bad, q, dq`` only; the full pass every field.
    """
    return np.dtype(
        [
            ("p", _F8, (3,)),
            ("R", _F8, (3, 3)),
            ("euler_zyx", _F8, (3,)),
            ("Jdot_qdot", _F8, (TASK_ROWS,)),
            ("D", _F8, (n, n)),
            ("nle", _F8, (n,)),
            ("bad", _F8),
            ("J", _F8, (TASK_ROWS, n)),
            ("y_dot", _F8, (TASK_ROWS,)),
            ("q", _F8, (n,)),
            ("dq", _F8, (n,)),
        ]
    )


@functools.cache
def robot_params_dtype(n: int) -> np.dtype:
    """The constants of a robot pass for n joints.

    * ``viscous`` (n,) [N m s/rad], ``coulomb`` (n,) [N m], ``inv_v_smooth`` [s/rad]: the joint
      friction τ_f = d_v ⊙ q̇ + τ_c ⊙ tanh(q̇ / v_s) inside n of (14)
      (:class:`vfix.robot.friction.JointFriction`);
    * ``t_pl`` (3,) [m], ``R_pl`` (3, 3): the TCP frame's placement in its parent joint;
    * ``support`` (n,): 1.0 where the joint moves the TCP (a serial chain: all), else 0.0.
    """
    return np.dtype(
        [
            ("viscous", _F8, (n,)),
            ("coulomb", _F8, (n,)),
            ("inv_v_smooth", _F8),
            ("t_pl", _F8, (3,)),
            ("R_pl", _F8, (3, 3)),
            ("support", _F8, (n,)),
        ]
    )


CHAIN_JOINT = np.dtype(
    [
        ("type", _I8),  # JointType: revolute (about u) or prismatic (along u)
        ("parent", _I8),  # index of the parent joint in the chain, −1 for the base
        ("iq", _I8),  # index of the joint's coordinate in q (= its column of J)
        ("axis", _F8, (3,)),  # unit axis u in the joint frame
        ("R_pl", _F8, (3, 3)),  # joint placement in its parent: rotation
        ("t_pl", _F8, (3,)),  # translation [m]
    ]
)
"""One joint of the compiled forward kinematics (Pinocchio's model, read once)."""


@functools.cache
def robot_model_dtype(n: int) -> np.dtype:
    """What the robot kernels read for n joints: parameters, the joint chain, FK scratch.

    * ``params``: :func:`robot_params_dtype`;
    * ``tcp``: index of the TCP's parent joint in the chain;
    * ``chain`` (n,) :data:`CHAIN_JOINT`, in Pinocchio's joint order (parents first);
    * scratch of :func:`vfix.robot.kinematics_kernels.chain_fk`: ``R_T`` (n, 3, 3) the joint
      rotations transposed (R_i stored column-major, Pinocchio's memory layout), ``t`` (n, 3)
      [m] the joint positions, ``J_T`` (n, 6) the joint Jacobian (WORLD frame) transposed
      (column j of J_w contiguous, again Pinocchio's layout): the kernels view them as
      ``R_T[i].T`` and ``J_T.T``, the same array types as Pinocchio's ``Data`` views, so each
      kernel compiles once for both.
    """
    return np.dtype(
        [
            ("params", robot_params_dtype(n)),
            ("tcp", _I8),
            ("chain", CHAIN_JOINT, (n,)),
            ("R_T", _F8, (n, 3, 3)),
            ("t", _F8, (n, 3)),
            ("J_T", _F8, (n, TASK_ROWS)),
        ]
    )
