"""BipedController: simulator-free API, bad input, and BRUCE standing and walking in MuJoCo."""

import math

import numpy as np
import pytest

import momentum_wbc
from momentum_wbc.controller import BipedController, ControllerConfig, swing_rows_for_yaw
from momentum_wbc.sim.plant import MujocoPlant
from momentum_wbc.tuning import controller_config_for


@pytest.fixture(scope="module")
def bruce():
    return momentum_wbc.load_robot("bruce")


def test_unknown_mode_raises(bruce):
    with pytest.raises(ValueError, match="mode"):
        BipedController(bruce, mode="magic")


def test_step_rejects_bad_input(bruce):
    ctl = BipedController(bruce, mode="standard")
    q = bruce.stand_configuration()
    v = np.zeros(bruce.nv)
    with pytest.raises(ValueError, match="contacts"):
        ctl.step(0.0, q, v, np.ones(3, bool))
    with pytest.raises(ValueError, match="command"):
        ctl.step(0.0, q, v, np.ones(4, bool), command=(0.1, 0.0))
    with pytest.raises(ValueError, match="q"):
        ctl.step(0.0, q[:-1], v, np.ones(4, bool))


def test_step_outputs_are_finite_and_limited(bruce):
    for mode in ("standard", "com", "proposed"):
        ctl = BipedController(bruce, mode=mode)
        tau, q_des, qd_des, info = ctl.step(0.0, bruce.stand_configuration(), np.zeros(bruce.nv), np.ones(4, bool))
        assert tau.shape == (bruce.nj,) and np.all(np.isfinite(tau))
        assert np.all(np.abs(tau) <= bruce.torque_limits + 1e-9)
        assert set(info["timing"]) == {"model", "planner", "observer", "wbc_total", "qp_solve", "total"}


def _run(bruce, mode, seconds, walk_at=None, command=(0.0, 0.0, 0.0)):
    plant = MujocoPlant(bruce)
    plant.reset(bruce.stand_configuration())
    ctl = BipedController(bruce, mode=mode)
    coms = []
    for _ in range(int(seconds / ctl.config.dt)):
        t = plant.time
        if walk_at is not None and t >= walk_at:
            ctl.start_walking(t)
        q, v = plant.state()
        tau, _, _, _ = ctl.step(t, q, v, plant.contacts(), command)
        plant.step(tau, 2)
        coms.append(bruce.com.copy())
    return np.array(coms), ctl, plant


def test_standing_holds_com_within_5mm(bruce):
    """Issue 5: BRUCE standing under the controller holds its CoM within 5 mm for 5 s (after 1 s to settle)."""
    coms, ctl, plant = _run(bruce, "proposed", 6.0)
    window = coms[int(1.0 / ctl.config.dt) :]
    ref = ctl._stand_center[:2]
    dev = np.linalg.norm(window[:, :2] - ref, axis=1).max()
    print(f"standing: max horizontal CoM deviation {dev * 1000:.2f} mm, z range {np.ptp(window[:, 2]) * 1000:.2f} mm")
    assert dev < 0.005
    assert np.ptp(window[:, 2]) < 0.005
    assert not plant.has_warnings() and ctl.qp_failures == 0


@pytest.mark.parametrize("mode", ["standard", "proposed"])
def test_walks_in_place_without_falling(bruce, mode):
    coms, ctl, _ = _run(bruce, mode, 2.5, walk_at=0.3)
    assert coms[:, 2].min() > 0.33  # CoM height stays near 0.365 m
    assert ctl.gait.step_index >= 8


def test_step_rejects_bad_time(bruce):
    ctl = BipedController(bruce)
    q, v = bruce.stand_configuration(), np.zeros(bruce.nv)
    with pytest.raises(ValueError, match="t="):
        ctl.step(float("nan"), q, v, np.ones(4, bool))
    with pytest.raises(ValueError, match="t="):
        ctl.step("soon", q, v, np.ones(4, bool))
    ctl.step(0.0, q, v, np.ones(4, bool))
    ctl.start_walking(0.002)
    ctl.step(0.002, q, v, np.ones(4, bool))
    with pytest.raises(ValueError, match="time must not go back"):
        ctl.step(0.001, q, v, np.ones(4, bool))


