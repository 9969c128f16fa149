"""The battery's swing-push cells on any robot, with ``ControllerConfig`` overrides and a per-tick log.

Usage::

    PYTHONPATH=src python benchmarks/g1_swing_cells.py MODES ["OVERRIDES|..."] [--robot g1]
        [--post "OVERRIDES|..."] [--delays 0,0.05,0.1] [--force 10] [--dir 0] [--duration 5] [--log DIR]

``MODES`` is a comma list of controller modes. Each ``|``-separated item of ``OVERRIDES`` is applied to the BRUCE
defaults before :func:`momentum_wbc.tuning.scaled_controller_config` scales them to the robot (as the battery's G1
config is built; on BRUCE nothing is scaled); each item of ``--post`` is applied to the robot's config after scaling
(``field=value;sub.field=value``, as ``walk_terrain_seeds.make_config``). The cells are the battery's
(``momentum_wbc.sim.battery``): the right swing foot pushed ``FORCE`` BRUCE-newtons (times the weight ratio) for 0.2
s, ``delay`` after the step start at 3.0 s, released at touchdown. One line per override set;
each cell reports its largest
swing-foot error in parentheses. ``--log`` writes ``MODE_DELAY[_TAG].npz``: the scenario log plus, per tick, the leg
observer's per-foot force estimates (``f_hat_r``, ``f_hat_l``), the swing compensation the WBC got (``sw_comp``: the
force rows of the applied ``tau_ext_swing``, zero when none), the swing side, the drift estimate, the largest ``|tau| /
limit`` and the joint at it, and from MuJoCo the ground's contact force on each foot (``ground_r``, ``ground_l``:
world x, y, z [N] and the yaw moment about the foot frame's origin [N m]).
"""

from __future__ import annotations

import argparse
import logging
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from walk_terrain_seeds import make_config  # noqa: E402

from momentum_wbc import load_robot
from momentum_wbc.controller import ControllerConfig
from momentum_wbc.sim import scenarios as sc
from momentum_wbc.sim.battery import WALK_START
from momentum_wbc.tuning import controller_config_for, scaled_controller_config

LOGGER = logging.getLogger("g1_swing_cells")


def robot_config(robot_name: str, pre: str, post: str) -> ControllerConfig:
    """The robot's controller config with ``pre`` applied to the BRUCE base and ``post`` after scaling."""
    robot = load_robot(robot_name)
    if robot_name == "bruce":
        cfg = make_config(pre)
    elif pre:
        cfg = scaled_controller_config(robot, make_config(pre))
    else:
        cfg = controller_config_for(robot)
    return make_config(post, cfg)


_ROWS: list = []
_PLANT_ROWS: list = []


def _install_plant_recorder() -> None:
    """Per physics step: the ground's contact force on each foot (world frame) and its yaw moment about the foot."""
    import mujoco

    base = sc.MujocoPlant

    class RecordingPlant(base):
        def step(self, tau, n_steps=1):
            super().step(tau, n_steps)
            m, d = self.model, self.data
            out = np.zeros((2, 4))
            c6 = np.zeros(6)
            for i in range(d.ncon):
                con = d.contact[i]
                for sign, geom in ((1.0, con.geom2), (-1.0, con.geom1)):
                    body = m.geom_bodyid[geom]
                    if body not in self.foot_body_ids:
                        continue
                    mujoco.mj_contactForce(m, d, i, c6)
                    frame = con.frame.reshape(3, 3)
                    f = sign * frame.T @ c6[:3]  # contact frame -> world; + on geom2's body
                    foot = self.foot_body_ids.index(body)
                    r = con.pos - d.xpos[body]
                    out[foot, :3] += f
                    out[foot, 3] += r[0] * f[1] - r[1] * f[0]
            _PLANT_ROWS.append(out.reshape(-1))

    sc.MujocoPlant = RecordingPlant


