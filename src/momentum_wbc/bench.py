"""Per-stage timing of the control tick (``momentum-wbc bench``), against the paper's 2 ms budget.

The paper runs observer, planner and WBC at 500 Hz on a dual-core i5 (Python with Numba and OSQP): a 2 ms
tick. :func:`run_bench` times :meth:`momentum_wbc.BipedController.step` tick by tick and reports, per stage,
the median and the 99th percentile, each also as a fraction of that budget. The stages are the controller's
own ``info["timing"]`` entries:

* ``model``: :meth:`PinocchioRobot.update` (all rigid-body terms, CoM coordinates, point kinematics);
* ``planner``: the DCM step planner's QP (eq 23) alone (zero while standing);
* ``observer``: the momentum observer (eqs 6-17);
* ``wbc_build``: :meth:`WeightedWBC.solve` minus the QP backend time: building eq 39, the QP front's checks
  and the feed-forward torque of eq 40;
* ``qp_solve``: the QP backend's own time for the WBC QP;
* ``total``: the whole ``step`` call. What ``total`` has beyond the other five (gait logic, the swing
  trajectory of eq 24, references, the joint PD of eq 41, torque limits) is reported as ``other``.

Two ways to drive the controller:

* ``"closed_loop"`` (BRUCE, which ships an MJCF; needs the ``[sim]`` extra): the MuJoCo plant at 1 kHz,
  standing for 0.5 s, then walking at 0.2 m/s; this also gives the simulation's real-time factor.
* ``"replay"`` (robots with an MJCF): the closed loop's inputs recorded first (untimed, by a second
  controller), then replayed to the timed controller with nothing in between: the controller alone, as in a
  process of its own on a robot, without MuJoCo's step evicting its caches between ticks. Its torques are
  those of the closed loop (same code, same inputs).
* ``"synthetic"`` (Talos, G1, or any robot without an MJCF): the stand configuration plus small seeded noise
  every tick, both feet in contact and the controller standing for the first fifth of the ticks, then
  walking with the contacts the gait expects (the stance foot's points down, the swing foot's up until its
  planned touchdown). No simulator is involved.

Timings on a shared machine are noisy: the result carries a same-process reference (``calibration``: a
16 x 16 matrix product and one ``pinocchio.computeAllTerms`` of the robot) so that figures from different runs
can be compared as ratios.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import platform
import time

import numpy as np

from .exceptions import InputError

LOGGER = logging.getLogger(__name__)

#: The paper's control period (500 Hz) [s].
PAPER_TICK_S = 0.002
#: Stage keys of the JSON result (DESIGN.md), in table order.
STAGES = ("model", "observer", "planner", "wbc_build", "qp_solve", "total")
DRIVES = ("auto", "closed_loop", "replay", "synthetic")

__all__ = ["DRIVES", "PAPER_TICK_S", "STAGES", "format_table", "machine_info", "run_bench"]


def _stats(samples: np.ndarray) -> dict[str, float]:
    if samples.size == 0:
        return {"median_s": float("nan"), "p99_s": float("nan")}
    return {"median_s": float(np.median(samples)), "p99_s": float(np.percentile(samples, 99))}


def machine_info() -> dict:
    """CPU model, core count, load average, the versions that matter for the timings, and the date."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    info = {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "platform": platform.platform(),
        "python": platform.python_version(),
    }
    from importlib import metadata

    for name, dist in (("numpy", "numpy"), ("pinocchio", "pin"), ("qpsolvers", "qpsolvers"), ("daqp", "daqp"),
                       ("mujoco", "mujoco")):  # fmt: skip
        try:
            info[name] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            info[name] = None
    info["date_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    return info


def _timeit(fn, n: int) -> float:
    ts = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn()
        ts[i] = time.perf_counter() - t0
    return float(np.median(ts))


def calibration(robot, n: int = 2000) -> dict[str, float]:
    """Same-process reference timings [s]: a 16 x 16 matmul and one ``computeAllTerms`` at the stand."""
    import pinocchio as pin

    a = np.random.default_rng(0).standard_normal((16, 16))
    out = np.empty((16, 16))
    data = robot.model.createData()
    q = robot.stand_configuration()
    v = np.zeros(robot.nv)
    return {
        "numpy_matmul16_s": _timeit(lambda: np.matmul(a, a, out=out), n),
        "pinocchio_all_terms_s": _timeit(lambda: pin.computeAllTerms(robot.model, data, q, v), n),
    }


def _controller(robot, solver: str, mode: str):
    from .controller import BipedController
    from .tuning import controller_config_for

    # The bench times walking ticks from ``walk_from`` on: lift off at once, without the weight shift's standing
    # ticks (ControllerConfig.start_shift_time), which would be timed as the cheaper standing tick. The robot's
    # own config (BRUCE's defaults scaled to Talos and G1).
    cfg = dataclasses.replace(controller_config_for(robot), start_shift_time=0.0)
    cfg.wbc = dataclasses.replace(cfg.wbc, solver=solver)
    cfg.planner = dataclasses.replace(cfg.planner, solver=solver)
    return BipedController(robot, mode=mode, config=cfg)


def _has_plant(robot) -> bool:
    import importlib.util

    return robot.config.mjcf_path is not None and importlib.util.find_spec("mujoco") is not None


def _synthetic_state(robot, q0: np.ndarray, rng: np.random.Generator, noise: float):
    """The stand configuration with small noise: base position, orientation, joints and all velocities."""
    import pinocchio as pin

    q = q0.copy()
    q[:3] += rng.normal(0.0, 0.2 * noise, 3)
    quat = pin.Quaternion(pin.exp3(rng.normal(0.0, noise, 3)))
    q[3:7] = quat.coeffs()
    q[7:] += rng.normal(0.0, noise, robot.nj)
    v = rng.normal(0.0, 5.0 * noise, robot.nv)
    return q, v


def _gait_contacts(ctl, robot, t: float) -> np.ndarray:
    """Contacts the gait expects.

    All points while standing; in a step, the stance foot's, plus the swing foot's once its planned duration
    is over (so that the step ends as a touchdown).
    """
    g = ctl.gait
    contacts = np.ones(robot.n_points, dtype=bool)
    if g.walking:
        sw = 1 if g.stance_side == "right" else 0
        if t - g.step_start < g.T:
            contacts[robot.foot_point_index[sw]] = False
    return contacts


def _closed_loop(model, ctl, n_ticks: int, on_tick=None, record: list | None = None) -> None:
    """BRUCE-style closed loop in MuJoCo: stand 0.5 s, then walk, the command ramped to 0.2 m/s over 1 s.

    ``on_tick(k, info)`` after each tick; ``record`` collects ``(t, q, v, contacts, command)`` (copies).
    """
    from .sim.plant import MujocoPlant

    plant = MujocoPlant(model)
    plant.reset(model.stand_configuration())
    n_sub = max(1, int(round(ctl.config.dt / plant.model.opt.timestep)))
    for k in range(n_ticks):
        t = plant.time
        q, v = plant.state()
        contacts = plant.contacts()
        if t >= 0.5 and not ctl.gait.walking:
            ctl.start_walking(t)
        cmd = (0.2 * min(1.0, max(0.0, t - 0.5)), 0.0, 0.0)
        if record is not None:
            record.append((t, q.copy(), v.copy(), contacts.copy(), cmd))
        tau, _, _, info = ctl.step(t, q, v, contacts, cmd)
        plant.step(tau, n_sub)
        if on_tick is not None:
            on_tick(k, info)


def run_bench(
    robot: str = "bruce",
    solver: str = "daqp",
    ticks: int = 2000,
    *,
    mode: str = "proposed",
    drive: str = "auto",
    seed: int = 0,
    warmup: int = 100,
    noise: float = 0.01,
) -> dict:
    """Time ``ticks`` control ticks of a :class:`~momentum_wbc.BipedController` stage by stage.

    Args:
        robot: robot name for :func:`momentum_wbc.load_robot` (``"bruce"``, ``"talos"``, ``"g1"``).
        solver: qpsolvers backend of both the WBC and the planner QP.
        ticks: timed ticks (after ``warmup`` untimed ones).
        mode: controller mode (``"proposed"``: stance and swing observer, the paper's framework).
        drive: ``"closed_loop"`` (MuJoCo plant, robots with an MJCF), ``"replay"`` (the closed loop's inputs,
            recorded first, then replayed to the timed controller), ``"synthetic"`` (noisy stand states,
            contacts from the gait) or ``"auto"`` (closed loop when possible).
        seed: seed of the synthetic states.
        warmup: untimed ticks first (first-call allocations, DAQP workspace set-up).
        noise: scale of the synthetic noise: joint angles and base rotation [rad], a fifth of it on the base
            position [m], five times it on every velocity [m/s, rad/s].

    Returns:
        ``{"robot", "solver", "ticks", "stages": {stage: {"median_s", "p99_s"}}}`` (DESIGN.md) plus
        ``budget_s``, ``budget_fraction`` (stage: ``{"median", "p99"}`` over 2 ms), ``other`` (``total`` minus
        the five stages), ``stages_walking`` (the same statistics over the walking ticks), ``mode``,
        ``drive``, ``qp_failures``, ``walking_ticks``, ``realtime_factor`` (closed loop: simulated time over
        wall time of control plus physics; synthetic: the control tick alone), ``sizes`` (the QPs'
        dimensions), ``calibration`` and ``machine``.

    Raises:
        InputError: bad arguments (``RobotNotFound`` / ``SolverNotFound`` for unknown names).
    """
    from . import load_robot
    from .qp import available_solvers

    if isinstance(ticks, bool) or not isinstance(ticks, int) or ticks < 1:
        raise InputError(f"ticks={ticks!r} but must be an integer >= 1")
    if drive not in DRIVES:
        raise InputError(f"drive={drive!r} but must be one of {DRIVES}")
    if solver not in available_solvers():
        from .exceptions import SolverNotFound

        raise SolverNotFound(solver, available_solvers())
    model = load_robot(robot)
    ctl = _controller(model, solver, mode)
    if drive == "auto":
        drive = "closed_loop" if _has_plant(model) else "synthetic"
    if drive in ("closed_loop", "replay") and not _has_plant(model):
        raise InputError(f"drive={drive!r} needs an MJCF and mujoco; robot {robot!r} has none")
    keys = ("model", "planner", "observer", "wbc_total", "qp_solve", "total")
    n_all = warmup + ticks
    rec = {k: np.empty(n_all) for k in keys}
    walking = np.zeros(n_all, dtype=bool)
    dt = ctl.config.dt
    t_wall = time.perf_counter()
    if drive == "closed_loop":
        t_wall = time.perf_counter()

        def on_tick(k, info):
            nonlocal t_wall
            walking[k] = ctl.gait.walking
            for key in keys:
                rec[key][k] = info["timing"][key]
            if k == warmup - 1:
                t_wall = time.perf_counter()

        _closed_loop(model, ctl, n_all, on_tick)
        wall = time.perf_counter() - t_wall
        rtf = ticks * dt / wall
    elif drive == "replay":
        inputs = []
        _closed_loop(model, _controller(model, solver, mode), n_all, None, inputs)
        for k, (t, q, v, contacts, cmd) in enumerate(inputs):
            if t >= 0.5 and not ctl.gait.walking:
                ctl.start_walking(t)
            _, _, _, info = ctl.step(t, q, v, contacts, cmd)
            walking[k] = ctl.gait.walking
            for key in keys:
                rec[key][k] = info["timing"][key]
        rtf = float(dt / np.median(rec["total"][warmup:]))
    else:
        rng = np.random.default_rng(seed)
        q0 = model.stand_configuration()
        walk_from = warmup + ticks // 5
        for k in range(n_all):
            t = k * dt
            if k >= walk_from and not ctl.gait.walking:
                ctl.start_walking(t)
            q, v = _synthetic_state(model, q0, rng, noise)
            contacts = _gait_contacts(ctl, model, t)
            _, _, _, info = ctl.step(t, q, v, contacts, (0.2, 0.0, 0.0) if ctl.gait.walking else (0.0, 0.0, 0.0))
            walking[k] = ctl.gait.walking
            for key in keys:
                rec[key][k] = info["timing"][key]
        rtf = float(dt / np.median(rec["total"][warmup:]))
    sl = slice(warmup, None)
    samples = {
        "model": rec["model"][sl],
        "observer": rec["observer"][sl],
        "planner": rec["planner"][sl],
        "wbc_build": (rec["wbc_total"] - rec["qp_solve"])[sl],
        "qp_solve": rec["qp_solve"][sl],
        "total": rec["total"][sl],
    }
    other = rec["total"] - rec["model"] - rec["planner"] - rec["observer"] - rec["wbc_total"]
    walk = walking[sl]
    stages = {k: _stats(samples[k]) for k in STAGES}
    result = {
        "robot": model.config.name,
        "solver": solver,
        "ticks": int(ticks),
        "stages": stages,
        "budget_s": PAPER_TICK_S,
        "budget_fraction": {
            k: {"median": s["median_s"] / PAPER_TICK_S, "p99": s["p99_s"] / PAPER_TICK_S} for k, s in stages.items()
        },
        "other": _stats(other[sl]),
        "stages_walking": {k: _stats(samples[k][walk]) for k in STAGES},
        "mode": mode,
        "drive": drive,
        "walking_ticks": int(walk.sum()),
        "qp_failures": int(ctl.qp_failures),
        "realtime_factor": float(rtf),
        "sizes": {
            "nv": model.nv,
            "n_points": model.n_points,
            "wbc_qp": {"n": ctl.wbc.qp.n, "n_eq": ctl.wbc.qp.n_eq, "n_in": ctl.wbc.qp.n_in, "bounds": True},
            "planner_qp": {"n": ctl.planner.qp.n, "n_eq": ctl.planner.qp.n_eq, "n_in": ctl.planner.qp.n_in},
        },
        "calibration": calibration(model),
        "machine": machine_info(),
    }
    if not math.isfinite(result["realtime_factor"]):
        result["realtime_factor"] = None
    LOGGER.info("bench %s/%s: total median %.1f us", robot, solver, 1e6 * stages["total"]["median_s"])
    return result


def format_table(result: dict) -> str:
    """A text table of one :func:`run_bench` result: median and p99 per stage [us] and as % of 2 ms."""
    budget = result.get("budget_s", PAPER_TICK_S)
    lines = [
        f"robot {result['robot']}, solver {result['solver']}, {result['ticks']} ticks"
        + (f", {result['drive']} drive" if "drive" in result else ""),
        f"{'stage':<10} {'median [us]':>12} {'p99 [us]':>10} {'median/2ms':>11} {'p99/2ms':>8}",
    ]
    rows = list(result["stages"].items())
    if "other" in result:
        rows.insert(len(rows) - 1, ("(other)", result["other"]))
    for name, s in rows:
        med, p99 = s["median_s"], s["p99_s"]
        lines.append(
            f"{name:<10} {1e6 * med:>12.1f} {1e6 * p99:>10.1f} {100 * med / budget:>10.1f}% {100 * p99 / budget:>7.1f}%"
        )
    if result.get("realtime_factor") is not None:
        lines.append(f"real-time factor {result['realtime_factor']:.2f}")
    return "\n".join(lines)
