"""Tests of the gait scheduler."""

from __future__ import annotations

import pytest

from momentum_wbc.planner import GaitConfig, GaitScheduler

DT = 0.002
BOTH = {"right": True, "left": True}


def run_until_touchdown(gait, t, contact_at=None, planned=None, max_t=2.0):
    """Step until a touchdown; the swing foot reports contact once time_in_step >= contact_at."""
    while t < max_t:
        t += DT
        state = gait.last if hasattr(gait, "last") else None
        swing = state.swing_side if state else None
        contact = dict(BOTH)
        if swing is not None:
            contact[swing] = contact_at is not None and t - state.step_start_time >= contact_at
        gait.last = gait.update(t, contact, planned)
        if gait.last.touchdown:
            return t, gait.last
    raise AssertionError("no touchdown")


def test_starts_standing_in_double_support():
    gait = GaitScheduler()
    state = gait.update(0.0, BOTH)
    assert state.phase == "stand" and state.double_support and state.swing_side is None
    assert state.stance_side == "both" and not gait.walking


def test_start_alternates_feet_and_counts_steps():
    gait = GaitScheduler(GaitConfig(first_swing="left"))
    gait.start()
    gait.last = gait.update(0.0, BOTH)
    assert gait.last.phase == "swing" and gait.last.swing_side == "left" and gait.last.stance_side == "right"
    assert not gait.last.double_support
    t, sides = 0.0, []
    for _ in range(4):
        t, state = run_until_touchdown(gait, t, contact_at=0.2)
        sides.append(state.swing_side)
    assert sides == ["right", "left", "right", "left"]  # the side swinging after each touchdown
    assert state.step_index == 4


def test_contact_before_min_time_is_ignored():
    gait = GaitScheduler(GaitConfig(min_contact_fraction=0.5))
    gait.start()
    gait.last = gait.update(0.0, BOTH)
    t, state = run_until_touchdown(gait, 0.0, contact_at=0.05, planned=0.24)
    assert t == pytest.approx(0.12, abs=DT + 1e-9)  # first tick at or after 0.5 * 0.24
    assert state.time_in_step == 0.0 and state.touchdown


def test_timeout_without_contact():
    gait = GaitScheduler(GaitConfig(timeout_margin=0.02))
    gait.start()
    gait.last = gait.update(0.0, BOTH)
    t, _ = run_until_touchdown(gait, 0.0, contact_at=None, planned=0.20)
    assert t == pytest.approx(0.22, abs=DT + 1e-9)


def test_stop_ramps_command_then_stands():
    cfg = GaitConfig(max_command_rate=(1.0, 1.0, 1.0))
    gait = GaitScheduler(cfg)
    gait.set_command(0.3, 0.0, 0.0)
    gait.start()
    gait.last = gait.update(0.0, BOTH)
    t = 0.0
    for _ in range(3):
        t, state = run_until_touchdown(gait, t, contact_at=0.2)
    assert state.command[0] == pytest.approx(0.3)
    gait.stop()
    for _ in range(10):
        t, state = run_until_touchdown(gait, t, contact_at=0.2)
        if state.phase == "stand":
            break
    assert state.phase == "stand" and state.double_support and state.command == (0.0, 0.0, 0.0)
    assert t > 0.3 / 1.0  # not before the command had ramped down
    # And it can start again.
    gait.start()
    assert gait.update(t + DT, BOTH).phase == "swing"


def test_command_is_rate_limited_and_clipped():
    gait = GaitScheduler(GaitConfig(max_command=(0.5, 0.2, 1.0), max_command_rate=(1.0, 1.0, 2.0)))
    gait.update(0.0, BOTH)
    gait.set_command(2.0, -1.0, 0.5)
    state = gait.update(0.1, BOTH)
    assert state.command == pytest.approx((0.1, -0.1, 0.2))
    state = gait.update(2.0, BOTH)
    assert state.command == pytest.approx((0.5, -0.2, 0.5))


def test_contacts_as_sequence():
    gait = GaitScheduler()
    gait.start()
    gait.update(0.0, (True, True))
    state = gait.update(0.2, (True, True), planned_duration=0.24)
    assert state.touchdown  # swing (left) in contact after the minimum time


@pytest.mark.parametrize(
    "call",
    [
        lambda g: g.update(float("nan"), BOTH),
        lambda g: g.update(0.1, {"right": True}),
        lambda g: g.update(0.1, (True,)),
        lambda g: g.update(0.1, BOTH, planned_duration=-1.0),
        lambda g: g.set_command(float("inf")),
    ],
)
def test_bad_input_raises_value_error(call):
    with pytest.raises(ValueError):
        call(GaitScheduler())


def test_time_must_not_decrease():
    gait = GaitScheduler()
    gait.update(1.0, BOTH)
    with pytest.raises(ValueError):
        gait.update(0.5, BOTH)


def test_bad_config():
    with pytest.raises(ValueError):
        GaitConfig(first_swing="middle")
    with pytest.raises(ValueError):
        GaitConfig(min_contact_fraction=1.5)
