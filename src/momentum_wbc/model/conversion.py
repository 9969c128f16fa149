"""MuJoCo <-> Pinocchio state conversion (pure numpy; no mujoco import).

MuJoCo free joint: ``qpos = [x, y, z, qw, qx, qy, qz]`` and ``qvel = [v (world frame), omega (body frame)]``.
Pinocchio free flyer: ``q = [x, y, z, qx, qy, qz, qw]`` and ``v = [v (body frame), omega (body frame)]``.
Joint order is mapped by name with a :class:`JointMap`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import as_vector
from ..exceptions import InputError, JointNotFound


def quat_wxyz_to_xyzw(quat) -> np.ndarray:
    """Reorder a quaternion from MuJoCo's (w, x, y, z) to Pinocchio's (x, y, z, w)."""
    quat = np.asarray(quat, dtype=float)
    return np.array([quat[1], quat[2], quat[3], quat[0]])


def quat_xyzw_to_wxyz(quat) -> np.ndarray:
    """Reorder a quaternion from Pinocchio's (x, y, z, w) to MuJoCo's (w, x, y, z)."""
    quat = np.asarray(quat, dtype=float)
    return np.array([quat[3], quat[0], quat[1], quat[2]])


def quat_xyzw_to_matrix(quat) -> np.ndarray:
    """Rotation matrix of a unit quaternion in (x, y, z, w) order."""
    x, y, z, w = quat
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class JointMap:
    """Map between a simulator's joint order and the model's joint order, built by name.

    Attributes:
        model_names: joint names in the model's order.
        sim_names: joint names in the simulator's order (may hold extra joints the model lacks).
        sim_index: ``sim_index[k]`` is the simulator index of model joint ``k``.
    """

    model_names: tuple[str, ...]
    sim_names: tuple[str, ...]
    sim_index: np.ndarray

    @classmethod
    def from_names(cls, model_names: Sequence[str], sim_names: Sequence[str]) -> JointMap:
        """Build the map; every model joint must exist in the simulator.

        Raises:
            JointNotFound: a model joint is missing in ``sim_names``.
        """
        index = []
        for name in model_names:
            if name not in sim_names:
                raise JointNotFound(name, list(sim_names))
            index.append(list(sim_names).index(name))
        return cls(tuple(model_names), tuple(sim_names), np.array(index, dtype=int))


def mujoco_to_pinocchio(qpos, qvel, joint_map: JointMap) -> tuple[np.ndarray, np.ndarray]:
    """Convert a MuJoCo free-base state to Pinocchio's ``(q, v)``.

    Args:
        qpos: ``[x, y, z, qw, qx, qy, qz, joints in simulator order]``.
        qvel: ``[v_world, omega_body, joint rates in simulator order]``.
        joint_map: simulator-to-model joint map.

    Returns:
        ``q = [x, y, z, qx, qy, qz, qw, joints]`` and ``v = [v_body, omega_body, joint rates]`` in model order.

    Raises:
        InputError: wrong sizes, NaN, or a quaternion far from unit norm.
    """
    nj_sim = len(joint_map.sim_names)
    qpos = as_vector(qpos, "qpos", 7 + nj_sim)
    qvel = as_vector(qvel, "qvel", 6 + nj_sim)
    norm = np.linalg.norm(qpos[3:7])
    if abs(norm - 1.0) > 1e-3:
        raise InputError(f"qpos[3:7] is the base quaternion (w, x, y, z) and must be unit; its norm is {norm}")
    quat = quat_wxyz_to_xyzw(qpos[3:7] / norm)
    R = quat_xyzw_to_matrix(quat)
    idx = joint_map.sim_index
    q = np.concatenate([qpos[:3], quat, qpos[7:][idx]])
    v = np.concatenate([R.T @ qvel[:3], qvel[3:6], qvel[6:][idx]])
    return q, v


def pinocchio_to_mujoco(q, v, joint_map: JointMap, qpos_out=None, qvel_out=None) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`mujoco_to_pinocchio`.

    Simulator joints absent from the model keep their values in ``qpos_out``/``qvel_out`` if given (else 0).
    """
    nj = len(joint_map.model_names)
    q = as_vector(q, "q", 7 + nj)
    v = as_vector(v, "v", 6 + nj)
    norm = np.linalg.norm(q[3:7])
    if abs(norm - 1.0) > 1e-3:
        raise InputError(f"q[3:7] is the base quaternion (x, y, z, w) and must be unit; its norm is {norm}")
    quat = q[3:7] / norm
    R = quat_xyzw_to_matrix(quat)
    nj_sim = len(joint_map.sim_names)
    qpos = np.zeros(7 + nj_sim) if qpos_out is None else np.asarray(qpos_out, dtype=float).copy()
    qvel = np.zeros(6 + nj_sim) if qvel_out is None else np.asarray(qvel_out, dtype=float).copy()
    qpos[:3] = q[:3]
    qpos[3:7] = quat_xyzw_to_wxyz(quat)
    qpos[7 + joint_map.sim_index] = q[7:]
    qvel[:3] = R @ v[:3]
    qvel[3:6] = v[3:6]
    qvel[6 + joint_map.sim_index] = v[6:]
    return qpos, qvel
