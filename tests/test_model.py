"""Robot-model backend against independent truth: MuJoCo on the same model, finite differences, identities."""

import logging

import numpy as np
import pinocchio as pin
import pytest
from crosscheck import compare, free_fall_check, random_state

import momentum_wbc
from momentum_wbc.model import JointMap, mujoco_to_pinocchio, pinocchio_to_mujoco

LOGGER = logging.getLogger(__name__)
TOL = 1e-6


def test_g1_matches_mujoco(g1):
    from momentum_wbc.sim.urdf_import import mujoco_model_from_urdf

    mj = mujoco_model_from_urdf(g1.config.urdf_path, keep_joints=g1.joint_names)
    worst = compare(g1, mj, ["right_ankle_roll_link", "left_ankle_roll_link"], n=20)
    LOGGER.info("G1 Pinocchio vs MuJoCo worst relative discrepancy: %s", worst)
    print("G1 worst:", worst)
    for key, val in worst.items():
        assert val < TOL, (key, val)


def test_g1_free_fall_matches_mujoco(g1):
    from momentum_wbc.sim.urdf_import import mujoco_model_from_urdf

    mj = mujoco_model_from_urdf(g1.config.urdf_path, keep_joints=g1.joint_names)
    for seed in range(3):
        assert free_fall_check(g1, mj, seed=seed, tau_scale=5.0) < TOL


def test_talos_loads_and_updates(talos):
    q = talos.stand_configuration()
    talos.update(q, np.zeros(talos.nv))
    assert talos.nj == 12 and talos.n_points == 8
    assert 80 < talos.mass < 100
    assert np.all(np.isfinite(talos.M_c)) and abs(talos.point_pos[:, 2].min()) < 1e-9


@pytest.fixture(params=["g1", "talos"])
def robot(request, g1, talos):
    return {"g1": g1, "talos": talos}[request.param]


def test_com_block_is_mass_identity(robot):
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = random_state(robot, rng)
        robot.update(q, v)
        np.testing.assert_allclose(robot.M_c[:3, :3], robot.mass * np.eye(3), atol=1e-9)
        np.testing.assert_allclose(robot.M_c[:3, 3:], 0.0, atol=1e-9)


def test_T_maps_v_to_com_velocity_and_world_omega(robot):
    rng = np.random.default_rng(4)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    data = robot.model.createData()
    pin.centerOfMass(robot.model, data, q, v)
    np.testing.assert_allclose(robot.nu[:3], data.vcom[0], atol=1e-12)
    np.testing.assert_allclose(robot.nu[3:6], robot.R_base @ v[3:6], atol=1e-12)
    np.testing.assert_allclose(robot.nu[6:], v[6:])
    np.testing.assert_allclose(robot.T_inv @ robot.T, np.eye(robot.nv), atol=1e-10)


def _along(robot, q, v, eps):
    return pin.integrate(robot.model, q, v * eps)


def test_Mdot_equals_C_plus_CT_in_com_coordinates(robot):
    """Eq 7 (dM_q/dt = C_q + C_q^T) for the full CoM-coordinate matrices, by central differences."""
    rng = np.random.default_rng(5)
    q, v = random_state(robot, rng)
    eps = 1e-6
    robot.update(_along(robot, q, v, eps), v)
    Mp = robot.M_c.copy()
    robot.update(_along(robot, q, v, -eps), v)
    Mm = robot.M_c.copy()
    robot.update(q, v)
    Mdot = (Mp - Mm) / (2 * eps)
    err = np.abs(Mdot - robot.C_c - robot.C_c.T).max() / np.abs(Mdot).max()
    assert err < 1e-6, err
    # and so for the joint block used by the observer (eq 7)
    j = slice(6, robot.nv)
    np.testing.assert_allclose(Mdot[j, j], robot.C_c[j, j] + robot.C_c[j, j].T, atol=1e-6 * np.abs(Mdot).max())


def test_com_coordinate_dynamics_match_aba(robot):
    """M_c nu_dot + h_c = T^-T S^T tau, with nu_dot = T vdot + Tdot v from Pinocchio's ABA; G_c = [m g, 0, 0]."""
    rng = np.random.default_rng(6)
    q, v = random_state(robot, rng)
    tau = np.concatenate([np.zeros(6), rng.normal(size=robot.nj)])
    a = pin.aba(robot.model, robot.model.createData(), q, v, tau)
    robot.update(q, v)
    nu_dot = robot.T @ a + robot.Tdot @ v
    lhs = robot.M_c @ nu_dot + robot.h_c
    rhs = robot.T_inv.T @ tau
    np.testing.assert_allclose(lhs, rhs, atol=1e-8 * max(1.0, np.abs(rhs).max()))
    G_c = robot.T_inv.T @ robot.gravity
    np.testing.assert_allclose(G_c[:3], -robot.mass * robot.gravity_vector, atol=1e-9)
    np.testing.assert_allclose(G_c[3:], 0.0, atol=1e-9)


