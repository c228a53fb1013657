"""Time sanity of input stamps, shared by every node that orders or ages messages, and real-time
scheduling of a node's thread (pure Python, no rclpy).

One rule everywhere: a stamp more than ``FUTURE_TOLERANCE_S`` ahead of the
receiving node's clock is rejected (diagnostics ``rejected.stamp_in_future``,
prefixed by the input where a node has several) and never remembered; only
then is the order checked, against the last *accepted* stamp
(``out_of_order``). A single message stamped far ahead therefore cannot make
later, correctly stamped messages look old: nothing is latched by a rejected
message. A stamp of 0 means "unstamped" and is not checked.

The tolerance covers the delay between stamping and receipt on one host and
a small clock offset between hosts (NTP/PTP-synchronised machines are within
milliseconds); graphs spread over hosts whose clocks differ more need their
clocks synchronised, not a larger tolerance.
"""
from __future__ import annotations

import math
import os

FUTURE_TOLERANCE_S = 0.05        # s a stamp may be ahead of the receiver's clock
STAMP_IN_FUTURE = 'stamp_in_future'
OUT_OF_ORDER = 'out_of_order'


def stamp_in_future(stamp: float, now: float, tolerance: float = FUTURE_TOLERANCE_S) -> float | None:
    """How far (s) ``stamp`` is ahead of ``now`` beyond the tolerance, or None when it is not
    (also None for an unstamped 0). A non-finite stamp counts as infinitely far ahead."""
    if not math.isfinite(stamp):
        return math.inf
    if stamp <= 0:
        return None
    ahead = stamp - now
    return ahead if ahead > tolerance else None


class StampOrder:
    """The future check, then the order check against the last accepted stamp of one stream.

    ``check(stamp, now)`` returns the rejection reason (``stamp_in_future``,
    ``out_of_order``) or None; only an accepted stamp is remembered.
    ``strict``: an equal stamp is out of order too.
    """

    def __init__(self, tolerance: float = FUTURE_TOLERANCE_S, strict: bool = False) -> None:
        self.tolerance = tolerance
        self.strict = strict
        self.last: float | None = None

    def reason(self, stamp: float, now: float) -> tuple[str, str] | None:
        """(reason, detail) of a rejection, or None; remembers nothing."""
        ahead = stamp_in_future(stamp, now, self.tolerance)
        if ahead is not None:
            return STAMP_IN_FUTURE, f'stamp {ahead:.3f} s ahead of the clock (tolerance {self.tolerance} s)'
        if self.last is not None and stamp > 0 and (stamp < self.last or (self.strict and stamp == self.last)):
            return OUT_OF_ORDER, f'stamp {self.last - stamp:.3f} s before the last accepted one'
        return None

    def accept(self, stamp: float) -> None:
        if stamp > 0:
            self.last = float(stamp)

    def check(self, stamp: float, now: float) -> str | None:
        """The reason of a rejection or None (then the stamp is remembered as the last accepted)."""
        r = self.reason(stamp, now)
        if r is None:
            self.accept(stamp)
            return None
        return r[0]

    def forget(self) -> None:
        self.last = None


def set_realtime(priority: int) -> str | None:
    """SCHED_FIFO ``priority`` for the calling thread (threads it starts later inherit it); None when
    granted, else why not (no CAP_SYS_NICE, no such policy): the caller warns and runs on."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError, AttributeError) as e:
        return str(e)
    return None
