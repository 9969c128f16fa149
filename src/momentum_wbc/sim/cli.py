"""The ``momentum-wbc`` command line: ``sim``, ``compare``, ``sweep``, ``battery``, ``view`` and ``bench``.

Exit status: 0 for a completed run (a fall is a result, not an error), 2 for bad input (one line on stderr),
3 for a feature that is not available yet (``bench``, ``observer-order``, ``--estimator kf`` before their
modules exist). See ``docs/cli.md``.
"""

from __future__ import annotations

import os

# offscreen rendering for --video; must precede the first mujoco import (egl works here, osmesa does not)
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import importlib  # noqa: E402
import importlib.util  # noqa: E402
import logging  # noqa: E402
import math  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Sequence  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from ..exceptions import InputError  # noqa: E402

LOGGER = logging.getLogger(__name__)

PROG = "momentum-wbc"
# Copies of scenarios.SCENARIOS / PUSH_BODIES and controller.MODES, so `--help` does not import the simulator
# (a test checks they agree).
SCENARIOS = ("walk", "swing-push", "terrain", "complex", "observer-order")
CONTROLLERS = ("standard", "com", "proposed")
PUSH_BODIES = ("swing_foot", "torso")
ESTIMATORS = ("truth", "kf")

EXIT_OK, EXIT_BAD_INPUT, EXIT_NOT_AVAILABLE = 0, 2, 3


