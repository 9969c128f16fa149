"""The TALOS simulation scene built by the library from example-robot-data's URDF, against Pinocchio, and Talos
standing and walking under the same controller (docs/robots.md, "Talos").

The same checks as tests/test_robot_g1.py: the scene (:func:`momentum_wbc.sim.urdf_import.mujoco_spec_from_config`,
upper body welded at half-sitting) must be the controller's rigid-body system (mass, CoM, mass matrix, bias
forces over random states, contact sites at the config's sole corners), its motors limited by the URDF efforts.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from crosscheck import compare, scene_at_stand, scene_motor_limits, stand_held_by_pd

from momentum_wbc.sim.plant import MujocoPlant
from momentum_wbc.sim.urdf_import import CONTACT_SPHERE_RADIUS, mujoco_spec_from_config

TOL = 1e-9


@pytest.fixture(scope="module")
def talos_scene(talos):
    return mujoco_spec_from_config(talos.config).compile()


def test_talos_scene_dynamics_match_pinocchio(talos, talos_scene):
    worst = compare(talos, talos_scene, [talos.config.foot_frames[f] for f in ("right", "left")], n=20, seed=7)
    for key, val in worst.items():
        assert val < TOL, (key, val)


def test_talos_scene_mass_and_com_at_stand(talos, talos_scene):
    plant = scene_at_stand(talos, (85.0, 95.0))  # mass, CoM and contact sites against Pinocchio
    for k, name in enumerate(talos.point_names):
        # the sphere's centre is a radius above the corner along the sole's normal (half-sitting rolls the
        # soles by its 0.0017 rad ankle roll, so not exactly along the world z as on G1)
        R_foot = plant.data.xmat[plant.foot_body_ids[talos.point_foot[k]]].reshape(3, 3)
        np.testing.assert_allclose(
            plant.data.geom(name).xpos, talos.point_pos[k] + R_foot @ [0, 0, CONTACT_SPHERE_RADIUS], atol=1e-9
        )
    # half-sitting puts the CoM over the support polygon of the two soles
    pts = talos.point_pos
    assert pts[:, 0].min() < talos.com[0] < pts[:, 0].max()
    assert pts[:, 1].min() < talos.com[1] < pts[:, 1].max()


def test_talos_scene_actuators_rate_and_collisions(talos, talos_scene):
    m = talos_scene
    # 1 kHz, the URDF efforts as motor ranges, only the sole spheres collide, torso, arms, grippers, head welded
    limits = scene_motor_limits(talos, m)
    # the URDF efforts: hip yaw and ankle roll 100, hip roll/pitch and ankle pitch 160, knee 300 N m
    assert [limits[f"leg_left_{k}_joint"] for k in range(1, 7)] == [100.0, 160.0, 160.0, 300.0, 160.0, 100.0]
    np.testing.assert_allclose(m.dof_armature[6:], 0.0)  # the URDF has none, nor does the config


def test_talos_stand_pose_rests_on_all_corners(talos):
    """Held by a stiff joint PD at the stand configuration, the soles stay level on the floor: all eight touch
    sensors carry weight and together the robot's weight. G1's test gains (800 N m/rad, 20 N m s/rad) times
    Talos's ``mu lam`` over G1's (about 3.4): with G1's own the 90 kg robot sags 0.12 rad onto its heels."""
    touch, q, q0 = stand_held_by_pd(MujocoPlant(talos), talos, 3000.0, 60.0)
    assert np.all(touch > 5.0), touch
    assert touch.sum() == pytest.approx(talos.mass * 9.81, rel=0.02)
    assert abs(q[2] - q0[2]) < 0.01


# ---------------------------------------------------------------------------------------------- closed loop


