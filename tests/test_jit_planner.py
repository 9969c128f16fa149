"""The planner's compiled kernels (planner/_kernels.py) against the NumPy / Python-float reference paths.

Step planner (eq 23): QP data, plans and fallbacks for N_s = 1..5, both stance sides, commands that shorten the
step or clip the drift and yaw, pushed DCMs, re-plans through a step. Swing (eq 24): random start states,
moving targets and touchdown times, cut-offs, evaluation before, during and after the swing. Closed loop: a
pushed BRUCE walk with every planner and swing call mirrored on the reference path.
"""

import dataclasses
import math

import numpy as np
import pytest

from momentum_wbc._jit import jit_available
from momentum_wbc.exceptions import InputError
from momentum_wbc.planner import DCMStepPlanner, PlannerConfig, SwingConfig, SwingTrajectory
from momentum_wbc.qp import QPResult

pytestmark = pytest.mark.skipif(not jit_available(), reason="numba not installed or MOMENTUM_WBC_JIT=0")

RTOL = 1e-12


def _close(a, b, name, rtol=RTOL):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, name
    assert np.isfinite(a).all() and np.isfinite(b).all(), name
    scale = max(1.0, float(np.abs(b).max(initial=0.0)))
    err = float(np.abs(a - b).max(initial=0.0))
    assert err <= rtol * scale, f"{name}: {err:.3g} (scale {scale:.3g})"
    return err


def _same_plan(a, b, rtol=RTOL):
    """All StepPlan fields equal (floats to ``rtol``); returns the largest difference."""
    err = 0.0
    for f in ("footholds", "offsets", "yaws", "dcm_end"):
        err = max(err, _close(getattr(a, f), getattr(b, f), f, rtol))
    for f in ("T", "eta", "time_remaining"):
        assert type(getattr(a, f)) is float, f
        err = max(err, _close(getattr(a, f), getattr(b, f), f, rtol))
    assert a.sides == b.sides
    assert (a.found, a.status, a.iterations) == (b.found, b.status, b.iterations)
    assert type(a.nominal) is type(b.nominal)
    for f in ("duration", "length", "width", "drift", "yaw_step", "omega", "sigma"):
        _close(getattr(a.nominal, f), getattr(b.nominal, f), f, 1e-15)
    return err


def _qp_data(planner):
    qp = planner.qp
    return [qp.P.copy(), qp.q.copy(), qp.A.copy(), qp.b.copy(), qp.G.copy(), qp.h.copy()]


def _pair_planners(cfg):
    fast, ref = DCMStepPlanner(cfg, jit=True), DCMStepPlanner(cfg, jit=False)
    assert fast._jit is True and ref._jit is False
    return fast, ref


def _random_command(rng):
    kind = rng.integers(5)
    if kind == 0:
        return (0.0, 0.0, 0.0)
    if kind == 1:  # fast enough to shorten the step (v_x T_nom > step_x_max), forwards or backwards
        return (float(rng.choice([-1.0, 1.0]) * rng.uniform(0.9, 1.5)), 0.0, 0.0)
    if kind == 2:  # lateral drift beyond its clip, yaw beyond max_yaw_step
        return (float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.6, 0.6)), float(rng.uniform(-2.0, 2.0)))
    return tuple(float(v) for v in rng.normal(0.0, [0.2, 0.1, 0.4]))


