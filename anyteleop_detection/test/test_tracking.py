"""Tracking state machine: loss, re-acquisition, implausible jumps, gaps; and the stamp pairing helpers."""
import numpy as np
import pytest

from anyteleop_detection.frame_sync import ColorDepthSync, GapCounter
from anyteleop_detection.tracking import (STATE_LOST, STATE_REACQUIRED, STATE_TRACKING, HandTracker,
                                          TrackerConfig)

DT = 1 / 30


def _run(tracker, frames):
    """frames: (detected, uv) per frame at 30 Hz -> list of (state, reason)."""
    out = []
    for i, (det, uv) in enumerate(frames):
        u = tracker.update(det, i * DT, uv, 50.0 if det else float('nan'))
        out.append((u.state, u.reason))
    return out


def test_first_detection_reacquires_then_tracks():
    states = _run(HandTracker(), [(True, (100, 100)), (True, (102, 100)), (True, (104, 101))])
    assert [s for s, _ in states] == [STATE_REACQUIRED, STATE_TRACKING, STATE_TRACKING]
    assert states[0][1] == 'first'


def test_loss_then_reacquisition():
    tr = HandTracker()
    states = _run(tr, [(True, (100, 100)), (True, (101, 100)), (False, None), (False, None),
                       (True, (300, 200)), (True, (301, 200))])
    assert [s for s, _ in states] == [STATE_REACQUIRED, STATE_TRACKING, STATE_LOST, STATE_LOST,
                                      STATE_REACQUIRED, STATE_TRACKING]
    assert states[4][1] == 'after_loss'
    assert tr.counts['losses'] == 1 and tr.counts['lost_frames'] == 2 and tr.counts['reacquisitions'] == 2


def test_implausible_image_jump_reacquires_and_plausible_motion_tracks():
    tr = HandTracker(TrackerConfig(max_image_speed=40.0))
    # 50 px palm: 40 palm lengths/s at 30 Hz = 66 px per frame
    states = _run(tr, [(True, (100, 100)), (True, (150, 100)), (True, (400, 100)), (True, (410, 100))])
    assert [s for s, _ in states] == [STATE_REACQUIRED, STATE_TRACKING, STATE_REACQUIRED, STATE_TRACKING]
    assert states[2][1] == 'jump_image' and tr.counts['jumps'] == 1


def test_implausible_3d_jump_reacquires():
    tr = HandTracker(TrackerConfig(max_speed_mps=5.0))
    tr.update(True, 0.0, (100, 100), 50.0, np.array([0.0, 0.0, 0.5]))
    assert tr.update(True, DT, (101, 100), 50.0, np.array([0.05, 0.0, 0.5])).state == STATE_TRACKING
    # 0.4 m in one frame = 12 m/s
    u = tr.update(True, 2 * DT, (102, 100), 50.0, np.array([0.05, 0.0, 0.9]))
    assert (u.state, u.reason) == (STATE_REACQUIRED, 'jump_3d')


def test_gap_and_backwards_stamps_reacquire():
    tr = HandTracker(TrackerConfig(max_gap_s=0.5))
    tr.update(True, 0.0, (100, 100), 50.0)
    assert tr.update(True, 1.0, (100, 100), 50.0).reason == 'gap'
    assert tr.update(True, 0.9, (100, 100), 50.0).reason == 'stamp_backwards'
    assert tr.update(True, 0.9 + DT, (100, 100), 50.0).state == STATE_TRACKING


def test_reacquire_frames_confirms_a_new_hand_before_reporting_it():
    tr = HandTracker(TrackerConfig(reacquire_frames=3))
    states = _run(tr, [(True, (100, 100))] * 4)
    assert [s for s, _ in states] == [STATE_LOST, STATE_LOST, STATE_REACQUIRED, STATE_TRACKING]
    assert states[0][1] == 'confirming'


def test_invalid_config_is_rejected():
    with pytest.raises(ValueError):
        TrackerConfig(reacquire_frames=0)
    with pytest.raises(ValueError):
        TrackerConfig(max_gap_s=-1)


def test_color_depth_sync_pairs_by_stamp_in_either_order_and_expires():
    s = ColorDepthSync(tolerance_ns=1000, max_wait_ns=50)
    assert s.add_color(100, 0, 'c1') == [] and s.pending     # depth not there yet
    assert s.add_depth(100, 'd1') == [(100, 'c1', 'd1')] and not s.pending
    assert s.add_depth(200, 'd2') == [] and not s.pending     # depth first
    assert s.add_color(200, 10, 'c2') == [(200, 'c2', 'd2')] and not s.pending
    assert s.add_color(300, 20, 'c3') == [] and s.pending
    assert s.expire(60) == [] and s.pending
    assert s.expire(70) == [(300, 'c3', None)] and not s.pending
    assert s.add_color(400, 80, 'c4') == [] and s.add_color(500, 81, 'c5') == [] and s.pending
    assert s.counts == {'paired': 2, 'color_only': 1, 'superseded': 1}


def test_gap_counter_counts_missing_frames():
    g = GapCounter()
    t = 0
    for _ in range(10):
        g.add(t)
        t += 33_000_000
    t += 2 * 33_000_000                               # two frames missing
    assert g.add(t) == 2
    assert g.skipped == 2
