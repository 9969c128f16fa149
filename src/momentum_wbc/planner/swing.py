r"""Swing-foot trajectories: quintic polynomials (eq 24) re-planned every tick, continuous in acceleration.

Eq 24 is the fifth-order polynomial :math:`p_{ref}(t) = \sum_{i=0}^5 c_i t^i` on :math:`t_0 \le t \le T^*`. A
quintic is fixed by position, velocity and acceleration at both ends, so each re-plan starts **from the
reference's own state at the re-plan time** (not from the measured foot): the new polynomial then has the same
position, velocity and acceleration as the old one at that instant, and the reference is C2 across every
re-plan whatever the new target and touchdown time.

Horizontal (x, y): one quintic from the current reference state to the target with the touchdown velocity
``touchdown_velocity[:2]`` and zero acceleration at :math:`T^*` (or earlier, at ``horizontal_end_fraction`` of
the step, so that the foot comes down vertically over the foothold).

Vertical (z): two quintic segments joined at the apex, at ``apex_fraction`` of the step:

* lift: current state -> :math:`(z_{apex}, 0, a_{apex})` at :math:`t_{apex}`;
* descent: :math:`(z_{apex}, 0, a_{apex})` -> :math:`(z_{target}, \dot z_{td}, 0)` at :math:`T^*`,

with :math:`z_{apex} = \max(z_{lift\,off}, z_{target}) + h_{apex}` and the shared apex acceleration
:math:`a_{apex} = -6 \min(\Delta z_{up} / D_{up}^2, \Delta z_{down} / D_{down}^2)`. For a segment from rest, a
normalised end acceleration :math:`a D^2 / \Delta z` in :math:`[-6, 0]` keeps the quintic monotone (no
overshoot above the apex, no dip below the ground); the two segments share position, velocity and
acceleration at the apex, so z is C2 there too. Once the re-planned apex time is less than
``min_segment_time`` ahead (or past), only the descent segment is re-planned, from the current state.

Re-planning stops ``replan_cutoff`` before touchdown (a late target change would need large accelerations):
the last polynomial is kept. After :math:`T^*` the reference keeps moving at the touchdown velocity (so a late
contact is still searched for) with zero acceleration, which is C2 at :math:`T^*` since the end acceleration
is zero.

The per-tick re-plan and evaluation have two implementations: Python floats (``_Seg``, the reference) and,
when Numba is available, compiled kernels on one array of polynomial coefficients (``_kernels.swing_replan``,
``swing_eval``, ``swing_plan``), chosen at construction (``jit=None`` follows
:func:`momentum_wbc._jit.use_jit`). ``tests/test_jit_planner.py`` checks that they agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import use_jit
from .._validation import as_scalar, as_vector
from ..exceptions import InputError
from . import _kernels

__all__ = ["Quintic", "SwingConfig", "SwingTrajectory", "quintic_coefficients"]


def quintic_coefficients(p0, v0, a0, p1, v1, a1, duration: float) -> np.ndarray:
    """Coefficients ``c_0..c_5`` of the quintic of eq 24 meeting position/velocity/acceleration at both ends.

    ``p(tau) = sum_i c_i tau^i`` for ``tau`` in ``[0, duration]``, with ``p(0)=p0, p'(0)=v0, p''(0)=a0`` and
    ``p(D)=p1, p'(D)=v1, p''(D)=a1``. Works per coordinate on arrays of any common shape ``(d,)``.

    Returns:
        Array of shape (6, d) (or (6,) for scalar boundary values).

    Raises:
        InputError: ``duration`` not finite and > 0.
    """
    dur = float(duration)
    if not math.isfinite(dur) or dur <= 0.0:
        raise InputError(f"duration={duration} but must be finite and > 0")
    p0, v0, a0, p1, v1, a1 = (np.asarray(v, dtype=float) for v in (p0, v0, a0, p1, v1, a1))
    d2, d3, d4, d5 = dur**2, dur**3, dur**4, dur**5
    # Closed form of the 3x3 solve for c_3, c_4, c_5 after c_0 = p0, c_1 = v0, c_2 = a0 / 2.
    dp = p1 - p0 - v0 * dur - 0.5 * a0 * d2
    dv = v1 - v0 - a0 * dur
    da = a1 - a0
    c3 = (10.0 * dp - 4.0 * dv * dur + 0.5 * da * d2) / d3
    c4 = (-15.0 * dp + 7.0 * dv * dur - da * d2) / d4
    c5 = (6.0 * dp - 3.0 * dv * dur + 0.5 * da * d2) / d5
    return np.stack([p0, v0, 0.5 * a0, c3, c4, c5])


class Quintic:
    """A quintic segment ``p(t) = sum c_i (t - t_start)^i`` on ``[t_start, t_start + duration]`` (eq 24).

    Outside the interval it is extended with the boundary acceleration held constant, which keeps it C2 at
    both ends (for a swing, whose end acceleration is zero, the foot keeps the touchdown velocity).

    Args:
        t_start: start time [s].
        duration: length of the segment [s], > 0.
        start: ``(position, velocity, acceleration)`` at ``t_start``, arrays of shape (d,).
        end: ``(position, velocity, acceleration)`` at the end.
    """

    def __init__(self, t_start: float, duration: float, start, end):
        self.t_start = float(t_start)
        self.duration = float(duration)
        self.coeffs = quintic_coefficients(*start, *end, self.duration)
        self._end = tuple(np.array(v, dtype=float) for v in end)
        self._start = tuple(np.array(v, dtype=float) for v in start)

    @property
    def t_end(self) -> float:
        """End time [s]."""
        return self.t_start + self.duration

    def __repr__(self) -> str:
        return f"Quintic(t_start={self.t_start}, duration={self.duration}, coeffs={self.coeffs.tolist()})"

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at time ``t`` [s]."""
        tau = float(t) - self.t_start
        if tau > self.duration:
            p1, v1, a1 = self._end
            dt = tau - self.duration
            return p1 + dt * (v1 + 0.5 * dt * a1), v1 + dt * a1, a1.copy()
        if tau < 0.0:
            p0, v0, a0 = self._start
            return p0 + tau * (v0 + 0.5 * tau * a0), v0 + tau * a0, a0.copy()
        c = self.coeffs
        pos = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))))
        vel = c[1] + tau * (2.0 * c[2] + tau * (3.0 * c[3] + tau * (4.0 * c[4] + tau * 5.0 * c[5])))
        acc = 2.0 * c[2] + tau * (6.0 * c[3] + tau * (12.0 * c[4] + tau * 20.0 * c[5]))
        return pos, vel, acc


