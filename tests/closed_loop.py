"""The closed-loop BRUCE walk with swing-foot pushes that the compiled-vs-NumPy tests mirror their stages on."""

from __future__ import annotations

import numpy as np


def walk_with_swing_push(ctl, ticks: int, push_until: float, base_push: tuple | None = None) -> None:
    """Run ``ctl`` in MuJoCo for ``ticks`` control ticks (2 physics steps each).

    Stand, walk from 0.3 s with the command ramped to 0.2 m/s over 1 s, and push the right foot with
    (3, 1, 0) N during every left-stance (right swing) phase before ``push_until`` [s]; ``base_push`` =
    ``(t_start, t_end, force)`` adds a push on the base.
    """
    from momentum_wbc.sim.plant import MujocoPlant

    plant = MujocoPlant(ctl.robot)
    plant.reset(ctl.robot.stand_configuration())
    for _ in range(ticks):
        t = plant.time
        q, v = plant.state()
        if t >= 0.3 and not ctl.gait.walking:
            ctl.start_walking(t)
        if base_push is not None and base_push[0] <= t < base_push[1]:
            plant.set_push(plant.base_body_id, np.asarray(base_push[2], dtype=float))
        elif ctl.gait.walking and ctl.gait.stance_side == "left" and t < push_until:
            plant.set_push(plant.foot_body_ids[0], np.array([3.0, 1.0, 0.0]))  # on the right (swing) foot
        else:
            plant.clear_push()
        cmd = (0.2 * min(1.0, max(0.0, t - 0.3)), 0.0, 0.0)
        tau, _, _, _ = ctl.step(t, q, v, plant.contacts(), cmd)
        plant.step(tau, 2)
