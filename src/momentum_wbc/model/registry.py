"""``load_robot``: one code path from a name or a URDF path to a :class:`PinocchioRobot`."""

from __future__ import annotations

import logging
from pathlib import Path

from ..exceptions import InputError, JointNotFound, RobotNotFound
from .base import RobotConfig
from .configs import ROBOT_CONFIGS, config_for
from .pinocchio_model import PinocchioRobot

LOGGER = logging.getLogger(__name__)


def validate_urdf(path: str | Path, config: RobotConfig) -> None:
    """Check a URDF with yourdfpy: it parses, and every joint and frame the config names exists.

    Raises:
        InputError: the file does not parse.
        JointNotFound: a leg or locked joint is absent.
    """
    import yourdfpy

    try:
        urdf = yourdfpy.URDF.load(
            str(path), build_scene_graph=False, load_meshes=False, build_collision_scene_graph=False
        )
    except Exception as err:  # yourdfpy raises several types for malformed files
        raise InputError(f"urdf_path={str(path)!r} could not be parsed: {err}") from err
    joints = list(urdf.joint_map)
    for name in list(config.leg_joints) + list(config.locked_joints):
        if name not in joints:
            raise JointNotFound(name, joints)
    links = list(urdf.link_map)
    for foot, link in config.foot_frames.items():
        if link not in links:
            raise InputError(f"config.foot_frames[{foot!r}]={link!r} is not a link of the URDF; links: {links}")


def load_robot(
    name_or_urdf_path: str | Path = "bruce", config: RobotConfig | None = None, *, jit: bool | None = None
) -> PinocchioRobot:
    """Load a biped as a :class:`PinocchioRobot`.

    Args:
        name_or_urdf_path: ``"bruce"`` (default, the project's model), ``"talos"``, ``"g1"``, or the path of a
            URDF file, which then needs ``config``.
        config: overrides the registered configuration; required for a URDF path. Its ``urdf_path`` is set
            from the path when given.
        jit: the model's compiled update kernels (None: when Numba is available; False: the NumPy reference).

    Raises:
        RobotNotFound: unknown name, or a path that is not a URDF file.
        InputError: a URDF path without a config, or a config that does not match the URDF.
    """
    key = str(name_or_urdf_path)
    if config is None:
        if key.lower() in ROBOT_CONFIGS:
            config = config_for(key.lower())
        elif key.lower().endswith(".urdf"):
            raise InputError(
                f"name_or_urdf_path={key!r} is a URDF: pass config=RobotConfig(...) naming its leg joints, "
                "foot frames and contact points"
            )
        else:
            raise RobotNotFound(key, list(ROBOT_CONFIGS))
    elif key.lower() not in ROBOT_CONFIGS:
        if not Path(key).is_file():
            raise RobotNotFound(key, list(ROBOT_CONFIGS))
        config.urdf_path = key
    validate_urdf(config.urdf_path, config)
    robot = PinocchioRobot(config, jit=jit)
    LOGGER.debug("loaded %r", robot)
    return robot
