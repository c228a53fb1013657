"""One parameter pattern: the declarations are the truth; params files, graphs and documents agree with them.

* every node executable has a parameter table (``test/parameter_docs.py`` lists them) and declares nothing
  outside it;
* every key of ``config/nodes/<node>.yaml`` is declared, with the declared type and default;
* every graph passes each node only parameters it declares, with values its table accepts;
* every document's parameter table is the one generated from the declarations, and no other hand-written
  parameter table is left in ``docs/``;
* a real node started with a misspelt parameter in its params file exits 2 naming node and parameter.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from anyteleop_bringup.graph import load_graph
from anyteleop_core.parameters import ParameterTable, value_type
from anyteleop_ros.testing import NodeProcess
from parameter_docs import BLOCK, NODES, ROOT, blocks

BY_EXECUTABLE = {n.executable: n for n in NODES}


def _defaults_file(path: str | Path) -> dict:
    data = yaml.safe_load(Path(ROOT, path).read_text())
    assert list(data) == ['/**'], f'{path}: a defaults file holds one "/**" entry'
    return data['/**']['ros__parameters']


def test_every_node_executable_has_a_table():
    scripts = set()
    for setup in ROOT.glob('anyteleop_*/setup.py'):
        scripts |= set(re.findall(r"'(\w+) = (anyteleop_\w+(?:\.\w+)*):main'", setup.read_text()))
    nodes = {(n.executable, n.module) for n in NODES}
    assert scripts - {('anyteleop', 'anyteleop_bringup.cli')} == nodes
    for n in NODES:
        table = n.table()
        assert isinstance(table, ParameterTable) and table.node == n.executable and len(table) > 0


def test_nodes_declare_parameters_only_through_their_table():
    calls = [f'{path.relative_to(ROOT)}:{i}' for path in ROOT.glob('anyteleop_*/anyteleop_*/**/*.py')
             if path.name != 'node_common.py'
             for i, line in enumerate(path.read_text().splitlines(), 1)
             if re.search(r'\.declare_parameters?\(', line)]
    assert not calls, calls


def test_every_defaults_file_belongs_to_a_node():
    files = {str(p.relative_to(ROOT)) for p in (ROOT / 'config/nodes').glob('*.yaml')}
    assert files == {n.params_file for n in NODES if n.params_file}


@pytest.mark.parametrize('node', [n for n in NODES if n.params_file], ids=lambda n: n.executable)
def test_defaults_file_agrees_with_the_declaration(node):
    table = node.table()
    wrong = []
    for key, value in _defaults_file(node.params_file).items():
        if key not in table:
            wrong.append(f'{key}: not declared by {node.executable}')
        elif value_type(value) != table[key].type:
            wrong.append(f'{key}: {value!r} is a {value_type(value) or "?"}, the declaration a {table[key].type}')
        elif value != table[key].default:
            wrong.append(f'{key}: {value!r} here, {table[key].default!r} declared')
    assert not wrong, f'{node.params_file}:\n' + '\n'.join(wrong)


def _graph_files():
    return sorted(p for p in (ROOT / 'config/graphs').glob('*.yaml'))


@pytest.mark.parametrize('path', _graph_files(), ids=lambda p: p.name)
def test_graphs_pass_nodes_only_declared_parameters(path):
    graph = load_graph(path)
    for spec in graph.nodes:
        table = BY_EXECUTABLE[spec.executable].table()
        values = {}
        for f in spec.params_files:
            for entry, body in yaml.safe_load(Path(f).read_text()).items():
                if entry in ('/**', spec.name, spec.fqn, spec.fqn.lstrip('/')):
                    values.update(body['ros__parameters'] or {})
        values.update(spec.parameters)
        table.read(values, where=f'{path.name}: node {spec.name}')      # raises naming node and parameter


def test_documents_show_the_generated_tables():
    docs = {p: p.read_text() for p in sorted((ROOT / 'docs').glob('*.md'))}
    found = {}
    for path, text in docs.items():
        for node, body in blocks(text).items():
            assert node in BY_EXECUTABLE, f'{path.name}: parameter block for an unknown node {node!r}'
            assert node not in found, f'{node}: parameter blocks in {found[node]} and {path.name}'
            found[node] = path.name
            assert body == BY_EXECUTABLE[node].table().markdown(), \
                f'{path.name}: the {node} table differs from its declaration (.venv/bin/python test/parameter_docs.py)'
    assert {n: Path(e.doc).name for n, e in BY_EXECUTABLE.items()} == found


def test_the_documents_have_no_other_parameter_table():
    """A hand-written table would drift again: every parameter table in docs/ is generated."""
    stray = []
    for path in sorted((ROOT / 'docs').glob('*.md')):
        outside = BLOCK.sub('', path.read_text())
        for line in outside.splitlines():
            if re.match(r'\|\s*(parameter|name)s?\s*\|\s*default', line, re.I):
                stray.append(f'{path.name}: {line}')
    assert not stray, stray


@pytest.mark.graph
def test_a_misspelt_parameter_stops_the_node_naming_node_and_parameter(tmp_path):
    params = tmp_path / 'feeder.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'robot': 'ur5_allegro', 'rate_hzz': 50.0}}}))
    with NodeProcess('anyteleop_motion', 'joint_state_feeder',
                     ros_args=['-r', '__ns:=/robot7', '-r', '__node:=feeder', '--params-file', str(params)]) as node:
        code = node.wait(60)
        out = node.output()
    assert code == 2, out
    assert "/robot7/feeder: unknown parameter 'rate_hzz' (did you mean 'rate_hz'?)" in out, out
    assert 'Traceback' not in out, out
