"""Closed-loop scenarios of the paper (section 4) on the MuJoCo plant.

* ``walk``: flat ground at the commanded velocity;
* ``swing-push`` (sec. 4.1.1): 5 N forward on the right swing foot for 0.2 s at about 3 s;
* ``terrain`` (sec. 4.1.2): irregular 1 cm boards;
* ``complex`` (sec. 4.2.2): 5 mm and 10 mm boards plus 10 N on the torso for 0.7 s;
* ``observer-order`` (sec. 4.1, Fig. 3): see :mod:`momentum_wbc.sim.order`.

Physics at 1 kHz, control at 500 Hz (two physics steps per tick). The controller's base state is simulator
truth (``estimator="truth"``) or the IMU + leg-kinematics estimate from noisy simulated sensors
(``estimator="kf"``, :mod:`momentum_wbc.estimation`); logs and metrics are from simulator truth either way.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from .. import load_robot
from ..controller import BipedController, ControllerConfig
from ..estimation import LegKinematics, StateEstimator, StateEstimatorConfig, stance_schedule
from ..exceptions import InputError
from ..model.base import FEET
from ..tuning import controller_config_for, robot_scale
from .plant import MujocoPlant
from .sensors import MujocoSensors, SensorNoiseConfig
from .terrain import TerrainConfig, make_boards

LOGGER = logging.getLogger(__name__)

SCENARIOS = ("walk", "swing-push", "terrain", "complex", "observer-order")
ESTIMATORS = ("truth", "kf")
PUSH_BODIES = ("swing_foot", "torso")

#: a run has fallen when the CoM is less than this above the lowest contact point [m] (walking: 0.365); for
#: another robot this height is scaled by its length scale (momentum_wbc.tuning.robot_scale)
FALL_MIN_HEIGHT = 0.22
#: ... or the base is tilted more than this from upright [rad]
FALL_MAX_TILT = 1.0


def has_fallen(com_height_above_feet: float, tilt: float) -> bool:
    """The fall criterion of every scenario.

    True when the CoM is less than :data:`FALL_MIN_HEIGHT` above the lowest contact point, or the base tilts
    more than :data:`FALL_MAX_TILT` [rad] from upright.
    """
    return bool(com_height_above_feet < FALL_MIN_HEIGHT or tilt > FALL_MAX_TILT)


@dataclass
class PushConfig:
    """An external push.

    Attributes:
        force: world-frame force [N].
        body: ``"swing_foot"`` (the right foot, starting at its first swing after ``start``) or ``"torso"``.
        start: earliest onset [s].
        duration: push duration [s].
        phase_delay: for ``swing_foot``: delay after the swing starts [s].
        release_on_touchdown: a swing-foot push ends when the foot touches down (as the paper's tether).
        scale_with_weight: ``force`` is given for BRUCE (the paper's robot, 4.45 kg) and is multiplied by the
            robot's weight ratio (:attr:`momentum_wbc.tuning.RobotScale.weight_ratio`: 1 for BRUCE, 7.49 for
            G1, 20.3 for Talos), so that the paper's 5 N is the same 11.5 % of the body weight on every robot.
            False: newtons as given.
    """

    force: tuple[float, float, float] = (5.0, 0.0, 0.0)
    body: str = "swing_foot"
    start: float = 3.0
    duration: float = 0.2
    phase_delay: float = 0.0
    release_on_touchdown: bool = True
    scale_with_weight: bool = True


@dataclass
class ScenarioConfig:
    """One closed-loop run.

    Attributes:
        scenario: one of :data:`SCENARIOS`.
        controller: ``"standard"``, ``"com"`` or ``"proposed"``.
        robot: robot name (``"bruce"``, or ``"g1"`` and ``"talos"`` whose scenes are built from their URDFs).
        duration: simulated time [s].
        seed: terrain seed.
        command: ``(vx, vy, yaw_rate)`` [m/s, m/s, rad/s] (paper experiments: 0.2 m/s).
        walk_start: time the robot starts stepping [s]; the command ramps in over ``command_ramp``.
        command_ramp: ramp time of the command [s] (0: a step, which the controller must shape itself).
        walk_stop: time at which :meth:`~momentum_wbc.BipedController.stop_walking` is called [s] (None: never).
        push: external push, or None.
        terrain: board terrain, or None.
        controller_config: controller configuration (None: the robot's,
            :func:`momentum_wbc.tuning.controller_config_for`).
        physics_dt: physics step [s].
        estimator: the controller's base state: ``"truth"`` (simulator) or ``"kf"`` (the estimator on the
            simulated sensors; the logs and the summary stay on simulator truth).
        sensor_noise: noise and bias of the simulated sensors for ``"kf"`` (None: the defaults, seeded by ``seed``).
        estimator_config: estimator configuration for ``"kf"`` (None: defaults at the control period).
        actuation_delay_ticks: control ticks from sensing to torque: the torque computed from the readings of
            tick ``k`` is applied over tick ``k + delay`` (the previous torque held meanwhile). None: 1 with
            ``"kf"`` (the sensor model of docs/estimation.md: read, estimate, solve, send in one tick), 0 on truth.
        controller_knows_delay: the controller is told the loop's delay (``ControllerConfig.actuation_delay_ticks``
            set to it, which predicts the state the torque acts on), as whoever builds a loop would configure the
            controller for it. False: the controller's own setting (the behaviour before; issue #14's baseline).
        gyro_fixture_time: for ``"kf"``: the gyro bias is calibrated before the run from this long of 1 kHz IMU
            samples of the robot held still in its start pose (in a fixture, motors off, as on hardware), and
            given to :meth:`StateEstimator.reset`; the standing window then only locks the tilt and calibrates
            the accelerometer [s]. 0: no fixture (the gyro bias from the standing window, in the loop).
    """

    scenario: str = "walk"
    controller: str = "proposed"
    robot: str = "bruce"
    duration: float = 10.0
    seed: int = 0
    command: tuple[float, float, float] = (0.2, 0.0, 0.0)
    walk_start: float = 0.5
    command_ramp: float = 1.0
    walk_stop: float | None = None
    push: PushConfig | None = None
    terrain: TerrainConfig | None = None
    controller_config: ControllerConfig | None = None
    physics_dt: float = 0.001
    estimator: str = "truth"
    sensor_noise: SensorNoiseConfig | None = None
    estimator_config: StateEstimatorConfig | None = None
    actuation_delay_ticks: int | None = None
    controller_knows_delay: bool = True
    gyro_fixture_time: float = 1.0


def scenario_defaults(name: str, **overrides) -> ScenarioConfig:
    """The paper's settings for a scenario, with keyword overrides of :class:`ScenarioConfig` fields."""
    if name not in SCENARIOS:
        raise InputError(f"scenario={name!r} but must be one of {SCENARIOS}")
    cfg = ScenarioConfig(scenario=name)
    if name == "swing-push":
        cfg.push = PushConfig(force=(5.0, 0.0, 0.0), body="swing_foot", start=3.0, duration=0.2)
        cfg.duration = 8.0
    elif name == "terrain":
        cfg.terrain = TerrainConfig(heights=(0.01,))
        cfg.duration = 20.0
    elif name == "complex":
        cfg.terrain = TerrainConfig(heights=(0.005, 0.01))
        cfg.push = PushConfig(force=(-10.0, 0.0, 0.0), body="torso", start=3.2, duration=0.7)
        cfg.duration = 12.0
    for key, val in overrides.items():
        if not hasattr(cfg, key):
            raise InputError(f"unknown scenario option {key!r}")
        setattr(cfg, key, val)
    return cfg


