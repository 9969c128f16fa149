"""A 3-D recording of a finished run for the Rerun viewer (``momentum-wbc view RUN_DIR``, ``sim --rerun``).

Built from the run's files only: ``log.csv`` (one row per control tick, :mod:`momentum_wbc.sim.io`),
``summary.json`` and ``config.json`` (robot, push, terrain). The MuJoCo scene is rebuilt from the robot's name and
the terrain, and every geom is posed from the logged ``qpos`` by ``mj_kinematics``. Entities, on the timelines
``sim_time`` (simulated time) and ``tick`` (control tick, 500 Hz):

* ``world/robot/<body>/<geom>``: the robot's geoms (boxes, capsules, cylinders, spheres, meshes), every ``stride``
  ticks; ``world/terrain``: the boards (static);
* ``world/feet`` (right, left), ``world/com``, ``world/dcm`` and ``world/foothold`` (the planned foothold) at
  ground height, ``world/swing_ref``: points;
* ``world/push/applied`` and ``world/push/estimate``: the applied push and the observer's estimate (``f_hat``) as
  arrows at the pushed point, the largest push ``arrow_length`` long;
* ``series/...``: the time series (swing error, push and estimated forces, CoM, DCM, torques per joint,
  contact forces, QP status, gait phase), every tick.

Needs the ``[viz]`` extra (``rerun-sdk``). Open the file with the viewer: ``rerun RUN_DIR/recording.rrd``.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import InputError
from .io import read_json, read_log_csv

LOGGER = logging.getLogger(__name__)

VIZ_EXTRA = "momentum-wbc[viz]"
RECORDING_NAME = "recording.rrd"
APPLICATION_ID = "momentum-wbc"
TIMELINE = "sim_time"


@dataclass
class ViewConfig:
    """What goes into the recording.

    Attributes:
        stride: the 3-D entities every ``stride`` control ticks (5: 100 Hz); the series have every tick.
        arrow_length: length of the largest applied push's arrow [m]; the estimate is drawn on the same scale.
        arrow_n_per_m: fixed arrow scale [N per m] instead (None: from ``arrow_length``).
    """

    stride: int = 5
    arrow_length: float = 0.25
    arrow_n_per_m: float | None = None

    def validate(self) -> None:
        """Raise :class:`InputError` on a stride < 1 or a non-positive arrow scale."""
        if self.stride < 1:
            raise InputError(f"stride={self.stride} must be >= 1")
        if not (math.isfinite(self.arrow_length) and self.arrow_length > 0):
            raise InputError(f"arrow_length={self.arrow_length} must be finite and > 0")
        if self.arrow_n_per_m is not None and not (self.arrow_n_per_m > 0):
            raise InputError(f"arrow_n_per_m={self.arrow_n_per_m} must be > 0")


def _rerun():
    try:
        import rerun
    except ImportError as err:
        raise InputError(f"the 3-D view needs rerun-sdk: pip install '{VIZ_EXTRA}'") from err
    return rerun


def stack(columns: dict[str, np.ndarray], key: str) -> np.ndarray | None:
    """The ``(n, k)`` array of the flattened columns ``key_0 .. key_{k-1}`` (``key`` alone: ``(n, 1)``)."""
    if key in columns:
        return np.asarray(columns[key])[:, None]
    parts = []
    while f"{key}_{len(parts)}" in columns:
        parts.append(columns[f"{key}_{len(parts)}"])
    return np.column_stack(parts) if parts else None


def load_run(run_dir: str | os.PathLike) -> tuple[dict, dict, dict[str, np.ndarray]]:
    """``(config, summary, log columns)`` of a run directory.

    Raises:
        InputError: no ``log.csv`` or ``summary.json`` in ``run_dir``, or a log without ``qpos``.
    """
    run = Path(run_dir)
    for name in ("log.csv", "summary.json"):
        if not (run / name).exists():
            raise InputError(f"{run} has no {name}: not a run directory of `momentum-wbc sim`")
    summary = read_json(run / "summary.json")
    config = read_json(run / "config.json") if (run / "config.json").exists() else {}
    if not config:
        LOGGER.warning("%s has no config.json (an older run): no terrain, the push drawn at the swing foot", run)
        config = {"robot": summary["robot"], "seed": summary["seed"], "scenario": summary["scenario"]}
    cols = read_log_csv(run / "log.csv")
    if "qpos_0" not in cols:
        raise InputError(f"{run}/log.csv has no qpos columns: the robot cannot be posed")
    return config, summary, cols


def build_plant(config: dict):
    """The run's :class:`~momentum_wbc.sim.plant.MujocoPlant`: its robot and its boards."""
    from .. import load_robot
    from .plant import MujocoPlant
    from .scenarios import terrain_boards
    from .terrain import TerrainConfig

    robot = load_robot(config["robot"])
    terrain = config.get("terrain")
    boards = None
    if terrain:
        tcfg = TerrainConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in terrain.items()})
        boards = terrain_boards(tcfg, int(config.get("seed", 0)), robot)
    return MujocoPlant(robot, boards=boards, timestep=float(config.get("physics_dt", 0.001)))


