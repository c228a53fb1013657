"""Find the command that runs ``<package> <executable>`` (pure Python, no rclpy).

Two installs are supported, tried in order:

1. a ROS/colcon install: ``<prefix>/lib/<package>/<executable>`` for each
   prefix of ``AMENT_PREFIX_PATH`` (what ``ros2 run`` does);
2. a pip (editable) install in this venv: the ``console_scripts`` entry point
   ``<executable>`` of the distribution ``<package>``, run with this Python.
"""
from __future__ import annotations

import os
import sys
from importlib import metadata
from pathlib import Path


class ExecutableNotFound(LookupError):
    pass


def _entry_points(package: str) -> dict[str, str]:
    try:
        dist = metadata.distribution(package)
    except metadata.PackageNotFoundError:
        return {}
    return {ep.name: ep.value for ep in dist.entry_points if ep.group == 'console_scripts'}


def available_executables(package: str) -> list[str]:
    names = set(_entry_points(package))
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        d = Path(prefix) / 'lib' / package
        if prefix and d.is_dir():
            names.update(p.name for p in d.iterdir() if os.access(p, os.X_OK) and p.is_file())
    return sorted(names)


def resolve(package: str, executable: str) -> list[str]:
    """The argv prefix that runs the executable; raises ExecutableNotFound naming what exists."""
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        cand = Path(prefix) / 'lib' / package / executable
        if prefix and cand.is_file() and os.access(cand, os.X_OK):
            return [str(cand)]
    eps = _entry_points(package)
    if executable in eps:
        module, _, func = eps[executable].partition(':')
        return [sys.executable, '-m', 'anyteleop_core.run_entry', f'{module}:{func}', executable]
    if not eps and not available_executables(package):
        raise ExecutableNotFound(f'package {package!r} is not installed (no ament prefix holds '
                                 f'lib/{package}, no Python distribution of that name)')
    raise ExecutableNotFound(f'package {package!r} has no executable {executable!r}; '
                             f'it has: {", ".join(available_executables(package)) or "none"}')


def entry_point(package: str, executable: str) -> str:
    """``module:function`` of the executable's Python entry point (what a container process imports);
    raises ExecutableNotFound when the package has no such Python entry point."""
    eps = _entry_points(package)
    if executable not in eps:
        raise ExecutableNotFound(f'{package} {executable}: not a Python entry point of an installed '
                                 f'distribution {package!r}, so it cannot run in a container')
    return eps[executable]
