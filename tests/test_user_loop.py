"""A user's own closed loop around ``BipedController``, with nothing from ``momentum_wbc.sim``.

Written as someone porting the controller would: raw MuJoCo, their own state conversion (MuJoCo's wxyz
quaternion and world-frame base velocity into Pinocchio's xyzw quaternion and base-frame twist, joints by
name), contact switches read from MuJoCo's contact list, pushes written into ``xfrc_applied``.
"""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import momentum_wbc  # noqa: E402
from momentum_wbc import BipedController  # noqa: E402
from momentum_wbc.exceptions import InputError  # noqa: E402


class UserLoop:
    """What a user writes: the model, the index maps, the conversions, the switches."""

    def __init__(self, robot):
        self.robot = robot
        self.m = mujoco.MjModel.from_xml_path(str(robot.config.mjcf_path))
        self.m.opt.timestep = 0.001
        self.d = mujoco.MjData(self.m)
        jid = [mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in robot.joint_names]
        assert min(jid) >= 0, "every model joint is in the MJCF"
        self.qadr = np.array([self.m.jnt_qposadr[j] for j in jid])
        self.vadr = np.array([self.m.jnt_dofadr[j] for j in jid])
        act_of_joint = {int(self.m.actuator_trnid[a, 0]): a for a in range(self.m.nu)}
        self.act = np.array([act_of_joint[j] for j in jid])
        self.point_geom = [mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in robot.point_names]
        self.floor = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self.foot_body = [mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY, robot.config.foot_frames[f])
                          for f in ("right", "left")]  # fmt: skip

    def reset(self, q):
        mujoco.mj_resetData(self.m, self.d)
        self.d.qpos[:3] = q[:3]
        self.d.qpos[3:7] = [q[6], q[3], q[4], q[5]]  # xyzw -> wxyz
        self.d.qpos[self.qadr] = q[7:]
        mujoco.mj_forward(self.m, self.d)

    def state(self):
        qpos, qvel = self.d.qpos, self.d.qvel
        w, x, y, z = qpos[3:7]
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])  # fmt: skip
        q = np.concatenate([qpos[:3], [x, y, z, w], qpos[self.qadr]])
        # MuJoCo's free joint: linear velocity in the world frame, angular in the body frame.
        v = np.concatenate([R.T @ qvel[:3], qvel[3:6], qvel[self.vadr]])
        return q, v

    def switches(self):
        touch = np.zeros(len(self.point_geom), dtype=bool)
        for i in range(self.d.ncon):
            c = self.d.contact[i]
            pair = {int(c.geom1), int(c.geom2)}
            if self.floor in pair:
                for k, g in enumerate(self.point_geom):
                    if g in pair:
                        touch[k] = True
        return touch

    def step(self, tau, n=2):
        self.d.ctrl[self.act] = tau
        for _ in range(n):
            mujoco.mj_step(self.m, self.d)


@pytest.fixture(scope="module")
def bruce():
    return momentum_wbc.load_robot("bruce")


