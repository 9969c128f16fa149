"""Walking robustness cases of issue #12: run one case, log the planner and the legs, save logs and a plot.

Usage::

    PYTHONPATH=src python benchmarks/walk_cases.py CASE [--controller proposed] [--duration 10]
        [--onset 3.0] [--out /tmp/walk] [--plot]

Cases: ``inplace``, ``step02``, ``step03``, ``ramp04``, ``turn``, ``torso_fwd``, ``torso_back``,
``torso_left``, ``torso_right``, ``torso_fl``, ``torso_br`` (6.5 N at 45 deg while walking), ``place_fwd``,
``place_back``, ``place_left``, ``place_right``, ``place_fl``, ``place_fr`` (the torso pushes while stepping in
place; docs/walking_diagnosis.md, section 21), ``side_push_right``, ``side_push_left`` (8 N for 0.5 s while
walking 0.12 m/s to the left; section 22), ``back_push_fwd``, ``back_turn_push_fwd`` (8 N forward for 0.7 s while
walking 0.2 m/s backward, straight or turning at 0.3 rad/s; the push along the world's x; section 25), ``swing_fwd``,
``swing_back`` (and the command cases of ``CASES``); ``--force`` overrides the push magnitude.
Each run writes ``CASE_CONTROLLER_ONSET.npz`` (the scenario log plus the planner's foothold, T, DCM, the
velocity correction, the torque saturation) and prints one summary line.
"""

from __future__ import annotations

import argparse
import json
import logging
import pathlib

import numpy as np

from momentum_wbc.sim import scenarios as sc

LOGGER = logging.getLogger("walk_cases")

CASES = {
    # name: (command, ramp, push body, push force direction (unit), default magnitude, push duration)
    "inplace": ((0.0, 0.0, 0.0), 1e-3, None, None, 0.0, 0.0),
    "step02": ((0.2, 0.0, 0.0), 1e-3, None, None, 0.0, 0.0),
    "step03": ((0.3, 0.0, 0.0), 1e-3, None, None, 0.0, 0.0),
    "back02": ((-0.2, 0.0, 0.0), 1e-3, None, None, 0.0, 0.0),
    "ramp04": ((0.4, 0.0, 0.0), 1.0, None, None, 0.0, 0.0),
    "side015": ((0.0, 0.15, 0.0), 1e-3, None, None, 0.0, 0.0),
    "turn": ((0.0, 0.0, 0.5), 1e-3, None, None, 0.0, 0.0),
    "arc": ((0.2, 0.0, 0.3), 1e-3, None, None, 0.0, 0.0),
    "turn_right": ((0.0, 0.0, -0.5), 1e-3, None, None, 0.0, 0.0),
    "turn025": ((0.0, 0.0, 0.25), 1e-3, None, None, 0.0, 0.0),
    "torso_fwd": ((0.2, 0.0, 0.0), 1.0, "torso", (1.0, 0.0, 0.0), 10.0, 0.7),
    "torso_back": ((0.2, 0.0, 0.0), 1.0, "torso", (-1.0, 0.0, 0.0), 10.0, 0.7),
    "torso_left": ((0.2, 0.0, 0.0), 1.0, "torso", (0.0, 1.0, 0.0), 8.0, 0.5),
    "torso_right": ((0.2, 0.0, 0.0), 1.0, "torso", (0.0, -1.0, 0.0), 8.0, 0.5),
    "place_fwd": ((0.0, 0.0, 0.0), 1e-3, "torso", (1.0, 0.0, 0.0), 10.0, 0.7),
    "place_back": ((0.0, 0.0, 0.0), 1e-3, "torso", (-1.0, 0.0, 0.0), 10.0, 0.7),
    "place_left": ((0.0, 0.0, 0.0), 1e-3, "torso", (0.0, 1.0, 0.0), 8.0, 0.5),
    "place_right": ((0.0, 0.0, 0.0), 1e-3, "torso", (0.0, -1.0, 0.0), 8.0, 0.5),
    "place_fl": ((0.0, 0.0, 0.0), 1e-3, "torso", (0.7071, 0.7071, 0.0), 6.5, 0.7),
    "place_fr": ((0.0, 0.0, 0.0), 1e-3, "torso", (0.7071, -0.7071, 0.0), 6.5, 0.7),
    "torso_fl": ((0.2, 0.0, 0.0), 1.0, "torso", (0.7071, 0.7071, 0.0), 6.5, 0.7),
    "torso_br": ((0.2, 0.0, 0.0), 1.0, "torso", (-0.7071, -0.7071, 0.0), 6.5, 0.7),
    # walking sideways to the left (the soak's lateral falls: a push to the right against a leftward command)
    "side_push_right": ((0.0, 0.12, 0.0), 1e-3, "torso", (0.0, -1.0, 0.0), 8.0, 0.5),
    "side_push_left": ((0.0, 0.12, 0.0), 1e-3, "torso", (0.0, 1.0, 0.0), 8.0, 0.5),
    # walking backward, pushed forward (23 of the soak's 25 falls over 150 seeds followed a forward torso push;
    # walking backward 12 of 45 such pushes of 7 N or more were fatal: docs/walking_diagnosis.md, section 25)
    "back_push_fwd": ((-0.2, 0.0, 0.0), 1.0, "torso", (1.0, 0.0, 0.0), 8.0, 0.7),
    "back_turn_push_fwd": ((-0.2, 0.0, 0.3), 1.0, "torso", (1.0, 0.0, 0.0), 8.0, 0.7),
    "swing_fwd": ((0.2, 0.0, 0.0), 1.0, "swing_foot", (1.0, 0.0, 0.0), 8.0, 0.2),
    "swing_back": ((0.2, 0.0, 0.0), 1.0, "swing_foot", (-1.0, 0.0, 0.0), 5.0, 0.2),
}


