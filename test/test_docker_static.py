"""Docker files checked statically (no Docker engine here): the compose file parses, every
command names an executable the workspace installs, every mount and COPY source exists,
and the image's graph files are valid."""
import re
import shlex
from pathlib import Path

import yaml

from anyteleop_core import executables
from anyteleop_core.paths import config_path
from anyteleop_bringup.graph import load_graph

ROOT = Path(__file__).resolve().parents[1]
DOCKER = ROOT / 'docker'


def compose():
    return yaml.safe_load((DOCKER / 'compose.yaml').read_text())


def check_command(argv: list[str]) -> None:
    assert argv[:2] == ['ros2', 'run'], f'commands run workspace executables with ros2 run: {argv}'
    package, exe = argv[2], argv[3]
    executables.resolve(package, exe)        # raises naming what exists
    if exe == 'anyteleop' and argv[4] == 'launch':
        overrides = dict(a.split(':=', 1) for a in argv[6:] if ':=' in a)
        # a graph file, or a name the launcher looks up in config/graphs/ (the same lookup as `anyteleop launch`)
        load_graph(config_path('graphs', argv[5]), overrides, executable_check=executables.resolve)


def test_compose_parses_and_commands_are_real():
    services = compose()['services']
    assert 'demo' in services
    assert {'operator0', 'operator1', 'server'} <= {n for n, s in services.items() if 'collaborative' in
                                                   s.get('profiles', [])}
    for name, svc in services.items():
        assert svc.get('build', {}).get('dockerfile') == 'docker/Dockerfile' or svc.get('image'), name
        cmd = svc['command']
        check_command(cmd if isinstance(cmd, list) else shlex.split(cmd))


def test_compose_mounts_exist_and_ports_are_loopback():
    for name, svc in compose()['services'].items():
        for vol in svc.get('volumes', []):
            src = vol.split(':')[0]
            if src.startswith('.'):
                path = (DOCKER / src).resolve()
                assert path.exists() or path.name == 'bags', f'{name}: mount source {src} does not exist'
        for port in svc.get('ports', []):
            assert str(port).startswith('127.0.0.1:'), f'{name}: publish ports on loopback only, got {port}'
        env = svc.get('environment', {})
        assert 'ROS_DOMAIN_ID' in env


def test_dockerfile_copy_sources_exist_and_cmd_is_real():
    text = (DOCKER / 'Dockerfile').read_text()
    assert text.startswith('#') and 'FROM ros:jazzy' in text
    copies = re.findall(r'^COPY\s+(.+)$', text, flags=re.M)
    assert copies
    for line in copies:
        *sources, _dest = line.split()
        for src in sources:
            assert (ROOT / src).exists(), f'Dockerfile COPY source {src} does not exist'
    pkgs = {p.parent.name for p in ROOT.glob('anyteleop_*/package.xml')}
    copied = {s.strip('./') for line in copies for s in line.split()[:-1]}
    assert pkgs <= copied, f'packages not copied into the image: {pkgs - copied}'
    cmd = re.search(r'^CMD\s+(\[.*\])$', text, flags=re.M).group(1)
    check_command(yaml.safe_load(cmd))
