"""Reading a YAML configuration file with errors that name the file (pure, no rclpy).

The three ways a configuration file fails before its content is checked, worded
the same everywhere::

    <what> <path> does not exist[ (<hint>)]
    <path>: malformed YAML: <parser message>
    <path>: expected a mapping at the top level

each raised as the caller's own error class (GraphError, RobotConfigError, ...).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import yaml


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
