"""The G1 simulation scene built by the library from example-robot-data's URDF, against Pinocchio.

The scene (:func:`momentum_wbc.sim.urdf_import.mujoco_spec_from_config`) must be the same rigid-body system
as the controller's model: mass, CoM, mass matrix (armature included) and bias forces over random states, and
its contact sites at the config's contact points. As tests/test_bruce_model.py does for BRUCE's MJCF.
"""

from __future__ import annotations

import numpy as np
import pytest
from crosscheck import compare, scene_at_stand, scene_motor_limits, stand_held_by_pd

from momentum_wbc.sim.plant import MujocoPlant
from momentum_wbc.sim.urdf_import import CONTACT_SPHERE_RADIUS, mujoco_spec_from_config

TOL = 1e-9


@pytest.fixture(scope="module")
def g1_scene(g1):
    return mujoco_spec_from_config(g1.config).compile()


def test_g1_scene_dynamics_match_pinocchio(g1, g1_scene):
    worst = compare(g1, g1_scene, [g1.config.foot_frames[f] for f in ("right", "left")], n=20, seed=7)
    for key, val in worst.items():
        assert val < TOL, (key, val)


def test_g1_scene_mass_and_com_at_stand(g1, g1_scene):
    plant = scene_at_stand(g1, (30.0, 40.0))  # mass, CoM and contact sites against Pinocchio
    for k, name in enumerate(g1.point_names):
        np.testing.assert_allclose(
            plant.data.geom(name).xpos, g1.point_pos[k] + [0, 0, CONTACT_SPHERE_RADIUS], atol=1e-9
        )


def test_g1_scene_actuators_rate_and_collisions(g1, g1_scene):
    # 1 kHz, the URDF efforts as motor ranges, only the sole spheres collide, waist and arms welded
    limits = scene_motor_limits(g1, g1_scene)
    assert limits["left_knee_joint"] == 139.0 and limits["left_ankle_roll_joint"] == 35.0  # URDF efforts


def test_g1_stand_pose_rests_on_all_corners(g1):
    """Held by a stiff joint PD at the stand configuration, the soles stay level on the floor: all eight touch
    sensors carry weight and together the robot's weight."""
    touch, q, q0 = stand_held_by_pd(MujocoPlant(g1), g1, 800.0, 20.0)
    assert np.all(touch > 5.0), touch
    assert touch.sum() == pytest.approx(g1.mass * 9.81, rel=0.02)
    assert abs(q[2] - q0[2]) < 0.01


# ---------------------------------------------------------------------------------------------- closed loop


def test_g1_scale_factors_from_the_model(g1):
    from momentum_wbc.tuning import REFERENCE_COM_HEIGHT, REFERENCE_JOINT_INERTIA, REFERENCE_MASS, robot_scale

    bruce = momentum_wbc_load("bruce")
    ref = robot_scale(bruce)
    assert ref.mass == pytest.approx(REFERENCE_MASS, rel=1e-6)
    assert ref.com_height == pytest.approx(REFERENCE_COM_HEIGHT, rel=1e-6)
    assert ref.joint_inertia == pytest.approx(REFERENCE_JOINT_INERTIA, rel=1e-5)
    assert ref.lam == pytest.approx(1.0, rel=1e-6) and ref.mu == pytest.approx(1.0, rel=1e-6)
    s = robot_scale(g1)
    assert s.mu == pytest.approx(g1.mass / REFERENCE_MASS)
    assert 1.8 < s.lam < 1.95 and s.points_per_foot == 4 and s.leg_dof == 6
    assert s.stance_width == pytest.approx(0.237, abs=2e-3)


def test_bruce_keeps_the_library_defaults():
    from momentum_wbc.controller import ControllerConfig
    from momentum_wbc.tuning import controller_config_for

    assert repr(controller_config_for(momentum_wbc_load("bruce"))) == repr(ControllerConfig())


