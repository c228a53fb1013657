"""Graph file parsing and validation: every bad input is one clear error naming file and key."""
import os
import subprocess
from pathlib import Path

import pytest
import yaml

from anyteleop_core import executables
from anyteleop_bringup.graph import GraphError, NodeSpec, load_graph


def write(tmp_path: Path, data, name='g.yaml') -> Path:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return p


NODE = {'name': 'pub', 'package': 'anyteleop_bringup', 'executable': 'sequence_publisher'}


def test_minimal_graph_and_ros_args(tmp_path):
    g = load_graph(write(tmp_path, {'nodes': [dict(NODE, namespace='/operator0', parameters={'a': 1},
                                                     remappings={'x': '/y'})]}),
                   executable_check=executables.resolve)
    (spec,) = g.nodes
    assert spec.fqn == '/operator0/pub'
    args = spec.ros_args(Path('/tmp/p.yaml'))
    assert args[:3] == ['--ros-args', '-r', '__node:=pub']
    assert '__ns:=/operator0' in args and 'x:=/y' in args
    assert args[args.index('--params-file') + 1] == '/tmp/p.yaml'
    params = yaml.safe_load(spec.ros_params_yaml())
    assert params == {'/operator0/pub': {'ros__parameters': {'a': 1}}}


def test_substitutions_and_overrides(tmp_path, monkeypatch):
    monkeypatch.setenv('ANYTELEOP_TEST_VALUE', 'from-env')
    g = load_graph(write(tmp_path, {
        'args': {'rate': 30, 'flag': False},
        'nodes': [dict(NODE, parameters={'rate': '${arg:rate}', 'path': '${repo}/x', 'e': '${env:ANYTELEOP_TEST_VALUE}',
                                         'd': '${env:ANYTELEOP_UNSET_VAR:-dflt}'}),
                  dict(NODE, name='off', enabled='${arg:flag}')]}),
        overrides={'rate': '60'})
    (spec,) = g.nodes        # the disabled node is dropped
    assert spec.parameters['rate'] == 60           # typed, from the override
    assert spec.parameters['path'].endswith('/x') and Path(spec.parameters['path']).parent.is_dir()
    assert spec.parameters['e'] == 'from-env' and spec.parameters['d'] == 'dflt'


@pytest.mark.parametrize('data, expected', [
    ('nodes: [ {name: a, package: b', 'malformed YAML'),
    ({'nodes': []}, 'nodes: expected a non-empty list'),
    ({'nodez': [NODE]}, "unknown top-level key(s) ['nodez']"),
    ({'nodes': [{'name': 'a', 'package': 'anyteleop_bringup'}]}, 'nodes[0].executable: required'),
    ({'nodes': [dict(NODE, executable='no_such_exe')]}, "has no executable 'no_such_exe'"),
    ({'nodes': [dict(NODE, package='no_such_package')]}, "package 'no_such_package' is not installed"),
    ({'nodes': [dict(NODE, name='bad-name')]}, 'is not a valid ROS node name'),
    ({'nodes': [dict(NODE, namespace='relative')]}, 'is not an absolute ROS namespace'),
    ({'nodes': [dict(NODE, parameters={'x': None})]}, 'nodes[0] (pub).parameters.x: a ROS parameter must be'),
    ({'nodes': [dict(NODE, parameters={'x': []})]}, 'an empty list has no ROS parameter type'),
    ({'nodes': [dict(NODE, parameters={'x': [1, 'a']})]}, 'must hold one scalar type'),
    ({'nodes': [dict(NODE, params_files=['config/none.yaml'])]}, 'params file'),
    ({'nodes': [dict(NODE, parameters={'r': '${arg:missing}'})]}, 'unknown argument ${arg:missing}'),
    ({'nodes': [dict(NODE, parameters={'r': '${foo}'})]}, 'unknown substitution ${foo}'),
    ({'nodes': [dict(NODE, respawn='yes')]}, 'respawn: expected true or false'),
    ({'nodes': [NODE, NODE]}, 'duplicate node /pub'),
    ({'nodes': [dict(NODE, colour='red')]}, "unknown key(s) ['colour']"),
    ({'nodes': [dict(NODE, role='driver')]}, 'nodes[0] (pub).role: expected one of node, bridge, recorder'),
    ({'nodes': [dict(NODE, name='rec', executable='recorder', respawn=True)]}, 'a recorder cannot respawn'),
])
def test_bad_graphs_are_rejected_with_file_and_key(tmp_path, data, expected):
    path = write(tmp_path, data)
    with pytest.raises(GraphError) as e:
        load_graph(path, executable_check=executables.resolve)
    assert str(path) in str(e.value)
    assert expected in str(e.value)


def test_missing_file_and_undeclared_override(tmp_path):
    with pytest.raises(GraphError, match='does not exist'):
        load_graph(tmp_path / 'nope.yaml')
    with pytest.raises(GraphError, match='is not declared'):
        load_graph(write(tmp_path, {'nodes': [NODE]}), overrides={'speed': '3'})


def test_bad_params_file_content(tmp_path):
    pf = tmp_path / 'p.yaml'
    pf.write_text(yaml.safe_dump({'node': {'parameters': {'a': 1}}}))
    with pytest.raises(GraphError, match='needs a "ros__parameters" mapping'):
        load_graph(write(tmp_path, {'nodes': [dict(NODE, params_files=[str(pf)])]}))


def test_every_graph_in_config_is_valid():
    graphs = sorted((Path(__file__).resolve().parents[2] / 'config' / 'graphs').glob('*.yaml'))
    for g in graphs:
        load_graph(g, executable_check=executables.resolve)


