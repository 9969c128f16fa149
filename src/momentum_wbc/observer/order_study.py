"""Observer-order study in the spirit of the paper's Fig. 3, on a synthetic plant with measurement noise.

A constant disturbance ``F`` (a step at ``t_on``) acts on every coordinate of a momentum ``k`` whose known
rate ``w`` is a gait-like multi-sine; the observer sees ``k`` with white momentum noise (joint-velocity noise
times the joint inertia) and ``w`` with white force noise (the WBC's ground-force jitter). For each order the
study reports the error overshoot ``max(F_hat - F)`` after the step (the "overshoot in error" of Fig. 3), the
steady RMS error and bias, and the noise-free 2 % settling time. Seeds are stacked as extra coordinates so one
observer runs them all at once.

Run ``python -m momentum_wbc.observer.order_study`` for the table in docs/observer.md.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace

import numpy as np

from .momentum_observer import MomentumObserver, ObserverConfig


@dataclass
class OrderStudyConfig:
    """Synthetic plant and noise of the order study (the disturbance sets the unit of force).

    Attributes:
        dt: sample period [s] (the paper's 500 Hz).
        duration: simulated time [s].
        t_on: step time of the disturbance [s] (a sample instant).
        force: disturbance magnitude [N m] (e.g. a 5 N swing-foot push at a 0.4 m lever is 2 N m).
        size: coordinates per seed (the paper's 10 leg joints).
        seeds: noise realizations.
        momentum_noise: white momentum-measurement noise std per sample [N m s].
        force_noise: white known-force noise std per sample [N m].
        gait_amplitude: amplitude of the known force's multi-sine [N m].
        steady_window: final window for the steady error [s].
    """

    dt: float = 0.002
    duration: float = 3.0
    t_on: float = 0.5
    force: float = 2.0
    size: int = 10
    seeds: int = 8
    momentum_noise: float = 4e-3
    force_noise: float = 0.5
    gait_amplitude: float = 5.0
    steady_window: float = 1.0


@dataclass
class OrderStudyRow:
    """One observer's result; errors relative to the disturbance ``force``.

    Attributes:
        label: description of the observer.
        gains: ``[K_1, ..., K_r]`` [1/s].
        peak_error: mean over coordinates and seeds of ``max_{t >= t_on} (F_hat - F) / F``.
        steady_rms: RMS of ``(F_hat - F) / F`` over the final window.
        steady_bias: mean of ``(F_hat - F) / F`` over the final window.
        settling_time: noise-free time from the step to within 2 % for good [s].
    """

    label: str
    gains: list[float]
    peak_error: float
    steady_rms: float
    steady_bias: float
    settling_time: float


def _signals(cfg: OrderStudyConfig, n_total: int, rng: np.random.Generator | None):
    """Sampled momentum, known force and disturbance; noise added when ``rng`` is given."""
    n_steps = int(round(cfg.duration / cfg.dt))
    t = np.arange(n_steps + 1) * cfg.dt
    phase = np.linspace(0.0, 2.0 * np.pi, n_total, endpoint=False)
    w1, w2 = 2.0 * np.pi * 1.5, 2.0 * np.pi * 4.0
    tt = t[:, None]
    a = cfg.gait_amplitude
    w = a * (np.sin(w1 * tt + phase) + 0.3 * np.sin(w2 * tt + 2.0 * phase))
    w_int = a * (
        (np.cos(phase) - np.cos(w1 * tt + phase)) / w1
        + 0.3 * (np.cos(2.0 * phase) - np.cos(w2 * tt + 2.0 * phase)) / w2
    )
    force = np.where(tt >= cfg.t_on - 1e-12, cfg.force, 0.0) * np.ones(n_total)
    k = 0.1 + w_int + cfg.force * np.maximum(tt - cfg.t_on, 0.0)
    if rng is not None:
        k = k + cfg.momentum_noise * rng.standard_normal(k.shape)
        w = w + cfg.force_noise * rng.standard_normal(w.shape)
    return t, k, w, force


def run_observer(gains, cfg: OrderStudyConfig, noisy: bool = True, seed: int = 0) -> tuple[np.ndarray, ...]:
    """Simulate one observer on the study plant: ``(t, F_hat, F)``, each ``(steps + 1, coords)``."""
    n_total = cfg.size * (cfg.seeds if noisy else 1)
    rng = np.random.default_rng(seed) if noisy else None
    t, k, w, force = _signals(cfg, n_total, rng)
    obs = MomentumObserver(gains, cfg.dt, n_total)
    obs.reset(momentum=k[0], known_force=w[0])
    f_hat = np.zeros_like(k)
    for i in range(1, t.shape[0]):
        f_hat[i] = obs.update(k[i], w[i])
    return t, f_hat, force


def evaluate(label: str, gains, cfg: OrderStudyConfig, seed: int = 0) -> OrderStudyRow:
    """Metrics of one observer on the study plant (see :class:`OrderStudyRow`)."""
    gains = [float(np.asarray(g).reshape(-1)[0]) for g in gains]
    t, f_hat, force = run_observer(gains, cfg, noisy=True, seed=seed)
    err = (f_hat - force) / cfg.force
    after = t >= cfg.t_on
    steady = t >= t[-1] - cfg.steady_window
    peak = float(np.mean(np.max(err[after], axis=0)))
    rms = float(np.sqrt(np.mean(err[steady] ** 2)))
    bias = float(np.mean(err[steady]))
    t0, clean, force0 = run_observer(gains, cfg, noisy=False)
    e0 = np.abs(clean[:, 0] - force0[:, 0]) / cfg.force
    outside = np.flatnonzero((e0 > 0.02) & (t0 >= cfg.t_on))
    settle = float(t0[outside[-1] + 1] - cfg.t_on) if outside.size else 0.0
    return OrderStudyRow(label, gains, peak, rms, bias, settle)


def order_study(
    orders=(1, 2, 3, 4),
    observer: ObserverConfig | None = None,
    study: OrderStudyConfig | None = None,
    include_paper: bool = True,
) -> list[OrderStudyRow]:
    """Fig.-3-style comparison of observer orders with the default gain design at each order.

    Args:
        orders: observer orders to compare.
        observer: gain design (order is overridden per row); default :class:`ObserverConfig`.
        study: plant and noise; default :class:`OrderStudyConfig`.
        include_paper: also run the paper's printed gains, per-sample reading (:meth:`ObserverConfig.paper`).

    Returns:
        One :class:`OrderStudyRow` per order (then the paper's reading).
    """
    observer = observer or ObserverConfig()
    study = study or OrderStudyConfig()
    rows = []
    for r in orders:
        cfg = replace(observer, order=int(r), gains=None)
        rows.append(evaluate(f"r={r} {cfg.shape} {cfg.bandwidth:g} rad/s", cfg.resolve_gains(), study))
    if include_paper:
        paper = ObserverConfig.paper(1.0 / study.dt)
        rows.append(evaluate("r=3 paper gains, per-sample reading", paper.resolve_gains(), study))
    return rows


def format_table(rows: list[OrderStudyRow]) -> str:
    """Markdown table of study rows (errors in % of the disturbance)."""
    lines = [
        "| observer | gains [1/s] | peak error overshoot [%] | steady RMS [%] | steady bias [%] | settling 2 % [s] |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        gains = ", ".join(f"{g:.4g}" for g in row.gains)
        lines.append(
            f"| {row.label} | {gains} | {100 * row.peak_error:.2f} | {100 * row.steady_rms:.2f} | "
            f"{100 * row.steady_bias:+.3f} | {row.settling_time:.3f} |"
        )
    return "\n".join(lines)


def fig3_ranking_holds(rows: list[OrderStudyRow]) -> bool:
    """Whether orders 1-4 (the first four rows) rank as in Fig. 3: peak error 1 > 2 > 3 < 4."""
    p = [row.peak_error for row in rows[:4]]
    return p[0] > p[1] > p[2] < p[3]


def sensitivity_map(
    bandwidths=(30.0, 50.0, 70.0),
    noise_scales=(0.5, 1.0, 2.0),
    shape: str = "butterworth",
    study: OrderStudyConfig | None = None,
) -> str:
    """Markdown table: best order of 1-4 (peak error) per bandwidth and noise scale, ``*`` if Fig. 3 holds."""
    base = study or OrderStudyConfig()
    lines = [
        "| bandwidth [rad/s] | " + " | ".join(f"noise x{s:g}" for s in noise_scales) + " |",
        "|---|" + "---|" * len(noise_scales),
    ]
    for bw in bandwidths:
        cells = []
        for scale in noise_scales:
            cfg = replace(base, momentum_noise=base.momentum_noise * scale, force_noise=base.force_noise * scale)
            rows = order_study(observer=ObserverConfig(bandwidth=bw, shape=shape), study=cfg, include_paper=False)
            best = int(np.argmin([row.peak_error for row in rows])) + 1
            peaks = "/".join(f"{100 * row.peak_error:.1f}" for row in rows)
            cells.append(f"{best}{'*' if fig3_ranking_holds(rows) else ''} ({peaks})")
        lines.append(f"| {bw:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Command line: write the order-study table (and optionally the sensitivity map) to stdout."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bandwidth", type=float, default=ObserverConfig.bandwidth, help="rad/s")
    parser.add_argument("--shape", default=ObserverConfig.shape)
    parser.add_argument("--noise-scale", type=float, default=1.0, help="multiplies both noise levels")
    parser.add_argument("--seeds", type=int, default=OrderStudyConfig.seeds)
    parser.add_argument("--map", action="store_true", help="also the bandwidth x noise sensitivity map")
    args = parser.parse_args(argv)
    base = replace(OrderStudyConfig(), seeds=args.seeds)
    study = replace(
        base, momentum_noise=base.momentum_noise * args.noise_scale, force_noise=base.force_noise * args.noise_scale
    )
    rows = order_study(observer=ObserverConfig(bandwidth=args.bandwidth, shape=args.shape), study=study)
    sys.stdout.write(format_table(rows) + "\n")
    sys.stdout.write(f"Fig. 3 ranking (peak error 1 > 2 > 3 < 4): {fig3_ranking_holds(rows)}\n")
    if args.map:
        sys.stdout.write("\n" + sensitivity_map(shape=args.shape, study=base) + "\n")


if __name__ == "__main__":
    main()
