"""The battery's swing-push cells on any robot, with ``ControllerConfig`` overrides and a per-tick log.

Usage::

    PYTHONPATH=src python benchmarks/g1_swing_cells.py MODES ["OVERRIDES|..."] [--robot g1]
        [--post "OVERRIDES|..."] [--delays 0,0.05,0.1] [--force 10] [--dir 0] [--duration 5] [--start 3.0]
        [--log DIR] [--counterfactual] [--oracle true|cut]

``MODES`` is a comma list of controller modes. Each ``|``-separated item of ``OVERRIDES`` is applied to the BRUCE
defaults before :func:`momentum_wbc.tuning.scaled_controller_config` scales them to the robot (as the battery's G1
config is built; on BRUCE nothing is scaled); each item of ``--post`` is applied to the robot's config after scaling
(``field=value;sub.field=value``, as ``walk_terrain_seeds.make_config``). The cells are the battery's
(``momentum_wbc.sim.battery``): the right swing foot pushed ``FORCE`` BRUCE-newtons (times the weight ratio) for 0.2
s, ``delay`` after the step start at 3.0 s (``--start``; the sweep: 2.5 s), released at touchdown. One line per
override set; each cell reports its largest swing-foot error in parentheses. ``--log`` writes
``MODE_DELAY[_TAG].npz``: the scenario log plus, per tick, the leg
observer's per-foot force estimates (``f_hat_r``, ``f_hat_l``), the swing compensation the WBC got (``sw_comp``: the
force rows of the applied ``tau_ext_swing``, zero when none), the swing side, the drift estimate, the largest ``|tau| /
limit`` and the joint at it, and from MuJoCo the ground's contact force on each foot (``ground_r``, ``ground_l``:
world x, y, z [N] and the yaw moment about the foot frame's origin [N m]) and the joint-limit constraint's
generalized force per joint (``tau_limit_j``, MuJoCo's limit rows ``J^T f``, mean over the tick's physics steps,
model order [N m]); and per joint (model order, nj): the
observer's ``F_hat`` and the part eq 17's point force leaves (``F_residual``), the applied push as a joint torque at the
push point (``tau_push_j = J_j^T f_push``, the sole centroid, CoM coordinates: what ``F_hat`` should be), the joint part
of the ``tau_ext_swing`` the WBC got (``tau_sw_j``, after the hold), ``tau_ff``, the right foot's roll, pitch, yaw
(``foot_rpy_r`` [rad], pitch > 0 toe-down) and eq 33's row correction (``eq33_rows``).

Diagnostics (with ``--log``; not controller options): ``--counterfactual`` solves each compensated tick's QP once more
without eq 33 and logs ``tau_ff_eq33``, the feed-forward torque eq 33 adds per joint; ``--oracle true`` gives eq 33 the
applied push (``J^T f_push`` while the right foot swings: no observer lag, but also no ground force at a scuffing
foot), ``--oracle cut`` the observer's estimate zeroed from the tick the push is released. Both replace the value after
``swing_contact_hold``.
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
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            _PLANT[:] = [self]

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
            # the joint-limit rows' generalized force, J_efc^T f_efc over the limit rows only (model joint order)
            f_lim = np.where(d.efc_type == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT, d.efc_force, 0.0)
            qfrc = np.zeros(m.nv)
            mujoco.mj_mulJacTVec(m, d, qfrc, f_lim)
            lim_j = qfrc[6 + self.joint_map.sim_index]
            _PLANT_ROWS.append(np.concatenate([out.reshape(-1), lim_j]))

    sc.MujocoPlant = RecordingPlant


_EXTRA: list = []
_COUNTERFACTUAL = [False]
#: ``--oracle``: "" (the estimate), "true" (eq 33 gets the applied push, J^T f at the sole centroid, no observer
#: lag), "cut" (the estimate, zeroed from the tick the push is released); a diagnostic, not a controller option
_ORACLE = [""]
_PLANT: list = []


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    return (
        float(np.arctan2(R[2, 1], R[2, 2])),
        float(-np.arcsin(np.clip(R[2, 0], -1.0, 1.0))),
        float(np.arctan2(R[1, 0], R[0, 0])),
    )


def _install_recorder() -> None:
    base = sc.BipedController

    class Recording(base):
        def _wbc_solve(self, *args, **kwargs):
            """With ``--counterfactual``: the same QP without eq 33 first, its ``tau_ff`` kept for the log."""
            t_sw = kwargs.get("tau_ext_swing")
            if _ORACLE[0] and t_sw is not None and _PLANT:
                f_push = _PLANT[0].applied_force
                if f_push.any():
                    self._oracle_pushed = True
                if _ORACLE[0] == "true":
                    jac = self.robot.point_jac_c[self.robot.foot_point_index[0]].mean(axis=0)
                    t_sw = jac.T @ f_push if self.gait.swing_side == "right" else np.zeros_like(t_sw)
                elif getattr(self, "_oracle_pushed", False) and not f_push.any():
                    t_sw = np.zeros_like(t_sw)
                kwargs["tau_ext_swing"] = t_sw
            self._tau_sw_applied = None if t_sw is None else np.array(t_sw[6:], dtype=float)
            if _COUNTERFACTUAL[0] and kwargs.get("tau_ext_swing") is not None and kwargs.get("compensate_swing"):
                alt = self._solve_orig(*args, **{**kwargs, "compensate_swing": False})
                self._tau_ff_nocomp = alt.tau_ff.copy()
            else:
                self._tau_ff_nocomp = None
            return self._solve_orig(*args, **kwargs)

        def step(self, t, q, v, contacts, command=(0.0, 0.0, 0.0)):
            if not hasattr(self, "_solve_orig"):
                self._solve_orig = self.wbc.solve
                self.wbc.solve = self._wbc_solve
                self._tau_ff_nocomp = None
            self._tau_sw_applied = None
            out = super().step(t, q, v, contacts, command)
            tau, info = out[0], out[3]
            robot = self.robot
            nj = robot.nj
            idx_r = robot.foot_point_index[0]
            jac_r = robot.point_jac_c[idx_r].mean(axis=0)[:, 6:]  # the right sole centroid (the push point), joints
            est0 = info["observer"].get("leg")
            F_hat = est0.F_hat if est0 is not None else np.full(nj, np.nan)
            resid = est0.residual if est0 is not None else np.full(nj, np.nan)
            t_sw = self._tau_sw_applied
            comp = np.asarray(info["wbc"].swing_compensation)
            comp6 = np.full(6, np.nan)
            comp6[: min(6, comp.size)] = comp[:6]
            tff = info["wbc"].tau_ff
            d_tff = tff - self._tau_ff_nocomp if self._tau_ff_nocomp is not None else np.full(nj, np.nan)
            _EXTRA.append(
                np.concatenate(
                    [
                        _rpy(robot.foot_rot[0]),
                        F_hat,
                        resid,
                        jac_r.reshape(-1),
                        comp6,
                        tff,
                        d_tff,
                        np.full(nj, np.nan) if t_sw is None else t_sw,
                    ]
                )
            )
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
             duration: float, log_dir: pathlib.Path | None, tag: str = "", start: float = 3.0) -> dict:  # fmt: skip
    """One swing-push cell; returns the summary (and writes the log with ``log_dir``)."""
    th = np.radians(direction)
    scfg = sc.scenario_defaults("swing-push", controller=mode, robot=robot, walk_start=WALK_START,
                                duration=duration, controller_config=cfg)  # fmt: skip
    scfg = sc.with_push(scfg, force=(force * np.cos(th), force * np.sin(th), 0.0), start=start, phase_delay=delay)
    _ROWS.clear()
    _PLANT_ROWS.clear()
    _EXTRA.clear()
    res = sc.run_scenario(scfg)
    if log_dir is not None:
        rows = np.array(_ROWS)
        out = dict(res.log)
        n_sub = max(1, int(round(cfg.dt / scfg.physics_dt)))
        plant_rows = np.array(_PLANT_ROWS)
        ground = plant_rows[n_sub - 1 :: n_sub][: len(rows)]  # the last physics step of each tick
        out["ground_r"], out["ground_l"] = ground[:, 0:4], ground[:, 4:8]
        # MuJoCo's joint-limit torque per joint, mean over the physics steps that follow each tick's command
        n_t = min(len(rows), len(plant_rows) // n_sub)
        lim = plant_rows[: n_t * n_sub, 8:].reshape(n_t, n_sub, -1).mean(axis=1)
        out["tau_limit_j"] = np.vstack([lim, np.full((len(rows) - n_t, lim.shape[1]), np.nan)])
        k = 1
        for name, n in _COLS:
            out[name] = rows[:, k : k + n] if n > 1 else rows[:, k]
            k += n
        extra = np.array(_EXTRA)
        nj = (extra.shape[1] - 9) // 8
        k = 0
        for name, n in (("foot_rpy_r", 3), ("F_hat", nj), ("F_residual", nj), ("jac_r", 3 * nj),
                        ("eq33_rows", 6), ("tau_ff", nj), ("tau_ff_eq33", nj), ("tau_sw_j", nj)):  # fmt: skip
            out[name] = extra[:, k : k + n]
            k += n
        out["jac_r"] = out["jac_r"].reshape(-1, 3, nj)
        # the applied push as a joint torque at the push point (the sole centroid): what F_hat should be
        out["tau_push_j"] = np.einsum("kij,ki->kj", out["jac_r"], out["push_force"])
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
    ap.add_argument("--start", type=float, default=3.0, help="earliest push onset [s] (the sweep's: 2.5)")
    ap.add_argument("--log", default=None)
    ap.add_argument("--tag", default="", help="suffix of the log files")
    ap.add_argument("--oracle", default="", choices=("", "true", "cut"), help="with --log: see _ORACLE")
    ap.add_argument(
        "--counterfactual",
        action="store_true",
        help="with --log: solve each compensated tick's QP once more without eq 33 (tau_ff_eq33)",
    )
    args = ap.parse_args()
    log_dir = pathlib.Path(args.log) if args.log else None
    _COUNTERFACTUAL[0] = args.counterfactual
    _ORACLE[0] = args.oracle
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
                    s = run_cell(
                        args.robot, mode, cfg, delay, args.force, args.dir, args.duration, log_dir, args.tag, args.start
                    )
                    err = s["max_swing_foot_error_m"]
                    res.append(("ok" if not s["fell"] else f"falls {s['fall_time_s']:.2f}") + f" ({100 * err:.1f} cm)")
                n_ok = sum(r.startswith("ok") for r in res)
                LOGGER.info("%s pre=%r post=%r %s: %d/%d %s", args.robot, pre, post, mode, n_ok, len(res), res)


if __name__ == "__main__":
    main()