def test_g1_config_is_scaled(g1):
    from momentum_wbc.controller import ControllerConfig
    from momentum_wbc.tuning import SIX_DOF_SWING_ROWS, controller_config_for, robot_scale

    cfg, s = controller_config_for(g1), robot_scale(g1)
    assert cfg.planner.com_height == pytest.approx(0.365 * s.lam)
    assert cfg.planner.step_duration == pytest.approx(0.24 * s.tau)
    assert cfg.planner.stance_width == pytest.approx(s.stance_width)
    assert cfg.wbc.kp_com[0] == pytest.approx(100.0 * s.mu / s.lam)
    assert cfg.wbc.swing_rows == SIX_DOF_SWING_ROWS
    assert cfg.touchdown_min_points == 3
    assert cfg.observer.bandwidth == pytest.approx(150.0 / s.tau)
    base = ControllerConfig()
    # the step box G1 was measured with (BRUCE's ninth-session cut, wider box is not applied to it)
    assert base.planner.step_y_slope > 0.0 and cfg.planner.step_y_slope == 0.0
    assert cfg.planner.step_y_max == pytest.approx(max(0.20 * s.lam, s.stance_width))
    assert cfg.drift.limit == pytest.approx(base.drift.limit * s.lam)  # a length: the DCM shift's bound
    assert cfg.drift.min_step_time == pytest.approx(base.drift.min_step_time * s.tau)
    # a duration; on by default for G1's four-corner soles (touchdown on 3), off for BRUCE's line feet
    from momentum_wbc.controller import SWING_CONTACT_HOLD

    assert base.swing_contact_hold is None
    assert cfg.swing_contact_hold == pytest.approx(SWING_CONTACT_HOLD * s.tau)
    assert scaled_config_with(g1, swing_contact_hold=0.0).swing_contact_hold == 0.0  # an explicit value is scaled
    assert scaled_config_with(g1, swing_contact_hold=0.01).swing_contact_hold == pytest.approx(0.01 * s.tau)
    # BRUCE's hip-yaw operating ranges name BRUCE's joints: not carried over (a range of G1's own joints is kept)
    from momentum_wbc.controller import BRUCE_JOINT_RANGES

    assert scaled_controller_config_wbc(g1, joint_ranges=BRUCE_JOINT_RANGES) == ()
    own = (("left_hip_yaw_joint", -0.5, 0.5),)
    kept = scaled_controller_config_wbc(g1, joint_ranges=own)
    assert kept == own


def test_biped_controller_without_a_config_takes_the_robots_own(g1):
    """``BipedController(robot)``: the robot's tuned config (G1: BRUCE's scaled), not BRUCE's defaults; a config
    whose ``wbc.joint_ranges`` name BRUCE's hip yaws is refused by the joint's name on another robot."""
    import dataclasses

    import momentum_wbc
    from momentum_wbc.controller import BRUCE_JOINT_RANGES, BipedController, ControllerConfig
    from momentum_wbc.tuning import controller_config_for

    assert repr(BipedController(g1, jit=False).config) == repr(controller_config_for(g1))
    base = ControllerConfig()
    bruce_ranges = dataclasses.replace(base, wbc=dataclasses.replace(base.wbc, joint_ranges=BRUCE_JOINT_RANGES))
    with pytest.raises(momentum_wbc.exceptions.JointNotFound, match="hip_yaw_r"):
        BipedController(g1, config=bruce_ranges, jit=False)


def scaled_controller_config_wbc(robot, **wbc_fields):
    import dataclasses

    from momentum_wbc.controller import ControllerConfig
    from momentum_wbc.tuning import scaled_controller_config

    base = ControllerConfig()
    base = dataclasses.replace(base, wbc=dataclasses.replace(base.wbc, **wbc_fields))
    return scaled_controller_config(robot, base).wbc.joint_ranges


def scaled_config_with(robot, **fields):
    import dataclasses

    from momentum_wbc.controller import ControllerConfig
    from momentum_wbc.tuning import scaled_controller_config

    return scaled_controller_config(robot, dataclasses.replace(ControllerConfig(), **fields))


def momentum_wbc_load(name):
    import momentum_wbc

    return momentum_wbc.load_robot(name)


def test_g1_walks_in_place_and_forward_briefly():
    """A short G1 walk under the proposed controller (CI): 3.5 s from rest at 0.3 m/s, no fall, moving forward,
    and a scaled swing push is applied at the scaled size."""
    from momentum_wbc.sim.scenarios import PushConfig, run_scenario, scenario_defaults

    cfg = scenario_defaults(
        "walk", robot="g1", duration=3.5, command=(0.3, 0.0, 0.0), walk_start=0.3,
        push=PushConfig(force=(5.0, 0.0, 0.0), body="swing_foot", start=2.0, duration=0.2),
    )  # fmt: skip
    res = run_scenario(cfg)
    s = res.summary
    assert not s["fell"], s
    assert s["qp_failures"] == 0
    x = res.log["com"][:, 0]
    assert x[-1] - x[0] > 0.4, x[-1] - x[0]
    applied = np.linalg.norm(res.log["push_force"], axis=1).max()
    assert applied == pytest.approx(5.0 * momentum_wbc_load("g1").mass / 4.4497076, rel=1e-6)


def test_g1_proposed_walks_after_the_batterys_late_forward_swing_push():
    """The battery's 75 N (10 N-equivalent) forward push on G1's right swing foot, 0.1 s into the step, released
    at touchdown (``battery --robot g1 --short --groups swing``): proposed walks the 5 s. Without
    ``swing_contact_hold`` the scuffing foot's ground force was compensated as an external force (up to 78 N
    down, 30 N inwards), the foot landed 11 cm inside its target and proposed fell at 4.45 s."""
    from momentum_wbc.sim.battery import WALK_START
    from momentum_wbc.sim.scenarios import run_scenario, scenario_defaults, with_push

    cfg = scenario_defaults("swing-push", controller="proposed", robot="g1", walk_start=WALK_START, duration=5.0)
    cfg = with_push(cfg, force=(10.0, 0.0, 0.0), start=3.0, phase_delay=0.1)
    s = run_scenario(cfg).summary
    assert not s["fell"], s
