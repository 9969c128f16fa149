"""log.csv / summary.json / compare.json writers, plots, progress bar, sweep grid and video replay."""

import io
import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from momentum_wbc.exceptions import InputError
from momentum_wbc.sim import io as sim_io
from momentum_wbc.sim import plots
from momentum_wbc.sim.progress import ProgressBar
from momentum_wbc.sim.sweep import SweepConfig, parallel_map, push_vector, survival_counts


def _summary(**kw):
    base = {
        "scenario": "walk", "controller": "standard", "robot": "bruce", "seed": 0, "duration_s": 1.5,
        "fell": False, "fall_time_s": None, "distance_m": 0.2, "mean_speed_mps": 0.15,
        "max_swing_foot_error_m": 0.01, "max_com_lateral_dev_m": 0.05, "force_estimate_rmse_N": None,
        "force_estimate_settle_s": None, "qp_failures": 0, "ticks": 750, "tick_time_median_s": 1e-3,
        "tick_time_p99_s": 2e-3, "realtime_factor": 0.9,
    }  # fmt: skip
    base.update(kw)
    return base


def _log(n=400, dt=0.002, push=True, extra=False):
    """A synthetic run log with the scenario's keys (and a push between 0.3 and 0.5 s)."""
    t = np.arange(n) * dt
    com = np.column_stack([0.2 * t, 0.02 * np.sin(8 * t), 0.37 + 0 * t])
    push_on = ((t >= 0.3) & (t < 0.5)).astype(float) if push else np.zeros(n)
    force = np.outer(push_on, [5.0, 0.0, 0.0])
    log = {
        "t": t, "phase": (t % 0.2) / 0.2, "stance": (t // 0.2) % 2, "com": com, "com_ref": com + 0.001,
        "vcom": np.gradient(com, axis=0) / dt, "dcm": com[:, :2] + 0.01, "foot_r": com + [0.0, -0.07, -0.35],
        "foot_l": com + [0.0, 0.07, -0.35], "swing_ref": com + [0.0, 0.07, -0.33],
        "swing_err": np.where(t > 0.1, 0.01 + 0.005 * np.sin(20 * t), np.nan), "push_force": force,
        "push_on": push_on, "f_hat": force * (1 - np.exp(-(t - 0.3).clip(0) / 0.02))[:, None],
        "tau": np.zeros((n, 10)),
        "qp_ok": np.ones(n), "T": np.full(n, 0.2), "target": com[:, :2], "tick_s": np.full(n, 1e-3),
        "base_rpy": np.zeros((n, 3)),
    }  # fmt: skip
    if extra:
        log["lead_key"] = np.zeros((n, 2, 2))
    return log


# ------------------------------------------------------------------------------------------- summary / json
def test_summary_record_has_exactly_design_keys_in_order():
    rec = sim_io.summary_record({**_summary(), "extra_key": 1.0})
    assert tuple(rec) == sim_io.SUMMARY_KEYS
    assert set(sim_io.SUMMARY_TYPES) == set(sim_io.SUMMARY_KEYS)


def test_summary_record_coerces_numpy_and_nonfinite():
    rec = sim_io.summary_record(
        _summary(seed=np.int64(3), fell=np.bool_(True), distance_m=np.float32(0.5), realtime_factor=math.nan)
    )
    assert type(rec["seed"]) is int and rec["seed"] == 3
    assert rec["fell"] is True
    assert type(rec["distance_m"]) is float
    assert rec["realtime_factor"] is None


@pytest.mark.parametrize(
    "bad",
    [{"fell": 1}, {"seed": 1.5}, {"distance_m": None}, {"scenario": 3}, {"ticks": True}, {"distance_m": "x"}],
)
def test_summary_record_rejects_wrong_types(bad):
    with pytest.raises(InputError, match=next(iter(bad))):
        sim_io.summary_record(_summary(**bad))


def test_summary_record_rejects_missing_key():
    s = _summary()
    del s["ticks"]
    with pytest.raises(InputError, match="missing keys.*ticks"):
        sim_io.summary_record(s)


def test_write_summary_and_compare_are_valid_json(tmp_path):
    sim_io.write_summary(_summary(realtime_factor=math.inf), tmp_path / "a" / "summary.json")
    text = (tmp_path / "a" / "summary.json").read_text()
    assert json.loads(text)["realtime_factor"] is None
    sim_io.write_compare([_summary(controller=c) for c in ("standard", "com")], tmp_path / "compare.json")
    data = sim_io.read_json(tmp_path / "compare.json")
    assert [d["controller"] for d in data] == ["standard", "com"]
    assert all(tuple(d) == sim_io.SUMMARY_KEYS for d in data)


def test_to_jsonable_rejects_objects():
    with pytest.raises(InputError, match="object"):
        sim_io.to_jsonable({"a": object()})


# ------------------------------------------------------------------------------------------- log.csv
def test_flatten_log_names_columns_generically():
    names, table = sim_io.flatten_log(_log(n=5, extra=True))
    assert names[:4] == ["t", "phase", "stance", "com_0"]
    assert "tau_9" in names and "base_rpy_2" in names
    assert names[-4:] == ["lead_key_0", "lead_key_1", "lead_key_2", "lead_key_3"]
    assert table.shape == (5, len(names))


def test_flatten_log_rejects_ragged_arrays():
    with pytest.raises(InputError, match="rows"):
        sim_io.flatten_log({"t": np.zeros(3), "com": np.zeros((4, 3))})


def test_flatten_log_skips_non_numeric(caplog):
    names, _ = sim_io.flatten_log({"t": np.zeros(2), "label": np.array(["a", "b"])})
    assert names == ["t"]
    assert "not numeric" in caplog.text


def test_log_csv_round_trip(tmp_path):
    log = _log(n=50)
    path = sim_io.write_log_csv(log, tmp_path / "log.csv")
    back = sim_io.read_log_csv(path)
    assert len(back["t"]) == 50
    np.testing.assert_allclose(back["com_1"], log["com"][:, 1], rtol=1e-9, atol=1e-12)
    assert np.isnan(back["swing_err"][0])
    assert path.read_text().splitlines()[0].startswith("t,phase,stance,com_0,com_1,com_2,")


# ------------------------------------------------------------------------------------------- plots
def _is_png(path):
    return path.stat().st_size > 1000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_run_writes_all_figures(tmp_path):
    paths = plots.plot_run(_log(), tmp_path, {"scenario": "swing-push", "controller": "proposed"})
    names = sorted(p.name for p in paths)
    assert names == ["com.png", "force_estimate.png", "swing_error.png", "x_traces.png"]
    assert all(_is_png(p) for p in paths)


def test_plot_run_skips_force_figure_without_push(tmp_path):
    paths = plots.plot_run(_log(push=False), tmp_path, {"controller": "standard", "fall_time_s": 0.6})
    assert "force_estimate.png" not in [p.name for p in paths]
    assert len(paths) == 3


def test_plots_accept_csv_logs(tmp_path):
    sim_io.write_log_csv(_log(), tmp_path / "log.csv")
    paths = plots.plot_run(sim_io.read_log_csv(tmp_path / "log.csv"), tmp_path / "fig")
    assert len(paths) == 4 and all(_is_png(p) for p in paths)


def test_plot_compare_and_survival_map(tmp_path):
    logs = {c: _log() for c in ("standard", "com", "proposed")}
    p = plots.plot_compare(logs, tmp_path / "compare.png", fall_times={"standard": 0.5})
    assert _is_png(p)
    cells = [
        {"controller": "standard", "force_N": f, "phase_delay_s": ph, "direction_deg": d, "survived": f < 5,
         "push_applied": True}
        for f in (2.0, 6.0) for ph in (0.0, 0.1) for d in (0.0, 90.0, 180.0)
    ]  # fmt: skip
    assert _is_png(plots.plot_survival_map(cells, tmp_path / "surv.png", "standard"))
    with pytest.raises(InputError, match="no sweep cells"):
        plots.plot_survival_map(cells, tmp_path / "none.png", "proposed")


def test_plot_missing_key_raises(tmp_path):
    with pytest.raises(InputError, match="swing_err"):
        plots.plot_swing_error({"t": np.zeros(3)}, tmp_path / "x.png")


# ------------------------------------------------------------------------------------------- progress
def test_progress_bar_draws_when_enabled_and_ends_line():
    buf = io.StringIO()
    with ProgressBar("run", stream=buf, enabled=True, delay=0.0, min_interval=0.0) as bar:
        bar(0.5)
    text = buf.getvalue()
    assert "run [" in text and "50.0%" in text and "100.0%" in text and text.endswith("\n")


def test_progress_bar_silent_on_non_tty_and_before_delay():
    buf = io.StringIO()
    with ProgressBar("run", stream=buf) as bar:  # StringIO is not a terminal
        bar(0.5)
    with ProgressBar("run", stream=buf, enabled=True, delay=60.0) as bar:
        bar(0.5)
    assert buf.getvalue() == ""


# ------------------------------------------------------------------------------------------- sweep grid
def test_sweep_config_grid_and_validation():
    cfg = SweepConfig(controllers=("standard", "proposed"), forces=(2.0, 4.0), phases=(0.0,), directions=(0.0, 90.0))
    cells = cfg.cells()
    assert len(cells) == 8
    assert cells[0] == {"controller": "standard", "force_N": 2.0, "phase_delay_s": 0.0, "direction_deg": 0.0}
    for bad in ({"forces": ()}, {"forces": (-1.0,)}, {"controllers": ("x",)}, {"push_start": 9.0},
                {"duration": 0.0}):  # fmt: skip
        with pytest.raises(InputError):
            SweepConfig(**bad).validate()


def test_push_vector_directions():
    assert push_vector(5.0, 0.0) == (5.0, 0.0, 0.0)
    assert push_vector(5.0, 90.0) == (0.0, 5.0, 0.0)
    np.testing.assert_allclose(push_vector(2.0, 225.0), (-math.sqrt(2), -math.sqrt(2), 0.0))


def test_survival_counts():
    cells = [{"controller": "a", "survived": s, "push_applied": True} for s in (True, False, True)]
    assert survival_counts(cells) == {"a": {"survived": 2, "total": 3, "push_applied": 3, "errors": 0}}
    cells.append({"controller": "a", "survived": False, "push_applied": False, "error": "ValueError: x"})
    assert survival_counts(cells) == {"a": {"survived": 2, "total": 4, "push_applied": 3, "errors": 1}}


def test_parallel_map_keeps_order_and_checks_jobs():
    done = []
    assert parallel_map(abs, [-3, 1, -2], jobs=2, on_done=lambda d, n: done.append((d, n))) == [3, 1, 2]
    assert done[-1] == (3, 3)
    with pytest.raises(InputError, match="jobs"):
        parallel_map(abs, [1], jobs=0)


# ------------------------------------------------------------------------------------------- video
def test_render_states_writes_video(tmp_path):
    """Offscreen EGL rendering in a fresh process (MUJOCO_GL must be set before mujoco is imported)."""
    script = textwrap.dedent(
        f"""
        from momentum_wbc.sim.video import render_states  # first: sets MUJOCO_GL=egl before mujoco loads
        import numpy as np, mujoco
        from momentum_wbc import load_robot
        m = mujoco.MjModel.from_xml_path(str(load_robot("bruce").config.mjcf_path))
        d = mujoco.MjData(m)
        qpos = np.tile(d.qpos, (5, 1)) if m.nkey == 0 else np.tile(m.key_qpos[0], (5, 1))
        qpos[:, 0] = np.linspace(0, 0.1, 5)
        print(render_states(m, qpos, {str(tmp_path / "v.mp4")!r}, fps=50, dt=0.02, width=64, height=48))
        """
    )
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120)
    if proc.returncode != 0 and "RenderError" in proc.stderr:
        pytest.skip(f"no offscreen OpenGL here: {proc.stderr.strip().splitlines()[-1]}")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout.strip().splitlines()[-1]
    assert out.endswith((".mp4", ".gif"))
    assert os.path.getsize(out) > 100


def test_frame_indices_resample():
    from momentum_wbc.sim.video import frame_indices

    idx = frame_indices(501, 0.002, 30.0)  # 1 s of 500 Hz states at 30 fps
    assert idx[0] == 0 and idx[-1] <= 500 and len(idx) == 31
