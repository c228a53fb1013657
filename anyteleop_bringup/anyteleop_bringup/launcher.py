"""Start a node graph, one process per node, and supervise it (pure Python, no rclpy).

* every node's output is printed line by line, prefixed with ``[<node>]``;
* shutdown (Ctrl-C / SIGTERM of the launcher, the ``--duration`` end, a dying
  node) goes by role (:data:`anyteleop_bringup.graph.ROLES`): first the
  upstream nodes, then - after ``bridge_grace`` seconds in which the bridges,
  their commands gone stale, brake the robots to a stop - the bridges, then
  the recorders (so the bag holds the stop). Each group gets SIGINT, then
  SIGTERM, then SIGKILL after ``shutdown_timeout`` each. Ctrl-C, SIGTERM and
  the duration end exit 0;
* a node that dies (non-zero exit or killed by a signal) is reported with its
  name, exit code and last output lines, the graph is shut down and the
  launcher exits 1 - unless the node is marked ``respawn``, then it restarts;
* a recorder that exits while the graph runs, with any code (a SIGTERM of the
  recorder alone finalises its bag and exits 0), is a failure: the demo would
  go on unrecorded, so the graph is shut down and the launcher exits 1;
* another node that exits cleanly (code 0) is reported; the graph keeps running
  unless the node is marked ``shutdown_on_exit``;
* node processes die with the launcher even when it is SIGKILLed
  (``PR_SET_PDEATHSIG``, see :mod:`anyteleop_core.process`);
* a node's ``nice`` and ``cpus`` are set in its process before it execs; what
  the kernel refuses (a negative niceness without CAP_SYS_NICE, a CPU the
  machine lacks) is reported as a ``WARNING`` naming the node, which runs
  without it (docs/launcher.md "Scheduling").
"""
from __future__ import annotations

import collections
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import TextIO

from anyteleop_core import executables, process
from anyteleop_bringup.graph import Graph, NodeSpec, containers

LAST_LINES = 20
#: seconds the bridges get to brake to a stop after the upstream nodes stopped (a bridge holds once its
#: commands are older than its command timeout, 0.2 s by default, then brakes within its limits)
BRIDGE_GRACE_S = 1.0


def _describe_exit(code: int) -> str:
    if code < 0:
        try:
            return f'killed by {signal.Signals(-code).name}'
        except ValueError:
            return f'killed by signal {-code}'
    return f'exit code {code}'


class ManagedNode:
    """One process of the graph, with its output reader: a node, or a container of several nodes
    (graph ``container:``; :mod:`anyteleop_ros.container`), supervised as one node of role ``node``."""

    def __init__(self, spec: NodeSpec | list[NodeSpec], params_dir: Path, out: TextIO,
                 lock: threading.Lock) -> None:
        specs = spec if isinstance(spec, list) else [spec]
        self.members = specs
        if specs[0].container:
            spec = NodeSpec(name=specs[0].container, package='anyteleop_ros', executable='container',
                            env=specs[0].env, nice=specs[0].nice, cpus=specs[0].cpus, role='node',
                            shutdown_on_exit=any(s.shutdown_on_exit for s in specs))
        self.spec = spec
        self.out = out
        self.lock = lock
        self.last = collections.deque(maxlen=LAST_LINES)
        self.proc: subprocess.Popen | None = None
        self.reader: threading.Thread | None = None
        self.restarts = 0
        self.respawn_at: float | None = None
        if specs[0].container:
            self.argv = [sys.executable, '-m', 'anyteleop_ros.container']
            for s in specs:
                self.argv += (['--node', executables.entry_point(s.package, s.executable), s.executable]
                              + s.arguments + s.ros_args(self._inline_params(s, params_dir)))
        else:
            self.argv = (executables.resolve(spec.package, spec.executable) + spec.arguments
                         + spec.ros_args(self._inline_params(spec, params_dir)))

    @staticmethod
    def _inline_params(spec: NodeSpec, params_dir: Path) -> Path | None:
        """The node's inline parameters as a params file (None when it has none)."""
        if not spec.parameters:
            return None
        path = params_dir / f'{spec.fqn.strip("/").replace("/", "__")}.yaml'
        path.write_text(spec.ros_params_yaml())
        return path

    @property
    def label(self) -> str:
        return self.spec.fqn.lstrip('/')

    def start(self) -> list[str]:
        """Start the process; returns what of its ``nice`` / ``cpus`` the kernel refused (it runs anyway)."""
        env = dict(os.environ)
        env.setdefault('PYTHONUNBUFFERED', '1')
        env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
        env.update(self.spec.env)
        self.proc = process.spawn(self.argv, env=env, nice=self.spec.nice, cpus=self.spec.cpus)
        problems = process.check_scheduling(self.proc.pid, self.spec.nice, self.spec.cpus)
        self.reader = threading.Thread(target=self._read, args=(self.proc,), daemon=True)
        self.reader.start()
        return problems

    def _read(self, proc: subprocess.Popen) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            line = line.rstrip('\n')
            self.last.append(line)
            with self.lock:
                self.out.write(f'[{self.label}] {line}\n')
                self.out.flush()

    def poll(self) -> int | None:
        return None if self.proc is None else self.proc.poll()

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def join_output(self) -> None:
        if self.reader is not None:
            self.reader.join(timeout=2)