def scenario_boards(config: ScenarioConfig, robot=None):
    """The boards of a run (None without terrain).

    Magnified by the robot's length scale when :attr:`TerrainConfig.scale_with_robot` is set.

    Args:
        config: the run.
        robot: the loaded robot of ``config.robot`` (None: loaded here, only when the scale is needed).
    """
    if config.terrain is None:
        return None
    return terrain_boards(config.terrain, config.seed, robot if robot is not None else config.robot)


def terrain_boards(terrain: TerrainConfig, seed: int, robot):
    """The boards of ``terrain`` and ``seed`` on ``robot`` (a loaded robot, or its name: loaded only if needed).

    Magnified by the robot's length scale when :attr:`TerrainConfig.scale_with_robot` is set.
    """
    scale = 1.0
    if terrain.scale_with_robot:
        scale = robot_scale(load_robot(robot) if isinstance(robot, str) else robot).lam
    return make_boards(terrain, seed, length_scale=scale)


@dataclass
class RunResult:
    """Logs (one row per control tick) and the summary of a run."""

    config: ScenarioConfig
    log: dict[str, np.ndarray] = field(default_factory=dict)
    summary: dict = field(default_factory=dict)


def _tilt(R: np.ndarray) -> float:
    return math.acos(max(-1.0, min(1.0, float(R[2, 2]))))