@dataclass(frozen=True)
class SwingConfig:
    """Swing trajectory parameters.

    Attributes:
        apex_height: foot clearance above the higher of lift-off and target heights [m] (BRUCE: 0.035).
        apex_fraction: time of the apex as a fraction of the step duration (0.5: mid-swing).
        touchdown_velocity: foot velocity at the planned touchdown, world frame [m/s]; a small downward
            z-velocity makes contact happen even if the ground is slightly lower than expected.
        replan_cutoff: no re-planning in the last ``replan_cutoff`` seconds before touchdown (BRUCE: 0.05).
        min_segment_time: below this time to the apex, only the descent segment is re-planned [s].
        late_descent_acceleration: after the planned touchdown :math:`T^*` without contact, the z reference
            accelerates downwards at this rate [m/s^2] on top of the touchdown velocity, up to
            ``late_descent_speed`` (BRUCE's own controller keeps the swing foot descending after T). On ground
            lower than the target (stepping down from a 1 cm board) the foot at 5 cm/s needs 0.2 s to reach it,
            twice the touch-down time-out (docs/terrain_diagnosis.md); at 10 m/s^2 (0.3 m/s) it covers 1 cm in
            about 40 ms.
            0 keeps the touchdown velocity (the reference before issue #13).
        late_descent_speed: largest downward speed of that late descent [m/s].
        horizontal_end_fraction: the horizontal (x, y) quintic reaches the target, at the touchdown velocity's
            x and y, at this fraction of the step (lift-off to :math:`T^*`) instead of at :math:`T^*` (1, the
            default: eq 24 as the paper). Below 1 the last part of the descent is vertical over the foothold:
            a foot coming down next to a board's side meets the floor or the board's top instead of the side.
            Measured worse, not better: 0.85 on 2 cm boards, proposed, 1 of 10 seeds walk against 6 at 1
            (docs/terrain_diagnosis.md, "2 cm boards"). Once that time is less than ``min_segment_time``
            ahead, a re-plan ends the horizontal segment at :math:`T^*`.
    """

    apex_height: float = 0.035
    apex_fraction: float = 0.5
    touchdown_velocity: tuple[float, float, float] = (0.0, 0.0, -0.05)
    replan_cutoff: float = 0.05
    min_segment_time: float = 0.01
    late_descent_acceleration: float = 10.0
    late_descent_speed: float = 0.3
    horizontal_end_fraction: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.apex_height) and self.apex_height > 0.0):
            raise InputError(f"apex_height={self.apex_height} but must be finite and > 0")
        if not 0.0 < self.apex_fraction < 1.0:
            raise InputError(f"apex_fraction={self.apex_fraction} but must lie in (0, 1)")
        if len(self.touchdown_velocity) != 3 or not all(math.isfinite(v) for v in self.touchdown_velocity):
            raise InputError(f"touchdown_velocity={self.touchdown_velocity} but must be three finite numbers")
        if not (math.isfinite(self.replan_cutoff) and self.replan_cutoff >= 0.0):
            raise InputError(f"replan_cutoff={self.replan_cutoff} but must be finite and >= 0")
        if not (math.isfinite(self.min_segment_time) and self.min_segment_time > 0.0):
            raise InputError(f"min_segment_time={self.min_segment_time} but must be finite and > 0")
        if not (math.isfinite(self.late_descent_acceleration) and self.late_descent_acceleration >= 0.0):
            raise InputError(f"late_descent_acceleration={self.late_descent_acceleration} but must be finite and >= 0")
        if not (math.isfinite(self.late_descent_speed) and self.late_descent_speed >= 0.0):
            raise InputError(f"late_descent_speed={self.late_descent_speed} but must be finite and >= 0")
        if not 0.0 < self.horizontal_end_fraction <= 1.0:
            raise InputError(f"horizontal_end_fraction={self.horizontal_end_fraction} but must lie in (0, 1]")


