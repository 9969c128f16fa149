r"""Swing-foot push sweep: force magnitude x onset delay x horizontal direction, survived or not.

Each cell is a short ``swing-push`` run (:func:`~momentum_wbc.sim.scenarios.scenario_defaults`) with the push

.. math::

    f = F\,(\cos\theta, \sin\theta, 0)\ \text{[N]},

on the right swing foot, starting ``phase_delay_s`` after the first right-foot swing that begins at or after
``push_start`` (``PushConfig.phase_delay``), for ``push_duration`` or until touchdown. ``theta = 0`` pushes
forward (+x), 90 deg to the left (+y). A cell survives if the robot has not fallen by the end of the run.
Cells run through :func:`~momentum_wbc.sim.executor.run_cells`: local processes or a Dask cluster, each finished
cell streamed to a JSONL file (resume), a cell that raises reported in its row (``error``).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..exceptions import InputError
from .executor import ExecutorConfig, run_cells, run_cells_to
from .io import write_json

LOGGER = logging.getLogger(__name__)

CONTROLLERS = ("standard", "com", "proposed")


@dataclass
class SweepConfig:
    """The sweep grid and the run settings of every cell.

    Attributes:
        controllers: controller modes to sweep.
        forces: push magnitudes [N] (>= 0).
        phases: onset delays after the swing starts [s] (>= 0), ``PushConfig.phase_delay``.
        directions: push directions in the horizontal plane [deg], 0 = +x (forward), 90 = +y (left).
        duration: simulated time of each cell [s].
        push_start: earliest push onset [s] (the push waits for the next right-foot swing).
        push_duration: push duration [s] (a swing-foot push also ends at touchdown).
        robot: robot name.
        seed: scenario seed.
    """

    controllers: tuple[str, ...] = CONTROLLERS
    forces: tuple[float, ...] = (2.0, 4.0, 6.0, 8.0, 10.0)
    phases: tuple[float, ...] = (0.0, 0.05, 0.1)
    directions: tuple[float, ...] = (0.0, 90.0, 180.0, 270.0)
    duration: float = 5.0
    push_start: float = 2.5
    push_duration: float = 0.2
    robot: str = "bruce"
    seed: int = 0

    def validate(self) -> None:
        """Check the grid and the timing.

        Raises:
            InputError: an empty or out-of-range axis, an unknown controller, or a push after the run's end.
        """
        if not self.controllers:
            raise InputError("controllers is empty")
        bad = [c for c in self.controllers if c not in CONTROLLERS]
        if bad:
            raise InputError(f"controllers={bad} but must be among {CONTROLLERS}")
        for name, vals, lo in (("forces", self.forces, 0.0), ("phases", self.phases, 0.0)):
            if not vals:
                raise InputError(f"{name} is empty")
            if any(not math.isfinite(v) or v < lo for v in vals):
                raise InputError(f"{name}={tuple(vals)} must be finite and >= {lo:g}")
        if not self.directions or any(not math.isfinite(v) for v in self.directions):
            raise InputError(f"directions={tuple(self.directions)} must be non-empty and finite")
        for name in ("duration", "push_duration"):
            val = getattr(self, name)
            if not (math.isfinite(val) and val > 0):
                raise InputError(f"{name}={val} must be finite and > 0")
        if not (math.isfinite(self.push_start) and 0 <= self.push_start < self.duration):
            raise InputError(f"push_start={self.push_start} must be in [0, duration={self.duration})")

    def cells(self) -> list[dict]:
        """The grid, controller-major: dicts with ``controller, force_N, phase_delay_s, direction_deg``."""
        return [
            {"controller": c, "force_N": float(f), "phase_delay_s": float(p), "direction_deg": float(d)}
            for c in self.controllers
            for d in self.directions
            for f in self.forces
            for p in self.phases
        ]


def push_vector(force: float, direction_deg: float) -> tuple[float, float, float]:
    """World-frame push ``F (cos theta, sin theta, 0)`` [N] for a direction in degrees."""
    th = math.radians(direction_deg)
    fx, fy = force * math.cos(th), force * math.sin(th)
    # exact zeros on the axes (cos 90 deg is 6e-17)
    return (0.0 if abs(fx) < 1e-12 else fx, 0.0 if abs(fy) < 1e-12 else fy, 0.0)


def cell_config(config: SweepConfig, cell: dict):
    """The :class:`~momentum_wbc.sim.scenarios.ScenarioConfig` of one sweep cell."""
    from .scenarios import scenario_defaults, with_push

    base = scenario_defaults(
        "swing-push",
        controller=cell["controller"],
        robot=config.robot,
        seed=config.seed,
        duration=config.duration,
    )
    return with_push(
        base,
        force=push_vector(cell["force_N"], cell["direction_deg"]),
        body="swing_foot",
        start=config.push_start,
        duration=config.push_duration,
        phase_delay=cell["phase_delay_s"],
    )


def run_cell(config: SweepConfig, cell: dict) -> dict:
    """Run one cell; return the cell with its outcome.

    Returns:
        The cell's keys plus ``survived``, ``fell``, ``fall_time_s``, ``push_applied`` (the push started),
        ``max_swing_foot_error_m``, ``distance_m`` and ``wall_s``.
    """
    from .scenarios import run_scenario

    t0 = time.perf_counter()
    result = run_scenario(cell_config(config, cell))
    s = result.summary
    push_on = result.log.get("push_on")
    return {
        **cell,
        "survived": not s["fell"],
        "fell": bool(s["fell"]),
        "fall_time_s": s["fall_time_s"],
        "push_applied": bool(push_on is not None and (push_on > 0.5).any()),
        "max_swing_foot_error_m": s["max_swing_foot_error_m"],
        "distance_m": s["distance_m"],
        "wall_s": time.perf_counter() - t0,
    }


def _run_cell_job(args: tuple[SweepConfig, dict]) -> dict:
    return run_cell(*args)


def cell_key(cell: dict) -> str:
    """The cell's name in the stream file, e.g. ``"proposed|F=4.0|p=0.05|d=90.0"`` (exact float reprs)."""
    return f"{cell['controller']}|F={cell['force_N']!r}|p={cell['phase_delay_s']!r}|d={cell['direction_deg']!r}"


