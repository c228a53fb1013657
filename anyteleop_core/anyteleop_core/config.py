"""The one configuration reader of the project (pure, no rclpy).

Every config and scene parser reads its YAML through :class:`Reader`: typed
fields (numbers with ranges, flags, strings with choices, fixed-length
vectors, poses), unknown keys rejected at :meth:`Reader.finish`, and every
error naming the file and the key path, raised as the caller's own error class
(a subclass of :class:`ConfigError`)::

    config/robots/ur5_allegro.yaml: motion.limits.velocity_scale: must be > 0, got -1.0
    config/scenes/relocate.yaml: objects[0]: unknown key(s) ['colour']

One pose grammar everywhere: ``{xyz: [x, y, z], rpy: [roll, pitch, yaw]}``
(metres, radians, both optional), read by :meth:`Reader.pose` into a
:class:`Pose`.

Reading a YAML configuration file with errors that name the file:

The three ways a configuration file fails before its content is checked, worded
the same everywhere::

    <what> <path> does not exist[ (<hint>)]
    <path>: malformed YAML: <parser message>
    <path>: expected a mapping at the top level

each raised as the caller's own error class (GraphError, RobotConfigError, ...).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import yaml

from anyteleop_core.transforms import make_transform, rpy_to_matrix

REQUIRED = object()   # default of a field that must be present


class ConfigError(ValueError):
    """A configuration file is wrong; the message names the file and the key."""


@dataclass(frozen=True)
class Pose:
    """A pose in the one grammar ``{xyz: [..], rpy: [..]}`` (metres, radians; fixed-axis roll, pitch, yaw)."""
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        return make_transform(rpy_to_matrix(*self.rpy), self.xyz)


class Reader:
    """Reads one mapping of a config, naming ``file: where.key`` in every error.

    ``error`` is the error class raised (the caller's subclass of ConfigError,
    or any exception class taking one message). Call :meth:`finish` when every
    key was read: keys never read are unknown and an error.
    """

    def __init__(self, data: Any, where: str = '', path: str | Path = '',
                 error: type[Exception] = ConfigError) -> None:
        self.path = str(path)
        self.where = where
        self.error = error
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise error(f'{self._prefix()}expected a mapping, got {data!r}')
        self.data = data
        self._used: set[str] = set()

    # -- naming
    def _prefix(self) -> str:
        parts = [p for p in (self.path, self.where) if p]
        return ': '.join(parts) + ': ' if parts else ''

    def name(self, key: str) -> str:
        """``file: where.key`` of one key."""
        where = f'{self.where}.{key}' if self.where else key
        return f'{self.path}: {where}' if self.path else where

    def fail(self, key: str | None, message: str) -> Exception:
        """The error to raise for ``key`` (None: the mapping itself)."""
        return self.error(f'{self.name(key)}: {message}' if key is not None else f'{self._prefix()}{message}')

    # -- raw access
    def has(self, key: str) -> bool:
        return key in self.data

    def keys(self) -> list[str]:
        return list(self.data)

    def raw(self, key: str, default: Any = None) -> Any:
        """The value as parsed by YAML (``default`` if absent; REQUIRED: a missing key is an error)."""
        self._used.add(key)
        if key not in self.data:
            if default is REQUIRED:
                raise self.fail(None, f'missing key {key!r}')
            return default
        return self.data[key]

    # -- typed fields
    def number(self, key: str, default: Any = REQUIRED, positive: bool = False, minimum: float | None = None,
               maximum: float | None = None, allow_none: bool = False) -> float | None:
        v = self.raw(key, default)
        if v is None and allow_none:
            return None
        if isinstance(v, bool):
            raise self.fail(key, f'expected a number, got {v!r}')
        try:
            x = float(v)
        except (TypeError, ValueError) as e:
            raise self.fail(key, f'expected a number, got {v!r}') from e
        if not math.isfinite(x):
            raise self.fail(key, f'expected a finite number, got {v!r}')
        if positive and x <= 0:
            raise self.fail(key, f'must be > 0, got {x}')
        if minimum is not None and x < minimum:
            raise self.fail(key, f'must be >= {minimum}, got {x}')
        if maximum is not None and x > maximum:
            raise self.fail(key, f'must be <= {maximum}, got {x}')
        return x

    def integer(self, key: str, default: Any = REQUIRED, minimum: int | None = None,
                maximum: int | None = None) -> int:
        return self._check_int(self.raw(key, default), key, minimum, maximum)

    def integers(self, key: str, n: int | None = None, default: Any = REQUIRED, minimum: int | None = None,
                 maximum: int | None = None) -> list[int]:
        """``n`` integers (any count for n=None), each in [minimum, maximum]; an element's error names ``key[i]``."""
        v = self.raw(key, default)
        if not isinstance(v, (list, tuple)) or (n is not None and len(v) != n):
            raise self.fail(key, f'expected {f"{n} integers" if n is not None else "a list of integers"}, got {v!r}')
        return [self._check_int(x, f'{key}[{i}]', minimum, maximum) for i, x in enumerate(v)]

    def _check_int(self, v: Any, key: str, minimum: int | None, maximum: int | None) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            else:
                raise self.fail(key, f'expected an integer, got {v!r}')
        if minimum is not None and v < minimum:
            raise self.fail(key, f'must be >= {minimum}, got {v}')
        if maximum is not None and v > maximum:
            raise self.fail(key, f'must be <= {maximum}, got {v}')
        return int(v)

    def flag(self, key: str, default: Any = REQUIRED) -> bool:
        v = self.raw(key, default)
        if not isinstance(v, bool):
            raise self.fail(key, f'expected true or false, got {v!r}')
        return v

    def string(self, key: str, default: Any = REQUIRED, choices: tuple[str, ...] | list[str] | None = None,
               allow_none: bool = False) -> str | None:
        v = self.raw(key, default)
        if v is None and allow_none:
            return None
        if not isinstance(v, str) or not v and default is REQUIRED:
            raise self.fail(key, f'expected a{" non-empty" if default is REQUIRED else ""} string, got {v!r}')
        if choices is not None and v not in choices:
            raise self.fail(key, f'expected one of {", ".join(map(str, choices))}, got {v!r}')
        return v

    def vec(self, key: str, n: int | None, default: Any = REQUIRED) -> tuple[float, ...]:
        """``n`` finite numbers (any count for n=None)."""
        v = self.raw(key, default)
        return self.check_vec(v, n, key)

    def check_vec(self, v: Any, n: int | None, key: str | None) -> tuple[float, ...]:
        want = f'{n} numbers' if n is not None else 'a list of numbers'
        if isinstance(v, (str, bytes, dict)) or isinstance(v, bool):
            raise self.fail(key, f'expected {want}, got {v!r}')
        try:
            out = tuple(float(x) for x in v)
        except (TypeError, ValueError) as e:
            raise self.fail(key, f'expected {want}, got {v!r}') from e
        if (n is not None and len(out) != n) or any(isinstance(x, bool) for x in v):
            raise self.fail(key, f'expected {want}, got {v!r}')
        if not all(math.isfinite(x) for x in out):
            raise self.fail(key, f'expected finite numbers, got {v!r}')
        return out

    def strings(self, key: str, default: Any = REQUIRED, allow_none: bool = False) -> list[str] | None:
        v = self.raw(key, default)
        if v is None and allow_none:
            return None
        if not isinstance(v, (list, tuple)) or not all(isinstance(x, str) for x in v):
            raise self.fail(key, f'expected a list of strings, got {v!r}')
        return list(v)

    def pose(self, key: str, default: Any = None) -> Pose:
        """A pose ``{xyz: [3], rpy: [3]}`` (both optional; an absent pose is the identity)."""
        r = self.sub(key) if self.has(key) or default is None else Reader(default, self._sub_where(key),
                                                                             self.path, self.error)
        pose = Pose(r.vec('xyz', 3, (0.0, 0.0, 0.0)), r.vec('rpy', 3, (0.0, 0.0, 0.0)))   # type: ignore[arg-type]
        r.finish()
        return pose

    # -- structure
    def _sub_where(self, key: str) -> str:
        return f'{self.where}.{key}' if self.where else key

    def sub(self, key: str, default: Any = None) -> 'Reader':
        """The mapping under ``key`` (absent or null: an empty mapping)."""
        return Reader(self.raw(key, default), self._sub_where(key), self.path, self.error)

    def items(self, key: str, default: Any = ()) -> Iterator['Reader']:
        """Readers of a list of mappings (``key[0]``, ``key[1]``, ...)."""
        v = self.raw(key, default)
        if v is None:
            v = []
        if not isinstance(v, (list, tuple)):
            raise self.fail(key, f'expected a list, got {v!r}')
        for i, item in enumerate(v):
            yield Reader(item, f'{self._sub_where(key)}[{i}]', self.path, self.error)

    def entries(self) -> Iterator[tuple[str, 'Reader']]:
        """(key, Reader) for each entry of a mapping of mappings (every key counts as read)."""
        for k in list(self.data):
            yield str(k), self.sub(k)

    def finish(self) -> None:
        unknown = sorted(map(str, set(self.data) - self._used))
        if unknown:
            raise self.fail(None, f'unknown key(s) {unknown}')


