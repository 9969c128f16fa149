"""The WBC's compiled QP build (wbc/_kernels.py) against its NumPy reference path, on the same inputs."""

import dataclasses

import numpy as np
import pytest

import momentum_wbc
from momentum_wbc._jit import jit_available
from momentum_wbc.controller import BipedController
from momentum_wbc.wbc import WBCConfig, WeightedWBC

pytestmark = pytest.mark.skipif(not jit_available(), reason="numba not installed or MOMENTUM_WBC_JIT=0")


def _qp_arrays(wbc):
    qp = wbc.qp
    return {"P": qp.P, "q": qp.q, "A": qp.A, "b": qp.b, "lb": qp.lb, "ub": qp.ub}


def _close(a, b, name, rtol=1e-11):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, name
    fin = np.isfinite(b)
    assert np.array_equal(np.isfinite(a), fin), name
    scale = max(1.0, float(np.abs(b[fin]).max(initial=0.0)))
    err = float(np.abs(a[fin] - b[fin]).max(initial=0.0))
    assert err <= rtol * scale, f"{name}: {err:.3g} (scale {scale:.3g})"
    assert np.array_equal(a[~fin], b[~fin]), name
    return err / scale


def _mirror(ctl, ref, push=None):
    """Replace ctl.wbc.solve by one that also solves the reference WBC and compares everything."""
    fast = ctl.wbc
    assert fast._jit is True and ref._jit is False
    orig = fast.solve
    worst = {"qp": 0.0, "tau": 0.0, "n": 0, "swing": 0, "comp": 0}

    def solve(*args, **kwargs):
        a = orig(*args, **kwargs)
        arrays_a = {k: v.copy() for k, v in _qp_arrays(fast).items()}
        b = ref.solve(*args, **kwargs)
        for k, v in _qp_arrays(ref).items():
            worst["qp"] = max(worst["qp"], _close(arrays_a[k], v, k))
        # The QP data agree to rounding; the solutions to rounding times the conditioning of the acceleration
        # block eliminated by the condensed form (up to about 1e8): 1e-6 relative.
        worst["tau"] = max(worst["tau"], _close(a.tau_ff, b.tau_ff, "tau_ff", 1e-6))
        _close(a.w_des, b.w_des, "w_des")
        _close(a.swing_acc_des, b.swing_acc_des, "swing_acc_des")
        assert a.swing_compensation.shape == b.swing_compensation.shape
        if b.swing_compensation.size:
            worst["comp"] += 1
            _close(a.swing_compensation, b.swing_compensation, "swing_compensation")
        worst["n"] += 1
        worst["swing"] += int(np.abs(b.swing_acc_des).max() > 0)
        return a

    fast.solve = solve
    return worst


@pytest.mark.parametrize("mode", ["proposed", "com", "standard"])
def test_compiled_build_equals_numpy_in_closed_loop(mode):
    pytest.importorskip("mujoco")
    from closed_loop import walk_with_swing_push

    robot = momentum_wbc.load_robot("bruce")
    ctl = BipedController(robot, mode=mode)
    ref = WeightedWBC(robot, ctl.config.wbc, jit=False)
    worst = _mirror(ctl, ref)
    walk_with_swing_push(ctl, 1400, push_until=2.0)
    assert worst["n"] == 1400
    assert worst["swing"] > 200, worst  # swing phases were exercised
    if mode == "proposed":
        assert worst["comp"] > 200, worst  # and the swing compensation of eq 33
    assert worst["qp"] < 1e-11


@pytest.mark.parametrize("robot_name", ["talos", "g1"])
def test_compiled_build_equals_numpy_on_random_states(robot_name):
    robot = momentum_wbc.load_robot(robot_name)
    rng = np.random.default_rng(3)
    cfgs = [WBCConfig(), dataclasses.replace(WBCConfig(), angular_task="paper", decoupled_dynamics=True),
            dataclasses.replace(WBCConfig(), kp_com=300.0, w_orientation=0.0, stance_estimate_in_dynamics=True,
                                swing_compensation="both"),
            dataclasses.replace(WBCConfig(), kd_stance=20.0),
            dataclasses.replace(WBCConfig(), w_orientation=np.array((10.0, 10.0, 1.0)))]  # fmt: skip
    q0 = robot.stand_configuration()
    for cfg in cfgs:
        fast, ref = WeightedWBC(robot, cfg, jit=True), WeightedWBC(robot, cfg, jit=False)
        for _ in range(10):
            q = q0.copy()
            q[7:] += rng.normal(0, 0.05, robot.nj)
            v = rng.normal(0, 0.3, robot.nv)
            robot.update(q, v)
            stance = rng.random(robot.n_points) < 0.5
            stance[robot.foot_point_index[0]] = True  # right foot down, left in the air or partly down
            com_ref = momentum_wbc.wbc.CoMReference(pos=robot.com + rng.normal(0, 0.01, 3),
                                                    vel=rng.normal(0, 0.1, 3), acc=rng.normal(0, 0.5, 3))  # fmt: skip
            swing_ref = tuple(robot.point_pos + rng.normal(0, 0.02, (robot.n_points, 3)) for _ in range(3))
            t_st, t_sw = rng.normal(0, 2, robot.nv), rng.normal(0, 2, robot.nv)
            a = fast.solve(stance, com_ref, swing_ref, t_st, t_sw)
            pa = {k: v.copy() for k, v in _qp_arrays(fast).items()}
            b = ref.solve(stance, com_ref, swing_ref, t_st, t_sw)
            for k, v in _qp_arrays(ref).items():
                _close(pa[k], v, k)
            _close(a.tau_ff, b.tau_ff, "tau_ff", 1e-6)
            _close(a.swing_compensation, b.swing_compensation, "compensation")


