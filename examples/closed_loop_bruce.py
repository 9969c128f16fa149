"""BRUCE walking in MuJoCo under the proposed controller, written as a user's own loop.

The controller never sees MuJoCo: it takes Pinocchio-convention ``(q, v)``, one boolean per contact point and a
velocity command, and returns joint torques. Swap ``MujocoPlant`` for your robot's drivers and state estimator.

Run: ``python examples/closed_loop_bruce.py`` (about 10 s of wall time for 5 s simulated).
"""

import logging

import numpy as np

import momentum_wbc
from momentum_wbc import BipedController
from momentum_wbc.sim.plant import MujocoPlant

logging.basicConfig(level=logging.INFO)
LOG = logging.getLogger("closed_loop_bruce")


def main(seconds: float = 5.0) -> None:
    robot = momentum_wbc.load_robot("bruce")
    plant = MujocoPlant(robot)  # physics at 1 kHz
    plant.reset(robot.stand_configuration())
    ctl = BipedController(robot, mode="proposed")  # control at 500 Hz: two physics steps per tick
    for k in range(int(seconds / ctl.config.dt)):
        t = plant.time
        if t >= 0.5:
            ctl.start_walking(t)
        if abs(t - 2.5) < 1e-9:  # a 3 N forward push on the right foot for 0.2 s
            plant.set_push(plant.foot_body_ids[0], np.array([3.0, 0.0, 0.0]))
        if abs(t - 2.7) < 1e-9:
            plant.clear_push()
        q, v = plant.state()
        vx = 0.2 * min(1.0, max(0.0, t - 0.5))  # ramp the command in over 1 s
        tau, q_des, qd_des, info = ctl.step(t, q, v, plant.contacts(), command=(vx, 0.0, 0.0))
        plant.step(tau, 2)
        if k % 250 == 0:
            f_hat = info["observer"]["f_hat_swing"]
            LOG.info("t=%.2f s  CoM=%s  swing-foot force estimate=%s N", t, np.round(robot.com, 3), np.round(f_hat, 1))
    LOG.info("walked %.2f m, %d steps, %d QP failures", robot.com[0], ctl.gait.step_index, ctl.qp_failures)


if __name__ == "__main__":
    main()