class _Recorder:
    """Per-tick planner/leg records appended by a wrapped ``BipedController.step``."""

    rows: list = []


def _install_recorder():
    base = sc.BipedController

    class Recording(base):
        def step(self, t, q, v, contacts, command=(0.0, 0.0, 0.0)):
            out = super().step(t, q, v, contacts, command)
            tau = out[0]
            plan = out[3]["plan"]
            lim = self.limiter.tau_max
            g = self.gait
            row = [
                t,
                *(plan.footholds[0] if plan is not None else (np.nan, np.nan)),
                plan.T if plan is not None else np.nan,
                *(plan.dcm_end if plan is not None else (np.nan, np.nan)),
                float(plan.found) if plan is not None else np.nan,
                *self.velocity_correction,
                float(np.max(np.abs(tau) / lim)),
                *g.stance_anchor[:2],
                g.heading,
                *command,
                *(self.drift.u if hasattr(self, "drift") else (np.nan, np.nan)),
                *(self.path if getattr(self, "path", None) is not None else (np.nan, np.nan)),
                *(g.command if hasattr(g, "command") else command)[:2],
                *getattr(self, "force_shift", (np.nan, np.nan)),
                *getattr(self, "cop_shift", (np.nan, np.nan)),
            ]
            _Recorder.rows.append(row)
            return out

    sc.BipedController = Recording


REC_COLS = ["t", "plan_px", "plan_py", "plan_T", "dcm_end_x", "dcm_end_y", "plan_found", "vcorr_x",
            "vcorr_y",
            "tau_sat", "anchor_x", "anchor_y", "heading", "cmd_vx", "cmd_vy", "cmd_wz", "drift_x",
            "drift_y", "path_x", "path_y", "gcmd_vx", "gcmd_vy", "ff_x", "ff_y", "cop_x", "cop_y"]  # fmt: skip


