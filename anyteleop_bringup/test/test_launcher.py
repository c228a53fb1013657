"""The launcher with real node processes: clean Ctrl-C, a dying node, respawn, no orphans
after SIGKILL, bad graphs rejected before anything starts."""
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
import yaml

from anyteleop_core import process
from anyteleop_core.bag import read_bag
from anyteleop_ros.testing import wait_for

pytestmark = pytest.mark.graph

PUB = {'name': 'pub', 'package': 'anyteleop_bringup', 'executable': 'sequence_publisher'}


class LauncherProcess:
    def __init__(self, graph: Path, *extra: str):
        self.proc = process.spawn([sys.executable, '-m', 'anyteleop_bringup.cli', 'launch', str(graph), *extra],
                                  env=dict(os.environ, PYTHONUNBUFFERED='1'))
        self.lines: list[str] = []
        self.times: list[float] = []      # arrival time of each line (monotonic)
        import threading
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self):
        for line in self.proc.stdout:
            self.times.append(time.monotonic())
            self.lines.append(line.rstrip('\n'))

    def text(self) -> str:
        return '\n'.join(self.lines)

    def wait(self, timeout=60) -> int:
        code = self.proc.wait(timeout=timeout)
        self._t.join(timeout=2)
        return code


def graph_file(tmp_path, nodes, name='graph.yaml') -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump({'nodes': nodes}))
    return p


def node_pids(launcher: LauncherProcess) -> list[int]:
    return [c.pid for c in psutil.Process(launcher.proc.pid).children(recursive=True)]


def test_ctrl_c_stops_every_node_cleanly_and_finalises_the_bag(tmp_path):
    bag = tmp_path / 'bag'
    g = graph_file(tmp_path, [
        dict(PUB, parameters={'joint_states_count': 100000, 'detections_count': 100000, 'wait_for_subscribers': 0}),
        {'name': 'recorder', 'package': 'anyteleop_bringup', 'executable': 'recorder',
         'parameters': {'output': str(bag), 'topics': ['/joint_states']}},
    ])
    la = LauncherProcess(g)
    wait_for(lambda: 'recording /joint_states' in la.text() and 'publishing' in la.text(), 30,
             'recorder and publisher up')
    pids = node_pids(la)
    assert len(pids) >= 2
    time.sleep(0.5)   # let some messages flow
    la.proc.send_signal(signal.SIGINT)
    assert la.wait() == 0, la.text()
    out = la.text()
    assert '[anyteleop] all nodes stopped' in out
    assert 'died' not in out and 'SIGKILL' not in out
    assert '[recorder]' in out and '[pub]' in out            # output prefixed by node name
    assert not any(psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE for p in pids)
    assert len(read_bag(bag)['/joint_states']) > 10


def test_dying_node_is_reported_and_the_graph_stops_nonzero(tmp_path):
    g = graph_file(tmp_path, [
        dict(PUB, name='long', parameters={'joint_states_count': 100000, 'detections_count': 100000,
                                            'wait_for_subscribers': 0}),
        dict(PUB, name='bad', parameters={'joint_states_rate': -1.0}),   # constructor error -> exit 2
    ])
    la = LauncherProcess(g)
    code = la.wait()
    out = la.text()
    assert code == 1, out
    assert 'ERROR: node bad died (exit code 2)' in out
    assert 'rates must be positive' in out                 # its last lines are shown
    assert 'all nodes stopped' in out


def test_respawned_node_restarts_instead_of_failing_the_graph(tmp_path):
    g = graph_file(tmp_path, [dict(PUB, name='flaky', parameters={'joint_states_rate': -1.0},
                                   respawn=True, respawn_delay=0.2)])
    la = LauncherProcess(g, '--duration', '6')
    assert la.wait() == 0, la.text()
    assert 'respawned flaky' in la.text()


def test_nice_lowers_a_nodes_priority(tmp_path):
    g = graph_file(tmp_path, [dict(PUB, name='low', nice=7,
                                   parameters={'joint_states_count': 100000, 'wait_for_subscribers': 0})])
    la = LauncherProcess(g, '--duration', '20')
    wait_for(lambda: 'publishing' in la.text(), 30, 'the node up')
    (pid,) = [p for p in node_pids(la) if 'sequence_publisher' in ' '.join(psutil.Process(p).cmdline())]
    assert psutil.Process(pid).nice() == min(os.nice(0) + 7, 19)     # added to the launcher's own niceness
    la.proc.send_signal(signal.SIGINT)
    assert la.wait() == 0


def test_scheduling_keys_reach_every_thread_and_a_refused_one_is_named(tmp_path):
    """cpus and a negative nice are applied to the node process before it starts (so to all its threads);
    a CPU this machine does not have is refused by the kernel: the launcher names it and the node runs."""
    allowed = sorted(os.sched_getaffinity(0))
    delta = -2 if os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_NICE)[0] > 20 - os.nice(0) + 2 else 3
    g = graph_file(tmp_path, [
        dict(PUB, name='pinned', nice=delta, cpus=[allowed[-1]],
             parameters={'joint_states_count': 100000, 'wait_for_subscribers': 0}),
        dict(PUB, name='nowhere', cpus=[4095], namespace='/other',
             parameters={'joint_states_count': 100000, 'wait_for_subscribers': 0})])
    la = LauncherProcess(g, '--duration', '30')
    wait_for(lambda: la.text().count('publishing') >= 2, 30, 'both nodes up')
    by_name = {}
    for pid in node_pids(la):
        cmd = ' '.join(psutil.Process(pid).cmdline())
        if 'sequence_publisher' in cmd:
            by_name['pinned' if '__node:=pinned' in cmd else 'nowhere'] = psutil.Process(pid)
    pinned = by_name['pinned']
    assert pinned.nice() == max(-20, min(19, os.nice(0) + delta))
    threads = [t.id for t in pinned.threads()]
    assert len(threads) > 1 and all(os.sched_getaffinity(t) == {allowed[-1]} for t in threads)
    assert os.sched_getaffinity(by_name['nowhere'].pid) == set(allowed)
    assert 'WARNING: other/nowhere: CPU affinity [4095] not applied' in la.text(), la.text()
    assert 'WARNING: pinned' not in la.text()
    la.proc.send_signal(signal.SIGINT)
    assert la.wait() == 0, la.text()


