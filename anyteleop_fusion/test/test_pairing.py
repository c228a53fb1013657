"""Capture-time pairing of free-running cameras."""
import pytest

from anyteleop_fusion.pairing import TimePairer

MS = 1_000_000


def make(cameras=('a', 'b'), **kw):
    kw.setdefault('tolerance_s', 0.02)
    kw.setdefault('max_wait_s', 0.05)
    kw.setdefault('timeout_s', 0.5)
    return TimePairer(cameras, **kw)


def test_synchronous_cameras_pair_frame_by_frame():
    p = make()
    groups = []
    for i in range(10):
        t = 1000 * MS + i * 33 * MS
        p.push('a', t, ('a', i), now_ns=t + 30 * MS)
        if i:                                       # (a camera never heard from is not waited for)
            groups += p.pop(t + 30 * MS)
        p.push('b', t + 5 * MS, ('b', i), now_ns=t + 36 * MS)
        groups += p.pop(t + 36 * MS)
    assert len(groups) == 10
    for i, g in enumerate(groups):
        assert g.items == {'a': ('a', i), 'b': ('b', i)}
    assert [g.anchor_ns for g in groups] == sorted(g.anchor_ns for g in groups)


def test_waits_for_an_active_camera_then_gives_up_after_max_wait():
    p = make()
    p.push('a', 0, 'a0', now_ns=0)
    p.push('b', 3 * MS, 'b0', now_ns=1 * MS)
    assert len(p.pop(2 * MS)) == 1                # both: complete at once
    p.push('a', 33 * MS, 'a1', now_ns=40 * MS)
    assert p.pop(41 * MS) == []                    # b is active: wait for it
    out = p.pop(40 * MS + 50 * MS)                 # max_wait elapsed
    assert len(out) == 1 and out[0].items == {'a': 'a1'}


def test_a_camera_that_skipped_the_instant_does_not_block():
    p = make()
    p.push('a', 0, 'a0', now_ns=0)
    p.push('b', 0, 'b0', now_ns=0)
    p.pop(0)
    p.push('b', 66 * MS, 'b2', now_ns=70 * MS)     # b dropped its frame at 33 ms
    p.push('a', 33 * MS, 'a1', now_ns=71 * MS)
    out = p.pop(71 * MS)
    assert [g.items for g in out] == [{'a': 'a1'}]  # b's next frame is newer: a1 alone, b2 waits for a2
    p.push('a', 66 * MS, 'a2', now_ns=80 * MS)
    assert [g.items for g in p.pop(80 * MS)] == [{'a': 'a2', 'b': 'b2'}]


def test_detections_outside_the_tolerance_are_not_paired():
    p = make(tolerance_s=0.01)
    p.push('a', 0, 'a0', now_ns=0)
    p.push('b', 15 * MS, 'b0', now_ns=1 * MS)
    out = p.pop(2 * MS)
    assert [g.items for g in out] == [{'a': 'a0'}]


def test_inactive_camera_is_not_waited_for_and_comes_back():
    p = make(timeout_s=0.5)
    p.push('b', 0, 'b0', now_ns=0)
    p.push('a', 0, 'a0', now_ns=0)
    p.pop(0)
    t = 1000 * MS                                   # b silent for 1 s
    p.push('a', t, 'a1', now_ns=t)
    assert p.active(t) == ['a']
    assert [g.items for g in p.pop(t)] == [{'a': 'a1'}]   # no waiting for b
    p.push('b', t + 33 * MS, 'b1', now_ns=t + 34 * MS)
    assert p.active(t + 34 * MS) == ['a', 'b']
    p.push('a', t + 33 * MS, 'a2', now_ns=t + 35 * MS)
    assert [g.items for g in p.pop(t + 35 * MS)] == [{'a': 'a2', 'b': 'b1'}]


def test_late_detection_is_refused():
    p = make()
    p.push('a', 100 * MS, 'a0', now_ns=100 * MS)
    p.push('b', 101 * MS, 'b0', now_ns=100 * MS)
    p.pop(100 * MS)
    p.push('a', 133 * MS, 'a1', now_ns=140 * MS)
    p.pop(200 * MS)                                 # emitted without b
    assert p.push('b', 133 * MS, 'b1', now_ns=201 * MS) == 'late'
    assert p.push('b', 50 * MS, 'old', now_ns=201 * MS) == 'late'
    assert p.pending() == 0
    assert p.push('b', 134 * MS, 'b1', now_ns=201 * MS) is None      # newer: a group of its own
    assert [g.items for g in p.pop(260 * MS)] == [{'b': 'b1'}]        # (after waiting for a)


def test_fast_frames_of_one_camera_are_not_late():
    p = make(cameras=('a',))
    out = []
    for k, t in enumerate((0, 33, 40, 45, 80)):             # a publisher catching up after a stall
        assert p.push('a', t * MS, k, now_ns=t * MS) is None
        out += p.pop(t * MS)
    assert [g.items['a'] for g in out] == [0, 1, 2, 3, 4]


def test_unknown_camera_is_an_error_and_queue_is_bounded():
    p = make(max_pending=5)
    with pytest.raises(KeyError):
        p.push('x', 0, None, now_ns=0)
    for i in range(10):
        p.push('a', i * 33 * MS, i, now_ns=0)       # b active and silent: a piles up
        p._last_arrival['b'] = 0
    assert p.pending() == 5 and p.dropped_overflow == 5
