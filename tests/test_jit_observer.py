"""The observers' compiled per-tick updates (observer/_kernels.py) against their NumPy reference paths."""

import dataclasses
import math

import numpy as np
import pytest

import momentum_wbc
from momentum_wbc._jit import jit_available
from momentum_wbc.controller import BipedController
from momentum_wbc.exceptions import InputError
from momentum_wbc.observer import (
    CoMWrenchObserver,
    ExternalPoint,
    LegMomentumObserver,
    LegObserverConfig,
    MomentumObserver,
    ObserverConfig,
)

pytestmark = pytest.mark.skipif(not jit_available(), reason="numba not installed or MOMENTUM_WBC_JIT=0")

DT = 0.002
FIELDS = ("F_hat", "f_hat", "f_hat_st", "f_hat_sw", "tau_ext_stance", "tau_ext_swing", "points", "residual")


@pytest.fixture(scope="module")
def bruce():
    return momentum_wbc.load_robot("bruce")


def _close(a, b, name, rtol=1e-11):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, name
    scale = max(1.0, float(np.abs(b).max(initial=0.0)))
    err = float(np.abs(a - b).max(initial=0.0))
    assert err <= rtol * scale, f"{name}: {err:.3g} (scale {scale:.3g})"
    return err / scale


def _same_estimate(a, b) -> float:
    assert np.array_equal(a.in_contact, b.in_contact)
    assert a.in_contact.dtype == b.in_contact.dtype == np.bool_
    worst = 0.0
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype == np.float64, name
        worst = max(worst, _close(x, y, name))
    return worst


def _pair(robot, config=None):
    fast = LegMomentumObserver(robot, DT, config, jit=True)
    ref = LegMomentumObserver(robot, DT, config, jit=False)
    assert fast._jit is True and fast.observer._jit is True
    assert ref._jit is False and ref.observer._jit is False
    return fast, ref


def _random_state(robot, rng, scale=1.0):
    q = robot.stand_configuration()
    q[:3] += rng.normal(0.0, 0.05, 3)
    quat = q[3:7] + rng.normal(0.0, 0.1 * scale, 4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] += rng.normal(0.0, 0.2 * scale, robot.nj)
    v = rng.normal(0.0, 1.5 * scale, robot.nv)
    return q, v


def _random_contact(robot, rng):
    kind = rng.integers(3)
    if kind == 0:
        return rng.random(2) < 0.5  # per foot
    if kind == 1:
        return rng.random(robot.n_points) < 0.5  # per point
    return [bool(x) for x in rng.random(2) < 0.5]  # a list


# ---------------------------------------------------------------------------------------------- MomentumObserver
@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("quadrature", ["trapezoidal", "left", "right"])
def test_momentum_observer_step_equals_numpy(order, quadrature):
    rng = np.random.default_rng(order)
    cfg = ObserverConfig(order=order, bandwidth=80.0, quadrature=quadrature)
    fast = MomentumObserver.from_config(cfg, DT, 7, jit=True)
    ref = MomentumObserver.from_config(cfg, DT, 7, jit=False)
    assert fast._jit is True and ref._jit is False
    k = rng.normal(size=7)
    for n in range(300):
        if n == 150:  # restart in the middle, with a start momentum and estimate
            args = {"momentum": k, "known_force": rng.normal(size=7), "estimate": rng.normal(size=7)}
            fast.reset(**args)
            ref.reset(**args)
        k = k + rng.normal(0.0, 0.05, 7)
        w = rng.normal(0.0, 3.0, 7)
        _close(fast.update(k, w), ref.update(k, w), "F_hat")
        _close(fast.state, ref.state, "state")
        _close(fast.raw_disturbance, ref.raw_disturbance, "raw")
    _close(fast.estimate, ref.estimate, "estimate")