def test_user_state_conversion_matches_the_library(bruce):
    """The user's conversion against the library's own (two independent writings of the same convention)."""
    from momentum_wbc.model import JointMap, mujoco_to_pinocchio

    loop = UserLoop(bruce)
    names = [mujoco.mj_id2name(loop.m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(loop.m.njnt)
             if loop.m.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE]  # fmt: skip
    jmap = JointMap.from_names(bruce.joint_names, names)
    rng = np.random.default_rng(3)
    for _ in range(5):
        loop.d.qpos[:] = rng.normal(size=loop.m.nq)
        loop.d.qpos[3:7] /= np.linalg.norm(loop.d.qpos[3:7])
        loop.d.qvel[:] = rng.normal(size=loop.m.nv)
        q_user, v_user = loop.state()
        q_lib, v_lib = mujoco_to_pinocchio(loop.d.qpos, loop.d.qvel, jmap)
        np.testing.assert_allclose(q_user, q_lib, atol=1e-12)
        np.testing.assert_allclose(v_user, v_lib, atol=1e-12)


@pytest.mark.parametrize("mode", ["standard", "proposed"])
def test_user_loop_walks_with_a_push(bruce, mode):
    """Stand 0.5 s, walk at 0.15 m/s (ramped over 1 s), 3 N forward on the right foot from 2.5 s for 0.1 s,
    then to 5 s: upright, moved forward, steps counted by the user's own switches, torques within limits."""
    loop = UserLoop(bruce)
    loop.reset(bruce.stand_configuration())
    ctl = BipedController(bruce, mode=mode)
    touchdowns, prev = 0, None
    for _ in range(int(5.0 / ctl.config.dt)):
        t = loop.d.time
        if t >= 0.5:
            ctl.start_walking(t)
        loop.d.xfrc_applied[:] = 0.0
        if 2.5 <= t < 2.6:
            loop.d.xfrc_applied[loop.foot_body[0], :3] = (3.0, 0.0, 0.0)
        q, v = loop.state()
        contacts = loop.switches()
        right_down = bool(contacts[:2].any())
        touchdowns += int(prev is False and right_down)
        prev = right_down
        tau, _, _, _ = ctl.step(t, q, v, contacts, (0.15 * min(1.0, max(0.0, t - 0.5)), 0.0, 0.0))
        assert np.all(np.abs(tau) <= bruce.torque_limits + 1e-9)
        loop.step(tau)
    q, _ = loop.state()
    assert bruce.com[2] > 0.33  # upright
    assert q[0] > 0.35  # 0.15 m/s for about 3.5 s
    assert touchdowns >= 6 and ctl.qp_failures == 0


def _delayed_walk(bruce, ticks: int, delay: int, predict: bool):
    """The user's loop with ``delay`` ticks from reading the state to the torque acting (a queue of torques)."""
    cfg = momentum_wbc.ControllerConfig(actuation_delay_ticks=delay if predict else 0)
    loop = UserLoop(bruce)
    loop.reset(bruce.stand_configuration())
    ctl = BipedController(bruce, mode="proposed", config=cfg)
    queue = [np.zeros(bruce.nj)] * delay
    predicted, measured = [], []
    for _ in range(ticks):
        t = loop.d.time
        if t >= 0.5:
            ctl.start_walking(t)
        q, v = loop.state()
        measured.append(v.copy())
        tau, _, _, _ = ctl.step(t, q, v, loop.switches(), (0.15, 0.0, 0.0))
        predicted.append(bruce.v.copy())  # the state the controller ran on
        queue.append(tau)
        loop.step(queue.pop(0))
    return ctl, np.array(predicted), np.array(measured)


def test_the_predicted_state_is_the_one_the_torque_acts_on(bruce):
    """``actuation_delay_ticks=1`` with a torque that acts one tick late: the velocity the controller runs on
    against MuJoCo's one tick later, while walking, compared with the measured velocity (no prediction).

    Measured: joints 0.07 against 0.25 rad/s (median), base linear 0.2 against 4.7 mm/s. The base's angular
    rate is predicted as well as the QP models its contacts: its median error is larger than the one-tick
    change (5 against 3 mrad/s), its 90th percentile smaller (7 against 19)."""
    ctl, pred, meas = _delayed_walk(bruce, 1000, 1, predict=True)
    assert ctl.qp_failures == 0 and bruce.com[2] > 0.33

    def errors(sl):  # the prediction at k and the state at k, each against MuJoCo at k + 1
        err = np.linalg.norm(pred[500:-1, sl] - meas[501:, sl], axis=1)
        hold = np.linalg.norm(meas[500:-1, sl] - meas[501:, sl], axis=1)
        return err, hold

    err, hold = errors(slice(6, None))
    assert np.median(err) < 0.4 * np.median(hold)
    err, hold = errors(slice(0, 3))
    assert np.median(err) < 0.2 * np.median(hold)
    err, hold = errors(slice(3, 6))
    assert np.percentile(err, 90) < 0.7 * np.percentile(hold, 90)


def test_without_delay_the_controller_runs_on_the_measured_state(bruce):
    ctl, pred, meas = _delayed_walk(bruce, 300, 0, predict=False)
    np.testing.assert_array_equal(pred, meas)


@pytest.mark.parametrize("bad", [-1, 1.5, True, "1"])
def test_actuation_delay_ticks_is_validated(bruce, bad):
    with pytest.raises(InputError, match="actuation_delay_ticks"):
        BipedController(bruce, config=momentum_wbc.ControllerConfig(actuation_delay_ticks=bad))