def read_config(path: str | Path, error_cls: type[Exception], what: str, where: str = '',
                hint: Callable[[], str] | None = None) -> Reader:
    """A :class:`Reader` of the top-level mapping of a YAML file (an empty file is an empty mapping)."""
    return Reader(read_yaml_mapping(path, error_cls, what, hint, empty_ok=True), where, path, error_cls)


def read_yaml(path: str | Path, error_cls: type[Exception], what: str,
              hint: Callable[[], str] | None = None) -> Any:
    """The parsed content of ``path`` (None for an empty file).

    ``what`` names the kind of file in the "does not exist" message ("graph file",
    "robot config", ...); ``hint()`` (called only then) adds e.g. the known names.
    """
    path = Path(path)
    if not path.exists():
        raise error_cls(f'{what} {path} does not exist' + (f' ({hint()})' if hint else ''))
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise error_cls(f'{path}: malformed YAML: {e}') from e


def read_yaml_mapping(path: str | Path, error_cls: type[Exception], what: str,
                      hint: Callable[[], str] | None = None, empty_ok: bool = False) -> dict:
    """Like :func:`read_yaml`, and the top level must be a mapping (``{}`` for an empty file if ``empty_ok``)."""
    data = read_yaml(path, error_cls, what, hint)
    if data is None and empty_ok:
        return {}
    if not isinstance(data, dict):
        raise error_cls(f'{path}: expected a mapping at the top level')
    return data


def select_entry(name_or_path: str, load: Callable[[str | None], dict], kind: str, title: str | None = None) -> Any:
    """One entry of a YAML library of named entries (rigs, motions, ...).

    ``name_or_path``: a name in the default library (``load(None)``), a file
    ``path.yaml`` holding a single entry, or ``path.yaml:name``. KeyError for an
    unknown name ("unknown <title>" with the known ones), ValueError for a file
    of several entries without a name.
    """
    path, name = name_or_path, ''
    head, sep, tail = name_or_path.rpartition(':')
    if sep and head.endswith(('.yaml', '.yml')):
        path, name = head, tail
    if path.endswith(('.yaml', '.yml')):
        entries = load(path)
        if name:
            if name not in entries:
                raise KeyError(f'{path}: no {kind} {name!r}; has {", ".join(entries)}')
            return entries[name]
        if len(entries) != 1:
            raise ValueError(f'{path}: holds {len(entries)} {kind}s; name one as {path}:<{kind}>')
        return next(iter(entries.values()))
    entries = load(None)
    if name_or_path not in entries:
        raise KeyError(f'unknown {title or kind} {name_or_path!r}; known: {", ".join(entries)}')
    return entries[name_or_path]