class NotAvailable(Exception):
    """A sub-command or option whose implementing module does not exist yet."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser with a one-line error message and negative vectors such as ``-10,0,0`` as values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # Python >= 3.13 accepts "-10,0,0" as an option value; do the same on older versions.
        self._negative_number_matcher = re.compile(r"^-\.?\d")

    def error(self, message: str):
        """Print ``prog: error: message`` on one line and exit with status 2."""
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


# ---------------------------------------------------------------------------------------------- arg types
def _number(text: str) -> float:
    val = float(text)
    if not math.isfinite(val):
        raise ValueError(text)
    return val


def vector_type(n: int, what: str):
    """An argparse type parsing ``n`` comma-separated finite numbers, e.g. ``"5,0,0"`` for ``n=3``."""

    def parse(text: str) -> tuple[float, ...]:
        parts = [p.strip() for p in text.split(",")]
        try:
            vals = tuple(_number(p) for p in parts)
        except ValueError:
            vals = ()
        if len(vals) != n:
            raise argparse.ArgumentTypeError(f"expected {n} comma-separated numbers {what}, got {text!r}")
        return vals

    parse.__name__ = what
    return parse


def list_type(what: str, minimum: float | None = None):
    """An argparse type parsing a non-empty comma list of finite numbers (each >= ``minimum``)."""

    def parse(text: str) -> tuple[float, ...]:
        try:
            vals = tuple(_number(p.strip()) for p in text.split(",") if p.strip())
        except ValueError:
            vals = ()
        if not vals:
            raise argparse.ArgumentTypeError(f"expected comma-separated numbers ({what}), got {text!r}")
        if minimum is not None and min(vals) < minimum:
            raise argparse.ArgumentTypeError(f"{what} must be >= {minimum:g}, got {text!r}")
        return vals

    parse.__name__ = what
    return parse


def _scalar_type(what: str, cast, ok, rule: str):
    def parse(text: str):
        try:
            val = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not (math.isfinite(val) and ok(val)):
            raise argparse.ArgumentTypeError(f"{what} must be {rule}, got {text!r}")
        return val

    parse.__name__ = what
    return parse


positive_float = _scalar_type("a number", float, lambda v: v > 0, "> 0")
nonnegative_float = _scalar_type("a number", float, lambda v: v >= 0, ">= 0")
nonnegative_int = _scalar_type("an integer", int, lambda v: v >= 0, ">= 0")
positive_int = _scalar_type("an integer", int, lambda v: v >= 1, ">= 1")


def _controllers(values: list[str] | None) -> tuple[str, ...]:
    """Flatten repeated / comma-separated ``--controller`` values (default: all three), keeping order."""
    if not values:
        return CONTROLLERS
    out = []
    for v in values:
        out.extend(p.strip() for p in v.split(",") if p.strip())
    bad = [c for c in out if c not in CONTROLLERS]
    if bad or not out:
        raise InputError(f"--controller {','.join(bad) or repr('')} is not one of {', '.join(CONTROLLERS)}")
    return tuple(dict.fromkeys(out))


def _add_executor_options(p: argparse.ArgumentParser, what: str) -> None:
    """``--jobs``, ``--backend``, ``--address``, ``--retries`` and ``--resume`` of ``sweep`` and ``battery``."""
    p.add_argument("--jobs", type=positive_int, default=2, metavar="N",
                   help="local processes, or the workers of a local Dask cluster (default: 2)")  # fmt: skip
    p.add_argument("--backend", choices=("local", "dask"), default="local",
                   help="local processes (default) or a Dask distributed cluster (extra [cluster])")  # fmt: skip
    p.add_argument("--address", metavar="tcp://HOST:PORT",
                   help="Dask scheduler (--backend dask; default: a local cluster of --jobs workers)")  # fmt: skip
    p.add_argument("--retries", type=nonnegative_int, default=3, metavar="N",
                   help=f"re-runs of a {what} whose worker died (default: 3)")  # fmt: skip
    p.add_argument("--resume", action="store_true",
                   help=f"continue the interrupted run in --out: its streamed {what}s are not rerun")  # fmt: skip


def _executor_config(args: argparse.Namespace):
    """The :class:`~momentum_wbc.sim.executor.ExecutorConfig` of the options of :func:`_add_executor_options`."""
    from .executor import ExecutorConfig

    cfg = ExecutorConfig(backend=args.backend, jobs=args.jobs, address=args.address, retries=args.retries)
    cfg.validate()
    if args.resume and not args.out:
        raise InputError("--resume needs the --out of the run to continue")
    return cfg


# ---------------------------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    """The ``momentum-wbc`` argument parser with its sub-commands."""
    common = _Parser(add_help=False)
    common.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    common.add_argument("-q", "--quiet", action="store_true", help="no progress bar")

    run = _Parser(add_help=False)
    g = run.add_argument_group("run options (override the scenario's defaults)")
    g.add_argument(
        "--robot",
        default="bruce",
        help="robot name: bruce (default), g1 or talos (their MuJoCo scenes are built from the URDF)",
    )
    g.add_argument("--duration", type=positive_float, metavar="S", help="simulated time [s]")
    g.add_argument("--seed", type=nonnegative_int, default=0, metavar="N", help="terrain seed (default: 0)")
    g.add_argument(
        "--push-force",
        type=vector_type(3, "FX,FY,FZ"),
        metavar="FX,FY,FZ",
        help="world-frame push force [N] for BRUCE's weight, e.g. -10,0,0; scaled by the robot's weight ratio "
        "(x7.49 on G1, x20.3 on Talos) unless --push-absolute",
    )
    g.add_argument(
        "--push-absolute", action="store_true", help="--push-force (and the scenario's push) in newtons as given"
    )
    g.add_argument("--push-body", choices=PUSH_BODIES, help="pushed body")
    g.add_argument("--push-start", type=nonnegative_float, metavar="S", help="earliest push onset [s]")
    g.add_argument("--push-duration", type=positive_float, metavar="S", help="push duration [s]")
    g.add_argument(
        "--terrain-height",
        type=nonnegative_float,
        metavar="M",
        help="board height [m] (adds boards to walk/swing-push; 0 removes the terrain)",
    )
    g.add_argument(
        "--terrain-scaled",
        action="store_true",
        help="the boards (heights, sizes, layout) magnified by the robot's length scale (x1.87 on G1; "
        "momentum_wbc.sim.terrain.TerrainConfig.scale_with_robot); default: metres as given",
    )
    g.add_argument(
        "--command",
        type=vector_type(3, "VX,VY,YAWRATE"),
        metavar="VX,VY,YAWRATE",
        help="walking command [m/s, m/s, rad/s] (default: 0.2,0,0)",
    )
    g.add_argument(
        "--estimator",
        choices=ESTIMATORS,
        default="truth",
        help="base state: simulator truth or the IMU/kinematics Kalman filter",
    )
    g.add_argument("--out", metavar="DIR", help="output directory (default: runs/<scenario>-<controller>-<time>)")
    g.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    g.add_argument("--video", action="store_true", help="render video.mp4 (GIF without ffmpeg) offscreen")
    g.add_argument("--rerun", action="store_true",
                   help="write recording.rrd for the Rerun viewer (3-D robot, forces, series; [viz])")  # fmt: skip

    parser = _Parser(prog=PROG, description="Momentum-observer whole-body control of bipeds (Heng et al. 2025).")
    sub = parser.add_subparsers(dest="command_name", metavar="COMMAND", required=True)

    p = sub.add_parser(
        "sim",
        parents=[common, run],
        help="run one scenario with one controller",
        description="Run one closed-loop scenario; write log.csv, summary.json and figures.",
    )
    p.add_argument("scenario", choices=SCENARIOS, metavar="SCENARIO", help=f"one of {', '.join(SCENARIOS)}")
    p.add_argument("--controller", choices=CONTROLLERS, default="proposed", help="controller (default: proposed)")
    p.set_defaults(func=cmd_sim)

    p = sub.add_parser(
        "compare",
        parents=[common, run],
        help="run a scenario with the three controllers",
        description="Run one scenario with each controller in parallel; print a table, write "
        "compare.json, one sub-directory per controller and compare.png.",
    )
    p.add_argument("scenario", choices=SCENARIOS, metavar="SCENARIO", help=f"one of {', '.join(SCENARIOS)}")
    p.add_argument(
        "--controller",
        action="append",
        metavar="NAME[,NAME]",
        help="controllers to compare (repeatable or comma list; default: all three)",
    )
    p.add_argument("--jobs", type=positive_int, default=2, metavar="N", help="parallel processes (default: 2)")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser(
        "sweep",
        parents=[common],
        help="swing-foot push grid: magnitude x onset x direction",
        description="Short swing-push runs over a grid of push magnitude, onset delay after the "
        "swing starts and horizontal direction (0 deg = +x); sweep.json and survival maps.",
    )
    p.add_argument(
        "--controller",
        action="append",
        metavar="NAME[,NAME]",
        help="controllers (repeatable or comma list; default: all three)",
    )
    p.add_argument(
        "--forces",
        type=list_type("forces [N]", 0.0),
        default=(2.0, 4.0, 6.0, 8.0, 10.0),
        metavar="F,...",
        help="push magnitudes [N] (default: 2,4,6,8,10)",
    )
    p.add_argument(
        "--phases",
        type=list_type("phases [s]", 0.0),
        default=(0.0, 0.05, 0.1),
        metavar="S,...",
        help="push onset after the swing starts [s] (default: 0,0.05,0.1)",
    )
    p.add_argument(
        "--directions",
        type=list_type("directions [deg]"),
        default=(0.0, 90.0, 180.0, 270.0),
        metavar="DEG,...",
        help="horizontal push directions [deg], 0 = forward (default: 0,90,180,270)",
    )
    p.add_argument("--duration", type=positive_float, default=5.0, metavar="S", help="run length [s] (default: 5)")
    p.add_argument(
        "--push-start",
        type=nonnegative_float,
        default=2.5,
        metavar="S",
        help="earliest push onset [s] (default: 2.5)",
    )
    p.add_argument(
        "--push-duration",
        type=positive_float,
        default=0.2,
        metavar="S",
        help="push duration [s] (default: 0.2, ends at touchdown)",
    )
    p.add_argument("--robot", default="bruce", help="robot name (default: bruce)")
    p.add_argument("--seed", type=nonnegative_int, default=0, metavar="N", help="seed (default: 0)")
    _add_executor_options(p, "cell")
    p.add_argument("--out", metavar="DIR", help="output directory (default: runs/sweep-<time>)")
    p.add_argument("--no-plots", action="store_true", help="skip the survival maps")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser(
        "battery",
        parents=[common],
        help="robustness battery: commands, torso and swing pushes, terrain, each controller",
        description="The robustness battery (momentum_wbc.sim.battery): velocity commands as steps, stepping "
        "and turning in place, start-stop, torso and swing-foot pushes at several onsets, 1 and 2 cm boards "
        "and the complex test over terrain seeds; battery.json and battery.txt.",
    )
    p.add_argument(
        "--controller",
        "--controllers",
        action="append",
        metavar="NAME[,NAME]",
        help="controllers (repeatable or comma list; default: all three)",
    )
    p.add_argument(
        "--groups",
        type=lambda text: tuple(g.strip() for g in text.split(",") if g.strip()),
        default=None,
        metavar="G,...",
        help="case groups among command,torso,place,backward,swing,terrain (default: all)",
    )
    p.add_argument("--short", action="store_true", help="the CI version: one onset, one seed, 4-6 s runs")
    p.add_argument("--seeds", type=list_type("seeds", 0.0), metavar="N,...", help="terrain seeds (default: 0-9)")
    p.add_argument("--terrain-scaled", action="store_true",
                   help="terrain cases' boards magnified by the robot's length scale (x1.87 on G1)")  # fmt: skip
    p.add_argument("--swing-starts", type=list_type("swing-starts", 0.0), metavar="T,...",
                   help="swing pushes' earliest onsets [s], a stride each (default: 3.0,3.6,4.2,4.8)")  # fmt: skip
    p.add_argument("--estimator", choices=("truth", "kf", "both"), default="truth",
                   help="base state: truth, kf, or both side by side (default: truth)")  # fmt: skip
    p.add_argument("--noise-seeds", type=list_type("noise-seeds", 0.0), metavar="N,...",
                   help="sensor-noise seeds of the kf runs (default: 0)")  # fmt: skip
    p.add_argument("--robot", default="bruce", help="robot name (default: bruce)")
    _add_executor_options(p, "run")
    p.add_argument("--out", metavar="DIR", help="output directory (default: runs/battery-<time>)")
    p.set_defaults(func=cmd_battery)

    p = sub.add_parser(
        "view",
        parents=[common],
        help="a Rerun recording of a finished run (3-D robot, feet, CoM, DCM, footholds, forces, series)",
        description="Build RUN_DIR/recording.rrd from a run's log.csv, summary.json and config.json "
        "(momentum_wbc.sim.view; extra [viz]); open it with `rerun RUN_DIR/recording.rrd`.",
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="output directory of `momentum-wbc sim`")
    p.add_argument("--out", metavar="FILE", help="recording file (default: RUN_DIR/recording.rrd)")
    p.add_argument("--stride", type=positive_int, default=5, metavar="N",
                   help="3-D poses every N control ticks (default: 5, 100 Hz); the series have every tick")  # fmt: skip
    p.set_defaults(func=cmd_view)

    p = sub.add_parser(
        "bench",
        parents=[common],
        help="per-stage timing of one control tick",
        description="Time the controller's stages (model, observer, planner, WBC build, QP).",
    )
    p.add_argument("--robot", default="bruce", help="robot name (default: bruce)")
    p.add_argument("--solver", default="daqp", help="QP backend (default: daqp)")
    p.add_argument("--ticks", type=positive_int, default=2000, metavar="N", help="ticks to time (default: 2000)")
    p.add_argument(
        "--drive",
        default="auto",
        choices=("auto", "closed_loop", "replay", "synthetic"),
        help="closed_loop: MuJoCo between ticks; replay: the closed loop's inputs replayed to the controller "
        "alone; synthetic: noisy stand states (robots without an MJCF); auto (default): closed loop if possible",
    )
    p.add_argument("--out", metavar="FILE", help="write the JSON result here")
    p.set_defaults(func=cmd_bench)
    return parser


# ---------------------------------------------------------------------------------------------- helpers
def default_out(*parts: str) -> Path:
    """``runs/<parts joined by ->-<timestamp>``, with a numeric suffix if that directory exists."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    base = Path("runs") / "-".join((*parts, stamp))
    path, k = base, 2
    while path.exists():
        path, k = base.with_name(f"{base.name}-{k}"), k + 1
    return path


