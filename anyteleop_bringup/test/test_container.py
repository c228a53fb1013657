"""Composition: nodes of a graph that share a ``container:`` run in one process (anyteleop_ros.container),
each with its own name, namespace, parameters and topics; bad container groups are rejected before
anything starts; a node that cannot be built ends its container with one FATAL line."""
import io
import threading

import psutil
import pytest
import yaml
from sensor_msgs.msg import JointState

from anyteleop_bringup.graph import GraphError, load_graph
from anyteleop_bringup.launcher import Launcher
from anyteleop_ros.container import parse_groups
from anyteleop_ros.testing import TopicProbe, wait_for

PUB = {'package': 'anyteleop_bringup', 'executable': 'sequence_publisher'}


def graph_file(tmp_path, nodes):
    p = tmp_path / 'graph.yaml'
    p.write_text(yaml.safe_dump({'nodes': nodes}))
    return p


def publisher(name, ns, container='unit', **params):
    return dict(PUB, name=name, namespace=ns, container=container,
                parameters={'joint_states_count': 100000, 'detections_count': 0, 'wait_for_subscribers': 0,
                            **params})


def test_container_groups_parse():
    assert parse_groups(['--node', 'a.b:main', 'x', '--ros-args', '-r', '__ns:=/n', '--node', 'c.d:main', 'y']) \
        == [('a.b:main', 'x', ['--ros-args', '-r', '__ns:=/n']), ('c.d:main', 'y', [])]
    for bad in ([], ['a.b:main', 'x'], ['--node', 'a.b:main'], ['--node', 'nomodule', 'x']):
        with pytest.raises(ValueError):
            parse_groups(bad)


@pytest.mark.parametrize('nodes, message', [
    ([publisher('a', '/a'), dict(publisher('b', '/b'), role='bridge')], 'runs in its own process'),
    ([publisher('a', '/a'), dict(publisher('b', '/b'), respawn=True)], 'cannot respawn'),
    ([publisher('a', '/a'), dict(publisher('b', '/b'), nice=5)], 'differ in nice'),
    ([publisher('a', '/a'), dict(publisher('b', '/b'), env={'X': '1'})], 'differ in env'),
    ([publisher('a', '/a'), dict(publisher('b', '/b'), cpus=[1])], 'differ in cpus'),
    ([publisher('a', '/a', container='not a name')], 'container: expected a name'),
])
def test_bad_container_groups_are_rejected(tmp_path, nodes, message):
    with pytest.raises(GraphError, match=message):
        load_graph(graph_file(tmp_path, nodes))


def _launch(graph):
    out = io.StringIO()
    launcher = Launcher(graph, out=out)
    thread = threading.Thread(target=launcher.run, kwargs={'install_signal_handlers': False}, daemon=True)
    thread.start()
    return launcher, thread, out


@pytest.mark.graph
def test_two_nodes_in_one_process_keep_their_names_parameters_and_topics(tmp_path):
    graph = load_graph(graph_file(tmp_path, [
        publisher('pub_a', '/opa', joint_states_rate=100.0),
        publisher('pub_b', '/opb', joint_states_rate=40.0),
        publisher('pub_c', '/opc', container='', joint_states_count=10),     # its own process
    ]))
    launcher, thread, out = _launch(graph)
    probe = TopicProbe('container_probe')
    try:
        assert [n.label for n in launcher.nodes] == ['unit', 'opc/pub_c']
        probe.subscribe('/opa/joint_states', JointState)
        probe.subscribe('/opb/joint_states', JointState)
        wait_for(lambda: probe.count('/opa/joint_states') > 50 and probe.count('/opb/joint_states') > 20, 120,
                 'joint states of both composed nodes')
        unit = launcher.nodes[0]
        assert unit.alive() and psutil.Process(unit.proc.pid).cmdline()[1:3] == ['-m', 'anyteleop_ros.container']
        # one process, two nodes: each its own name and namespace on the graph
        names = probe.node.get_node_names_and_namespaces()
        assert ('pub_a', '/opa') in names and ('pub_b', '/opb') in names, names
        # each its own parameters: the sequences are numbered per node at its own rate
        a, b = probe.get('/opa/joint_states'), probe.get('/opb/joint_states')
        span_a = (a[-1].header.stamp.sec + a[-1].header.stamp.nanosec * 1e-9) - \
            (a[0].header.stamp.sec + a[0].header.stamp.nanosec * 1e-9)
        span_b = (b[-1].header.stamp.sec + b[-1].header.stamp.nanosec * 1e-9) - \
            (b[0].header.stamp.sec + b[0].header.stamp.nanosec * 1e-9)
        assert len(a) / max(span_a, 1e-3) > 1.5 * len(b) / max(span_b, 1e-3), (len(a), span_a, len(b), span_b)
    finally:
        launcher.request_stop('test done')
        thread.join(timeout=60)
        probe.close()
    assert launcher.result == 0, out.getvalue()[-3000:]
    assert 'all nodes stopped' in out.getvalue()
    assert not any(n.alive() for n in launcher.nodes)


@pytest.mark.graph
def test_a_node_that_cannot_be_built_ends_its_container_with_one_fatal_line(tmp_path):
    graph = load_graph(graph_file(tmp_path, [
        publisher('pub_a', '/opa'),
        publisher('pub_b', '/opb', joint_states_rat=5.0),                 # a typo: unknown parameter
    ]))
    launcher, thread, out = _launch(graph)
    thread.join(timeout=120)
    text = out.getvalue()
    assert not thread.is_alive(), text[-3000:]
    assert launcher.result == 1, text[-3000:]
    assert 'ERROR: node unit died (exit code 2)' in text, text[-3000:]
    assert "[FATAL] ParameterError: /opb/pub_b: unknown parameter 'joint_states_rat'" in text, text[-3000:]
    assert 'Traceback' not in text


def test_a_container_is_one_command_line_of_node_groups(tmp_path):
    graph = load_graph(graph_file(tmp_path, [publisher('a', '/a'), publisher('b', '/b')]))
    argv = Launcher(graph, out=io.StringIO()).nodes[0].argv
    assert argv[1:3] == ['-m', 'anyteleop_ros.container'] and argv.count('--node') == 2
    assert argv.count('anyteleop_bringup.sequence_publisher:main') == 2 and '__ns:=/b' in argv
