"""The Rerun recording of a run, read back without a viewer: entities, time range, known values at known ticks."""

import datetime
import json

import numpy as np
import pytest
import rerun  # noqa: F401 - in [test]: a missing viewer library fails, it does not skip

from momentum_wbc.sim import cli
from momentum_wbc.sim import io as sim_io
from momentum_wbc.sim.view import read_recording


def seconds(td):
    return td / datetime.timedelta(seconds=1) if isinstance(td, datetime.timedelta) else td * 1e-9


@pytest.fixture(scope="module")
def swing_push_run(tmp_path_factory):
    """A swing-push run through the push and the recording `sim --rerun` wrote.

    The push starts at the pushed foot's first lift-off after 3.0 s: 3.38 s since the DCM start of the eighth
    session (3.0 s before), so the run lasts 3.7 s.
    """
    out = tmp_path_factory.mktemp("view") / "sp"
    rc = cli.main(["sim", "swing-push", "--duration", "3.7", "--no-plots", "-q", "--rerun", "--out", str(out)])
    assert rc == 0
    return out, sim_io.read_log_csv(out / "log.csv"), read_recording(out / "recording.rrd")


def test_recording_has_the_robot_the_points_the_arrows_and_the_series(swing_push_run):
    out, log, rec = swing_push_run
    for ent in ("/world/robot/base_link/geom_1", "/world/robot/ankle_pitch_link_r/right_toe", "/world/feet",
                "/world/com", "/world/dcm", "/world/foothold", "/world/push/applied", "/world/push/estimate",
                "/series/swing_err", "/series/push_force/x", "/series/f_hat/x", "/series/tau/knee_pitch_r",
                "/series/touch_force/0"):  # fmt: skip
        assert ent in rec, ent
    assert json.loads((out / "config.json").read_text())["push"]["body"] == "swing_foot"


def test_time_range_and_a_series_value_at_a_known_tick(swing_push_run):
    _, log, rec = swing_push_run
    s = rec["/series/swing_err"]
    times = np.array([seconds(v) for v in s["sim_time"]])
    assert s["tick"][0] == 0 and s["tick"][-1] == len(log["t"]) - 1
    assert times[0] == pytest.approx(log["t"][0], abs=1e-6) and times[-1] == pytest.approx(log["t"][-1], abs=1e-6)
    k = int(np.flatnonzero(np.isfinite(log["swing_err"]))[100])
    row = s["tick"].index(k)
    assert s["Scalars:scalars"][row][0] == log["swing_err"][k]  # float64 kept as logged


def test_base_pose_and_push_arrow_at_known_ticks(swing_push_run):
    out, log, rec = swing_push_run
    base = rec["/world/robot/base_link/geom_1"]
    # the base box at a known tick, from the free joint's qpos alone (not through MuJoCo): p + R(q) geom_pos
    from momentum_wbc import load_robot
    from momentum_wbc.sim.plant import MujocoPlant

    model = MujocoPlant(load_robot("bruce")).model
    k = 500  # 3-D every 5 ticks: tick 500 is drawn
    row = base["tick"].index(k)
    q = np.array([log[f"qpos_{j}"][k] for j in range(7)])
    w, x, y, z = q[3:7] / np.linalg.norm(q[3:7])
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])  # fmt: skip
    expected = q[:3] + R @ model.geom_pos[1]
    np.testing.assert_allclose(base["Transform3D:translation"][row][0], expected, atol=1e-5)
    # the applied push: drawn exactly while it is on, as force / (N per m), at the right foot
    arrows = rec["/world/push/applied"]
    on = [t for t, v in zip(arrows["tick"], arrows["Arrows3D:vectors"], strict=True) if v]
    assert on and all(log["push_on"][t] > 0.5 for t in on)
    t_on = on[len(on) // 2]
    vec = np.array(arrows["Arrows3D:vectors"][arrows["tick"].index(t_on)][0])
    force = np.array([log[f"push_force_{j}"][t_on] for j in range(3)])
    assert np.linalg.norm(vec) == pytest.approx(0.25, rel=1e-3)  # the largest push is 0.25 m long
    np.testing.assert_allclose(vec / np.linalg.norm(vec), force / np.linalg.norm(force), atol=1e-6)
    origin = np.array(arrows["Arrows3D:origins"][arrows["tick"].index(t_on)][0])
    foot = np.array([log[f"foot_r_{j}"][t_on] for j in range(3)])
    assert np.linalg.norm(origin - foot) < 0.05


def test_view_rejects_a_directory_that_is_not_a_run(tmp_path, capsys):
    assert cli.main(["view", str(tmp_path)]) == cli.EXIT_BAD_INPUT
    assert "not a run directory" in capsys.readouterr().err
