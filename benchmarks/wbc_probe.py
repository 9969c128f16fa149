"""Re-solve the WBC QP of one tick of a walking case with other weights: where the ground force goes.

Usage: ``PYTHONPATH=src python benchmarks/wbc_probe.py CASE MODE T [T ...]`` (cases of ``walk_cases.py``, onset
3.0 s). At each tick ``T`` [s] the controller's own QP (its stance mask, CoM and swing references and CoM-task
compensation) is solved again by a fresh :class:`~momentum_wbc.wbc.WeightedWBC` on the same robot state for
each weight variant, and the stance points' normal forces, the total ground fx, the QP's CoM acceleration and
base pitch acceleration are logged (docs/walking_diagnosis.md, section 9).
"""

from __future__ import annotations

import dataclasses
import logging
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import walk_cases  # noqa: E402

from momentum_wbc.sim import scenarios as sc  # noqa: E402
from momentum_wbc.wbc import WeightedWBC  # noqa: E402

LOGGER = logging.getLogger("wbc_probe")


def variants(c0):
    """The weight variants compared (name -> ``WBCConfig``)."""
    rep = dataclasses.replace
    return {
        "as configured": c0,
        "w_swing 10": rep(c0, w_swing=10.0),
        "w_swing 1": rep(c0, w_swing=1.0),
        "w_swing 0.01": rep(c0, w_swing=0.01),
        "no angular rows, no orientation": rep(c0, w_com=np.array([*c0.w_com[:3], 0.0, 0.0, 0.0]), w_orientation=0.0),
        "w_com xy 50": rep(c0, w_com=np.array([50.0, 50.0, *c0.w_com[2:]])),
        "w_stance 1e5": rep(c0, w_stance=1e5),
        "w_orientation 0 (angular rows kept)": rep(c0, w_orientation=0.0),
        "w_orientation 1": rep(c0, w_orientation=1.0),
        "no joint-limit task": rep(c0, joint_limit_margin=0.0),
    }


def install(probe_times):
    """Wrap the scenario's controller so that the probe runs after the ticks nearest ``probe_times``."""
    base = sc.BipedController

    class Probe(base):
        def step(self, t, q, v, contacts, command=(0.0, 0.0, 0.0)):
            out = super().step(t, q, v, contacts, command)
            if self.gait.walking and any(abs(t - pt) < 1e-3 for pt in probe_times):
                info = out[3]
                comp = info["observer"].get("stance_compensation")
                t_st = None if comp is None else np.r_[comp, np.zeros(self.robot.nv - 6)]
                LOGGER.info("t=%.3f compensation %s, CoM task wrench %s", t, None if comp is None else
                            np.round(comp, 2), np.round(info["wbc"].w_des, 2))  # fmt: skip
                for name, cfg in variants(self.wbc.config).items():
                    sol = WeightedWBC(self.robot, cfg, jit=False).solve(
                        info["stance_mask"], info["com_ref"], info["swing_ref"], tau_ext_stance=t_st,
                        tau_ext_swing=None, compensate_swing=False,
                    )  # fmt: skip
                    LOGGER.info("  %-32s fz %s  fx %6.1f N  CoM acc x %6.2f  pitch acc %7.1f", name,
                                np.round(sol.forces[:, 2], 1), sol.forces[:, 0].sum(), sol.nu_dot[0],
                                sol.nu_dot[4])  # fmt: skip
            return out

    sc.BipedController = Probe
    walk_cases._install_recorder()


def main() -> None:
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    LOGGER.setLevel(logging.INFO)
    case, mode, times = sys.argv[1], sys.argv[2], [float(x) for x in sys.argv[3:]]
    install(times)
    walk_cases.run_case(case, mode, max(times) + 0.01, 3.0)


if __name__ == "__main__":
    main()