@pytest.mark.parametrize(("travel", "slope"), [(math.inf, 0.0), (0.2, 0.0), (0.24, 0.8)])
@pytest.mark.parametrize("horizon", [1, 2, 3, 4, 5])
def test_plans_and_qp_data_equal_numpy(horizon, travel, slope):
    """QP data and plan glue to 1e-12; the end-to-end plans (each path solving its own QP) to DAQP's precision.

    ``fed`` (compiled) receives the reference's QP solution instead of solving: its plans test the glue alone.
    ``fast`` solves its own QP: DAQP amplifies the ulp-level differences of the data (scalar loops here, BLAS
    products in ``_build``) to up to ~1e-8 on the rare vertex solutions of pushed, yawing, long-horizon
    problems, where the reference itself is that far from quadprog/proxqp: those are compared to 1e-7.
    """
    rng = np.random.default_rng(horizon)
    # travel 0.2: two more rows for N_s >= 2; slope 0.8: two more rows per step (the controller's bounds)
    cfg = PlannerConfig(horizon=horizon, next_swing_travel=travel, step_y_slope=slope,
                        step_y_max=0.24 if slope else 0.20)  # fmt: skip
    fast, ref = _pair_planners(cfg)
    fed = DCMStepPlanner(cfg, jit=True)
    fed.qp.solve = lambda: dataclasses.replace(ref.qp.last_result, x=ref.qp.last_result.x.copy())
    n_plans, n_found, n_tight = 0, 0, 0
    for _ in range(12):  # steps: new side / command / stance foot, then a re-plan at every tick of the step
        side = str(rng.choice(["right", "left"]))
        cmd = _random_command(rng)
        p0 = rng.normal(0.0, 0.3, 2)
        yaw = float(rng.uniform(-math.pi, math.pi))
        push = rng.normal(0.0, rng.choice([0.01, 0.05, 0.3]), 2)  # up to far outside the capture region
        xi = p0 + np.array([0.0, 0.05 if side == "right" else -0.05]) + push
        for t0 in np.arange(0.0, 0.34, 0.02):
            xi = xi + rng.normal(0.0, 0.003, 2)
            args = (xi, p0, yaw, side, float(t0), cmd)
            b = ref.plan(*args)
            _same_plan(fed.plan(*args), b)
            for m_a, m_b, name in zip(_qp_data(fed), _qp_data(ref), "PqAbGh", strict=True):
                _close(m_a, m_b, name, 1e-15)
            _close(fed._nominal_x, ref._nominal_x, "x_nom", 1e-15)
            _close(fed._rel_yaws, ref._rel_yaws, "rel_yaws", 1e-15)
            a = fast.plan(*args)
            if a.found and b.found:
                _same_plan(a, b, rtol=1e-7)
                n_tight += _same_plan(a, b, rtol=1.0) <= 1e-12
            n_plans += 1
            n_found += b.found
    assert n_found > 0.8 * n_plans, (n_found, n_plans)
    assert n_tight > 0.7 * n_found, (n_tight, n_found)  # 100 % for N_s <= 2, 77-83 % for N_s = 3..5


def test_fallback_plans_equal_numpy(monkeypatch):
    fast, ref = _pair_planners(PlannerConfig())
    args = (np.array([0.02, -0.03]), np.array([0.0, -0.07]), 0.1, "right", 0.05, (0.2, 0.05, 0.3))
    _same_plan(fast.plan(*args), ref.plan(*args))
    for planner in (fast, ref):  # the same step: the previous solution is reused
        prev = planner.qp.x_prev
        monkeypatch.setattr(
            planner.qp, "solve", lambda prev=prev: QPResult(prev, False, "infeasible", "daqp", 0.0, 3, True)
        )
    _same_plan(fast.plan(*args), ref.plan(*args))
    # another frame (stance foot moved): the nominal gait, eta clipped to the timing bounds (t0 past T_max)
    later = (args[0], np.array([0.01, -0.07]), args[2], "right", 0.45, args[5])
    a, b = fast.plan(*later), ref.plan(*later)
    _same_plan(a, b)
    assert not a.found and a.eta == pytest.approx(math.exp(fast.omega * 0.45))
    for planner in (fast, ref):
        monkeypatch.setattr(planner.qp, "solve", lambda: QPResult(None, False, "infeasible", "daqp", 0.0, None, True))
    other = (args[0], args[1], args[2], "left", 0.1, args[5])
    _same_plan(fast.plan(*other), ref.plan(*other))


