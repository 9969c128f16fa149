"""Why does the controller fall on the estimator when it walks on truth? Ablations of the kf closed loop (issue 14).

Each run is one ``run_scenario`` with ``estimator="kf"`` and one change (docs/estimation.md, "Why the controller
fell on its sensors"), or a truth run with a change of the push:

* sensor variants: ``ideal`` (no noise, bias, quantization or switch effects), ``nobias``, ``nogyrobias``,
  ``noaccelbias``, ``nonoise``, ``noswitch`` (ideal switches), ``nobounce``, ``bounce=S``, ``debounce=S``,
  ``noswdelay``, ``nodelay`` (no actuation delay), ``nopredict`` (the controller is not told the delay:
  ``ScenarioConfig.controller_knows_delay=False``, no state prediction; the behaviour before), ``nofixture``
  (gyro bias from the in-loop standing window),
  ``noavg`` (one IMU sample per tick instead of the mean of the 1 kHz samples), ``settle=S``
  (``velocity_settle``), ``psettle=S`` (``pattern_settle``), ``kf.NAME=X`` (a ``BaseKalmanFilterConfig`` field,
  e.g. ``kf.accel_noise=0.5``);
* ``nogyronoise``, ``noaccelnoise``, ``nojvnoise`` (joint rates), ``noquant`` (encoder quantization): the parts
  of ``nonoise``;
* hybrids ``H_pos`` (``H_posz``, ``H_posxy``), ``H_vel``, ``H_ori`` (``H_quat``: orientation, ``H_rate``: base
  angular rate), ``H_joint`` (``H_jvel``: joint rates only): the controller gets simulator truth for that part of
  the state and the estimate for the rest;
* ``truth``, ``F=N`` (swing push of N newton), ``T=N`` (torso push of -N newton), ``onset=S``;
* ``board=S`` (the board layout's seed) and ``height=H`` (one board height [m]) for ``terrain`` and ``complex``.

Usage::

    PYTHONPATH=src python benchmarks/estimator_ablation.py swing-push proposed 0 ideal+nodelay --out /tmp/abl
    PYTHONPATH=src python benchmarks/estimator_ablation.py slip /tmp/abl/swing-push_proposed_s0_ideal+nodelay.npz
    PYTHONPATH=src python benchmarks/estimator_ablation.py plot OUT.png RUN.npz [RUN.npz ...]
    PYTHONPATH=src python benchmarks/estimator_ablation.py record walk20 proposed 0 /tmp/rec.pkl
    PYTHONPATH=src python benchmarks/estimator_ablation.py replay /tmp/rec.pkl default hold_contact=True
    PYTHONPATH=src python benchmarks/estimator_ablation.py rate torso-back proposed default H_ori --seeds 0-7
    PYTHONPATH=src python benchmarks/estimator_ablation.py rate torso-back proposed truth --onsets 2.989:3.019:0.002

``rate`` runs each variant over noise seeds (or push onsets) in one subprocess per run, one at a time, and
prints each run's JSON line and, per variant, the number of runs that walked (a marginal cell is a rate, not
one run).

Prints one JSON line per run and saves the per-tick log (``.npz``, including ``qpos``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

LOGGER = logging.getLogger("estimator_ablation")


def _capture_plant(holder: dict) -> None:
    """Patch ``MujocoSensors`` so that the plant the scenario builds is put in ``holder["plant"]``."""
    import momentum_wbc.sim.sensors as ss

    orig_init = ss.MujocoSensors.__init__

    def init(self, plant, config=None):
        orig_init(self, plant, config)
        holder["plant"] = plant

    ss.MujocoSensors.__init__ = init


def _config(kind: str, controller: str, seed: int, variant: str):
    from momentum_wbc.estimation import StateEstimatorConfig
    from momentum_wbc.sim.scenarios import scenario_defaults, with_push
    from momentum_wbc.sim.sensors import SensorNoiseConfig

    if kind == "torso-back":
        cfg = scenario_defaults("walk", controller=controller, duration=8.0)
        cfg = with_push(cfg, force=(-10.0, 0.0, 0.0), body="torso", start=3.0, duration=0.7)
    elif kind.startswith("walk"):
        cfg = scenario_defaults("walk", controller=controller, duration=float(kind[4:] or 10.0))
    else:
        cfg = scenario_defaults(kind, controller=controller)
    noise = SensorNoiseConfig(seed=seed)
    kw: dict = {"estimator": "kf"}
    est: dict = {}
    kf_kw: dict = {}
    hybrid: set[str] = set()
    for v in filter(None, variant.split("+")):
        name, _, val = v.partition("=")
        if name == "default":
            pass
        elif name == "truth":
            kw["estimator"] = "truth"
        elif name == "ideal":
            noise = SensorNoiseConfig.ideal(seed=seed)
        elif name == "nobias":
            noise = dataclasses.replace(noise, gyro_bias=(0, 0, 0), accel_bias=(0, 0, 0), gyro_bias_walk=0,
                                        accel_bias_walk=0)  # fmt: skip
        elif name == "nogyrobias":
            noise = dataclasses.replace(noise, gyro_bias=(0, 0, 0), gyro_bias_walk=0)
        elif name == "noaccelbias":
            noise = dataclasses.replace(noise, accel_bias=(0, 0, 0), accel_bias_walk=0)
        elif name == "nonoise":
            noise = dataclasses.replace(noise, gyro_noise=0, accel_noise=0, joint_position_noise=0,
                                        joint_velocity_noise=0, encoder_resolution=0)  # fmt: skip
        elif name == "nogyronoise":
            noise = dataclasses.replace(noise, gyro_noise=0)
        elif name == "noaccelnoise":
            noise = dataclasses.replace(noise, accel_noise=0)
        elif name == "nojvnoise":
            noise = dataclasses.replace(noise, joint_velocity_noise=0)
        elif name == "noquant":
            noise = dataclasses.replace(noise, encoder_resolution=0)
        elif name == "noswitch":
            noise = dataclasses.replace(noise, switch_delay=0.0, switch_bounce=0.0)
        elif name == "nobounce":
            noise = dataclasses.replace(noise, switch_bounce=0.0)
        elif name == "debounce":
            noise = dataclasses.replace(noise, switch_debounce=float(val))
        elif name == "bounce":
            noise = dataclasses.replace(noise, switch_bounce=float(val))
        elif name == "noswdelay":
            noise = dataclasses.replace(noise, switch_delay=0.0)
        elif name == "nodelay":
            kw["actuation_delay_ticks"] = 0
        elif name == "delay":
            kw["actuation_delay_ticks"] = 1
        elif name == "nopredict":  # the controller is not told the actuation delay (no state prediction)
            kw["controller_knows_delay"] = False
        elif name == "nofixture":
            kw["gyro_fixture_time"] = 0.0
        elif name == "noavg":
            from momentum_wbc.sim import sensors

            sensors.MujocoSensors.sample = lambda self: None  # read() then takes one sample per tick
        elif name == "settle":
            est["velocity_settle"] = float(val)
        elif name == "psettle":
            est["pattern_settle"] = float(val)
        elif name == "vminsw":
            est["velocity_min_switches"] = int(val)
        elif name.startswith("kf."):
            kf_kw[name[3:]] = float(val)
        elif name == "F":
            cfg = with_push(cfg, force=(float(val), 0.0, 0.0))
        elif name == "T":
            cfg = with_push(cfg, force=(-float(val), 0.0, 0.0))
        elif name == "onset":
            cfg = with_push(cfg, start=float(val))
        elif name == "board":  # the board layout's seed (terrain, complex)
            cfg = dataclasses.replace(cfg, seed=int(val))
        elif name == "height":  # one board height [m] (terrain, complex)
            cfg = dataclasses.replace(cfg, terrain=dataclasses.replace(cfg.terrain, heights=(float(val),)))
        elif name.startswith("H_"):
            hybrid.add(name[2:])
        else:
            raise SystemExit(f"unknown variant {v!r}")
    if kf_kw:
        from momentum_wbc.estimation import BaseKalmanFilterConfig

        est["kf"] = BaseKalmanFilterConfig(**kf_kw)
    ecfg = StateEstimatorConfig(**est) if (est or kf_kw) else None
    cfg = dataclasses.replace(cfg, sensor_noise=noise, estimator_config=ecfg, **kw)
    return cfg, hybrid


def _install_hybrid(parts: set[str]) -> None:
    """The controller gets simulator truth for ``parts`` of the state (patches the scenario's estimator)."""
    import momentum_wbc.sim.scenarios as sc

    holder: dict = {}
    _capture_plant(holder)
    base = sc.StateEstimator

    class Hybrid(base):
        def update(self, reading, stance=None):
            q, v = super().update(reading, stance)
            qt, vt = holder["plant"].state()
            if "pos" in parts:
                q[:3] = qt[:3]
            if "posz" in parts:
                q[2] = qt[2]
            if "posxy" in parts:
                q[:2] = qt[:2]
            if "vel" in parts:
                v[:3] = vt[:3]
            if "ori" in parts:
                q[3:7], v[3:6] = qt[3:7], vt[3:6]
            if "quat" in parts:
                q[3:7] = qt[3:7]
            if "rate" in parts:
                v[3:6] = vt[3:6]
            if "jvel" in parts:
                v[6:] = vt[6:]
            if "joint" in parts:
                q[7:], v[6:] = qt[7:], vt[6:]
            return q, v

    sc.StateEstimator = Hybrid


def run(args) -> None:
    from momentum_wbc.sim.scenarios import run_scenario

    cfg, hybrid = _config(args.kind, args.controller, args.seed, args.variant)
    if hybrid:
        _install_hybrid(hybrid)
    t0 = time.perf_counter()
    res = run_scenario(cfg)
    s = res.summary
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    name = f"{args.kind}_{args.controller}_s{args.seed}_{args.variant}"
    np.savez_compressed(out / f"{name}.npz", **res.log)
    row = {"run": name, "fell": s["fell"], "fall_time_s": s["fall_time_s"], "distance_m": round(s["distance_m"], 3),
           "wall_s": round(time.perf_counter() - t0, 1)}  # fmt: skip
    log = res.log
    if np.isfinite(log["est_rpy"]).any():
        w = log["t"] > 1.0
        row["vel_rms_mps"] = float(np.sqrt(np.nanmean(np.sum(log["base_vel_err"][w] ** 2, axis=1))))
        row["tilt_rms_mrad"] = float(1e3 * np.sqrt(np.nanmean((log["est_rpy"][w, :2] - log["base_rpy"][w, :2]) ** 2)))
    print(json.dumps(row))


def slip(args) -> None:
    """Horizontal speed of the pressed contact points of the stance foot against the time since it landed."""
    import mujoco

    from momentum_wbc import load_robot
    from momentum_wbc.sim.plant import MujocoPlant

    d = np.load(args.log)
    robot = load_robot("bruce")
    plant = MujocoPlant(robot)
    t = d["t"]
    ks = np.flatnonzero(t <= args.until)
    pts = []
    for k in ks:
        plant.data.qpos[:] = d["qpos"][k]
        mujoco.mj_kinematics(plant.model, plant.data)
        q, _ = plant.state()
        robot.update(q, np.zeros(robot.nv))
        pts.append(robot.point_pos.copy())
    vel = np.gradient(np.array(pts), t[ks], axis=0)
    sw, st = d["switches"][ks].astype(bool), d["stance"][ks].astype(int)
    bins: dict[int, list[float]] = {}
    for foot in (0, 1):
        idx = [2 * foot, 2 * foot + 1]
        age = -1.0
        for i in range(len(ks)):
            if sw[i, idx].any() and st[i] == foot:
                age = age + 0.002 if age >= 0 else 0.0
                p = [j for j in idx if sw[i, j]]
                bins.setdefault(int(age / 0.01), []).append(float(np.linalg.norm(vel[i, p, :2], axis=1).mean()))
            else:
                age = -1.0
    print("| time since touchdown | samples | median | p90 | max |\n|---|---|---|---|---|")
    for b in sorted(bins):
        a = np.array(bins[b])
        print(f"| {10 * b}-{10 * b + 10} ms | {a.size} | {100 * np.median(a):.1f} cm/s | "
              f"{100 * np.percentile(a, 90):.1f} cm/s | {100 * a.max():.1f} cm/s |")  # fmt: skip


def plot(args) -> None:
    """Pitch, tilt error, velocity error and lateral CoM of runs (truth runs: the motion only)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    for path in args.logs:
        d = np.load(path)
        name, t = Path(path).stem, d["t"]
        if np.isfinite(d["est_rpy"]).any():
            err = 1e3 * (d["est_rpy"] - d["base_rpy"])
            ax[0].plot(t, err[:, 0], lw=0.8, label=f"{name} roll")
            ax[0].plot(t, err[:, 1], lw=0.8, label=f"{name} pitch")
            ax[1].plot(t, d["base_vel_err"][:, 0], lw=0.8, label=f"{name} vx")
            ax[1].plot(t, d["base_vel_err"][:, 1], lw=0.8, label=f"{name} vy")
            ax[2].plot(t, 1e3 * d["est_pos_err"][:, 2], lw=0.8, label=f"{name} z")
        ax[3].plot(t, d["com"][:, 1], lw=0.8, label=f"{name} CoM y")
    for a, lab in zip(ax, ("tilt error [mrad]", "velocity error [m/s]", "height error [mm]", "CoM y [m]"),
                      strict=True):  # fmt: skip
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    ax[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)


def record(args) -> None:
    """Save readings, schedules and truth per tick of one run.

    Open loop (default): the controller on truth, the estimator observing. ``--closed-loop``: the controller on
    the estimate (the run of ``run`` with ``args.variant``), e.g. to replay a falling run's readings into other
    estimator configurations.
    """
    import pickle

    import momentum_wbc.sim.scenarios as sc
    from momentum_wbc.sim.scenarios import run_scenario

    cfg, _ = _config(args.kind, args.controller, args.seed, args.variant)
    rec: dict = {"readings": [], "stance": [], "q": [], "v": []}
    holder: dict = {}
    _capture_plant(holder)
    base = sc.StateEstimator

    class Recorder(base):
        def reset(self, q, *a, **kw):
            rec["reset"] = (np.array(q), kw.get("gyro_bias"))
            return super().reset(q, *a, **kw)

        def update(self, reading, stance=None):
            q, v = super().update(reading, stance)
            qt, vt = holder["plant"].state()
            rec["readings"].append(reading)
            rec["stance"].append(np.array(stance))
            rec["q"].append(qt)
            rec["v"].append(vt)
            return (q, v) if closed else (qt, vt)  # open loop: the controller gets truth

    closed = args.closed_loop

    sc.StateEstimator = Recorder
    res = run_scenario(cfg)
    rec["fell"] = res.summary["fell"]
    with open(args.out, "wb") as f:
        pickle.dump(rec, f)
    print(json.dumps({"recorded": args.out, "ticks": len(rec["q"]), "fell": rec["fell"]}))


def replay(args) -> None:
    """Replay a recording into estimators of several configurations (``key=value`` overrides, ``+``-joined)."""
    import pickle

    from momentum_wbc import load_robot
    from momentum_wbc.estimation import LegKinematics, StateEstimator, StateEstimatorConfig

    with open(args.recording, "rb") as f:
        rec = pickle.load(f)
    robot = load_robot("bruce")
    for spec in args.configs:
        kw = {}
        for item in filter(None, spec.split("+")):
            if item == "default":
                continue
            k, _, v = item.partition("=")
            kw[k] = (v == "True") if v in ("True", "False") else float(v)
        est = StateEstimator(LegKinematics(robot), StateEstimatorConfig(**kw), jit=False)
        q0, bg = rec["reset"]
        est.reset(q0, gyro_bias=bg)
        verr, perr = [], []
        for reading, stance, q, v in zip(rec["readings"], rec["stance"], rec["q"], rec["v"], strict=True):
            est.update(reading, stance)
            robot.update(q, v)
            verr.append(est.velocity_world - robot.R_base @ v[:3])
            perr.append(est.position - q[:3])
        k0, k1 = int(round(args.t0 / 0.002)), int(round(args.t1 / 0.002)) if args.t1 else None
        verr, perr = np.array(verr)[k0:k1], np.array(perr)[:k1]
        print(json.dumps({"config": spec, "vel_rms": round(float(np.sqrt(np.mean(np.sum(verr**2, axis=1)))), 4),
                          "vel_rms_xyz": np.round(np.sqrt(np.mean(verr**2, axis=0)), 4).tolist(),
                          "pos_err_end_mm": np.round(1e3 * perr[-1], 1).tolist()}))  # fmt: skip


def _range(spec: str, cast):
    """``"0-7"`` / ``"0,3,5"`` (seeds) or ``"A:B:STEP"`` (onsets, B included) as a list."""
    if ":" in spec:
        a, b, step = (float(x) for x in spec.split(":"))
        return [round(a + i * step, 6) for i in range(int(round((b - a) / step)) + 1)]
    out = []
    for part in spec.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi) + 1)) if hi else [cast(lo)]
    return out


def rate(args) -> None:
    """Each variant over seeds (``--seeds``) or push onsets (``--onsets``, noise seed = index): walk counts."""
    import subprocess

    for variant in args.variants:
        runs = []
        if args.onsets:
            for i, s in enumerate(_range(args.onsets, float)):
                runs.append((i if args.onset_seeds else 0, f"{variant}+onset={s:.3f}"))
        else:
            runs = [(seed, variant) for seed in _range(args.seeds, int)]
        walked = 0
        for seed, var in runs:
            cmd = [sys.executable, __file__, args.kind, args.controller, str(seed), var, "--out", args.out]
            line = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.strip().splitlines()[-1]
            print(line, flush=True)
            walked += not json.loads(line)["fell"]
        print(json.dumps({"variant": variant, "walked": walked, "runs": len(runs)}), flush=True)


def main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO)
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "slip":
        p = argparse.ArgumentParser()
        p.add_argument("cmd")
        p.add_argument("log")
        p.add_argument("--until", type=float, default=3.0, help="use ticks up to this time [s] (before the push)")
        slip(p.parse_args(argv))
    elif argv and argv[0] == "record":
        p = argparse.ArgumentParser()
        p.add_argument("cmd")
        p.add_argument("kind")
        p.add_argument("controller")
        p.add_argument("seed", type=int)
        p.add_argument("out")
        p.add_argument("--variant", default="default", help="variants as for a run ('+'-joined)")
        p.add_argument("--closed-loop", action="store_true", help="the controller on the estimate, not on truth")
        record(p.parse_args(argv))
    elif argv and argv[0] == "replay":
        p = argparse.ArgumentParser()
        p.add_argument("cmd")
        p.add_argument("recording")
        p.add_argument("configs", nargs="+", help="StateEstimatorConfig overrides, e.g. hold_contact=True")
        p.add_argument("--t0", type=float, default=1.0, help="RMS from this time [s]")
        p.add_argument("--t1", type=float, default=None, help="... to this time [s] (default: the end)")
        replay(p.parse_args(argv))
    elif argv and argv[0] == "rate":
        p = argparse.ArgumentParser()
        p.add_argument("cmd")
        p.add_argument("kind")
        p.add_argument("controller")
        p.add_argument("variants", nargs="+")
        p.add_argument("--seeds", default="0-7", help="noise seeds, e.g. 0-7 or 0,3,5")
        p.add_argument("--onsets", default=None, help="push onsets A:B:STEP [s] instead of seeds (seed 0)")
        p.add_argument("--onset-seeds", action="store_true", help="with --onsets: noise seed = the onset's index")
        p.add_argument("--out", default="runs/estimator-ablation")
        rate(p.parse_args(argv))
    elif argv and argv[0] == "plot":
        p = argparse.ArgumentParser()
        p.add_argument("cmd")
        p.add_argument("out")
        p.add_argument("logs", nargs="+")
        plot(p.parse_args(argv))
    else:
        p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
        p.add_argument("kind", help="swing-push, complex, terrain, torso-back, walkN (N seconds)")
        p.add_argument("controller")
        p.add_argument("seed", type=int, help="sensor-noise seed")
        p.add_argument("variant", nargs="?", default="default", help="variants joined by '+' (module docstring)")
        p.add_argument("--out", default="runs/estimator-ablation")
        run(p.parse_args(argv))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
