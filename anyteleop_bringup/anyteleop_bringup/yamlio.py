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