def build_config(args: argparse.Namespace, controller: str):
    """The :class:`~momentum_wbc.sim.scenarios.ScenarioConfig` of ``args``: scenario defaults, overridden.

    Raises:
        InputError: bad option values.
        NotAvailable: ``--estimator kf`` while ScenarioConfig has no ``estimator`` field.
    """
    from .scenarios import ScenarioConfig, scenario_defaults, with_push
    from .terrain import TerrainConfig

    overrides: dict = {"controller": controller, "robot": args.robot, "seed": args.seed}
    if args.duration is not None:
        overrides["duration"] = args.duration
    if args.command is not None:
        overrides["command"] = args.command
    if "estimator" in {f.name for f in dataclasses.fields(ScenarioConfig)}:
        overrides["estimator"] = args.estimator
    elif args.estimator != "truth":
        raise NotAvailable(f"estimator {args.estimator} not available yet (ScenarioConfig has no estimator field)")
    cfg = scenario_defaults(args.scenario, **overrides)
    push_kw = {
        key: val
        for key, val in (
            ("force", args.push_force),
            ("body", args.push_body),
            ("start", args.push_start),
            ("duration", args.push_duration),
            ("scale_with_weight", False if getattr(args, "push_absolute", False) else None),
        )
        if val is not None
    }
    if push_kw:
        if cfg.push is None:
            LOGGER.info("scenario %s has no push: adding one with %s", args.scenario, push_kw)
        cfg = with_push(cfg, **push_kw)
    if args.terrain_height is not None:
        if args.terrain_height == 0:
            cfg = dataclasses.replace(cfg, terrain=None)
        elif cfg.terrain is None:
            cfg = dataclasses.replace(cfg, terrain=TerrainConfig(heights=(args.terrain_height,)))
        else:
            cfg = dataclasses.replace(cfg, terrain=dataclasses.replace(cfg.terrain, heights=(args.terrain_height,)))
    if getattr(args, "terrain_scaled", False):
        if cfg.terrain is None:
            LOGGER.warning("--terrain-scaled without terrain: nothing to scale")
        else:
            cfg = dataclasses.replace(cfg, terrain=dataclasses.replace(cfg.terrain, scale_with_robot=True))
    if cfg.push is not None and cfg.push.start >= cfg.duration:
        LOGGER.warning("the push starts at %.2f s, after the run ends (%.2f s): no push", cfg.push.start, cfg.duration)
    return cfg


