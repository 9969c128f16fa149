"""BRUCE in any scenario of ``momentum_wbc.sim.scenarios`` over seeds, with ``ControllerConfig`` overrides: A/B checks.

Usage::

    PYTHONPATH=src python benchmarks/scenario_seeds.py SCENARIO MODE SEEDS "OVERRIDES|OVERRIDES..." [--duration S]

``SCENARIO`` is one of ``walk``, ``swing-push``, ``terrain``, ``complex``; ``SEEDS`` a comma list (the board
layout's seed); each ``|``-separated item of the last argument is one override set (``field=value;sub.field=value``,
as ``walk_terrain_seeds.make_config``; an empty item is the default config). One line per override set: walked
of the seeds and each run's fall time. Example (docs/results.md, sixth session)::

    PYTHONPATH=src python benchmarks/scenario_seeds.py complex proposed 1,10,11 \
        "|wbc.swing_compensation_locks_stops=False"
"""

from __future__ import annotations

import argparse
import logging

from walk_terrain_seeds import make_config

from momentum_wbc.sim.scenarios import run_scenario, scenario_defaults

LOGGER = logging.getLogger("scenario_seeds")


def main() -> None:
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario")
    ap.add_argument("mode")
    ap.add_argument("seeds")
    ap.add_argument("overrides", nargs="?", default="")
    ap.add_argument("--duration", type=float, default=None)
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    for ov in a.overrides.split("|"):
        results = []
        for seed in seeds:
            kw = {"controller": a.mode, "seed": seed, "controller_config": make_config(ov)}
            if a.duration is not None:
                kw["duration"] = a.duration
            r = run_scenario(scenario_defaults(a.scenario, **kw))
            s = r.summary
            results.append("ok" if not s["fell"] else f"{s['fall_time_s']:.2f}")
        walked = sum(x == "ok" for x in results)
        line = " ".join(results)
        LOGGER.warning("%s %-45s %-8s %d/%d  %s", a.scenario, ov or "default", a.mode, walked, len(seeds), line)


if __name__ == "__main__":
    main()
