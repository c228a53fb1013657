"""Pair the detections of several free-running cameras by capture time (pure, no rclpy).

The cameras are not synchronised: each frame of each camera arrives with its
own capture stamp. :class:`TimePairer` groups them into *fusion frames*:

* the anchor of the next group is the oldest pending detection;
* a camera joins the group with its oldest pending detection if that one's
  stamp is within ``tolerance`` of the anchor;
* the group is complete when every *active* camera has either joined or
  already has a newer detection (it skipped this instant); an active camera
  with nothing pending yet is waited for, but at most ``max_wait`` after the
  anchor arrived (bounded latency);
* a camera is *active* while it has delivered something within ``timeout``;
  a camera that stopped is no longer waited for and comes back with its next
  detection;
* a detection not newer than the anchor of the last emitted group (it came
  too late) is refused with the reason ``late`` (one that is newer but was
  meant for that group makes a group of its own: groups stay in time order).

Times are integers in nanoseconds. ``now_ns`` is the arrival clock (the
node's clock); stamps are capture times (the same wall clock in this system).
"""
from __future__ import annotations

import collections
from dataclasses import dataclass, field
from typing import Any, Iterable


@dataclass
class Group:
    """One fusion frame: at most one item per camera, stamps within the tolerance."""
    anchor_ns: int
    items: dict[str, Any] = field(default_factory=dict)


class TimePairer:
    def __init__(self, cameras: Iterable[str], tolerance_s: float = 0.02, max_wait_s: float = 0.1,
                 timeout_s: float = 1.0, max_pending: int = 30) -> None:
        self.cameras = tuple(cameras)
        self.tolerance_ns = int(tolerance_s * 1e9)
        self.max_wait_ns = int(max_wait_s * 1e9)
        self.timeout_ns = int(timeout_s * 1e9)
        self.max_pending = max_pending
        # per camera: deque of (stamp_ns, arrival_ns, item)
        self._queues: dict[str, collections.deque] = {c: collections.deque() for c in self.cameras}
        self._last_arrival: dict[str, int] = {}
        self._last_anchor: int | None = None
        self.dropped_overflow = 0

    # ---- input
    def push(self, camera: str, stamp_ns: int, item: Any, now_ns: int) -> str | None:
        """Queue one detection; returns a rejection reason (``late``) or None."""
        if camera not in self._queues:
            raise KeyError(f'unknown camera {camera!r}')
        self._last_arrival[camera] = now_ns
        if self._last_anchor is not None and stamp_ns <= self._last_anchor:
            return 'late'
        q = self._queues[camera]
        q.append((stamp_ns, now_ns, item))
        while len(q) > self.max_pending:
            q.popleft()
            self.dropped_overflow += 1
        return None

    # ---- state
    def active(self, now_ns: int) -> list[str]:
        """Cameras heard from within the timeout, in configured order."""
        return [c for c in self.cameras
                if c in self._last_arrival and now_ns - self._last_arrival[c] <= self.timeout_ns]

    def is_active(self, camera: str, now_ns: int) -> bool:
        t = self._last_arrival.get(camera)
        return t is not None and now_ns - t <= self.timeout_ns

    def pending(self) -> int:
        return sum(len(q) for q in self._queues.values())

    def reset(self) -> None:
        for q in self._queues.values():
            q.clear()
        self._last_anchor = None

    # ---- output
    def pop(self, now_ns: int) -> list[Group]:
        """All groups that are complete (or waited long enough), oldest first."""
        out: list[Group] = []
        while True:
            heads = {c: q[0] for c, q in self._queues.items() if q}
            if not heads:
                return out
            anchor_cam = min(heads, key=lambda c: heads[c][0])
            anchor_ns, anchor_arrival, _ = heads[anchor_cam]
            limit = anchor_ns + self.tolerance_ns
            waiting = False
            members = []
            for c in self.cameras:
                if c in heads:
                    if heads[c][0] <= limit:
                        members.append(c)
                elif self.is_active(c, now_ns):
                    waiting = True
            if waiting and now_ns - anchor_arrival < self.max_wait_ns:
                return out
            group = Group(anchor_ns=anchor_ns)
            for c in members:
                group.items[c] = self._queues[c].popleft()[2]
            self._last_anchor = anchor_ns
            out.append(group)