class SwingTrajectory:
    """Swing-foot reference from lift-off to touchdown, re-planned towards moving targets (eq 24).

    Usage: :meth:`start` at lift-off, :meth:`replan` every tick with the planner's new foothold and touchdown
    time, :meth:`evaluate` for the reference fed to the WBC. Positions are 3-D, world frame.

    Args:
        config: swing parameters.
        jit: use the compiled kernels (None: when Numba is available, see :mod:`momentum_wbc._jit`); False
            keeps the Python-float path, the reference the kernels are tested against.
    """

    def __init__(self, config: SwingConfig | None = None, *, jit: bool | None = None):
        self.config = config if config is not None else SwingConfig()
        self._xy: _Seg | None = None
        self._z_up: _Seg | None = None
        self._z_down: _Seg | None = None
        self._started = False
        self.t_liftoff = 0.0
        self.t_touchdown = 0.0
        self.z_liftoff = 0.0
        self.target = np.zeros(3)
        self._jit = use_jit(jit)
        if self._jit:
            # Compiled path: the segments live in one array (rows x, y, z_up, z_down; see _kernels).
            self._seg = np.zeros((4, _kernels.SEG_COLS))
            self._flags = np.zeros(1, dtype=np.int64)
            self._spar_config: SwingConfig | None = None
            self._spar = np.zeros(_kernels.N_SPAR)

    def __repr__(self) -> str:
        return (
            f"SwingTrajectory(config={self.config!r}, t_liftoff={self.t_liftoff}, "
            f"t_touchdown={self.t_touchdown}, target={self.target.tolist()})"
        )

    @property
    def started(self) -> bool:
        """True once :meth:`start` has been called."""
        return self._started

    @property
    def t_apex(self) -> float:
        """Apex time [s] for the current touchdown time."""
        return self.t_liftoff + self.config.apex_fraction * (self.t_touchdown - self.t_liftoff)

    def start(self, t: float, position, target, t_touchdown: float, velocity=None, acceleration=None) -> None:
        """Begin a swing at lift-off time ``t`` from the measured foot state.

        Args:
            t: lift-off time [s].
            position: foot position at lift-off [m], shape (3,).
            target: touchdown position [m], shape (3,).
            t_touchdown: planned touchdown time [s], > ``t``.
            velocity: foot velocity at lift-off [m/s] (default zero).
            acceleration: foot acceleration at lift-off [m/s^2] (default zero).

        Raises:
            InputError: wrong shapes, non-finite values, or ``t_touchdown <= t``.
        """
        t = _time(t, "t")
        pos = as_vector(position, "position", 3)
        vel = np.zeros(3) if velocity is None else as_vector(velocity, "velocity", 3)
        acc = np.zeros(3) if acceleration is None else as_vector(acceleration, "acceleration", 3)
        t_td = _time(t_touchdown, "t_touchdown")
        if t_td <= t:
            raise InputError(f"t_touchdown={t_td} but must be later than the lift-off time t={t}")
        self.t_liftoff = t
        self.z_liftoff = float(pos[2])
        self._plan(t, (pos.tolist(), vel.tolist(), acc.tolist()), as_vector(target, "target", 3), t_td)

    def replan(self, t: float, target, t_touchdown: float, state=None) -> bool:
        """Re-plan towards a new target and touchdown time from the reference state at ``t`` (C2).

        Args:
            t: current time [s].
            target: new touchdown position [m], shape (3,).
            t_touchdown: new planned touchdown time [s].
            state: optional ``(position, velocity, acceleration)`` to start from instead of the reference's
                own state at ``t`` (continuity is then the caller's responsibility).

        Returns:
            True if re-planned; False inside the last ``replan_cutoff`` seconds (of the old or the new
            touchdown time) or when ``t_touchdown`` is not after ``t``: the previous polynomials are kept.

        Raises:
            InputError: :meth:`start` not called, or non-finite / wrong-shape input.
        """
        if not self._started:
            raise InputError("replan() called before start(): no swing trajectory to re-plan")
        t = _time(t, "t")
        tgt = as_vector(target, "target", 3)
        t_td = _time(t_touchdown, "t_touchdown")
        if state is None:
            return self._replan(t, tgt, t_td)
        cutoff = self.config.replan_cutoff
        if t >= self.t_touchdown - cutoff or t >= t_td - cutoff or t_td <= t:
            return False
        start = tuple(
            as_vector(v, name, 3).tolist()
            for v, name in zip(state, ("position", "velocity", "acceleration"), strict=True)
        )
        self._plan(t, start, tgt, t_td)
        return True

    def _replan(self, t: float, target: np.ndarray, t_td: float) -> bool:
        """:meth:`replan` from the reference's own state without the input checks (internal hot path).

        ``t`` and ``t_td`` are floats, ``target`` a finite float array of shape (3,) (the caller's duty).
        """
        if self._jit:
            if self._spar_config is not self.config:
                self._load_config()
            if _kernels.swing_replan(
                self._seg, self._flags, self._spar, t, target, t_td, self.t_touchdown, self.t_liftoff, self.z_liftoff
            ):
                self.t_touchdown = t_td
                self.target = target.copy()
                return True
            return False
        cutoff = self.config.replan_cutoff
        if t >= self.t_touchdown - cutoff or t >= t_td - cutoff or t_td <= t:
            return False
        self._plan(t, self._eval(t), target, t_td)
        return True

    def _plan(self, t: float, start, target: np.ndarray, t_td: float) -> None:
        """Plan from ``start = (pos, vel, acc)``, each a sequence of 3 floats, to ``target`` at ``t_td``."""
        self._started = True
        if self._jit:
            if self._spar_config is not self.config:
                self._load_config()
            (px, py, pz), (vx, vy, vz), (ax, ay, az) = start
            _kernels.swing_plan(
                self._seg, self._flags, self._spar, t, px, py, pz, vx, vy, vz, ax, ay, az,
                np.ascontiguousarray(target, dtype=float), t_td, self.t_liftoff, self.z_liftoff,
            )  # fmt: skip
            self.t_touchdown = t_td
            self.target = target.copy()
            return
        cfg = self.config
        (px, py, pz), (vx, vy, vz), (ax, ay, az) = start
        vtx, vty, vtz = (float(v) for v in cfg.touchdown_velocity)
        tx, ty, tz = target.tolist()
        self.t_touchdown = t_td
        self.target = target.copy()
        dur = t_td - t
        dur_xy = self.t_liftoff + cfg.horizontal_end_fraction * (t_td - self.t_liftoff) - t
        if dur_xy < cfg.min_segment_time:
            dur_xy = dur
        self._xy = _Seg(t, dur_xy, ((px, vx, ax, tx, vtx, 0.0), (py, vy, ay, ty, vty, 0.0)))
        t_apex = self.t_apex
        z_apex = max(self.z_liftoff, tz) + cfg.apex_height
        if t_apex - t >= cfg.min_segment_time:
            d_up, d_down = t_apex - t, t_td - t_apex
            rise = max(z_apex - pz, 0.0)
            fall = z_apex - tz
            a_apex = -6.0 * min(rise / d_up**2, fall / d_down**2)
            self._z_up = _Seg(t, d_up, ((pz, vz, az, z_apex, 0.0, a_apex),))
            self._z_down = _Seg(t_apex, d_down, ((z_apex, 0.0, a_apex, tz, vtz, 0.0),))
        else:
            self._z_up = None
            self._z_down = _Seg(t, dur, ((pz, vz, az, tz, vtz, 0.0),))

    def _load_config(self) -> None:
        """Copy the (frozen) configuration into the kernels' parameter vector (again if it is replaced)."""
        self._spar[:] = _kernels.swing_parameters(self.config)
        self._spar_config = self.config

    def _eval(self, t: float) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """:meth:`evaluate` as tuples of floats (``t`` a float, :meth:`start` called)."""
        if self._jit:
            p, v, a = _kernels.swing_eval(self._seg, self._flags, t)
        else:
            (px, py), (vx, vy), (ax, ay) = self._xy.evaluate(t)
            up = self._z_up
            seg = up if up is not None and t < up.t_end else self._z_down
            (pz,), (vz,), (az,) = seg.evaluate(t)
            p, v, a = (px, py, pz), (vx, vy, vz), (ax, ay, az)
        if t > self.t_touchdown and self.config.late_descent_acceleration > 0.0:
            p, v, a = self._late_descent(t, p, v, a)
        return p, v, a

    def _late_descent(self, t: float, p, v, a):
        """The late-contact descent after :math:`T^*` (``SwingConfig.late_descent_acceleration``), both paths.

        On top of the polynomial's extension at the touchdown velocity, z gets ``-a dt^2 / 2`` (``dt = t - T^*``)
        until the extra downward speed reaches ``late_descent_speed``, then a constant extra speed: C1 at
        :math:`T^*` and at the speed limit (the acceleration steps, which the swing PD of eq 28 absorbs).
        """
        cfg = self.config
        acc, vmax = cfg.late_descent_acceleration, cfg.late_descent_speed
        dt = t - self.t_touchdown
        t_sat = vmax / acc
        if dt <= t_sat:
            dz, dv, da = -0.5 * acc * dt * dt, -acc * dt, -acc
        else:
            dz, dv, da = -0.5 * acc * t_sat * t_sat - vmax * (dt - t_sat), -vmax, 0.0
        return (p[0], p[1], p[2] + dz), (v[0], v[1], v[2] + dv), (a[0], a[1], a[2] + da)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference position, velocity and acceleration at ``t`` [s], each shape (3,), world frame.

        Raises:
            InputError: :meth:`start` not called.
        """
        if not self._started:
            raise InputError("evaluate() called before start(): no swing trajectory")
        pos, vel, acc = self._eval(float(t))
        return np.array(pos), np.array(vel), np.array(acc)


class _Seg:
    """Float-only form of :class:`Quintic` for a few coordinates (the swing's per-tick re-plan).

    Same operations in the same order as :func:`quintic_coefficients` and :meth:`Quintic.evaluate`, on Python
    floats instead of arrays of shape (d,): the results are bit-identical.

    Args:
        t_start: start time [s].
        duration: length [s], > 0 (not checked: the callers guarantee it).
        bc: per coordinate ``(p0, v0, a0, p1, v1, a1)``.
    """

    __slots__ = ("bc", "coeffs", "duration", "t_start")

    def __init__(self, t_start: float, duration: float, bc):
        self.t_start = t_start
        self.duration = dur = duration
        d2, d3, d4, d5 = dur**2, dur**3, dur**4, dur**5
        coeffs = []
        for p0, v0, a0, p1, v1, a1 in bc:
            dp = p1 - p0 - v0 * dur - 0.5 * a0 * d2
            dv = v1 - v0 - a0 * dur
            da = a1 - a0
            c3 = (10.0 * dp - 4.0 * dv * dur + 0.5 * da * d2) / d3
            c4 = (-15.0 * dp + 7.0 * dv * dur - da * d2) / d4
            c5 = (6.0 * dp - 3.0 * dv * dur + 0.5 * da * d2) / d5
            coeffs.append((p0, v0, 0.5 * a0, c3, c4, c5))
        self.coeffs = coeffs
        self.bc = bc

    @property
    def t_end(self) -> float:
        return self.t_start + self.duration

    def evaluate(self, t: float) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """Per-coordinate position, velocity, acceleration at ``t`` (as :meth:`Quintic.evaluate`)."""
        tau = t - self.t_start
        if tau > self.duration:
            dt = tau - self.duration
            ends = [b[3:] for b in self.bc]
            return (
                tuple(p1 + dt * (v1 + 0.5 * dt * a1) for p1, v1, a1 in ends),
                tuple(v1 + dt * a1 for _, v1, a1 in ends),
                tuple(a1 for _, _, a1 in ends),
            )
        if tau < 0.0:
            starts = [b[:3] for b in self.bc]
            return (
                tuple(p0 + tau * (v0 + 0.5 * tau * a0) for p0, v0, a0 in starts),
                tuple(v0 + tau * a0 for _, v0, a0 in starts),
                tuple(a0 for _, _, a0 in starts),
            )
        pos, vel, acc = [], [], []
        for c0, c1, c2, c3, c4, c5 in self.coeffs:
            pos.append(c0 + tau * (c1 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5)))))
            vel.append(c1 + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5))))
            acc.append(2.0 * c2 + tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5)))
        return pos, vel, acc


def _time(value, name: str) -> float:
    return as_scalar(value, name, "time in [s]")
