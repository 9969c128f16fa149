r"""DCM step-location and step-timing QP of the paper's eq 23 (section 3.1), solved every control tick.

Decision variables, for a horizon of :math:`N_s` steps: the footholds :math:`p_k` (the CoP of step :math:`k`,
:math:`k = 1..N_s`; :math:`p_0` is the current stance foot), the DCM offsets :math:`b_k = \xi_k - p_k` at the
start of each future step, and :math:`\eta = e^{\omega T}` with :math:`T` the duration of the *current* step
(measured from its start; :math:`t_0` of it has elapsed). With :math:`l_k = p_k - p_{k-1}`:

.. math::

    \min_{p_k, b_k, \eta} \; \sum_{k=1}^{N_s} \|b_k - R_k b_{nom,k}\|^2_{W_b}
        + \|l_k - R_{k-1} l_{nom,k}\|^2_{W_l} + w_\eta (\eta - e^{\omega T_{nom}})^2

subject to

.. math::

    p_1 + b_1 &= p_0 + b_0 e^{-\omega t_0} \eta
        &&\text{(intra-step DCM, eq 21, with } b_0 = \xi_{meas} - p_0\text{)} \\
    p_k + b_k &= p_{k-1} + b_{k-1} e^{\omega T_{nom}}, \; k = 2..N_s &&\text{(inter-step, eqs 21-22)} \\
    l_{min,k} &\le R_{k-1}^T l_k \le l_{max,k}, \; k = 1..N_s &&\text{(kinematic limits)} \\
    e^{\omega \max(T_{min}, t_0)} &\le \eta \le e^{\omega \max(T_{max}, T_{min}, t_0)} &&\text{(step timing)}

The first line is eq 21 evaluated from the measured DCM: :math:`\xi(T) = p_0 + (\xi_{meas} - p_0)
e^{\omega (T - t_0)}`, linear in :math:`\eta`. In the paper's text the DCM at the start of step :math:`k` is
written :math:`\xi_k`; here it is substituted as :math:`p_k + b_k`. Only the current step's duration is a
decision variable, as in eq 23: later steps use :math:`T_{nom}`. With ``PlannerConfig.next_swing_travel`` finite
(not in the paper) two more rows keep :math:`|[R_0^T (p_2 - p_0)]_x| \le D`, the travel of the foot that swings
next. With ``PlannerConfig.step_y_slope`` :math:`s > 0` (not in the paper) two rows per step cut the kinematic
box at its outer corners: :math:`\pm s\,[R_{k-1}^T l_k]_x + \sigma_k [R_{k-1}^T l_k]_y \le l_{max,y}`, with
:math:`\sigma_k` the outward sign of step :math:`k`'s landing foot.

Frames: inputs and outputs are in the world frame (x forward, y left, z up; only x, y are used). Internally
the QP is written in the heading frame of the current stance foot (origin :math:`p_0`, yaw
:math:`\psi_0`), where its matrices depend only on the stance side and the command, so they are rebuilt only
when those change. :math:`R_k` is the yaw rotation of the foot of step :math:`k`, :math:`\psi_k = \psi_0 + k
\Delta\psi` with :math:`\Delta\psi` the commanded yaw rate times :math:`T_{nom}` (with no yaw command every
:math:`R_k = R` as in the paper). The weights :math:`W_b, W_l` are applied in the heading frame of their step
(:math:`R W R^T` in the world frame), which is the paper's weighting for the isotropic default weights.

Two implementations of the per-tick glue (the QP solve itself goes through :class:`~momentum_wbc.qp.QPSolver`
in both): the NumPy / Python-float reference (``_build``, ``_plan_checked``, ``_output``) and, when Numba is
available, compiled kernels (``_kernels.build_qp``, ``plan_inputs``, ``plan_output``) chosen at construction
(``jit=None`` follows :func:`momentum_wbc._jit.use_jit`). ``tests/test_jit_planner.py`` checks that they agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import use_jit
from .._validation import as_scalar
from ..exceptions import InputError
from ..qp import QPSolver
from . import _kernels
from .config import PlannerConfig
from .lipm import NominalStep, nominal_step, other_side

__all__ = ["DCMStepPlanner", "StepPlan", "quintic_reach"]


@dataclass(slots=True)
class StepPlan:
    """Output of :meth:`DCMStepPlanner.plan` (world frame).

    Attributes:
        footholds: ``p_1..p_Ns`` [m], shape (N_s, 2); row 0 is the current swing foot's target.
        offsets: DCM offsets ``b_1..b_Ns`` at the start of each step [m], shape (N_s, 2).
        yaws: foot yaw of each foothold [rad], shape (N_s,).
        sides: which foot lands at each foothold ("right"/"left"), length N_s.
        T: duration of the current step from its start [s] (``T* = ln(eta) / omega``).
        eta: ``e^{omega T}``.
        time_remaining: ``T - t0`` [s], time left until the planned touchdown.
        dcm_end: eq 21's DCM at the end of the current step [m], shape (2,) (without the swing term of
            ``PlannerConfig.swing_dcm_gain``).
        found: True if this tick's QP was solved; False means a fallback plan (previous or nominal).
        status: QP status string.
        solve_time_s: backend solve time [s].
        iterations: backend iteration count, if reported.
        nominal: the nominal gait used for this plan.
    """

    footholds: np.ndarray
    offsets: np.ndarray
    yaws: np.ndarray
    sides: tuple[str, ...]
    T: float
    eta: float
    time_remaining: float
    dcm_end: np.ndarray
    found: bool
    status: str
    solve_time_s: float
    iterations: int | None
    nominal: NominalStep


_F64 = np.dtype(np.float64)
_isfinite = math.isfinite


def _pair(value, name: str) -> tuple[float, float]:
    """Two finite floats from a length-2 sequence (faster than a numpy round trip for the 500 Hz path)."""
    if isinstance(value, np.ndarray):
        if value.shape != (2,):
            raise InputError(f"{name} has shape {value.shape} but should be (2,)")
        if value.dtype is _F64:
            a, b = value.tolist()  # Python floats, the values of float(value[0]), float(value[1])
        else:
            a, b = float(value[0]), float(value[1])
    else:
        try:
            a, b = value
            if type(a) is not float or type(b) is not float:
                a, b = float(a), float(b)
        except (TypeError, ValueError) as err:
            raise InputError(f"{name}={value!r} but should be two numbers, shape (2,)") from err
    if not (_isfinite(a) and _isfinite(b)):
        raise InputError(f"{name}={value!r} contains NaN or inf")
    return a, b


def _scalar(value, name: str) -> float:
    if type(value) is float and _isfinite(value):
        return value  # the common case, as as_scalar would return it
    return as_scalar(value, name)


class DCMStepPlanner:
    """Footstep location and timing MPC on the DCM (eq 23), built once and re-solved every tick.

    Args:
        config: planner parameters; defaults are the paper's section 4.1 values and BRUCE's geometry.
        jit: use the compiled kernels (None: when Numba is available, see :mod:`momentum_wbc._jit`); False
            keeps the NumPy path, the reference the kernels are tested against.

    Example:
        >>> planner = DCMStepPlanner(PlannerConfig())
        >>> plan = planner.plan(xi=[0.0, -0.04], stance_pos=[0.0, -0.07], stance_yaw=0.0,
        ...                     stance_side="right", t0=0.05, command=(0.2, 0.0, 0.0))
        >>> plan.footholds.shape
        (3, 2)
    """

    def __init__(self, config: PlannerConfig | None = None, *, jit: bool | None = None):
        self.config = config if config is not None else PlannerConfig()
        if not isinstance(self.config, PlannerConfig):
            raise InputError(f"config must be a PlannerConfig, got {type(self.config).__name__}")
        cfg = self.config
        self.horizon = cfg.horizon
        self.omega = cfg.omega
        n_s = cfg.horizon
        self.n_var = 4 * n_s + 1
        self._i_eta = 4 * n_s
        self._n_travel = 2 if (math.isfinite(cfg.next_swing_travel) and n_s >= 2) else 0
        self._n_slope = 2 * n_s if cfg.step_y_slope > 0.0 else 0
        self.qp = QPSolver(
            self.n_var,
            n_eq=2 * n_s,
            n_in=4 * n_s + 2 + self._n_travel + self._n_slope,
            solver=cfg.solver,
            solver_options=dict(cfg.solver_options),
        )
        self._key: tuple | None = None
        self._nominal: NominalStep | None = None
        self._last_frame: tuple | None = None
        self._sides: tuple[str, ...] = ()
        self._rel_yaws = np.zeros(n_s)
        self._nominal_x = np.zeros(self.n_var)
        self._cache: dict[tuple, tuple] = {}
        self._rel_yaws_list: list[float] = self._rel_yaws.tolist()
        # The entries of the QP data that change every tick (the rest changes only with the side/command).
        self._a_eta = self.qp.A[:2, self._i_eta]
        self._h_eta = self.qp.h[-2:]
        self._t_min = float(cfg.t_min)
        self._t_max = float(cfg.t_max)
        self._h_first = (0.0, 0.0, 0.0, 0.0)  # the first step's kinematic bounds as built (h[:4])
        self._swing_origin: tuple[float, float] | None = None
        self._hip: tuple[float, float] | None = None  # the swing hip at touchdown (set_hip_reach)
        self._swing_now: tuple[float, float] | None = None
        self._swing_state: tuple[float, ...] | None = None  # world (x, y, vx, vy, ax, ay), set_swing_state
        self._sw_local: tuple[float, ...] | None = None  # the same in the stance heading frame, see _apply_reach
        self._t0 = 0.0  # the time in the step of the plan being solved
        self._T_ref = float(cfg.step_duration)
        self._o_local: tuple[float, float] | None = None  # the lift-off point in the stance frame, see _reach_lags
        self._jit = use_jit(jit)
        if self._jit:
            self._consts = _kernels.planner_constants(cfg)
            self._nom = np.zeros(7)
            qp = self.qp
            self._qp_data = (qp.P, qp.q, qp.A, qp.b, qp.G, qp.h)
            self._A, self._h = qp.A, qp.h
            self._side_tuples = {}
            for side in ("right", "left"):
                self._side_tuples[side] = tuple(other_side(side) if k % 2 == 1 else side for k in range(1, n_s + 1))

    #: Number of (stance side, command) problem structures kept, so that alternating feet at a constant
    #: command costs a few array copies instead of a rebuild at every touchdown.
    cache_size = 8

    def __repr__(self) -> str:
        return f"DCMStepPlanner(config={self.config!r})"

    # --- problem construction (only when the stance side or the command changes) ----------------------
    def _load(self, stance_side: str, command: tuple[float, float, float]) -> None:
        """Install the QP data of (side, command), from the cache or by :meth:`_build`."""
        if self._jit:
            self._load_compiled(stance_side, command)
            return
        key = (stance_side, command)
        qp = self.qp
        cached = self._cache.get(key)
        if cached is None:
            self._build(stance_side, command)
            if len(self._cache) >= self.cache_size:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = (
                qp.P.copy(),
                qp.q.copy(),
                qp.A.copy(),
                qp.G.copy(),
                qp.h.copy(),
                self._nominal,
                self._sides,
                self._rel_yaws,
                self._nominal_x,
            )
        else:
            P, q, A, G, h, self._nominal, self._sides, self._rel_yaws, self._nominal_x = cached
            np.copyto(qp.P, P)
            np.copyto(qp.q, q)
            np.copyto(qp.A, A)
            np.copyto(qp.G, G)
            np.copyto(qp.h, h)
            qp.b[:] = 0.0
        self._rel_yaws_list = self._rel_yaws.tolist()
        self._key = key
        self._h_first = tuple(qp.h[:4].tolist())
        self._last_frame = None  # the previous solution lives in another problem: do not reuse it as a plan
        # The QP keeps its warm start: same structure, new data (DAQP is handed the changed blocks); a command
        # change during a velocity ramp would otherwise restart it cold on every tick.

    def _load_compiled(self, stance_side: str, command: tuple[float, float, float]) -> None:
        """:meth:`_load` through the kernel ``build_qp`` (a rebuild costs less than the cache's copies)."""
        vx, vy, yaw_rate = command
        if not (_isfinite(vx) and _isfinite(vy) and _isfinite(yaw_rate)):
            nominal_step(self.config, command)  # raises the InputError of the NumPy path
        P, q, A, b, G, h = self._qp_data
        rel_yaws = np.empty(self.horizon)
        x_nom = np.empty(self.n_var)
        nom = self._nom
        _kernels.build_qp(
            self._consts, vx, vy, yaw_rate, stance_side == "right", P, q, A, b, G, h, x_nom, rel_yaws, nom
        )
        self._nominal = NominalStep(*nom.tolist())
        self._sides = self._side_tuples[stance_side]
        self._rel_yaws = rel_yaws
        self._nominal_x = x_nom
        self._key = (stance_side, command)
        self._h_first = tuple(h[:4].tolist())
        self._last_frame = None  # as in _load; the warm start is kept, as there

    def _build(self, stance_side: str, command: tuple[float, float, float]) -> None:
        cfg = self.config
        n_s = self.horizon
        nom = nominal_step(cfg, command)
        sigma = nom.sigma
        qp = self.qp
        P, q, A, G, h = qp.P, qp.q, qp.A, qp.G, qp.h
        P[:] = 0.0
        q[:] = 0.0
        A[:] = 0.0
        G[:] = 0.0
        qp.b[:] = 0.0
        wb = np.diag(cfg.weight_offset)
        wl = np.diag(cfg.weight_step)
        sides = []
        x_nom = np.zeros(self.n_var)
        p_prev = np.zeros(2)
        for k in range(1, n_s + 1):
            landing = other_side(stance_side) if k % 2 == 1 else stance_side
            sides.append(landing)
            ip, ib = 4 * (k - 1), 4 * (k - 1) + 2
            ip_prev = 4 * (k - 2)
            rot_k = _rot(k * nom.yaw_step)  # heading of the foot of step k
            rot_prev = _rot((k - 1) * nom.yaw_step)  # heading of the foot the step starts from
            # Offset term ||b_k - R_k b_nom||^2, weight R_k W_b R_k^T.
            b_ref = rot_k @ np.array(nom.offset(landing))
            w_b = rot_k @ wb @ rot_k.T
            P[ib : ib + 2, ib : ib + 2] += w_b
            q[ib : ib + 2] -= w_b @ b_ref
            # Step term ||p_k - p_{k-1} - R_{k-1} l_nom||^2, weight R_{k-1} W_l R_{k-1}^T (p_0 = 0 here).
            l_ref = rot_prev @ np.array(nom.step(landing))
            w_l = rot_prev @ wl @ rot_prev.T
            P[ip : ip + 2, ip : ip + 2] += w_l
            q[ip : ip + 2] -= w_l @ l_ref
            if k > 1:
                P[ip_prev : ip_prev + 2, ip_prev : ip_prev + 2] += w_l
                P[ip : ip + 2, ip_prev : ip_prev + 2] -= w_l
                P[ip_prev : ip_prev + 2, ip : ip + 2] -= w_l
                q[ip_prev : ip_prev + 2] += w_l @ l_ref
            # DCM dynamics: p_k + b_k - p_{k-1} - sigma b_{k-1} = 0 (k > 1); k = 1: eta column per tick.
            rows = slice(2 * (k - 1), 2 * k)
            A[rows, ip : ip + 2] = np.eye(2)
            A[rows, ib : ib + 2] = np.eye(2)
            if k > 1:
                A[rows, ip_prev : ip_prev + 2] = -np.eye(2)
                A[rows, ip_prev + 2 : ip_prev + 4] = -sigma * np.eye(2)
            # Kinematic limits l_min <= R_{k-1}^T (p_k - p_{k-1}) <= l_max.
            y_lo, y_hi = (cfg.step_y_min, cfg.step_y_max) if landing == "left" else (-cfg.step_y_max, -cfg.step_y_min)
            g_rows = 4 * (k - 1)
            G[g_rows : g_rows + 2, ip : ip + 2] = rot_prev.T
            G[g_rows + 2 : g_rows + 4, ip : ip + 2] = -rot_prev.T
            if k > 1:
                G[g_rows : g_rows + 2, ip_prev : ip_prev + 2] = -rot_prev.T
                G[g_rows + 2 : g_rows + 4, ip_prev : ip_prev + 2] = rot_prev.T
            h[g_rows : g_rows + 4] = (cfg.step_x_max, y_hi, -cfg.step_x_min, -y_lo)
            # Nominal solution in the local frame (fallback plan).
            p_k = p_prev + l_ref
            x_nom[ip : ip + 2] = p_k
            x_nom[ib : ib + 2] = b_ref
            p_prev = p_k
        if self._n_travel:  # next_swing_travel: |p_2 - p_0| along the stance heading (p_0 = 0 here)
            r = 4 * n_s
            G[r, 4] = 1.0
            G[r + 1, 4] = -1.0
            h[r] = h[r + 1] = cfg.next_swing_travel
        if self._n_slope:  # step_y_slope: +-s [R^T l_k]_x + sigma_k [R^T l_k]_y <= step_y_max (outward corners)
            r = 4 * n_s + self._n_travel
            for k in range(1, n_s + 1):
                sy = 1.0 if sides[k - 1] == "left" else -1.0
                rot_prev = _rot((k - 1) * nom.yaw_step)
                ip, ip_prev = 4 * (k - 1), 4 * (k - 2)
                for j, sx in enumerate((1.0, -1.0)):
                    row = np.array([sx * cfg.step_y_slope, sy]) @ rot_prev.T
                    G[r + 2 * (k - 1) + j, ip : ip + 2] = row
                    if k > 1:
                        G[r + 2 * (k - 1) + j, ip_prev : ip_prev + 2] = -row
                    h[r + 2 * (k - 1) + j] = cfg.step_y_max
        i_eta = self._i_eta
        P[i_eta, i_eta] = cfg.weight_eta
        q[i_eta] = -cfg.weight_eta * sigma
        G[-2, i_eta] = 1.0
        G[-1, i_eta] = -1.0
        x_nom[i_eta] = sigma
        self._nominal = nom
        self._sides = tuple(sides)
        self._rel_yaws = nom.yaw_step * np.arange(1, n_s + 1)
        self._nominal_x = x_nom

    # --- the 500 Hz path -------------------------------------------------------------------------------
    def plan(self, xi, stance_pos, stance_yaw: float, stance_side: str, t0: float, command=(0.0, 0.0, 0.0)):
        """Solve eq 23 for the current state and return a :class:`StepPlan`.

        Args:
            xi: measured DCM ``(x, y)`` in the world frame [m].
            stance_pos: current stance foot (CoP) position ``p_0 = (x, y)`` in the world frame [m].
            stance_yaw: stance foot yaw ``psi_0`` in the world frame [rad].
            stance_side: ``"right"`` or ``"left"``, the foot in stance.
            t0: time elapsed in the current step [s], >= 0.
            command: ``(v_x [m/s], v_y [m/s], yaw_rate [rad/s])`` in the heading frame of the stance foot.

        Returns:
            The plan; ``plan.found`` is False when the QP failed and a fallback (the previous solution of the
            same step, else the nominal gait) was returned.

        Raises:
            InputError: (a ``ValueError``) for a wrong shape, a non-finite value, a negative ``t0`` or an
                unknown ``stance_side``.
        """
        xi_x, xi_y = _pair(xi, "xi")
        p0x, p0y = _pair(stance_pos, "stance_pos")
        yaw = _scalar(stance_yaw, "stance_yaw")
        t0 = _scalar(t0, "t0")
        if t0 < 0.0:
            raise InputError(f"t0={t0} but must be >= 0 (time elapsed in the current step)")
        if stance_side not in ("right", "left"):
            raise InputError(f"stance_side={stance_side!r} but must be 'right' or 'left'")
        cmd = command
        if not (isinstance(cmd, tuple) and len(cmd) == 3):
            cmd = _command(command)
        else:
            c0, c1, c2 = cmd
            if type(c0) is not float or type(c1) is not float or type(c2) is not float:
                if isinstance(c0, float) and isinstance(c1, float) and isinstance(c2, float):
                    # e.g. np.float64 entries: the tuple _command would return, without its generators
                    cmd = (float(c0), float(c1), float(c2))
                    if not (_isfinite(cmd[0]) and _isfinite(cmd[1]) and _isfinite(cmd[2])):
                        raise InputError(f"command={command!r} contains NaN or inf")
                else:
                    cmd = _command(command)
        if self._jit:
            return self._plan_compiled(xi_x, xi_y, p0x, p0y, yaw, stance_side, t0, cmd)
        return self._plan_checked(xi_x, xi_y, p0x, p0y, yaw, stance_side, t0, cmd)

    def _plan_checked(
        self,
        xi_x: float,
        xi_y: float,
        p0x: float,
        p0y: float,
        yaw: float,
        stance_side: str,
        t0: float,
        cmd: tuple[float, float, float],
    ) -> StepPlan:
        """Private fast path: :meth:`plan` without its input checks.

        Every argument must already be a finite Python float, ``t0 >= 0``, ``stance_side`` in
        ``("right", "left")`` and ``cmd`` a tuple of three finite floats (what :meth:`plan` passes).
        """
        if self._jit:
            return self._plan_compiled(xi_x, xi_y, p0x, p0y, yaw, stance_side, t0, cmd)
        key = self._key
        if key is None or key[0] != stance_side or key[1] != cmd:
            self._load(stance_side, cmd)
        self._t0 = t0
        self._apply_reach(p0x, p0y, yaw)
        omega = self.omega
        # Current DCM offset in the stance heading frame, brought back to the start of the step (eq 21).
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = xi_x - p0x, xi_y - p0y
        decay = math.exp(-omega * t0)
        b0x = (c * dx + s * dy) * decay
        b0y = (-s * dx + c * dy) * decay
        a_eta = self._a_eta  # views of qp.A[:2, i_eta] and qp.h[-2:], set once
        a_eta[0] = -b0x
        a_eta[1] = -b0y
        t_lo = t0 if t0 > self._t_min else self._t_min  # max(t_min, t0)
        t_hi = t_lo if t_lo > self._t_max else self._t_max  # max(t_max, t_lo)
        eta_lo, eta_hi = math.exp(omega * t_lo), math.exp(omega * t_hi)
        h_eta = self._h_eta
        h_eta[0] = eta_hi
        h_eta[1] = -eta_lo
        res, x = self._solve_within_reach((p0x, p0y, yaw, stance_side, cmd), eta_lo, eta_hi)
        plan = self._output(x, b0x, b0y, p0x, p0y, c, s, yaw, t0, res)
        self._T_ref = plan.T
        return plan

    def set_swing_origin(self, origin) -> None:
        """Start a step: the swing foot lifts off at ``origin`` (world ``(x, y)`` [m]; None: no reach bound).

        Until the next call, the first foothold of every plan stays within ``config.swing_speed * T_ref`` of
        ``origin`` along each axis of the stance heading frame (intersected with the kinematic limits of eq 23),
        ``T_ref`` being the latest planned duration of this step (``step_duration`` until the first plan), at
        least ``t_min``. Both the NumPy and the compiled path apply it (in Python, to the QP's ``h``), and a plan
        that shortens the step past that reach is re-solved with its own duration (:meth:`_reach_lags`).
        """
        self._swing_origin = None if origin is None else (float(origin[0]), float(origin[1]))
        self._swing_now = self._swing_origin
        self._T_ref = float(self.config.step_duration)

    def set_hip_reach(self, hip) -> None:
        """The swing hip's predicted position at touchdown (world ``(x, y)`` [m]; None: no hip reach bound).

        Until the next call, the first foothold of every plan stays within ``config.leg_reach`` of ``hip`` along
        each axis of the stance heading frame, after the kinematic limits and the swing reach (where they do not
        meet, the point of those nearest the hip's interval). The controller gives it every tick.
        """
        self._hip = None if hip is None else (float(hip[0]), float(hip[1]))

    def set_swing_state(self, position, velocity, acceleration) -> None:
        """The swing reference's present horizontal state, for ``config.swing_acceleration`` (None: no bound).

        Each argument is a world ``(x, y)``: the position of the foot's contact-point centre (the point the
        footholds are for) [m], its velocity [m/s] and acceleration [m/s^2]. Until the next call, the first
        foothold of every plan stays where the quintic of eq 24 from this state to the foothold at rest, over
        ``T_ref - t_0`` (:meth:`set_swing_origin`), keeps ``|acceleration| <= config.swing_acceleration`` along
        each axis of the stance heading frame (:func:`quintic_reach`). The controller gives it every tick.
        """
        if position is None:
            self._swing_state = None
            return
        self._swing_state = (
            float(position[0]), float(position[1]), float(velocity[0]), float(velocity[1]),
            float(acceleration[0]), float(acceleration[1]),
        )  # fmt: skip

    def set_swing_position(self, position) -> None:
        """The swing foot's present horizontal position (world ``(x, y)`` [m]) for ``config.swing_dcm_gain``.

        The swing term of the first-step constraint covers the rest of the swing, ``kappa (p_1 - o)`` with
        ``o`` this position (the part already swung is in the measured DCM); until it is given, ``o`` is the
        lift-off point of :meth:`set_swing_origin`.
        """
        self._swing_now = None if position is None else (float(position[0]), float(position[1]))

    def _solve_within_reach(self, frame: tuple, eta_lo: float, eta_hi: float):
        """Solve eq 23 (both paths), re-solving while the plan lags its own swing reach (:meth:`_reach_lags`).

        ``frame`` is ``(p0x, p0y, yaw, stance_side, cmd)``; returns ``(res, x)``, ``x`` the solution or fallback.
        """
        res = self.qp.solve()
        x = self._solution_or_fallback(res, frame, eta_lo, eta_hi)
        for _ in range(_REACH_ITERATIONS):
            if not self._reach_lags(x, res):
                break
            self._apply_reach(frame[0], frame[1], frame[2])
            res = self.qp.solve()
            x = self._solution_or_fallback(res, frame, eta_lo, eta_hi)
        return res, x

    def _reach_lags(self, x: np.ndarray, res) -> bool:
        """Whether the plan must be re-solved: its step is shorter than the swing reach assumed, its foothold beyond.

        True when the solution's duration is shorter than the one the swing reach was built with and its first
        foothold lies beyond the reach of that shorter duration; then ``_T_ref`` takes the solution's duration.
        Eq 23 optimizes the duration (``eta``) together with the footholds, and the reach bound, linear in the
        duration, is written from the previous plan's. When a plan shortens the step it can keep the foothold
        on the longer step's reach: 32 mm beyond the 2 m/s reach (T cut 0.196 -> 0.168 s) in the recovery
        step of ``tests/test_behaviour.py::test_first_foothold_stays_within_the_swing_foots_reach``. Re-solving
        with the new duration, at most ``_REACH_ITERATIONS`` times, converges to a plan within its own reach.
        """
        if not res.found or (self._o_local is None and self._sw_local is None):
            return False
        T = math.log(float(x[self._i_eta])) / self.omega
        if max(T, self._t_min) >= max(self._T_ref, self._t_min) - 1e-9:  # not shorter than the reach assumed
            return False
        px, py = float(x[0]), float(x[1])
        o = self._o_local
        if o is not None:
            reach = self.config.swing_speed * max(T, self._t_min)
            inside = abs(px - o[0]) <= reach + 1e-6 and abs(py - o[1]) <= reach + 1e-6
        else:
            inside = True
        box = self._acceleration_box(T)
        if box is not None:
            inside = inside and box[0] - 1e-6 <= px <= box[1] + 1e-6 and box[2] - 1e-6 <= py <= box[3] + 1e-6
        if inside:
            return False
        self._T_ref = T
        return True

    def _acceleration_box(self, T: float) -> tuple[float, float, float, float] | None:
        """The heading-frame ``(x_lo, x_hi, y_lo, y_hi)`` of ``config.swing_acceleration`` for a step of ``T``."""
        st = self._sw_local
        if st is None:
            return None
        a_max = self.config.swing_acceleration
        tau = max(T, self._t_min) - self._t0
        x_lo, x_hi = quintic_reach(st[0], st[2], st[4], tau, a_max)
        y_lo, y_hi = quintic_reach(st[1], st[3], st[5], tau, a_max)
        return x_lo, x_hi, y_lo, y_hi

    def _apply_reach(self, p0x: float, p0y: float, yaw: float) -> None:
        """Write the first step's bounds (rows 0-3 of ``h``): the kinematic limits cut by the swing reach."""
        x_hi, y_hi, nx_lo, ny_lo = self._h_first
        x_lo, y_lo = -nx_lo, -ny_lo
        origin = self._swing_origin
        reach = self.config.swing_speed * max(self._T_ref, self._t_min)
        ox = oy = 0.0
        if origin is not None:
            c, s = math.cos(yaw), math.sin(yaw)
            dx, dy = origin[0] - p0x, origin[1] - p0y
            ox, oy = c * dx + s * dy, -s * dx + c * dy  # lift-off point in the stance heading frame
        self._o_local = None
        if origin is not None and math.isfinite(reach):
            x_lo, x_hi = _cut(x_lo, x_hi, ox - reach, ox + reach)
            y_lo, y_hi = _cut(y_lo, y_hi, oy - reach, oy + reach)
            self._o_local = (ox, oy)
        self._sw_local = None
        st = self._swing_state
        if st is not None and math.isfinite(self.config.swing_acceleration):  # what is left of the swing
            c, s = math.cos(yaw), math.sin(yaw)
            dx, dy = st[0] - p0x, st[1] - p0y
            self._sw_local = (
                c * dx + s * dy, -s * dx + c * dy, c * st[2] + s * st[3], -s * st[2] + c * st[3],
                c * st[4] + s * st[5], -s * st[4] + c * st[5],
            )  # fmt: skip
            bx_lo, bx_hi, by_lo, by_hi = self._acceleration_box(self._T_ref)
            x_lo, x_hi = _cut(x_lo, x_hi, bx_lo, bx_hi)
            y_lo, y_hi = _cut(y_lo, y_hi, by_lo, by_hi)
        hip, r_leg = self._hip, self.config.leg_reach
        if hip is not None and math.isfinite(r_leg):  # the swing leg's kinematic reach from its hip at touchdown
            c, s = math.cos(yaw), math.sin(yaw)
            dx, dy = hip[0] - p0x, hip[1] - p0y
            hx, hy = c * dx + s * dy, -s * dx + c * dy
            x_lo, x_hi = _cut(x_lo, x_hi, hx - r_leg, hx + r_leg)
            y_lo, y_hi = _cut(y_lo, y_hi, hy - r_leg, hy + r_leg)
        h = self.qp.h
        h[0], h[1], h[2], h[3] = x_hi, y_hi, -x_lo, -y_lo
        if self._n_slope:  # step_y_slope: the first step's corner rows stay feasible in the box the reaches cut
            x_near = 0.0 if x_lo <= 0.0 <= x_hi else min(abs(x_lo), abs(x_hi))
            out_lo = y_lo if self._sides[0] == "left" else -y_hi  # the box's least outward width
            r = 4 * self.horizon + self._n_travel
            h[r] = h[r + 1] = max(self.config.step_y_max, self.config.step_y_slope * x_near + out_lo)
        # The swing leg's push on the DCM (config.swing_dcm_gain): (1 - kappa) p_1 + b_1 - b_0 eta = -kappa o.
        kappa = self.config.swing_dcm_gain
        A, b = self.qp.A, self.qp.b
        now = self._swing_now
        if kappa > 0.0 and now is not None:
            c, s = math.cos(yaw), math.sin(yaw)
            dx, dy = now[0] - p0x, now[1] - p0y
            A[0, 0] = A[1, 1] = 1.0 - kappa
            b[0], b[1] = -kappa * (c * dx + s * dy), -kappa * (-s * dx + c * dy)
        elif kappa > 0.0:
            A[0, 0] = A[1, 1] = 1.0
            b[0] = b[1] = 0.0

    def _solution_or_fallback(self, res, frame: tuple, eta_lo: float, eta_hi: float) -> np.ndarray:
        """The QP's solution, or on failure a fallback plan.

        The fallback is the previous solution of the same step and frame, else the nominal gait with ``eta``
        clipped to its bounds.
        """
        if res.found:
            self._last_frame = frame
            return res.x
        if res.x is not None and self._last_frame == frame:
            return res.x
        x = self._nominal_x.copy()
        i_eta = self._i_eta
        x[i_eta] = min(max(x[i_eta], eta_lo), eta_hi)
        return x

    def _plan_compiled(self, xi_x, xi_y, p0x, p0y, yaw, stance_side, t0, cmd) -> StepPlan:
        """:meth:`_plan_checked` with the kernels ``plan_inputs`` and ``plan_output`` (same contract)."""
        key = self._key
        if key is None or key[0] != stance_side or key[1] != cmd:
            self._load_compiled(stance_side, cmd)
        self._t0 = t0
        self._apply_reach(p0x, p0y, yaw)
        c, s, b0x, b0y, eta_lo, eta_hi = _kernels.plan_inputs(
            self._A, self._h, self._i_eta, xi_x, xi_y, p0x, p0y, yaw, t0, self._consts
        )
        res, x = self._solve_within_reach((p0x, p0y, yaw, stance_side, cmd), eta_lo, eta_hi)
        arr, eta, T = _kernels.plan_output(x, b0x, b0y, p0x, p0y, c, s, yaw, self._rel_yaws, self.omega)
        self._T_ref = T
        return self._step_plan(arr, eta, T, t0, res)

    def _output(self, x, b0x, b0y, p0x, p0y, c, s, yaw, t0, res) -> StepPlan:
        n_s = self.horizon
        xs = x.tolist()
        eta = xs[-1]
        T = math.log(eta) / self.omega
        # x alternates p_k, b_k (local frame): rotate them to the world frame in Python floats (a handful of
        # numpy calls cost more than the arithmetic), then one array holds footholds, offsets, yaws, dcm_end.
        ms = -s
        out = []
        app = out.append
        for j in range(0, 4 * n_s, 4):
            px, py = xs[j], xs[j + 1]
            app(p0x + (px * c + py * ms))
            app(p0y + (px * s + py * c))
        for j in range(2, 4 * n_s, 4):
            bx, by = xs[j], xs[j + 1]
            app(bx * c + by * ms)
            app(bx * s + by * c)
        for rel in self._rel_yaws_list:
            app(yaw + rel)
        ex, ey = b0x * eta, b0y * eta
        app(p0x + c * ex - s * ey)
        app(p0y + s * ex + c * ey)
        return self._step_plan(np.array(out), eta, T, t0, res)

    def _step_plan(self, arr: np.ndarray, eta: float, T: float, t0: float, res) -> StepPlan:
        """The :class:`StepPlan` from one array ``[footholds, offsets, yaws, dcm_end]`` (both paths)."""
        n_s = self.horizon
        n2 = 2 * n_s
        return StepPlan(
            arr[:n2].reshape(n_s, 2),
            arr[n2 : 2 * n2].reshape(n_s, 2),
            arr[2 * n2 : 2 * n2 + n_s],
            self._sides,
            T,
            eta,
            T - t0,
            arr[2 * n2 + n_s :],
            res.found,
            res.status,
            res.solve_time_s,
            res.iterations,
            self._nominal,
        )


# The quintic's acceleration on [0, tau] is a0 + (dp G(s) + dv tau H(s) + da tau^2 K(s)) / tau^2 at t = s tau
# (from quintic_coefficients); sampled where G, the shape of a rest-to-rest move, is not near zero.
_S = np.linspace(0.0, 1.0, 41)
_S = _S[np.abs(60.0 * _S * (1.0 - _S) * (1.0 - 2.0 * _S)) > 0.5]
_G = 60.0 * _S - 180.0 * _S**2 + 120.0 * _S**3
_H = -24.0 * _S + 84.0 * _S**2 - 60.0 * _S**3
_K = 3.0 * _S - 12.0 * _S**2 + 10.0 * _S**3


def quintic_reach(p0: float, v0: float, a0: float, tau: float, a_max: float) -> tuple[float, float]:
    """The interval of end positions a quintic (eq 24) from ``(p0, v0, a0)`` reaches at rest within ``a_max``.

    For the quintic of :func:`~momentum_wbc.planner.swing.quintic_coefficients` from ``(p0, v0, a0)`` to
    ``(p1, 0, 0)`` in ``tau`` seconds, the acceleration at ``t = s tau`` is
    ``a0 + (dp G(s) - (v0 + a0 tau) tau H(s) - a0 tau^2 K(s)) / tau^2`` with
    ``dp = p1 - p0 - v0 tau - a0 tau^2 / 2``, ``G = 60 s - 180 s^2 + 120 s^3``, ``H = -24 s + 84 s^2 - 60 s^3``,
    ``K = 3 s - 12 s^2 + 10 s^3``: linear in ``p1`` at each ``s``. The interval is the intersection over 38
    samples of ``s`` of ``|acceleration| <= a_max`` (from rest: ``|p1 - p0| <= a_max tau^2 / 5.77``). Where
    no end position meets it (the reference already accelerates harder), the one midway between the bounds.

    Returns:
        ``(lo, hi)`` [m]; ``(-inf, inf)`` for ``a_max = inf``.
    """
    if not math.isfinite(a_max):
        return -math.inf, math.inf
    tau = max(float(tau), 1e-3)
    t2 = tau * tau
    r = a0 * t2 - (v0 + a0 * tau) * tau * _H - a0 * t2 * _K  # everything but dp, times tau^2
    lim = a_max * t2
    pos = _G > 0.0
    lo_s = np.where(pos, (-lim - r) / _G, (lim - r) / _G)
    hi_s = np.where(pos, (lim - r) / _G, (-lim - r) / _G)
    lo, hi = float(lo_s.max()), float(hi_s.min())
    if lo > hi:
        lo = hi = 0.5 * (lo + hi)
    base = p0 + v0 * tau + 0.5 * a0 * t2
    return base + lo, base + hi


_REACH_ITERATIONS = 10  # re-solves of eq 23 when a plan shortens its step past its swing reach (_reach_lags)


def _cut(lo: float, hi: float, r_lo: float, r_hi: float) -> tuple[float, float]:
    """``[lo, hi]`` intersected with ``[r_lo, r_hi]``.

    If they do not meet: the point of ``[lo, hi]`` nearest the reach interval (the kinematic limits win, the QP
    stays feasible).
    """
    a, b = max(lo, r_lo), min(hi, r_hi)
    if a <= b:
        return a, b
    x = hi if r_lo > hi else lo
    return x, x


def _rot(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def _command(command) -> tuple[float, float, float]:
    if isinstance(command, np.ndarray):
        if command.shape != (3,):
            raise InputError(f"command has shape {command.shape} but should be (3,): (v_x, v_y, yaw_rate)")
        vals = tuple(float(v) for v in command)
    else:
        try:
            vals = tuple(float(v) for v in command)
        except (TypeError, ValueError) as err:
            raise InputError(f"command={command!r} but should be (v_x, v_y, yaw_rate)") from err
        if len(vals) != 3:
            raise InputError(f"command={command!r} but should be three numbers (v_x, v_y, yaw_rate)")
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"command={command!r} contains NaN or inf")
    return vals