def test_momentum_observer_per_coordinate_gains_and_lists():
    gains = [[10.0, 20.0, 30.0], [40.0, 80.0, 80.0], [90.0, 100.0, 200.0]]  # order 3 per coordinate
    fast = MomentumObserver(gains, DT, 3, jit=True)
    ref = MomentumObserver(gains, DT, 3, jit=False)
    fast.reset(known_force=[1.0, 2.0, 3.0])
    ref.reset(known_force=[1.0, 2.0, 3.0])
    rng = np.random.default_rng(5)
    for _ in range(200):
        k = rng.normal(size=3).tolist()
        w = rng.normal(size=3).tolist()
        _close(fast.update(k, w), ref.update(k, w), "F_hat")
    _close(fast.state, ref.state, "state")
    for c in range(3):
        for a, b in zip(fast.discrete_matrices(c), ref.discrete_matrices(c), strict=True):
            np.testing.assert_array_equal(a, b)


def test_momentum_observer_errors_and_state_after_copy():
    import copy

    fast = MomentumObserver.from_bandwidth(50.0, 3, DT, 4, jit=True)
    with pytest.raises(InputError, match="momentum"):
        fast.update(np.zeros(3), np.zeros(4))
    with pytest.raises(InputError, match="known_force"):
        fast.update(np.zeros(4), [0.0, math.nan, 0.0, 0.0])
    fast.update(np.ones(4), np.zeros(4))
    fast.update(2 * np.ones(4), np.zeros(4))
    twin = copy.deepcopy(fast)
    a = fast.update(3 * np.ones(4), np.ones(4))
    b = twin.update(3 * np.ones(4), np.ones(4))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(fast.state, twin.state)
    assert twin._x.base is twin._buf  # the copy's state arrays are views of its own buffer


# ---------------------------------------------------------------------------------------------- leg observer
LEG_CASES = {
    "exact": LegObserverConfig(formulation="exact"),
    "paper": LegObserverConfig(formulation="paper"),
    "exact-offsets": LegObserverConfig(
        formulation="exact", points=(ExternalPoint("right", (0.02, 0.0, -0.02)), ExternalPoint("left"))
    ),
    "base-point": LegObserverConfig(
        formulation="exact", points=(*LegObserverConfig().points, ExternalPoint("base", (0.0, 0.0, 0.1)))
    ),
    "no-damping-left": LegObserverConfig(
        formulation="exact", use_joint_damping=False, observer=ObserverConfig(quadrature="left"), pinv_damping=1e-2
    ),
}


@pytest.mark.parametrize("case", sorted(LEG_CASES))
@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_leg_observer_equals_numpy_on_random_states(bruce, case, order):
    robot = bruce
    cfg = dataclasses.replace(LEG_CASES[case], observer=dataclasses.replace(LEG_CASES[case].observer, order=order))
    fast, ref = _pair(robot, cfg)
    rng = np.random.default_rng(order * 31 + len(case))
    q, v = _random_state(robot, rng)
    for n in range(60):
        if n % 15 == 0:  # jumps between unrelated states, in between small moves
            q, v = _random_state(robot, rng)
        else:
            v = v + rng.normal(0.0, 0.2, robot.nv)
        robot.update(q, v)
        tau = rng.normal(0.0, 5.0, robot.nj)
        f = rng.normal(0.0, 20.0, (robot.n_points, 3))
        if n % 3 == 0:
            f = f.reshape(-1)  # flat ground forces
        contact = _random_contact(robot, rng)
        if n == 30:
            fast.reset()
            ref.reset()
        _same_estimate(fast.update(tau, f, contact), ref.update(tau, f, contact))
    _close(fast.observer.state, ref.observer.state, "state")