def test_stop_walking_stands_and_walking_restarts(bruce):
    """Issue 12: stand -> walk -> stand -> walk on command (``stop_walking`` used to set a flag nothing read)."""
    plant = MujocoPlant(bruce)
    plant.reset(bruce.stand_configuration())
    ctl = BipedController(bruce, mode="proposed")
    phases, stand_at, restart_at = [], None, None
    for _ in range(int(5.0 / ctl.config.dt)):
        t = plant.time
        if t >= 0.3 and stand_at is None and not ctl.gait.walking and ctl.gait.step_index == 0:
            ctl.start_walking(t)
        if 1.5 <= t < 1.5 + ctl.config.dt:
            ctl.stop_walking()
        if stand_at is None and t > 1.5 and not ctl.gait.walking:
            stand_at = t
        if stand_at is not None and restart_at is None and t >= stand_at + 1.0:
            ctl.start_walking(t)
            restart_at = t
        q, v = plant.state()
        tau, _, _, info = ctl.step(t, q, v, plant.contacts(), (0.1, 0.0, 0.0))
        plant.step(tau, 2)
        phases.append(info["phase"])
        assert bruce.com[2] > 0.3, f"fell at t={t:.2f}"
    assert stand_at is not None and stand_at < 3.0, "stop_walking did not bring the gait to standing"
    assert restart_at is not None and ctl.gait.walking
    # Standing: double support (phase 0) with the CoM reference over the feet where the robot stopped.
    feet_mid = 0.5 * (bruce.foot_pos[0][:2] + bruce.foot_pos[1][:2])
    assert np.linalg.norm(ctl._stand_center[:2] - feet_mid) < 0.3
    assert ctl.qp_failures == 0


def test_command_is_rate_limited_by_the_gait(bruce):
    """A joystick step 0 -> 0.3 m/s reaches the planner as the gait's ramp (GaitConfig.max_command_rate)."""
    ctl = BipedController(bruce, mode="standard", config=ControllerConfig(start_shift_time=0.0))
    q, v = bruce.stand_configuration(), np.zeros(bruce.nv)
    ctl.step(0.0, q, v, np.ones(4, bool))
    ctl.start_walking(0.002)
    t = 0.002
    for _ in range(50):
        t += 0.002
        ctl.step(t, q, v, np.ones(4, bool), (0.3, 0.0, 0.0))
    rate = ctl.config.gait.max_command_rate[0]
    assert ctl.gait.command[0] == pytest.approx(min(0.3, rate * (t - 0.002)), abs=1e-9)
    assert ctl.gait.command[0] < 0.3


def test_turning_in_place_keeps_the_hip_yaw_off_its_limit(bruce):
    """Issue 12: turning at 0.5 rad/s; with the swing rows fixed to toe x, y, z, heel y, z the foot's yaw is not
    tracked once the heading nears 90 deg and the right hip yaw ran to its -pi/2 limit (fall at 6.2 s)."""
    plant = MujocoPlant(bruce)
    plant.reset(bruce.stand_configuration())
    ctl = BipedController(bruce, mode="standard")
    hip_yaw = [bruce.joint_names.index(n) for n in ("hip_yaw_r", "hip_yaw_l")]
    worst = 0.0
    for _ in range(int(6.0 / ctl.config.dt)):
        t = plant.time
        if t >= 0.3 and not ctl.gait.walking:
            ctl.start_walking(t)
        q, v = plant.state()
        tau, _, _, _ = ctl.step(t, q, v, plant.contacts(), (0.0, 0.0, 0.5))
        plant.step(tau, 2)
        worst = max(worst, float(np.max(np.abs(bruce.q[7:][hip_yaw]))))
        assert bruce.com[2] > 0.3, f"fell at t={t:.2f}"
    assert ctl.gait.heading > 2.0  # turned past 90 deg
    assert worst < 1.2, worst


def _swing_yaw_gain(rows, offsets, yaw):
    """The largest |d(tracked world coordinate)/d(foot yaw)| [m/rad] of the rows of points other than point 0."""
    c, s = math.cos(yaw), math.sin(yaw)
    best = 0.0
    for p, a in rows:
        if p != 0 and a < 2:
            dx, dy = offsets[p][:2] - offsets[0][:2]
            wx, wy = c * dx - s * dy, s * dx + c * dy
            best = max(best, abs((-wy, wx)[a]))
    return best


