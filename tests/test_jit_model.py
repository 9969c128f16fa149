"""PinocchioRobot: the compiled update (model/_kernels.py) against the NumPy reference path, same inputs."""

import copy
import pickle

import numpy as np
import pinocchio as pin
import pytest

from momentum_wbc.controller import BipedController
from momentum_wbc.exceptions import InputError
from momentum_wbc.model import PinocchioRobot
from momentum_wbc.model.configs import config_for

pytest.importorskip("numba")

ROBOTS = ("bruce", "talos", "g1")
#: Every array the other modules read, plus the lazy Coriolis matrices and the internal M T^-1 dT/dt.
ATTRS = (
    "q", "v", "M", "nle", "gravity", "com", "vcom", "hg", "R_base", "T", "T_inv", "Tdot", "nu", "M_c", "h_c",
    "_MTiTd", "foot_pos", "foot_rot", "foot_jac", "point_pos", "point_jac", "point_jac_c", "point_drift",
    "point_drift_c", "C", "C_c",
)  # fmt: skip
RTOL = 1e-12


def _pair(name):
    return PinocchioRobot(config_for(name), jit=True), PinocchioRobot(config_for(name), jit=False)


@pytest.fixture(scope="module", params=ROBOTS)
def pair(request):
    return _pair(request.param)


def _max_rel_diff(fast, ref, attrs=ATTRS):
    """Largest ``|fast - ref| / max(1, |ref|_max)`` over the attributes; checks shapes and dtypes on the way."""
    worst = 0.0
    for name in attrs:
        x, y = getattr(fast, name), getattr(ref, name)
        assert x.shape == y.shape and x.dtype == y.dtype == np.float64, name
        assert np.isfinite(x).all() and np.isfinite(y).all(), name
        worst = max(worst, float(np.abs(x - y).max()) / max(1.0, float(np.abs(y).max())))
    return worst


def _random_state(robot, rng, scale=1.0):
    # Pinocchio draws from its own global generator, which every earlier test moves: seed it from ``rng`` so that
    # a test sees the same state whatever ran before it in the process
    pin.seed(int(rng.integers(2**31 - 1)))
    q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
    q[3:7] *= 1.0 + 1e-4 * rng.uniform(-1, 1)  # near-unit quaternion: normalized by both paths
    return q, rng.normal(0.0, scale, robot.nv)


def test_fast_path_is_taken(pair, monkeypatch):
    fast, ref = pair
    assert fast._jit is True and ref._jit is False

    def fail(*args):
        raise AssertionError("the NumPy path ran")

    for robot in (fast, ref):
        monkeypatch.setattr(robot, "_update_com_coordinates", fail)
        monkeypatch.setattr(robot, "_point_kinematics", fail)
    fast.update(fast.stand_configuration(), np.zeros(fast.nv))
    with pytest.raises(AssertionError, match="NumPy path"):
        ref.update(ref.stand_configuration(), np.zeros(ref.nv))


def test_random_states_agree(pair):
    fast, ref = pair
    rng = np.random.default_rng(7)
    for scale in (0.0, 0.3, 3.0):
        for _ in range(15):
            q, v = _random_state(fast, rng, scale)
            fast.update(q, v)
            ref.update(q, v)
            assert _max_rel_diff(fast, ref) < RTOL


def test_feet_equal_pinocchio_frame_functions(pair):
    """The kernel's feet (from oMi, J, a) against Pinocchio's frame functions on a separate data."""
    fast, _ = pair
    rng = np.random.default_rng(3)
    data = fast.model.createData()
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for _ in range(10):
        q, v = _random_state(fast, rng)
        fast.update(q, v)
        pin.forwardKinematics(fast.model, data, fast.q, v, np.zeros(fast.nv))
        pin.computeJointJacobians(fast.model, data, fast.q)
        for k, fid in enumerate(fast.foot_frame_ids):
            placement = pin.updateFramePlacement(fast.model, data, fid)
            np.testing.assert_allclose(fast.foot_pos[k], placement.translation, rtol=0, atol=1e-12)
            np.testing.assert_allclose(fast.foot_rot[k], placement.rotation, rtol=0, atol=1e-12)
            jac = pin.getFrameJacobian(fast.model, data, fid, lwa)
            np.testing.assert_allclose(fast.foot_jac[k], jac, rtol=0, atol=1e-12)
            vel = pin.getFrameVelocity(fast.model, data, fid, lwa).vector
            np.testing.assert_allclose(fast.foot_jac[k] @ v, vel, rtol=0, atol=1e-10)


def test_contact_jacobians_agree_for_contact_patterns(pair):
    fast, ref = pair
    rng = np.random.default_rng(11)
    q, v = _random_state(fast, rng)
    fast.update(q, v)
    ref.update(q, v)
    n_p = fast.n_points
    half = fast.point_foot == 0
    for mask in (np.ones(n_p, bool), np.zeros(n_p, bool), half, ~half, rng.random(n_p) < 0.5):
        for com in (True, False):
            jf, df = fast.contact_jacobian(mask, com)
            jr, dr = ref.contact_jacobian(mask, com)
            assert jf.shape == jr.shape and df.shape == dr.shape
            np.testing.assert_allclose(jf, jr, rtol=0, atol=RTOL * max(1.0, np.abs(jr).max(initial=0)))
            np.testing.assert_allclose(df, dr, rtol=0, atol=RTOL * max(1.0, np.abs(dr).max(initial=0)))


