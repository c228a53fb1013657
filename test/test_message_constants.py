"""anyteleop_core.interfaces holds the anyteleop_msgs constants once: equal to the built messages', complete,
and not retyped in any other module."""
import ast
from pathlib import Path

import pytest

import anyteleop_msgs.msg as msgs
from anyteleop_core import interfaces

ROOT = Path(__file__).resolve().parents[1]
MESSAGE_TYPES = sorted(n for n in dir(msgs) if not n.startswith('_') and isinstance(getattr(msgs, n), type))


def message_constants(name: str) -> dict:
    meta = type(getattr(msgs, name))
    return dict(getattr(meta, f'_{meta.__name__}__constants'))


@pytest.mark.parametrize('name', MESSAGE_TYPES)
def test_every_message_constant_is_defined_once_with_the_message_value(name):
    expected = message_constants(name)
    listed = interfaces.MESSAGE_CONSTANTS.get(name, ())
    assert sorted(listed) == sorted(expected), f'{name}: interfaces lists {listed}, the message has {expected}'
    for const, value in expected.items():
        assert getattr(interfaces, const) == value, f'{name}.{const}'


def test_name_tables_cover_every_value():
    assert set(interfaces.STATE_NAMES) == {interfaces.STATE_LOST, interfaces.STATE_TRACKING,
                                           interfaces.STATE_REACQUIRED}
    assert set(interfaces.CALIBRATION_NAMES) == {v for k, v in message_constants('OperatorHand').items()
                                                 if k.startswith('CALIBRATION_')}
    assert set(interfaces.EPISODE_NAMES) == set(message_constants('TaskState').values())


def _module_int_assignments(path: Path):
    """Names bound to integer literals at module level (``A = 1``, ``A, B = 0, 2``)."""
    for node in ast.parse(path.read_text(), str(path)).body:
        if not isinstance(node, ast.Assign):
            continue
        for target in node.targets:
            names = [target] if isinstance(target, ast.Name) else \
                list(target.elts) if isinstance(target, ast.Tuple) else []
            values = [node.value] if isinstance(target, ast.Name) else \
                list(node.value.elts) if isinstance(node.value, ast.Tuple) else []
            for n, v in zip(names, values):
                if isinstance(n, ast.Name) and isinstance(v, ast.Constant) and isinstance(v.value, int):
                    yield n.id


def test_no_module_retypes_a_message_constant():
    constants = {c for names in interfaces.MESSAGE_CONSTANTS.values() for c in names}
    own = Path(interfaces.__file__).resolve()
    retyped = [f'{path.relative_to(ROOT)}: {name}'
               for path in sorted(ROOT.glob('anyteleop_*/anyteleop_*/**/*.py')) if path.resolve() != own
               for name in _module_int_assignments(path) if name in constants]
    assert not retyped, 'import these from anyteleop_core.interfaces instead:\n' + '\n'.join(retyped)