def _check_robot(name: str) -> None:
    """Fail early (in this process) on an unknown robot name."""
    from .. import load_robot

    load_robot(name)


def _progress(args: argparse.Namespace, label: str):
    from .progress import ProgressBar

    return ProgressBar(label=label, enabled=False if args.quiet else None)


def _fmt(val, spec: str = ".3f") -> str:
    if val is None:
        return "-"
    if isinstance(val, bool):
        return "yes" if val else "no"
    if isinstance(val, float):
        return format(val, spec)
    return str(val)


def format_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A plain-text table with right-aligned columns (first column left-aligned)."""
    widths = [max(len(str(h)), *(len(str(r[j])) for r in rows)) for j, h in enumerate(headers)]

    def line(cells):
        return "  ".join(
            str(c).ljust(w) if j == 0 else str(c).rjust(w) for j, (c, w) in enumerate(zip(cells, widths, strict=True))
        )

    return "\n".join([line(headers), line(["-" * w for w in widths]), *(line(r) for r in rows)])


def _maybe_video(result, out_dir: Path) -> Path | None:
    """Render ``out_dir/video.mp4`` from ``result.log["qpos"]`` if the scenario logged it."""
    qpos = result.log.get("qpos")
    if qpos is None:
        LOGGER.warning("video needs qpos logging (run_scenario does not log 'qpos' yet): --video skipped")
        return None
    from .. import load_robot
    from .plant import MujocoPlant
    from .scenarios import scenario_boards
    from .video import render_states

    cfg = result.config
    robot = load_robot(cfg.robot)
    plant = MujocoPlant(robot, boards=scenario_boards(cfg, robot), timestep=cfg.physics_dt)
    t = np.asarray(result.log["t"])
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.002
    return render_states(plant, qpos, out_dir / "video.mp4", fps=30.0, dt=dt)


def run_to_dir(cfg, out_dir: Path, plots: bool, video: bool = False, progress=None):
    """Run one scenario and write its outputs into ``out_dir``.

    Returns:
        ``(summary_record, log)``.
    """
    from .io import summary_record, write_run
    from .scenarios import run_scenario

    result = run_scenario(cfg, progress=progress)
    write_run(result, out_dir)
    if plots:
        from .plots import plot_run

        plot_run(result.log, out_dir, result.summary)
    if video:
        _maybe_video(result, out_dir)
    return summary_record(result.summary), result.log


def _compare_job(job: tuple) -> tuple[dict, dict]:
    try:
        return run_to_dir(*job)
    except InputError as err:  # subclasses with custom __init__ do not unpickle across processes
        raise InputError(str(err)) from None


def _run_order_study(out: Path) -> int:
    if importlib.util.find_spec("momentum_wbc.sim.order") is None:
        raise NotAvailable("scenario observer-order not available yet (momentum_wbc.sim.order does not exist)")
    order = importlib.import_module("momentum_wbc.sim.order")
    result = order.run_order_study(out)
    print(order.format_table(result))
    print(f"wrote {out}")
    return EXIT_OK


def _jsonish(obj) -> str:
    import json

    from .io import to_jsonable

    try:
        return json.dumps(to_jsonable(obj), indent=2)
    except InputError:
        return repr(obj)


# ---------------------------------------------------------------------------------------------- commands
def cmd_sim(args: argparse.Namespace) -> int:
    """``momentum-wbc sim``: one run, outputs in ``--out``, the summary on stdout."""
    if args.scenario == "observer-order":
        return _run_order_study(Path(args.out) if args.out else default_out("observer-order"))
    cfg = build_config(args, args.controller)
    _check_rerun(args)
    out = Path(args.out) if args.out else default_out(args.scenario, args.controller)
    with _progress(args, f"{args.scenario}/{args.controller}") as bar:
        summary, _ = run_to_dir(cfg, out, plots=not args.no_plots, video=args.video, progress=bar)
    width = max(len(k) for k in summary)
    for key, val in summary.items():
        print(f"{key.ljust(width)}  {_fmt(val, '.6g')}")
    if args.rerun:
        from .view import build_recording

        print(f"wrote {build_recording(out)}")
    print(f"wrote {out}")
    return EXIT_OK


def _check_rerun(args: argparse.Namespace) -> None:
    """With ``--rerun``, fail before the run if rerun-sdk is not installed."""
    if getattr(args, "rerun", False) and importlib.util.find_spec("rerun") is None:
        raise InputError("--rerun needs rerun-sdk: pip install 'momentum-wbc[viz]'")


def cmd_view(args: argparse.Namespace) -> int:
    """``momentum-wbc view``: the Rerun recording of a finished run."""
    from .view import ViewConfig, build_recording

    path = build_recording(args.run_dir, args.out, ViewConfig(stride=args.stride))
    print(f"wrote {path}")
    return EXIT_OK


COMPARE_COLUMNS = (
    ("controller", "controller", "s"),
    ("fell", "fell", ""),
    ("fall_time_s", "fall time [s]", ".2f"),
    ("max_swing_foot_error_m", "max swing err [m]", ".4f"),
    ("max_com_lateral_dev_m", "max lat dev [m]", ".4f"),
    ("distance_m", "distance [m]", ".3f"),
    ("force_estimate_rmse_N", "F rmse [N]", ".3f"),
)


def compare_table(summaries: Sequence[dict]) -> str:
    """The compare table: fell, fall time, max swing-foot error, max lateral CoM deviation, distance, RMSE."""
    headers = [h for _, h, _ in COMPARE_COLUMNS]
    rows = [[_fmt(s[key], spec) for key, _, spec in COMPARE_COLUMNS] for s in summaries]
    return format_table(headers, rows)


def cmd_compare(args: argparse.Namespace) -> int:
    """``momentum-wbc compare``: each controller in parallel, a table, compare.json and a figure."""
    if args.scenario == "observer-order":
        raise InputError(
            "observer-order compares observer orders, not controllers: use `momentum-wbc sim observer-order`"
        )
    controllers = _controllers(args.controller)
    configs = [build_config(args, c) for c in controllers]
    _check_robot(args.robot)
    _check_rerun(args)
    out = Path(args.out) if args.out else default_out(args.scenario, "compare")
    # per-run figure sets are left to `sim`; compare draws one figure of all runs
    jobs = [(cfg, out / cfg.controller, False, args.video) for cfg in configs]

    from .io import write_compare
    from .sweep import parallel_map

    with _progress(args, f"compare {args.scenario}") as bar:
        bar(0.0, f"0/{len(jobs)} runs")
        results = parallel_map(_compare_job, jobs, jobs=args.jobs, on_done=lambda d, n: bar(d / n, f"{d}/{n} runs"))
    summaries = [s for s, _ in results]
    write_compare(summaries, out / "compare.json")
    if not args.no_plots:
        from .plots import plot_compare

        plot_compare(
            {s["controller"]: log for s, log in results},
            out / "compare.png",
            fall_times={s["controller"]: s["fall_time_s"] for s in summaries},
            title=f"{args.scenario}: controller comparison",
        )
    print(compare_table(summaries))
    if args.rerun:
        from .view import build_recording

        for s in summaries:
            print(f"wrote {build_recording(out / s['controller'])}")
    print(f"wrote {out}")
    return EXIT_OK


def sweep_table(result: dict) -> str:
    """Survived/total per controller and per force magnitude."""
    forces = sorted({c["force_N"] for c in result["cells"]})
    headers = ["controller", "survived", *(f"{f:g} N" for f in forces)]
    rows = []
    for ctrl, counts in result["survival"].items():
        row = [ctrl, f"{counts['survived']}/{counts['total']}"]
        for f in forces:
            sel = [c for c in result["cells"] if c["controller"] == ctrl and c["force_N"] == f]
            row.append(f"{sum(bool(c['survived']) for c in sel)}/{len(sel)}")
        rows.append(row)
    return format_table(headers, rows)


def _print_errors(rows: Sequence[dict]) -> None:
    """One line per cell that raised (the sweep's other cells are in the table)."""
    bad = [r for r in rows if "error" in r]
    if bad:
        print(f"{len(bad)} cells raised (see 'error' in sweep.json):")
        for r in bad:
            print(f"  {r['controller']} F={r['force_N']:g} p={r['phase_delay_s']:g} d={r['direction_deg']:g}: "
                  f"{r['error'].splitlines()[0]}")  # fmt: skip


def cmd_sweep(args: argparse.Namespace) -> int:
    """``momentum-wbc sweep``: the push grid, sweep.json, survival maps and a table."""
    from .sweep import SweepConfig, run_sweep, write_sweep

    cfg = SweepConfig(
        controllers=_controllers(args.controller),
        forces=args.forces,
        phases=args.phases,
        directions=args.directions,
        duration=args.duration,
        push_start=args.push_start,
        push_duration=args.push_duration,
        robot=args.robot,
        seed=args.seed,
    )
    cfg.validate()
    executor = _executor_config(args)
    _check_robot(args.robot)
    out = Path(args.out) if args.out else default_out("sweep")
    from .sweep import STREAM_NAME

    with _progress(args, "sweep") as bar:
        result = run_sweep(cfg, progress=bar, executor=executor, stream=out / STREAM_NAME, resume=args.resume)
    write_sweep(result, out, plots=not args.no_plots)
    print(sweep_table(result))
    _print_errors(result["cells"])
    print(f"wrote {out}")
    return EXIT_OK


def cmd_battery(args: argparse.Namespace) -> int:
    """``momentum-wbc battery``: every case for every controller, battery.json, battery.txt and the table."""
    from .battery import GROUPS, BatteryConfig, battery_table, run_battery, write_battery

    kw: dict = {"controllers": _controllers(args.controller), "robot": args.robot, "estimator": args.estimator,
                "groups": args.groups or GROUPS}  # fmt: skip
    if args.seeds is not None:
        kw["terrain_seeds"] = tuple(int(s) for s in args.seeds)
    if getattr(args, "terrain_scaled", False):
        kw["terrain_scale_with_robot"] = True
    if getattr(args, "noise_seeds", None) is not None:
        kw["noise_seeds"] = tuple(int(s) for s in args.noise_seeds)
    if getattr(args, "swing_starts", None) is not None:
        kw["swing_starts"] = tuple(float(s) for s in args.swing_starts)
    cfg = BatteryConfig.short(**kw) if args.short else BatteryConfig(**kw)
    cfg.validate()
    executor = _executor_config(args)
    _check_robot(args.robot)
    out = Path(args.out) if args.out else default_out("battery")
    from .battery import STREAM_NAME

    with _progress(args, "battery") as bar:
        result = run_battery(cfg, progress=bar, executor=executor, stream=out / STREAM_NAME, resume=args.resume)
    write_battery(result, out)
    print(battery_table(result))
    print(f"wrote {out}")
    return EXIT_OK


def bench_table(result: dict) -> str:
    """Median and 99th-percentile time per stage, in microseconds."""
    rows = [
        [stage, _fmt(1e6 * t["median_s"], ".1f"), _fmt(1e6 * t["p99_s"], ".1f")]
        for stage, t in result["stages"].items()
    ]
    head = (
        f"robot {result.get('robot')}, solver {result.get('solver')}, {result.get('ticks')} ticks, "
        f"{result.get('drive')} drive"
    )
    return head + "\n" + format_table(["stage", "median [us]", "p99 [us]"], rows)


def cmd_bench(args: argparse.Namespace) -> int:
    """``momentum-wbc bench``: ``momentum_wbc.bench.run_bench`` (if it exists), a table, optional JSON."""
    if importlib.util.find_spec("momentum_wbc.bench") is None:
        raise NotAvailable("bench not available yet (momentum_wbc.bench does not exist)")
    bench = importlib.import_module("momentum_wbc.bench")
    result = bench.run_bench(args.robot, args.solver, args.ticks, drive=args.drive)
    try:
        print(bench_table(result))
    except (KeyError, TypeError, AttributeError):
        print(_jsonish(result))
    if args.out:
        from .io import write_json

        write_json(result, args.out)
        print(f"wrote {args.out}")
    return EXIT_OK


# ---------------------------------------------------------------------------------------------- entry point
def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``momentum-wbc`` console script.

    Args:
        argv: arguments without the program name (default: ``sys.argv[1:]``).

    Returns:
        The exit status (argparse usage errors exit with status 2 through ``SystemExit``).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(format=f"{PROG}: %(levelname)s: %(message)s", stream=sys.stderr)
    logging.getLogger("momentum_wbc").setLevel(logging.INFO if args.verbose else logging.WARNING)
    try:
        return args.func(args)
    except NotAvailable as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return EXIT_NOT_AVAILABLE
    except InputError as err:
        print(f"{PROG} {args.command_name}: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