@pytest.mark.parametrize("name", ["bruce", "g1"])
def test_swing_rows_see_the_foot_yaw_at_every_heading(name):
    """Turning: the swing rows chosen at lift-off keep the foot's yaw observable at every heading. G1's 6-DoF rows
    (corner 0 x, y, z; corner 1 z; corner 2 y, z) saw it only through corner 2's y, gain L |cos(heading)|; the row
    switch was BRUCE's rows only, and turning in place at 0.5 rad/s the G1 feet fell 24-90 deg behind the heading
    from 270 deg on (hip yaws -1.8 rad) and it fell at 12.1 s (docs/results.md, Unitree G1)."""
    robot = momentum_wbc.load_robot(name)
    ctl = BipedController(robot, mode="standard", config=controller_config_for(robot))
    ctl.step(0.0, robot.stand_configuration(), np.zeros(robot.nv), np.ones(robot.n_points, bool))
    offsets = ctl._point_offsets[0]
    length = float(np.ptp(offsets[:, 0]))
    for heading in np.linspace(0.0, 2.0 * math.pi, 25):
        ctl.gait.heading = float(heading)
        ctl._begin_step(0.0)
        assert _swing_yaw_gain(ctl.wbc.swing_rows, offsets, heading) >= 0.7 * length, (name, heading)


def test_swing_rows_for_yaw_is_the_paper_rows_switch():
    """The general rule is the paper rows' switch at +-45 deg: toe x, y, z, heel y, z -> heel x towards +-90 deg."""
    rows = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2))
    offsets = np.array([(0.05, 0.0, -0.02), (-0.035, 0.0, -0.02)])
    for yaw in np.linspace(-math.pi, math.pi, 73):
        along_x = abs(math.cos(yaw)) >= abs(math.sin(yaw))
        expect = rows if along_x else ((0, 0), (0, 1), (0, 2), (1, 0), (1, 2))
        assert swing_rows_for_yaw(rows, offsets, yaw) == expect, yaw
    assert swing_rows_for_yaw(((0, 2), (1, 2)), offsets, 1.5) == ((0, 2), (1, 2))  # nothing pins x and y


@pytest.mark.parametrize("tolerance", [float("inf"), 1e-4])
def test_contact_away_from_the_foothold_is_a_scuff(bruce, tolerance):
    """Before the planned duration, a swing-foot contact farther than touchdown_tolerance from the foothold does
    not end the step (the trailing toe scuffing after a long step ended steps 5 cm after lift-off)."""
    cfg = ControllerConfig(start_shift_time=0.0, touchdown_tolerance=tolerance)
    ctl = BipedController(bruce, mode="standard", config=cfg)
    q, v = bruce.stand_configuration(), np.zeros(bruce.nv)
    ctl.step(0.0, q, v, np.ones(4, bool))
    ctl.start_walking(0.002)
    t, first_td = 0.002, None
    while t < 0.5 and first_td is None:
        t += 0.002
        ctl.step(t, q, v, np.ones(4, bool))  # every switch closed: the swing foot "touches" from the start
        if ctl.gait.step_index > 0:
            first_td = t - 0.002
    T = ctl.config.planner.t_min
    if math.isinf(tolerance):
        assert first_td < T - 0.02  # accepted after min_contact_fraction * T (<= 0.15 s)
    else:
        assert first_td >= T - 1e-9  # ignored until the planned duration was over


@pytest.mark.parametrize("height", [None, 0.002])
def test_touchdown_height_ends_a_step_on_the_encoders(bruce, height):
    """``touchdown_height``: a swing foot at its target ground ends the step as a closed switch would, though its
    switches stay open (they report a touch 3-6 ms late on the sensors); ``None`` waits for the timeout. The
    step's ground height is the one assumed, not the landed points'."""
    cfg = ControllerConfig(start_shift_time=0.0, touchdown_tolerance=float("inf"), touchdown_height=height)
    ctl = BipedController(bruce, mode="standard", config=cfg)
    q, v = bruce.stand_configuration(), np.zeros(bruce.nv)
    ctl.step(0.0, q, v, np.ones(4, bool))
    ground = float(ctl.gait.stance_anchor[2])
    ctl.start_walking(0.002)
    swing_open = np.array([False, False, True, True])  # the right (first) swing foot's switches never close
    t, first_td = 0.002, None
    while t < 0.5 and first_td is None:
        t += 0.002
        ctl.step(t, q, v, swing_open)  # the state keeps both feet on the ground
        if ctl.gait.step_index > 0:
            first_td = t - 0.002
    T = ctl.config.planner.t_min
    if height is None:
        assert first_td >= T + ctl.gait.config.timeout_margin - 0.003  # the timeout
    else:
        assert first_td < T - 0.02  # accepted after min_contact_fraction of the planned duration
        assert ctl.gait.stance_anchor[2] == pytest.approx(ground, abs=1e-9)


