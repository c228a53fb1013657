"""Monitor node: a one-line live status of the graph and a profiling summary at the end.

Subscribes ``/diagnostics`` (every node's DiagnosticsReporter) and prints, every
``status_period`` seconds, one line with each node's rate, processing time and
state. On shutdown it prints the Table II-style profile (per module: mean +- std
time, rate, input age) and writes it as JSON to ``summary_path`` (if set).

Parameters: :data:`PARAMETERS`. With ``duration`` and ``shutdown_on_exit`` in the graph, the
monitor's exit ends the whole graph; the duration counts from the moment the pipeline is up, so
start-up time such as the synthetic operator's first render does not eat into the demo.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray

from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_ros.node_common import AnyteleopNode, QOS_DIAGNOSTICS, parse_diagnostic_values, run_node
from anyteleop_core.profiling import GraphProfile


PARAMETERS = ParameterTable('monitor', [
    Param('status_period', 2.0, 's between status lines (0: none)', minimum=0.0),
    Param('summary_path', '', 'write the profile at the end as JSON here ("" = do not)'),
    Param('banner', '', 'printed once at start (e.g. the viewer URL)'),
    Param('duration', 0.0, 's to run once the pipeline is up (a node of `ready_module` reports a non-zero rate), '
          'then exit cleanly (0: until stopped)', minimum=0.0),
    Param('ready_module', 'detection', 'the module (diagnostics `hardware_id`) whose rate says the pipeline is up'),
])


class MonitorNode(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('monitor')
        p = self.declare_table(PARAMETERS)
        period = p['status_period']
        self.summary_path = p['summary_path']
        banner = p['banner']
        self.duration = p['duration']
        self.ready_module = p['ready_module']
        self.ready_at: float | None = None
        self.profile = GraphProfile()
        self.create_subscription(DiagnosticArray, '/diagnostics', self.on_diagnostics, QOS_DIAGNOSTICS)
        if period > 0:
            self.create_timer(period, self.print_status)
        if banner:
            print(banner, flush=True)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            values = parse_diagnostic_values(st)
            self.profile.add(st.name, st.hardware_id or 'unknown', values)
            rate = values.get('rate_hz')
            if (self.ready_at is None and st.hardware_id == self.ready_module and isinstance(rate, float)
                    and rate > 0):
                self.ready_at = time.monotonic()
                print(f'pipeline up ({st.name} at {rate:.0f} Hz)'
                      + (f': running for {self.duration:g} s' if self.duration > 0 else ''), flush=True)
        if self.duration > 0 and self.ready_at is not None and time.monotonic() - self.ready_at >= self.duration:
            raise SystemExit(0)

    def print_status(self) -> None:
        print(f'status: {self.profile.live_line()}', flush=True)

    def on_shutdown(self) -> None:
        print('profile (per node: processing time mean +- std, rate, age of its input):', flush=True)
        print(self.profile.table(), flush=True)
        footer = self.profile.footer()
        if footer:
            print(footer, flush=True)
        if self.summary_path:
            path = Path(self.summary_path)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(self.profile.to_json())
            print(f'profile written to {path}', flush=True)


def main(args=None) -> int:
    try:
        return run_node(MonitorNode, args)
    except SystemExit as e:          # the duration elapsed: a clean exit (the graph's cue to stop)
        return int(e.code or 0)


if __name__ == '__main__':
    sys.exit(main())
