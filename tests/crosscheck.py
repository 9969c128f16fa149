"""Pinocchio (our backend) against MuJoCo on the same robot: shared by the model tests."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from momentum_wbc.model import JointMap, pinocchio_to_mujoco


def random_state(robot, rng):
    """A random configuration near the stand with random velocities."""
    q = robot.neutral()
    q[:3] = rng.uniform(-0.3, 0.3, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    lo, hi = robot.q_lower, robot.q_upper
    lo = np.where(np.isfinite(lo), lo, -1.0)
    hi = np.where(np.isfinite(hi), hi, 1.0)
    q[7:] = rng.uniform(np.maximum(lo, -1.5), np.minimum(hi, 1.5))
    v = rng.normal(scale=1.0, size=robot.nv)
    return q, v


def velocity_map(R):
    """S with v_pin = S v_mj (MuJoCo's free joint: world linear velocity, body angular velocity)."""
    return R.T


def compare(robot, mj_model, foot_bodies, n=20, seed=0):
    """Worst relative discrepancies of mass, CoM, M, bias, point positions and Jacobians over n states."""
    rng = np.random.default_rng(seed)
    data = mujoco.MjData(mj_model)
    jm = JointMap.from_names(robot.joint_names, _hinge_names(mj_model))
    worst = dict(mass=0.0, com=0.0, M=0.0, bias=0.0, point=0.0, jac=0.0)
    worst["mass"] = abs(robot.mass - float(np.sum(mj_model.body_mass))) / robot.mass
    nv = robot.nv
    body_ids = [mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, b) for b in foot_bodies]
    for _ in range(n):
        q, v = random_state(robot, rng)
        robot.update(q, v)
        qpos, qvel = pinocchio_to_mujoco(q, v, jm)
        data.qpos[:] = qpos
        data.qvel[:] = qvel
        mujoco.mj_forward(mj_model, data)
        R = robot.R_base
        S = np.eye(nv)
        S[:3, :3] = R.T
        # Reorder MuJoCo's joint dofs to model order
        perm = np.concatenate([np.arange(6), 6 + jm.sim_index])
        M_mj = np.zeros((mj_model.nv, mj_model.nv))
        mujoco.mj_fullM(mj_model, data, M_mj)
        M_mj = M_mj[np.ix_(perm, perm)]
        M_pin_in_mj = S.T @ robot.M @ S
        worst["M"] = max(worst["M"], np.abs(M_pin_in_mj - M_mj).max() / np.abs(M_mj).max())
        # bias: b_mj = S^T (b_pin + M_pin Sdot v_mj), Sdot v_mj = [-omega x v_local, 0]
        sdv = np.zeros(nv)
        sdv[:3] = -np.cross(v[3:6], v[:3])
        b_pin_in_mj = S.T @ (robot.nle + robot.M @ sdv)
        b_mj = data.qfrc_bias[perm]
        worst["bias"] = max(worst["bias"], np.abs(b_pin_in_mj - b_mj).max() / np.abs(b_mj).max())
        com_mj = data.subtree_com[1]
        worst["com"] = max(worst["com"], np.abs(com_mj - robot.com).max() / max(1.0, np.abs(com_mj).max()))
        for k, cp in enumerate(robot.config.contact_points):
            bid = body_ids[robot.point_foot[k]]
            p_mj = data.xpos[bid] + data.xmat[bid].reshape(3, 3) @ np.asarray(cp.offset)
            worst["point"] = max(worst["point"], np.abs(p_mj - robot.point_pos[k]).max())
            jacp = np.zeros((3, mj_model.nv))
            mujoco.mj_jac(mj_model, data, jacp, None, p_mj, bid)
            J_pin_in_mj = robot.point_jac[k] @ S
            worst["jac"] = max(worst["jac"], np.abs(J_pin_in_mj - jacp[:, perm]).max() / np.abs(jacp).max())
    return worst


def _hinge_names(m):
    return [
        mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        for j in range(m.njnt)
        if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE
    ]


