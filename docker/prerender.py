"""Render the synthetic operator's frames for every service of a compose file (image build time).

For each service command ``anyteleop launch <graph> [name:=value ...]`` the graph is resolved as
the launcher resolves it (overrides that compose interpolates, ``${...}``, are left at the graph's
defaults: they do not change the pixels), and every ``synthetic_camera`` node in it is constructed
with exactly the parameters the launcher gives it: its constructor renders the motion into the
frame cache (``~/.cache/anyteleop/synthetic/frames``) once, so the containers play the frames back
without rendering.

    python docker/prerender.py docker/compose.yaml
"""
import sys
import tempfile
from pathlib import Path

import rclpy
import yaml

from anyteleop_bringup.graph import load_graph
from anyteleop_core import executables
from anyteleop_core.paths import config_path
from anyteleop_detection.synthetic.node import SyntheticCameraNode


def camera_specs(compose_file: Path):
    """(service, NodeSpec) of every synthetic_camera node the compose services launch."""
    for name, svc in yaml.safe_load(compose_file.read_text())['services'].items():
        argv = svc.get('command') or []
        if argv[:2] != ['anyteleop', 'launch']:
            continue
        overrides = dict(a.split(':=', 1) for a in argv[3:] if ':=' in a and '${' not in a)
        graph = load_graph(config_path('graphs', argv[2]), overrides, executable_check=executables.resolve)
        for spec in graph.nodes:
            if (spec.package, spec.executable) == ('anyteleop_detection', 'synthetic_camera'):
                yield name, spec


def render(spec, tmp: Path) -> Path:
    params = tmp / f'{spec.name}_{abs(hash(spec.fqn))}.yaml'
    params.write_text(spec.ros_params_yaml())
    rclpy.init(args=['prerender', *spec.ros_args(params)])
    try:
        node = SyntheticCameraNode()
        try:
            if node.cache is None or not node.cache.complete:
                raise SystemExit(f'{spec.fqn}: no complete frame cache after construction (mode must be cached)')
            return node.cache.dir
        finally:
            node.on_shutdown()
            node.destroy_node()
    finally:
        rclpy.try_shutdown()


def main(argv: list[str]) -> int:
    compose_file = Path(argv[1] if len(argv) > 1 else 'docker/compose.yaml')
    done = set()
    with tempfile.TemporaryDirectory() as tmp:
        for service, spec in camera_specs(compose_file):
            key = yaml.safe_dump(spec.parameters, sort_keys=True) + ''.join(map(str, spec.params_files))
            if key in done:
                continue
            done.add(key)
            print(f'[prerender] {service}: {spec.fqn} -> {render(spec, Path(tmp))}', flush=True)
    if not done:
        print(f'[prerender] no synthetic_camera node in the services of {compose_file}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    raise SystemExit(main(sys.argv))