class Launcher:
    def __init__(self, graph: Graph, shutdown_timeout: float = 5.0, out: TextIO | None = None,
                 bridge_grace: float = BRIDGE_GRACE_S) -> None:
        self.graph = graph
        self.shutdown_timeout = shutdown_timeout
        self.bridge_grace = bridge_grace
        self.out = out or sys.stdout
        self.lock = threading.Lock()
        self._tmp = tempfile.TemporaryDirectory(prefix='anyteleop-launch-')
        # resolve every executable before starting anything; one process per node or per container
        groups = containers(graph.nodes)
        units: list[NodeSpec | list[NodeSpec]] = []
        for s in graph.nodes:
            if not s.container:
                units.append(s)
            elif groups[s.container][0] is s:
                units.append(groups[s.container])
        self.nodes = [ManagedNode(u, Path(self._tmp.name), self.out, self.lock) for u in units]
        self._stop_requested: str | None = None
        self.result = 0

    def say(self, text: str) -> None:
        with self.lock:
            self.out.write(f'[anyteleop] {text}\n')
            self.out.flush()

    def _warn_scheduling(self, n: ManagedNode, problems: list[str]) -> None:
        for p in problems:
            self.say(f'WARNING: {n.label}: {p}; the node runs without it')

    def _on_signal(self, signum, _frame) -> None:
        self._stop_requested = signal.Signals(signum).name

    def request_stop(self, reason: str = 'requested') -> None:
        self._stop_requested = reason

    def run(self, duration: float | None = None, install_signal_handlers: bool = True) -> int:
        old = {}
        if install_signal_handlers:
            for sig in (signal.SIGINT, signal.SIGTERM):
                old[sig] = signal.signal(sig, self._on_signal)
        try:
            self.say(f'starting {len(self.nodes)} node(s) of {self.graph.path}')
            for n in self.nodes:
                problems = n.start()
                self.say(f'started {n.label} (pid {n.proc.pid}): {" ".join(n.argv)}')
                self._warn_scheduling(n, problems)
            deadline = None if duration is None else time.monotonic() + duration
            while self._stop_requested is None:
                if deadline is not None and time.monotonic() >= deadline:
                    self._stop_requested = f'duration of {duration:g} s elapsed'
                    break
                self._check_nodes()
                time.sleep(0.05)
            self.say(f'shutting down ({self._stop_requested})')
            self._shutdown()
            return self.result
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)
            self._tmp.cleanup()

    def _check_nodes(self) -> None:
        now = time.monotonic()
        for n in self.nodes:
            if n.respawn_at is not None:
                if now >= n.respawn_at:
                    n.respawn_at = None
                    n.restarts += 1
                    problems = n.start()
                    self.say(f'respawned {n.label} (pid {n.proc.pid}, restart {n.restarts})')
                    self._warn_scheduling(n, problems)
                continue
            code = n.poll()
            if code is None:
                continue
            n.join_output()
            spec = n.spec
            if spec.respawn:
                self.say(f'node {n.label} exited ({_describe_exit(code)}); respawning in {spec.respawn_delay:g} s')
                n.respawn_at = now + spec.respawn_delay
                n.proc = None
            elif spec.role == 'recorder':
                tail = '\n'.join(f'    {line}' for line in n.last) or '    (no output)'
                self.say(f'ERROR: recorder {n.label} stopped ({_describe_exit(code)}) while the graph runs: the demo '
                         f'is no longer recorded; last output:\n{tail}')
                n.proc = None
                self.result = 1
                self._stop_requested = f'recorder {n.label} stopped'
            elif code == 0:
                self.say(f'node {n.label} finished (exit code 0)')
                n.proc = None
                if spec.shutdown_on_exit:
                    self._stop_requested = f'{n.label} finished'
            else:
                tail = '\n'.join(f'    {line}' for line in n.last) or '    (no output)'
                self.say(f'ERROR: node {n.label} died ({_describe_exit(code)}); last output:\n{tail}')
                n.proc = None
                self.result = 1
                self._stop_requested = f'{n.label} died'

    def _shutdown(self) -> None:
        for role in ('node', 'bridge', 'recorder'):
            group = [n for n in self.nodes if n.spec.role == role and n.alive()]
            if role == 'bridge' and group:
                self.say(f'upstream nodes stopped: giving {", ".join(n.label for n in group)} '
                         f'{self.bridge_grace:g} s to bring the robot to a stop')
                end = time.monotonic() + self.bridge_grace
                while time.monotonic() < end and any(n.alive() for n in group):
                    time.sleep(0.02)
                stopped = [n.label for n in group if not n.alive()]
                if stopped:
                    self.say(f'ERROR: bridge(s) {", ".join(stopped)} ended during the grace period, the robot '
                             f'may not have been stopped')
                    self.result = 1
            self._stop_group([n for n in group if n.alive()])
        for n in self.nodes:
            if n.proc is not None:
                code = n.proc.wait()
                process.signal_group(n.proc, signal.SIGKILL)   # stragglers of the group
                n.join_output()
                if code not in (0, -signal.SIGINT, -signal.SIGTERM):
                    self.say(f'node {n.label} ended with {_describe_exit(code)} during shutdown')
        self.say('all nodes stopped')

    def _stop_group(self, alive: list[ManagedNode]) -> None:
        if alive:
            self.say(f'stopping {", ".join(n.label for n in alive)}')
        for sig, wait in ((signal.SIGINT, self.shutdown_timeout), (signal.SIGTERM, self.shutdown_timeout),
                          (signal.SIGKILL, 5.0)):
            if not alive:
                break
            if sig != signal.SIGINT:
                self.say(f'{", ".join(n.label for n in alive)} still running: sending {sig.name}')
            for n in alive:
                process.signal_group(n.proc, sig)
            end = time.monotonic() + wait
            while time.monotonic() < end and any(n.alive() for n in alive):
                time.sleep(0.02)
            alive = [n for n in alive if n.alive()]
