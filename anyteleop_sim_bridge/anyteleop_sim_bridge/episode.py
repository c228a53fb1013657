"""Episode bookkeeping for demonstration collection (pure Python).

States (``anyteleop_msgs/TaskState.episode_state``):

    IDLE --start--> RUNNING --success held for success_hold_s--> SUCCEEDED
                       |                                           |
                       +--stop--> STOPPED          start --> RUNNING (next episode)

``reset`` (the scene was reset) returns to IDLE from any state. ``start`` while
RUNNING is refused; ``stop`` when not RUNNING is refused. Times are
simulation seconds.
"""
from __future__ import annotations

from dataclasses import dataclass

from anyteleop_core.interfaces import (EPISODE_IDLE as IDLE, EPISODE_NAMES as STATE_NAMES,
                                       EPISODE_RUNNING as RUNNING, EPISODE_STOPPED as STOPPED,
                                       EPISODE_SUCCEEDED as SUCCEEDED)


@dataclass
class EpisodeTracker:
    success_hold_s: float = 0.5
    state: int = IDLE
    index: int = 0                 # counts up on every start
    start_time: float = 0.0
    end_time: float | None = None
    _success_since: float | None = None

    def start(self, now: float) -> tuple[bool, str]:
        if self.state == RUNNING:
            return False, f'episode {self.index} is already running'
        self.index += 1
        self.state = RUNNING
        self.start_time = now
        self.end_time = None
        self._success_since = None
        return True, f'episode {self.index} started'

    def stop(self, now: float) -> tuple[bool, str]:
        if self.state != RUNNING:
            return False, f'no episode running (state {STATE_NAMES[self.state]})'
        self.state = STOPPED
        self.end_time = now
        return True, f'episode {self.index} stopped after {now - self.start_time:.2f} s'

    def reset(self) -> None:
        self.state = IDLE
        self.end_time = None
        self._success_since = None

    def update(self, now: float, success: bool) -> bool:
        """Feed the task's success test; returns True when the state changed (to SUCCEEDED)."""
        if self.state != RUNNING:
            return False
        if not success:
            self._success_since = None
            return False
        if self._success_since is None:
            self._success_since = now
        if now - self._success_since >= self.success_hold_s:
            self.state = SUCCEEDED
            self.end_time = now
            return True
        return False

    def elapsed(self, now: float) -> float:
        if self.state == IDLE:
            return 0.0
        end = self.end_time if self.end_time is not None else now
        return max(end - self.start_time, 0.0)
