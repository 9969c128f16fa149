"""The whole tick with every compiled kernel against the all-NumPy reference, fed the same closed-loop states."""

import numpy as np
import pytest

import momentum_wbc
from momentum_wbc._jit import jit_available
from momentum_wbc.controller import BipedController

pytestmark = pytest.mark.skipif(not jit_available(), reason="numba not installed or MOMENTUM_WBC_JIT=0")


# The reference controller is an open-loop copy: it gets the plant's states but its torques are not applied. Mode
# proposed with the seventh session's defaults (the CoM-wrench stance source, the force feed-forward and eq 33
# together) has an internal loop that a plant which does not respond leaves open: two NumPy copies whose inputs
# differ by 1e-14 part from about 0.9 s at x20 per 0.2 s (compensate_swing=False: no growth; the sixth session's
# compensation: none). So that case is compared over its first 550 ticks (2.7e-8 N m there) and the long run
# uses the sixth session's compensation, which exercises the same kernels (docs/walking_diagnosis.md, section 18).
# With the gait's touchdown on the encoders (``touchdown_height``, eighteenth session) that long run grows the same
# way from about 0.9 s, compiled against NumPy as two NumPy copies 1e-14 apart (9.3 and 19 N m at 1000 ticks,
# 1e-5 and 1.7e-5 at 700; without it 3.4e-7 and 1.6e-7), so it keeps the switches' touchdown (the code of that
# option is NumPy in both controllers); the 550-tick case runs the default. The loop runs through eq 41's PD as
# built (q_des one tick from the measured state): with kp_joint = kd_joint = 0 the two stay within 1.3e-6 N m
# over the 1000 ticks at the default touchdown (docs/walking_diagnosis.md, section 29).
CASES = {
    "proposed": (
        "proposed",
        {"force_feedforward": False, "stance_compensation_source": "leg", "touchdown_height": None},
        1000,
        300,
    ),
    "proposed-default": ("proposed", {}, 550, 200),
    "com": ("com", {}, 1000, 300),
}


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_tick_equals_numpy_tick(case):
    from momentum_wbc.controller import ControllerConfig
    from momentum_wbc.sim.plant import MujocoPlant

    mode, overrides, ticks, min_swing = CASES[case]
    fast_robot = momentum_wbc.load_robot("bruce")
    ref_robot = momentum_wbc.load_robot("bruce", jit=False)
    fast = BipedController(fast_robot, mode=mode, config=ControllerConfig(**overrides))
    ref = BipedController(ref_robot, mode=mode, config=ControllerConfig(**overrides), jit=False)
    assert fast._jit and fast_robot._jit and not ref._jit and not ref_robot._jit
    plant = MujocoPlant(fast_robot)
    plant.reset(fast_robot.stand_configuration())
    worst, n_swing = 0.0, 0
    for _ in range(ticks):
        t = plant.time
        q, v = plant.state()
        c = plant.contacts()
        for ctl in (fast, ref):
            if t >= 0.3 and not ctl.gait.walking:
                ctl.start_walking(t)
        if fast.gait.walking and fast.gait.stance_side == "left":
            plant.set_push(plant.foot_body_ids[0], np.array([3.0, 0.0, 0.0]))  # on the swing foot
        else:
            plant.clear_push()
        cmd = (0.2 * min(1.0, max(0.0, t - 0.3)), 0.0, 0.0)
        tau, _, _, info = fast.step(t, q, v, c, cmd)
        tau_ref, _, _, info_ref = ref.step(t, q, v, c, cmd)
        if info["phase"] != info_ref["phase"]:
            # A touchdown decided one tick apart (a step duration within rounding of a threshold): from here on
            # the two gaits differ by a tick, so the comparison ends.
            break
        worst = max(worst, float(np.abs(tau - tau_ref).max()))
        n_swing += info["phase"] != 0
        plant.step(tau, 2)
    print(f"{mode}: {n_swing} swing ticks compared, max |tau difference| {worst:.2e} N m")
    assert n_swing > min_swing
    # Rounding differences only (the condensed QP amplifies them by the conditioning of its eliminated block, and the
    # controller's internal states carry them from tick to tick). With the stiff swing task of issue #12 (kp 400,
    # W_sw 100) the tick is more sensitive: two NumPy controllers whose inputs differ by 1e-14 reach 3.6e-5 N m over
    # this run (3.1e-5 compiled vs NumPy; with the paper's swing gains 3.3e-8), hence 1e-4, not 1e-5.
    assert worst < 1e-4, worst
