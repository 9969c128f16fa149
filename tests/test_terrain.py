"""Issue #13 (uneven terrain): late-contact swing descent, swing target at the lower known ground, the stance-side
compensation low-pass, the WBC's contact mask, the swing's horizontal end fraction and, for 2 cm boards, the
board-edge contact that does not end a step. docs/terrain_diagnosis.md gives the measurements behind them."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import momentum_wbc
from momentum_wbc._jit import jit_available
from momentum_wbc.controller import BipedController, ControllerConfig
from momentum_wbc.exceptions import InputError
from momentum_wbc.observer.stance_filter import FirstOrderLowPass
from momentum_wbc.planner import SwingConfig, SwingTrajectory
from momentum_wbc.wbc import CoMReference, WeightedWBC


def _swing(cfg: SwingConfig, jit: bool) -> SwingTrajectory:
    sw = SwingTrajectory(cfg, jit=jit)
    sw.start(0.0, [0.0, -0.07, 0.024], [0.1, -0.07, 0.034], 0.24)
    return sw


@pytest.mark.parametrize("jit", [False, True])
def test_late_descent_continues_below_the_target_after_T(jit):
    if jit and not jit_available():
        pytest.skip("numba not available")
    cfg = SwingConfig()
    sw, old = _swing(cfg, jit), _swing(dataclasses.replace(cfg, late_descent_acceleration=0.0), jit)
    for t in (0.0, 0.1, 0.2, 0.24):  # before T: unchanged
        np.testing.assert_allclose(sw.evaluate(t)[0], old.evaluate(t)[0], atol=1e-12)
    vtd = cfg.touchdown_velocity[2]
    # 25 ms after T (before the speed limit): the extra -a dt^2 / 2 on top of the touchdown velocity
    p, v, a = sw.evaluate(0.265)
    assert p[2] - 0.034 == pytest.approx(vtd * 0.025 - 0.5 * 10.0 * 0.025**2, abs=1e-9)
    assert v[2] == pytest.approx(vtd - 10.0 * 0.025)
    # 40 ms after T: about 1 cm below the target (the step-down of a 1 cm board)
    assert sw.evaluate(0.28)[0][2] - 0.034 < -0.009
    # the extra speed saturates at late_descent_speed
    p1, v1, _ = sw.evaluate(0.5)
    assert v1[2] == pytest.approx(vtd - cfg.late_descent_speed)
    # the old reference only moves at the touchdown velocity: 2 mm in 40 ms
    assert old.evaluate(0.28)[0][2] - 0.034 == pytest.approx(vtd * 0.04, abs=1e-9)


@pytest.mark.skipif(not jit_available(), reason="numba not available")
def test_late_descent_same_on_both_paths():
    a, b = _swing(SwingConfig(), False), _swing(SwingConfig(), True)
    for t in np.linspace(0.0, 0.6, 61):
        for x, y in zip(a.evaluate(t), b.evaluate(t), strict=True):
            np.testing.assert_allclose(x, y, atol=1e-12)


def test_swing_config_rejects_negative_late_descent():
    with pytest.raises(InputError):
        SwingConfig(late_descent_acceleration=-1.0)
    with pytest.raises(InputError):
        SwingConfig(late_descent_speed=float("nan"))


@pytest.mark.parametrize("ground", ["lower", "stance"])
def test_swing_target_height_on_a_step_down(ground):
    robot = momentum_wbc.load_robot("bruce")
    ctl = BipedController(robot, "standard", ControllerConfig(swing_target_ground=ground), jit=False)
    g = ctl.gait
    g.stance_anchor = np.array([0.0, 0.07, 0.01])  # stance foot on a 1 cm board
    g.swing_ground = 0.0  # the swing foot lifted off the floor
    z = ctl._foot_target()[2] + ctl._foot_center_tuple[2]
    assert z == pytest.approx(0.0 if ground == "lower" else 0.01)
    g.swing_ground = 0.02  # stepping off a higher board onto the stance foot's level: the stance ground
    assert ctl._foot_target()[2] + ctl._foot_center_tuple[2] == pytest.approx(0.01)


def test_swing_target_ground_rejects_unknown():
    with pytest.raises(InputError):
        BipedController(momentum_wbc.load_robot("bruce"), "standard", ControllerConfig(swing_target_ground="up"))


def test_first_order_low_pass_step_response():
    f = FirstOrderLowPass(20.0, 0.002, 3)
    for _ in range(25):  # one time constant (0.05 s)
        y = f.update(np.array([1.0, -2.0, 0.0]))
    np.testing.assert_allclose(y, np.array([1.0, -2.0, 0.0]) * (1 - math.exp(-1.0)), rtol=1e-12)
    f.reset()
    assert not f.y.any()
    with pytest.raises(InputError):
        FirstOrderLowPass(0.0, 0.002, 3)


def test_proposed_filters_only_the_stance_side():
    robot = momentum_wbc.load_robot("bruce")
    leg = ControllerConfig(stance_compensation_bandwidth=20.0, stance_compensation_source="leg")
    ctl = BipedController(robot, "proposed", leg, jit=False)
    assert ctl._stance_filter is not None and ctl._stance_filter.alpha == pytest.approx(1 - math.exp(-0.04))
    off = BipedController(robot, "proposed", ControllerConfig(stance_compensation_bandwidth=0.0), jit=False)
    assert off._stance_filter is None
    assert BipedController(robot, "com", jit=False)._stance_filter is None


@pytest.mark.parametrize("jit", [False, True])
def test_contact_mask_gives_no_force_to_a_stance_point_in_the_air(jit):
    if jit and not jit_available():
        pytest.skip("numba not available")
    robot = momentum_wbc.load_robot("bruce")
    robot.update(robot.stand_configuration(), np.zeros(robot.nv))
    wbc = WeightedWBC(robot, jit=jit)
    stance = np.array([True, True, False, False])  # right foot in stance
    ref = CoMReference(pos=robot.com.copy())
    full = wbc.solve(stance, ref)
    assert full.forces[0, 2] >= wbc.config.fz_min - 1e-9 and full.forces[1, 2] >= wbc.config.fz_min - 1e-9
    heel_only = wbc.solve(stance, ref, contact_mask=np.array([False, True, False, False]))
    assert heel_only.found
    np.testing.assert_allclose(heel_only.forces[0], 0.0, atol=1e-9)
    assert heel_only.forces[1, 2] > 10.0
    # no stance point touches: the stance foot keeps its forces (the QP needs a support)
    none = wbc.solve(stance, ref, contact_mask=np.zeros(4, dtype=bool))
    np.testing.assert_allclose(none.forces, full.forces, atol=1e-9)


@pytest.mark.skipif(not jit_available(), reason="numba not available")
def test_contact_mask_same_on_both_paths():
    robot = momentum_wbc.load_robot("bruce")
    robot.update(robot.stand_configuration(), np.zeros(robot.nv))
    stance = np.array([True, True, False, False])
    ref = CoMReference(pos=robot.com.copy())
    touch = np.array([True, False, False, False])
    a = WeightedWBC(robot, jit=True).solve(stance, ref, contact_mask=touch)
    b = WeightedWBC(robot, jit=False).solve(stance, ref, contact_mask=touch)
    np.testing.assert_allclose(a.forces, b.forces, atol=1e-7)
    np.testing.assert_allclose(a.tau_ff, b.tau_ff, atol=1e-6)


def test_touchdown_hold_keeps_the_stance_compensation_through_an_impact():
    robot = momentum_wbc.load_robot("bruce")
    ctl = BipedController(robot, "proposed", ControllerConfig(stance_touchdown_hold=0.04), jit=False)
    right_down = np.array([True, True, False, False])
    both = np.array([True, True, True, False])  # the left heel lands
    a, b = np.full(robot.nv, 1.0), np.full(robot.nv, 50.0)
    np.testing.assert_array_equal(ctl._touchdown_hold(1.000, right_down, a), a)
    # the landing tick and the next 40 ms return the value from before the contact
    for t in (1.002, 1.02, 1.04):
        np.testing.assert_array_equal(ctl._touchdown_hold(t, both, b), a)
    np.testing.assert_array_equal(ctl._touchdown_hold(1.044, both, b), b)
    off = BipedController(robot, "proposed", ControllerConfig(stance_touchdown_hold=0.0), jit=False)
    assert off.config.stance_touchdown_hold == 0.0


@pytest.mark.parametrize("jit", [False, True])
def test_horizontal_end_fraction_lands_vertically_over_the_foothold(jit):
    if jit and not jit_available():
        pytest.skip("numba not available")
    cfg = SwingConfig(horizontal_end_fraction=0.85)
    sw, paper = _swing(cfg, jit), _swing(SwingConfig(), jit)
    t_xy = 0.85 * 0.24
    # the horizontal quintic is at the target from 0.85 T on, while z still descends (unchanged)
    for t in (t_xy, 0.22, 0.24):
        p, v, _ = sw.evaluate(t)
        np.testing.assert_allclose(p[:2], [0.1, -0.07], atol=1e-12)
        np.testing.assert_allclose(v[:2], 0.0, atol=1e-12)
        assert p[2] == pytest.approx(paper.evaluate(t)[0][2], abs=1e-12)
    # the paper's horizontal quintic is still 3 mm short of the target at 0.85 T
    assert 0.1 - paper.evaluate(t_xy)[0][0] > 0.002
    # a re-plan towards a moved target keeps the 0.85 T end
    sw.replan(0.1, [0.12, -0.06, 0.034], 0.24)
    np.testing.assert_allclose(sw.evaluate(t_xy)[0][:2], [0.12, -0.06], atol=1e-12)


@pytest.mark.skipif(not jit_available(), reason="numba not available")
def test_horizontal_end_fraction_same_on_both_paths():
    cfg = SwingConfig(horizontal_end_fraction=0.85)
    a, b = _swing(cfg, False), _swing(cfg, True)
    for t in np.linspace(0.0, 0.2, 41):
        a.replan(t, [0.1 + 0.1 * t, -0.07, 0.034], 0.24 + 0.05 * t)
        b.replan(t, [0.1 + 0.1 * t, -0.07, 0.034], 0.24 + 0.05 * t)
        for x, y in zip(a.evaluate(t), b.evaluate(t), strict=True):
            np.testing.assert_allclose(x, y, atol=1e-12)
    with pytest.raises(InputError):
        SwingConfig(horizontal_end_fraction=0.0)


def _one_point_edge_touchdowns(log) -> int:
    """Touchdowns before the planned duration at which the new stance foot touches with one point only, the other
    point > 1 cm *lower*: a point met a board's raised edge while the rest of the foot was still over the lower
    ground, the case ``edge_contact_height`` is for (after ``T`` one point ends the step by design)."""
    st, t = log["stance"], log["t"]
    n, start = 0, 0
    for k in np.flatnonzero(np.diff(st) != 0) + 1:
        rows = (0, 1) if st[k] == 0 else (2, 3)
        touching = log["contacts"][k, list(rows)] > 0.5
        z = log["point_pos"][k, list(rows), 2]
        early = t[k] - t[start] < log["T"][k - 1] - 1e-9
        if early and touching.sum() == 1 and z[touching][0] - z[~touching][0] > 0.01:
            n += 1
        start = k
    return n


def test_a_foot_on_a_board_edge_lands_on_both_points():
    """2 cm boards, seed 6, proposed. With model 0.1.0's gait the left toe met a board's near edge at 0.73 T
    (1.63 s) with the heel over the floor; ending the step there (``edge_contact_height=inf``, before) left the
    heel to drop 2 cm in stance and the robot fell at 2.8 s. With model 0.2.0 and its gait (docs/walking_diagnosis.md,
    section 13) the event was not at the same tick: without the rule BRUCE fell at 2.91 s, with it it walked. With
    the CoM task's horizontal weight at 50 (section 15) it walks either way, and over seeds 1-10 (2 cm boards, 4 s)
    no raised-edge one-point touchdown occurs with the rule or without it, so the counterfactual run of this test
    is gone; the rule's decision itself is tested on a swinging foot by
    ``test_the_edge_rule_holds_a_step_whose_only_touching_point_is_above_the_target``. What stays: with the rule
    BRUCE walks here and no raised-edge one-point contact ends a step before ``T``."""
    from momentum_wbc.sim.scenarios import run_scenario, scenario_defaults

    cfg = scenario_defaults("terrain", controller="proposed", seed=6, duration=3.2)
    cfg.terrain = dataclasses.replace(cfg.terrain, heights=(0.02,))
    cfg.controller_config = ControllerConfig()
    res = run_scenario(cfg)
    assert not res.summary["fell"]
    assert _one_point_edge_touchdowns(res.log) == 0


@pytest.mark.parametrize("edge", [0.005, math.inf])
def test_the_edge_rule_holds_a_step_whose_only_touching_point_is_above_the_target(edge):
    """``ControllerConfig.edge_contact_height`` decided on a real swing: BRUCE walks on flat ground in MuJoCo to
    the middle of a swing (the foot a few cm up), and the controller is then told that the swing foot's first
    point (the toe) touches while the other does not, as a toe on a board's near edge would. With the rule the
    step goes on (the touching point is more than 5 mm above the swing target's ground); with ``inf`` it is the
    previous rule's contact. Both points touching is a landing either way."""
    from momentum_wbc.sim.plant import MujocoPlant

    robot = momentum_wbc.load_robot("bruce")
    ctl = BipedController(robot, mode="proposed", config=ControllerConfig(edge_contact_height=edge))
    plant = MujocoPlant(robot)
    plant.reset(robot.stand_configuration())
    g = ctl.gait
    for _ in range(2000):
        t = plant.time
        if t >= 0.3:
            ctl.start_walking(t)
        q, v = plant.state()
        tau, *_ = ctl.step(t, q, v, plant.contacts(), (0.1, 0.0, 0.0))
        if g.walking and g.swing_side is not None and t - g.step_start > 0.5 * g.T and t > 1.0:
            break
        plant.step(tau, 2)
    assert g.swing_side is not None
    rows = robot.foot_point_index[0 if g.swing_side == "right" else 1]
    assert robot.point_pos[rows, 2].min() > float(g.stance_anchor[2]) + 0.01  # the foot is up
    toe_only = np.zeros(robot.n_points, dtype=bool)
    toe_only[rows[0]] = True
    both = np.zeros(robot.n_points, dtype=bool)
    both[rows] = True
    assert ctl._on_edge_above_target(toe_only) == math.isfinite(edge)
    assert not ctl._on_edge_above_target(both)
    assert not ctl._on_edge_above_target(np.zeros(robot.n_points, dtype=bool))


def test_terrain_scaled_with_the_robot_is_the_same_layout_magnified():
    """``TerrainConfig.scale_with_robot``: the seed's BRUCE layout times the robot's length scale (G1: 1.87);
    off (the default) the boards are in metres as given on every robot, and BRUCE's are the same either way."""
    from momentum_wbc.sim.battery import BatteryConfig, case_config, cases
    from momentum_wbc.sim.scenarios import scenario_boards, scenario_defaults
    from momentum_wbc.sim.terrain import TerrainConfig, make_boards
    from momentum_wbc.tuning import robot_scale

    base = make_boards(TerrainConfig(heights=(0.01, 0.02)), seed=3)
    big = make_boards(TerrainConfig(heights=(0.01, 0.02)), seed=3, length_scale=2.0)
    assert len(big) == len(base) > 0
    for a, b in zip(base, big, strict=True):
        assert (b.x, b.y, b.length, b.width, b.height) == pytest.approx(
            (2 * a.x, 2 * a.y, 2 * a.length, 2 * a.width, 2 * a.height)
        )
        assert b.yaw == a.yaw
    with pytest.raises(InputError):
        make_boards(TerrainConfig(), length_scale=0.0)

    lam = robot_scale(momentum_wbc.load_robot("g1")).lam
    cfg = scenario_defaults("terrain", robot="g1", seed=3)
    assert [b.height for b in scenario_boards(cfg)] == [b.height for b in make_boards(cfg.terrain, 3)]
    scaled = dataclasses.replace(cfg, terrain=dataclasses.replace(cfg.terrain, scale_with_robot=True))
    assert {round(b.height, 6) for b in scenario_boards(scaled)} == {round(0.01 * lam, 6)}
    bruce = dataclasses.replace(scaled, robot="bruce")
    assert [b.height for b in scenario_boards(bruce)] == pytest.approx([b.height for b in make_boards(cfg.terrain, 3)])

    battery = BatteryConfig(robot="g1", groups=("terrain",), terrain_seeds=(0,), terrain_scale_with_robot=True)
    for case in cases(battery):
        terrain = case_config(battery, case, "proposed").terrain
        assert terrain.scale_with_robot
    two_cm = next(c for c in cases(battery) if c.name.startswith("terrain 2cm"))
    assert case_config(battery, two_cm, "proposed").terrain.heights == (0.02,)
    assert not case_config(dataclasses.replace(battery, terrain_scale_with_robot=False), two_cm,
                           "proposed").terrain.scale_with_robot  # fmt: skip


def test_view_rebuilds_the_scaled_boards_from_config_json():
    """``momentum-wbc view`` rebuilds a run's scene from its config.json: the scaled boards, not BRUCE's metres."""
    import mujoco

    from momentum_wbc.sim.io import run_config_record, to_jsonable
    from momentum_wbc.sim.scenarios import scenario_boards, scenario_defaults
    from momentum_wbc.sim.view import build_plant

    cfg = scenario_defaults("terrain", robot="g1", seed=2)
    cfg = dataclasses.replace(cfg, terrain=dataclasses.replace(cfg.terrain, scale_with_robot=True))
    record = json.loads(json.dumps(to_jsonable(run_config_record(cfg))))
    plant = build_plant(record)
    model = plant.model
    heights = sorted(
        2 * float(model.geom_size[g][2])
        for g in range(model.ngeom)
        if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "").startswith("board_")
    )
    assert heights == pytest.approx(sorted(b.height for b in scenario_boards(cfg)))
    assert heights[0] > 0.015  # 1 cm times G1's 1.87
