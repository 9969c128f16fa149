"""``swing_contact_hold`` on the boards: one terrain run per (seed, overrides) with a per-tick log of the hold.

Usage::

    PYTHONPATH=src python benchmarks/hold_terrain.py --seeds 0,2 [--height 0.02] [--duration 20]
        ["OVERRIDES|..."] [--log DIR] [--mode proposed]

Each ``|``-separated item of ``OVERRIDES`` is one ``ControllerConfig`` override set (``field=value;...``, as
``walk_terrain_seeds.make_config``; empty: the defaults). ``--log`` writes ``s{SEED}_{TAG}.npz`` (TAG: the item's
index): the scenario log plus, per tick, the swing side (``swing_side``: -1 none, 0 right, 1 left), the time into
the step and its planned duration (``t_in``, ``T_plan``), the leg observer's swing estimate before the hold
(``sw_raw``: the force rows of ``tau_ext_swing``) and the compensation the WBC got (``sw_comp``), whether the hold
returned its held value (``held``), and from MuJoCo the ground's contact force on each foot (``ground_r``,
``ground_l``: world x, y, z and the yaw moment). Prints one line per run: fell / fall time.
"""

from __future__ import annotations

import argparse
import logging
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import g1_swing_cells  # noqa: E402
from walk_terrain_seeds import make_config  # noqa: E402

from momentum_wbc.sim import scenarios as sc  # noqa: E402

LOGGER = logging.getLogger("hold_terrain")

_ROWS: list = []


def _install_recorder() -> None:
    base = sc.BipedController

    class Recording(base):
        def step(self, t, q, v, contacts, command=(0.0, 0.0, 0.0)):
            out = super().step(t, q, v, contacts, command)
            obs = out[3]["observer"]
            est = obs.get("leg")
            raw = est.tau_ext_swing[:3] if est is not None else np.zeros(3)
            comp = obs["swing_compensation"][:3] if "swing_compensation" in obs else np.zeros(3)
            g = self.gait
            held = float(g.swing_side is not None and t < self._sw_hold_until)
            _ROWS.append(
                [
                    t,
                    {None: -1, "right": 0, "left": 1}[g.swing_side],
                    t - g.step_start,
                    g.T,
                    *raw,
                    *comp,
                    held,
                ]
            )
            return out

    sc.BipedController = Recording


_COLS = (("swing_side", 1), ("t_in", 1), ("T_plan", 1), ("sw_raw", 3), ("sw_comp", 3), ("held", 1))


def run(seed: int, overrides: str, mode: str, height: float, duration: float, log_path: pathlib.Path | None,
        vx: float = 0.2):  # fmt: skip
    """One terrain run at ``vx`` [m/s]; returns the summary (and writes the log with ``log_path``)."""
    cfg = sc.scenario_defaults("terrain", controller=mode, controller_config=make_config(overrides),
                               duration=duration, seed=seed, command=(vx, 0.0, 0.0))  # fmt: skip
    cfg.terrain = sc.TerrainConfig(heights=(height,))
    _ROWS.clear()
    g1_swing_cells._PLANT_ROWS.clear()
    res = sc.run_scenario(cfg)
    if log_path is not None:
        rows = np.array(_ROWS)
        out = dict(res.log)
        n_sub = max(1, int(round(cfg.controller_config.dt / cfg.physics_dt)))
        ground = np.array(g1_swing_cells._PLANT_ROWS)[n_sub - 1 :: n_sub][: len(rows)]
        out["ground_r"], out["ground_l"] = ground[:, 0:4], ground[:, 4:8]
        k = 1
        for name, n in _COLS:
            out[name] = rows[:, k : k + n] if n > 1 else rows[:, k]
            k += n
        log_path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(log_path, **out)
    return res.summary


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("overrides", nargs="?", default="")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--mode", default="proposed")
    ap.add_argument("--height", type=float, default=0.02)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--log", default=None)
    ap.add_argument("--vx", default="0.2", help="comma list of commanded speeds [m/s]: a neutral perturbation")
    a = ap.parse_args()
    log_dir = pathlib.Path(a.log) if a.log else None
    if log_dir is not None:
        _install_recorder()
        g1_swing_cells._install_plant_recorder()
    seeds = [int(s) for s in a.seeds.split(",")]
    for vx in (float(v) for v in a.vx.split(",")):
        for tag, ov in enumerate(a.overrides.split("|")):
            cells = []
            for seed in seeds:
                path = log_dir / f"s{seed}_{tag}.npz" if log_dir is not None else None
                s = run(seed, ov, a.mode, a.height, a.duration, path, vx)
                cells.append(f"{s['fall_time_s']:.2f}" if s["fell"] else "ok")
                LOGGER.debug("seed %d %s %s", seed, ov, cells[-1])
            n_ok = sum(c == "ok" for c in cells)
            LOGGER.info("vx %.4f %-40s %d/%d  %s", vx, ov or "default", n_ok, len(cells), " ".join(cells))


if __name__ == "__main__":
    main()