def test_lazy_coriolis_follows_updates(pair):
    fast, ref = pair
    rng = np.random.default_rng(5)
    for order in ("C_c first", "C first", "C_c only"):
        q, v = _random_state(fast, rng)
        fast.update(q, v)
        ref.update(q, v)
        names = {"C_c first": ("C_c", "C"), "C first": ("C", "C_c"), "C_c only": ("C_c",)}[order]
        for name in names:
            assert _max_rel_diff(fast, ref, (name,)) < RTOL, (order, name)
        # C_c against its definition at this state
        Ti = fast.T_inv
        expected = Ti.T @ (fast.C - fast.M @ Ti @ fast.Tdot) @ Ti
        np.testing.assert_allclose(fast.C_c, expected, rtol=0, atol=1e-11 * max(1.0, np.abs(expected).max()))


def test_inputs_other_than_float64_vectors(pair):
    fast, ref = pair
    rng = np.random.default_rng(9)
    q, v = _random_state(fast, rng)
    for qq, vv in (
        (list(q), list(v)),
        (q.astype(np.float32), v.astype(np.float32)),
        (np.repeat(q, 2)[::2], np.repeat(v, 2)[::2]),  # non-contiguous
    ):
        fast.update(qq, vv)
        ref.update(qq, vv)
        assert _max_rel_diff(fast, ref) < RTOL
        for a, b in zip(fast.check_state(qq, vv), ref.check_state(qq, vv), strict=True):
            np.testing.assert_array_equal(a, b)
    big = v.copy()
    big[6:8] = 1e308  # finite entries whose sum overflows: the NumPy fast check falls back to the full checks
    with np.errstate(over="ignore"):
        for a, b in zip(fast.check_state(q, big), ref.check_state(q, big), strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("bad", ["q_short", "v_short", "q_nan", "v_inf", "quat"])
def test_bad_input_raises_and_leaves_state(pair, bad):
    fast, ref = pair
    q, v = fast.stand_configuration(), np.zeros(fast.nv)
    fast.update(q, v)
    before = fast.q.copy(), fast.v.copy(), fast.M_c.copy()
    if bad == "q_short":
        q = q[:-1]
    elif bad == "v_short":
        v = v[:-1]
    elif bad == "q_nan":
        q = q.copy()
        q[-1] = np.nan
    elif bad == "v_inf":
        v = v.copy()
        v[2] = np.inf
    else:
        q = q.copy()
        q[3:7] = [0.0, 0.0, 0.0, 2.0]
    messages = []
    for robot in (fast, ref):
        with pytest.raises(InputError) as err:
            robot.update(q, v)
        messages.append(str(err.value))
    assert messages[0] == messages[1]
    for x, y in zip(before, (fast.q, fast.v, fast.M_c), strict=True):
        np.testing.assert_array_equal(x, y)


def test_copies_have_their_own_buffers(pair):
    fast, ref = pair
    rng = np.random.default_rng(13)
    q0, v0 = _random_state(fast, rng)
    fast.update(q0, v0)
    for clone in (copy.deepcopy(fast), pickle.loads(pickle.dumps(fast))):
        assert clone._jit is True
        for name in ("M", "M_c", "point_jac_c", "com", "v"):
            assert np.shares_memory(getattr(clone, name), clone._kwide if name != "com" else clone._knarrow)
            assert not np.shares_memory(getattr(clone, name), getattr(fast, name))
        q, v = _random_state(fast, rng)
        clone.update(q, v)
        ref.update(q, v)
        assert _max_rel_diff(clone, ref) < RTOL
        assert not np.array_equal(clone.M_c, fast.M_c)  # the original kept its state
    ref.update(q0, v0)
    assert _max_rel_diff(fast, ref) < RTOL


def test_walking_replay_agrees():
    """Closed-loop BRUCE standing then walking (jit robot in the loop), the NumPy robot on the same states."""
    from momentum_wbc.sim.plant import MujocoPlant

    fast, ref = _pair("bruce")
    ctl = BipedController(fast)
    plant = MujocoPlant(fast)
    plant.reset(fast.stand_configuration())
    worst = 0.0
    walked = False
    for k in range(700):
        t = plant.time
        if t >= 0.2 and not ctl.gait.walking:
            ctl.start_walking(t)
            walked = True
        q, v = plant.state()
        tau, _, _, _ = ctl.step(t, q, v, plant.contacts(), (0.2, 0.0, 0.1))
        ref.update(q, v)
        if k % 5 == 0:
            worst = max(worst, _max_rel_diff(fast, ref))
        plant.step(tau, 2)
    assert walked and not plant.has_warnings()
    assert worst < RTOL