def test_command_entries_and_input_errors():
    fast, ref = _pair_planners(PlannerConfig())
    xi, p0 = np.array([0.01, -0.02]), np.array([0.0, -0.07])
    np_cmd = (np.float64(0.1), np.float64(0.0), 0.2)
    for cmd in (np_cmd, np.array([0.1, 0.0, 0.2]), [0.1, 0, 0.2], (0.1, 0.0, 0.2)):
        a, b = fast.plan(xi, p0, 0.0, "right", 0.02, cmd), ref.plan(xi, p0, 0.0, "right", 0.02, cmd)
        _same_plan(a, b)
        assert fast._key == ref._key == ("right", (0.1, 0.0, 0.2))
        assert all(type(c) is float for c in fast._key[1])
    bad = [
        dict(command=(np.float64("nan"), 0.0, 0.0)),
        dict(command=(float("inf"), 0.0, 0.0)),
        dict(command=(0.1, 0.0)),
        dict(command="abc"),
        dict(stance_side="middle"),
        dict(t0=-0.01),
        dict(t0=float("nan")),
        dict(xi=[0.0, float("nan")]),
        dict(stance_pos=np.zeros(3)),
        dict(stance_yaw=None),
    ]
    base = dict(xi=xi, stance_pos=p0, stance_yaw=0.0, stance_side="right", t0=0.02, command=(0.1, 0.0, 0.2))
    for change in bad:
        kwargs = {**base, **change}
        msgs = []
        for planner in (fast, ref):
            with pytest.raises(InputError) as err:
                planner.plan(**kwargs)
            msgs.append(str(err.value))
        assert msgs[0] == msgs[1], change
    # the planners still work, and agree, after the errors
    _same_plan(fast.plan(**base), ref.plan(**base))


def test_default_follows_jit_available_and_jit_false_keeps_numpy():
    assert DCMStepPlanner()._jit is True
    assert DCMStepPlanner(jit=False)._jit is False
    assert SwingTrajectory()._jit is True
    assert SwingTrajectory(jit=False)._jit is False


# --- swing trajectory -------------------------------------------------------------------------------------
def _same_swing(a, b, t):
    ea, eb = a._eval(t), b._eval(t)
    err = _close(np.array(ea), np.array(eb), "swing state")
    for x, y in zip(a.evaluate(t), b.evaluate(t), strict=True):
        _close(x, y, "evaluate")
    assert a.t_touchdown == b.t_touchdown and a.t_liftoff == b.t_liftoff and a.z_liftoff == b.z_liftoff
    np.testing.assert_array_equal(a.target, b.target)
    assert a.t_apex == b.t_apex
    return err


