"""The package layers, checked from the source: who may import whom, and every import declared.

Layers (bottom to top):

* ``anyteleop_core``: pure Python; imports no rclpy, no ROS message package and
  no other AnyTeleop package (``ament_index_python``, a file-system lookup of
  installed packages' ``share/``, finds its installed data: anyteleop_core.paths).
* ``anyteleop_ros``: the ROS side every node shares; imports only the core.
* the module packages (detection, fusion, retargeting, motion, sim_bridge, web):
  import the core, ``anyteleop_ros`` and the messages, never ``anyteleop_bringup``.
* ``anyteleop_bringup``: on top, depended on by nothing.

Within a module package only node-side modules (the console_scripts entry
points, and the few helpers listed in ``NODE_SIDE``) import rclpy or message
packages; every other module is logic, testable without ROS.

Every import of a workspace or ROS package (at module level or inside a
function) must be declared in the importing package's ``package.xml``.
"""
from __future__ import annotations

import ast
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.parent.name for p in ROOT.glob('anyteleop_*/setup.py'))
MODULE_PACKAGES = ['anyteleop_detection', 'anyteleop_fusion', 'anyteleop_retargeting', 'anyteleop_motion',
                   'anyteleop_sim_bridge', 'anyteleop_web']
# node-side helpers that are not entry points themselves: they convert messages or declare parameters
NODE_SIDE = {
    'anyteleop_detection.capture_params',      # camera-source ROS parameters of two nodes
    'anyteleop_detection.messages',            # HandDetection <-> detector results
    'anyteleop_fusion.synthetic_streams',      # a test/bench publisher of synthetic detections
}
# import name -> package.xml key, for third-party modules with a rosdep key
THIRD_PARTY_KEYS = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml'}
ROS_PREFIXES = ('rclpy', 'launch', 'launch_ros', 'ament_index_python', 'rosidl_runtime_py', 'std_srvs')
# the one ROS library the ground may import: it reads the ament index on disk (no ROS graph, no rclpy)
GROUND_ROS_ALLOWED = {'ament_index_python'}


def _is_ros(name: str) -> bool:
    return name in ROS_PREFIXES or name.endswith('_msgs')


def _modules(package: str):
    src = ROOT / package / package
    for path in sorted(src.rglob('*.py')):
        rel = path.relative_to(src.parent).with_suffix('')
        name = '.'.join(p for p in rel.parts if p != '__init__')
        yield name, path


def _imports(path: Path) -> set[str]:
    """Top-level names of every module imported anywhere in the file (function bodies included)."""
    tree = ast.parse(path.read_text(), str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split('.')[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split('.')[0])
    return names


def _declared(package: str) -> set[str]:
    root = ET.parse(ROOT / package / 'package.xml').getroot()
    return {e.text.strip() for e in root if e.tag.endswith('depend') and e.tag != 'test_depend' and e.text}


def _entry_modules(package: str) -> set[str]:
    text = (ROOT / package / 'setup.py').read_text()
    return set(re.findall(r"=\s*([a-z_.]+):main", text))


def test_every_package_is_known():
    assert set(MODULE_PACKAGES) | {'anyteleop_core', 'anyteleop_ros', 'anyteleop_bringup'} == set(PACKAGES)


@pytest.mark.parametrize('package', PACKAGES)
def test_every_import_is_declared(package):
    declared = _declared(package)
    missing = []
    for name, path in _modules(package):
        for imp in _imports(path):
            key = THIRD_PARTY_KEYS.get(imp, imp)
            needs = (imp.startswith('anyteleop_') and imp != package) or _is_ros(imp) or imp in THIRD_PARTY_KEYS
            if needs and key not in declared:
                missing.append(f'{name} imports {imp} ({key} not in {package}/package.xml)')
    assert not missing, '\n'.join(missing)


def test_the_ground_imports_no_ros_and_no_other_package():
    bad = [f'{name} imports {imp}' for name, path in _modules('anyteleop_core') for imp in _imports(path)
           if (_is_ros(imp) and imp not in GROUND_ROS_ALLOWED)
           or (imp.startswith('anyteleop_') and imp != 'anyteleop_core')]
    assert not bad, bad


def test_the_ros_layer_imports_only_the_ground():
    bad = [f'{name} imports {imp}' for name, path in _modules('anyteleop_ros') for imp in _imports(path)
           if imp.startswith('anyteleop_') and imp not in ('anyteleop_core', 'anyteleop_ros', 'anyteleop_msgs')]
    assert not bad, bad


@pytest.mark.parametrize('package', MODULE_PACKAGES)
def test_no_module_package_imports_bringup(package):
    bad = [name for name, path in _modules(package) if 'anyteleop_bringup' in _imports(path)]
    assert not bad, f'{package} modules import anyteleop_bringup: {bad}'
    assert 'anyteleop_bringup' not in _declared(package)


@pytest.mark.parametrize('package', MODULE_PACKAGES)
def test_logic_modules_import_no_ros(package):
    node_side = _entry_modules(package) | NODE_SIDE
    bad = [f'{name} imports {sorted(i for i in _imports(path) if _is_ros(i))}'
           for name, path in _modules(package) if name not in node_side and any(_is_ros(i) for i in _imports(path))]
    assert not bad, 'logic modules must not import ROS (move the ROS part into the node):\n' + '\n'.join(bad)


def test_nothing_depends_on_bringup():
    users = [p for p in PACKAGES if p != 'anyteleop_bringup' and 'anyteleop_bringup' in _declared(p)]
    assert not users, users