def test_point_drift_is_point_acceleration(robot):
    """Point acceleration = J_c nu_dot + drift_c = J vdot + drift, checked by finite differences of velocity."""
    rng = np.random.default_rng(7)
    q, v = random_state(robot, rng)
    a = rng.normal(size=robot.nv)
    dt = 1e-6
    robot.update(q, v)
    vel0 = np.einsum("kij,j->ki", robot.point_jac, v)
    acc_model = np.einsum("kij,j->ki", robot.point_jac, a) + robot.point_drift
    nu_dot = robot.T @ a + robot.Tdot @ v
    acc_c = np.einsum("kij,j->ki", robot.point_jac_c, nu_dot) + robot.point_drift_c
    q1 = pin.integrate(robot.model, q, v * dt + 0.5 * a * dt * dt)
    robot.update(q1, v + a * dt)
    vel1 = np.einsum("kij,j->ki", robot.point_jac, v + a * dt)
    acc_fd = (vel1 - vel0) / dt
    np.testing.assert_allclose(acc_model, acc_fd, atol=1e-4 * max(1.0, np.abs(acc_fd).max()))
    np.testing.assert_allclose(acc_c, acc_model, atol=1e-9 * max(1.0, np.abs(acc_model).max()))


def test_conversion_round_trip():
    rng = np.random.default_rng(8)
    names = ["a", "b", "c"]
    sim_names = ["c", "x", "a", "b"]
    jm = JointMap.from_names(names, sim_names)
    for _ in range(10):
        quat = rng.normal(size=4)
        qpos = np.concatenate([rng.normal(size=3), quat / np.linalg.norm(quat), rng.normal(size=4)])
        qvel = rng.normal(size=10)
        q, v = mujoco_to_pinocchio(qpos, qvel, jm)
        assert q[7:].tolist() == [qpos[7 + 2], qpos[7 + 3], qpos[7 + 0]]
        qpos2, qvel2 = pinocchio_to_mujoco(q, v, jm, qpos_out=qpos, qvel_out=qvel)
        np.testing.assert_allclose(qpos2, qpos, atol=1e-12)
        np.testing.assert_allclose(qvel2, qvel, atol=1e-12)
        # world linear velocity is preserved through the body-frame representation
        R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        np.testing.assert_allclose(R @ v[:3], qvel[:3], atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(q=np.zeros(3)), "q has shape"),
        (dict(v=np.zeros(2)), "v has shape"),
        (dict(q_nan=True), "q contains NaN"),
        (dict(quat=[0, 0, 0, 2.0]), "quaternion"),
    ],
)
def test_update_rejects_bad_input(g1, kwargs, match):
    q = g1.stand_configuration()
    v = np.zeros(g1.nv)
    if "q" in kwargs:
        q = kwargs["q"]
    if "v" in kwargs:
        v = kwargs["v"]
    if kwargs.get("q_nan"):
        q = q.copy()
        q[8] = np.nan
    if "quat" in kwargs:
        q = q.copy()
        q[3:7] = kwargs["quat"]
    with pytest.raises(ValueError, match=match):
        g1.update(q, v)


def test_unknown_robot_and_joint_raise():
    with pytest.raises(ValueError, match="not found"):
        momentum_wbc.load_robot("nosuchrobot")
    cfg = momentum_wbc.model.g1_config()
    cfg.leg_joints = cfg.leg_joints[:-1] + ["no_such_joint"]
    with pytest.raises(ValueError, match="no_such_joint"):
        momentum_wbc.load_robot("g1", config=cfg)
    with pytest.raises(ValueError, match="config"):
        momentum_wbc.load_robot(cfg.urdf_path)


def test_conversion_rejects_bad_input():
    jm = JointMap.from_names(["a"], ["a"])
    with pytest.raises(ValueError, match="qpos"):
        mujoco_to_pinocchio(np.zeros(7), np.zeros(7), jm)
    with pytest.raises(ValueError, match="quaternion"):
        mujoco_to_pinocchio(np.zeros(8), np.zeros(7), jm)
    with pytest.raises(ValueError, match="not in the model"):
        JointMap.from_names(["z"], ["a"])


def test_custom_urdf_with_config_uses_same_code_path():
    cfg = momentum_wbc.model.g1_config()
    robot = momentum_wbc.load_robot(cfg.urdf_path, config=cfg)
    robot.update(robot.stand_configuration(), np.zeros(robot.nv))
    assert robot.nj == 12


@pytest.fixture(scope="module")
def bruce():
    return momentum_wbc.load_robot("bruce")


def test_bruce_matches_mujoco(bruce):
    import mujoco

    mj = mujoco.MjModel.from_xml_path(bruce.config.mjcf_path.replace("scene.xml", "bruce.xml"))
    worst = compare(bruce, mj, ["ankle_pitch_link_r", "ankle_pitch_link_l"], n=20)
    LOGGER.info("BRUCE Pinocchio vs MuJoCo worst relative discrepancy: %s", worst)
    print("BRUCE worst:", worst)
    for key, val in worst.items():
        assert val < TOL, (key, val)


def test_bruce_free_fall_matches_mujoco(bruce):
    import mujoco

    mj = mujoco.MjModel.from_xml_path(bruce.config.mjcf_path.replace("scene.xml", "bruce.xml"))
    mj.dof_damping[:] = 0.0  # damping is the controller's known term, not part of the rigid-body model
    mj.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
    for seed in range(3):
        assert free_fall_check(bruce, mj, seed=seed, tau_scale=2.0) < TOL


def test_bruce_stand_mass_and_com_height(bruce):
    q = bruce.stand_configuration()
    bruce.update(q, np.zeros(bruce.nv))
    assert abs(bruce.mass - 4.4497) < 1e-3
    sole = bruce.point_pos[:, 2].min()
    assert 0.365 <= bruce.com[2] - sole <= 0.376
    assert abs(q[2] - 0.424) < 2e-3  # base 0.424 m above the sole (FACTS.md)
