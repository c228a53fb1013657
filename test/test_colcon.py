"""`colcon build` builds every package of the workspace the ROS way (the README's command),
installs console scripts under lib/<package> so `ros2 run` finds them, installs config/ and
robots/ into share/anyteleop_core where an installed process finds them without the source
tree, and the launch file for full ROS installs is installed and well-formed."""
import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from anyteleop_core import executables

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.parent.name for p in ROOT.glob('anyteleop_*/package.xml'))


@pytest.mark.slow
def test_colcon_build_installs_every_package(tmp_path):
    venv = Path(sys.prefix)
    env = dict(os.environ, AMENT_PREFIX_PATH=str(venv), CMAKE_PREFIX_PATH=str(venv))
    cmd = [str(venv / 'bin' / 'colcon'), '--log-base', str(tmp_path / 'log'), 'build', '--base-paths', str(ROOT),
           '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install'),
           '--cmake-args', f'-DPython3_EXECUTABLE={venv}/bin/python', '-DBUILD_TESTING=OFF']
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert f'Summary: {len(PACKAGES)} packages finished' in r.stdout, r.stdout[-2000:]
    install = tmp_path / 'install'
    for pkg in PACKAGES:
        assert (install / pkg / 'share' / pkg / 'package.xml').exists(), pkg
    assert (install / 'anyteleop_bringup' / 'share' / 'anyteleop_bringup' / 'launch' / 'graph.launch.py').exists()
    # executables land in lib/<package>, where ros2 run (and our resolver) look first
    prefixes = os.pathsep.join(str(install / p) for p in PACKAGES)
    old = os.environ.get('AMENT_PREFIX_PATH')
    os.environ['AMENT_PREFIX_PATH'] = prefixes
    try:
        argv = executables.resolve('anyteleop_bringup', 'anyteleop')
    finally:
        if old is None:
            os.environ.pop('AMENT_PREFIX_PATH')
        else:
            os.environ['AMENT_PREFIX_PATH'] = old
    assert argv == [str(install / 'anyteleop_bringup' / 'lib' / 'anyteleop_bringup' / 'anyteleop')]
    r = subprocess.run(argv + ['list'], capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, AMENT_PREFIX_PATH=prefixes))
    assert r.returncode == 0 and 'robots:' in r.stdout, r.stdout + r.stderr
    # the custom messages built by colcon import from the install space
    pyver = f'python{sys.version_info[0]}.{sys.version_info[1]}'
    site = install / 'anyteleop_msgs' / 'lib' / pyver / 'site-packages'
    r = subprocess.run([sys.executable, '-c', 'import anyteleop_msgs.msg as m, sys; print(m.__file__)'],
                       capture_output=True, text=True, timeout=60, env=dict(os.environ, PYTHONPATH=str(site)))
    assert r.returncode == 0 and str(install) in r.stdout, r.stdout + r.stderr
    _check_installed_data(install, tmp_path, pyver)


# runs in a fresh process that sees only the install space (see _check_installed_data)
_LOAD_FROM_INSTALL = """
import json, sys
import anyteleop_bringup, anyteleop_core, anyteleop_motion
from anyteleop_bringup.graph import load_graph
from anyteleop_core import paths, robots, scenes
from anyteleop_motion.config import load_motion_config
cfg = robots.load_robot_config('xarm7_allegro')
reg = robots.load_registry()
scene = scenes.load_scene('relocate')
graph = load_graph(paths.config_path('graphs', 'demo'), {'robot': 'iiwa_inspire'})
motion = load_motion_config(robots.load_robot_config('ur5_allegro'))
json.dump({'modules': [anyteleop_core.__file__, anyteleop_bringup.__file__, anyteleop_motion.__file__],
           'root': str(paths.project_root()), 'robot': str(cfg.path), 'scene': str(scene.path),
           'graph': str(graph.path),
           'hand_urdf': str(reg.hand('inspire_right').urdf), 'retargeting': str(reg.hand('inspire_right').retargeting),
           'params_files': [str(f) for n in graph.nodes for f in n.params_files],
           'robot_params': sorted({str(n.parameters['robot']) for n in graph.nodes if 'robot' in n.parameters}),
           'motion_rate': motion.rate_hz}, sys.stdout)
"""


def _check_installed_data(install: Path, tmp_path: Path, pyver: str) -> None:
    """From outside the source tree (cwd = tmp, no ANYTELEOP_ROOT, only the install's PYTHONPATH and
    AMENT_PREFIX_PATH), a robot config, the registry, a scene and a graph load from the install's share/."""
    share = install / 'anyteleop_core' / 'share' / 'anyteleop_core'
    for rel in ('robots/registry.yaml', 'robots/hands/inspire_right.urdf', 'config/robots/ur5_allegro.yaml',
                'config/scenes/relocate.yaml', 'config/graphs/demo.yaml', 'config/graphs/parts/robot.yaml',
                'config/nodes/motion_node.yaml', 'config/retargeting/allegro_right.yaml',
                'config/real/ur5_allegro.yaml'):
        assert (share / rel).is_file(), rel
    # every file of the source tree's config/ and robots/ is installed (data_files are globbed)
    tree = {p.relative_to(ROOT).as_posix() for d in ('config', 'robots') for p in (ROOT / d).rglob('*')
            if p.is_file() and '__pycache__' not in p.parts}
    installed = {p.relative_to(share).as_posix() for d in ('config', 'robots') for p in (share / d).rglob('*')
                 if p.is_file()}
    assert tree == installed, (sorted(tree - installed), sorted(installed - tree))
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(('ANYTELEOP_', 'AMENT_', 'PYTHON', 'COLCON', 'CMAKE_'))}
    env.update(PYTHONPATH=os.pathsep.join(str(install / p / 'lib' / pyver / 'site-packages') for p in PACKAGES),
               AMENT_PREFIX_PATH=os.pathsep.join(str(install / p) for p in PACKAGES))
    r = subprocess.run([sys.executable, '-c', _LOAD_FROM_INSTALL], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    out = json.loads(r.stdout)
    # the packages imported are the installed ones, not the editable source packages of the venv
    for module in out['modules']:
        assert Path(module).is_relative_to(install), module
    assert out['root'] == str(share)
    for key in ('robot', 'scene', 'graph', 'hand_urdf', 'retargeting'):
        assert Path(out[key]).is_relative_to(share), (key, out[key])
    assert out['robot'] == str(share / 'config' / 'robots' / 'xarm7_allegro.yaml')
    assert out['params_files'] and all(Path(f).is_relative_to(share) for f in out['params_files'])
    assert out['robot_params'] == ['iiwa_inspire']
    assert out['motion_rate'] == 120


def test_launch_file_parses_and_uses_the_graph_loader():
    path = ROOT / 'anyteleop_bringup' / 'launch' / 'graph.launch.py'
    tree = ast.parse(path.read_text())
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert 'generate_launch_description' in funcs
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
    assert {'load_graph', 'Node', 'LaunchDescription'} <= imported
    # every graph it can be given names real executables (the same loader, with the resolver)
    from anyteleop_bringup.graph import load_graph
    for g in sorted((ROOT / 'config' / 'graphs').glob('*.yaml')):
        graph = load_graph(g, executable_check=executables.resolve)
        for spec in graph.nodes:
            assert spec.executable in executables.available_executables(spec.package)
