"""Pooling of per-node diagnostics snapshots into the Table II profile."""
import math

import numpy as np

from anyteleop_core.profiling import GraphProfile
from anyteleop_core.stats import RateMeter, RollingStats, summarize_ms


def test_pooled_mean_and_std_equal_those_of_all_samples():
    rng = np.random.default_rng(0)
    chunks = [rng.normal(10 + i, 1 + 0.2 * i, 300) for i in range(5)]
    prof = GraphProfile()
    for c in chunks:
        prof.add('/operator0/det', 'detection', {'proc_ms_mean': float(c.mean()), 'proc_ms_std': float(c.std()),
                                                 'rate_hz': 30.0})
    mean, std = prof.nodes['/operator0/det'].proc_ms()
    allv = np.concatenate(chunks)
    assert math.isclose(mean, allv.mean(), rel_tol=1e-9)
    assert math.isclose(std, allv.std(), rel_tol=1e-9)


def test_table_orders_modules_along_the_pipeline_and_handles_missing_values():
    prof = GraphProfile()
    prof.add('/robot0/motion', 'motion', {'proc_ms_mean': 0.8, 'proc_ms_std': 0.1, 'rate_hz': 120.0})
    prof.add('/operator0/cam0_hand_detector', 'detection', {'rate_hz': 30.0})
    prof.add('/web', 'web', {'rate_hz': 'not-a-number'})
    lines = prof.table().splitlines()
    assert lines[2].startswith('detection') and lines[3].startswith('motion') and lines[4].startswith('web')
    assert '0.80 +- 0.10' in prof.table()
    assert 'motion 120Hz' in prof.live_line()


def test_stats_helpers():
    s = summarize_ms([1.0, 2.0, 3.0, 4.0])
    assert s['median'] == 2.5 and s['n'] == 4 and s['max'] == 4.0
    assert summarize_ms([])['n'] == 0
    r = RollingStats(window=3)
    for v in (1.0, float('nan'), 2.0, 3.0, 4.0):
        r.add(v)
    assert len(r) == 3 and r.summary()['median'] == 3.0      # NaN dropped, window kept
    t = [0.0]
    meter = RateMeter(window_s=1.0, clock=lambda: t[0])
    for i in range(31):
        t[0] = i / 30
        meter.tick()
    assert abs(meter.rate() - 30.0) < 1e-6


def test_footer_reports_latency_and_bag():
    prof = GraphProfile()
    prof.add('/robot0/motion', 'motion', {'target_to_command_ms_median': 25.0, 'target_to_command_ms_p99': 48.0})
    prof.add('/recorder', 'recorder', {'output': 'bags/demo_x'})
    text = prof.footer()
    assert 'median 25.0 ms, p99 48.0 ms' in text and 'bag: bags/demo_x' in text
    import json
    assert json.loads(prof.to_json())['e2e_latency_ms']['/robot0/motion'] == {'median': 25.0, 'p99': 48.0}