def test_leg_observer_exact_without_dTdt_and_without_foot_jacobian(bruce):
    """Models lacking ``Tdot`` take the C_c formulation in the kernel; without ``foot_jac``, affine weights."""

    class Hide:
        def __init__(self, robot, *names):
            self._robot, self._names = robot, names

        def __getattr__(self, name):
            if name in self._names:
                raise AttributeError(name)
            return getattr(self._robot, name)

    pts = (ExternalPoint("right", (0.02, 0.0, -0.024)), ExternalPoint("left", (-0.01, 0.0, -0.024)))
    rng = np.random.default_rng(3)
    for view, cfg in (
        (Hide(bruce, "Tdot"), LegObserverConfig(formulation="exact")),
        (Hide(bruce, "foot_jac"), LegObserverConfig(formulation="exact", points=pts)),
    ):
        fast, ref = _pair(view, cfg)
        assert fast._centroids_only
        for _ in range(20):
            bruce.update(*_random_state(bruce, rng))
            tau, f = rng.normal(size=bruce.nj), rng.normal(size=(bruce.n_points, 3))
            _same_estimate(fast.update(tau, f, (True, False)), ref.update(tau, f, (True, False)))


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_leg_observer_equals_numpy_on_other_robots(name, request):
    robot = request.getfixturevalue(name)
    fast, ref = _pair(robot, LegObserverConfig(formulation="exact"))
    rng = np.random.default_rng(11)
    for _ in range(25):
        robot.update(*_random_state(robot, rng, 0.3))
        tau, f = rng.normal(size=robot.nj), rng.normal(0.0, 50.0, (robot.n_points, 3))
        contact = _random_contact(robot, rng)
        _same_estimate(fast.update(tau, f, contact), ref.update(tau, f, contact))


def test_leg_observer_not_positive_definite_falls_back_like_numpy(bruce):
    """A matrix of eq 17 that is not positive definite: both paths take the least-squares fallback."""
    fast, ref = _pair(bruce, LegObserverConfig(formulation="exact"))
    fast._lbuf[0] = -1e3  # lambda^2 < 0 makes J J^T + lambda^2 I negative definite
    fast._lambda2_eye = ref._lambda2_eye = -1e3 * np.eye(ref._lambda2_eye.shape[0])  # (the NumPy fallback's)
    rng = np.random.default_rng(2)
    for _ in range(5):
        bruce.update(*_random_state(bruce, rng))
        tau, f = rng.normal(size=bruce.nj), rng.normal(size=(bruce.n_points, 3))
        _same_estimate(fast.update(tau, f, (False, True)), ref.update(tau, f, (False, True)))


def test_leg_observer_errors_match_numpy_and_leave_the_state(bruce):
    fast, ref = _pair(bruce, LegObserverConfig(formulation="exact"))
    rng = np.random.default_rng(8)
    bruce.update(*_random_state(bruce, rng))
    tau, f, c = np.ones(bruce.nj), np.ones((bruce.n_points, 3)), np.array([True, False])
    fast.update(tau, f, c)
    ref.update(tau, f, c)
    bad_f = f.copy()
    bad_f[1, 2] = math.inf
    bad_tau = tau.copy()
    bad_tau[3] = math.nan
    cases = [
        (tau, f, np.ones(3, dtype=bool)),
        (tau[:-1], f, c),
        (bad_tau, f, c),
        (bad_tau, f[:2], c),
        (tau, f[:2], c),
        (tau, bad_f, c),
        (list(bad_tau), f, c),
    ]
    for args in cases:
        with pytest.raises(InputError) as err_fast:
            fast.update(*args)
        with pytest.raises(InputError) as err_ref:
            ref.update(*args)
        assert str(err_fast.value) == str(err_ref.value)
    # a non-finite robot state (the known force is not finite): the observer's message
    saved = bruce.nu.copy()
    bruce.update(*_random_state(bruce, rng))
    bruce.nu[8] = math.nan
    with pytest.raises(InputError, match="known_force|momentum") as err_fast:
        fast.update(tau, f, c)
    with pytest.raises(InputError) as err_ref:
        ref.update(tau, f, c)
    assert str(err_fast.value) == str(err_ref.value)
    bruce.nu[:] = saved
    # nothing changed by the failed updates: the paths still agree
    bruce.update(*_random_state(bruce, rng))
    _same_estimate(fast.update(tau.tolist(), f.tolist(), [1, 0]), ref.update(tau.tolist(), f.tolist(), [1, 0]))


