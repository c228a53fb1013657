"""Node parameter declarations: one table per node, the one truth for names, types and defaults (pure).

Every node declares its parameters once, as a :class:`ParameterTable` of
:class:`Param` rows (name, default, description, optional range or choices);
``anyteleop_ros.node_common.AnyteleopNode.declare_table`` declares them with
rclpy ``ParameterDescriptor`` s. The type is the default's: ``bool``,
``integer``, ``double``, ``string``, ``double_array``, ``string_array``
(list defaults are never empty; ``[""]`` stands for "none" in a string list).

Values given to a node (params files, ``-p name:=value``) are read with the one
config reader (:class:`anyteleop_core.config.Reader`): a float parameter takes
an integer (``rate_hz: 30``) and stores it as a float, a ``text`` string
parameter takes a number (a webcam index ``0``, a RealSense serial) as its text,
anything else of the wrong type or out of range is an error naming the node
and the parameter. A name the table does not declare is an error too, with the
closest declared name::

    /operator0/fusion_node: unknown parameter 'pairing_tolerence_s' (did you mean 'pairing_tolerance_s'?)

:meth:`ParameterTable.markdown` renders the table the module documents show
(``test/parameter_docs.py`` writes them; ``test/test_parameters.py`` checks
documents, ``config/nodes/*.yaml`` and declarations agree).
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator, Mapping, Sequence

from anyteleop_core.config import ConfigError, Reader

TYPES = ('bool', 'integer', 'double', 'string', 'double_array', 'string_array')


class ParameterError(ConfigError):
    """A parameter value given to a node is wrong, or the node does not declare its name."""


def value_type(value: Any) -> str:
    """The parameter type of a value as YAML or a declaration gives it ('' if none fits)."""
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, int):
        return 'integer'
    if isinstance(value, float):
        return 'double'
    if isinstance(value, str):
        return 'string'
    if isinstance(value, (list, tuple)) and value:
        kinds = {value_type(v) for v in value}
        if kinds == {'string'}:
            return 'string_array'
        if kinds <= {'double', 'integer'} and 'double' in kinds:
            return 'double_array'
    return ''


def format_value(value: Any) -> str:
    """A value as it is written in a params file (flow style): ``true``, ``0.0``, ``""``, ``[0.4, 0.0]``."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return '""' if value == '' else value
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(format_value(v) for v in value) + ']'
    return repr(value)


@dataclass(frozen=True)
class Param:
    """One declared parameter.

    ``minimum`` / ``maximum``: closed range of a number; ``positive``: a number
    that must be > 0 (its ROS range starts at 0); ``choices``: the allowed
    strings; ``text``: a string parameter that also takes a number, as its text
    (numeric-looking device names arrive as integers from YAML and the command
    line); ``read_only``: ``ros2 param set`` refuses it (the node reads it once,
    at start).
    """
    name: str
    default: Any
    description: str
    minimum: float | None = None
    maximum: float | None = None
    positive: bool = False
    choices: tuple[str, ...] = ()
    text: bool = False
    read_only: bool = True
    type: str = field(init=False)

    def __post_init__(self) -> None:
        kind = value_type(self.default)
        if not kind:
            raise ValueError(f'parameter {self.name!r}: default {self.default!r} has no parameter type '
                             '(lists must be non-empty, of strings or of floats)')
        object.__setattr__(self, 'type', kind)
        if isinstance(self.default, tuple):
            object.__setattr__(self, 'default', list(self.default))
        if (self.minimum is not None or self.maximum is not None or self.positive) \
                and kind not in ('integer', 'double'):
            raise ValueError(f'parameter {self.name!r}: a range needs a number default')
        if self.choices and kind != 'string':
            raise ValueError(f'parameter {self.name!r}: choices need a string default')
        if self.text and kind != 'string':
            raise ValueError(f'parameter {self.name!r}: text needs a string default')
        if self.choices and self.default not in self.choices:
            raise ValueError(f'parameter {self.name!r}: default {self.default!r} is not one of {self.choices}')

    def read(self, r: Reader) -> Any:
        """This parameter's value from ``r`` (its default when absent), checked and converted."""
        if self.type == 'bool':
            return r.flag(self.name, self.default)
        if self.type == 'integer':
            v = r.integer(self.name, self.default, minimum=self.minimum, maximum=self.maximum)
            if self.positive and v <= 0:
                raise r.fail(self.name, f'must be > 0, got {v}')
            return v
        if self.type == 'double':
            return r.number(self.name, self.default, positive=self.positive, minimum=self.minimum,
                            maximum=self.maximum)
        if self.type == 'string':
            if self.text:
                v = r.raw(self.name, self.default)
                if isinstance(v, int) and not isinstance(v, bool):
                    return str(v)
            return r.string(self.name, self.default, choices=self.choices or None)
        if self.type == 'double_array':
            return list(r.vec(self.name, None, self.default))
        return r.strings(self.name, self.default)

    def constraint(self) -> str:
        """The range or the choices in words ('' if none)."""
        if self.choices:
            return 'one of ' + ', '.join(f'`{c}`' for c in self.choices)
        lo = '> 0' if self.positive and self.minimum is None else \
            f'>= {format_value(self.minimum)}' if self.minimum is not None else ''
        hi = f'<= {format_value(self.maximum)}' if self.maximum is not None else ''
        return ', '.join(p for p in (lo, hi) if p)