def test_sigkill_of_the_launcher_leaves_no_node_behind(tmp_path):
    g = graph_file(tmp_path, [
        dict(PUB, name=f'p{i}', parameters={'joint_states_count': 100000, 'wait_for_subscribers': 0})
        for i in range(2)])
    la = LauncherProcess(g)
    wait_for(lambda: la.text().count('publishing') >= 2, 30, 'both nodes publishing')
    pids = node_pids(la)
    assert len(pids) >= 2
    la.proc.kill()
    la.wait()

    def all_gone():
        return not any(psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE for p in pids)
    wait_for(all_gone, 10, 'node processes to die with the launcher')


def test_bad_graph_is_rejected_and_nothing_starts(tmp_path):
    g = graph_file(tmp_path, [PUB, dict(PUB, name='x', executable='not_an_executable')])
    r = subprocess.run([sys.executable, '-m', 'anyteleop_bringup.cli', 'launch', str(g)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert str(g) in r.stderr and "nodes[1] (x)" in r.stderr and "has no executable 'not_an_executable'" in r.stderr
    assert 'nothing was started' in r.stderr
    assert 'started' not in r.stdout


def test_check_prints_commands(tmp_path):
    g = graph_file(tmp_path, [dict(PUB, namespace='/operator0'), dict(PUB, name='low', nice=5, cpus=[0])])
    r = subprocess.run([sys.executable, '-m', 'anyteleop_bringup.cli', 'check', str(g)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert '/operator0/pub:' in r.stdout and '__ns:=/operator0' in r.stdout
    assert '/low [nice +5] [cpus [0]]:' in r.stdout


def test_a_recorder_that_stops_is_a_failure_that_stops_the_graph(tmp_path):
    """SIGTERM of the recorder alone finalises its bag and exits 0; the launcher must not count that as a
    node that finished: the demo would go on unrecorded."""
    bag = tmp_path / 'bag'
    g = graph_file(tmp_path, [
        dict(PUB, parameters={'joint_states_count': 100000, 'detections_count': 100000, 'wait_for_subscribers': 0}),
        {'name': 'recorder', 'package': 'anyteleop_bringup', 'executable': 'recorder',
         'parameters': {'output': str(bag), 'topics': ['/joint_states']}},
    ])
    la = LauncherProcess(g, '--duration', '60')
    wait_for(lambda: 'publishing' in la.text() and 'recording /joint_states' in la.text(), 30,
             'recorder and publisher up')
    time.sleep(0.5)
    (rec,) = [p for p in node_pids(la) if 'recorder_node' in ' '.join(psutil.Process(p).cmdline())]
    os.kill(rec, signal.SIGTERM)
    assert la.wait(timeout=40) == 1, la.text()
    out = la.text()
    assert 'ERROR: recorder recorder stopped (exit code 0) while the graph runs' in out
    assert 'finalised' in out and 'all nodes stopped' in out
    assert len(read_bag(bag)['/joint_states']) > 0


def test_shutdown_stops_upstream_nodes_then_bridges_after_a_grace_then_recorders(tmp_path):
    bag = tmp_path / 'bag'
    long = {'joint_states_count': 100000, 'detections_count': 100000, 'wait_for_subscribers': 0}
    g = graph_file(tmp_path, [
        dict(PUB, name='bridge', role='bridge', namespace='/robot0', parameters=long),
        {'name': 'recorder', 'package': 'anyteleop_bringup', 'executable': 'recorder',
         'parameters': {'output': str(bag), 'topics': ['/joint_states']}},
        dict(PUB, name='upstream', parameters=long),
    ])
    la = LauncherProcess(g, '--bridge-grace', '1.5')

    def seen(text):
        return next((i for i, line in enumerate(la.lines) if text in line), None)
    wait_for(lambda: la.text().count('publishing') >= 2 and 'recording /joint_states' in la.text(), 30, 'all up')
    la.proc.send_signal(signal.SIGINT)
    assert la.wait() == 0, la.text()
    order = [seen('[anyteleop] stopping upstream'),
             seen('upstream nodes stopped: giving robot0/bridge 1.5 s to bring the robot to a stop'),
             seen('[anyteleop] stopping robot0/bridge'), seen('[anyteleop] stopping recorder'),
             seen('[anyteleop] all nodes stopped')]
    assert None not in order and order == sorted(order), la.text()
    assert la.times[order[2]] - la.times[order[1]] >= 1.5     # the bridge kept running through the grace
    assert (bag / 'metadata.yaml').exists()


def test_a_misspelt_parameter_in_a_params_file_fails_the_graph_naming_node_and_parameter(tmp_path):
    params = tmp_path / 'pub.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'joint_states_rat': 50.0}}}))
    g = graph_file(tmp_path, [dict(PUB, namespace='/robot0', params_files=[str(params)])])
    la = LauncherProcess(g, '--duration', '60')
    assert la.wait() == 1, la.text()
    out = la.text()
    assert 'ERROR: node robot0/pub died (exit code 2)' in out
    assert "/robot0/pub: unknown parameter 'joint_states_rat' (did you mean 'joint_states_rate'?)" in out, out