def error_row(cell: dict, error: str) -> dict:
    """The row of a cell that raised: not survived, no push, the outcome fields None and ``error``."""
    return {
        **cell,
        "survived": False,
        "fell": None,
        "fall_time_s": None,
        "push_applied": False,
        "max_swing_foot_error_m": None,
        "distance_m": None,
        "wall_s": None,
        "error": error,
    }


def parallel_map(
    fn: Callable, items: Sequence, jobs: int = 2, on_done: Callable[[int, int], None] | None = None
) -> list:
    """``[fn(x) for x in items]`` over ``jobs`` local worker processes, results in input order.

    The cells run on :func:`~momentum_wbc.sim.executor.run_cells`' local backend.

    Args:
        fn: a picklable (module-level) function of one argument.
        items: picklable arguments.
        jobs: worker processes; 1 runs in this process.
        on_done: called as ``on_done(n_done, n_total)`` after each item.

    Raises:
        InputError: ``jobs < 1``.
        RuntimeError: an item's call raised (its error text, after the other items finished).
    """
    outcomes = run_cells(fn, items, [str(k) for k in range(len(items))], ExecutorConfig(jobs=jobs), on_done=on_done)
    for o in outcomes:
        if not o.ok:
            raise RuntimeError(f"item {o.key} raised: {o.error}")
    return [o.value for o in outcomes]


def survival_counts(cells: Iterable[dict]) -> dict[str, dict[str, int]]:
    """Per controller: ``{"survived": n, "total": m, "push_applied": k, "errors": e}`` (errors: cells that raised)."""
    out: dict[str, dict[str, int]] = {}
    for c in cells:
        row = out.setdefault(c["controller"], {"survived": 0, "total": 0, "push_applied": 0, "errors": 0})
        row["total"] += 1
        row["errors"] += int("error" in c)
        row["survived"] += int(bool(c["survived"]))
        row["push_applied"] += int(bool(c.get("push_applied", True)))
    return out


def run_sweep(
    config: SweepConfig,
    jobs: int = 2,
    progress: Callable | None = None,
    executor: ExecutorConfig | None = None,
    stream: str | os.PathLike | None = None,
    resume: bool = False,
) -> dict:
    """Run every cell of the grid.

    Args:
        config: the sweep.
        jobs: local worker processes (ignored when ``executor`` is given).
        progress: optional ``progress(fraction, note)``, e.g. a
            :class:`~momentum_wbc.sim.progress.ProgressBar`.
        executor: where the cells run (default: ``jobs`` local processes).
        stream: JSONL file the finished cells are appended to as they finish (None: no stream).
        resume: reuse the finished cells of an existing ``stream`` of the same sweep.

    Returns:
        ``{"config": ..., "cells": [...], "survival": survival_counts(cells)}`` (JSON-ready), the cells in grid
        order; a cell that raised has ``error`` (:func:`error_row`).

    Raises:
        InputError: a bad config, or an existing stream without ``resume`` or of another sweep.
    """
    config.validate()
    executor = executor or ExecutorConfig(jobs=jobs)
    cells = config.cells()
    LOGGER.info("sweep: %d cells of %.1f s on %s", len(cells), config.duration, executor)

    def on_done(done: int, total: int) -> None:
        if progress is not None:
            progress(done / total, f"{done}/{total} cells")

    items, keys = [(config, c) for c in cells], [cell_key(c) for c in cells]
    header = {"kind": "sweep", "config": dataclasses.asdict(config)}
    outcomes = run_cells_to(_run_cell_job, items, keys, executor, stream, header, resume, on_done)
    results = [o.value if o.ok else error_row(c, o.error) for o, c in zip(outcomes, cells, strict=True)]
    return {"config": dataclasses.asdict(config), "cells": results, "survival": survival_counts(results)}


STREAM_NAME = "sweep.jsonl"


def write_sweep(result: dict, out_dir: str | os.PathLike, plots: bool = True) -> list[Path]:
    """Write ``sweep.json`` and (if ``plots``) one ``survival_<controller>.png`` each into ``out_dir``.

    (The cells' stream, :data:`STREAM_NAME`, is written next to it by :func:`run_sweep` while the sweep runs.)
    """
    out = Path(out_dir)
    paths = [write_json(result, out / "sweep.json")]
    if plots:
        from .plots import plot_survival_map

        for controller in dict.fromkeys(c["controller"] for c in result["cells"]):
            paths.append(plot_survival_map(result["cells"], out / f"survival_{controller}.png", controller))
    return paths


__all__ = [
    "CONTROLLERS",
    "STREAM_NAME",
    "SweepConfig",
    "cell_config",
    "cell_key",
    "error_row",
    "parallel_map",
    "push_vector",
    "run_cell",
    "run_sweep",
    "survival_counts",
    "write_sweep",
]
