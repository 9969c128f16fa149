"""Load any URDF into MuJoCo with the same inertial parameters Pinocchio reads.

MuJoCo's URDF importer does not resolve ``package://`` mesh paths and by default rebalances inertias and
fuses static bodies. For a physically identical plant we strip visual and collision elements with yourdfpy,
add a ``<mujoco><compiler balanceinertia="false" discardvisual="true" fusestatic="false"/></mujoco>`` block,
compile, and give the root body a free joint through ``MjSpec``.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import mujoco
import numpy as np


def stripped_urdf_string(urdf_path: str | Path) -> str:
    """URDF text without visual/collision geometry and without a floating joint, with MuJoCo compiler flags."""
    import yourdfpy

    urdf = yourdfpy.URDF.load(
        str(urdf_path), build_scene_graph=False, load_meshes=False, build_collision_scene_graph=False
    )
    robot = urdf.robot
    for link in robot.links:
        link.visuals = []
        link.collisions = []
    robot.joints = [j for j in robot.joints if j.type != "floating"]
    urdf_clean = yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    text = urdf_clean.write_xml_string()
    if isinstance(text, bytes):
        text = text.decode()
    tag = '<mujoco><compiler balanceinertia="false" discardvisual="true" fusestatic="false"/></mujoco>'
    start = text.index("<robot")
    close = text.index(">", start)
    return text[: close + 1] + tag + text[close + 1 :]


def mujoco_model_from_urdf(
    urdf_path: str | Path,
    armature: dict[str, float] | None = None,
    keep_joints: list[str] | None = None,
    locked_positions: dict[str, float] | None = None,
) -> mujoco.MjModel:
    """Compile a URDF into an ``MjModel`` with a free-floating root body and no geometry.

    Args:
        urdf_path: the URDF file.
        armature: optional armature per joint name (to match ``pinocchio.Model.armature``).
        keep_joints: if given, every other hinge joint is removed (its child welded to the parent at the
            joint's position in ``locked_positions``, default 0), as ``pinocchio.buildReducedModel`` does.
        locked_positions: positions [rad] of removed joints.
    """
    text = stripped_urdf_string(urdf_path)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "robot.urdf"
        path.write_text(text)
        spec = mujoco.MjSpec.from_file(str(path))
    root = spec.worldbody.first_body()
    root.add_freejoint()
    if keep_joints is not None:
        locked_positions = locked_positions or {}
        for joint in list(spec.joints):
            if joint.type == mujoco.mjtJoint.mjJNT_FREE or joint.name in keep_joints:
                continue
            angle = locked_positions.get(joint.name, 0.0)
            body = joint.parent
            if angle != 0.0:
                _rotate_body(body, np.asarray(joint.axis, dtype=float), angle, np.asarray(joint.pos, dtype=float))
            spec.delete(joint)
    for joint in spec.joints:
        if armature and joint.name in armature:
            joint.armature = armature[joint.name]
    model = spec.compile()
    return model


def _rotate_body(body, axis: np.ndarray, angle: float, pivot: np.ndarray) -> None:
    """Bake a hinge rotation about ``axis`` through ``pivot`` (body frame) into the body's pose."""
    quat_rel = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat_rel, axis / np.linalg.norm(axis), angle)
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, np.asarray(body.quat, dtype=float), quat_rel)
    rot_parent = np.zeros(9)
    mujoco.mju_quat2Mat(rot_parent, np.asarray(body.quat, dtype=float))
    rot_rel = np.zeros(9)
    mujoco.mju_quat2Mat(rot_rel, quat_rel)
    shift = pivot - rot_rel.reshape(3, 3) @ pivot
    body.pos = np.asarray(body.pos, dtype=float) + rot_parent.reshape(3, 3) @ shift
    body.quat = quat


def free_joint_qpos_size(model: mujoco.MjModel) -> int:
    """7 if the first joint is a free joint, else 0."""
    return 7 if model.njnt and model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE else 0


def hinge_joint_names(model: mujoco.MjModel) -> list[str]:
    """Names of the non-free joints in qpos order."""
    names = []
    for j in range(model.njnt):
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
            names.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j))
    return names


__all__ = ["free_joint_qpos_size", "hinge_joint_names", "mujoco_model_from_urdf", "stripped_urdf_string"]