def run_scenario(config: ScenarioConfig, progress=None) -> RunResult:
    """Run one scenario closed loop and return its logs and summary (SI units).

    Args:
        config: the run.
        progress: optional callable ``progress(fraction)`` called about 50 times.

    Returns:
        The :class:`RunResult`; a fall is a result (``summary["fell"]``), not an exception.
    """
    if config.controller not in ("standard", "com", "proposed"):
        raise InputError(f"controller={config.controller!r} but must be standard, com or proposed")
    if config.push is not None and config.push.body not in PUSH_BODIES:
        raise InputError(f"push.body={config.push.body!r} but must be one of {PUSH_BODIES}")
    if not (config.duration > 0 and math.isfinite(config.duration)):
        raise InputError(f"duration={config.duration} must be finite and > 0")
    if config.estimator not in ESTIMATORS:
        raise InputError(f"estimator={config.estimator!r} but must be one of {ESTIMATORS}")
    robot = load_robot(config.robot)
    boards = scenario_boards(config, robot)
    plant = MujocoPlant(robot, boards=boards, timestep=config.physics_dt)
    ccfg = config.controller_config or controller_config_for(robot)
    delay = config.actuation_delay_ticks
    if delay is None:
        delay = 1 if config.estimator == "kf" else 0
    if int(delay) < 0:
        raise InputError(f"actuation_delay_ticks={delay} but must be >= 0")
    delay = int(delay)
    if config.controller_knows_delay and ccfg.actuation_delay_ticks != delay:
        ccfg = dataclasses.replace(ccfg, actuation_delay_ticks=delay)
    scale = robot_scale(robot)
    fall_scale = scale.lam  # the fall height is BRUCE's, scaled with the robot (tuning.py)
    ctl = BipedController(robot, mode=config.controller, config=ccfg)
    q0 = robot.stand_configuration()
    plant.reset(q0)
    estimator = sensors = None
    truth = robot  # the model the logs and metrics read: simulator truth
    if config.estimator == "kf":
        sensors = MujocoSensors(plant, config.sensor_noise or SensorNoiseConfig(seed=config.seed))
        estimator = StateEstimator(LegKinematics(robot), config.estimator_config or StateEstimatorConfig(dt=ccfg.dt))
        gyro_bias = None
        if config.gyro_fixture_time > 0:  # still robot before the controller starts: the plant is not stepped
            for _ in range(max(1, int(round(config.gyro_fixture_time * sensors.config.imu_rate)))):
                sensors.sample()
            gyro_bias = sensors.read().imu.gyro
        estimator.reset(q0, gyro_bias=gyro_bias)
        truth = load_robot(config.robot)
    n_sub = max(1, int(round(ccfg.dt / config.physics_dt)))
    tau_queue: deque = deque()  # torques computed, not yet applied (the first one is applied at once)
    n_ticks = int(round(config.duration / ccfg.dt))
    push = config.push
    push_active = False
    push_done = push is None
    push_t0 = None
    push_body = -1
    torso_id = plant.base_body_id
    center = np.mean([cp.offset for cp in robot.config.contact_points if cp.foot == "right"], axis=0)
    push_force = None
    if push is not None:
        push_force = np.asarray(push.force, dtype=float) * (scale.weight_ratio if push.scale_with_weight else 1.0)

    cols = {
        "t": (),
        "phase": (),
        "stance": (),
        "com": (3,),
        "com_ref": (3,),
        "vcom": (3,),
        "dcm": (2,),
        "foot_r": (3,),
        "foot_l": (3,),
        "swing_ref": (3,),
        "swing_err": (),
        "push_force": (3,),
        "push_on": (),
        "f_hat": (3,),
        "f_hat_swing": (3,),
        "tau": (robot.nj,),
        "qp_ok": (),
        "T": (),
        "target": (2,),
        # the gait's learnt corrections: the planner's velocity correction (heading frame) [m/s] and the
        # DCM-drift shift (world) [m] (ControllerConfig.initial_velocity_correction / initial_drift)
        "velocity_correction": (2,),
        "dcm_drift": (2,),
        "tick_s": (),
        "base_vel_err": (3,),
        "base_rpy": (3,),
        # --- estimator diagnostics (estimator="kf"; NaN on truth): the estimate against simulator truth
        "est_rpy": (3,),
        "est_gyro_bias": (3,),
        "est_accel_bias": (3,),
        "est_contact": (2,),
        "est_pos_err": (3,),
        "switches": (robot.n_points,),
        "qpos": (plant.model.nq,),
        # per contact point: MuJoCo's touch-sensor normal force [N], the foot switch, the WBC's normal force [N]
        "touch_force": (robot.n_points,),
        "contacts": (robot.n_points,),
        "wbc_fz": (robot.n_points,),
        "stance_mask": (robot.n_points,),
        "f_hat_stance": (3,),
        "anchor_z": (),
        # per contact point: simulator-truth position (world) [m] (the toe and heel heights at board edges)
        "point_pos": (robot.n_points, 3),
    }
    log = {k: np.full((n_ticks, *s), np.nan) for k, s in cols.items()}
    fell = False
    fall_time = None
    start_wall = time.perf_counter()
    x_start = None
    stop_sent = False
    k_end = n_ticks
    for k in range(n_ticks):
        t = plant.time
        q, v = plant.state()
        q_true, v_true = q, v
        contacts = plant.contacts()
        if t >= config.walk_start and not ctl.gait.walking and not stop_sent:
            ctl.start_walking(t)
        if config.walk_stop is not None and t >= config.walk_stop and not stop_sent:
            ctl.stop_walking()
            stop_sent = True
        ramp = 0.0 if t < config.walk_start else min(1.0, (t - config.walk_start) / max(config.command_ramp, 1e-9))
        cmd = tuple(ramp * c for c in config.command)

        # --- push schedule
        if push is not None and not push_done:
            if not push_active and t >= push.start:
                if push.body == "torso":
                    push_active, push_t0, push_body = True, t, torso_id
                    plant.set_push(torso_id, push_force)
                elif (
                    ctl.gait.walking
                    and ctl.gait.stance_side == "left"
                    and (push.phase_delay <= t - ctl.gait.step_start < push.phase_delay + 1.5 * ccfg.dt)
                ):
                    push_active, push_t0 = True, t
                    push_body = plant.foot_body_ids[0]
                    plant.set_push(push_body, push_force, point_local=center)
            elif push_active:
                ended = t - push_t0 >= push.duration
                if push.body == "swing_foot" and push.release_on_touchdown and ctl.gait.stance_side == "right":
                    ended = True
                if ended:
                    plant.clear_push()
                    push_active, push_done = False, True

        # --- sensing, estimation, control, actuation (estimator="kf": the sensor model of docs/estimation.md)
        tw = time.perf_counter()
        if estimator is not None:  # the estimator's time counts in the control tick
            reading = sensors.read()  # mean IMU sample of the last tick, encoders and switches now
            contacts = reading.switches  # the controller gets the (delayed, bouncing) switches too
            q, v = estimator.update(reading, stance_schedule(ctl.gait.walking, ctl.gait.stance_side))
        tau, _, _, info = ctl.step(t, q, v, contacts, cmd)
        tick = time.perf_counter() - tw
        tau_queue.append(tau)
        tau_applied = tau_queue.popleft() if len(tau_queue) > delay else tau_queue[0]
        for _ in range(n_sub):
            plant.step(tau_applied, 1)
            if sensors is not None:
                sensors.sample()  # the IMU at 1 kHz (each physics step)
        if estimator is not None:
            truth.update(q_true, v_true)
            log["base_vel_err"][k] = estimator.velocity_world - truth.R_base @ v_true[:3]
            log["est_rpy"][k] = _rpy(estimator.orientation.R)
            log["est_gyro_bias"][k] = estimator.orientation.gyro_bias
            log["est_accel_bias"][k] = estimator.kf.accel_bias
            log["est_contact"][k] = estimator.contact
            log["est_pos_err"][k] = estimator.position - q_true[:3]

        R = truth.R_base
        log["t"][k] = t
        log["phase"][k] = info["phase"]
        log["stance"][k] = 0 if ctl.gait.stance_side == "right" else 1
        log["com"][k] = truth.com
        log["com_ref"][k] = info["com_ref"].pos
        log["vcom"][k] = truth.vcom
        log["dcm"][k] = truth.com[:2] + truth.vcom[:2] / ctl.omega
        log["foot_r"][k] = truth.foot_pos[0]
        log["foot_l"][k] = truth.foot_pos[1]
        if info["swing_ref"] is not None and ctl.gait.walking:
            sw = 1 - FEET.index(ctl.gait.stance_side)
            ref = ctl.swing.evaluate(t)[0]
            log["swing_ref"][k] = ref
            if t - ctl.gait.step_start > 1e-9:
                # in the controller's frame, where the reference lives
                log["swing_err"][k] = float(np.linalg.norm(robot.foot_pos[sw] - ref))
        log["push_force"][k] = plant.applied_force
        log["push_on"][k] = float(push_active)
        log["velocity_correction"][k] = ctl.velocity_correction
        log["dcm_drift"][k] = ctl.drift.u
        # The estimate compared with the applied force: the swing-foot estimate of the leg observer for a
        # swing-foot push, else the total estimated external force (the CoM-wrench observer's force).
        obs = info["observer"]
        f_hat = obs.get("f_hat_swing") if (push is not None and push.body == "swing_foot") else None
        if f_hat is None:
            f_hat = obs.get("f_hat_ext")
        if f_hat is not None:
            log["f_hat"][k] = f_hat
        if "f_hat_swing" in info["observer"]:
            log["f_hat_swing"][k] = info["observer"]["f_hat_swing"]
        log["tau"][k] = tau
        log["switches"][k] = contacts
        log["qp_ok"][k] = float(info["wbc"].found)
        log["T"][k] = ctl.gait.T
        log["target"][k] = ctl.gait.target
        log["tick_s"][k] = tick
        log["base_rpy"][k] = _rpy(R)
        log["qpos"][k] = plant.data.qpos
        log["touch_force"][k] = plant.data.sensordata[plant.touch_adr]
        log["contacts"][k] = contacts
        log["wbc_fz"][k] = info["wbc"].forces[:, 2]
        log["stance_mask"][k] = info["stance_mask"]
        leg = obs.get("leg")
        if leg is not None:
            log["f_hat_stance"][k] = leg.f_hat_st.sum(axis=0)
        log["anchor_z"][k] = ctl.gait.stance_anchor[2]
        log["point_pos"][k] = truth.point_pos
        if x_start is None and t >= config.walk_start:
            x_start = truth.com.copy()
        if has_fallen(float(truth.com[2] - truth.point_pos[:, 2].min()) / fall_scale, _tilt(R)):
            fell, fall_time = True, t
            k_end = k + 1
            break
        if progress is not None and k % max(1, n_ticks // 50) == 0:
            progress(k / n_ticks)
    wall = time.perf_counter() - start_wall
    log = {key: val[:k_end] for key, val in log.items()}
    result = RunResult(config=config, log=log)
    result.summary = summarize(config, log, fell, fall_time, ctl, wall, x_start)
    return result


def _rpy(R: np.ndarray) -> np.ndarray:
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    yaw = math.atan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def summarize(config, log, fell, fall_time, ctl, wall, x_start) -> dict:
    """The summary.json record of DESIGN.md."""
    t = log["t"]
    com = log["com"]
    walking = t >= config.walk_start
    sim_time = float(t[-1] - t[0] + ctl.config.dt) if len(t) else 0.0
    if x_start is None:
        x_start = com[0]
    disp = com[-1] - x_start if len(com) else np.zeros(3)
    walk_time = max(1e-9, float(t[-1] - config.walk_start)) if len(t) else 1e-9
    swing_err = log["swing_err"][walking]
    lat = np.abs(com[walking, 1] - x_start[1]) if walking.any() else np.array([0.0])
    push_on = log["push_on"] > 0.5
    rmse = settle = None
    if push_on.any() and np.isfinite(log["f_hat"][push_on]).all():
        err = log["f_hat"][push_on] - log["push_force"][push_on]
        rmse = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
        fmag = float(np.linalg.norm(log["push_force"][push_on][0]))
        within = np.linalg.norm(err, axis=1) <= 0.2 * fmag
        idx = np.flatnonzero(~within)
        tp = t[push_on]
        settle = (
            float(tp[idx[-1]] - tp[0] + ctl.config.dt)
            if idx.size and idx[-1] < within.size - 1
            else (0.0 if not idx.size else None)
        )
    ticks = log["tick_s"][np.isfinite(log["tick_s"])]
    return {
        "scenario": config.scenario,
        "controller": config.controller,
        "robot": config.robot,
        "seed": int(config.seed),
        "duration_s": float(config.duration),
        "fell": bool(fell),
        "fall_time_s": None if fall_time is None else float(fall_time),
        "distance_m": float(np.linalg.norm(disp[:2])),
        "mean_speed_mps": float(disp[0] / walk_time),
        "max_swing_foot_error_m": float(np.nanmax(swing_err)) if np.isfinite(swing_err).any() else None,
        "max_com_lateral_dev_m": float(np.max(lat)),
        "force_estimate_rmse_N": rmse,
        "force_estimate_settle_s": settle,
        "qp_failures": int(ctl.qp_failures),
        "ticks": int(len(t)),
        "tick_time_median_s": float(np.median(ticks)) if ticks.size else None,
        "tick_time_p99_s": float(np.percentile(ticks, 99)) if ticks.size else None,
        "realtime_factor": float(sim_time / wall) if wall > 0 else None,
    }


def with_push(config: ScenarioConfig, **kwargs) -> ScenarioConfig:
    """Copy of ``config`` with push fields replaced (creating a default push if there is none)."""
    push = config.push or PushConfig()
    return dataclasses.replace(config, push=dataclasses.replace(push, **kwargs))


__all__ = [
    "FALL_MAX_TILT",
    "FALL_MIN_HEIGHT",
    "PUSH_BODIES",
    "SCENARIOS",
    "PushConfig",
    "RunResult",
    "ScenarioConfig",
    "run_scenario",
    "has_fallen",
    "scenario_boards",
    "scenario_defaults",
    "summarize",
    "terrain_boards",
    "with_push",
]
