"""anyteleop_core.paths: which data root is used (ANYTELEOP_ROOT, the source tree, the installed
share/ through the ament index), the extra roots of ANYTELEOP_PATH and the lookup order of names."""
from __future__ import annotations

import pytest

from anyteleop_core import paths


def _data_root(path, robots=(), scenes=()):
    (path / 'robots').mkdir(parents=True)
    (path / 'robots' / 'registry.yaml').write_text('arms: {}\nhands: {}\n')
    for kind, names in (('robots', robots), ('scenes', scenes)):
        (path / 'config' / kind).mkdir(parents=True)
        for n in names:
            (path / 'config' / kind / f'{n}.yaml').write_text('{}\n')
    return path


@pytest.fixture
def no_source_tree(tmp_path, monkeypatch):
    """Run as if installed: the module's own checkout is not a data root."""
    monkeypatch.setattr(paths, 'REPO_ROOT', tmp_path / 'lib' / 'python3.11')
    monkeypatch.delenv(paths.ROOT_ENV, raising=False)
    monkeypatch.delenv(paths.PATH_ENV, raising=False)


def _install(prefix):
    """A colcon-like install prefix of anyteleop_core: the ament index marker and share/anyteleop_core data."""
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    marker.mkdir(parents=True)
    (marker / paths.DATA_PACKAGE).write_text('')
    return _data_root(prefix / 'share' / paths.DATA_PACKAGE, robots=['installed_robot'])


def test_the_source_tree_is_used_when_running_from_it(monkeypatch):
    monkeypatch.delenv(paths.ROOT_ENV, raising=False)
    assert paths.is_data_root(paths.REPO_ROOT)
    assert paths.project_root() == paths.REPO_ROOT


def test_installed_share_is_found_through_the_ament_index(tmp_path, monkeypatch, no_source_tree):
    share = _install(tmp_path / 'install' / 'anyteleop_core')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'install' / 'anyteleop_core'))
    assert paths.project_root() == share
    assert paths.config_path('robots', 'installed_robot') == share / 'config' / 'robots' / 'installed_robot.yaml'
    assert paths.registry_files() == [share / 'robots' / 'registry.yaml']


def test_anyteleop_root_overrides_both(tmp_path, monkeypatch):
    _install(tmp_path / 'install' / 'anyteleop_core')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'install' / 'anyteleop_core'))
    other = _data_root(tmp_path / 'other')
    monkeypatch.setenv(paths.ROOT_ENV, str(other))
    assert paths.project_root() == other


def test_no_data_root_is_an_error_saying_what_to_do(tmp_path, monkeypatch, no_source_tree):
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'empty_prefix'))
    with pytest.raises(paths.DataRootError, match='ANYTELEOP_ROOT'):
        paths.project_root()
    monkeypatch.delenv('AMENT_PREFIX_PATH')
    with pytest.raises(paths.DataRootError, match='unset'):
        paths.project_root()


def test_extra_roots_come_first_and_add_names(tmp_path, monkeypatch):
    project = _data_root(tmp_path / 'project', robots=['a', 'shared'], scenes=['s'])
    extra = _data_root(tmp_path / 'extra', robots=['b', 'shared'])
    monkeypatch.setenv(paths.ROOT_ENV, str(project))
    monkeypatch.setenv(paths.PATH_ENV, f'{extra}:')
    assert paths.data_roots() == [extra, project]
    assert paths.list_configs('robots') == ['a', 'b', 'shared']
    assert paths.list_configs('scenes') == ['s']
    assert paths.config_path('robots', 'shared') == extra / 'config' / 'robots' / 'shared.yaml'
    assert paths.config_path('robots', 'a') == project / 'config' / 'robots' / 'a.yaml'
    # an unknown name points at the project's file (the reader's error names it)
    assert paths.config_path('robots', 'nope') == project / 'config' / 'robots' / 'nope.yaml'
    # a .yaml value is a path, relative to the working directory
    monkeypatch.chdir(tmp_path)
    assert paths.config_path('robots', 'x/y.yaml') == tmp_path / 'x' / 'y.yaml'
    # the project's registry first, then the extra roots'
    assert paths.registry_files() == [project / 'robots' / 'registry.yaml', extra / 'robots' / 'registry.yaml']


def test_an_extra_root_that_does_not_exist_is_an_error(tmp_path, monkeypatch):
    monkeypatch.setenv(paths.PATH_ENV, str(tmp_path / 'missing'))
    with pytest.raises(paths.DataRootError, match='missing'):
        paths.data_roots()