def test_touchdown_height_is_validated(bruce):
    for bad in (-0.001, float("nan"), float("inf"), "2 mm", True):
        with pytest.raises(ValueError, match="touchdown_height"):
            BipedController(bruce, config=ControllerConfig(touchdown_height=bad))


@pytest.mark.parametrize("early_points", [None, 1])
def test_one_point_of_the_swing_foot_does_not_end_the_step_early(bruce, early_points):
    """Before the planned duration a swing-foot contact ends the step only when every point of the foot touches
    (``early_touchdown_points=None``): a pitched foot's first toe contact under an 8 N swing push ended the step,
    the loaded foot bounced off for 0.1 s and BRUCE fell. ``early_touchdown_points=1`` is the previous rule."""
    cfg = ControllerConfig(start_shift_time=0.0, touchdown_tolerance=float("inf"), early_touchdown_points=early_points)
    ctl = BipedController(bruce, mode="standard", config=cfg)
    q, v = bruce.stand_configuration(), np.zeros(bruce.nv)
    ctl.step(0.0, q, v, np.ones(4, bool))
    ctl.start_walking(0.002)
    toe_only = np.array([True, False, True, True])  # the right (first) swing foot's toe, the left foot down
    t, first_td = 0.002, None
    while t < 0.5 and first_td is None:
        t += 0.002
        ctl.step(t, q, v, toe_only)
        if ctl.gait.step_index > 0:
            first_td = t - 0.002
    T = ctl.config.planner.t_min
    if early_points is None:
        assert first_td >= T - 1e-9  # the toe alone waits for the planned duration
    else:
        assert first_td < T - 0.02


def test_swing_contact_hold_defaults_by_the_touchdown_rule(bruce):
    """``swing_contact_hold=None`` (default): off when one point's touch can end the step (BRUCE's line feet),
    ``SWING_CONTACT_HOLD`` when the touchdown needs more points (G1's soles: touchdown on 3 of 4 corners).

    On BRUCE's 2 cm boards the hold acted on lift-off stubs and on toes resting on board edges (the edge
    rule), held 0.1-0.4 N and walked 83 of 120 runs against 98 without (docs/terrain_diagnosis.md, last
    section); on G1 it is what makes the battery's late forward swing push walk (tests/test_robot_g1.py).
    """
    from momentum_wbc.controller import SWING_CONTACT_HOLD, resolve_swing_contact_hold

    assert ControllerConfig().swing_contact_hold is None
    assert BipedController(bruce, "proposed", ControllerConfig(), jit=False).swing_contact_hold == 0.0
    assert resolve_swing_contact_hold(ControllerConfig(touchdown_min_points=2)) == SWING_CONTACT_HOLD
    assert resolve_swing_contact_hold(ControllerConfig(touchdown_min_points=2), 1.5) == 1.5 * SWING_CONTACT_HOLD
    assert resolve_swing_contact_hold(ControllerConfig(swing_contact_hold=0.03), 1.5) == 0.03  # explicit: as set


