"""Offscreen replay of logged MuJoCo states to MP4 (imageio's ffmpeg plugin) or, without it, GIF.

Rendering is offscreen with ``MUJOCO_GL=egl`` (software Mesa works; ``osmesa`` does not). The variable must be
set before mujoco is imported: importing this module sets it if unset, and the CLI sets it first thing.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import numpy as np

from ..exceptions import InputError, WbcError

if "mujoco" not in sys.modules:
    os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

LOGGER = logging.getLogger(__name__)


class RenderError(WbcError):
    """Offscreen rendering is not possible in this process (no OpenGL context)."""


def _load_model(model) -> mujoco.MjModel:
    if isinstance(model, mujoco.MjModel):
        return model
    inner = getattr(model, "model", None)  # a MujocoPlant
    if isinstance(inner, mujoco.MjModel):
        return inner
    path = Path(os.fspath(model))
    if not path.is_file():
        raise InputError(f"model={model!r} is neither an MjModel, a plant nor an existing MJCF file")
    return mujoco.MjModel.from_xml_path(str(path))


def frame_indices(n_states: int, dt: float, fps: float) -> np.ndarray:
    """Indices of the states shown at ``fps`` frames per second when states are ``dt`` seconds apart."""
    if n_states <= 0:
        return np.zeros(0, dtype=int)
    duration = (n_states - 1) * dt
    times = np.arange(0.0, duration + 0.5 * dt, 1.0 / fps)
    return np.unique(np.clip(np.round(times / dt).astype(int), 0, n_states - 1))


def _write_frames(frames: list[np.ndarray], out_path: Path, fps: float) -> Path:
    """MP4 through imageio-ffmpeg if present, else a GIF next to ``out_path`` (pillow)."""
    import imageio.v2 as imageio

    if out_path.suffix.lower() != ".gif":
        try:
            import imageio_ffmpeg  # noqa: F401

            imageio.mimsave(out_path, frames, fps=fps, macro_block_size=1)
            return out_path
        except ImportError:
            LOGGER.warning("imageio's ffmpeg plugin is not installed (pip install imageio[ffmpeg]): writing a GIF")
        out_path = out_path.with_suffix(".gif")
    imageio.mimsave(out_path, frames, duration=1000.0 / fps, loop=0)
    return out_path


def render_states(
    model,
    qpos: np.ndarray,
    out_path: str | os.PathLike,
    fps: float = 30.0,
    dt: float = 0.002,
    width: int = 480,
    height: int = 360,
    distance: float = 1.6,
    azimuth: float = 120.0,
    elevation: float = -15.0,
) -> Path:
    """Render logged generalized positions to a video, with a camera that follows the floating base.

    Args:
        model: an ``mujoco.MjModel``, an object with a ``.model`` MjModel (``MujocoPlant``; keeps its terrain)
            or the path of an MJCF file.
        qpos: ``(n, model.nq)`` MuJoCo generalized positions (base position, wxyz quaternion, joints), one
            row per logged tick.
        out_path: ``.mp4`` (falls back to ``.gif`` without the ffmpeg plugin) or ``.gif``.
        fps: video frame rate [1/s]; states are resampled to it.
        dt: time between consecutive ``qpos`` rows [s] (the control tick).
        width: image width [px].
        height: image height [px].
        distance: camera distance from the base [m].
        azimuth: camera azimuth [deg].
        elevation: camera elevation [deg].

    Returns:
        The written file (its suffix tells MP4 from GIF).

    Raises:
        InputError: ``qpos`` of the wrong shape, non-positive ``fps``/``dt``.
        RenderError: no offscreen OpenGL context (``MUJOCO_GL`` unset when mujoco was imported, or no EGL).
    """
    mj_model = _load_model(model)
    qpos = np.asarray(qpos, dtype=float)
    if qpos.ndim != 2 or qpos.shape[1] != mj_model.nq or qpos.shape[0] == 0:
        raise InputError(f"qpos has shape {qpos.shape} but should be (n > 0, {mj_model.nq})")
    if not (fps > 0 and dt > 0):
        raise InputError(f"fps={fps} and dt={dt} must be > 0")
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    data = mujoco.MjData(mj_model)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    idx = frame_indices(qpos.shape[0], dt, fps)
    frames = []
    try:
        renderer = mujoco.Renderer(mj_model, height=height, width=width)
    except Exception as err:  # mujoco raises FatalError / RuntimeError without a GL platform
        raise RenderError(
            f"offscreen rendering failed ({err}); MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}: "
            "set MUJOCO_GL=egl before mujoco is first imported"
        ) from err
    try:
        for k in idx:
            if not np.isfinite(qpos[k]).all():
                continue
            data.qpos[:] = qpos[k]
            mujoco.mj_forward(mj_model, data)
            cam.lookat[:] = [qpos[k, 0], qpos[k, 1], 0.6 * qpos[k, 2]]  # base x, y; mid-height of the robot
            renderer.update_scene(data, camera=cam)
            frames.append(renderer.render().copy())
    finally:
        renderer.close()
    if not frames:
        raise InputError("qpos has no finite rows to render")
    path = _write_frames(frames, out_path, fps)
    LOGGER.info("video: %d frames at %g fps -> %s", len(frames), fps, path)
    return path


__all__ = ["RenderError", "frame_indices", "render_states"]