def _geom_archetype(rr, model, g: int):
    """The Rerun archetype of MuJoCo geom ``g`` in its own frame (None for planes and unknown types)."""
    import mujoco

    kind, size = int(model.geom_type[g]), model.geom_size[g]
    color = (np.clip(model.geom_rgba[g], 0, 1) * 255).astype(np.uint8)
    solid = rr.components.FillMode.Solid
    T = mujoco.mjtGeom
    if kind == T.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[color], fill_mode=solid)
    if kind == T.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode=solid)
    if kind == T.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[color], fill_mode=solid)
    if kind == T.mjGEOM_CAPSULE:  # MuJoCo: centred on the origin along z; Rerun: from the origin along +z
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=[color])
    if kind == T.mjGEOM_CYLINDER:
        return rr.Cylinders3D(
            lengths=[2 * size[1]], radii=[size[0]], centers=[[0, 0, 0]], colors=[color], fill_mode=solid
        )
    if kind == T.mjGEOM_MESH:
        m = int(model.geom_dataid[g])
        v0, nv = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
        f0, nf = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
        return rr.Mesh3D(
            vertex_positions=model.mesh_vert[v0 : v0 + nv],
            triangle_indices=model.mesh_face[f0 : f0 + nf],
            albedo_factor=color,
        )
    return None


def _quat_xyzw(xmat: np.ndarray) -> np.ndarray:
    import mujoco

    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(xmat, dtype=float).reshape(9))
    return np.array([q[1], q[2], q[3], q[0]])


