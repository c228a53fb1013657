"""Docker files checked statically (test/test_docker.py builds and runs them): the compose file
parses, every command names a graph and executables the workspace installs, every COPY source
exists and is in the build context, the dependency layers come before the source layers, and
the viewer is published on the loopback only."""
import fnmatch
import os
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


def interpolate(text: str) -> str:
    """Compose's ``${VAR:-default}`` / ``${VAR}`` with the default (or the environment)."""
    return re.sub(r'\$\{(\w+)(?::?-([^}]*))?\}', lambda m: os.environ.get(m.group(1), m.group(2) or ''), text)


def check_command(argv: list[str]) -> None:
    argv = [interpolate(a) for a in argv]
    assert argv[:2] == ['anyteleop', 'launch'], f'commands run the launcher (the venv\'s anyteleop): {argv}'
    executables.resolve('anyteleop_bringup', 'anyteleop')        # raises naming what exists
    overrides = dict(a.split(':=', 1) for a in argv[3:] if ':=' in a)
    # a graph file, or a name the launcher looks up in config/graphs/ (the same lookup as `anyteleop launch`)
    load_graph(config_path('graphs', argv[2]), overrides, executable_check=executables.resolve)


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
        assert env.get('ROS_DOMAIN_ID') == '${ROS_DOMAIN_ID:-0}', name
        assert svc.get('init') is True, f'{name}: an init forwards SIGTERM to the launcher and reaps'
        assert any(v.endswith(':/opt/anyteleop/bags') for v in svc.get('volumes', [])), f'{name}: bags volume'


def in_context(src: str, ignore: list[str]) -> bool:
    """Whether .dockerignore (an ignore-all file re-including with ``!`` lines) lets ``src`` through."""
    keep = [p[1:] for p in ignore if p.startswith('!')]
    return any(fnmatch.fnmatch(src, p) or src.startswith(p.rstrip('/') + '/') for p in keep)


def check_copies(text: str) -> None:
    """Every COPY source exists and is in the build context; every package is copied."""
    ignore = [ln.strip() for ln in (ROOT / '.dockerignore').read_text().splitlines()
              if ln.strip() and not ln.startswith('#')]
    assert ignore[0] == '*', '.dockerignore starts by ignoring everything (no .venv, bags, build in the context)'
    copies = re.findall(r'^COPY\s+(.+)$', text, flags=re.M)
    assert copies
    for line in copies:
        *sources, _dest = line.split()
        for src in sources:
            assert (ROOT / src).exists(), f'Dockerfile COPY source {src} does not exist'
            assert in_context(src, ignore), f'Dockerfile COPY source {src} is excluded by .dockerignore'
    pkgs = {p.parent.name for p in ROOT.glob('anyteleop_*/package.xml')}
    copied = {s.strip('./') for line in copies for s in line.split()[:-1]}
    assert pkgs <= copied, f'packages not copied into the image: {pkgs - copied}'


def test_ros_variant_copies_what_exists():
    """docker/Dockerfile.ros (from ros:jazzy, not buildable here): at least its inputs are real."""
    text = (DOCKER / 'Dockerfile.ros').read_text()
    assert text.startswith('#') and 'UNTESTED' in text and 'FROM ros:jazzy' in text
    check_copies(text)


def test_dockerfile_copy_sources_exist_and_cmd_is_real():
    text = (DOCKER / 'Dockerfile').read_text()
    assert text.startswith('#')
    assert re.search(r'^ARG BASE=debian:bookworm$', text, flags=re.M)      # the base, a build argument
    assert re.search(r'^FROM \$\{BASE\}$', text, flags=re.M)
    check_copies(text)
    # cacheable: the dependencies are installed (setup.sh) before any Python package's source is copied
    lines = text.splitlines()
    first_setup = next(i for i, ln in enumerate(lines) if ln.startswith('RUN bash scripts/setup.sh'))
    first_source = next(i for i, ln in enumerate(lines) if re.match(r'COPY anyteleop_(?!msgs)', ln))
    assert first_setup < first_source
    cmd = re.search(r'^CMD\s+(\[.*\])$', text, flags=re.M).group(1)
    check_command(yaml.safe_load(cmd))
    assert os.access(DOCKER / 'entrypoint.sh', os.X_OK)
