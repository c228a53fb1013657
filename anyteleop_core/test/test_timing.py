"""The shared stamp checks: future tolerance first, then the order against the last accepted stamp."""
from __future__ import annotations

import math

from anyteleop_core.timing import FUTURE_TOLERANCE_S, OUT_OF_ORDER, STAMP_IN_FUTURE, StampOrder, stamp_in_future


def test_stamp_in_future():
    assert stamp_in_future(100.0 + FUTURE_TOLERANCE_S * 0.9, 100.0) is None
    assert stamp_in_future(100.0 + 3600.0, 100.0) > 3599.0
    assert stamp_in_future(0.0, 100.0) is None                      # unstamped
    assert stamp_in_future(math.nan, 100.0) == math.inf
    assert stamp_in_future(math.inf, 100.0) == math.inf


def test_one_bad_stamp_latches_nothing():
    o = StampOrder()
    assert o.check(10.0, 10.0) is None
    assert o.check(10.0 + 3600.0, 10.01) == STAMP_IN_FUTURE
    assert o.last == 10.0                                           # the rejected stamp is not remembered
    assert o.check(10.02, 10.02) is None
    assert o.check(10.01, 10.03) == OUT_OF_ORDER
    assert o.check(10.02, 10.03) is None                            # equal: accepted unless strict
    strict = StampOrder(strict=True)
    assert strict.check(5.0, 5.0) is None and strict.check(5.0, 5.0) == OUT_OF_ORDER
    o.forget()
    assert o.check(1.0, 10.0) is None
