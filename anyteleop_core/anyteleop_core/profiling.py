"""Graph profiling from ``/diagnostics`` snapshots (pure Python, no rclpy).

Each node's DiagnosticsReporter publishes, once a second, the mean and std of
its processing time over its last 300 outputs, its rate, and the age of its
input. :class:`GraphProfile` pools those snapshots over a run into the form of
the paper's Table II (per module: mean +- std time), plus rates and input
ages, and formats a live one-line status.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

# modules in pipeline order (Table II order); unknown modules go last
MODULE_ORDER = ('camera', 'detection', 'fusion', 'retargeting', 'motion', 'sim', 'bridge', 'web', 'recorder')


@dataclass
class NodeProfile:
    name: str
    module: str
    snapshots: int = 0
    proc_means: list[float] = field(default_factory=list)
    proc_vars: list[float] = field(default_factory=list)
    rates: list[float] = field(default_factory=list)
    age_medians: list[float] = field(default_factory=list)
    age_p99s: list[float] = field(default_factory=list)
    last: dict = field(default_factory=dict)

    def add(self, values: dict) -> None:
        self.snapshots += 1
        self.last = values
        if isinstance(values.get('rate_hz'), float):
            self.rates.append(values['rate_hz'])
        m, s = values.get('proc_ms_mean'), values.get('proc_ms_std')
        if isinstance(m, float) and isinstance(s, float) and math.isfinite(m) and math.isfinite(s):
            self.proc_means.append(m)
            self.proc_vars.append(s * s)
        a = values.get('input_age_ms_median')
        if isinstance(a, float) and math.isfinite(a):
            self.age_medians.append(a)
        a = values.get('input_age_ms_p99')
        if isinstance(a, float) and math.isfinite(a):
            self.age_p99s.append(a)

    def proc_ms(self) -> tuple[float, float] | None:
        """Pooled mean and std of the processing time over the run."""
        if not self.proc_means:
            return None
        n = len(self.proc_means)
        mean = sum(self.proc_means) / n
        second = sum(v + m * m for v, m in zip(self.proc_vars, self.proc_means)) / n
        return mean, math.sqrt(max(second - mean * mean, 0.0))

    def rate_hz(self) -> float | None:
        # ignore the start-up snapshots (rate still ramping up) when there are enough
        r = self.rates[2:] if len(self.rates) > 4 else self.rates
        return sum(r) / len(r) if r else None

    def summary(self) -> dict:
        p = self.proc_ms()
        age = sorted(self.age_medians)
        return {
            'module': self.module,
            'proc_ms_mean': p[0] if p else None,
            'proc_ms_std': p[1] if p else None,
            'rate_hz': self.rate_hz(),
            'input_age_ms_median': age[len(age) // 2] if age else None,
            'input_age_ms_p99_max': max(self.age_p99s) if self.age_p99s else None,
            'rejected_total': self.last.get('rejected_total'),
            'snapshots': self.snapshots,
        }


class GraphProfile:
    def __init__(self) -> None:
        self.nodes: dict[str, NodeProfile] = {}

    def add(self, name: str, module: str, values: dict) -> None:
        node = self.nodes.get(name)
        if node is None:
            node = self.nodes[name] = NodeProfile(name, module)
        node.add(values)

    def ordered(self) -> list[NodeProfile]:
        def key(n: NodeProfile):
            idx = MODULE_ORDER.index(n.module) if n.module in MODULE_ORDER else len(MODULE_ORDER)
            return idx, n.name
        return sorted(self.nodes.values(), key=key)

    def summary(self) -> dict:
        return {n.name: n.summary() for n in self.ordered()}

    def live_line(self) -> str:
        parts = []
        for n in self.ordered():
            v = n.last
            rate = v.get('rate_hz')
            proc = v.get('proc_ms_median')
            short = n.name.rsplit('/', 1)[-1]
            text = f'{short} {rate:.0f}Hz' if isinstance(rate, float) else short
            if isinstance(proc, float):
                text += f' {proc:.1f}ms'
            state = v.get('tracking_state') or v.get('state')
            if isinstance(state, str):
                text += f' [{state}]'
            parts.append(text)
        return ' | '.join(parts) or 'waiting for /diagnostics'

    def table(self) -> str:
        """Table II form: module, node, time mean +- std (ms), rate (Hz), input age (ms)."""
        rows = [('module', 'node', 'time (ms)', 'rate (Hz)', 'input age (ms)')]
        for n in self.ordered():
            s = n.summary()
            t = f"{s['proc_ms_mean']:.2f} +- {s['proc_ms_std']:.2f}" if s['proc_ms_mean'] is not None else '-'
            r = f"{s['rate_hz']:.1f}" if s['rate_hz'] is not None else '-'
            a = f"{s['input_age_ms_median']:.1f}" if s['input_age_ms_median'] is not None else '-'
            rows.append((n.module, n.name, t, r, a))
        widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
        lines = ['  '.join(c.ljust(w) for c, w in zip(r, widths)) for r in rows]
        lines.insert(1, '  '.join('-' * w for w in widths))
        return '\n'.join(lines)

    def last_values(self, key: str) -> dict[str, float | str]:
        """The latest value of a diagnostics key, per node that reports it."""
        return {n.name: n.last[key] for n in self.ordered() if key in n.last}

    def footer(self) -> str:
        """End-to-end latency (the motion nodes' capture -> first command) and where the bag is."""
        lines = []
        med, p99 = self.last_values('target_to_command_ms_median'), self.last_values('target_to_command_ms_p99')
        for node, m in med.items():
            if isinstance(m, float):
                p = p99.get(node)
                lines.append(f'end-to-end latency {node} (camera capture -> first joint command): median {m:.1f} ms'
                             + (f', p99 {p:.1f} ms' if isinstance(p, float) else '') + ' (last 300 targets)')
        for node, out in self.last_values('output').items():
            lines.append(f'bag: {out} (written by {node})')
        return '\n'.join(lines)

    def to_json(self) -> str:
        data = self.summary()
        return json.dumps({'nodes': data, 'e2e_latency_ms': {
            n: {'median': m, 'p99': self.last_values('target_to_command_ms_p99').get(n)}
            for n, m in self.last_values('target_to_command_ms_median').items()}}, indent=2)