def test_talos_config_is_scaled_with_a_width_scaled_weight_shift(talos, g1):
    from momentum_wbc.controller import ControllerConfig
    from momentum_wbc.planner.trim import GaitTrim
    from momentum_wbc.tuning import (
        SIX_DOF_SWING_ROWS,
        box_step_region,
        controller_config_for,
        robot_scale,
        scaled_controller_config,
        timed_start,
    )

    cfg, s = controller_config_for(talos), robot_scale(talos)
    assert 2.3 < s.lam < 2.4 and 20.0 < s.mu < 20.6 and s.points_per_foot == 4 and s.leg_dof == 6
    assert s.stance_width == pytest.approx(0.17, abs=1e-3)
    assert cfg.planner.com_height == pytest.approx(0.365 * s.lam)
    assert cfg.wbc.swing_rows == SIX_DOF_SWING_ROWS and cfg.touchdown_min_points == 3
    base = ControllerConfig()
    # eq 22's nominal DCM offset w / (1 + sigma): proportional to the stance width at equal omega T
    assert cfg.start_shift_offset == pytest.approx(base.start_shift_offset * s.stance_width / base.planner.stance_width)
    # the only differences from the generic scaling: the offset, the torque limits in the QP and the timed
    # lift-off and step box it was measured with (the DCM start of the eighth session and the cut, wider box of
    # the ninth are BRUCE's)
    generic = scaled_controller_config(talos)
    assert cfg.wbc.torque_limit_margin == 0.1 and generic.wbc.torque_limit_margin is None
    assert math.isinf(cfg.start_dcm_tolerance) and not cfg.start_shift_feedforward
    wbc = dataclasses.replace(generic.wbc, torque_limit_margin=cfg.wbc.torque_limit_margin)
    expected = box_step_region(
        talos, timed_start(dataclasses.replace(generic, start_shift_offset=cfg.start_shift_offset, wbc=wbc))
    )
    assert cfg.planner.step_y_slope == 0.0 and cfg.planner.step_y_max == pytest.approx(0.20 * s.lam)
    assert repr(cfg) == repr(expected)
    assert cfg.gait_trim == GaitTrim()  # BRUCE's trim is not scaled onto another robot
    # G1 keeps the lam-scaled offset it was measured with
    assert controller_config_for(g1).start_shift_offset == pytest.approx(base.start_shift_offset * robot_scale(g1).lam)


def test_talos_walks_forward_briefly():
    """A short Talos walk under the proposed controller (CI): 3.5 s from rest at 0.3 m/s, no fall, moving
    forward (measured 0.74 m)."""
    from momentum_wbc.sim.scenarios import run_scenario, scenario_defaults

    cfg = scenario_defaults("walk", robot="talos", duration=3.5, command=(0.3, 0.0, 0.0), walk_start=0.3)
    res = run_scenario(cfg)
    s = res.summary
    assert not s["fell"], s
    assert s["qp_failures"] == 0
    x = res.log["com"][:, 0]
    assert x[-1] - x[0] > 0.5, x[-1] - x[0]
    assert s["max_swing_foot_error_m"] < 0.01


@pytest.mark.slow
def test_talos_steps_in_place_for_ten_seconds():
    """Stepping in place, proposed, 10 s: walks. With the lam-scaled weight shift (``scaled_controller_config``
    alone) the first step from the middle of the feet went 0.22 m out and Talos fell at 5.66 s."""
    from momentum_wbc.sim.scenarios import run_scenario, scenario_defaults

    s = run_scenario(scenario_defaults("walk", robot="talos", duration=10.0, command=(0.0, 0.0, 0.0))).summary
    assert not s["fell"], s
    assert s["qp_failures"] == 0


@pytest.mark.slow
def test_talos_swing_push_proposed_holds_the_foot():
    """``compare swing-push --robot talos``'s proposed and standard runs (the paper's 5 N, 101 N on Talos): both
    walk the 8 s, proposed with a third of standard's swing error (measured 2.8 cm against 9.5 cm)."""
    from momentum_wbc.sim.scenarios import run_scenario, scenario_defaults

    err = {}
    for controller in ("standard", "proposed"):
        s = run_scenario(scenario_defaults("swing-push", robot="talos", controller=controller)).summary
        assert not s["fell"], (controller, s)
        err[controller] = s["max_swing_foot_error_m"]
    assert err["proposed"] < 0.5 * err["standard"], err
