"""Monitor node: a one-line live status of the graph and a profiling summary at the end.

Subscribes ``/diagnostics`` (every node's DiagnosticsReporter) and prints, every
``status_period`` seconds, one line with each node's rate, processing time and
state. On shutdown it prints the Table II-style profile (per module: mean +- std
time, rate, input age) and writes it as JSON to ``summary_path`` (if set).

Parameters: ``status_period`` (s, default 2.0; 0 disables the live line),
``summary_path`` (str, default ''), ``banner`` (str: printed once at start, e.g. the viewer URL).
"""
from __future__ import annotations

import sys
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from anyteleop_bringup.node_common import QOS_DIAGNOSTICS, parse_diagnostic_values, run_node
from anyteleop_bringup.profiling import GraphProfile


class MonitorNode(Node):
    def __init__(self) -> None:
        super().__init__('monitor')
        period = float(self.declare_parameter('status_period', 2.0).value)
        self.summary_path = self.declare_parameter('summary_path', '').value
        banner = self.declare_parameter('banner', '').value
        self.profile = GraphProfile()
        self.create_subscription(DiagnosticArray, '/diagnostics', self.on_diagnostics, QOS_DIAGNOSTICS)
        if period > 0:
            self.create_timer(period, self.print_status)
        if banner:
            print(banner, flush=True)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            self.profile.add(st.name, st.hardware_id or 'unknown', parse_diagnostic_values(st))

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
    return run_node(MonitorNode, args)


if __name__ == '__main__':
    sys.exit(main())
