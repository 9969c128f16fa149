"""PNG figures of runs, in the paper's figure types (matplotlib, Agg canvas, no pyplot state).

* :func:`plot_force_estimate`: estimated vs applied external force, per axis (Fig. 5);
* :func:`plot_swing_error`: swing-foot position error ``e = ||p_swing - p_ref||`` and its components
  (Figs. 6 and 10);
* :func:`plot_com`: CoM x/y/z with the reference, one line per run (Fig. 8);
* :func:`plot_x_traces`: CoM, right foot, left foot and DCM along x (Fig. 12);
* :func:`plot_compare`: CoM x/y/z, swing-foot error and force estimates of several controllers in one figure;
* :func:`plot_survival_map`: a push sweep's survived/fell grid (force magnitude vs onset, one panel per
  direction).

A log is the per-tick dict of :class:`~momentum_wbc.sim.scenarios.RunResult` (``com`` of shape ``(n, 3)``)
or the flattened columns of :func:`~momentum_wbc.sim.io.read_log_csv` (``com_0``, ``com_1``, ``com_2``).
Falls are marked with an ``x`` as in the paper's Figs. 4 and 7. Values are in SI units.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..exceptions import InputError

LOGGER = logging.getLogger(__name__)

AXES = ("x", "y", "z")
DPI = 100


def _get(log: Mapping[str, np.ndarray], key: str) -> np.ndarray | None:
    """``log[key]``, or the columns ``key_0, key_1, ...`` stacked (CSV logs); None if absent."""
    if key in log:
        return np.asarray(log[key], dtype=float)
    cols = []
    while f"{key}_{len(cols)}" in log:
        cols.append(np.asarray(log[f"{key}_{len(cols)}"], dtype=float))
    return np.column_stack(cols) if cols else None


def _need(log: Mapping[str, np.ndarray], key: str) -> np.ndarray:
    val = _get(log, key)
    if val is None:
        raise InputError(f"log has no {key!r} (keys: {sorted(log)[:30]})")
    return val


def _new_figure(
    rows: int,
    cols: int = 1,
    size: tuple[float, float] = (7.0, 6.0),
    sharex: bool = True,
    hspace: float = 0.12,
    wspace: float = 0.25,
):
    """A figure with an Agg canvas and fixed margins [in] (constrained layout would double the draw time)."""
    fig = Figure(figsize=size, dpi=DPI)
    FigureCanvasAgg(fig)
    w, h = size
    fig.subplots_adjust(left=0.8 / w, right=1 - 0.2 / w, bottom=0.5 / h, top=1 - 0.45 / h, hspace=hspace, wspace=wspace)
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False)
    return fig, axes


def _save(fig: Figure, path: str | os.PathLike) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": 3})
    return path


def _shade_push(ax, t: np.ndarray, push_on: np.ndarray | None) -> None:
    """Shade the intervals where the push is on."""
    if push_on is None or t.size == 0:
        return
    on = np.asarray(push_on) > 0.5
    if not on.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(t[a], t[b - 1] + dt, color="tab:red", alpha=0.12, lw=0)


def has_push(log: Mapping[str, np.ndarray]) -> bool:
    """True if the log shows an applied push (``push_on`` set, or a non-zero ``push_force``)."""
    on = _get(log, "push_on")
    if on is not None and np.any(on > 0.5):
        return True
    force = _get(log, "push_force")
    return force is not None and bool(np.any(np.nan_to_num(np.abs(force)) > 0.0))


def _max_abs(x: np.ndarray | None) -> float:
    if x is None or not np.isfinite(x).any():
        return 0.0
    return float(np.nanmax(np.abs(x)))


def _clip_ylim(ax, lo: float, hi: float) -> None:
    """Keep autoscaling unless the data leave ``[lo, hi]`` (e.g. estimates after a fall), then clip to it."""
    if hi <= lo:
        return
    y0, y1 = ax.get_ylim()
    if y0 < lo or y1 > hi:
        ax.set_ylim(max(y0, lo), min(y1, hi))


def _mark_fall(ax, t: np.ndarray, y: np.ndarray, fall_time: float | None, color) -> None:
    if fall_time is None or t.size == 0:
        return
    k = int(np.clip(np.searchsorted(t, fall_time), 0, t.size - 1))
    if np.isfinite(y[k]):
        ax.plot([t[k]], [y[k]], marker="x", ms=10, mew=2.5, color=color, ls="none")


# ---------------------------------------------------------------------------------------------- one run
def plot_force_estimate(log: Mapping[str, np.ndarray], path: str | os.PathLike, title: str = "") -> Path | None:
    """Estimated (``f_hat``) vs applied (``push_force``) external force, per world axis (Fig. 5).

    Args:
        log: a run log.
        path: PNG file.
        title: figure title.

    Returns:
        The path, or None when the log has no push (nothing to plot).
    """
    if not has_push(log):
        return None
    t = _need(log, "t")
    applied = _need(log, "push_force")
    est = _get(log, "f_hat")
    fig, axes = _new_figure(3, size=(7.0, 6.0))
    f_max = _max_abs(applied)
    for j, ax in enumerate(axes[:, 0]):
        _shade_push(ax, t, _get(log, "push_on"))
        ax.plot(t, applied[:, j], color="k", lw=1.5, label="applied")
        if est is not None and np.isfinite(est[:, j]).any():
            ax.plot(t, est[:, j], color="tab:blue", lw=1.2, label="estimated")
        _clip_ylim(ax, -2.5 * f_max, 2.5 * f_max)
        ax.set_ylabel(f"F{AXES[j]} [N]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title or "External force: estimate vs applied")
    return _save(fig, path)


def _swing_components(log: Mapping[str, np.ndarray]) -> np.ndarray | None:
    """Swing-foot error components ``p_swing - p_ref`` (``stance`` 0 = right stance, left foot swinging)."""
    ref = _get(log, "swing_ref")
    stance = _get(log, "stance")
    foot_r, foot_l = _get(log, "foot_r"), _get(log, "foot_l")
    if ref is None or stance is None or foot_r is None or foot_l is None:
        return None
    swing_pos = np.where((stance > 0.5)[:, None], foot_r, foot_l)
    return swing_pos - ref


def plot_swing_error(
    log: Mapping[str, np.ndarray], path: str | os.PathLike, title: str = "", fall_time: float | None = None
) -> Path:
    """Swing-foot 3-D position error ``e = sqrt(ex^2 + ey^2 + ez^2)`` and its components (Figs. 6, 10)."""
    t = _need(log, "t")
    err = _need(log, "swing_err")
    comp = _swing_components(log)
    fig, axes = _new_figure(1, size=(7.0, 3.5))
    ax = axes[0, 0]
    _shade_push(ax, t, _get(log, "push_on"))
    if comp is not None:
        mask = np.isfinite(err)
        for j, color in enumerate(("tab:blue", "tab:orange", "tab:green")):
            ax.plot(t, np.where(mask, comp[:, j], np.nan), lw=0.8, color=color, label=f"e{AXES[j]}")
    ax.plot(t, err, color="k", lw=1.5, label="e")
    _mark_fall(ax, t, err, fall_time, "tab:red")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("swing-foot error [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=4)
    ax.set_title(title or "Swing-foot position error")
    return _save(fig, path)


#: Line colour per controller, the same in every figure.
CONTROLLER_COLORS = {"standard": "tab:gray", "com": "tab:orange", "proposed": "tab:blue"}
_OTHER_COLORS = ("tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")


def _colors(labels) -> list:
    """A colour per label: the controller's colour, others from a cycle."""
    out, k = [], 0
    for label in labels:
        if label in CONTROLLER_COLORS:
            out.append(CONTROLLER_COLORS[label])
        else:
            out.append(_OTHER_COLORS[k % len(_OTHER_COLORS)])
            k += 1
    return out