@pytest.mark.parametrize("seed", range(6))
def test_swing_equals_python_floats(seed):
    rng = np.random.default_rng(seed)
    cfg = SwingConfig(
        apex_height=float(rng.uniform(0.02, 0.08)),
        apex_fraction=float(rng.uniform(0.3, 0.7)),
        touchdown_velocity=tuple(float(v) for v in rng.normal(0.0, 0.05, 3)),
        replan_cutoff=float(rng.choice([0.0, 0.05])),
    )
    fast, ref = SwingTrajectory(cfg, jit=True), SwingTrajectory(cfg, jit=False)
    assert fast._jit is True and ref._jit is False
    for s in (fast, ref):
        assert not s.started
        with pytest.raises(InputError):
            s.evaluate(0.0)
        with pytest.raises(InputError):
            s.replan(0.0, np.zeros(3), 0.3)
    worst, n_true, n_false, n_descent = 0.0, 0, 0, 0
    t = 0.0
    for _ in range(8):  # steps
        pos = rng.normal(0.0, 0.2, 3)
        vel, acc = rng.normal(0.0, 0.3, 3), rng.normal(0.0, 2.0, 3)
        t_td = t + float(rng.uniform(0.15, 0.35))
        target = pos + rng.normal(0.0, 0.1, 3)
        for s in (fast, ref):
            s.start(t, pos, target, t_td, velocity=vel, acceleration=acc)
        worst = max(worst, _same_swing(fast, ref, t))
        t_end = t_td + 0.05
        while t < t_end:
            t += 0.002
            target = target + rng.normal(0.0, 0.003, 3)  # a moving target (planner re-plans, pushes)
            t_new = t_td + float(rng.normal(0.0, 0.004))
            ra = fast._replan(t, target.copy(), t_new)
            rb = ref._replan(t, target.copy(), t_new)
            assert ra == rb
            n_true += ra
            n_false += not ra
            if ra:
                t_td = t_new
                n_descent += ref._z_up is None
            for tt in (t, t - 0.05, t + 0.1):  # also before the segments' start and after touchdown
                worst = max(worst, _same_swing(fast, ref, tt))
        # the public re-plan, with a given start state, and its checks
        state = (pos, vel, acc)
        assert fast.replan(t - 0.2, target, t + 0.2, state=state) == ref.replan(t - 0.2, target, t + 0.2, state=state)
        worst = max(worst, _same_swing(fast, ref, t))
        assert fast.replan(t, target, t + 0.2) == ref.replan(t, target, t + 0.2)
        worst = max(worst, _same_swing(fast, ref, t + 0.01))
        for s in (fast, ref):
            with pytest.raises(InputError):
                s.replan(t, [0.0, float("nan"), 0.0], t + 0.2)
    assert n_true > 500 and n_false > 50 and n_descent > 50, (n_true, n_false, n_descent)
    assert worst < 1e-11


# --- closed loop ----------------------------------------------------------------------------------------
def test_closed_loop_walk_with_pushes_equals_numpy():
    import momentum_wbc
    from momentum_wbc.controller import BipedController

    pytest.importorskip("mujoco")
    from closed_loop import walk_with_swing_push

    robot = momentum_wbc.load_robot("bruce")
    ctl = BipedController(robot)
    assert ctl.planner._jit is True and ctl.swing._jit is True
    ref_planner = DCMStepPlanner(ctl.config.planner, jit=False)
    ref_swing = SwingTrajectory(ctl.config.swing, jit=False)
    worst = {"plan": 0.0, "swing": 0.0, "n_plan": 0, "n_replan": 0, "sides": set()}
    plan, swing = ctl.planner._plan_checked, ctl.swing  # the controller's call (plan() minus its input checks)

    def mirrored_plan(*args):
        a, b = plan(*args), ref_planner._plan_checked(*args)
        worst["plan"] = max(worst["plan"], _same_plan(a, b))
        worst["n_plan"] += 1
        worst["sides"].add(args[5])
        return a

    start, replan, evaluate = swing.start, swing._replan, swing._eval

    def mirrored_start(*args, **kwargs):
        start(*args, **kwargs)
        ref_swing.start(*args, **kwargs)

    def mirrored_replan(t, target, t_td):
        a = replan(t, target, t_td)
        assert a == ref_swing._replan(t, target, t_td)
        worst["n_replan"] += a
        return a

    def mirrored_eval(t):
        a = evaluate(t)
        worst["swing"] = max(worst["swing"], _close(np.array(a), np.array(ref_swing._eval(t)), "swing", 1e-11))
        return a

    set_origin = ctl.planner.set_swing_origin

    def mirrored_origin(origin):  # the per-step reach state, given to both planners
        set_origin(origin)
        ref_planner.set_swing_origin(origin)

    ctl.planner._plan_checked = mirrored_plan
    ctl.planner.set_swing_origin = mirrored_origin
    swing.start, swing._replan, swing._eval = mirrored_start, mirrored_replan, mirrored_eval
    walk_with_swing_push(ctl, 1400, push_until=2.0, base_push=(1.2, 1.3, (0.0, 15.0, 0.0)))  # lateral base push
    assert worst["n_plan"] > 800 and worst["n_replan"] > 800 and worst["sides"] == {"right", "left"}, worst
    assert worst["plan"] < 1e-12 and worst["swing"] < 1e-11, worst
