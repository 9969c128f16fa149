"""The momentum observer alone, on a loop you own: a planar two-link arm with an unknown force at its tip.

What a user does each tick (paper eqs 6-8, 16):

1. measure the state and form the generalized momentum ``k = M(q) qdot``;
2. form the known part of its rate, ``C(q, qdot)^T qdot + tau - g(q)`` (here gravity enters the joint rows:
   the leg observer works in CoM coordinates, where it does not);
3. ``F_hat = observer.update(k, known)``, and map it to a Cartesian force with the Jacobian (eq 17).

The "plant" below is integrated by the user's own RK4 at 2 kHz; the observer runs at 500 Hz with
joint-velocity noise. Run ``python examples/observer_standalone.py``.
"""

import logging

import numpy as np

from momentum_wbc.observer import MomentumObserver, is_hurwitz, poles

LOG = logging.getLogger("observer_standalone")

# Two-link arm: link masses [kg], lengths [m], CoM distances [m], inertias about the CoMs [kg m^2].
M1, M2, L1, L2, R1, R2, I1, I2, G = 1.0, 0.8, 0.4, 0.35, 0.2, 0.17, 0.015, 0.01, 9.81


def mass_matrix(q):
    c2 = np.cos(q[1])
    a = I1 + I2 + M1 * R1**2 + M2 * (L1**2 + R2**2 + 2 * L1 * R2 * c2)
    b = I2 + M2 * (R2**2 + L1 * R2 * c2)
    return np.array([[a, b], [b, I2 + M2 * R2**2]])


def coriolis_matrix(q, qd):
    """Christoffel-symbol Coriolis matrix: dM/dt = C + C^T (eq 7)."""
    h = -M2 * L1 * R2 * np.sin(q[1])
    return np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])


def gravity(q):
    g1 = (M1 * R1 + M2 * L1) * G * np.cos(q[0]) + M2 * R2 * G * np.cos(q[0] + q[1])
    return np.array([g1, M2 * R2 * G * np.cos(q[0] + q[1])])


def tip_jacobian(q):
    s1, s12, c1, c12 = np.sin(q[0]), np.sin(q[0] + q[1]), np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])


def dynamics(x, tau, f_tip):
    q, qd = x[:2], x[2:]
    rhs = tau + tip_jacobian(q).T @ f_tip - coriolis_matrix(q, qd) @ qd - gravity(q)
    return np.concatenate([qd, np.linalg.solve(mass_matrix(q), rhs)])


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    dt, sub = 0.002, 4  # observer / control at 500 Hz, plant at 2 kHz
    observer = MomentumObserver.from_bandwidth(50.0, order=3, dt=dt, size=2)  # K = [25, 50, 100] 1/s
    LOG.info(
        "gains %s, poles %s rad/s, Hurwitz: %s",
        observer.gains[:, 0].round(3).tolist(),
        np.round(poles(observer.gains[:, 0]), 2).tolist(),
        is_hurwitz(observer.gains[:, 0]),
    )
    rng = np.random.default_rng(0)
    x = np.array([0.3, 0.6, 1.0, -0.5])  # already moving
    q_ref = np.array([0.5, 0.9])
    f_true = np.array([0.0, -3.0])  # 3 N down on the tip from t = 0.5 s
    tau = np.zeros(2)
    qd_meas = x[2:]
    observer.reset(momentum=mass_matrix(x[:2]) @ x[2:])  # start without a transient
    for n in range(int(1.5 / dt) + 1):
        t = n * dt
        q, qd_meas = x[:2], x[2:] + 0.01 * rng.standard_normal(2)  # 0.01 rad/s velocity noise
        k = mass_matrix(q) @ qd_meas  # eq 6
        known = coriolis_matrix(q, qd_meas).T @ qd_meas + tau - gravity(q)  # eq 8 without contacts
        F_hat = observer.update(k, known)
        f_hat = np.linalg.lstsq(tip_jacobian(q).T, F_hat, rcond=None)[0]  # eq 17
        if n % 50 == 0:
            LOG.info(
                "t=%.2f s  f_hat=[%+.3f, %+.3f] N  (true [%+.1f, %+.1f])",
                t,
                *f_hat,
                *(f_true if t > 0.5 else np.zeros(2)),
            )
        # The user's controller: PD + gravity compensation (no disturbance compensation here).
        tau = gravity(q) + 30.0 * (q_ref - q) - 3.0 * qd_meas
        f = f_true if t >= 0.5 else np.zeros(2)
        h = dt / sub
        for _ in range(sub):  # RK4 with tau and f held over the tick
            k1 = dynamics(x, tau, f)
            k2 = dynamics(x + h / 2 * k1, tau, f)
            k3 = dynamics(x + h / 2 * k2, tau, f)
            k4 = dynamics(x + h * k3, tau, f)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    LOG.info("final estimate %s N, true %s N", np.round(f_hat, 3).tolist(), f_true.tolist())


if __name__ == "__main__":
    main()