def test_swing_compensation_is_held_through_a_scuff_not_the_lift_off(bruce):
    """``swing_contact_hold``: a touch of the swing foot after its lift-off holds the pre-contact compensation.

    The leg observer reads a scuffing swing foot's ground force as an external force and carries it for its
    settling time after the switches open; compensated, it pressed G1's foot back into the ground and inwards
    (docs/results.md, "Unitree G1"). The lift-off (switches still closed from the stance, then a chatter within
    the hold) starts no hold.
    """
    import types

    ctl = BipedController(bruce, "proposed", ControllerConfig(swing_contact_hold=0.02), jit=False)
    assert ctl.swing_contact_hold == pytest.approx(0.02)
    ctl.gait = types.SimpleNamespace(swing_side="right")  # the hold reads only the swing side of the gait
    right = list(ctl._foot_points[0])
    n_p = bruce.n_points

    def tick(t, touching, value):
        contacts = np.zeros(n_p, dtype=bool)
        contacts[right] = touching
        return float(ctl._swing_contact_hold(t, contacts, np.full(bruce.nv, value))[0])

    dt = 0.002
    # lift-off: closed switches, then a chatter 10 ms later: passed through (the observer counts it stance-side)
    assert tick(0.0, True, 1.0) == 1.0
    assert tick(dt, False, 2.0) == 2.0
    assert tick(0.01, True, 3.0) == 3.0
    for k in range(6, 20):  # clear for 28 ms: lifted off; a push is compensated as estimated
        assert tick(k * dt, False, 5.0) == 5.0
    # a scuff at 40-44 ms: the ground's reaction (80) is not compensated, the push (5) is, until 20 ms after it
    for k in range(20, 23):
        assert tick(k * dt, True, 0.0) == 5.0
    for k in range(23, 32):
        assert tick(k * dt, False, 80.0) == 5.0
    assert tick(0.066, False, 7.0) == 7.0
    # a new step: the other foot swings, nothing is held from the previous one
    ctl.gait.swing_side = "left"
    assert tick(0.07, False, 9.0) == 9.0


def test_the_feedforwards_leg_estimates_pass_the_com_observers_transfer_function():
    """``force_feedforward_matched``: in mode proposed the leg observer's swing and stance forces are filtered by
    the CoM-wrench observer's own eq-16 transfer function before the planner's force is formed from their
    difference. The filter's step response against the continuous ``G(s)`` of ``com_observer`` (scipy), and the
    CoM-wrench observer's own response to the same force seen through the momentum, sample for sample."""
    from scipy import signal

    from momentum_wbc.observer.transfer import transfer_function

    robot = momentum_wbc.load_robot("bruce")
    ctl = BipedController(robot, mode="proposed")
    cfg = ctl.config
    assert ctl.force_feedforward and cfg.force_feedforward_matched
    f_match = ctl._ff_match
    com = momentum_wbc.observer.MomentumObserver.from_config(cfg.com_observer, cfg.dt, 1)
    n = 200
    t = np.arange(1, n + 1) * cfg.dt
    force = np.array([3.0, -2.0, 1.5, 4.0])  # swing x, y and stance x, y [N], a step at t = 0
    f_match.update(np.zeros(4), np.zeros(4))
    com.update(np.zeros(1), np.zeros(1))
    matched, via_momentum = [], []
    for k in range(1, n + 1):
        matched.append(f_match.update(np.zeros(4), -force))
        # the momentum of the sampled step 0, F, F, ... integrated by the trapezoid: the same input
        via_momentum.append(com.update(np.array([force[0] * (k - 0.5) * cfg.dt]), np.zeros(1))[0])
    matched = np.array(matched)
    num, den = transfer_function(cfg.com_observer.resolve_gains())
    _, y = signal.step((num, den), T=t)
    assert np.allclose(matched / force, y[:, None], atol=0.02)  # the ZOH of one sample against the continuous
    assert np.allclose(matched[:, 0], np.array(via_momentum), atol=1e-9)


def test_ankle_dcm_gain_is_validated(bruce):
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="ankle_dcm_gain"):
            BipedController(bruce, config=ControllerConfig(ankle_dcm_gain=bad))
    with pytest.raises(ValueError, match="ankle_dcm_reference"):
        BipedController(bruce, config=ControllerConfig(ankle_dcm_gain=1.0, ankle_dcm_reference="capture"))


@pytest.mark.parametrize("mode,reference", [("standard", "nominal"), ("com", "plan"), ("proposed", "nominal"),
                                            ("proposed", "plan")])  # fmt: skip
