"""Observer-order study in MuJoCo (paper section 4.1, Fig. 3): estimation error of orders 1-4 to a constant force.

BRUCE floats with gravity off (so no ground force enters and the estimate can be compared with the applied
force alone), its joints driven by a PD around a slowly oscillating posture so the legs move. From ``t_on`` a
constant world-frame force acts at the right foot (the contact-point centroid). Leg momentum observers of
orders 1-4 at the same bandwidth run side by side on the same trajectory, fed from the simulator's joint state
with seeded velocity noise (as an encoder-differentiated velocity would carry), and the force estimate at the
right foot is compared with the applied force.

The ranking depends on the noise level and the observer shape (docs/observer.md): with a Butterworth shape,
higher orders filter noise better but overshoot more.
"""

from __future__ import annotations

import json
import logging
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import load_robot
from ..observer import LegMomentumObserver, LegObserverConfig, ObserverConfig
from .plant import MujocoPlant

LOGGER = logging.getLogger(__name__)


@dataclass
class OrderStudyConfig:
    """Settings of :func:`run_order_study`.

    Attributes:
        orders: observer orders compared.
        bandwidth: Butterworth prototype frequency of every order [rad/s].
        force: applied force at the right foot, world frame [N].
        t_on: onset of the force [s].
        duration: simulated time [s].
        velocity_noise: standard deviation of the noise on the joint velocities fed to the observers [rad/s].
        dt: control and observer period [s].
        seed: noise seed.
        formulation: leg-observer formulation (``"exact"`` or ``"paper"``).
    """

    orders: tuple[int, ...] = (1, 2, 3, 4)
    bandwidth: float = 50.0
    force: tuple[float, float, float] = (3.0, 0.0, 0.0)
    t_on: float = 0.3
    duration: float = 1.5
    velocity_noise: float = 0.02
    dt: float = 0.002
    seed: int = 0
    formulation: str = "exact"


def run_order_study(out_dir: str | Path | None = None, config: OrderStudyConfig | None = None) -> dict:
    """Run the study; write ``order_study.json`` and ``observer_order.png`` to ``out_dir`` if given.

    Returns:
        ``{"config": ..., "orders": [{"order", "overshoot_pct", "rise_s", "settle_10pct_s", "steady_rmse_N"}],
        "t": [...], "error": {order: [...]}}`` (overshoot and rise of the estimate's projection on the force).
    """
    cfg = config or OrderStudyConfig()
    robot = load_robot("bruce")
    plant = MujocoPlant(robot)
    plant.model.opt.gravity[:] = 0.0
    q0 = robot.stand_configuration()
    q0[2] += 0.3
    plant.reset(q0)
    observers = {
        r: LegMomentumObserver(
            robot,
            cfg.dt,
            LegObserverConfig(observer=ObserverConfig(order=r, bandwidth=cfg.bandwidth), formulation=cfg.formulation),
        )
        for r in cfg.orders
    }
    rng = np.random.default_rng(cfg.seed)
    n_sub = int(round(cfg.dt / plant.model.opt.timestep))
    n = int(round(cfg.duration / cfg.dt))
    kp, kd = 20.0, 0.5
    q_nom = q0[7:].copy()
    center = np.mean([cp.offset for cp in robot.config.contact_points if cp.foot == "right"], axis=0)
    foot_body = plant.foot_body_ids[0]
    force = np.asarray(cfg.force, dtype=float)
    no_contact = np.zeros(robot.n_points, dtype=bool)
    zero_f = np.zeros((robot.n_points, 3))
    t_log = np.zeros(n)
    err = {r: np.zeros(n) for r in cfg.orders}
    proj = {r: np.zeros(n) for r in cfg.orders}
    u = force / max(float(np.linalg.norm(force)), 1e-12)
    tau = np.zeros(robot.nj)
    for k in range(n):
        t = plant.time
        if t >= cfg.t_on and plant.applied_body < 0:
            plant.set_push(foot_body, force, point_local=center)
        q, v = plant.state()
        v_meas = v.copy()
        v_meas[6:] += rng.normal(scale=cfg.velocity_noise, size=robot.nj)
        robot.update(q, v_meas)
        applied = plant.applied_force
        for r, obs in observers.items():
            est = obs.update(tau, zero_f, no_contact)
            err[r][k] = float(np.linalg.norm(est.f_hat[0] - applied))
            proj[r][k] = float(est.f_hat[0] @ u)
        t_log[k] = t
        q_ref = q_nom + 0.15 * np.sin(2 * np.pi * 1.0 * t + np.arange(robot.nj))
        tau = np.clip(kp * (q_ref - q[7:]) - kd * v[6:], -robot.torque_limits, robot.torque_limits)
        plant.step(tau, n_sub)
    fmag = float(np.linalg.norm(force))
    rows = []
    after = t_log >= cfg.t_on
    t_after = t_log[after] - cfg.t_on
    for r in cfg.orders:
        e = err[r][after]
        p = proj[r][after]
        band = np.flatnonzero(np.abs(p - fmag) > 0.1 * fmag)
        settle = float(t_after[band[-1]]) if band.size and band[-1] < len(p) - 1 else None
        steady = e[t_after >= t_after[-1] - 0.5]
        rows.append(
            {
                "order": r,
                "overshoot_pct": float(100 * max(0.0, p.max() - fmag) / fmag),
                "rise_s": float(t_after[np.argmax(p >= 0.9 * fmag)]) if (p >= 0.9 * fmag).any() else None,
                "settle_10pct_s": settle,
                "steady_rmse_N": float(np.sqrt(np.mean(steady**2))),
            }
        )
    result = {
        "config": {k: v for k, v in asdict(cfg).items() if k != "rows"},
        "orders": rows,
        "t": t_log.tolist(),
        "error": {str(r): err[r].tolist() for r in cfg.orders},
    }
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "order_study.json").write_text(json.dumps(result, indent=1))
        _plot(result, out / "observer_order.png")
    LOGGER.info("observer-order study: %s", rows)
    return result


def _plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    t = np.asarray(result["t"])
    for r, e in result["error"].items():
        ax.plot(t, e, label=f"order {r}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|f_hat - f| at the right foot [N]")
    ax.set_title("Observer order study (BRUCE floating, constant force)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def format_table(result: dict) -> str:
    """The per-order table as text."""
    lines = ["order  overshoot[%]  rise90[s]  settle10%[s]  steady-RMSE[N]"]
    for row in result["orders"]:
        rise = "-" if row["rise_s"] is None else f"{row['rise_s']:.3f}"
        settle = "-" if row["settle_10pct_s"] is None else f"{row['settle_10pct_s']:.3f}"
        lines.append(
            f"{row['order']:>5}  {row['overshoot_pct']:>12.1f}  {rise:>9}  {settle:>12}  {row['steady_rmse_N']:>14.3f}"
        )
    return "\n".join(lines)
