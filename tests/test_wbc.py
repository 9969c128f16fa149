"""Weighted WBC QP (eqs 25-41) against its constraints, the full dynamics and other QP backends."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
import qpsolvers
from hypothesis import given, settings
from hypothesis import strategies as st

import momentum_wbc
from momentum_wbc.wbc import CoMReference, TorqueLimiter, WBCConfig, WeightedWBC


@pytest.fixture(scope="module")
def bruce():
    return momentum_wbc.load_robot("bruce")


def _state(robot, seed):
    rng = np.random.default_rng(seed)
    q = robot.stand_configuration()
    q[7:] += rng.normal(scale=0.1, size=robot.nj)
    v = rng.normal(scale=0.3, size=robot.nv)
    robot.update(q, v)
    return q, v


def _refs(robot, rng):
    pr = robot.point_pos + rng.normal(scale=0.01, size=robot.point_pos.shape)
    return CoMReference(pos=robot.com + rng.normal(scale=0.01, size=3)), (pr, np.zeros_like(pr), np.zeros_like(pr))


def _check_solution(robot, wbc, sol, stance, tau_ext_dyn):
    cfg = wbc.config
    # eq 37: first six rows of the CoM-coordinate dynamics
    Jf = robot.point_jac_c[:, :, :6].transpose(2, 0, 1).reshape(6, -1)
    lhs = robot.M_c[:6] @ sol.nu_dot + robot.h_c[:6] - Jf @ sol.forces.reshape(-1) - tau_ext_dyn[:6]
    assert np.abs(lhs).max() < 1e-6 * max(1.0, np.abs(robot.h_c[:6]).max())
    # eq 38: friction pyramid and normal bounds; swing points carry no force
    f = sol.forces
    tol = 1e-6
    for k in range(robot.n_points):
        if stance[k]:
            assert cfg.fz_min - tol <= f[k, 2] <= cfg.fz_max + tol
            assert abs(f[k, 0]) <= cfg.mu * f[k, 2] + tol and abs(f[k, 1]) <= cfg.mu * f[k, 2] + tol
        else:
            assert np.abs(f[k]).max() <= tol


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), single=st.booleans())
def test_solution_satisfies_eq37_and_pyramids(bruce, seed, single):
    _state(bruce, seed)
    wbc = WeightedWBC(bruce)
    rng = np.random.default_rng(seed)
    stance = bruce.point_foot == 1 if single else np.ones(bruce.n_points, bool)
    ref, swing = _refs(bruce, rng)
    sol = wbc.solve(stance, ref, swing)
    assert sol.found and np.all(np.isfinite(sol.tau_ff))
    _check_solution(bruce, wbc, sol, stance, np.zeros(bruce.nv))
    lim = TorqueLimiter(bruce.torque_limits, bruce.coupled_torque_limits)
    tau = lim(sol.tau_ff * 5.0)
    assert np.all(np.abs(tau) <= bruce.torque_limits + 1e-9)
    G, h = bruce.coupled_torque_limits
    assert np.all(G @ tau <= h + 1e-6)


@pytest.mark.parametrize("solver", [s for s in ("daqp", "proxqp", "osqp") if s in qpsolvers.available_solvers])
def test_each_backend_satisfies_constraints(bruce, solver):
    _state(bruce, 3)
    wbc = WeightedWBC(bruce, WBCConfig(solver=solver))
    stance = bruce.point_foot == 1
    ref, swing = _refs(bruce, np.random.default_rng(3))
    sol = wbc.solve(stance, ref, swing)
    assert sol.found
    _check_solution(bruce, wbc, sol, stance, np.zeros(bruce.nv))


def test_backends_agree(bruce):
    solvers = [s for s in ("daqp", "proxqp", "osqp") if s in qpsolvers.available_solvers]
    if len(solvers) < 2:
        pytest.skip("need two QP backends")
    for seed in range(3):
        _state(bruce, 10 + seed)
        ref, swing = _refs(bruce, np.random.default_rng(seed))
        xs = []
        for s in solvers:
            wbc = WeightedWBC(bruce, WBCConfig(solver=s))
            sol = wbc.solve(bruce.point_foot == 0, ref, swing)
            xs.append(np.concatenate([sol.nu_dot, sol.forces.reshape(-1)]))
        for x in xs[1:]:
            assert np.abs(x - xs[0]).max() < 1e-5 * max(1.0, np.abs(xs[0]).max())


def _constrained_swing_acc(robot, stance, tau_j, f_ext, J_pin, rows, v, locked=()):
    """Swing-row accelerations of the true dynamics with rigid stance contacts, a torque and an external force.

    ``locked``: joint indices held by a rigid stop (their acceleration zero, any reaction torque).
    """
    Jc, dc = robot.contact_jacobian(stance, com_coordinates=False)
    if locked:
        J_lock = np.zeros((len(locked), robot.nv))
        J_lock[np.arange(len(locked)), 6 + np.asarray(locked)] = 1.0
        Jc, dc = np.vstack([Jc, J_lock]), np.concatenate([dc, np.zeros(len(locked))])
    n, k = robot.nv, Jc.shape[0]
    K = np.zeros((n + k, n + k))
    K[:n, :n] = robot.M
    K[:n, n:] = -Jc.T
    K[n:, :n] = Jc
    gen = np.concatenate([np.zeros(6), tau_j - robot.damping * v[6:]]) - robot.nle + J_pin.T @ f_ext
    a = np.linalg.lstsq(K, np.concatenate([gen, -dc]), rcond=None)[0][:n]
    nu_dot = robot.T @ a + robot.Tdot @ v
    idx = robot.foot_point_index[0]
    return np.array([robot.point_jac_c[idx[p]][ax] @ nu_dot + robot.point_drift_c[idx[p]][ax] for p, ax in rows])


def _right_foot_swinging(robot):
    """Left stance, the right foot swinging where it is: ``(stance, J_c, J_pin, swing, ref)`` of the updated robot.

    ``J_c`` / ``J_pin``: the right foot's mean point Jacobian in CoM / Pinocchio coordinates; ``swing`` the
    swing reference at the present points at rest; ``ref`` the CoM held where it is.
    """
    stance = robot.point_foot == 1
    idx = robot.foot_point_index[0]
    pr = robot.point_pos.copy()
    swing = (pr, np.zeros_like(pr), np.zeros_like(pr))
    return (
        stance,
        robot.point_jac_c[idx].mean(axis=0),
        robot.point_jac[idx].mean(axis=0),
        swing,
        CoMReference(pos=robot.com.copy()),
    )


@pytest.mark.parametrize("mode", ["projected", "inverse_dynamics"])
def test_swing_compensation_cancels_a_known_force(bruce, mode):
    """Eqs 32-33: with f_sw given as the estimate, the true swing-foot acceleration is what it is without f_sw."""
    q = bruce.stand_configuration()
    q[7 + bruce.joint_index("hip_pitch_r")] += 0.3
    q[7 + bruce.joint_index("knee_pitch_r")] -= 0.5
    v = np.random.default_rng(0).normal(scale=0.2, size=bruce.nv)
    bruce.update(q, v)
    stance, J_c, J_pin, swing, ref = _right_foot_swinging(bruce)
    f_sw = np.array([5.0, -2.0, 3.0])
    rows = WBCConfig().swing_rows
    sol0 = WeightedWBC(bruce).solve(stance, ref, swing)
    a_ref = _constrained_swing_acc(bruce, stance, sol0.tau_ff, np.zeros(3), J_pin, rows, v)
    a_unc = _constrained_swing_acc(bruce, stance, sol0.tau_ff, f_sw, J_pin, rows, v)
    sol = WeightedWBC(bruce, WBCConfig(swing_compensation=mode)).solve(stance, ref, swing, tau_ext_swing=J_c.T @ f_sw)
    a_comp = _constrained_swing_acc(bruce, stance, sol.tau_ff, f_sw, J_pin, rows, v)
    # the force alone moves the swing foot by tens of m/s^2; compensated, the residual is the QP's trade-off
    assert np.linalg.norm(a_unc - a_ref) > 10.0
    assert np.linalg.norm(a_comp - a_ref) < 0.05 * np.linalg.norm(a_unc - a_ref)
    # the equations as printed ("both") count the force twice: it overshoots by about as much
    both = WeightedWBC(bruce, WBCConfig(swing_compensation="both"))
    sol2 = both.solve(stance, ref, swing, tau_ext_swing=J_c.T @ f_sw)
    a_both = _constrained_swing_acc(bruce, stance, sol2.tau_ff, f_sw, J_pin, rows, v)
    assert np.linalg.norm(a_both - a_ref) > 0.5 * np.linalg.norm(a_unc - a_ref)


def test_forced_failure_falls_back_and_counts(bruce):
    _state(bruce, 5)
    wbc = WeightedWBC(bruce, WBCConfig(fz_min=200.0, fz_max=100.0))  # infeasible normal bounds
    ref, swing = _refs(bruce, np.random.default_rng(5))
    sol = wbc.solve(np.ones(bruce.n_points, bool), ref, swing)
    assert not sol.found and sol.used_fallback
    assert wbc.n_failures == 1
    assert np.all(np.isfinite(sol.tau_ff)) and np.abs(sol.tau_ff).max() < 50
    # with a previous solution, the fallback reuses it
    good = WeightedWBC(bruce)
    good.solve(np.ones(bruce.n_points, bool), ref, swing)
    good.config.fz_min, good.config.fz_max = 200.0, 100.0
    sol = good.solve(np.ones(bruce.n_points, bool), ref, swing)
    assert sol.used_fallback and np.all(np.isfinite(sol.tau_ff)) and good.n_failures == 1


def test_bad_input_raises(bruce):
    _state(bruce, 1)
    wbc = WeightedWBC(bruce)
    ref = CoMReference(pos=bruce.com.copy())
    with pytest.raises(ValueError, match="stance_mask"):
        wbc.solve(np.ones(3, bool), ref)
    with pytest.raises(ValueError, match="tau_ext_swing"):
        wbc.solve(np.ones(4, bool), ref, tau_ext_swing=np.full(bruce.nv, np.nan))
    with pytest.raises(ValueError, match="swing_compensation"):
        WeightedWBC(bruce, WBCConfig(swing_compensation="nope")).solve(np.ones(4, bool), ref)


def test_torque_limiter_projects_into_coupled_limits(bruce):
    lim = TorqueLimiter(bruce.torque_limits, bruce.coupled_torque_limits)
    G, h = bruce.coupled_torque_limits
    rng = np.random.default_rng(0)
    for _ in range(20):
        tau = lim(rng.normal(scale=15.0, size=bruce.nj))
        assert np.all(np.abs(tau) <= bruce.torque_limits + 1e-9) and np.all(G @ tau <= h + 1e-6)
    inside = np.zeros(bruce.nj)
    np.testing.assert_array_equal(lim(inside), inside)
    assert np.all(np.isfinite(lim(np.full(bruce.nj, np.nan))))


def test_fallback_torque_is_gravity(bruce):
    q, v = _state(bruce, 2)
    g = pin.computeGeneralizedGravity(bruce.model, bruce.model.createData(), q)
    np.testing.assert_allclose(WeightedWBC(bruce).fallback_torque(), g[6:], atol=1e-12)


def test_set_swing_rows_rebuilds_the_indices_and_checks_them():
    import momentum_wbc
    from momentum_wbc.wbc import WBCConfig, WeightedWBC

    robot = momentum_wbc.load_robot("bruce")
    wbc = WeightedWBC(robot, WBCConfig())
    before = [ix.copy() for ix in wbc._swing_index]
    rows = ((0, 0), (0, 1), (0, 2), (1, 0), (1, 2))
    wbc.set_swing_rows(rows)
    assert wbc.swing_rows == list(rows)
    for f in range(2):
        heel = 3 * int(robot.foot_point_index[f][1])
        assert wbc._swing_index[f][3] == heel + 0 and before[f][3] == heel + 1
    assert wbc._sw_index2.shape == (2, 5)
    with pytest.raises(ValueError):
        wbc.set_swing_rows(rows[:4])
    with pytest.raises(ValueError):
        wbc.set_swing_rows(((0, 0), (0, 1), (0, 2), (1, 3), (1, 2)))


@pytest.mark.parametrize("jit", [False, True])
def test_joint_limit_task_brakes_a_joint_running_into_its_limit(bruce, jit):
    """``WBCConfig.joint_limit_margin``: a swing knee 0.05 rad from its straight stop, extending at 6 rad/s.

    The task's rows are what its docstring says (recomputed here from the limits); the QP's knee acceleration
    moves from the unconstrained solution to the braking target, the constraints of eqs 37-38 still hold, and
    a joint outside every zone leaves the solution unchanged.
    """
    k = bruce.joint_names.index("knee_pitch_r")
    q = bruce.stand_configuration()
    v = np.zeros(bruce.nv)
    q[7 + k] = bruce.q_upper[k] - 0.05
    v[6 + k] = 6.0
    bruce.update(q, v)
    stance = bruce.point_foot == 1
    ref, swing = _refs(bruce, np.random.default_rng(0))
    cfg = WBCConfig(joint_limit_margin=0.15, w_joint_limit=1e4, joint_limit_lookahead=0.03)
    plain = WeightedWBC(bruce, WBCConfig(), jit=jit).solve(stance, ref, swing)
    wbc = WeightedWBC(bruce, cfg, jit=jit)
    idx, w, a = wbc._joint_limit_rows()
    edge = bruce.q_upper[k] - 0.15
    q_ahead = q[7 + k] + 0.03 * 6.0
    assert list(idx) == [6 + k]
    assert w[0] == pytest.approx(1e4 * min(1.0, (q_ahead - edge) / 0.15))
    assert a[0] == pytest.approx(cfg.kp_joint_limit * (edge - q[7 + k]) - cfg.kd_joint_limit * 6.0)
    sol = wbc.solve(stance, ref, swing)
    assert sol.found
    _check_solution(bruce, wbc, sol, stance, np.zeros(bruce.nv))
    assert abs(sol.nu_dot[6 + k] - a[0]) < 0.1 * abs(plain.nu_dot[6 + k] - a[0])
    # every joint well inside its range (and still): no rows, the same solution as without the task
    _state(bruce, 1)
    bruce.update(bruce.stand_configuration(), np.zeros(bruce.nv))
    assert wbc._joint_limit_rows() is None
    a0 = WeightedWBC(bruce, WBCConfig(), jit=jit).solve(stance, ref, swing)
    a1 = wbc.solve(stance, ref, swing)
    np.testing.assert_allclose(a1.nu_dot, a0.nu_dot, atol=1e-9)


@pytest.mark.parametrize("jit", [False, True])
def test_joint_limit_bound_form_acts_only_towards_the_limit(bruce, jit):
    """``WBCConfig.joint_limit_bounds``: the joint-limit task as a one-sided bound on the acceleration.

    A still right swing knee 0.1 rad from its straight stop (inside the 0.15 rad zone), the swing foot asked to
    lift 5 cm (the knee must bend, away from the stop): the cost form holds the knee near its target (at most a
    quarter of the free solution's bend), the bound form leaves the free solution (no limit task) as it is. The
    same knee extending at 6 rad/s into the stop: the bound form brakes it exactly to the cost form's target (full
    depth, so no relaxation), and eqs 37-38 still hold.
    """
    k = bruce.joint_names.index("knee_pitch_r")
    q = bruce.stand_configuration()
    v = np.zeros(bruce.nv)
    q[7 + k] = bruce.q_upper[k] - 0.1
    bruce.update(q, v)
    stance = bruce.point_foot == 1  # the left foot down, the right swinging
    ref = CoMReference(pos=bruce.com.copy())
    pr = bruce.point_pos.copy()
    pr[bruce.point_foot == 0, 2] += 0.05
    swing = (pr, np.zeros_like(pr), np.zeros_like(pr))
    base = WBCConfig(joint_limit_margin=0.15, w_joint_limit=1e4, joint_limit_lookahead=0.03)
    free = WeightedWBC(bruce, WBCConfig(), jit=jit).solve(stance, ref, swing)
    cost = WeightedWBC(bruce, base, jit=jit)
    bound = WeightedWBC(bruce, dataclasses.replace(base, joint_limit_bounds=("knee_pitch_r",)), jit=jit)
    idx, w, a = cost._joint_limit_rows()
    assert list(idx) == [6 + k] and 0.0 < w[0] < 1e4
    assert free.nu_dot[6 + k] < a[0] - 10.0  # the lift bends the knee, away from the stop
    sol_cost, sol_bound = cost.solve(stance, ref, swing), bound.solve(stance, ref, swing)
    assert sol_cost.found and sol_bound.found
    assert abs(sol_cost.nu_dot[6 + k] - a[0]) < 0.25 * abs(free.nu_dot[6 + k] - a[0])
    np.testing.assert_allclose(sol_bound.nu_dot, free.nu_dot, atol=1e-6)
    other = WeightedWBC(bruce, dataclasses.replace(base, joint_limit_bounds=("knee_pitch_l",)), jit=jit)
    np.testing.assert_allclose(other.solve(stance, ref, swing).nu_dot, sol_cost.nu_dot, atol=1e-6)  # only those named
    _check_solution(bruce, bound, sol_bound, stance, np.zeros(bruce.nv))
    # running into the stop: braked to the target
    q[7 + k] = bruce.q_upper[k] - 0.05
    v[6 + k] = 6.0
    bruce.update(q, v)
    idx, w, a = bound._joint_limit_rows()
    assert list(idx) == [6 + k] and w[0] == pytest.approx(1e4)
    free = WeightedWBC(bruce, WBCConfig(), jit=jit).solve(stance, ref, swing)
    assert free.nu_dot[6 + k] > a[0] + 10.0
    sol = bound.solve(stance, ref, swing)
    assert sol.found
    assert sol.nu_dot[6 + k] == pytest.approx(a[0], abs=1e-6)
    _check_solution(bruce, bound, sol, stance, np.zeros(bruce.nv))
    with pytest.raises(momentum_wbc.exceptions.JointNotFound, match="knee_x"):
        WeightedWBC(bruce, dataclasses.replace(base, joint_limit_bounds=("knee_x",)), jit=jit)  # when built


@pytest.mark.parametrize("jit", [False, True])
def test_swing_compensation_with_a_joint_at_its_stop(g1, jit):
    """``WBCConfig.swing_compensation_locks_stops``: eq 33 with G1's swing ankle roll past its stop.

    The sideways swing push of docs/results.md ("G1 sweep: the ankle-roll stop"): 15 N at the right sole's
    centroid, the ankle roll 0.1 rad beyond its lower limit (the joint-limit task at full weight), the push
    given as the estimate. In the true dynamics with the stop rigid, the compensated swing rows move as they do
    without the push; eq 33 with the free model's prediction instead makes the hips cancel the predicted roll of
    the foot (the QP holds the roll), several times the push's torque on the hip roll.
    """
    from momentum_wbc.tuning import controller_config_for

    base = controller_config_for(g1).wbc  # G1's scaled config: joint_limit_margin 0.15 rad, six swing rows
    k = g1.joint_names.index("right_ankle_roll_joint")
    q = g1.stand_configuration()
    q[7 + k] = g1.q_lower[k] - 0.1
    v = np.zeros(g1.nv)
    g1.update(q, v)
    stance, J_c, J_pin, swing, ref = _right_foot_swinging(g1)
    f_sw = np.array([0.0, -15.0, 0.0])
    rows = base.swing_rows
    acc = {}
    for lock in (True, False):
        wbc = WeightedWBC(g1, dataclasses.replace(base, swing_compensation_locks_stops=lock), jit=jit)
        idx_l, w, _ = wbc._joint_limit_rows()
        assert list(idx_l) == [6 + k] and w[0] == base.w_joint_limit
        sol0 = wbc.solve(stance, ref, swing)
        sol = wbc.solve(stance, ref, swing, tau_ext_swing=J_c.T @ f_sw)
        assert sol.found
        d_tau = sol.tau_ff - sol0.tau_ff
        a_ref = _constrained_swing_acc(g1, stance, sol0.tau_ff, np.zeros(3), J_pin, rows, v, locked=[k])
        a_unc = _constrained_swing_acc(g1, stance, sol0.tau_ff, f_sw, J_pin, rows, v, locked=[k])
        a_comp = _constrained_swing_acc(g1, stance, sol.tau_ff, f_sw, J_pin, rows, v, locked=[k])
        acc[lock] = (np.linalg.norm(a_unc - a_ref), np.linalg.norm(a_comp - a_ref), d_tau)
    push_j = (J_c.T @ f_sw)[6:]
    hip_roll = g1.joint_names.index("right_hip_roll_joint")
    unc, comp_locked, d_locked = acc[True]
    _, comp_free, d_free = acc[False]
    assert unc > 1.0
    assert comp_locked < 0.1 * unc
    assert comp_free > 3.0 * unc  # the free-model prediction overshoots: the foot goes against the push
    assert abs(d_locked[hip_roll] + push_j[hip_roll]) < 0.1 * abs(push_j[hip_roll])
    assert abs(d_free[hip_roll]) > 3.0 * abs(push_j[hip_roll])


def _saturating_demand(robot):
    """Standing BRUCE on its left foot asked for 30 m/s^2 of CoM lift: the eq-40 torque exceeds the limits."""
    robot.update(robot.stand_configuration(), np.zeros(robot.nv))
    pr = robot.point_pos.copy()
    return (
        robot.point_foot == 1,
        CoMReference(pos=robot.com.copy(), acc=np.array([0.0, 0.0, 30.0])),
        (pr, np.zeros_like(pr), np.zeros_like(pr)),
    )


def _limit_ratio(robot, tau):
    G, h = robot.coupled_torque_limits
    return max(float((np.abs(tau) / robot.torque_limits).max()), float((G @ tau / h).max()))


@pytest.mark.parametrize("jit", [False, True])
@pytest.mark.parametrize("swing_compensation", ["projected", "inverse_dynamics"])
def test_torque_limit_rows_bound_the_eq40_torque(bruce, jit, swing_compensation):
    """``WBCConfig.torque_limit_margin``: the QP's eq-40 torque within ``(1 - margin)`` of the box and coupled limits.

    With ``"inverse_dynamics"`` a swing-side estimate enters eqs 37 and 40 (the rows' ``tau_ext`` term). Without
    the rows the same problem's torque exceeds the limits; with them eqs 37-38 still hold, and the rows are
    eq 40 exactly (``G zeta - h`` recomputed from :meth:`feedforward_torque`).
    """
    stance, ref, swing = _saturating_demand(bruce)
    t_sw = np.zeros(bruce.nv)
    if swing_compensation == "inverse_dynamics":
        J = bruce.point_jac_c[bruce.foot_point_index[0][0]]
        t_sw = J.T @ np.array([0.0, 0.0, -20.0])  # 20 N down on the right (swing) toe
    t_ext = t_sw if swing_compensation == "inverse_dynamics" else np.zeros(bruce.nv)
    base = WBCConfig(swing_compensation=swing_compensation)
    plain = WeightedWBC(bruce, base, jit=jit).solve(stance, ref, swing, tau_ext_swing=t_sw)
    assert plain.found and _limit_ratio(bruce, plain.tau_ff) > 1.2
    margin = 0.1
    cfg = WBCConfig(swing_compensation=swing_compensation, torque_limit_margin=margin)
    wbc = WeightedWBC(bruce, cfg, jit=jit)
    sol = wbc.solve(stance, ref, swing, tau_ext_swing=t_sw)
    assert sol.found and not sol.used_fallback
    _check_solution(bruce, wbc, sol, stance, t_ext)
    tol = 1e-6
    assert np.all(np.abs(sol.tau_ff) <= (1 - margin) * bruce.torque_limits + tol)
    G, h = bruce.coupled_torque_limits
    assert np.all(G @ sol.tau_ff <= (1 - margin) * h + tol)
    assert _limit_ratio(bruce, sol.tau_ff) == pytest.approx(1 - margin, abs=1e-6)  # the bound binds
    G_tau, h_tau = wbc.torque_limit_rows(t_ext)
    zeta = np.concatenate([sol.nu_dot, sol.forces.reshape(-1)])
    s_max = (1 - margin) * bruce.torque_limits
    expected = np.concatenate([sol.tau_ff - s_max, -sol.tau_ff - s_max, G @ sol.tau_ff - (1 - margin) * h])
    np.testing.assert_allclose(G_tau @ zeta - h_tau, expected, atol=1e-9)


@pytest.mark.parametrize("jit", [False, True])
def test_torque_limit_option_off_keeps_the_qp(bruce, jit):
    """Off (None, the default): no extra rows. On with no row active: the same solution as off."""
    _state(bruce, 4)
    ref, swing = _refs(bruce, np.random.default_rng(4))
    stance = bruce.point_foot == 1
    off = WeightedWBC(bruce, WBCConfig(), jit=jit)
    assert off.qp.n_in == 4 * bruce.n_points
    a = off.solve(stance, ref, swing)
    on = WeightedWBC(bruce, WBCConfig(torque_limit_margin=0.1), jit=jit)
    assert on.qp.n_in == 4 * bruce.n_points + 2 * bruce.nj + bruce.coupled_torque_limits[1].size
    b = on.solve(stance, ref, swing)
    assert _limit_ratio(bruce, a.tau_ff) < 0.9
    np.testing.assert_allclose(b.nu_dot, a.nu_dot, atol=1e-7)
    np.testing.assert_allclose(b.forces, a.forces, atol=1e-7)
    np.testing.assert_allclose(b.tau_ff, a.tau_ff, atol=1e-7)
    # switched off after construction: the QP is rebuilt without the rows and solves as a fresh one
    on.config.torque_limit_margin = None
    c = on.solve(stance, ref, swing)
    assert on.qp.n_in == 4 * bruce.n_points
    np.testing.assert_array_equal(c.tau_ff, a.tau_ff)
    on.config.torque_limit_margin = 1.0
    with pytest.raises(ValueError, match="torque_limit_margin"):
        on.solve(stance, ref, swing)


@pytest.mark.parametrize("jit", [False, True])
def test_kd_stance_brakes_a_spinning_stance_foot(bruce, jit):
    """``WBCConfig.kd_stance``: a stance foot turning about its heel (a yaw rate on the hip yaw with the base
    still): eq 36 as printed keeps the points' velocity (acceleration ``-Jdot nu``), the damped rows ask for
    ``-kd J nu`` more, and the QP's solution decelerates the toe against its velocity."""
    q = bruce.stand_configuration()
    v = np.zeros(bruce.nv)
    v[6 + bruce.joint_index(bruce.config.leg_joints[0])] = 3.0  # the right hip yaw: the right foot turns
    bruce.update(q, v)
    stance = bruce.point_foot == 0  # right foot down, left swinging
    ref = CoMReference(pos=bruce.com.copy())
    toe = int(bruce.foot_point_index[0][0])
    out = {}
    for kd in (0.0, 20.0):
        wbc = WeightedWBC(bruce, dataclasses.replace(WBCConfig(), kd_stance=kd), jit=jit)
        sol = wbc.solve(stance, ref, None)
        assert sol.found
        vel = bruce.point_jac_c[toe] @ bruce.nu
        acc = bruce.point_jac_c[toe] @ sol.nu_dot + bruce.point_drift_c[toe]
        out[kd] = float(acc @ vel) / float(vel @ vel)  # the acceleration along the velocity, per unit velocity
    assert np.linalg.norm(bruce.point_jac_c[toe] @ bruce.nu) > 0.05  # the toe moves
    assert abs(out[0.0]) < 2.0  # eq 36: close to no braking
    assert out[20.0] < -10.0  # braking at about -kd


@pytest.mark.parametrize("jit", [False, True])
def test_joint_ranges_narrow_the_joint_limit_task(bruce, jit):
    """``WBCConfig.joint_ranges``: a swinging hip yaw at 0.5 rad turning outward at 8 rad/s (the soak's spin) is
    inside no zone of the model's +-pi/2 limits, so the task leaves it alone; with the range +-0.6 rad the task
    brakes it, the QP's acceleration going from the free solution to the braking target; bad entries are
    refused by name when the WBC is built."""
    k = bruce.joint_names.index("hip_yaw_l")
    q = bruce.stand_configuration()
    v = np.zeros(bruce.nv)
    q[7 + k], v[6 + k] = 0.5, 8.0
    bruce.update(q, v)
    stance = bruce.point_foot == 0  # right foot down, the left swinging
    ref, swing = _refs(bruce, np.random.default_rng(0))
    base = WBCConfig(joint_limit_margin=0.15, w_joint_limit=1e4)
    free = WeightedWBC(bruce, base, jit=jit)
    assert free._joint_limit_rows() is None  # 0.5 + 0.03 * 8 = 0.74 rad: far from pi/2 - 0.15
    ranged = WeightedWBC(bruce, dataclasses.replace(base, joint_ranges=(("hip_yaw_l", -0.6, 0.6),)), jit=jit)
    lo, hi = ranged._joint_ranges()
    assert (lo[k], hi[k]) == (-0.6, 0.6)
    np.testing.assert_array_equal(np.delete(lo, k), np.delete(bruce.q_lower, k))  # the other joints: the model's
    idx, w, a = ranged._joint_limit_rows()
    assert list(idx) == [6 + k] and w[0] == pytest.approx(1e4)  # 0.74 rad is beyond the range: full weight
    assert a[0] == pytest.approx(base.kp_joint_limit * (0.45 - 0.5) - base.kd_joint_limit * 8.0)
    sol_free, sol = free.solve(stance, ref, swing), ranged.solve(stance, ref, swing)
    assert sol.found
    _check_solution(bruce, ranged, sol, stance, np.zeros(bruce.nv))
    assert abs(sol.nu_dot[6 + k] - a[0]) < 0.1 * abs(sol_free.nu_dot[6 + k] - a[0])
    with pytest.raises(momentum_wbc.exceptions.JointNotFound, match="hip_yaw_x"):
        WeightedWBC(bruce, dataclasses.replace(base, joint_ranges=(("hip_yaw_x", -0.6, 0.6),)), jit=jit)
    with pytest.raises(ValueError, match="joint_ranges"):
        WeightedWBC(bruce, dataclasses.replace(base, joint_ranges=(("hip_yaw_l", 0.6, -0.6),)), jit=jit)
    with pytest.raises(ValueError, match="joint_ranges"):
        WeightedWBC(bruce, dataclasses.replace(base, joint_ranges=(("hip_yaw_l", 0.6),)), jit=jit)
    # a list is accepted, and an edit of it in place is seen at the next tick
    spec = [("hip_yaw_l", -0.6, 0.6)]
    listed = WeightedWBC(bruce, dataclasses.replace(base, joint_ranges=spec), jit=jit)
    assert listed._joint_ranges()[1][k] == 0.6
    spec[0] = ("hip_yaw_l", -0.8, 0.8)
    assert listed._joint_ranges()[1][k] == 0.8


@pytest.mark.parametrize("jit", [False, True])
def test_orientation_weight_per_axis(bruce, jit):
    """``WBCConfig.w_orientation`` as (roll, pitch, yaw) row weights: with a pure yaw error, a scalar equals that
    weight on every axis, the yaw row's weight alone moves the solution, and a vector of the wrong size is
    refused with the field's name."""
    _state(bruce, 1)
    stance = np.ones(bruce.n_points, bool)
    yaw_err = CoMReference(pos=bruce.com.copy(), rot=pin.rpy.rpyToMatrix(0.0, 0.0, 0.2) @ bruce.R_base)
    acc = {}
    for w in ((10.0, 10.0, 10.0), (10.0, 10.0, 0.0)):
        wbc = WeightedWBC(bruce, dataclasses.replace(WBCConfig(), w_orientation=np.array(w)), jit=jit)
        sol = wbc.solve(stance, yaw_err)
        assert sol.found
        acc[w[2]] = sol.nu_dot.copy()
    same = WeightedWBC(bruce, dataclasses.replace(WBCConfig(), w_orientation=10.0), jit=jit).solve(stance, yaw_err)
    np.testing.assert_allclose(same.nu_dot, acc[10.0], atol=1e-6)  # a scalar is that weight on every axis
    assert np.linalg.norm(acc[10.0] - acc[0.0]) > 1.0  # the yaw row is what moved the solution
    bad = WeightedWBC(bruce, dataclasses.replace(WBCConfig(), w_orientation=np.array((1.0, 2.0))), jit=jit)
    with pytest.raises(ValueError, match="w_orientation"):
        bad.solve(stance, yaw_err)