def test_include_adds_nodes_with_their_args(tmp_path):
    part = write(tmp_path, {'args': {'ns': '/robot9', 'rate': 1.0},
                            'nodes': [dict(NODE, namespace='${arg:ns}', parameters={'r': '${arg:rate}'})]}, 'part.yaml')
    main = write(tmp_path, {'args': {'robot_ns': '/robot0'},
                            'nodes': [NODE],
                            'include': [{'file': str(part), 'args': {'ns': '${arg:robot_ns}', 'rate': 2.5}},
                                        {'file': str(part)}]})
    g = load_graph(main, executable_check=executables.resolve)
    assert [n.fqn for n in g.nodes] == ['/pub', '/robot0/pub', '/robot9/pub']
    assert g.nodes[1].parameters == {'r': 2.5} and g.nodes[2].parameters == {'r': 1.0}


def test_bad_includes(tmp_path):
    part = write(tmp_path, {'nodes': [NODE]}, 'part.yaml')
    with pytest.raises(GraphError, match=r'include\[0\].*duplicate node /pub'):
        load_graph(write(tmp_path, {'nodes': [NODE], 'include': [{'file': str(part)}]}))
    with pytest.raises(GraphError, match=r"include\[0\]: .*argument x:=1 is not declared"):
        load_graph(write(tmp_path, {'include': [{'file': str(part), 'args': {'x': 1}}]}))
    with pytest.raises(GraphError, match=r'include\[0\]: .*does not exist'):
        load_graph(write(tmp_path, {'include': [{'file': 'nope.yaml'}]}))
    loop = tmp_path / 'loop.yaml'
    loop.write_text(yaml.safe_dump({'include': [{'file': str(loop)}]}))
    with pytest.raises(GraphError, match='nested deeper'):
        load_graph(loop)


def test_list_args_keep_their_type(tmp_path):
    g = load_graph(write(tmp_path, {'args': {'topics': ['/a', '/b']},
                                    'nodes': [dict(NODE, parameters={'topics': '${arg:topics}'})]}))
    assert g.nodes[0].parameters['topics'] == ['/a', '/b']


def test_nice(tmp_path):
    g = load_graph(write(tmp_path, {'nodes': [dict(NODE, nice=10), dict(NODE, name='urgent', nice=-5)]}))
    assert [n.nice for n in g.nodes] == [10, -5]
    for bad in (-21, 20, 1.5, True, 'high'):
        with pytest.raises(GraphError, match=r'nice: expected an integer niceness -20\.\.19'):
            load_graph(write(tmp_path, {'nodes': [dict(NODE, nice=bad)]}))


def test_command_prefix_gives_another_launcher_the_nice_and_cpus(tmp_path):
    g = load_graph(write(tmp_path, {'nodes': [dict(NODE, nice=-5, cpus=[1]), dict(NODE, name='b', cpus=[0, 1]),
                                              dict(NODE, name='c', nice=10), dict(NODE, name='d')]}))
    prefixes = [n.command_prefix() for n in g.nodes]
    assert prefixes == [['nice', '-n', '-5', 'taskset', '--cpu-list', '1'], ['taskset', '--cpu-list', '0,1'],
                        ['nice', '-n', '10'], []]
    # the prefixes run: the command they start has that niceness (added to ours) and that affinity
    stat = subprocess.run(prefixes[2] + ['cat', '/proc/self/stat'], capture_output=True, text=True, timeout=30)
    assert int(stat.stdout.rsplit(')', 1)[1].split()[16]) == min(os.nice(0) + 10, 19)
    status = subprocess.run(prefixes[0][3:] + ['cat', '/proc/self/status'], capture_output=True, text=True, timeout=30)
    assert 'Cpus_allowed_list:\t1\n' in status.stdout


def test_cpus(tmp_path):
    g = load_graph(write(tmp_path, {'args': {'motion_cpus': [1], 'sim_cpus': []}, 'nodes': [
        dict(NODE, cpus=[1, 0, 1]), dict(NODE, name='b', cpus='${arg:motion_cpus}'), dict(NODE, name='c', cpus=''),
        dict(NODE, name='d'), dict(NODE, name='e', cpus='${arg:sim_cpus}')]}), {'sim_cpus': '0,1'})
    assert [n.cpus for n in g.nodes] == [[0, 1], [1], [], [], [0, 1]]
    for given, expect in (('1', [1]), ('[1, 0]', [0, 1]), ('', []), ('[]', [])):   # command-line overrides
        g = load_graph(write(tmp_path, {'args': {'c': [0]}, 'nodes': [dict(NODE, cpus='${arg:c}')]}), {'c': given})
        assert g.nodes[0].cpus == expect, given
    for bad in ([-1], ['0'], [True], {'a': 1}, 'x', '-1', 1.5):
        with pytest.raises(GraphError, match='cpus: expected a list of CPU numbers'):
            load_graph(write(tmp_path, {'nodes': [dict(NODE, cpus=bad)]}))


def test_roles_default_by_executable_and_a_graph_can_set_them(tmp_path):
    g = load_graph(write(tmp_path, {'nodes': [
        NODE, dict(NODE, name='rec', executable='recorder'),
        {'name': 'sim', 'package': 'anyteleop_sim_bridge', 'executable': 'sim_bridge'},
        {'name': 'real', 'package': 'anyteleop_sim_bridge', 'executable': 'real_bridge'},
        dict(NODE, name='driver', role='bridge')]}), executable_check=executables.resolve)
    assert [n.role for n in g.nodes] == ['node', 'recorder', 'bridge', 'bridge', 'bridge']
    assert NodeSpec(name='r', package='anyteleop_bringup', executable='recorder').role == 'recorder'
