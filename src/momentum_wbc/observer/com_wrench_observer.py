r"""CoM-wrench observer: the literature baseline of the paper's refs 25 (Zhu et al.) and 27 (Focchi et al.).

The centroidal momentum :math:`h_G = [m \dot c; L_G]` (world axes, angular part about the CoM) obeys, exactly,

.. math::

    \dot h_G = \sum_i \begin{bmatrix} f_i \\ (p_i - c) \times f_i \end{bmatrix}
             + \begin{bmatrix} m g \\ 0 \end{bmatrix} + w_{ext},

so a momentum observer (any order, :class:`MomentumObserver`) on the 6 coordinates of :math:`h_G`, fed with
the WBC's ground forces :math:`f_i` at the contact points :math:`p_i`, estimates the external wrench at the
CoM, :math:`\hat w_{ext} = [\hat f; \hat m_G]`. In CoM coordinates this is the CoM-row block of the
generalized disturbance, i.e. the compensation ``[w_hat, 0]`` of controller mode ``"com"``. Refs 25/27 use a
first-order observer (``ObserverConfig(order=1)``); the default here is the same design as the leg observer so
the two controller modes differ only in what they estimate.
"""

from __future__ import annotations

import numpy as np

from .._jit import use_jit
from .._validation import as_vector, check_positive
from ..exceptions import InputError
from . import _kernels as _k
from .momentum_observer import MomentumObserver, ObserverConfig

#: Standard gravity as a world-frame vector [m/s^2] (z up).
GRAVITY = (0.0, 0.0, -9.81)


class CoMWrenchObserver:
    """External wrench at the CoM from the centroidal momentum and the contact forces.

    Args:
        mass: total mass [kg].
        dt: observer period [s].
        config: gains (default :class:`ObserverConfig`).
        gravity: gravity vector in the world [m/s^2].
        jit: compiled :meth:`update` (:func:`momentum_wbc.observer._kernels.com_wrench_tick`) if True, the
            NumPy reference if False; None follows :func:`momentum_wbc._jit.jit_available`.

    Raises:
        InputError: non-positive mass or dt, bad gains or gravity.
    """

    def __init__(
        self, mass: float, dt: float, config: ObserverConfig | None = None, gravity=GRAVITY, *, jit: bool | None = None
    ):
        self.mass = check_positive(mass, "mass")
        self.dt = check_positive(dt, "dt")
        self.gravity = as_vector(gravity, "gravity", 3)
        self.config = config or ObserverConfig()
        self._jit = use_jit(jit)
        self.observer = MomentumObserver.from_config(self.config, self.dt, 6, jit=self._jit)
        # compiled path: [mass, gravity (3), known-wrench scratch (6)]
        self._prm = np.concatenate([[self.mass], self.gravity, np.zeros(6)])

    @classmethod
    def for_robot(
        cls, robot, dt: float, config: ObserverConfig | None = None, *, jit: bool | None = None
    ) -> CoMWrenchObserver:
        """Observer for a :class:`~momentum_wbc.model.base.RobotModel` (its mass and gravity)."""
        gravity = getattr(robot, "gravity_vector", GRAVITY)
        return cls(robot.mass, dt, config, gravity, jit=jit)

    def reset(self, hg=None) -> None:
        """Restart; with ``hg`` the next update integrates from it (else from the next update's momentum)."""
        self.observer.reset(momentum=None if hg is None else as_vector(hg, "hg", 6))

    def known_wrench(self, com, contact_pos, contact_forces) -> np.ndarray:
        """Sum of the contact wrenches about the CoM plus gravity, ``[sum f + m g; sum (p - c) x f]`` (6)."""
        c = as_vector(com, "com", 3)
        f = np.asarray(contact_forces, dtype=float)
        p = np.asarray(contact_pos, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise InputError(f"contact_pos has shape {p.shape} but should be (n, 3)")
        if f.shape not in (p.shape, (3 * p.shape[0],)):
            raise InputError(f"contact_forces has shape {f.shape} but should be {p.shape}")
        f = f.reshape(p.shape)
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(p))):
            raise InputError("contact_pos or contact_forces contains NaN or inf")
        out = np.empty(6)
        out[:3] = f.sum(axis=0) + self.mass * self.gravity
        out[3:] = np.cross(p - c, f).sum(axis=0)
        return out

    def update(self, hg, com, contact_pos, contact_forces) -> np.ndarray:
        """One tick: the estimated external wrench ``[f; m about the CoM]`` (6), world axes [N, N m].

        Args:
            hg: centroidal momentum ``[m cdot; L_G]`` (6), world axes.
            com: CoM position (3) [m].
            contact_pos: contact point positions (n x 3) [m].
            contact_forces: the WBC's forces at those points (n x 3) [N], world frame.
        """
        if self._jit:
            p, f = contact_pos, contact_forces
            if (
                type(hg) is np.ndarray
                and type(com) is np.ndarray
                and type(p) is np.ndarray
                and type(f) is np.ndarray
                and hg.dtype == np.float64
                and com.dtype == np.float64
                and p.dtype == np.float64
                and f.dtype == np.float64
                and hg.shape == (6,)
                and com.shape == (3,)
                and p.ndim == 2
                and p.shape[1] == 3
                and (f.shape == p.shape or f.shape == (3 * p.shape[0],))
            ):
                if f.ndim == 1:
                    f = f.reshape(p.shape)
                obs = self.observer
                est = np.empty(6)
                if _k.com_wrench_tick(hg, com, p, f, self._prm, obs._buf, obs._ib, est) == _k.ST_OK:
                    return est
            # other input types, or not finite: the NumPy checks convert or raise
        known = self.known_wrench(com, contact_pos, contact_forces)
        return self.observer.update(as_vector(hg, "hg", 6), known)

    def update_from_model(self, robot, f_gr) -> np.ndarray:
        """:meth:`update` with the robot's ``hg``, ``com`` and ``point_pos`` (after ``robot.update``)."""
        return self.update(robot.hg, robot.com, robot.point_pos, f_gr)

    def __repr__(self) -> str:
        """Constructor-like representation."""
        return f"CoMWrenchObserver(mass={self.mass}, dt={self.dt}, config={self.config!r})"