def loop_config(loop: str, seed: int = 0) -> dict:
    """``ScenarioConfig`` fields of a sensing loop: ``+``-joined items of ``truth`` (default), ``kf``, ``delay``
    (one tick of actuation delay, told to the controller), ``nodelay``, ``ideal`` (noise-free sensors for ``kf``),
    ``noise=N`` (the sensor noise's seed; default ``seed``, the scenario's), and one part of the sensors made ideal:
    ``nogyro``, ``noaccel`` (white noise), ``nobias`` (the IMU's biases and their walks), ``nojv``, ``nojp`` (joint
    rate and angle noise), ``noquant`` (encoder resolution), ``noswitch`` (ideal switches); ``bounce=S``,
    ``debounce=S``, ``swdelay=S`` set the switches' bounce, debounce and delay [s]."""
    from momentum_wbc.sim.sensors import SensorNoiseConfig

    parts = {
        "nogyro": {"gyro_noise": 0.0},
        "noaccel": {"accel_noise": 0.0},
        "nobias": {"gyro_bias": (0.0, 0.0, 0.0), "accel_bias": (0.0, 0.0, 0.0), "gyro_bias_walk": 0.0,
                   "accel_bias_walk": 0.0},
        "nojv": {"joint_velocity_noise": 0.0},
        "nojp": {"joint_position_noise": 0.0},
        "noquant": {"encoder_resolution": 0.0},
        "noswitch": {"switch_delay": 0.0, "switch_bounce": 0.0, "switch_debounce": 0.0},
    }  # fmt: skip
    kw: dict = {}
    noise_seed, ideal, ideal_parts = None, False, {}
    for item in filter(None, loop.split("+")):
        name, _, val = item.partition("=")
        if name in ("truth", "kf"):
            kw["estimator"] = name
        elif name == "delay":
            kw["actuation_delay_ticks"] = int(val or 1)
        elif name == "nodelay":
            kw["actuation_delay_ticks"] = 0
        elif name == "ideal":
            ideal = True
        elif name == "noise":
            noise_seed = int(val)
        elif name in parts:
            ideal_parts.update(parts[name])
        elif name in ("bounce", "debounce", "swdelay"):
            ideal_parts[{"bounce": "switch_bounce", "debounce": "switch_debounce", "swdelay": "switch_delay"}[name]] = (
                float(val))  # fmt: skip
        else:
            raise ValueError(f"unknown loop item {item!r} in loop={loop!r}")
    if ideal or ideal_parts or noise_seed is not None:
        make = SensorNoiseConfig.ideal if ideal else SensorNoiseConfig
        kw["sensor_noise"] = make(seed=seed if noise_seed is None else noise_seed, **ideal_parts)
    return kw


def run_case(case, controller, duration, onset, force=None, out=None, seed=0, controller_config=None, loop=""):
    """Run ``case`` and return ``(summary, log)``; with ``out`` save the npz there; ``loop``: :func:`loop_config`."""
    cmd, ramp, body, direction, mag, pdur = CASES[case]
    mag = mag if force is None else force
    push = None
    if body is not None:
        push = sc.PushConfig(force=tuple(mag * d for d in direction), body=body, start=onset, duration=pdur)
    cfg = sc.ScenarioConfig(scenario="walk", controller=controller, duration=duration, command=cmd,
                            command_ramp=ramp, push=push, seed=seed, controller_config=controller_config,
                            **loop_config(loop, seed))  # fmt: skip
    _Recorder.rows = []
    res = sc.run_scenario(cfg)
    rec = np.array(_Recorder.rows)
    log = dict(res.log)
    for i, name in enumerate(REC_COLS):
        log["rec_" + name] = rec[:, i]
    if out is not None:
        tag = "" if force is None else f"_{force:g}N"
        path = pathlib.Path(out) / f"{case}{tag}_{controller}_{onset:.3f}.npz"
        np.savez_compressed(path, **log, summary=json.dumps(res.summary))
    return res.summary, log


_install_recorder()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", choices=sorted(CASES))
    ap.add_argument("--controller", default="proposed")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--onset", type=float, default=3.0)
    ap.add_argument("--force", type=float, default=None)
    ap.add_argument("--out", default="/tmp/walk")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    pathlib.Path(args.out).mkdir(parents=True, exist_ok=True)
    s, log = run_case(args.case, args.controller, args.duration, args.onset, args.force, args.out)
    com = log["com"]
    LOGGER.info(
        "%s %s onset=%.3f fell=%s t_fall=%s dist=%.3f dx=%.3f dy=%.3f qp_fail=%d vmean=%.3f",
        args.case, args.controller, args.onset, s["fell"], s["fall_time_s"], s["distance_m"],
        com[-1, 0] - com[0, 0], com[-1, 1] - com[0, 1], s["qp_failures"], s["mean_speed_mps"],
    )  # fmt: skip


if __name__ == "__main__":
    main()