def geom_poses(plant, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World poses of every geom at every row of ``qpos``, and the world pose of every body's origin.

    Returns:
        ``(pos (n, ngeom, 3), quat_xyzw (n, ngeom, 4), body_pos (n, nbody, 3))``.
    """
    import mujoco

    model, data = plant.model, plant.data
    n = len(qpos)
    pos = np.empty((n, model.ngeom, 3))
    quat = np.empty((n, model.ngeom, 4))
    body = np.empty((n, model.nbody, 3))
    for k in range(n):
        data.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, data)
        pos[k] = data.geom_xpos
        body[k] = data.xpos
        for g in range(model.ngeom):
            quat[k, g] = _quat_xyzw(data.geom_xmat[g].reshape(3, 3))
    return pos, quat, body


def _name(model, kind, i: int, fallback: str) -> str:
    import mujoco

    return mujoco.mj_id2name(model, kind, i) or fallback


def push_points(plant, config: dict, cols: dict[str, np.ndarray], rows: np.ndarray) -> np.ndarray:
    """World point of the push at ``rows``: the right foot's contact centre (a swing-foot push) or the base.

    The same point as :meth:`MujocoPlant.push_point_world` during the run, from the logged ``qpos``.
    """
    import mujoco

    robot = plant.robot
    body = (config.get("push") or {}).get("body", "swing_foot")
    model, data = plant.model, plant.data
    qpos = stack(cols, "qpos")[rows]
    out = np.empty((len(rows), 3))
    if body == "torso":
        bid, local = plant.base_body_id, np.zeros(3)
    else:
        bid = plant.foot_body_ids[0]
        local = np.mean([cp.offset for cp in robot.config.contact_points if cp.foot == "right"], axis=0)
    for j, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out[j] = data.xpos[bid] + data.xmat[bid].reshape(3, 3) @ local
    return out


def _series(cols: dict[str, np.ndarray], joint_names) -> dict[str, np.ndarray]:
    """Entity path -> per-tick values of the time series."""
    out: dict[str, np.ndarray] = {}
    for key in ("swing_err", "phase", "stance", "qp_ok", "push_on", "T"):
        if key in cols:
            out[f"series/{key}"] = np.asarray(cols[key])
    for key, names in (
        ("push_force", "xyz"),
        ("f_hat", "xyz"),
        ("f_hat_swing", "xyz"),
        ("com", "xyz"),
        ("vcom", "xyz"),
        ("dcm", "xy"),
        ("target", "xy"),
        ("base_rpy", ("roll", "pitch", "yaw")),
    ):
        arr = stack(cols, key)
        if arr is not None:
            for j, name in enumerate(names[: arr.shape[1]]):
                out[f"series/{key}/{name}"] = arr[:, j]
    tau = stack(cols, "tau")
    if tau is not None:
        for j in range(tau.shape[1]):
            out[f"series/tau/{joint_names[j] if j < len(joint_names) else j}"] = tau[:, j]
    for key in ("touch_force", "wbc_fz"):
        arr = stack(cols, key)
        if arr is not None:
            for j in range(arr.shape[1]):
                out[f"series/{key}/{j}"] = arr[:, j]
    return out


def _blueprint():
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="robot"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="series/swing_err", name="swing-foot error [m]"),
                rrb.TimeSeriesView(
                    origin="series", contents=["series/push_force/**", "series/f_hat/**"], name="push and estimate [N]"
                ),
                rrb.TimeSeriesView(origin="series/tau", name="joint torques [N m]"),
                rrb.TimeSeriesView(origin="series/touch_force", name="contact forces [N]"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def build_recording(
    run_dir: str | os.PathLike, out: str | os.PathLike | None = None, config: ViewConfig | None = None
) -> Path:
    """Write the Rerun recording of the run in ``run_dir`` (default: ``run_dir/recording.rrd``).

    Raises:
        InputError: not a run directory, no ``qpos`` in its log, a bad ``config``, or rerun-sdk missing.
    """
    config = config or ViewConfig()
    config.validate()
    rr = _rerun()
    import mujoco

    run_cfg, summary, cols = load_run(run_dir)
    path = Path(out) if out is not None else Path(run_dir) / RECORDING_NAME
    path.parent.mkdir(parents=True, exist_ok=True)
    plant = build_plant(run_cfg)
    model = plant.model
    t = np.asarray(cols["t"])
    n = len(t)
    ticks = np.arange(n)
    sub = np.arange(0, n, config.stride)
    if n and sub[-1] != n - 1:
        sub = np.append(sub, n - 1)  # the last tick (the fall) is always drawn

    def index(rows):
        return [rr.TimeColumn(TIMELINE, duration=t[rows]), rr.TimeColumn("tick", sequence=ticks[rows])]

    rec = rr.RecordingStream(APPLICATION_ID, recording_id=f"{summary['scenario']}-{summary['controller']}")
    rec.save(path, default_blueprint=_blueprint())
    try:
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("run", rr.TextDocument("\n".join(f"{k}: {v}" for k, v in summary.items())), static=True)
        # --- the geoms: the world's (terrain) static, the robot's posed at every stride-th tick
        pos, quat, _ = geom_poses(plant, stack(cols, "qpos")[sub])
        for g in range(model.ngeom):
            shape = _geom_archetype(rr, model, g)
            if shape is None:
                continue
            b = int(model.geom_bodyid[g])
            if b == 0:
                ent = f"world/terrain/{_name(model, mujoco.mjtObj.mjOBJ_GEOM, g, f'geom_{g}')}"
                w, x, y, z = model.geom_quat[g]  # a world geom's pose is its model pose
                rec.log(ent, rr.Transform3D(translation=model.geom_pos[g], quaternion=[x, y, z, w]), static=True)
            else:
                body = _name(model, mujoco.mjtObj.mjOBJ_BODY, b, f"body_{b}")
                ent = f"world/robot/{body}/{_name(model, mujoco.mjtObj.mjOBJ_GEOM, g, f'geom_{g}')}"
                rec.send_columns(
                    ent,
                    indexes=index(sub),
                    columns=rr.Transform3D.columns(translation=pos[:, g], quaternion=quat[:, g]),
                )
            rec.log(ent, shape, static=True)
        # --- points
        feet = np.stack([stack(cols, "foot_r")[sub], stack(cols, "foot_l")[sub]], axis=1)
        rec.log("world/feet", rr.Points3D.from_fields(radii=0.012, colors=[[40, 110, 255], [255, 140, 0]]), static=True)
        rec.send_columns(
            "world/feet",
            indexes=index(sub),
            columns=rr.Points3D.columns(positions=feet.reshape(-1, 3)).partition([2] * len(sub)),
        )
        ground = np.zeros((len(sub), 1))
        for ent, key, color, radius in (
            ("world/com", "com", [220, 30, 30], 0.015),
            ("world/dcm", "dcm", [150, 40, 200], 0.012),
            ("world/foothold", "target", [20, 170, 60], 0.015),
            ("world/swing_ref", "swing_ref", [120, 120, 120], 0.006),
        ):
            arr = stack(cols, key)
            if arr is None:
                continue
            arr = arr[sub]
            if arr.shape[1] == 2:
                arr = np.hstack([arr, ground])  # the DCM and the foothold on the ground plane
            ok = np.isfinite(arr).all(axis=1)
            rec.log(ent, rr.Points3D.from_fields(radii=radius, colors=[color]), static=True)
            rec.send_columns(
                ent, indexes=index(sub), columns=rr.Points3D.columns(positions=arr[ok]).partition(ok.astype(int))
            )
        # --- the push and the observer's estimate, as arrows at the pushed point
        force, f_hat = stack(cols, "push_force"), stack(cols, "f_hat")
        if force is not None:
            on = np.asarray(cols.get("push_on", np.linalg.norm(force, axis=1) > 0))[sub] > 0.5
            fmax = float(np.nanmax(np.linalg.norm(force, axis=1))) if n else 0.0
            n_per_m = config.arrow_n_per_m or (fmax / config.arrow_length if fmax > 0 else 20.0)
            origin = push_points(plant, run_cfg, cols, sub)
            rec.log("world/push", rr.TextDocument(f"arrows: {n_per_m:.4g} N per m"), static=True)
            for ent, arr, show, color in (
                ("world/push/applied", force[sub], on, [230, 30, 30]),
                ("world/push/estimate", None if f_hat is None else f_hat[sub], None, [30, 170, 230]),
            ):
                if arr is None:
                    continue
                show = np.isfinite(arr).all(axis=1) if show is None else show & np.isfinite(arr).all(axis=1)
                rec.log(ent, rr.Arrows3D.from_fields(colors=[color], radii=0.006), static=True)
                rec.send_columns(
                    ent,
                    indexes=index(sub),
                    columns=rr.Arrows3D.columns(origins=origin[show], vectors=arr[show] / n_per_m).partition(
                        show.astype(int)
                    ),
                )
        # --- the time series, every tick
        for ent, vals in _series(cols, plant.robot.joint_names).items():
            rec.send_columns(ent, indexes=index(ticks), columns=rr.Scalars.columns(scalars=vals))
    finally:
        rec.flush()
        rec.disconnect()
    LOGGER.info("wrote %s (%d ticks, 3-D every %d)", path, n, config.stride)
    return path


def read_recording(path: str | os.PathLike) -> dict[str, dict[str, list]]:
    """Entity path -> column -> values of a recording (static entities too), for checks without a viewer.

    Columns are the chunks' Arrow columns (``sim_time``, ``tick``, ``Scalars:scalars``, ``Transform3D:translation``,
    ...), the chunks of one entity concatenated in file order.
    """
    _rerun()
    from rerun.chunk import RrdReader

    out: dict[str, dict[str, list]] = {}
    for chunk in RrdReader(path).stream().to_chunks():
        data = chunk.to_record_batch().to_pydict()
        ent = out.setdefault(chunk.entity_path, {})
        for name, vals in data.items():
            if name != "rerun.controls.RowId":
                ent.setdefault(name, []).extend(vals)
    return out


__all__ = [
    "RECORDING_NAME",
    "TIMELINE",
    "VIZ_EXTRA",
    "ViewConfig",
    "build_plant",
    "build_recording",
    "geom_poses",
    "load_run",
    "push_points",
    "read_recording",
    "stack",
]
