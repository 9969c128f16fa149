"""Robustness battery: the cases a user checks a controller on, each controller, one seeded run per cell.

Groups of cases (issues 12 and 13; the targets are in docs/results.md):

* ``command``: a velocity command applied as a step at the walk start (no ramp: the controller must shape it
  itself), walked for ``command_duration``; stepping in place and turning in place among them; ``start-stop``
  walks and is told to stop;
* ``torso``: pushes on the base while walking at 0.2 m/s, forward/backward 10 N for 0.7 s and sideways 8 N for
  0.5 s, at ``len(onsets)`` onsets spread over one gait cycle (two steps);
* ``backward``: 8 N and 10 N forward on the base for 0.7 s while walking 0.2 m/s backward, at the same onsets: the
  soak's weak case (23 of its 25 falls over 150 seeds followed a forward torso push, and walking backward 12 of
  45 such pushes of 7 N or more were fatal; docs/walking_diagnosis.md, section 25);
* ``swing``: 0.2 s pushes on the right swing foot, released at touchdown (10 N forward at three onsets in the
  swing, 5 N backward), each in four strides (``swing_starts``);
* ``terrain``: 1 cm boards, 2 cm boards and the paper's complex test (5/10 mm boards + 10 N backward on the
  torso for 0.7 s), over terrain seeds.

Every cell gives ``survived``, ``fall_time_s``, ``distance_m``, ``max_lateral_m`` and the case's own criterion
``passed`` (for a command: mean velocity within ``velocity_tol`` of the command and the CoM within
``path_tol`` of the commanded path; in place: within ``in_place_tol`` of the start; start-stop: standing in
double support from 2 s after the stop request, the CoM moving less than 1 cm in the last second; otherwise:
survived).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..exceptions import InputError
from .executor import ExecutorConfig, run_cells_to
from .io import write_json
from .sweep import CONTROLLERS

LOGGER = logging.getLogger(__name__)

GROUPS = ("command", "torso", "place", "backward", "swing", "terrain")
#: the torso pushes of groups ``torso`` (walking 0.2 m/s) and ``place`` (stepping in place): label, force [N],
#: duration [s] (issue 12, item 2)
TORSO_PUSHES = (
    ("fwd 10N", (10.0, 0.0, 0.0), 0.7),
    ("back 10N", (-10.0, 0.0, 0.0), 0.7),
    ("left 8N", (0.0, 8.0, 0.0), 0.5),
    ("right 8N", (0.0, -8.0, 0.0), 0.5),
)
#: the pushes of group ``backward`` (walking 0.2 m/s backward): label, force [N], duration [s]
BACKWARD_PUSHES = (("fwd 8N", (8.0, 0.0, 0.0), 0.7), ("fwd 10N", (10.0, 0.0, 0.0), 0.7))
#: ``BatteryConfig.estimator`` values: "both" runs each cell on truth and on the estimator
ESTIMATOR_MODES = ("truth", "kf", "both")


@dataclass
class BatteryConfig:
    """What the battery runs.

    Attributes:
        controllers: controller modes.
        groups: case groups to run (:data:`GROUPS`).
        command_duration: walk time of a command case after the walk start [s] (issue 12: 20).
        push_duration_s: simulated time of a push case [s].
        onsets: torso-push onsets [s] (groups ``torso``, ``place`` and ``backward``); the default spreads four over
            one gait cycle (2 x 0.24 s).
        swing_starts: earliest onsets of the swing pushes [s] (group ``swing``: each push meets the first right
            swing after it, ``phase_delay`` into the step). The default's four are 0.6 s apart, so that on BRUCE
            (a 0.46 s stride) each meets a different stride; on a robot with a longer stride, give starts a stride
            apart: at the one start of 3.0 s the eighteenth session's touchdown rule lost one of
            proposed's 60 swing-grid cells, over 20 starts it lost 21 of 60 10 N forward pushes
            (docs/walking_diagnosis.md, section 29). Each case runs at least 3 s past its start.
        terrain_seeds: board-layout seeds of the terrain cases.
        terrain_duration: simulated time of a terrain case [s] (issue 13: 20).
        terrain_scale_with_robot: the terrain cases' boards (1 cm, 2 cm, the complex test's 5/10 mm) magnified by
            the robot's length scale (:attr:`~momentum_wbc.sim.terrain.TerrainConfig.scale_with_robot`; 1.87 on
            G1); False: the heights in metres on every robot.
        velocity_tol: command criterion on the mean velocity [m/s] (issue 12: 0.03).
        path_tol: command criterion on the distance of the CoM from the commanded path [m] (issue 12: 0.05).
        in_place_tol: stepping-in-place criterion on the CoM's distance from its start [m] (issue 12: 0.03).
        robot: robot name.
        estimator: ``"truth"``, ``"kf"`` or ``"both"`` (each cell on truth and on the estimator, side by side:
            the estimator column of issue 14).
        noise_seeds: with the estimator, every cell runs once per sensor-noise seed
            (:class:`~momentum_wbc.sim.sensors.SensorNoiseConfig`); issue 14 asks for 0-3.
    """

    controllers: tuple[str, ...] = CONTROLLERS
    groups: tuple[str, ...] = GROUPS
    command_duration: float = 20.0
    push_duration_s: float = 8.0
    onsets: tuple[float, ...] = (3.0, 3.12, 3.24, 3.36)
    swing_starts: tuple[float, ...] = (3.0, 3.6, 4.2, 4.8)
    terrain_seeds: tuple[int, ...] = tuple(range(10))
    terrain_duration: float = 20.0
    terrain_scale_with_robot: bool = False
    velocity_tol: float = 0.03
    path_tol: float = 0.05
    in_place_tol: float = 0.03
    robot: str = "bruce"
    estimator: str = "truth"
    noise_seeds: tuple[int, ...] = (0,)

    @classmethod
    def short(cls, **kw) -> BatteryConfig:
        """The CI version: one onset, one seed, 4-6 s runs (checks that every group runs, not the targets)."""
        base = dict(
            command_duration=3.5,
            push_duration_s=5.0,
            onsets=(3.0,),
            swing_starts=(3.0,),
            terrain_seeds=(0,),
            terrain_duration=4.0,
        )
        base.update(kw)
        return cls(**base)

    def validate(self) -> None:
        """Raise :class:`InputError` on unknown controllers or groups or non-positive durations."""
        bad = [c for c in self.controllers if c not in CONTROLLERS]
        if not self.controllers or bad:
            raise InputError(f"controllers={self.controllers} but must be a non-empty subset of {CONTROLLERS}")
        bad = [g for g in self.groups if g not in GROUPS]
        if not self.groups or bad:
            raise InputError(f"groups={self.groups} but must be a non-empty subset of {GROUPS}")
        if self.estimator not in ESTIMATOR_MODES:
            raise InputError(f"estimator={self.estimator!r} but must be one of {ESTIMATOR_MODES}")
        if self.estimator != "truth" and not self.noise_seeds:
            raise InputError("noise_seeds is empty: the estimator needs at least one sensor-noise seed")
        if "swing" in self.groups and not (
            self.swing_starts and all(math.isfinite(float(x)) and float(x) >= 0 for x in self.swing_starts)
        ):
            raise InputError(f"swing_starts={self.swing_starts} but must be a non-empty tuple of finite times >= 0 [s]")
        for name in ("command_duration", "push_duration_s", "terrain_duration"):
            val = getattr(self, name)
            if not (math.isfinite(val) and val > 0):
                raise InputError(f"{name}={val} but must be finite and > 0")


@dataclass(frozen=True)
class Case:
    """One battery case: a scenario with overrides, and its criterion."""

    name: str
    group: str
    scenario: str
    overrides: dict = field(default_factory=dict)
    push: dict | None = None
    criterion: str = "survive"  # "survive", "command", "in_place", "stop"


WALK_START = 0.5


def cases(config: BatteryConfig) -> list[Case]:
    """The cases of ``config.groups``, in a fixed order."""
    out: list[Case] = []
    if "command" in config.groups:
        dur = WALK_START + config.command_duration
        step = {"command_ramp": 0.0, "duration": dur}
        for name, cmd, crit in (
            ("in-place", (0.0, 0.0, 0.0), "in_place"),
            ("vx+0.2", (0.2, 0.0, 0.0), "command"),
            ("vx+0.3", (0.3, 0.0, 0.0), "command"),
            ("vx-0.2", (-0.2, 0.0, 0.0), "command"),
            ("vy+0.15", (0.0, 0.15, 0.0), "command"),
            ("vy-0.15", (0.0, -0.15, 0.0), "command"),
            ("yaw+0.5", (0.0, 0.0, 0.5), "in_place"),
            ("vx0.2+yaw0.3", (0.2, 0.0, 0.3), "command"),
        ):
            out.append(Case(f"cmd {name}", "command", "walk", {**step, "command": cmd}, criterion=crit))
        out.append(
            Case("start-stop", "command", "walk", {**step, "command": (0.2, 0.0, 0.0), "walk_stop": WALK_START
                 + max(1.0, min(0.5 * config.command_duration, config.command_duration - 2.5))}, criterion="stop")
        )  # fmt: skip
    walking = {"duration": config.push_duration_s}  # the scenario's 0.2 m/s
    in_place = {"duration": config.push_duration_s, "command": (0.0, 0.0, 0.0), "command_ramp": 0.0}
    backward = {"duration": config.push_duration_s, "command": (-0.2, 0.0, 0.0)}  # the scenario's ramp
    for group, overrides, pushes in (("torso", walking, TORSO_PUSHES), ("place", in_place, TORSO_PUSHES),
                                     ("backward", backward, BACKWARD_PUSHES)):  # fmt: skip
        if group not in config.groups:
            continue
        for label, force, dur in pushes:
            for onset in config.onsets:
                out.append(
                    Case(f"{group} {label} @{onset:.2f}s", group, "walk", dict(overrides),
                         push={"force": force, "body": "torso", "start": onset, "duration": dur})
                )  # fmt: skip
    if "swing" in config.groups:
        for label, force, delay in (("fwd 10N", (10.0, 0, 0), 0.0), ("fwd 10N", (10.0, 0, 0), 0.05),
                                    ("fwd 10N", (10.0, 0, 0), 0.1), ("back 5N", (-5.0, 0, 0), 0.0)):  # fmt: skip
            for start in config.swing_starts:
                out.append(
                    Case(f"swing {label} +{1000 * delay:.0f}ms @{start:.2f}s", "swing", "swing-push",
                         {"duration": max(config.push_duration_s, start + 3.0)},
                         push={"force": force, "start": start, "phase_delay": delay})
                )  # fmt: skip
    if "terrain" in config.groups:
        for seed in config.terrain_seeds:
            kw = {"duration": config.terrain_duration, "seed": seed}
            out.append(Case(f"terrain 1cm s{seed}", "terrain", "terrain", dict(kw)))
            out.append(Case(f"terrain 2cm s{seed}", "terrain", "terrain", {**kw, "terrain_height": 0.02}))
            out.append(Case(f"complex s{seed}", "terrain", "complex", {**kw, "duration": min(12.0,
                            config.terrain_duration)}))  # fmt: skip
    return out


def case_config(config: BatteryConfig, case: Case, controller: str, estimator: str | None = None,
                noise_seed: int | None = None, *, controller_config=None):  # fmt: skip
    """The :class:`~momentum_wbc.sim.scenarios.ScenarioConfig` of one cell.

    ``estimator`` (default: ``config.estimator``, ``"kf"`` for ``"both"``) and, for ``"kf"``, the sensor-noise
    seed (default: ``config.noise_seeds[0]``). ``controller_config``: a
    :class:`~momentum_wbc.controller.ControllerConfig` for the cell (None: the robot's tuning), e.g. your own
    settings run through the battery's cases (``benchmarks/battery_cells.py``).
    """
    from .scenarios import scenario_defaults, with_push
    from .sensors import SensorNoiseConfig
    from .terrain import TerrainConfig

    kw = dict(case.overrides)
    height = kw.pop("terrain_height", None)
    est = estimator or ("kf" if config.estimator == "both" else config.estimator)
    if est == "kf":
        seed = config.noise_seeds[0] if noise_seed is None else int(noise_seed)
        kw["sensor_noise"] = SensorNoiseConfig(seed=seed)
    cfg = scenario_defaults(case.scenario, controller=controller, robot=config.robot, estimator=est,
                            walk_start=WALK_START, **kw)  # fmt: skip
    if height is not None:
        cfg = dataclasses.replace(cfg, terrain=dataclasses.replace(cfg.terrain or TerrainConfig(), heights=(height,)))
    if config.terrain_scale_with_robot and cfg.terrain is not None:
        cfg = dataclasses.replace(cfg, terrain=dataclasses.replace(cfg.terrain, scale_with_robot=True))
    if case.push is not None:
        cfg = with_push(cfg, **case.push)
    if controller_config is not None:
        cfg = dataclasses.replace(cfg, controller_config=controller_config)
    return cfg


def commanded_path(t: np.ndarray, start_xy: np.ndarray, yaw0: float, command, t0: float) -> np.ndarray:
    """The CoM path a perfect walker follows, one point per ``t``.

    The command integrated as a unicycle from ``t0``: the heading-frame velocity turned by the integrated yaw.
    """
    vx, vy, wz = command
    tau = np.clip(t - t0, 0.0, None)
    yaw = yaw0 + wz * tau
    if abs(wz) < 1e-9:
        c, s = math.cos(yaw0), math.sin(yaw0)
        dx, dy = (c * vx - s * vy) * tau, (s * vx + c * vy) * tau
    else:  # the integral of R(yaw) v
        dx = (vx * (np.sin(yaw) - math.sin(yaw0)) + vy * (np.cos(yaw) - math.cos(yaw0))) / wz
        dy = (-vx * (np.cos(yaw) - math.cos(yaw0)) + vy * (np.sin(yaw) - math.sin(yaw0))) / wz
    return np.column_stack([start_xy[0] + dx, start_xy[1] + dy])


def command_metrics(log: dict, command, t0: float, settle: float = 2.0) -> dict:
    """Velocity and path figures of a command case from its log (simulator truth).

    ``mean_velocity_error_mps``: the largest component of the heading-frame mean velocity minus the command
    over the walk after ``settle`` seconds (vx, vy [m/s]); ``yaw_rate_error``: mean yaw rate minus command
    [rad/s]; ``path_deviation_m``: the largest distance of the CoM from the commanded path (nearest point, so
    a lag along the path does not count); ``start_deviation_m``: largest distance from the start.
    """
    t, com, yaw = log["t"], log["com"][:, :2], np.unwrap(log["base_rpy"][:, 2])
    walk = t >= t0
    if walk.sum() < 2:
        return {}
    k0 = int(np.flatnonzero(walk)[0])
    path = commanded_path(t[walk], com[k0], float(yaw[k0]), command, t0)
    pts = com[walk][::5]  # every 10 ms against the full-rate path, in chunks (memory)
    d = np.concatenate([np.linalg.norm(pts[i : i + 100, None, :] - path[None, :, :], axis=2).min(axis=1)
                        for i in range(0, len(pts), 100)])  # fmt: skip
    late = t >= t0 + settle
    out = {"path_deviation_m": float(d.max()), "start_deviation_m": float(np.linalg.norm(com[walk] - com[k0],
                                                                                          axis=1).max())}  # fmt: skip
    if late.sum() > 10:
        vel = log["vcom"][late, :2]
        c, s = np.cos(yaw[late]), np.sin(yaw[late])
        v_h = np.column_stack([c * vel[:, 0] + s * vel[:, 1], -s * vel[:, 0] + c * vel[:, 1]]).mean(axis=0)
        out["mean_velocity_mps"] = [float(v_h[0]), float(v_h[1])]
        out["mean_velocity_error_mps"] = float(np.max(np.abs(v_h - np.asarray(command[:2]))))
        span = float(t[late][-1] - t[late][0])
        out["yaw_rate_error"] = float((yaw[late][-1] - yaw[late][0]) / max(span, 1e-9) - command[2])
    return out


def run_cell(config: BatteryConfig, case: Case, controller: str, estimator: str | None = None,
             noise_seed: int | None = None, *, controller_config=None) -> dict:  # fmt: skip
    """Run one cell; never raises for a controller failure (the error is the result).

    ``controller_config`` as in :func:`case_config`.
    """
    from .scenarios import run_scenario

    t0 = time.perf_counter()
    cfg = case_config(config, case, controller, estimator, noise_seed, controller_config=controller_config)
    try:
        res = run_scenario(cfg)
    except Exception as err:  # noqa: BLE001 - a cell that raises is reported, the battery goes on
        LOGGER.warning("%s / %s raised %r", case.name, controller, err)
        return {"survived": False, "passed": False, "error": repr(err), "wall_s": time.perf_counter() - t0}
    s = res.summary
    row = {
        "survived": not s["fell"],
        "fall_time_s": s["fall_time_s"],
        "distance_m": s["distance_m"],
        "max_lateral_m": s["max_com_lateral_dev_m"],
        "max_swing_foot_error_m": s["max_swing_foot_error_m"],
        "qp_failures": s["qp_failures"],
        "push_applied": bool((res.log["push_on"] > 0.5).any()) if cfg.push is not None else None,
    }
    passed = row["survived"] and s["qp_failures"] == 0
    if case.criterion in ("command", "in_place"):
        m = command_metrics(res.log, cfg.command, cfg.walk_start)
        row.update(m)
        if case.criterion == "command":
            passed = passed and m.get("mean_velocity_error_mps", math.inf) <= config.velocity_tol
            passed = passed and m.get("path_deviation_m", math.inf) <= config.path_tol
        else:
            tol = config.in_place_tol if cfg.command[2] == 0 else config.path_tol
            passed = passed and m.get("start_deviation_m", math.inf) <= tol
    elif case.criterion == "stop":
        # standing again (double support) 2 s after the stop request, the CoM at rest over the last second
        log, t = res.log, res.log["t"]
        last = t >= t[-1] - 1.0
        row["stopped"] = bool(t[-1] >= cfg.walk_stop + 2.0 and np.all(log["phase"][t >= cfg.walk_stop + 2.0] == 0))
        row["final_drift_m"] = float(np.linalg.norm(log["com"][last][-1, :2] - log["com"][last][0, :2]))
        passed = passed and row["stopped"] and row["final_drift_m"] < 0.01
    row["passed"] = bool(passed)
    row["wall_s"] = time.perf_counter() - t0
    return row


def _job(args: tuple) -> dict:
    return run_cell(*args)  # (config, case, controller, estimator, noise seed)


def _runs(config: BatteryConfig) -> list[tuple[str, int | None]]:
    """``(estimator, noise seed)`` of the runs of one cell: truth, and/or the estimator once per noise seed."""
    out: list[tuple[str, int | None]] = []
    if config.estimator in ("truth", "both"):
        out.append(("truth", None))
    if config.estimator in ("kf", "both"):
        out += [("kf", int(seed)) for seed in config.noise_seeds]
    return out


STREAM_NAME = "battery.jsonl"


def run_key(case: Case, controller: str, estimator: str, noise_seed: int | None) -> str:
    """A run's name in the stream file, e.g. ``"torso fwd 10N @3.00s|proposed|kf|2"``."""
    return f"{case.name}|{controller}|{estimator}|{noise_seed}"


def run_battery(
    config: BatteryConfig,
    jobs: int = 2,
    progress: Callable | None = None,
    executor: ExecutorConfig | None = None,
    stream: str | os.PathLike | None = None,
    resume: bool = False,
) -> dict:
    """Every case for every controller (and, with the estimator, every noise seed).

    The runs go through :func:`~momentum_wbc.sim.executor.run_cells` on ``executor`` (default: ``jobs`` local
    processes), each finished run appended to ``stream`` (JSONL) if given; ``resume`` reuses the finished runs
    of an existing stream of the same battery. A run whose worker kept dying is a row with ``error``.

    Returns:
        ``{"robot", "estimator", "config", "cases": {case: {controller: {...}}}, "case_info": {case: {"group",
        "criterion"}}, "totals": {controller: {group: {"passed", "survived", "total", ...}}}}`` (DESIGN.md's
        schema plus the config, the case groups and the totals). A cell's row is its first run (truth, or the
        first noise seed); with the estimator it also has ``"kf"``: the per-seed ``noise_seeds``, ``survived``,
        ``passed``, ``fall_time_s`` lists, and with ``"both"`` ``kf_agrees``: the number of seeds whose
        survived/fell outcome is truth's.
    """
    config.validate()
    case_list = cases(config)
    runs = _runs(config)
    items = [(config, c, ctrl, est, seed) for c in case_list for ctrl in config.controllers for est, seed in runs]
    executor = executor or ExecutorConfig(jobs=jobs)
    LOGGER.info("battery: %d runs on %s", len(items), executor)

    def on_done(done: int, total: int) -> None:
        if progress is not None:
            progress(done / total, f"{done}/{total} runs")

    keys = [run_key(c, ctrl, est, seed) for _, c, ctrl, est, seed in items]
    header = {"kind": "battery", "config": dataclasses.asdict(config)}
    outcomes = run_cells_to(_job, items, keys, executor, stream, header, resume, on_done)
    rows = [o.value if o.ok else {"survived": False, "passed": False, "error": o.error, "wall_s": None}
            for o in outcomes]  # fmt: skip
    out: dict = {}
    for (_, case, ctrl, est, seed), row in zip(items, rows, strict=True):
        cell = out.setdefault(case.name, {})
        if ctrl not in cell:
            cell[ctrl] = dict(row, estimator=est, noise_seed=seed)
        if est == "kf":
            kf = cell[ctrl].setdefault("kf", {"noise_seeds": [], "survived": [], "passed": [], "fall_time_s": []})
            kf["noise_seeds"].append(seed)
            kf["survived"].append(bool(row["survived"]))
            kf["passed"].append(bool(row["passed"]))
            kf["fall_time_s"].append(row.get("fall_time_s"))
    both = config.estimator == "both"
    for cell in out.values():
        for ctrl in config.controllers:
            row = cell[ctrl]
            if both and "kf" in row:
                row["kf_agrees"] = sum(s == row["survived"] for s in row["kf"]["survived"])
    totals: dict = {}
    for ctrl in config.controllers:
        totals[ctrl] = {}
        for g in config.groups:
            names = [c.name for c in case_list if c.group == g]
            tot = {
                "passed": sum(out[n][ctrl]["passed"] for n in names),
                "survived": sum(out[n][ctrl]["survived"] for n in names),
                "total": len(names),
            }
            if config.estimator != "truth":
                tot["kf_survived"] = sum(sum(out[n][ctrl]["kf"]["survived"]) for n in names)
                tot["kf_runs"] = sum(len(out[n][ctrl]["kf"]["survived"]) for n in names)
            if both:
                tot["kf_agrees"] = sum(out[n][ctrl]["kf_agrees"] for n in names)
            totals[ctrl][g] = tot
    info = {c.name: {"group": c.group, "criterion": c.criterion} for c in case_list}
    return {"robot": config.robot, "estimator": config.estimator, "config": dataclasses.asdict(config),
            "cases": out, "case_info": info, "totals": totals}  # fmt: skip


def agreement(result: dict) -> dict:
    """With ``estimator="both"``: the fraction of estimator runs whose survived/fell outcome is truth's.

    Returns:
        ``{"agree": n, "runs": N, "fraction": n / N, "by_controller": {ctrl: (n, N)}}`` (issue 14: >= 95 %).
    """
    by: dict = {}
    for cell in result["cases"].values():
        for ctrl in result["config"]["controllers"]:
            row = cell[ctrl]
            if "kf_agrees" in row:
                a, n = by.get(ctrl, (0, 0))
                by[ctrl] = (a + row["kf_agrees"], n + len(row["kf"]["survived"]))
    agree, runs = sum(a for a, _ in by.values()), sum(n for _, n in by.values())
    return {"agree": agree, "runs": runs, "fraction": agree / runs if runs else None, "by_controller": by}


def _cell_text(row: dict) -> str:
    if "error" in row:
        return "ERROR"
    if not row["survived"]:
        return f"fell {row['fall_time_s']:.1f}s"
    if row["passed"]:
        return "ok"
    if "path_deviation_m" in row:
        return (
            f"walks (dev {100 * row.get('path_deviation_m', 0):.0f}cm, v {row.get('mean_velocity_error_mps', 0):.2f})"
        )
    return "walks (criterion)"


def _kf_text(row: dict) -> str:
    kf = row["kf"]
    n, k = len(kf["survived"]), sum(kf["survived"])
    return f"kf {k}/{n}"


def battery_table(result: dict) -> str:
    """One row per case, one column per controller; then the totals per group.

    With the estimator, its survived count over the noise seeds is next to each cell (``"both"``: a truth and a
    kf column per controller, and the agreement of the estimator's outcomes with truth's).
    """
    from .cli import format_table  # the CLI's plain-text tables

    ctrls = list(result["config"]["controllers"])
    mode = result["config"].get("estimator", "truth")
    if mode == "both":
        header = [x for c in ctrls for x in (f"{c} truth", f"{c} kf")]
        rows = [[name, *(x for c in ctrls for x in (_cell_text(cell[c]), _kf_text(cell[c])))]
                for name, cell in result["cases"].items()]  # fmt: skip
    else:
        header = ctrls
        rows = [[name, *(_cell_text(cell[c]) + (f" ({_kf_text(cell[c])})" if "kf" in cell[c] and
                                                 len(cell[c]["kf"]["survived"]) > 1 else "") for c in ctrls)]
                for name, cell in result["cases"].items()]  # fmt: skip
    table = format_table(["case", *header], rows)
    tot = [[g, *(f"{result['totals'][c][g]['passed']}/{result['totals'][c][g]['total']}" for c in ctrls)]
           for g in result["config"]["groups"]]  # fmt: skip
    text = table + "\n\n" + format_table(["passed", *ctrls], tot)
    if mode != "truth":
        kf = [[g, *(f"{result['totals'][c][g]['kf_survived']}/{result['totals'][c][g]['kf_runs']}" for c in ctrls)]
              for g in result["config"]["groups"]]  # fmt: skip
        text += "\n\n" + format_table(["kf survived", *ctrls], kf)
    if mode == "both":
        ag = agreement(result)
        text += f"\n\nkf outcome = truth outcome in {ag['agree']}/{ag['runs']} runs ({100 * ag['fraction']:.0f} %)"
    return text


def write_battery(result: dict, out_dir) -> list[Path]:
    """``battery.json`` and ``battery.txt`` (the table) in ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "battery.txt").write_text(battery_table(result) + "\n")
    return [write_json(result, out / "battery.json"), out / "battery.txt"]


__all__ = [
    "ESTIMATOR_MODES",
    "GROUPS",
    "STREAM_NAME",
    "agreement",
    "BatteryConfig",
    "Case",
    "battery_table",
    "case_config",
    "cases",
    "command_metrics",
    "commanded_path",
    "run_battery",
    "run_cell",
    "run_key",
    "write_battery",
]
