"""The robot-model contract the algorithm modules rely on.

Conventions (see docs/frames.md):

* ``q = [x, y, z, qx, qy, qz, qw, joints]`` (Pinocchio order, xyzw quaternion, base position in world).
* ``v = [v_base (base frame), omega_base (base frame), qdot]`` (Pinocchio LOCAL base twist).
* CoM coordinates (paper eq 3): ``nu = T v = [xdot_c (world), omega_c (world), qdot]``. The CoM frame has the
  base orientation, so ``omega_c`` is the base angular velocity expressed in the world frame.
* Point Jacobians are LOCAL_WORLD_ALIGNED: they give the world-frame linear velocity of a point.
* Contact points are ordered foot by foot, ``[right points..., left points...]``; feet are ordered
  ``("right", "left")`` everywhere (the paper's and BRUCE's leg order).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

FEET = ("right", "left")


@dataclass(frozen=True)
class ContactPoint:
    """A contact point rigidly attached to a foot frame.

    Attributes:
        name: unique name, e.g. ``"right_toe"``.
        foot: ``"right"`` or ``"left"``.
        offset: position in the foot frame [m].
    """

    name: str
    foot: str
    offset: tuple[float, float, float]


@dataclass
class RobotConfig:
    """What the library must know of a biped beyond its URDF.

    Attributes:
        name: robot name.
        urdf_path: path of the URDF (Pinocchio).
        leg_joints: actuated leg joints in controller order (right leg first, then left), hip to ankle.
        foot_frames: URDF frame (link) of each foot, keys ``"right"``, ``"left"``.
        contact_points: toe/heel (or corner) points of the feet.
        locked_joints: joints removed from the model, held at the given position [rad].
        stand_posture: leg joint positions of the nominal stand [rad], in ``leg_joints`` order.
        torque_limits: symmetric box limit per leg joint [N m]; None takes the URDF efforts.
        coupled_torque_limits: extra linear limits ``G tau <= h`` on the leg torques (``(G, h)``), e.g.
            BRUCE's hip differential and knee-ankle linkage.
        armature: reflected rotor inertia per leg joint [kg m^2] (added to the mass-matrix diagonal).
        damping: viscous joint damping per leg joint [N m s/rad] that the plant has.
        foot_length: toe-heel distance [m], informative.
        mjcf_path: a MuJoCo model of the same robot, if one ships.
        imu_frame: frame of the IMU.
        base_frame: frame of the floating base.
    """

    name: str
    urdf_path: str
    leg_joints: list[str]
    foot_frames: dict[str, str]
    contact_points: list[ContactPoint]
    locked_joints: dict[str, float] = field(default_factory=dict)
    stand_posture: np.ndarray | None = None
    torque_limits: np.ndarray | None = None
    coupled_torque_limits: tuple[np.ndarray, np.ndarray] | None = None
    armature: np.ndarray | float = 0.0
    damping: np.ndarray | float = 0.0
    foot_length: float = 0.0
    mjcf_path: str | None = None
    imu_frame: str | None = None
    base_frame: str | None = None


@runtime_checkable
class RobotModel(Protocol):
    """Rigid-body quantities of a floating-base biped, refreshed once per tick by :meth:`update`.

    After ``update(q, v)`` the attributes below hold the values at that state (arrays are owned by the model
    and overwritten by the next update: copy what you keep).

    Attributes:
        config: the :class:`RobotConfig`.
        nq, nv, nj: configuration size (7 + nj), velocity size (6 + nj), number of actuated leg joints.
        mass: total mass [kg].
        q, v: the state of the last update.
        M: joint-space mass matrix in Pinocchio coordinates (nv x nv), armature included.
        nle: nonlinear effects C(q, v) v + g(q) (nv).
        gravity: generalized gravity g(q) (nv).
        C: Coriolis matrix with dM/dt = C + C^T (nv x nv), Pinocchio coordinates.
        R_base: base rotation, world from base (3 x 3).
        com, vcom: CoM position and velocity in the world [m], [m/s].
        hg: centroidal momentum [linear; angular about the CoM] in world axes (6).
        T, T_inv: CoM-coordinate transform of eq 3, ``nu = T v``, and its inverse.
        Tdot: its time derivative ``dT/dt`` (so that ``v_dot = T^-1 (nu_dot - dT/dt v)``).
        nu: CoM-coordinate velocity ``T v``.
        M_c, C_c: mass and Coriolis matrices in CoM coordinates (eq 4): ``M_c = T^-T M T^-1``.
        h_c: ``C_c nu + G_c`` in CoM coordinates, with ``G_c = [m g_vec, 0, 0]`` (eq 4).
        point_pos: contact point positions in the world (n_points x 3).
        point_jac: point Jacobians, Pinocchio coordinates (n_points x 3 x nv).
        point_jac_c: the same in CoM coordinates, ``J T^-1`` (n_points x 3 x nv).
        point_drift: ``Jdot v``, the point acceleration at ``v_dot = 0`` (n_points x 3).
        point_drift_c: the point acceleration at ``nu_dot = 0`` (n_points x 3), for CoM coordinates.
        foot_pos, foot_rot: foot frame positions (2 x 3) and rotations (2 x 3 x 3), order ``FEET``.
    """

    config: RobotConfig
    nq: int
    nv: int
    nj: int
    mass: float

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """The configuration reached from ``q`` along the velocity-space displacement ``dv`` (nv): ``q (+) dv``."""
        ...

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Recompute every quantity at state (q, v)."""
        ...
