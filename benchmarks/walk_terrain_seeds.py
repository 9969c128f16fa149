"""The board-terrain scenario over several seeds, with ``ControllerConfig`` overrides.

Usage::

    PYTHONPATH=src python benchmarks/walk_terrain_seeds.py CONTROLLER DURATION SEEDS [OVERRIDES ...]

``SEEDS`` is a comma list; each ``OVERRIDES`` argument is one variant, ``;``-separated ``field=value`` or
``sub.field=value`` items evaluated as Python literals (e.g. ``"swing.touchdown_velocity=(0.0,0.0,-0.05)"``,
``"wbc.kp_swing=100.0;wbc.kd_swing=25.0;wbc.w_swing=10.0"``); ``""`` is the defaults. Prints, per variant, "ok"
or the fall time of each seed.
"""

from __future__ import annotations

import ast
import dataclasses
import logging
import math
import sys

import numpy as np

from momentum_wbc.controller import ControllerConfig
from momentum_wbc.observer import ObserverConfig
from momentum_wbc.planner.trim import GaitTrim
from momentum_wbc.sim.scenarios import run_scenario, scenario_defaults

LOGGER = logging.getLogger("walk_terrain_seeds")


def _value(text: str):
    """A literal, or a config object built from literals (``GaitTrim()``, ``ObserverConfig(bandwidth=80.0)``)."""
    try:
        return ast.literal_eval(text)
    except ValueError:
        names = {"GaitTrim": GaitTrim, "ObserverConfig": ObserverConfig, "inf": math.inf}
        return eval(text, {"__builtins__": {}}, names)  # noqa: S307


def make_config(overrides: str, base: ControllerConfig | None = None) -> ControllerConfig:
    """``base`` (default ``ControllerConfig()``) with ``field=value`` / ``sub.field=value`` items (``;``-separated).

    A tuple given for a field that holds an array (``wbc.w_com``) becomes an array.
    """
    cfg = ControllerConfig() if base is None else base
    for item in (x for x in overrides.split(";") if x):
        key, value = item.split("=", 1)
        val = float(value) if value in ("inf", "-inf") else _value(value)
        owner, name = (cfg, key) if "." not in key else (getattr(cfg, key.split(".", 1)[0]), key.split(".", 1)[1])
        if isinstance(val, tuple) and isinstance(getattr(owner, name, None), np.ndarray):
            val = np.array(val, dtype=float)
        if "." in key:
            sub = key.split(".", 1)[0]
            cfg = dataclasses.replace(cfg, **{sub: dataclasses.replace(owner, **{name: val})})
        else:
            cfg = dataclasses.replace(cfg, **{key: val})
    return cfg


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    controller, duration, seeds = sys.argv[1], float(sys.argv[2]), [int(s) for s in sys.argv[3].split(",")]
    for overrides in sys.argv[4:] or [""]:
        cfg = make_config(overrides)
        out = []
        for seed in seeds:
            sc = scenario_defaults(
                "terrain", controller=controller, duration=duration, seed=seed, controller_config=cfg
            )
            s = run_scenario(sc).summary
            out.append(f"falls {s['fall_time_s']:.1f} s" if s["fell"] else "ok")
        LOGGER.info("%s %r: %s", controller, overrides, out)


if __name__ == "__main__":
    main()
