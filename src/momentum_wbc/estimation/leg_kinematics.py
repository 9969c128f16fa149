r"""Stance-leg kinematics for the estimator: contact points relative to the base from the joint encoders.

Forward kinematics of the robot model with the floating base at the origin and the identity orientation,
``q = [0, 0, 0, 0, 0, 0, 1, q_j]`` and ``v = [0, 0, 0, omega, qdot_j]``: the world frame then coincides with
the base frame, so each contact point's placement is ``r_i`` (base frame) and its LOCAL_WORLD_ALIGNED linear
velocity is its velocity relative to the base origin in base axes,

.. math::

    \dot r_i = \omega \times r_i + J_{i,j}(q_j)\, \dot q_j .

The estimator rotates both by its orientation estimate (``R r_i``, ``R \dot r_i``). Uses the Pinocchio model
of a :class:`~momentum_wbc.model.PinocchioRobot` with its own ``Data`` (the robot's state is not touched).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._validation import as_vector


class LegKinematics:
    """Contact-point positions and velocities relative to the base, base frame.

    Args:
        robot: a :class:`~momentum_wbc.model.PinocchioRobot` (its ``model``, ``point_frame_ids``,
            ``foot_point_index`` and ``nj`` are used).

    Attributes:
        n_points: number of contact points (robot order).
        foot_point_index: point indices of each foot, ``(right, left)``.
        point_pos: last positions ``r_i`` (n_points x 3) [m].
        point_vel: last velocities ``dr_i/dt`` (n_points x 3) [m/s].
    """

    def __init__(self, robot):
        self.model = robot.model
        self.data = self.model.createData()
        self.frame_ids = list(robot.point_frame_ids)
        self.n_points = len(self.frame_ids)
        self.foot_point_index = [np.asarray(i, dtype=int) for i in robot.foot_point_index]
        self.nj = int(robot.nj)
        self._q = pin.neutral(self.model)
        self._q[:7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
        self._v = np.zeros(self.model.nv)
        self.point_pos = np.zeros((self.n_points, 3))
        self.point_vel = np.zeros((self.n_points, 3))
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        # compiled estimator path (estimation/_kernels.py): each point's parent joint (index into the tuples of
        # views of data.oMi / data.v below) and its translation in that joint
        parents = [self.model.frames[fid].parentJoint for fid in self.frame_ids]
        self._joint_ids = sorted(set(parents))
        self.point_parent = np.array([self._joint_ids.index(j) for j in parents], dtype=np.int64)
        self.point_offset = np.array([self.model.frames[fid].placement.translation for fid in self.frame_ids])
        self.point_foot = np.zeros(self.n_points, dtype=np.int64)
        for foot, idx in enumerate(self.foot_point_index):
            self.point_foot[idx] = foot
        self._bind_views()

    def _bind_views(self) -> None:
        """Views of the parent joints' ``oMi`` rotation, translation and local twist in ``self.data``."""
        data = self.data
        self.joint_views = (
            tuple(data.oMi[j].rotation for j in self._joint_ids),
            tuple(data.oMi[j].translation for j in self._joint_ids),
            tuple(data.v[j].vector for j in self._joint_ids),
        )

    def __getstate__(self) -> dict:
        """Pickle and deepcopy state without the views into ``self.data`` (copies would detach them)."""
        state = self.__dict__.copy()
        state.pop("joint_views", None)
        return state

    def __setstate__(self, state: dict) -> None:
        """Restore the state and bind the views to the restored ``self.data``."""
        self.__dict__.update(state)
        self._bind_views()

    def forward_joints(self, joint_pos: np.ndarray, joint_vel: np.ndarray) -> None:
        """Pinocchio forward kinematics with the base at rest at the origin (compiled estimator path).

        Updates the joint quantities behind :attr:`joint_views` only; the points (with the base rate
        ``omega x r_i`` of :meth:`compute`) are computed by ``estimation._kernels.estimator_update``.

        Args:
            joint_pos: joint angles (nj), finite float64 (checked by the caller).
            joint_vel: joint rates (nj), finite float64.
        """
        self._q[7:] = joint_pos
        self._v[3:6] = 0.0
        self._v[6:] = joint_vel
        pin.forwardKinematics(self.model, self.data, self._q, self._v)

    def compute(self, joint_pos, joint_vel, omega) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities of the contact points relative to the base (module docstring).

        Args:
            joint_pos: joint angles, model order [rad] (nj).
            joint_vel: joint rates, model order [rad/s] (nj).
            omega: base angular velocity, base frame [rad/s] (3).

        Returns:
            ``(r, r_dot)``, each (n_points x 3), base frame; views of :attr:`point_pos`, :attr:`point_vel`.
        """
        self._q[7:] = as_vector(joint_pos, "joint_pos", self.nj)
        self._v[3:6] = as_vector(omega, "omega", 3)
        self._v[6:] = as_vector(joint_vel, "joint_vel", self.nj)
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, self._q, self._v)
        for k, fid in enumerate(self.frame_ids):
            self.point_pos[k] = pin.updateFramePlacement(model, data, fid).translation
            self.point_vel[k] = pin.getFrameVelocity(model, data, fid, self._lwa).linear
        return self.point_pos, self.point_vel

    def __repr__(self) -> str:
        return f"LegKinematics(n_points={self.n_points}, nj={self.nj})"
