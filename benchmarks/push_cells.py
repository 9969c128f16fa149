"""Small matrices of closed-loop runs with ``ControllerConfig`` overrides, two processes: A/B checks of issue #12.

Usage::

    PYTHONPATH=src python benchmarks/push_cells.py torso MODES "OVERRIDES|OVERRIDES..." [--cases torso_fwd,...]
        [--onsets 3.0,3.12,3.24,3.36] [--force F] [--duration 6]
    PYTHONPATH=src python benchmarks/push_cells.py swing MODES "OVERRIDES|..." [--forces 6,8,10]
        [--delays 0,0.1] [--dirs 0,180] [--starts 3.0] [--duration 6]
    PYTHONPATH=src python benchmarks/push_cells.py terrain MODES "OVERRIDES|..." [--seeds 0,1,2,3]
        [--height 0.01] [--duration 12]

``MODES`` is a comma list of controller modes; each ``|``-separated item of the second argument is one
override set (``field=value;sub.field=value``, as ``walk_terrain_seeds.make_config``; an empty item is the
default config). ``torso`` runs the cases of ``walk_cases.py`` (walking 0.2 m/s; command cases report the
largest distance from the controller's commanded path), ``swing`` the swing-push scenario (a push of the given
magnitude and direction [deg] on the swing foot for 0.2 s, ``phase_delay`` after the start of the first right
swing after each ``--starts`` time: BRUCE's stride is about 0.46 s, so starts 0.2 s apart meet a new stride
every second or third start; one start meets one stride), ``terrain``
the boards. ``torso --loops "truth|kf|kf+nodelay|truth+delay|kf+ideal"`` runs each sensing loop
(``walk_cases.loop_config``). One line per (overrides, mode): survived/total and each run's fall time.
"""

from __future__ import annotations

import argparse
import logging
import math
import multiprocessing as mp
import pathlib
import sys
from collections import defaultdict

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import walk_cases  # noqa: E402
from walk_terrain_seeds import make_config  # noqa: E402

from momentum_wbc.sim.scenarios import PushConfig, TerrainConfig, run_scenario, scenario_defaults  # noqa: E402

LOGGER = logging.getLogger("push_cells")


def _torso(job):
    case, mode, onset, ov, force, duration, loop = job
    s, log = walk_cases.run_case(case, mode, duration, onset, force=force, controller_config=make_config(ov),
                                 loop=loop)  # fmt: skip
    path = np.c_[log["rec_path_x"], log["rec_path_y"]]
    ok = np.isfinite(path[:, 0])
    dev = float(np.max(np.linalg.norm(path[ok] - log["com"][ok, :2], axis=1))) if ok.any() else float("nan")
    key = (ov if not loop else f"{ov or 'default'} @{loop}", mode)
    return key, s["fell"], s["fall_time_s"], f"ok(dev {100 * dev:.0f}cm)"


def _swing(job):
    mode, ov, force, delay, direction, duration, start = job
    cfg = scenario_defaults("swing-push", controller=mode, controller_config=make_config(ov),
                            duration=max(duration, start + 3.0))  # fmt: skip
    th = math.radians(direction)
    cfg.push = PushConfig(force=(force * math.cos(th), force * math.sin(th), 0.0), body="swing_foot", start=start,
                          duration=0.2, phase_delay=delay)  # fmt: skip
    s = run_scenario(cfg).summary
    return (ov, mode), s["fell"], s["fall_time_s"], "ok"


def _terrain(job):
    mode, ov, seed, duration, height = job
    cfg = scenario_defaults("terrain", controller=mode, controller_config=make_config(ov), duration=duration,
                            seed=seed)  # fmt: skip
    if height is not None:
        cfg.terrain = TerrainConfig(heights=(height,))
    s = run_scenario(cfg).summary
    return (ov, mode), s["fell"], s["fall_time_s"], "ok"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kind", choices=("torso", "swing", "terrain"))
    ap.add_argument("modes")
    ap.add_argument("overrides", nargs="?", default="")
    ap.add_argument("--cases", default="torso_fwd,torso_back,torso_left,torso_right")
    ap.add_argument("--onsets", default="3.0,3.12,3.24,3.36")
    ap.add_argument("--force", type=float, default=None)
    ap.add_argument("--forces", default="6,8,10")
    ap.add_argument("--delays", default="0,0.1")
    ap.add_argument("--dirs", default="0,180")
    ap.add_argument("--starts", default="3.0", help="swing: earliest push onsets [s] (each run lasts >= start + 3 s)")
    ap.add_argument("--seeds", default="0,1,2,3")
    ap.add_argument("--height", type=float, default=None)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--loops", default="", help="torso: |-separated sensing loops (walk_cases.loop_config)")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    modes, ovs = a.modes.split(","), a.overrides.split("|")
    if a.kind == "torso":
        dur = a.duration or 6.0
        jobs = [(c, m, float(o), ov, a.force, dur, lp) for lp in a.loops.split("|") for ov in ovs for m in modes
                for c in a.cases.split(",") for o in a.onsets.split(",")]  # fmt: skip
        fn = _torso
    elif a.kind == "swing":
        dur = a.duration or 6.0
        jobs = [(m, ov, float(f), float(d), float(r), dur, float(st)) for ov in ovs for m in modes
                for f in a.forces.split(",") for d in a.delays.split(",") for r in a.dirs.split(",")
                for st in a.starts.split(",")]  # fmt: skip
        fn = _swing
    else:
        dur = a.duration or 12.0
        jobs = [(m, ov, int(s), dur, a.height) for ov in ovs for m in modes for s in a.seeds.split(",")]
        fn = _terrain
    with mp.Pool(a.jobs) as pool:
        results = pool.map(fn, jobs)
    table = defaultdict(list)
    for key, fell, t_fall, ok in results:
        table[key].append(f"{t_fall:.2f}" if fell else ok)
    for (ov, mode), cells in table.items():
        n_ok = sum(c.startswith("ok") for c in cells)
        LOGGER.warning("%s %-50s %-9s %d/%d  %s", a.kind, ov or "default", mode, n_ok, len(cells), " ".join(cells))


if __name__ == "__main__":
    main()
