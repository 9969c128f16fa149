"""Robot configurations: the facts beyond a URDF that the library needs (leg joints, feet, contact points).

* ``bruce``: the project's own model under ``robots/bruce`` (facts in ``bruce.json``, generated with the URDF and
  MJCF from one parameter table).
* ``talos``: PAL's TALOS from example-robot-data (``talos_reduced.urdf``), upper body locked at half-sitting.
* ``g1``: Unitree G1 from example-robot-data (``g1_29dof_rev_1_0.urdf``), waist and arms locked.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .base import ContactPoint, RobotConfig
from .locate import example_robot_data_dir, project_robots_dir


def _rect_points(prefix: str, foot: str, x_front: float, x_back: float, y_half: float, z: float):
    return [
        ContactPoint(f"{prefix}_front_left", foot, (x_front, y_half, z)),
        ContactPoint(f"{prefix}_front_right", foot, (x_front, -y_half, z)),
        ContactPoint(f"{prefix}_back_left", foot, (x_back, y_half, z)),
        ContactPoint(f"{prefix}_back_right", foot, (x_back, -y_half, z)),
    ]


def bruce_config() -> RobotConfig:
    """BRUCE: 10 leg joints, arms fixed at the nominal pose, toe and heel points per foot (FACTS.md)."""
    root = project_robots_dir() / "bruce"
    facts = json.loads((root / "bruce.json").read_text())
    points = [ContactPoint(p["name"], p["foot"], tuple(p["offset"])) for p in facts["contact_points"]]
    coupled = facts.get("coupled_torque_limits")
    return RobotConfig(
        name="bruce",
        urdf_path=str(root / "bruce.urdf"),
        mjcf_path=str(root / "scene.xml"),
        leg_joints=list(facts["leg_joints"]),
        foot_frames=dict(facts["foot_frames"]),
        contact_points=points,
        stand_posture=np.asarray(facts["stand_posture"], dtype=float),
        torque_limits=np.asarray(facts["torque_limits"], dtype=float),
        coupled_torque_limits=(np.asarray(coupled["G"], dtype=float), np.asarray(coupled["h"], dtype=float))
        if coupled
        else None,
        armature=np.asarray(facts["armature"], dtype=float),
        damping=np.asarray(facts["damping"], dtype=float),
        foot_length=float(facts.get("foot_length", 0.085)),
        imu_frame=facts.get("imu_frame"),
    )


def talos_config() -> RobotConfig:
    """TALOS (example-robot-data ``talos_reduced``): 12 leg joints, 4 sole corners per foot."""
    root = example_robot_data_dir() / "talos_data"
    legs = [f"leg_{side}_{k}_joint" for side in ("left", "right") for k in range(1, 7)]
    half_sitting = [0.0, 0.0, -0.411354, 0.859395, -0.448041, -0.001708]
    arms = {
        "arm_left_1_joint": 0.25847,
        "arm_left_2_joint": 0.173046,
        "arm_left_4_joint": -0.525366,
        "arm_right_1_joint": -0.25847,
        "arm_right_2_joint": -0.173046,
        "arm_right_4_joint": -0.525366,
        "torso_2_joint": 0.006761,
    }
    return RobotConfig(
        name="talos",
        urdf_path=str(root / "robots" / "talos_reduced.urdf"),
        leg_joints=legs,
        foot_frames={"right": "right_sole_link", "left": "left_sole_link"},
        contact_points=_rect_points("right_sole", "right", 0.10, -0.11, 0.069, 0.0)
        + _rect_points("left_sole", "left", 0.10, -0.11, 0.069, 0.0),
        locked_joints=arms,
        stand_posture=np.array(half_sitting * 2),
        foot_length=0.21,
    )


def g1_config() -> RobotConfig:
    """Unitree G1 (example-robot-data ``g1_29dof_rev_1_0``): 12 leg joints, toe and heel corners per foot."""
    root = example_robot_data_dir() / "g1_description"
    legs = [
        f"{side}_{j}_joint"
        for side in ("left", "right")
        for j in ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")
    ]
    stand = [-0.1, 0.0, 0.0, 0.3, -0.2, 0.0] * 2
    return RobotConfig(
        name="g1",
        urdf_path=str(root / "urdf" / "g1_29dof_rev_1_0.urdf"),
        leg_joints=legs,
        foot_frames={"right": "right_ankle_roll_link", "left": "left_ankle_roll_link"},
        contact_points=_rect_points("right_sole", "right", 0.12, -0.05, 0.025, -0.035)
        + _rect_points("left_sole", "left", 0.12, -0.05, 0.025, -0.035),
        stand_posture=np.array(stand),
        foot_length=0.17,
    )


#: Names accepted by :func:`momentum_wbc.load_robot`.
ROBOT_CONFIGS = {"bruce": bruce_config, "talos": talos_config, "g1": g1_config}


def config_for(name: str) -> RobotConfig:
    """The registered configuration of a robot by name."""
    from ..exceptions import RobotNotFound

    if name not in ROBOT_CONFIGS:
        raise RobotNotFound(name, list(ROBOT_CONFIGS))
    return ROBOT_CONFIGS[name]()


def urdf_exists(path: str | Path) -> bool:
    """True if ``path`` names an existing ``.urdf`` file."""
    p = Path(path)
    return p.suffix.lower() == ".urdf" and p.is_file()