# ---------------------------------------------------------------------------------------------- CoM wrench
@pytest.mark.parametrize("order", [1, 3, 5])
def test_com_wrench_observer_equals_numpy(bruce, order):
    cfg = ObserverConfig(order=order, bandwidth=20.0)
    fast = CoMWrenchObserver.for_robot(bruce, DT, cfg, jit=True)
    ref = CoMWrenchObserver.for_robot(bruce, DT, cfg, jit=False)
    assert fast._jit is True and fast.observer._jit is True and ref._jit is False
    rng = np.random.default_rng(order)
    for n in range(100):
        if n == 50:
            hg = rng.normal(size=6)
            fast.reset(hg)
            ref.reset(hg)
        bruce.update(*_random_state(bruce, rng))
        f = rng.normal(0.0, 30.0, (bruce.n_points, 3))
        if n % 2:
            a, b = fast.update_from_model(bruce, f), ref.update_from_model(bruce, f)
        else:  # flat forces, lists
            args = (bruce.hg.tolist(), bruce.com, bruce.point_pos.tolist(), f.reshape(-1))
            a, b = fast.update(*args), ref.update(*args)
        _close(a, b, "w_hat")
    _close(fast.observer.state, ref.observer.state, "state")
    bad = bruce.point_pos.copy()
    bad[0, 0] = math.nan
    for args in (
        (bruce.hg, bruce.com, bad, f),
        (bruce.hg, [0.0, math.inf, 0.0], bruce.point_pos, f),
        (np.full(6, math.nan), bruce.com, bruce.point_pos, f),
        (bruce.hg, bruce.com, bruce.point_pos, f[:2]),
    ):
        with pytest.raises(InputError) as err_fast:
            fast.update(*args)
        with pytest.raises(InputError) as err_ref:
            ref.update(*args)
        assert str(err_fast.value) == str(err_ref.value)
    _close(fast.update_from_model(bruce, f), ref.update_from_model(bruce, f), "w_hat after errors")


# ---------------------------------------------------------------------------------------------- closed loop
@pytest.mark.parametrize("mode", ["proposed", "com"])
def test_compiled_observer_equals_numpy_in_closed_loop(mode):
    """Walking with a push on the swing foot: every tick, the reference observer gets the same inputs."""
    pytest.importorskip("mujoco")
    from closed_loop import walk_with_swing_push

    robot = momentum_wbc.load_robot("bruce")
    ctl = BipedController(robot, mode=mode)
    cfg = ctl.config
    worst = {"n": 0, "err": 0.0, "swing": 0}
    if mode == "proposed":
        fast = ctl.leg_observer
        leg_cfg = dataclasses.replace(cfg.leg_observer, observer=cfg.observer)
        ref = LegMomentumObserver(robot, cfg.dt, leg_cfg, jit=False)
        assert fast._jit is True and ref._jit is False and fast._exact_fast
        orig = fast.update

        def update(tau, f, contact):
            a = orig(tau, f, contact)
            b = ref.update(tau, f, contact)
            worst["err"] = max(worst["err"], _same_estimate(a, b))
            worst["swing"] += int(not a.in_contact.all())
            worst["n"] += 1
            return a

        fast.update = update
    else:
        fast = ctl.com_observer
        ref = CoMWrenchObserver.for_robot(robot, cfg.dt, cfg.com_observer, jit=False)
        assert fast._jit is True and ref._jit is False
        orig = fast.update_from_model

        def update(robot_, f):
            a = orig(robot_, f)
            worst["err"] = max(worst["err"], _close(a, ref.update_from_model(robot_, f), "w_hat"))
            worst["n"] += 1
            return a

        fast.update_from_model = update
    walk_with_swing_push(ctl, 1000, push_until=1.5)
    assert worst["n"] >= 990
    if mode == "proposed":
        assert worst["swing"] > 200  # single-support ticks were compared
    assert worst["err"] < 1e-11
