"""The project's BRUCE model (robots/bruce): generator determinism, MuJoCo/Pinocchio loading and agreement,
and the kinematic facts of /work/shared/bruce/FACTS.md."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pin = pytest.importorskip("pinocchio")

ROBOT_DIR = Path(__file__).resolve().parents[1] / "robots" / "bruce"
URDF = ROBOT_DIR / "bruce.urdf"
MJCF = ROBOT_DIR / "bruce.xml"
SCENE = ROBOT_DIR / "scene.xml"
CONFIG = ROBOT_DIR / "bruce.json"
SIDES = {"right": "r", "left": "l"}
HIP_Y = {"right": -0.075856, "left": 0.075856}


def _load_generator():
    name = "momentum_wbc_bruce_generate"
    spec = importlib.util.spec_from_file_location(name, ROBOT_DIR / "generate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def config() -> dict:
    return json.loads(CONFIG.read_text())


@pytest.fixture(scope="module")
def scene_model():
    return mujoco.MjModel.from_xml_path(str(SCENE))


@pytest.fixture(scope="module")
def pin_model():
    return pin.buildModelFromUrdf(str(URDF), pin.JointModelFreeFlyer())


def _pin_q(model, joints: dict[str, float]) -> np.ndarray:
    """Free-flyer at the origin (identity orientation), the named joints set, the others 0."""
    q = pin.neutral(model)
    for name, value in joints.items():
        q[model.joints[model.getJointId(name)].idx_q] = value
    return q


def _frames(model, q: np.ndarray, names: list[str]) -> dict[str, pin.SE3]:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return {n: data.oMf[model.getFrameId(n)].copy() for n in names}


def _joint_placements(model, q: np.ndarray) -> dict[str, pin.SE3]:
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return {model.names[i]: data.oMi[i].copy() for i in range(1, model.njoints)}


# ---------------------------------------------------------------------------------------------- generator


def test_regeneration_is_byte_identical(tmp_path):
    generator = _load_generator()
    generator.write(tmp_path)
    for name in generator.FILES:
        stale = (tmp_path / name).read_bytes() != (ROBOT_DIR / name).read_bytes()
        assert not stale, f"{name} differs from the table: run python robots/bruce/generate.py"


# ---------------------------------------------------------------------------------------------- MuJoCo


def test_mujoco_loads_robot_and_scene(scene_model):
    robot = mujoco.MjModel.from_xml_path(str(MJCF))
    assert robot.nq == 17 and robot.nv == 16 and robot.nu == 10
    assert scene_model.nu == 10 and scene_model.key("stand").id == 0


def test_random_controls_step_without_warnings(scene_model):
    m = scene_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    for _ in range(round(1.0 / m.opt.timestep)):
        d.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(m, d)
    assert [w.number for w in d.warning] == [0] * len(d.warning)
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))


def test_actuators_are_leg_torque_motors(scene_model, config):
    m = scene_model
    assert [m.actuator(i).name for i in range(m.nu)] == config["leg_joints"]
    for i in range(m.nu):
        assert m.joint(m.actuator_trnid[i, 0]).name == m.actuator(i).name
        assert m.actuator_gear[i, 0] == 1.0
        assert m.actuator_ctrllimited[i] == 1
        lim = config["torque_limits"][i]
        np.testing.assert_allclose(m.actuator_ctrlrange[i], [-lim, lim])


def _joint_torques_of_actuators(a: np.ndarray) -> np.ndarray:
    """One leg's joint torques [yaw, pitch, roll, knee, ankle] from its five actuator torques (FACTS.md).

    The transmissions as FACTS.md states them: hip yaw direct; hip pitch and roll the sum and difference of two
    actuators (the cable differential, |pitch| + |roll| <= 21); the ankle actuator's torque is the ankle's and the
    knee actuator gives ``tau_knee - tau_ankle`` (the 4-bar through the knee).
    """
    yaw, hip_a, hip_b, knee_act, ankle_act = a
    return np.array([yaw, hip_a + hip_b, hip_a - hip_b, knee_act + ankle_act, ankle_act])


def test_joint_torque_box_is_what_the_actuators_give(config):
    # every corner of the actuators' box (10.5 N m each) mapped through the transmissions: the joint box of the
    # model is the tightest box around them, and every such joint torque satisfies the coupled rows
    corners = np.array(np.meshgrid(*[[-10.5, 10.5]] * 5)).reshape(5, -1).T
    joint = np.array([_joint_torques_of_actuators(a) for a in corners])
    box = np.abs(joint).max(axis=0)
    np.testing.assert_allclose(config["torque_limits"], np.concatenate([box, box]))
    G, h = np.array(config["coupled_torque_limits"]["G"]), np.array(config["coupled_torque_limits"]["h"])
    for tau_leg in joint:
        assert np.all(G @ np.concatenate([tau_leg, tau_leg]) <= h + 1e-9)
    # and the rows bind: hip pitch at its box with any roll, knee at its box with the ankle not helping, are not
    tau = np.zeros(10)
    tau[[1, 2]] = [21.0, 1.0]
    assert not np.all(G @ tau <= h + 1e-9)
    tau = np.zeros(10)
    tau[3] = 21.0
    assert not np.all(G @ tau <= h + 1e-9)


def test_joint_dynamics_match_config(scene_model, config):
    m = scene_model
    dofs = [m.joint(n).dofadr[0] for n in config["leg_joints"]]
    np.testing.assert_allclose(m.dof_armature[dofs], config["armature"])
    np.testing.assert_allclose(m.dof_damping[dofs], config["damping"])
    np.testing.assert_allclose(m.dof_armature[:6], 0.0)  # the free joint has none


def test_sensors_present(scene_model):
    m = scene_model
    names = {m.sensor(i).name for i in range(m.nsensor)}
    expected = {"imu_gyro", "imu_accel", "imu_quat"}
    expected |= {f"{j}_{s}" for j in _leg_joint_names() for s in ("pos", "vel")}
    expected |= {f"{side}_{end}_touch" for side in SIDES for end in ("toe", "heel")}
    assert expected <= names


LEG = ("hip_yaw", "hip_pitch", "hip_roll", "knee_pitch", "ankle_pitch")


def _leg_joint_names() -> list[str]:
    return [f"{j}_{s}" for s in ("r", "l") for j in LEG]


def test_only_contact_spheres_collide(scene_model):
    m = scene_model
    colliding = {m.geom(i).name for i in range(m.ngeom) if m.geom_contype[i] or m.geom_conaffinity[i]}
    assert colliding == {"floor", "right_toe", "right_heel", "left_toe", "left_heel"}
    for name in colliding - {"floor"}:
        assert m.geom(name).type[0] == mujoco.mjtGeom.mjGEOM_SPHERE
        np.testing.assert_allclose(m.geom(name).size[0], 0.005)


def test_stand_keyframe_mass_com_and_contacts(scene_model, config):
    m = scene_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    mujoco.mj_forward(m, d)
    assert m.body_mass.sum() == pytest.approx(4.4497, abs=1e-4)
    com_height = d.subtree_com[0][2]  # the sole is at z = 0
    assert 0.36 <= com_height <= 0.38
    assert com_height == pytest.approx(config["stand_com_height"], abs=1e-9)
    for side in SIDES:
        for end in ("toe", "heel"):
            name = f"{side}_{end}"
            bottom = d.geom(name).xpos[2] - m.geom(name).size[0]
            assert abs(bottom) < 1e-3, name
            np.testing.assert_allclose(d.site(name).xpos, d.geom(name).xpos - [0, 0, 0.005], atol=1e-4)


def test_stand_held_by_stiff_joint_pd(scene_model):
    # A joint PD alone (no gravity compensation) holds the stand when it is stiff enough; kp ~ 30 N m/rad is
    # too soft for this robot (the knee/hip sag moves the CoM behind the heels within ~0.5 s).
    m = scene_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    q_des = m.key_qpos[0][7:].copy()
    for _ in range(500):
        d.ctrl[:] = np.clip(200.0 * (q_des - d.qpos[7:]) - 4.0 * d.qvel[6:], -10.5, 10.5)
        mujoco.mj_step(m, d)
    assert d.qpos[2] == pytest.approx(m.key_qpos[0][2], abs=5e-3)
    assert abs(d.qpos[4]) < 0.01 and abs(d.qpos[5]) < 0.01  # base roll/pitch (quaternion x, y) stay small
    touch = {n: d.sensor(f"{n}_touch").data[0] for n in ("right_heel", "left_heel")}
    assert all(f > 5.0 for f in touch.values())
    assert [w.number for w in d.warning] == [0] * len(d.warning)


# ---------------------------------------------------------------------------------------------- Pinocchio


def test_pinocchio_mass_equals_mujoco(pin_model, scene_model):
    assert pin.computeTotalMass(pin_model) == pytest.approx(scene_model.body_mass.sum(), abs=1e-9)
    assert pin_model.nq == 17 and pin_model.nv == 16


def test_yourdfpy_validates_urdf():
    yourdfpy = pytest.importorskip("yourdfpy")
    urdf = yourdfpy.URDF.load(str(URDF))
    assert urdf.validate()
    assert urdf.actuated_joint_names == _leg_joint_names()


def test_frames_of_config_exist(pin_model, config):
    for name in config["leg_joints"]:
        assert pin_model.existJointName(name)
    names = list(config["foot_frames"].values()) + [c["name"] for c in config["contact_points"]]
    for name in names + [config["imu_frame"], config["base_frame"]]:
        assert pin_model.existFrame(name), name


def test_contact_offsets_match_urdf(pin_model, config):
    q = _pin_q(pin_model, dict(zip(config["leg_joints"], config["stand_posture"], strict=True)))
    names = [c["name"] for c in config["contact_points"]] + list(config["foot_frames"].values())
    frames = _frames(pin_model, q, names)
    for c in config["contact_points"]:
        foot = frames[config["foot_frames"][c["foot"]]]
        np.testing.assert_allclose(foot.actInv(frames[c["name"]]).translation, c["offset"], atol=1e-12)


def test_lumped_torso_matches_pinocchio(pin_model, config):
    # Pinocchio lumps the welded arms into the free-flyer body: its inertia is base + arms.
    inertia = pin_model.inertias[pin_model.getJointId("root_joint")]
    torso = config["lumped_torso"]
    assert inertia.mass == pytest.approx(torso["mass"], abs=1e-9)
    assert inertia.mass == pytest.approx(1.5757698, abs=1e-9)
    np.testing.assert_allclose(inertia.lever, torso["com"], atol=1e-10)
    ixx, ixy, ixz, iyy, iyz, izz = torso["inertia"]
    expected = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    np.testing.assert_allclose(inertia.inertia, expected, atol=1e-10)


def test_dynamics_agree_with_mujoco(pin_model, scene_model, config):
    # Same mass matrix (armature included) and bias forces. At an identity base orientation MuJoCo's
    # free-joint velocity (world linear, local angular) equals Pinocchio's LOCAL one.
    m, model = scene_model, pin_model
    data, d = model.createData(), mujoco.MjData(m)
    model.armature[6:] = config["armature"][0]
    rng = np.random.default_rng(1)
    names = config["leg_joints"]
    lo, hi = np.array(config["joint_limits"]["lower"]), np.array(config["joint_limits"]["upper"])
    angles, rates = rng.uniform(lo, hi), rng.normal(size=len(names))
    q = _pin_q(model, dict(zip(names, angles, strict=True)))
    q[:3] = [0.1, -0.2, 0.5]
    v = np.zeros(model.nv)
    d.qpos[:3] = q[:3]
    d.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
    perm = list(range(6))  # Pinocchio v index for each MuJoCo dof
    for name, angle, rate in zip(names, angles, rates, strict=True):
        jm, jp = m.joint(name), model.joints[model.getJointId(name)]
        d.qpos[jm.qposadr[0]], d.qvel[jm.dofadr[0]] = angle, rate
        v[jp.idx_v] = rate
        perm.append(jp.idx_v)
    mujoco.mj_forward(m, d)
    M_mj = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M_mj)
    M_pin = pin.crba(model, data, q)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    np.testing.assert_allclose(M_mj, M_pin[np.ix_(perm, perm)], atol=1e-10)
    np.testing.assert_allclose(d.qfrc_bias, pin.rnea(model, data, q, v, np.zeros(model.nv))[perm], atol=1e-9)


def test_mujoco_and_urdf_kinematics_agree(pin_model, scene_model, config):
    m, model = scene_model, pin_model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(2)
    angles = rng.uniform(config["joint_limits"]["lower"], config["joint_limits"]["upper"])
    joints = dict(zip(config["leg_joints"], angles, strict=True))
    d.qpos[:7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]  # base at the origin, as in _pin_q
    for name, angle in joints.items():
        d.qpos[m.joint(name).qposadr[0]] = angle
    mujoco.mj_kinematics(m, d)
    sites = {c["name"]: c["name"] for c in config["contact_points"]}
    sites.update({link: f"{side}_foot" for side, link in config["foot_frames"].items()})
    sites[config["imu_frame"]] = config["imu_frame"]
    frames = _frames(model, _pin_q(model, joints), list(sites))
    for frame, site in sites.items():
        np.testing.assert_allclose(d.site(site).xpos, frames[frame].translation, atol=1e-10, err_msg=frame)
        np.testing.assert_allclose(d.site(site).xmat.reshape(3, 3), frames[frame].rotation, atol=1e-10)


# ---------------------------------------------------------------------------------------------- FACTS.md


def test_zero_posture_knee_and_ankle_positions(pin_model):
    placements = _joint_placements(pin_model, _pin_q(pin_model, {}))
    for side, s in SIDES.items():
        knee, ankle = placements[f"knee_pitch_{s}"], placements[f"ankle_pitch_{s}"]
        np.testing.assert_allclose(knee.translation, [0.029216, HIP_Y[side], -0.244714], atol=1e-5)
        np.testing.assert_allclose(ankle.translation, [0.029216, HIP_Y[side], -0.444595], atol=1e-5)
    foot_frames = _frames(pin_model, _pin_q(pin_model, {}), ["ankle_pitch_link_r", "ankle_pitch_link_l"])
    for frame in foot_frames.values():  # the foot frame has the base axes at q = 0
        np.testing.assert_allclose(frame.rotation, np.eye(3), atol=1e-10)


def test_stand_posture_ankle_and_level_foot(pin_model, config):
    q = _pin_q(pin_model, dict(zip(config["leg_joints"], config["stand_posture"], strict=True)))
    names = ["ankle_pitch_link_r", "ankle_pitch_link_l", "right_toe", "right_heel", "left_toe", "left_heel"]
    frames = _frames(pin_model, q, names)
    for side, s in SIDES.items():
        ankle = frames[f"ankle_pitch_link_{s}"]
        y = 0.07 if side == "left" else -0.07
        np.testing.assert_allclose(ankle.translation, [0.07, y, -0.40], atol=5e-3)
        x_axis, z_axis = ankle.rotation[:, 0], ankle.rotation[:, 2]
        assert abs(x_axis[2]) < 1e-3  # level in pitch: toe and heel at the same height
        assert z_axis[2] > np.cos(0.03)  # the only tilt left is the ~0.02 rad hip roll
        toe_z, heel_z = frames[f"{side}_toe"].translation[2], frames[f"{side}_heel"].translation[2]
        assert toe_z == pytest.approx(heel_z, abs=1e-4)
        assert -toe_z == pytest.approx(config["stand_base_height"], abs=1e-4)


def _moved(model, joint: str, delta: float, frame: str) -> np.ndarray:
    """Displacement of a frame in the base frame when one joint moves from 0 to delta."""
    before = _frames(model, _pin_q(model, {}), [frame])[frame].translation
    after = _frames(model, _pin_q(model, {joint: delta}), [frame])[frame].translation
    return after - before


@pytest.mark.parametrize("s", ["r", "l"])
def test_joint_axis_signs(pin_model, s):
    foot = f"ankle_pitch_link_{s}"
    toe = "right_toe" if s == "r" else "left_toe"
    assert _moved(pin_model, f"hip_pitch_{s}", 0.1, foot)[0] > 0.02  # hip pitch + swings the thigh forward
    assert _moved(pin_model, f"knee_pitch_{s}", -0.1, foot)[0] < -0.01  # knee flexion (negative) folds back
    assert _moved(pin_model, f"ankle_pitch_{s}", 0.1, toe)[2] > 0.004  # ankle + lifts the toe
    assert _moved(pin_model, f"hip_roll_{s}", 0.1, foot)[1] > 0.02  # hip roll + moves the foot toward +y
    assert _moved(pin_model, f"hip_yaw_{s}", 0.1, toe)[1] > 0.004  # hip yaw + is counter-clockwise from above


# ---------------------------------------------------------------------------------------------- bruce.json


def test_config_consistency(scene_model, config):
    m = scene_model
    assert config["leg_joints"] == _leg_joint_names()
    key = m.key("stand")
    np.testing.assert_allclose(key.qpos[7:], config["stand_posture"])
    assert key.qpos[2] == pytest.approx(config["stand_base_height"], abs=1e-9)
    np.testing.assert_allclose(key.qpos[3:7], [1.0, 0.0, 0.0, 0.0])
    G, h = np.array(config["coupled_torque_limits"]["G"]), np.array(config["coupled_torque_limits"]["h"])
    assert G.shape == (12, 10) and h.shape == (12,)
    tau = np.zeros(10)
    tau[[1, 2]] = [10.5, -10.5]  # hip pitch/roll: |.| + |.| = 21 is allowed
    assert np.all(G @ tau <= h + 1e-12)
    tau[[3, 4]] = [-6.0, 6.0]  # |tau_ankle - tau_knee| = 12 > 10.5 is not
    assert not np.all(G @ tau <= h + 1e-12)
    assert config["foot_length"] == pytest.approx(0.085)
    assert config["total_mass"] == pytest.approx(m.body_mass.sum(), abs=1e-9)
