r"""DCM drift: the part of the measured DCM motion the LIPM of eq 20 does not explain, for the step planner.

The LIPM (eqs 18-20) says :math:`\dot\xi = \omega (\xi - p)` with the CoP :math:`p` at the stance foot. A
constant horizontal external force :math:`f` on the CoM adds :math:`f / (m \omega)`:

.. math::

    \dot\xi = \omega (\xi - p) + r, \qquad r = \frac{f}{m \omega},

which is the LIPM about the *effective* CoP :math:`p - r / \omega`. Any constant, unmodelled effect enters the
same way: on BRUCE the moment that lifts and swings the legs (31 % of the mass) moves the centroidal moment
pivot behind the foot (docs/walking_diagnosis.md measures :math:`r/\omega = 1.3` cm forward while stepping in
place), and a torso push of 10 N adds :math:`f / (m \omega^2) = 8.4` cm.

With :math:`u = r / \omega` constant, eq 21 about the effective CoP is
:math:`\xi(t) = (p - u) + (\xi_0 - p + u) e^{\omega t}`, and the inter-step constraints of eq 23 only involve
foothold *differences*, so the whole step QP of eq 23 accounts for the drift when it is given the shifted DCM
:math:`\xi + u` instead of :math:`\xi` (the footholds it returns are the physical ones). This is the
"lean into a known force" lever of issue #12: the planner places the feet for the force it has seen instead
of reacting to the DCM error it leaves, step after step.

:class:`DCMDriftEstimator` measures :math:`r` from the state the planner already has: the residual
:math:`r_k = (\xi_k - \xi_{k-1}) / \Delta t - \omega ((\xi_k + \xi_{k-1}) / 2 - p_{k-1})`, averaged over each
completed step and smoothed from step to step, :math:`u \leftarrow u + g (\bar r / \omega - u)`. Per step, not a
low-pass filter or a sliding window, because the residual varies a lot *within* a step (the touchdown impact and the
swing leg's acceleration: +5 cm early in the step, -2.5 cm late in it, while stepping in place): a sliding
window of 0.24 s (steps last 0.16-0.2 s) let that cycle reach the footholds and BRUCE fell in 0.8 s
(docs/walking_diagnosis.md). The first step after a start is not used: it holds the weight shift from double
support, which is no drift. The estimate
comes from the measured DCM, not from an observer, so it is the same in every controller mode: it sees the
force the WBC did *not* cancel (a compensated mode moves the CoP inside the foot against a sagittal force and
the residual drops accordingly; no mode can move it across a line foot, so a lateral force stays in it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..exceptions import InputError

__all__ = ["DCMDriftConfig", "DCMDriftEstimator"]


@dataclass(frozen=True)
class DCMDriftConfig:
    """Parameters of :class:`DCMDriftEstimator`.

    Attributes:
        enabled: give the planner the shifted DCM ``xi + u``; False gives it ``xi`` (the paper's eq 23).
        gain: step-to-step smoothing ``g`` of the estimate, in (0, 1] (1: the last step's mean alone).
        limit: bound on each component of the shift ``u`` [m]; 0.15 m is the shift of an 18 N force on BRUCE.
        min_step_time: steps shorter than this are not used [s] (a touchdown right after another one).
        weighting: how a step's residual samples are averaged. ``"mean"``: equally. ``"endpoint"``: by
            ``e^{omega (T - s)}``, ``s`` the sample's time in the step, i.e. ``u`` is the constant shift whose
            eq-21 effect on the DCM at the step's end equals that of the measured residual,
            ``int e^{omega (T - s)} r ds = u (e^{omega T} - 1)``. A residual early in the step moves the
            end-of-step DCM ``e^{omega T}`` (3.3 on BRUCE) times more than the same residual at its end; BRUCE's
            residual runs forward early in each step and back late, so the plain mean underrates it and the
            robot marched forward stepping in place (docs/walking_diagnosis.md, section 14).
        skip_first: the first step after :meth:`DCMDriftEstimator.reset` is not used (it started from the
            weight shift of double support with the DCM off its nominal offset; the residual itself does not
            depend on that, but the step is not a steady one).
        warm_start: the ``k``-th step used after a reset is folded in with gain ``max(gain, 1 / k)``: the running
            mean of the steps seen until it reaches the smoothing gain, instead of smoothing from a zero prior,
            which takes 3-4 steps to reach the estimate (BRUCE marched 4-5 cm per step meanwhile at the start
            of stepping in place, docs/walking_diagnosis.md, section 14).
    """

    enabled: bool = True
    gain: float = 0.5
    limit: float = 0.15
    min_step_time: float = 0.08
    weighting: str = "mean"
    skip_first: bool = True
    warm_start: bool = False

    def __post_init__(self):
        if not (math.isfinite(self.gain) and 0.0 < self.gain <= 1.0):
            raise InputError(f"gain={self.gain} but must lie in (0, 1]")
        if not (math.isfinite(self.limit) and self.limit >= 0.0):
            raise InputError(f"limit={self.limit} but must be finite and >= 0")
        if not (math.isfinite(self.min_step_time) and self.min_step_time >= 0.0):
            raise InputError(f"min_step_time={self.min_step_time} but must be finite and >= 0")
        if self.weighting not in ("mean", "endpoint"):
            raise InputError(f"weighting={self.weighting!r} but must be 'mean' or 'endpoint'")


class DCMDriftEstimator:
    """Per-step estimate of the DCM drift ``u = r / omega`` (world frame, [m]).

    Args:
        omega: LIPM frequency [1/s] (eq 18).
        dt: update period [s].
        config: :class:`DCMDriftConfig`.

    Example:
        >>> est = DCMDriftEstimator(omega=5.0, dt=0.01, config=DCMDriftConfig(gain=1.0))
        >>> x = 0.0
        >>> for step in range(3):  # the DCM moves at 0.1 m/s with the CoP under it: r = 0.1 m/s
        ...     for _ in range(20):
        ...         u = est.update(x, 0.0, x, 0.0)
        ...         x += 0.001
        ...     u = est.touchdown()
        >>> round(u[0], 4)
        0.02
    """

    def __init__(self, omega: float, dt: float, config: DCMDriftConfig | None = None):
        self.config = config if config is not None else DCMDriftConfig()
        if not (math.isfinite(omega) and omega > 0.0 and math.isfinite(dt) and dt > 0.0):
            raise InputError(f"omega={omega}, dt={dt} but both must be finite and > 0")
        self.omega = float(omega)
        self.dt = float(dt)
        self._endpoint = self.config.weighting == "endpoint"
        self._decay = math.exp(-self.omega * self.dt)
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new start: the next completed step is skipped)."""
        self._prev: tuple[float, float, float, float] | None = None
        self._sx = self._sy = 0.0
        self._n = 0
        self._w = 1.0  # e^{-omega s} of the next sample ("endpoint" weighting)
        self._sw = 0.0  # the sum of the weights
        self._steps = 0
        self._used = 0  # steps folded into u since the reset
        self.u = (0.0, 0.0)
        self.last_step: tuple[float, float] | None = None

    def rotate(self, angle: float) -> tuple[float, float]:
        """Turn the estimate ``u`` by ``angle`` [rad] about the vertical, and return it.

        What the estimate holds is mostly the walker's own (the swing leg's moment, the touchdown impact), fixed
        in its heading frame, not in the world: the controller turns it with the gait's heading at every
        touchdown, before the step is folded in.
        """
        c, s = math.cos(angle), math.sin(angle)
        ux, uy = self.u
        self.u = (c * ux - s * uy, s * ux + c * uy)
        return self.u

    def update(self, xi_x: float, xi_y: float, p_x: float, p_y: float) -> tuple[float, float]:
        """Record the DCM ``xi`` and the CoP ``p`` planned for the coming period; return the shift ``u`` [m].

        The residual of the previous period is formed from the previous ``(xi, p)`` and this ``xi`` and added
        to the current step's sum; ``u`` itself changes only at :meth:`touchdown`.
        """
        prev = self._prev
        self._prev = (xi_x, xi_y, p_x, p_y)
        if prev is not None:
            w = self.omega
            # trapezoidal: the LIPM term at the period's mean DCM (second-order accurate in dt)
            rx = (xi_x - prev[0]) / self.dt - w * (0.5 * (xi_x + prev[0]) - prev[2])
            ry = (xi_y - prev[1]) / self.dt - w * (0.5 * (xi_y + prev[1]) - prev[3])
            if self._endpoint:
                k = self._w
                rx, ry = k * rx, k * ry
                self._sw += k
                self._w = k * self._decay
            self._sx += rx
            self._sy += ry
            self._n += 1
        return self.u

    def touchdown(self) -> tuple[float, float]:
        """End the step: fold its mean residual into ``u`` and return ``u``.

        The first step after :meth:`reset` and steps shorter than ``config.min_step_time`` are not used.
        """
        cfg = self.config
        n, self._n = self._n, 0
        sx, sy = self._sx, self._sy
        sw = self._sw if self._endpoint else float(n)
        self._sx = self._sy = self._sw = 0.0
        self._w = 1.0
        self._steps += 1
        if self._steps < (2 if cfg.skip_first else 1) or n == 0 or n * self.dt < cfg.min_step_time or not cfg.enabled:
            return self.u
        self._used += 1
        k = 1.0 / (self.omega * sw)
        #: the completed step's own mean residual ``r / omega`` (world x, y) [m], before smoothing
        self.last_step = (sx * k, sy * k)
        lim, g = cfg.limit, cfg.gain
        if cfg.warm_start:
            g = max(g, 1.0 / self._used)
        ux = self.u[0] + g * (sx * k - self.u[0])
        uy = self.u[1] + g * (sy * k - self.u[1])
        self.u = (min(max(ux, -lim), lim), min(max(uy, -lim), lim))
        return self.u
