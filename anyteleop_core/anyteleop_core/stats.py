"""Timing statistics shared by all nodes and benchmarks (pure Python, no rclpy)."""
from __future__ import annotations

import collections
import math
import time
from typing import Iterable

import numpy as np


def summarize_ms(samples_ms: Iterable[float]) -> dict:
    """The benchmark JSON form of a timing: median, p99, max, mean, std, n."""
    a = np.asarray(list(samples_ms), dtype=float)
    if a.size == 0:
        return {'median': None, 'p99': None, 'max': None, 'mean': None, 'std': None, 'n': 0}
    return {
        'median': float(np.median(a)),
        'p90': float(np.percentile(a, 90)),
        'p99': float(np.percentile(a, 99)),
        'max': float(a.max()),
        'mean': float(a.mean()),
        'std': float(a.std()),
        'n': int(a.size),
    }


class RollingStats:
    """The last ``window`` samples of a quantity (e.g. a processing time in ms)."""

    def __init__(self, window: int = 300) -> None:
        self._buf: collections.deque[float] = collections.deque(maxlen=window)
        self.total = 0

    def add(self, value: float) -> None:
        if math.isfinite(value):
            self._buf.append(float(value))
            self.total += 1

    def __len__(self) -> int:
        return len(self._buf)

    def summary(self) -> dict:
        return summarize_ms(self._buf)


class RateMeter:
    """Event rate over a sliding time window (Hz)."""

    def __init__(self, window_s: float = 2.0, clock=time.monotonic) -> None:
        self._t: collections.deque[float] = collections.deque()
        self._window = window_s
        self._clock = clock
        self.count = 0

    def tick(self) -> None:
        now = self._clock()
        self._t.append(now)
        self.count += 1
        self._trim(now)

    def _trim(self, now: float) -> None:
        while self._t and now - self._t[0] > self._window:
            self._t.popleft()

    def rate(self) -> float:
        now = self._clock()
        self._trim(now)
        if len(self._t) < 2:
            return 0.0
        span = max(now - self._t[0], self._t[-1] - self._t[0])
        return (len(self._t) - 1) / span if span > 0 else 0.0


class RejectionCounter:
    """Counts rejected inputs by reason (exposed in diagnostics as ``rejected.<reason>``)."""

    def __init__(self) -> None:
        self.by_reason: collections.Counter[str] = collections.Counter()

    def reject(self, reason: str) -> None:
        self.by_reason[reason] += 1

    @property
    def total(self) -> int:
        return sum(self.by_reason.values())

    def __getitem__(self, reason: str) -> int:
        return self.by_reason[reason]