def test_jit_false_keeps_the_numpy_path():
    robot = momentum_wbc.load_robot("bruce")
    assert WeightedWBC(robot, jit=False)._jit is False
    assert WeightedWBC(robot)._jit is True


@pytest.mark.parametrize("robot_name", ["bruce", "talos"])
def test_condensed_qp_has_the_full_qps_optimum(robot_name):
    """The condensed QP (forces only) and eq 39 as written give the same solution, on both code paths."""
    robot = momentum_wbc.load_robot(robot_name)
    rng = np.random.default_rng(7)
    full_cfg = dataclasses.replace(WBCConfig(), qp_form="full")
    wbcs = {
        "full": WeightedWBC(robot, full_cfg, jit=False),
        "cond_jit": WeightedWBC(robot, WBCConfig(), jit=True),
        "cond_np": WeightedWBC(robot, WBCConfig(), jit=False),
    }
    q0 = robot.stand_configuration()
    n_active = 0
    for trial in range(30):
        q = q0.copy()
        q[7:] += rng.normal(0, 0.05, robot.nj)
        v = rng.normal(0, 0.3, robot.nv)
        robot.update(q, v)
        stance = np.ones(robot.n_points, bool)
        if trial % 3:
            stance[robot.foot_point_index[trial % 2]] = False
        com_ref = momentum_wbc.wbc.CoMReference(pos=robot.com + rng.normal(0, 0.03, 3), vel=rng.normal(0, 0.3, 3))
        swing_ref = tuple(robot.point_pos + rng.normal(0, 0.02, (robot.n_points, 3)) for _ in range(3))
        t_sw = rng.normal(0, 3, robot.nv)
        sols = {k: w.solve(stance, com_ref, swing_ref, None, t_sw) for k, w in wbcs.items()}
        assert all(s.found for s in sols.values())
        ref = sols["full"]
        for k in ("cond_jit", "cond_np"):
            _close(sols[k].forces, ref.forces, f"{k} forces", 1e-6)
            _close(sols[k].nu_dot, ref.nu_dot, f"{k} nu_dot", 1e-6)
            _close(sols[k].tau_ff, ref.tau_ff, f"{k} tau_ff", 1e-6)
        _close(sols["cond_jit"].forces, sols["cond_np"].forces, "jit vs numpy", 1e-9)
        # The recovered accelerations satisfy the dynamics rows of the full problem (eq 37).
        zeta = np.concatenate([sols["cond_jit"].nu_dot, sols["cond_jit"].forces.ravel()])
        full = wbcs["full"].qp
        assert full.max_violation(zeta) < 1e-7
        n_active += int((np.abs(full.G @ zeta - full.h) < 1e-9).any())
    assert n_active > 0  # some friction-pyramid rows were active: the inequalities were exercised


def test_log3_kernel_matches_pinocchio():
    import pinocchio as pin

    from momentum_wbc.wbc import _kernels

    rng = np.random.default_rng(11)
    out = np.empty(3)
    angles = np.concatenate([[0.0, 1e-12, 1e-7, 1e-5, 2e-5], rng.uniform(0, np.pi - 2e-3, 200)])
    for ang in angles:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        Rd = pin.exp3(ang * axis)
        assert _kernels.log3_relative(Rd, np.eye(3), out)
        np.testing.assert_allclose(out, ang * axis, rtol=0, atol=1e-13)  # pinocchio.log3: up to 2e-12 off here
        np.testing.assert_allclose(out, pin.log3(Rd), rtol=0, atol=1e-11)
        Ra = pin.exp3(rng.normal(size=3))
        assert _kernels.log3_relative(Rd @ Ra, Ra, out)  # the relative rotation (Rd Ra) Ra^T
        np.testing.assert_allclose(out, ang * axis, rtol=0, atol=1e-13)
    assert not _kernels.log3_relative(pin.exp3(np.array([0, 0, np.pi - 1e-4])), np.eye(3), out)


def test_orientation_error_near_pi_takes_the_reference_path():
    import pinocchio as pin

    robot = momentum_wbc.load_robot("bruce")
    robot.update(robot.stand_configuration(), np.zeros(robot.nv))
    fast, ref = WeightedWBC(robot, jit=True), WeightedWBC(robot, jit=False)
    com_ref = momentum_wbc.wbc.CoMReference(pos=robot.com.copy(), rot=pin.exp3(np.array([0, 0, np.pi - 1e-4])))
    a = fast.solve(np.ones(robot.n_points, bool), com_ref)
    b = ref.solve(np.ones(robot.n_points, bool), com_ref)
    _close(a.w_des, b.w_des, "w_des")
    _close(a.tau_ff, b.tau_ff, "tau_ff", 1e-6)