def plot_com(
    logs: Mapping[str, Mapping[str, np.ndarray]],
    path: str | os.PathLike,
    fall_times: Mapping[str, float | None] | None = None,
    title: str = "",
) -> Path:
    """CoM x/y/z of one or more runs, each with its reference dashed (Fig. 8).

    Args:
        logs: label (e.g. the controller) -> run log.
        path: PNG file.
        fall_times: label -> fall time [s] or None, marked with an ``x``.
        title: figure title.
    """
    if not logs:
        raise InputError("plot_com needs at least one log")
    fall_times = fall_times or {}
    fig, axes = _new_figure(3, size=(7.0, 7.0))
    for (label, log), color in zip(logs.items(), _colors(logs), strict=True):
        t = _need(log, "t")
        com = _need(log, "com")
        ref = _get(log, "com_ref")
        for j, ax in enumerate(axes[:, 0]):
            ax.plot(t, com[:, j], color=color, lw=1.4, label=label)
            if ref is not None:
                ax.plot(t, ref[:, j], color=color, lw=0.9, ls="--", alpha=0.7)
            _mark_fall(ax, t, com[:, j], fall_times.get(label), color)
    for j, ax in enumerate(axes[:, 0]):
        ax.set_ylabel(f"CoM {AXES[j]} [m]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper left", fontsize=8, title="solid: actual, dashed: ref", title_fontsize=7)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title or "CoM trajectory")
    return _save(fig, path)


