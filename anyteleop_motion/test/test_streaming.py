"""Ruckig streaming: limits on every sample, continuity across re-plans, braking to rest."""
from __future__ import annotations

import numpy as np

from anyteleop_motion.streaming import JointStreamer, MotionState

V, A, J = np.array([1.0, 2.0, 0.5]), np.array([5.0, 8.0, 3.0]), np.array([50.0, 100.0, 20.0])
DT = 1 / 120


def test_replanning_every_cycle_respects_all_limits():
    rng = np.random.default_rng(0)
    st = JointStreamer(V, A, J, DT)
    s = MotionState.rest(np.zeros(3))
    Q, Vs, As = [], [], []
    target = np.zeros(3)
    for k in range(2000):
        if k % 3 == 0:
            target = rng.uniform(-2, 2, 3)                  # jumps at 40 Hz
        v_t = rng.uniform(-1, 1, 3) * V if k % 7 == 0 else None
        tr = st.plan_to(s, target, v_t)
        assert tr is not None
        s = tr.at(DT)
        Q.append(s.q)
        Vs.append(s.v)
        As.append(s.a)
    Q, Vs, As = map(np.array, (Q, Vs, As))
    assert np.all(np.abs(Vs) <= V * (1 + 1e-9)) and np.all(np.abs(As) <= A * (1 + 1e-9))
    # the sampled positions are consistent with those limits (finite differences average v, a, j)
    assert np.all(np.abs(np.diff(Q, axis=0)) / DT <= V * (1 + 1e-6))
    assert np.all(np.abs(np.diff(Q, 2, axis=0)) / DT ** 2 <= A * (1 + 1e-6))
    assert np.all(np.abs(np.diff(Q, 3, axis=0)) / DT ** 3 <= J * (1 + 1e-6) + 1e-6)


def test_brake_reaches_rest_within_limits_on_the_cycle_grid():
    st = JointStreamer(V, A, J, DT)
    s = MotionState(np.zeros(3), np.array([0.9, -1.5, 0.3]), np.array([2.0, 4.0, -1.0]))
    b = st.plan_brake(s)
    end = b.at(b.duration)
    assert end.at_rest()
    assert b.at(b.duration + 5 * DT).at_rest() and np.allclose(b.at(b.duration + 5 * DT).q, end.q)
    Q = b.samples()                           # t = 0, dt, ... and the rest state (= every later cycle)
    partial = abs(b.duration / DT - round(b.duration / DT)) > 1e-6
    assert len(Q) == int(np.floor(b.duration / DT + 1e-6)) + 1 + partial
    assert np.allclose(Q[0], s.q) and np.allclose(Q[-1], end.q)
    assert np.all(np.abs(np.diff(Q, axis=0)) / DT <= V * (1 + 1e-6))
    assert st.plan_brake(MotionState.rest(np.ones(3))).duration == 0.0
