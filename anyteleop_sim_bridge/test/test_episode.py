"""Episode state machine (pure)."""
from anyteleop_sim_bridge.episode import IDLE, RUNNING, STOPPED, SUCCEEDED, EpisodeTracker


def test_start_stop_and_refusals():
    e = EpisodeTracker(success_hold_s=0.5)
    assert e.state == IDLE and e.elapsed(5.0) == 0.0
    ok, _ = e.stop(1.0)
    assert not ok                                   # nothing running
    ok, _ = e.start(1.0)
    assert ok and e.state == RUNNING and e.index == 1
    ok, msg = e.start(1.5)
    assert not ok and 'already running' in msg      # start while running is refused
    assert e.elapsed(3.0) == 2.0
    ok, _ = e.stop(4.0)
    assert ok and e.state == STOPPED and e.elapsed(10.0) == 3.0
    ok, _ = e.start(5.0)
    assert ok and e.index == 2


def test_success_must_hold_before_the_episode_succeeds():
    e = EpisodeTracker(success_hold_s=0.5)
    e.start(0.0)
    assert not e.update(1.0, True)
    assert not e.update(1.3, False)                 # interrupted: the hold restarts
    assert not e.update(1.4, True)
    assert not e.update(1.8, True)
    assert e.update(1.9, True) and e.state == SUCCEEDED
    assert e.elapsed(100.0) == 1.9
    assert not e.update(2.0, True)                  # no change once succeeded


def test_success_outside_an_episode_changes_nothing_and_reset_returns_to_idle():
    e = EpisodeTracker()
    assert not e.update(1.0, True) and e.state == IDLE
    e.start(0.0)
    e.reset()
    assert e.state == IDLE and e.index == 1
