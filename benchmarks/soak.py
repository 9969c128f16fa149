"""Issue #12's soak: a long walk under a seeded random sequence of joystick commands and pushes.

A user's loop (``MujocoPlant`` and ``BipedController`` only, as the behaviour tests write it): walking starts at
0.5 s; every 4-8 s a new command is drawn inside ``|vx| <= 0.3 m/s``, ``|vy| <= 0.15 m/s``, ``|yaw rate| <= 0.5
rad/s`` (one in four is zero: stepping in place) and applied as a step (the controller's gait shapes it); every
5-10 s a push is drawn: on the torso, along the gait heading for 0.7 s or across it for 0.5 s (issue #12's item
2: 10 N sagittal, 8 N sideways), or on the swing foot in a random horizontal direction for 0.2 s from the next
lift-off, released at its touchdown (item 3: 10 N). The push magnitude is drawn uniformly up to ``--scale`` times
the issue's. The torso push's direction is fixed at its onset, turned by the gait heading then. ``--frame world``
draws the torso pushes along the world's x (0.7 s) and y (0.5 s) instead, as this script did before the eleventh
session: on a turned robot those are diagonal and outside item 2's ranges (seed 0's 6.5 N along x at a heading
of 5.55 rad is 4.8 N forward and 4.4 N to the left for 0.7 s; a 9 N world-x push at a heading of 1.2 rad is 8.4 N
sideways for 0.7 s), so that soak is harder than the issue's.
``--estimator kf`` runs the controller on its sensors as ``run_scenario(estimator="kf")`` does: the simulated IMU,
encoders and bouncing switches of :mod:`momentum_wbc.sim.sensors` (noise seeded by ``--noise-seed``, else the
soak seed), the IMU + leg-kinematics estimator of :mod:`momentum_wbc.estimation`, a one-tick torque delay that the
controller is told of (``actuation_delay_ticks=1``; ``--delay N`` sets it, on truth too); the fall check reads
simulator truth.
Reported per seed: the fall time (CoM less than 0.22 m above the lowest contact point, as the scenarios), the QP
failures, the largest ``|tau| / tau_max`` and whether every torque was finite, and the events up to the fall.

Usage: ``PYTHONPATH=src python benchmarks/soak.py [--duration 120] [--seeds 0,1,2] [--mode proposed]
[--scale 1.0] [--frame heading|world] [--estimator truth|kf] [--delay N] [--noise-seed N]
[--overrides "field=value;..."]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
from collections import deque

import numpy as np
from walk_terrain_seeds import make_config

import momentum_wbc
from momentum_wbc import BipedController
from momentum_wbc.estimation import LegKinematics, StateEstimator, StateEstimatorConfig, stance_schedule
from momentum_wbc.sim.plant import MujocoPlant
from momentum_wbc.sim.scenarios import ScenarioConfig
from momentum_wbc.sim.sensors import MujocoSensors, SensorNoiseConfig
from momentum_wbc.tuning import controller_config_for

LOGGER = logging.getLogger("soak")
COMMAND_RANGE = (0.3, 0.15, 0.5)
TORSO_SAGITTAL_N, TORSO_LATERAL_N, SWING_N = 10.0, 8.0, 10.0


def soak(
    seed: int,
    duration: float,
    mode: str,
    scale: float,
    config=None,
    frame: str = "heading",
    estimator: str = "truth",
    noise_seed: int | None = None,
    delay: int | None = None,
) -> dict:
    """One soak run; returns its summary (``fell``, ``fall_time_s``, ``qp_failures``, ``tau_ratio``, ``events``).

    ``frame``: ``"heading"`` (the torso pushes along and across the gait heading at their onset) or ``"world"``.
    ``estimator``: ``"truth"`` (the controller reads simulator truth) or ``"kf"`` (its sensors, see the module
    docstring; ``noise_seed`` seeds the sensor noise, None: ``seed``).
    ``delay``: control ticks from reading the state to the torque acting (the controller is told); None: 1 on
    ``kf``, 0 on truth.
    """
    if frame not in ("heading", "world"):
        raise ValueError(f"frame={frame!r} but must be 'heading' or 'world'")
    if estimator not in ("truth", "kf"):
        raise ValueError(f"estimator={estimator!r} but must be 'truth' or 'kf'")
    rng = np.random.default_rng(seed)
    robot = momentum_wbc.load_robot("bruce")
    truth = robot  # what the fall check reads
    if delay is None:  # as run_scenario: one tick from sensing to torque on kf, none on truth
        delay = 1 if estimator == "kf" else 0
    if delay < 0:
        raise ValueError(f"delay={delay} but must be >= 0")
    if delay:  # the controller is told the loop's delay (ScenarioConfig.controller_knows_delay)
        config = config if config is not None else controller_config_for(robot)
        config = dataclasses.replace(config, actuation_delay_ticks=delay)
    if estimator == "kf" or delay:  # the controller's model holds the estimate, or its prediction over the delay
        truth = momentum_wbc.load_robot("bruce")
    ctl = BipedController(robot, mode=mode, config=config)
    plant = MujocoPlant(robot)
    q0 = robot.stand_configuration()
    plant.reset(q0)
    dt = ctl.config.dt
    n_sub = int(round(dt / plant.model.opt.timestep))
    sensors = est = None
    if estimator == "kf":
        sensors = MujocoSensors(plant, SensorNoiseConfig(seed=seed if noise_seed is None else noise_seed))
        est = StateEstimator(LegKinematics(robot), StateEstimatorConfig(dt=dt))
        for _ in range(int(round(ScenarioConfig.gyro_fixture_time * sensors.config.imu_rate))):  # the gyro bias
            sensors.sample()  # on a fixture, as run_scenario
        est.reset(q0, gyro_bias=sensors.read().imu.gyro)
    tau_queue: deque = deque()
    cmd = (0.0, 0.0, 0.0)
    t_cmd = 0.5
    t_push = 0.5 + rng.uniform(5.0, 10.0)
    push = None  # (body kind, force, start, end, swing foot index) of the push in progress
    events, tau_ratio, finite, fall = [], 0.0, True, None
    lim = ctl.limiter.tau_max
    for _ in range(int(duration / dt)):
        t = plant.time
        if t >= 0.5:
            ctl.start_walking(t)
        if t >= t_cmd:
            if rng.uniform() < 0.25:
                cmd = (0.0, 0.0, 0.0)
            else:
                cmd = tuple(float(rng.uniform(-r, r)) for r in COMMAND_RANGE)
            events.append(f"{t:6.2f} s command ({cmd[0]:+.2f}, {cmd[1]:+.2f}, {cmd[2]:+.2f})")
            t_cmd = t + rng.uniform(4.0, 8.0)
        if push is None and t >= t_push:
            kind = rng.choice(["torso_sagittal", "torso_lateral", "swing"])
            sign = rng.choice([-1.0, 1.0])
            if kind == "torso_sagittal":
                f = sign * rng.uniform(0.0, scale * TORSO_SAGITTAL_N)
                push = ("torso", np.array([f, 0.0, 0.0]), t, t + 0.7, None)
            elif kind == "torso_lateral":
                f = sign * rng.uniform(0.0, scale * TORSO_LATERAL_N)
                push = ("torso", np.array([0.0, f, 0.0]), t, t + 0.5, None)
            else:
                th = rng.uniform(0.0, 2.0 * math.pi)
                f = rng.uniform(0.0, scale * SWING_N)
                push = ("swing", np.array([f * math.cos(th), f * math.sin(th), 0.0]), None, None, None)
            h = float(ctl.gait.heading)
            if frame == "heading" and push[0] == "torso":  # turn the heading-frame force into the world
                fx, fy = push[1][0], push[1][1]
                force = np.array([math.cos(h) * fx - math.sin(h) * fy, math.sin(h) * fx + math.cos(h) * fy, 0.0])
                push = (push[0], force, *push[2:])
            events.append(f"{t:6.2f} s push {push[0]} {np.round(push[1], 1).tolist()} N (heading {h:+.2f} rad)")
            t_push = t + rng.uniform(5.0, 10.0)
        if push is not None:
            body, force, start, end, foot = push
            g = ctl.gait
            if body == "swing" and start is None and g.walking and g.swing_side is not None:
                # from this lift-off for 0.2 s, released at the touchdown if that comes first
                start, end, foot = t, t + 0.2, (0 if g.swing_side == "right" else 1)
                push = (body, force, start, end, foot)
            released = body == "swing" and start is not None and g.swing_side is None
            if start is not None and start <= t < end and not released:
                plant.set_push(plant.base_body_id if body == "torso" else plant.foot_body_ids[foot], force)
            elif start is not None:
                push = None
                plant.clear_push()
        q, v = plant.state()
        if truth is not robot:
            truth.update(q, v)
        if est is not None:
            reading = sensors.read()  # mean IMU sample of the last tick, encoders and switches now
            q_ctl, v_ctl = est.update(reading, stance_schedule(ctl.gait.walking, ctl.gait.stance_side))
            tau, _, _, _ = ctl.step(t, q_ctl, v_ctl, reading.switches, cmd)
        else:
            tau, _, _, _ = ctl.step(t, q, v, plant.contacts(), cmd)
        finite = finite and bool(np.all(np.isfinite(tau)))
        tau_ratio = max(tau_ratio, float(np.max(np.abs(tau) / lim)))
        if truth.com[2] - float(truth.point_pos[:, 2].min()) < 0.22:
            fall = t
            break
        tau_queue.append(tau)
        tau_applied = tau_queue.popleft() if len(tau_queue) > delay else tau_queue[0]
        if sensors is None:
            plant.step(tau_applied, n_sub)
        else:
            for _ in range(n_sub):
                plant.step(tau_applied, 1)
                sensors.sample()  # the IMU at 1 kHz
    return {
        "seed": seed,
        "fell": fall is not None,
        "fall_time_s": fall,
        "qp_failures": ctl.qp_failures,
        "tau_ratio": tau_ratio,
        "finite": finite,
        "events": events,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--mode", default="proposed")
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--frame", default="heading", choices=("heading", "world"), help="the torso pushes' frame")
    ap.add_argument("--estimator", default="truth", choices=("truth", "kf"), help="the controller's state")
    ap.add_argument("--delay", type=int, default=None, help="ticks of actuation delay (default: 1 on kf, 0 on truth)")
    ap.add_argument("--noise-seed", type=int, default=None, help="the sensor noise's seed (kf; default: the seed)")
    ap.add_argument("--overrides", default="", help='ControllerConfig overrides, "field=value;sub.field=value"')
    args = ap.parse_args()
    config = make_config(args.overrides) if args.overrides else None
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    for seed in (int(s) for s in args.seeds.split(",")):
        r = soak(
            seed, args.duration, args.mode, args.scale, config, args.frame, args.estimator, args.noise_seed, args.delay
        )
        LOGGER.info("seed %d %s (%s frame, %s): %s, QP failures %d, max |tau|/limit %.2f, finite %s", seed, args.mode,
                    args.frame, args.estimator,
                    f"fell at {r['fall_time_s']:.2f} s" if r["fell"] else f"walked {args.duration:g} s",
                    r["qp_failures"], r["tau_ratio"], r["finite"])  # fmt: skip
        for e in r["events"]:
            LOGGER.info("    %s", e)


if __name__ == "__main__":
    main()
