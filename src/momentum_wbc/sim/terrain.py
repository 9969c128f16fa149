"""Seeded terrain of irregular wooden boards (paper sections 4.1.2 and 4.2.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import InputError
from .plant import Board


@dataclass
class TerrainConfig:
    """Irregular boards scattered on the walking path.

    Attributes:
        heights: board heights drawn uniformly from this set [m] (paper: 0.01; complex test: 0.005 and 0.01).
        x_range: along-track extent of the board field [m].
        y_range: cross-track extent [m].
        length_range: board length range (x) [m].
        width_range: board width range (y) [m].
        density: boards per square metre.
        max_yaw: boards are rotated by up to this yaw [rad].
        scale_with_robot: the lengths above are given for BRUCE (the paper's robot) and the layout is magnified
            by the robot's length scale (:attr:`momentum_wbc.tuning.RobotScale.lam`: 1 for BRUCE, 1.87 for G1):
            every board's height, size and position times ``lam``, the same number of boards, so that a seed
            gives BRUCE's layout of that seed, magnified (the density in boards per square metre divided by
            ``lam**2``), as :class:`~momentum_wbc.sim.scenarios.PushConfig` scales its force by the weight.
            False: metres as given (the real floor's 1 cm is 1 cm for any robot). Applied by
            :func:`~momentum_wbc.sim.scenarios.scenario_boards`; :func:`make_boards` takes the scale as an argument.
    """

    heights: tuple[float, ...] = (0.01,)
    x_range: tuple[float, float] = (0.4, 4.5)
    y_range: tuple[float, float] = (-0.35, 0.35)
    length_range: tuple[float, float] = (0.10, 0.30)
    width_range: tuple[float, float] = (0.08, 0.25)
    density: float = 6.0
    max_yaw: float = 0.5
    scale_with_robot: bool = False


def make_boards(config: TerrainConfig, seed: int = 0, length_scale: float = 1.0) -> list[Board]:
    """Random boards of the configured sizes; the same seed gives the same terrain.

    Args:
        config: the board field.
        seed: layout seed.
        length_scale: every length of the drawn layout (board heights, sizes and positions) is multiplied by
            this; the boards drawn are the same for any scale.

    Raises:
        InputError: a non-positive height, density or length scale.
    """
    if any(h <= 0 for h in config.heights):
        raise InputError(f"heights={config.heights} must be > 0")
    if config.density <= 0:
        raise InputError(f"density={config.density} must be > 0")
    if not (np.isfinite(length_scale) and length_scale > 0):
        raise InputError(f"length_scale={length_scale} must be finite and > 0")
    rng = np.random.default_rng(seed)
    area = (config.x_range[1] - config.x_range[0]) * (config.y_range[1] - config.y_range[0])
    n = int(round(config.density * area))
    boards = []
    for _ in range(n):
        boards.append(
            Board(
                x=float(rng.uniform(*config.x_range)),
                y=float(rng.uniform(*config.y_range)),
                length=float(rng.uniform(*config.length_range)),
                width=float(rng.uniform(*config.width_range)),
                height=float(rng.choice(config.heights)),
                yaw=float(rng.uniform(-config.max_yaw, config.max_yaw)),
            )
        )
    if length_scale != 1.0:
        boards = [
            Board(x=b.x * length_scale, y=b.y * length_scale, length=b.length * length_scale,
                  width=b.width * length_scale, height=b.height * length_scale, yaw=b.yaw)
            for b in boards
        ]  # fmt: skip
    return boards
