"""anyteleop_core.parameters: typed rows, values read through the one Reader, unknown names, the docs table."""
import pytest

from anyteleop_core.parameters import Param, ParameterError, ParameterTable, format_value, value_type

TABLE = ParameterTable('demo_node', [
    Param('rate', 30.0, 'frames per second', positive=True),
    Param('count', 0, 'frames to send (0 = no limit)', minimum=0),
    Param('pace', 'realtime', 'how files are paced', choices=('realtime', 'max')),
    Param('device', '0', 'webcam index or /dev/videoN', text=True),
    Param('names', [''], 'joint order; [""] = the model order'),
    Param('offset', [0.4, 0.0, 0.4], 'metres | base frame'),
    Param('loop', True, 'restart at the end'),
])


def test_types_come_from_the_defaults():
    assert [p.type for p in TABLE] == ['double', 'integer', 'string', 'string', 'string_array', 'double_array',
                                       'bool']
    assert value_type(1.0) == 'double' and value_type(1) == 'integer' and value_type(True) == 'bool'
    assert value_type([1, 2.0]) == 'double_array' and value_type([1, 2]) == '' and value_type([]) == ''


@pytest.mark.parametrize('kwargs, message', [
    (dict(default=[]), 'has no parameter type'),
    (dict(default='a', minimum=0), 'a range needs a number'),
    (dict(default=1.0, choices=('a',)), 'choices need a string'),
    (dict(default='c', choices=('a', 'b')), "default 'c' is not one of"),
    (dict(default=1, text=True), 'text needs a string'),
])
def test_a_bad_declaration_is_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Param('x', description='', **kwargs)


def test_a_name_declared_twice_is_refused():
    with pytest.raises(ValueError, match="parameter 'a' declared twice"):
        ParameterTable('n', [Param('a', 1, ''), Param('a', 2, '')])


def test_read_gives_defaults_and_converted_values():
    assert TABLE.read({}) == TABLE.defaults()
    v = TABLE.read({'rate': 15, 'device': 2, 'offset': [1, 2, 3], 'names': [], 'count': 4.0})
    assert v['rate'] == 15.0 and isinstance(v['rate'], float)
    assert v['device'] == '2' and v['offset'] == [1.0, 2.0, 3.0] and v['names'] == [] and v['count'] == 4


@pytest.mark.parametrize('values, message', [
    ({'rate': 0}, 'node /a/b: parameter rate: must be > 0, got 0.0'),
    ({'rate': 'fast'}, "node /a/b: parameter rate: expected a number, got 'fast'"),
    ({'rate': True}, 'node /a/b: parameter rate: expected a number, got True'),
    ({'count': -1}, 'node /a/b: parameter count: must be >= 0, got -1'),
    ({'count': 1.5}, 'node /a/b: parameter count: expected an integer, got 1.5'),
    ({'pace': 'slow'}, "node /a/b: parameter pace: expected one of realtime, max, got 'slow'"),
    ({'device': True}, 'node /a/b: parameter device: expected a string, got True'),
    ({'names': 'a'}, "node /a/b: parameter names: expected a list of strings, got 'a'"),
    ({'offset': ['x']}, "node /a/b: parameter offset: expected a list of numbers, got \\['x'\\]"),
    ({'loop': 'yes'}, "node /a/b: parameter loop: expected true or false, got 'yes'"),
    ({'rat': 1.0}, "node /a/b: unknown parameter 'rat' \\(did you mean 'rate'\\?\\)"),
])
def test_read_names_node_and_parameter_in_every_error(values, message):
    with pytest.raises(ParameterError, match=message):
        TABLE.read(values, where='node /a/b')


def test_unknown_names_get_the_closest_declared_name_when_one_is_close():
    assert TABLE.unknown(['rate', 'loop']) is None
    assert TABLE.unknown(['use_sim_time'], also_known=['use_sim_time']) is None
    assert str(TABLE.unknown(['devcie'])) == "demo_node: unknown parameter 'devcie' (did you mean 'device'?)"
    assert str(TABLE.unknown(['background'])) == "demo_node: unknown parameter 'background'"


def test_tables_add_up_in_order():
    more = TABLE + [Param('extra', 1, '')]
    assert more.names == TABLE.names + ['extra'] and more.node == 'demo_node' and 'extra' not in TABLE


def test_markdown_lists_every_row_with_default_and_constraint():
    md = TABLE.markdown().splitlines()
    assert md[:2] == ['| parameter | default | meaning |', '|---|---|---|']
    assert md[2] == '| `rate` | `30.0` | frames per second (> 0) |'
    assert md[3] == '| `count` | `0` | frames to send (0 = no limit) (>= 0) |'
    assert md[4] == '| `pace` | `realtime` | how files are paced (one of `realtime`, `max`) |'
    assert md[6] == '| `names` | `[""]` | joint order; [""] = the model order |'
    assert md[7] == '| `offset` | `[0.4, 0.0, 0.4]` | metres \\| base frame |'
    assert len(md) == 2 + len(TABLE)
    assert format_value(False) == 'false' and format_value('') == '""' and format_value(['a', '']) == '[a, ""]'