def free_fall_check(robot, mj_model, seed=1, tau_scale=1.0):
    """Compare MuJoCo's qacc with Pinocchio's ABA at a random state and random joint torques (no contact)."""
    rng = np.random.default_rng(seed)
    data = mujoco.MjData(mj_model)
    jm = JointMap.from_names(robot.joint_names, _hinge_names(mj_model))
    q, v = random_state(robot, rng)
    tau = rng.normal(scale=tau_scale, size=robot.nj)
    qpos, qvel = pinocchio_to_mujoco(q, v, jm)
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    data.qfrc_applied[6 + jm.sim_index] = tau
    mujoco.mj_forward(mj_model, data)
    a_pin = pin.aba(robot.model, robot.model.createData(), q, v, np.concatenate([np.zeros(6), tau]))
    # MuJoCo qacc -> Pinocchio vdot: d/dt(R^T v_world) = R^T a_world - omega x v_local
    R = robot.data.oMi[1].rotation if False else None
    robot.update(q, v)
    R = robot.R_base
    perm = np.concatenate([np.arange(6), 6 + jm.sim_index])
    qacc = data.qacc[perm]
    a_mj = qacc.copy()
    a_mj[:3] = R.T @ qacc[:3] - np.cross(v[3:6], v[:3])
    return np.abs(a_mj - a_pin).max() / np.abs(a_pin).max()


def scene_motor_limits(robot, m, n_leg_joints=12) -> dict:
    """Checks a URDF-built scene's physics rate, motors, colliding geoms and moving joints; the limits by joint.

    1 kHz, one motor per controlled joint with the controller's torque limits as its control range, only the
    contact spheres and the floor collide, and only the free joint and the leg joints move (the rest welded).
    """
    assert abs(m.opt.timestep - 0.001) <= 1e-9, m.opt.timestep
    assert m.nu == robot.nj == n_leg_joints
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, m.actuator_trnid[a, 0]) for a in range(m.nu)]
    limits = dict(zip(robot.joint_names, robot.torque_limits, strict=True))
    for a, name in enumerate(names):
        np.testing.assert_allclose(m.actuator_ctrlrange[a], [-limits[name], limits[name]])
    colliding = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(m.ngeom) if m.geom_contype[g]}
    assert colliding == set(robot.point_names) | {"floor"}
    assert m.njnt == 1 + n_leg_joints
    return limits


def stand_held_by_pd(plant, robot, kp, kd, steps=300):
    """The plant reset to the stand configuration and held there by a joint PD for ``steps`` physics steps.

    Returns ``(touch sensor readings, final configuration, stand configuration)``.
    """
    q0 = robot.stand_configuration()
    plant.reset(q0)
    for _ in range(steps):
        q, v = plant.state()
        plant.step(np.clip(kp * (q0[7:] - q[7:]) - kd * v[6:], -robot.torque_limits, robot.torque_limits))
    q, _ = plant.state()
    return plant.data.sensordata[plant.touch_adr], q, q0


def scene_at_stand(robot, mass_range):
    """A :class:`MujocoPlant` of ``robot`` reset to its stand configuration, its mass, CoM and contact-point sites
    checked against Pinocchio's (1e-9) and the total mass within ``mass_range`` [kg]; returns the plant."""
    from momentum_wbc.sim.plant import MujocoPlant

    plant = MujocoPlant(robot)
    q = robot.stand_configuration()
    plant.reset(q)
    robot.update(q, np.zeros(robot.nv))
    assert abs(plant.model.body_mass.sum() - robot.mass) < 1e-9
    assert mass_range[0] < robot.mass < mass_range[1]
    np.testing.assert_allclose(plant.data.subtree_com[1], robot.com, atol=1e-9)
    for k, name in enumerate(robot.point_names):
        np.testing.assert_allclose(plant.data.site(name).xpos, robot.point_pos[k], atol=1e-9)
    return plant