class ParameterTable:
    """The parameters of one node (``node``: its default node name), in declaration order."""

    def __init__(self, node: str, params: Iterable[Param]) -> None:
        self.node = node
        self.params: dict[str, Param] = {}
        for p in params:
            if p.name in self.params:
                raise ValueError(f'{node}: parameter {p.name!r} declared twice')
            self.params[p.name] = p

    def __iter__(self) -> Iterator[Param]:
        return iter(self.params.values())

    def __contains__(self, name: object) -> bool:
        return name in self.params

    def __getitem__(self, name: str) -> Param:
        return self.params[name]

    def __len__(self) -> int:
        return len(self.params)

    @property
    def names(self) -> list[str]:
        return list(self.params)

    def defaults(self) -> dict[str, Any]:
        return {p.name: p.default for p in self}

    def __add__(self, other: 'ParameterTable | Sequence[Param]') -> 'ParameterTable':
        """This table followed by more rows (another table's, e.g. shared source parameters)."""
        return ParameterTable(self.node, [*self, *other])

    def unknown(self, names: Iterable[str], where: str = '', also_known: Iterable[str] = ()) -> ParameterError | None:
        """The error for the first of ``names`` this table does not declare (None if all are declared)."""
        known = set(self.params) | set(also_known)
        for name in names:
            if name in known:
                continue
            close = difflib.get_close_matches(name, self.names, n=1, cutoff=0.6)
            hint = f" (did you mean '{close[0]}'?)" if close else ''
            return ParameterError(f'{where or self.node}: unknown parameter {name!r}{hint}')
        return None

    def read(self, values: Mapping[str, Any], where: str = '') -> dict[str, Any]:
        """Every parameter's value: ``values`` (checked and converted) over the defaults.

        Unknown names are an error (:meth:`unknown`); so is a value of the wrong
        type or out of range: ``<where>: parameter <name>: <problem>``.
        """
        err = self.unknown(values, where)
        if err is not None:
            raise err
        prefix = where or self.node
        r = Reader(dict(values), error=lambda message: ParameterError(f'{prefix}: parameter {message}'))
        out = {p.name: p.read(r) for p in self}
        r.finish()
        return out

    def markdown(self) -> str:
        """The documents' table: parameter, default, meaning (with the range or choices)."""
        rows = ['| parameter | default | meaning |', '|---|---|---|']
        for p in self:
            meaning = p.description.replace('|', '\\|')
            c = p.constraint()
            if c:
                meaning = f'{meaning} ({c})' if meaning else c
            rows.append(f'| `{p.name}` | `{format_value(p.default)}` | {meaning} |')
        return '\n'.join(rows) + '\n'