def test_ankle_dcm_gain_moves_the_com_references_cop_inside_the_foot(bruce, mode, reference):
    """``ankle_dcm_gain``: walking in place in MuJoCo, the CoM reference's CoP shift ``delta`` is zero across
    BRUCE's line foot, ``a + delta`` (``a`` the compensated force's CoP part) stays within the toe-heel extent of
    FACTS.md less the margin, and the reference's horizontal acceleration is the LIPM's about the shifted CoP.
    With the plan's residual as the error, unpushed steps in place shift the CoP by under 3 mm (99th
    percentile; measured 0.1 mm median, 1.4 mm largest over 1-3 s)."""
    cfg = ControllerConfig(ankle_dcm_gain=2.0, ankle_dcm_reference=reference)
    plant = MujocoPlant(bruce)
    plant.reset(bruce.stand_configuration())
    ctl = BipedController(bruce, mode=mode, config=cfg)
    h = 0.5 * 0.085 - cfg.force_feedforward_margin  # FACTS.md: toe and heel 0.085 m apart
    k = 1.0 / (bruce.mass * ctl.omega**2)
    checked = clipped = moved = 0
    shifts = []
    for _ in range(int(2.0 / cfg.dt)):
        t = plant.time
        if t >= 0.3:
            ctl.start_walking(t)
        q, v = plant.state()
        f_st = ctl._f_stance
        tau, _, _, info = ctl.step(t, q, v, plant.contacts())
        plant.step(tau, 2)
        g = ctl.gait
        if not g.walking or g.swing_side is None or info["plan"] is None:
            continue
        st = ("right", "left").index(g.stance_side)
        R = bruce.foot_rot[st]
        c, s = R[0, 0], R[1, 0]
        c, s = c / math.hypot(c, s), s / math.hypot(c, s)
        dx, dy = ctl.cop_shift
        along, across = c * dx + s * dy, -s * dx + c * dy
        a = min(max(k * (c * f_st[0] + s * f_st[1]), -h), h)
        assert abs(across) < 1e-12
        assert -h - 1e-9 <= a + along <= h + 1e-9
        # the reference's horizontal acceleration is the LIPM's about the shifted CoP
        com = info["com_ref"].pos
        acc = info["com_ref"].acc
        p0 = g.stance_anchor
        assert acc[:2] == pytest.approx(ctl.omega**2 * (com[:2] - p0[:2] - np.array(ctl.cop_shift)), abs=1e-9)
        checked += 1
        clipped += abs(a + along) > h - 1e-9
        moved += abs(along) > 1e-4
        shifts.append(abs(along))
    assert checked > 500 and clipped < checked and moved > 0
    if reference == "plan":  # no push, no bound binding: eq 23 leaves (almost) no offset residual
        assert np.percentile(shifts, 99) < 0.003
    assert not plant.has_warnings()


def test_ankle_dcm_gain_off_keeps_the_lipm_reference(bruce):
    coms, ctl, _ = _run(bruce, "proposed", 1.0, walk_at=0.3)
    assert ctl.config.ankle_dcm_gain == 0.0 and ctl.cop_shift == (0.0, 0.0)


@pytest.mark.parametrize("mode", ["com", "proposed"])
def test_observer_contact_gate_reads_free_fall_as_no_external_force(bruce, mode):
    """``observer_contact_gate``: BRUCE dropped from 0.5 m above its stance while the standing controller loads
    its feet. In free fall the only external force is gravity, which the CoM-wrench observer models, so the truth
    is a zero external force. The paper's observer takes the WBC's ground forces as applied and reads their
    absence as a downward force (measured -109 N at 0.25 s, 2.5 times the weight: the QP asks more support as the
    CoM falls away from its reference); with the switches all open, the gated one reads almost nothing."""
    out = {}
    for gate in (False, True):
        plant = MujocoPlant(bruce)
        q0 = bruce.stand_configuration().copy()
        q0[2] += 0.5
        plant.reset(q0)
        ctl = BipedController(bruce, mode=mode, config=ControllerConfig(observer_contact_gate=gate))
        while plant.time < 0.25:  # 0.32 s to the ground
            q, v = plant.state()
            contacts = plant.contacts()
            tau, _, _, info = ctl.step(plant.time, q, v, contacts)
            plant.step(tau, 2)
        assert not contacts.any()
        out[gate] = np.asarray(info["observer"]["com_wrench"][:3], dtype=float)
    weight = bruce.mass * 9.81
    assert out[False][2] < -0.9 * weight  # the phantom: the QP's support that did not act
    # measured: 1.5-2.2 N (of 43.7), growing from 0.1 s as the legs swing; not traced further
    assert np.abs(out[True]).max() < 0.1 * weight
