"""`colcon build` builds every package of the workspace the ROS way (the README's command),
installs console scripts under lib/<package> so `ros2 run` finds them, and the launch file
for full ROS installs is installed and well-formed."""
import ast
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