def _install_recorder() -> None:
    base = sc.BipedController

    class Recording(base):
        def step(self, t, q, v, contacts, command=(0.0, 0.0, 0.0)):
            out = super().step(t, q, v, contacts, command)
            tau, info = out[0], out[3]
            lim = self.limiter.tau_max
            ratio = np.abs(tau) / lim
            est = info["observer"].get("leg")
            f_r = f_l = (np.nan,) * 3
            sw_comp = (0.0,) * 3
            in_c = (np.nan, np.nan)
            if est is not None:
                f_r, f_l = est.f_hat[0], est.f_hat[1]
                in_c = tuple(float(x) for x in est.in_contact[:2])
                if "swing_compensation" in info["observer"]:
                    sw_comp = info["observer"]["swing_compensation"][:3]
            g = self.gait
            sol = info["wbc"]
            _ROWS.append(
                [
                    t,
                    *f_r,
                    *f_l,
                    *in_c,
                    *sw_comp,
                    {None: -1, "right": 0, "left": 1}[g.swing_side],
                    *self.drift.u,
                    float(ratio.max()),
                    float(ratio.argmax()),
                    float(np.sum(ratio > 0.999)),
                    *sol.forces.sum(axis=0),
                ]
            )
            return out

    sc.BipedController = Recording


_COLS = (
    ("f_hat_r", 3),
    ("f_hat_l", 3),
    ("obs_contact", 2),
    ("sw_comp", 3),
    ("swing_side", 1),
    ("drift_u", 2),
    ("tau_ratio", 1),
    ("tau_ratio_joint", 1),
    ("n_at_limit", 1),
    ("wbc_force", 3),
)


def run_cell(robot: str, mode: str, cfg: ControllerConfig, delay: float, force: float, direction: float,
             duration: float, log_dir: pathlib.Path | None, tag: str = "") -> dict:  # fmt: skip
    """One swing-push cell; returns the summary (and writes the log with ``log_dir``)."""
    th = np.radians(direction)
    scfg = sc.scenario_defaults("swing-push", controller=mode, robot=robot, walk_start=WALK_START,
                                duration=duration, controller_config=cfg)  # fmt: skip
    scfg = sc.with_push(scfg, force=(force * np.cos(th), force * np.sin(th), 0.0), start=3.0, phase_delay=delay)
    _ROWS.clear()
    _PLANT_ROWS.clear()
    res = sc.run_scenario(scfg)
    if log_dir is not None:
        rows = np.array(_ROWS)
        out = dict(res.log)
        n_sub = max(1, int(round(cfg.dt / scfg.physics_dt)))
        ground = np.array(_PLANT_ROWS)[n_sub - 1 :: n_sub][: len(rows)]  # the last physics step of each tick
        out["ground_r"], out["ground_l"] = ground[:, 0:4], ground[:, 4:8]
        k = 1
        for name, n in _COLS:
            out[name] = rows[:, k : k + n] if n > 1 else rows[:, k]
            k += n
        log_dir.mkdir(parents=True, exist_ok=True)
        name = f"{mode}_{int(round(1000 * delay))}{('_' + tag) if tag else ''}.npz"
        np.savez_compressed(log_dir / name, **out)
    return res.summary


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("modes")
    ap.add_argument("overrides", nargs="?", default="")
    ap.add_argument("--robot", default="g1")
    ap.add_argument("--post", default="")
    ap.add_argument("--delays", default="0,0.05,0.1")
    ap.add_argument("--force", type=float, default=10.0)
    ap.add_argument("--dir", type=float, default=0.0)
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--log", default=None)
    ap.add_argument("--tag", default="", help="suffix of the log files")
    args = ap.parse_args()
    log_dir = pathlib.Path(args.log) if args.log else None
    if log_dir is not None:
        _install_recorder()
        _install_plant_recorder()
    delays = [float(d) for d in args.delays.split(",")]
    for pre in args.overrides.split("|"):
        for post in args.post.split("|"):
            cfg = robot_config(args.robot, pre, post)
            for mode in args.modes.split(","):
                res = []
                for delay in delays:
                    s = run_cell(args.robot, mode, cfg, delay, args.force, args.dir, args.duration, log_dir, args.tag)
                    err = s["max_swing_foot_error_m"]
                    res.append(("ok" if not s["fell"] else f"falls {s['fall_time_s']:.2f}") + f" ({100 * err:.1f} cm)")
                n_ok = sum(r.startswith("ok") for r in res)
                LOGGER.info("%s pre=%r post=%r %s: %d/%d %s", args.robot, pre, post, mode, n_ok, len(res), res)


if __name__ == "__main__":
    main()
