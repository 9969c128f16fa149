"""Stepping in place: where the DCM's forward bias comes from (docs/walking_diagnosis.md, section 15).

Usage::

    PYTHONPATH=src python benchmarks/bias_probe.py [--controller proposed] [--duration 6] [--command 0,0,0]
        [--overrides "field=value;sub.field=value"] [--from 1.0]

A user's own loop (walk start 0.5 s, MuJoCo 1 kHz, control 500 Hz, truth state) that logs, per control tick,
the planner's stance anchor ``p_0``, the controller's CoM and MuJoCo's, eq 25's CoM acceleration reference, the
WBC's planned CoM acceleration and forces, MuJoCo's ground force and centre of pressure (``mj_contactForce``)
and the centroidal angular momentum per body group (torso, each leg; Pinocchio, from the logged state). Then,
over the steps after ``--from`` (heading assumed along x: stepping in place or walking along x):

* the model checks: CoM (controller vs MuJoCo), the CoM's height above the stance sole vs ``com_height``;
* by time in the step, the offsets from the anchor [cm] of the point the CoM accelerates about
  (``x_c - xdd / omega^2``, executed and as the WBC planned it), of the CoP, and ``CMP - CoP = Ldot_y / F_z``
  split into torso, stance leg and swing leg;
* per step, the DCM at the step's end against eq 20 about the anchor, ``omega int e^{omega (T-s)} (p_0 - q) ds``
  for each of those points (the DCM excess the footholds then have to absorb), and the touchdown impact's
  horizontal ground impulse.
"""

from __future__ import annotations

import argparse
import logging
import pathlib
import sys

import mujoco
import numpy as np
import pinocchio as pin

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from walk_terrain_seeds import make_config  # noqa: E402

import momentum_wbc  # noqa: E402
from momentum_wbc.controller import BipedController  # noqa: E402
from momentum_wbc.sim.plant import MujocoPlant  # noqa: E402

LOGGER = logging.getLogger("bias_probe")
IMPACT = 0.02  # the touchdown impact's window at the start of a step [s]


def _ground(plant, floor) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Total ground force on the robot, its CoP (x, y) and the force per foot (2 x 3), from MuJoCo's contacts."""
    m, d = plant.model, plant.data
    f, mom, per_foot, f6 = np.zeros(3), np.zeros(2), np.zeros((2, 3)), np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        if c.geom1 not in floor and c.geom2 not in floor:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        fw = c.frame.reshape(3, 3).T @ f6[:3]
        if c.geom2 in floor:  # the force on geom1 is the opposite of the one on geom2
            fw, other = -fw, c.geom1
        else:
            other = c.geom2
        f += fw
        mom += fw[2] * c.pos[:2]
        body = m.geom_bodyid[other]
        per_foot[0 if body == plant.foot_body_ids[0] else 1] += fw
    return f, mom / max(f[2], 1e-9), per_foot


def run(controller: str, duration: float, command, overrides: str) -> dict:
    """The loop; returns the per-tick log as arrays."""
    robot = momentum_wbc.load_robot("bruce")
    plant = MujocoPlant(robot)
    plant.reset(robot.stand_configuration())
    ctl = BipedController(robot, mode=controller, config=make_config(overrides))
    floor = {i for i in range(plant.model.ngeom) if plant.model.geom_bodyid[i] == 0}
    n_sub = int(round(ctl.config.dt / plant.model.opt.timestep))
    rows = {k: [] for k in ("t", "walk", "side", "tin", "anchor", "com", "com_mj", "acc_ref", "acc_qp", "force",
                            "cop", "foot_force", "q", "v")}  # fmt: skip
    for _ in range(int(duration / ctl.config.dt)):
        t = plant.time
        if t >= 0.5:
            ctl.start_walking(t)
        q, v = plant.state()
        tau, _, _, info = ctl.step(t, q, v, plant.contacts(), command)
        g = ctl.gait
        com_mj = plant.data.subtree_com[1].copy()
        force, cop, foot = np.zeros(3), np.zeros(2), np.zeros((2, 3))
        for _ in range(n_sub):
            plant.step(tau, 1)
            f, c, pf = _ground(plant, floor)
            force, cop, foot = force + f / n_sub, cop + c / n_sub, foot + pf / n_sub
        for key, val in (("t", t), ("walk", g.walking), ("side", {"right": 1, "left": 2}.get(g.stance_side, 0)),
                         ("tin", t - g.step_start), ("anchor", np.array(g.stance_anchor, float)),
                         ("com", robot.com.copy()), ("com_mj", com_mj), ("acc_ref", info["com_ref"].acc[:3].copy()),
                         ("acc_qp", info["wbc"].nu_dot[:3].copy()), ("force", force), ("cop", cop),
                         ("foot_force", foot), ("q", q), ("v", v)):  # fmt: skip
            rows[key].append(val)
        if robot.com[2] < 0.25:
            LOGGER.info("fell at %.2f s", t)
            break
    log = {k: np.array(v) for k, v in rows.items()}
    log["omega"], log["mass"], log["com_height"] = ctl.omega, robot.mass, ctl.config.com_height
    log["robot"] = robot
    return log


