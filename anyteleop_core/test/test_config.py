"""The one config reader: typed fields, unknown keys, the pose grammar, errors naming file and key."""
import math

import numpy as np
import pytest

from anyteleop_core.config import REQUIRED, ConfigError, Pose, Reader, read_config


class MyError(ConfigError):
    pass


def test_numbers_ranges_and_errors_name_file_and_key():
    r = Reader({'a': 2, 'b': -1, 'c': 'x', 'd': float('nan'), 'e': True}, 'motion.limits', 'robot.yaml', MyError)
    assert r.number('a', positive=True) == 2.0
    with pytest.raises(MyError, match=r'^robot.yaml: motion.limits.b: must be > 0, got -1.0$'):
        r.number('b', positive=True)
    with pytest.raises(MyError, match='motion.limits.c: expected a number'):
        r.number('c')
    with pytest.raises(MyError, match='expected a finite number'):
        r.number('d')
    with pytest.raises(MyError, match='expected a number, got True'):
        r.number('e')
    assert r.number('missing', 1.5) == 1.5
    with pytest.raises(MyError, match="robot.yaml: motion.limits: missing key 'required'"):
        r.number('required', REQUIRED)


def test_unknown_keys_are_an_error_at_finish():
    r = Reader({'rate_hz': 120, 'rat_hz': 1}, 'motion', 'r.yaml', MyError)
    r.number('rate_hz', 120)
    with pytest.raises(MyError, match=r"r.yaml: motion: unknown key\(s\) \['rat_hz'\]"):
        r.finish()


def test_flags_strings_integers_vectors():
    r = Reader({'f': 'yes', 's': 'box', 'i': 3, 'v': [1, 2], 'w': [1, 'a'], 'l': ['a', 'b']}, 'x', 'p')
    with pytest.raises(ConfigError, match='expected true or false'):
        r.flag('f', False)
    assert r.string('s', choices=('box', 'sphere')) == 'box'
    with pytest.raises(ConfigError, match='expected one of sphere'):
        r.string('s', choices=('sphere',))
    assert r.integer('i', minimum=1) == 3
    assert r.vec('v', 2) == (1.0, 2.0)
    with pytest.raises(ConfigError, match='expected 3 numbers'):
        r.vec('v', 3)
    with pytest.raises(ConfigError, match='expected 2 numbers'):
        r.vec('w', 2)
    assert r.strings('l') == ['a', 'b']
    assert r.strings('absent', None, allow_none=True) is None
    with pytest.raises(ConfigError, match=r'^p: x.absent: expected a list of strings, got None$'):
        r.strings('absent', None)


def test_integer_lists_name_the_element():
    r = Reader({'human': [0, 4], 'bad': [0, 44], 'odd': [0, True], 'short': [1]}, 'optimizer.vectors[0]', 'c.yaml')
    assert r.integers('human', 2, minimum=0, maximum=20) == [0, 4]
    with pytest.raises(ConfigError, match=r'^c.yaml: optimizer.vectors\[0\].bad\[1\]: must be <= 20, got 44$'):
        r.integers('bad', 2, minimum=0, maximum=20)
    with pytest.raises(ConfigError, match=r'odd\[1\]: expected an integer, got True'):
        r.integers('odd')
    with pytest.raises(ConfigError, match=r'vectors\[0\].short: expected 2 integers, got \[1\]'):
        r.integers('short', 2)
    assert r.integers('absent', default=[]) == []


def test_pose_grammar():
    r = Reader({'base': {'xyz': [1, 0, 0], 'rpy': [0, 0, math.pi / 2]}, 'bad': {'pos': [0, 0, 0]}}, 'robots[0]', 's')
    p = r.pose('base')
    assert p == Pose((1.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2))
    np.testing.assert_allclose(p.matrix()[:3, 3], [1, 0, 0])
    np.testing.assert_allclose(p.matrix()[:3, 0], [0, 1, 0], atol=1e-12)
    assert r.pose('absent') == Pose()
    with pytest.raises(ConfigError, match=r"s: robots\[0\].bad: unknown key\(s\) \['pos'\]"):
        r.pose('bad')


def test_lists_of_mappings_name_their_index():
    r = Reader({'objects': [{'name': 'can'}, {'nme': 'x'}]}, '', 'scene.yaml')
    items = list(r.items('objects'))
    assert items[0].string('name') == 'can'
    with pytest.raises(ConfigError, match=r"scene.yaml: objects\[1\]: missing key 'name'"):
        items[1].string('name')


def test_read_config(tmp_path):
    f = tmp_path / 'c.yaml'
    f.write_text('a: [1\n')
    with pytest.raises(MyError, match='malformed YAML'):
        read_config(f, MyError, 'config')
    with pytest.raises(MyError, match='config .* does not exist'):
        read_config(tmp_path / 'none.yaml', MyError, 'config')
    f.write_text('a: 1\n')
    assert read_config(f, MyError, 'config').number('a') == 1.0
