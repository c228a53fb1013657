"""Pair colour and depth frames by capture stamp; count skipped frames (pure Python, no rclpy).

A colour frame is processed with the depth frame of the same stamp (within
``tolerance_ns``). When the depth has not arrived ``max_wait_ns`` after the
colour, the colour goes on alone (RGB-only for that frame). Only the newest
pending colour frame is kept: an older one still waiting is superseded
(counted in ``superseded``).
"""
from __future__ import annotations

import collections
from typing import Any


class ColorDepthSync:
    def __init__(self, tolerance_ns: int = 1_000_000, max_wait_ns: int = 50_000_000, depth_keep: int = 8) -> None:
        self.tolerance_ns = tolerance_ns
        self.max_wait_ns = max_wait_ns
        self._depth: collections.deque[tuple[int, Any]] = collections.deque(maxlen=depth_keep)
        self._pending: tuple[int, int, Any] | None = None     # (stamp, arrival, colour)
        self.counts = {'paired': 0, 'color_only': 0, 'superseded': 0}

    @property
    def pending(self) -> bool:
        """A colour frame waits for its depth frame (:meth:`expire` may release it)."""
        return self._pending is not None

    def _take_depth(self, stamp_ns: int):
        for i, (s, d) in enumerate(self._depth):
            if abs(s - stamp_ns) <= self.tolerance_ns:
                del self._depth[i]
                return d
        return None

    def add_color(self, stamp_ns: int, now_ns: int, color) -> list[tuple[int, Any, Any]]:
        """Returns the (stamp, colour, depth-or-None) tuples ready to process."""
        ready = []
        if self._pending is not None:
            self.counts['superseded'] += 1
            self._pending = None
        d = self._take_depth(stamp_ns)
        if d is not None:
            self.counts['paired'] += 1
            ready.append((stamp_ns, color, d))
        else:
            self._pending = (stamp_ns, now_ns, color)
        return ready

    def add_depth(self, stamp_ns: int, depth) -> list[tuple[int, Any, Any]]:
        if self._pending is not None and abs(self._pending[0] - stamp_ns) <= self.tolerance_ns:
            s, _, c = self._pending
            self._pending = None
            self.counts['paired'] += 1
            return [(s, c, depth)]
        self._depth.append((stamp_ns, depth))
        return []

    def expire(self, now_ns: int) -> list[tuple[int, Any, Any]]:
        """Colour frames that waited too long for depth, to process without it."""
        if self._pending is not None and now_ns - self._pending[1] >= self.max_wait_ns:
            s, _, c = self._pending
            self._pending = None
            self.counts['color_only'] += 1
            return [(s, c, None)]
        return []


class GapCounter:
    """Frames missing from a stream, estimated from stamp gaps against the median frame interval."""

    def __init__(self, window: int = 60) -> None:
        self._dt: collections.deque[int] = collections.deque(maxlen=window)
        self._last: int | None = None
        self.skipped = 0

    def add(self, stamp_ns: int) -> int:
        """Record a frame; returns how many frames are missing just before it."""
        missing = 0
        if self._last is not None:
            dt = stamp_ns - self._last
            if dt > 0 and len(self._dt) >= 5:
                med = sorted(self._dt)[len(self._dt) // 2]
                if med > 0 and dt > 1.5 * med:
                    missing = int(round(dt / med)) - 1
                    self.skipped += missing
            if dt > 0:
                self._dt.append(dt)
        self._last = stamp_ns
        return missing