def angular_momentum_by_group(robot, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Centroidal angular momentum (world axes, about the CoM) of the torso (with the arms) and each leg (3 x 3)."""
    model = robot.model
    data = model.createData()
    group = np.zeros(model.njoints, dtype=int)
    for j in range(1, model.njoints):
        k = j
        while model.parents[k] > 1:
            k = model.parents[k]
        name = model.names[k]
        group[j] = 1 if name.endswith("_r") else (2 if name.endswith("_l") else 0)
    out = np.zeros((len(q), 3, 3))
    for i in range(len(q)):
        pin.forwardKinematics(model, data, q[i], v[i])
        com = pin.centerOfMass(model, data, q[i])
        for j in range(1, model.njoints):
            f = data.oMi[j].act(model.inertias[j] * data.v[j])
            out[i, group[j]] += f.angular - np.cross(com, f.linear)
    return out


def report(log: dict, t_from: float) -> None:
    """The model checks, the in-step profile and the per-step DCM excess (see the module docstring)."""
    t, tin, side, w, m = log["t"], log["tin"], log["side"], log["omega"], log["mass"]
    p, c, force, cop = log["anchor"], log["com"], log["force"], log["cop"]
    sel = log["walk"].astype(bool) & (t > t_from) & (force[:, 2] > 5.0)
    height = c[:, 2] - p[:, 2]
    LOGGER.info("CoM controller - MuJoCo: max %.2f mm; CoM height above the sole %.4f m (com_height %.3f)",
                1e3 * np.abs(log["com"] - log["com_mj"])[sel].max(), height[sel].mean(), log["com_height"])  # fmt: skip
    acc_true = force / m - np.array([0.0, 0.0, 9.81])
    L = angular_momentum_by_group(log["robot"], log["q"], log["v"])
    Ld = np.gradient(L[:, :, 1], t, axis=0)  # d L_y / dt per group
    right = side == 1
    stance_leg = np.where(right, Ld[:, 1], Ld[:, 2])
    swing_leg = np.where(right, Ld[:, 2], Ld[:, 1])
    pts = {  # offsets from the anchor along x [m]
        "executed": c[:, 0] - acc_true[:, 0] / w**2 - p[:, 0],
        "WBC plan": c[:, 0] - log["acc_qp"][:, 0] / w**2 - p[:, 0],
        "CoP": cop[:, 0] - p[:, 0],
        "torso Ldot/Fz": Ld[:, 0] / force[:, 2],
        "stance leg": stance_leg / force[:, 2],
        "swing leg": swing_leg / force[:, 2],
    }
    LOGGER.info("by time in step [cm]:  t_in | " + " | ".join(f"{k:>13s}" for k in pts))
    for a in np.arange(0.0, 0.24, 0.02):
        s = sel & (tin >= a) & (tin < a + 0.02)
        if s.sum() > 0:
            LOGGER.info("                      %.2f | " + " | ".join("%13.2f" for _ in pts), a,
                        *(100 * x[s].mean() for x in pts.values()))  # fmt: skip
    starts = np.flatnonzero(np.diff(tin) < 0) + 1
    starts = starts[t[starts] > t_from]
    parts = dict(pts)
    parts["execution after impact"] = np.where(tin >= IMPACT, pts["executed"] - pts["WBC plan"], 0.0)
    parts["impact (first 20 ms)"] = np.where(tin < IMPACT, pts["executed"] - pts["WBC plan"], 0.0)
    per_step, impulse = [], []
    for a, b in zip(starts[:-1], starts[1:], strict=True):
        s = tin[a:b]
        weight = w * np.exp(w * (s[-1] + (t[1] - t[0]) - s)) * (t[1] - t[0])
        per_step.append([-(weight @ np.nan_to_num(x[a:b])) for x in parts.values()])
        early = slice(a, a + int(round(IMPACT / (t[1] - t[0]))))
        impulse.append(force[early, 0].sum() * (t[1] - t[0]))
    per_step = np.array(per_step)
    LOGGER.info("per step (%d steps): DCM at the step's end against eq 20 about the anchor [cm], mean (std):",
                len(per_step))  # fmt: skip
    for k, col in zip(parts, per_step.T, strict=True):
        LOGGER.info("  %-24s %6.2f (%.2f)", k, 100 * col.mean(), 100 * col.std())
    LOGGER.info("touchdown impact: horizontal ground impulse in the first 20 ms %.3f N s (DCM %+.2f cm)",
                np.mean(impulse), 100 * np.mean(impulse) / (m * w))  # fmt: skip
    k0 = int(np.flatnonzero(t >= 0.5)[0])
    LOGGER.info("CoM x: largest distance from the walk start %.1f cm", 100 * np.abs(c[k0:, 0] - c[k0, 0]).max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="proposed")
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--command", default="0,0,0")
    ap.add_argument("--overrides", default="")
    ap.add_argument("--from", dest="t_from", type=float, default=1.0)
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    command = tuple(float(x) for x in args.command.split(","))
    report(run(args.controller, args.duration, command, args.overrides), args.t_from)


if __name__ == "__main__":
    main()