def plot_x_traces(
    log: Mapping[str, np.ndarray], path: str | os.PathLike, title: str = "", fall_time: float | None = None
) -> Path:
    """CoM, right-foot, left-foot and DCM positions along x over time (Fig. 12)."""
    t = _need(log, "t")
    fig, axes = _new_figure(1, size=(7.0, 3.8))
    ax = axes[0, 0]
    _shade_push(ax, t, _get(log, "push_on"))
    for key, label, style in (
        ("com", "CoM", dict(color="k", lw=1.6)),
        ("foot_r", "right foot", dict(color="tab:red", lw=1.1)),
        ("foot_l", "left foot", dict(color="tab:blue", lw=1.1)),
        ("dcm", "DCM", dict(color="tab:green", lw=1.1, ls="--")),
    ):
        val = _get(log, key)
        if val is not None:
            ax.plot(t, val[:, 0], label=label, **style)
    com = _get(log, "com")
    if com is not None:
        _mark_fall(ax, t, com[:, 0], fall_time, "tab:red")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("x [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title or "CoM, feet and DCM along x")
    return _save(fig, path)


def plot_run(log: Mapping[str, np.ndarray], out_dir: str | os.PathLike, summary: Mapping | None = None) -> list[Path]:
    """Write the figure set of one run into ``out_dir``.

    Files: ``force_estimate.png`` (only with a push), ``swing_error.png``, ``com.png``, ``x_traces.png``.

    Returns:
        The written paths.
    """
    out = Path(out_dir)
    summary = summary or {}
    label = summary.get("controller", "run")
    fall = summary.get("fall_time_s")
    name = f"{summary.get('scenario', '')} / {label}".strip(" /")
    paths = [
        plot_force_estimate(log, out / "force_estimate.png", title=f"External force: estimate vs applied ({name})"),
        plot_swing_error(log, out / "swing_error.png", title=f"Swing-foot position error ({name})", fall_time=fall),
        plot_com({label: log}, out / "com.png", fall_times={label: fall}, title=f"CoM trajectory ({name})"),
        plot_x_traces(log, out / "x_traces.png", title=f"CoM, feet and DCM along x ({name})", fall_time=fall),
    ]
    return [p for p in paths if p is not None]


# ---------------------------------------------------------------------------------------------- several runs
def plot_compare(
    logs: Mapping[str, Mapping[str, np.ndarray]],
    path: str | os.PathLike,
    fall_times: Mapping[str, float | None] | None = None,
    title: str = "",
) -> Path:
    """One figure comparing controllers (Figs. 5, 6, 8 side by side).

    Panels: CoM x, y, z (solid, reference dashed) and the swing-foot error; with a push, also the force
    magnitudes ``||f_hat||`` against the applied ``||f||`` and the estimate error ``||f_hat - f||``.

    Args:
        logs: controller -> run log.
        path: PNG file.
        fall_times: controller -> fall time [s] or None, marked with an ``x``.
        title: figure title.
    """
    if not logs:
        raise InputError("plot_compare needs at least one log")
    fall_times = fall_times or {}
    push = any(has_push(log) for log in logs.values())
    rows = 3 if push else 2
    fig, axes = _new_figure(rows, 2, size=(11.0, 3.4 * rows + 0.4), hspace=0.2, wspace=0.22)
    panels = [axes[0, 0], axes[0, 1], axes[1, 0]]
    for (label, log), color in zip(logs.items(), _colors(logs), strict=True):
        t = _need(log, "t")
        com = _need(log, "com")
        ref = _get(log, "com_ref")
        fall = fall_times.get(label)
        tag = label if fall is None else f"{label} (fell {fall:.2f} s)"
        for j, ax in enumerate(panels):
            ax.plot(t, com[:, j], color=color, lw=1.4, label=tag)
            if ref is not None:
                ax.plot(t, ref[:, j], color=color, lw=0.8, ls="--", alpha=0.6)
            _mark_fall(ax, t, com[:, j], fall, color)
        err = _get(log, "swing_err")
        if err is not None:
            axes[1, 1].plot(t, err, color=color, lw=1.2, label=label)
            _mark_fall(axes[1, 1], t, err, fall, color)
        if push:
            applied, est = _get(log, "push_force"), _get(log, "f_hat")
            if applied is not None:  # dashed: applied (the onset follows each run's gait); solid: estimate
                axes[2, 0].plot(t, np.linalg.norm(applied, axis=1), color=color, lw=1.6, ls="--")
            if applied is not None and est is not None and np.isfinite(est).any():
                axes[2, 0].plot(t, np.linalg.norm(est, axis=1), color=color, lw=1.1, label=label)
                axes[2, 1].plot(t, np.linalg.norm(est - applied, axis=1), color=color, lw=1.2, label=label)
    for ax in axes.flat:
        for log in logs.values():  # the onset follows each run's gait
            _shade_push(ax, _need(log, "t"), _get(log, "push_on"))
        ax.grid(alpha=0.3)
    for j, ax in enumerate(panels):
        ax.set_ylabel(f"CoM {AXES[j]} [m]")
    axes[1, 1].set_ylabel("swing-foot error [m]")
    if push:
        f_max = max(_max_abs(_get(log, "push_force")) for log in logs.values())
        for ax in axes[2]:
            _clip_ylim(ax, -0.05 * f_max, 2.5 * f_max)
        axes[2, 0].set_ylabel("force magnitude [N]")
        axes[2, 1].set_ylabel("estimate error [N]")
        axes[2, 0].legend(loc="upper left", fontsize=8, title="solid: estimate, dashed: applied", title_fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(loc="upper left", fontsize=8)
    fig.suptitle(title or "Controller comparison")
    return _save(fig, path)


def plot_survival_map(
    cells: Sequence[Mapping], path: str | os.PathLike, controller: str | None = None, title: str = ""
) -> Path:
    """Survival map of a push sweep: force magnitude vs onset delay, one panel per push direction.

    Args:
        cells: sweep cells with ``controller``, ``force_N``, ``phase_delay_s``, ``direction_deg``,
            ``survived`` and ``push_applied`` (see :mod:`momentum_wbc.sim.sweep`).
        path: PNG file.
        controller: keep only this controller's cells (None: all cells).
        title: figure title.

    ``o`` (green): survived; ``x`` (red): fell; grey dot: the push never started (e.g. fell before it).
    """
    cells = [c for c in cells if controller is None or c["controller"] == controller]
    if not cells:
        raise InputError(f"no sweep cells for controller={controller!r}")
    directions = sorted({float(c["direction_deg"]) for c in cells})
    forces = sorted({float(c["force_N"]) for c in cells})
    phases = sorted({float(c["phase_delay_s"]) for c in cells})
    n = len(directions)
    cols = min(n, 4)
    rows = int(np.ceil(n / cols))
    fig, axes = _new_figure(
        rows, cols, size=(3.2 * cols + 0.8, 2.9 * rows + 0.6), sharex=False, hspace=0.55, wspace=0.35
    )
    for k, direction in enumerate(directions):
        ax = axes[k // cols, k % cols]
        sel = [c for c in cells if float(c["direction_deg"]) == direction]
        for c in sel:
            x, y = float(c["phase_delay_s"]), float(c["force_N"])
            if not c.get("push_applied", True):
                ax.plot(x, y, marker=".", color="0.6", ms=8, ls="none")
            elif c["survived"]:
                ax.plot(x, y, marker="o", mfc="none", mec="tab:green", mew=2, ms=10, ls="none")
            else:
                ax.plot(x, y, marker="x", color="tab:red", mew=2.5, ms=10, ls="none")
        n_ok = sum(bool(c["survived"]) for c in sel)
        ax.set_title(f"direction {direction:g} deg: {n_ok}/{len(sel)} survived", fontsize=9)
        ax.set_xticks(phases)
        ax.set_yticks(forces)
        pad_x = 0.1 * (phases[-1] - phases[0]) or 0.02
        pad_y = 0.1 * (forces[-1] - forces[0]) or 1.0
        ax.set_xlim(phases[0] - pad_x, phases[-1] + pad_x)
        ax.set_ylim(forces[0] - pad_y, forces[-1] + pad_y)
        ax.grid(alpha=0.3)
        ax.set_xlabel("onset after swing start [s]")
        ax.set_ylabel("force [N]")
    for k in range(n, rows * cols):
        axes[k // cols, k % cols].set_visible(False)
    fig.suptitle(title or f"Swing-foot push survival ({controller or 'all'}): o survived, x fell")
    return _save(fig, path)


__all__ = [
    "has_push",
    "plot_com",
    "plot_compare",
    "plot_force_estimate",
    "plot_run",
    "plot_survival_map",
    "plot_swing_error",
    "plot_x_traces",
]
