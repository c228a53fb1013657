"""Where the project's data is found: ``config/`` and ``robots/`` (pure Python, no rclpy).

A *data root* is a directory holding ``robots/registry.yaml`` and ``config/`` laid out as in
the source tree (``config/robots``, ``config/retargeting``, ``config/real``, ``config/scenes``,
``config/graphs``, ``config/nodes``). The project's own data root, :func:`project_root`, is

1. ``$ANYTELEOP_ROOT`` when set;
2. the source tree, when this module runs from it (a checkout with the editable installs of
   ``scripts/setup.sh``, or a colcon ``--symlink-install``);
3. ``share/anyteleop_core`` of the installed ``anyteleop_core`` package, found through
   ``ament_index_python`` (a colcon install, the docker image): its ``setup.py`` installs the
   whole ``config/`` and ``robots/`` trees there.

``$ANYTELEOP_PATH`` (directories separated by ``:``) names extra data roots laid out the same
way, each holding only what it adds: a robot, hand or arm outside the tree is added by files
alone (docs/adding_a_robot.md). Configs named without a path are looked up in the extra roots
first, then in the project's; every root's ``robots/registry.yaml`` is read
(:func:`registry_files`).
"""
from __future__ import annotations

import os
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

from anyteleop_core.config import ConfigError

#: The root of the source checkout this module sits in (a data root only when running from the tree).
REPO_ROOT = Path(__file__).resolve().parents[2]
#: The package whose ``share/`` directory holds the installed data root.
DATA_PACKAGE = 'anyteleop_core'
ROOT_ENV = 'ANYTELEOP_ROOT'
PATH_ENV = 'ANYTELEOP_PATH'


class DataRootError(ConfigError):
    """No data root was found, or an extra one named in ``$ANYTELEOP_PATH`` does not exist."""


def is_data_root(path: Path) -> bool:
    return (path / 'robots' / 'registry.yaml').is_file() and (path / 'config').is_dir()


def installed_root() -> Path | None:
    """``share/anyteleop_core`` of the installed package (ament index), or None when not installed."""
    try:
        share = Path(get_package_share_directory(DATA_PACKAGE))
    except (PackageNotFoundError, OSError):     # not installed, or AMENT_PREFIX_PATH unset
        return None
    return share if is_data_root(share) else None


def project_root() -> Path:
    """The project's data root: ``$ANYTELEOP_ROOT``, else the source tree, else the installed share."""
    env = os.environ.get(ROOT_ENV)
    if env:
        return Path(env)
    if is_data_root(REPO_ROOT):
        return REPO_ROOT
    share = installed_root()
    if share is not None:
        return share
    raise DataRootError(f'no AnyTeleop data root: {REPO_ROOT} is not a source tree, and no installed '
                        f'{DATA_PACKAGE} share/ with config/ and robots/ is on AMENT_PREFIX_PATH '
                        f'({os.environ.get("AMENT_PREFIX_PATH", "unset")}); source the install\'s setup.sh '
                        f'or set {ROOT_ENV}')


def extra_roots() -> list[Path]:
    """The data roots of ``$ANYTELEOP_PATH``, in order (each must exist)."""
    out = []
    for entry in os.environ.get(PATH_ENV, '').split(os.pathsep):
        if not entry:
            continue
        path = Path(entry).expanduser().resolve()
        if not path.is_dir():
            raise DataRootError(f'{PATH_ENV}: {entry!r} is not a directory')
        out.append(path)
    return out


def data_roots() -> list[Path]:
    """Every data root, searched in this order: ``$ANYTELEOP_PATH``'s, then the project's."""
    roots = extra_roots()
    project = project_root().resolve()
    return [r for r in roots if r != project] + [project]


def config_path(kind: str, name_or_path: str | Path) -> Path:
    """The file of a config named ``name_or_path`` of a kind (``robots``, ``real``, ``scenes``, ...).

    A value ending in ``.yaml``/``.yml`` is a path (relative to the working directory);
    a name is ``config/<kind>/<name>.yaml`` of the first data root that has it (the project's
    when none does, so that the reader's error names the expected file).
    """
    p = Path(name_or_path)
    if p.suffix in ('.yaml', '.yml'):
        return p if p.is_absolute() else Path.cwd() / p
    roots = data_roots()
    for root in roots:
        cand = root / 'config' / kind / f'{name_or_path}.yaml'
        if cand.is_file():
            return cand
    return roots[-1] / 'config' / kind / f'{name_or_path}.yaml'


def list_configs(kind: str) -> list[str]:
    """The names of the ``config/<kind>/*.yaml`` files of every data root."""
    return sorted({p.stem for root in data_roots() for p in (root / 'config' / kind).glob('*.yaml')})


def registry_files() -> list[Path]:
    """``robots/registry.yaml`` of every data root that has one: the project's first, then the extra roots'."""
    roots = data_roots()
    return [root / 'robots' / 'registry.yaml' for root in roots[-1:] + roots[:-1]
            if (root / 'robots' / 'registry.yaml').is_file()]
