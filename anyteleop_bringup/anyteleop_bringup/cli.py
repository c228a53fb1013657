"""The ``anyteleop`` command.

    anyteleop launch GRAPH.yaml [name:=value ...] [--duration S] [--shutdown-timeout S] [--bridge-grace S]
    anyteleop check  GRAPH.yaml [name:=value ...]    validate, print the node commands, start nothing
    anyteleop list                                   graph files, robots, hands
    anyteleop export BAG [BAG ...] --out PATH [--format hdf5|lerobot] [--rate HZ] [--whole-bag]
                     [--robot NAME] [--scene NAME] [--seed N] [--lerobot-version v3.0|v2.1]
                     [--chunks-size N] [--file-size-mb MB]
                                                     recorded demos -> a robomimic HDF5 file or a LeRobot
                                                     (v3.0 or v2.1) dataset; no episode in a bag -> error
                                                     (exit 2) unless --whole-bag
    anyteleop replay BAG --robot NAME --out BAG2     re-target a recorded operator hand onto another robot
    anyteleop bag recover BAG                        finalise a bag whose recorder was killed (the damaged
                                                     original is kept as BAG.damaged)
    anyteleop collect --out DIR [--scene relocate] [--seeds A:B] [--want N]
                                                     demonstrations through the teleoperation chain (the
                                                     synthetic operator), one bag per successful trial
    anyteleop train DEMOS ... --out DIR [--seed S] [--epochs E]
                                                     export + robomimic behaviour cloning (learning venv)
    anyteleop evaluate MODEL_DIR ... [--trials N] [--json PATH]
                                                     trained policies in the pybullet scene: success rate
                                                     per training seed (the paper's Table IV)
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from anyteleop_core import executables
from anyteleop_core.bag import BagError, recover_bag
from anyteleop_bringup.graph import GraphError, load_graph
from anyteleop_bringup.launcher import BRIDGE_GRACE_S, Launcher
from anyteleop_core.paths import config_path, list_configs
from anyteleop_core.robots import RobotConfigError, list_robots, load_registry


LEARNING_HELP = {'collect': 'demonstrations through the teleoperation chain (learning.collect)',
                 'train': 'robomimic behaviour cloning from demonstrations (learning.train)',
                 'evaluate': 'trained policies in the sim: success rates (learning.evaluate)'}


def _parse_overrides(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        name, sep, value = item.partition(':=')
        if not sep or not name:
            raise GraphError(f'argument {item!r}: expected name:=value')
        out[name] = value
    return out


def _resolve_graph_path(arg: str) -> Path:
    p = Path(arg)
    if p.exists() or p.suffix in ('.yaml', '.yml'):
        return p
    return config_path('graphs', arg)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='anyteleop', description='AnyTeleop graph tools')
    sub = parser.add_subparsers(dest='cmd', required=True)
    p_launch = sub.add_parser('launch', help='start a node graph')
    p_check = sub.add_parser('check', help='validate a node graph without starting it')
    for p in (p_launch, p_check):
        p.add_argument('graph', help='graph file, or the name of one in config/graphs/')
        p.add_argument('overrides', nargs='*', help='name:=value for the graph args')
    p_launch.add_argument('--duration', type=float, default=None, help='stop cleanly after S seconds')
    p_launch.add_argument('--shutdown-timeout', type=float, default=5.0,
                          help='seconds to wait after SIGINT (then SIGTERM, then SIGKILL)')
    p_launch.add_argument('--bridge-grace', type=float, default=BRIDGE_GRACE_S,
                          help='seconds the bridges get to bring the robot to a stop after the upstream nodes '
                          'stopped, before they are stopped themselves')
    sub.add_parser('list', help='list graph files, robots and hands')
    p_export = sub.add_parser('export', help='convert recorded bags to a learning dataset')
    p_export.add_argument('bags', nargs='+', type=Path)
    p_export.add_argument('--out', type=Path, required=True, help='output .h5 file or LeRobot folder')
    p_export.add_argument('--format', choices=('hdf5', 'robomimic', 'lerobot'), default='hdf5',
                          help='hdf5 = robomimic: the robomimic HDF5 layout; lerobot: LeRobot codebase v3.0')
    p_export.add_argument('--rate', type=float, default=30.0, help='frame rate (Hz; an integer for lerobot)')
    p_export.add_argument('--whole-bag', action='store_true',
                          help='a bag without an episode is exported as one (unsuccessful) episode, not an error')
    p_export.add_argument('--robot', default=None, help='the robot model (config/robots name); default: the '
                          "scene's robot in the --robot-ns slot")
    p_export.add_argument('--scene', default=None, help="the scene (config/scenes name); default: the bag's task "
                          'name when a scene has it')
    p_export.add_argument('--seed', type=int, default=None, help="the sim's seed (recorded in env_args)")
    p_export.add_argument('--lerobot-version', choices=('v3.0', 'v2.1'), default='v3.0',
                          help='LeRobot codebase: v3.0 (lerobot 0.4.x) or v2.1 (lerobot 0.3.x)')
    p_export.add_argument('--chunks-size', type=int, default=1000,
                          help='LeRobot: data files (v2.1: episodes) per chunk folder')
    p_export.add_argument('--file-size-mb', type=float, default=100.0, help='LeRobot: size of one data file (MB)')
    p_export.add_argument('--robot-ns', default='/robot0')
    p_export.add_argument('--operator-ns', default='/operator0')
    p_replay = sub.add_parser('replay', help='re-target a recorded demo onto another robot (offline)')
    p_replay.add_argument('bag', type=Path)
    p_replay.add_argument('--robot', required=True, help='a robot of config/robots/')
    p_replay.add_argument('--out', type=Path, required=True, help='the new bag folder')
    p_replay.add_argument('--operator-ns', default='/operator0')
    p_replay.add_argument('--robot-ns', default='/robot0')
    p_replay.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    p_replay.add_argument('--scene', default='', help='the scene the robot is placed in (config/scenes/ name or '
                          'path): the static geometry motion avoids; default none (self-collision only)')
    p_replay.add_argument('--scene-robot', default='', help='the robot slot in --scene (default: --robot-ns)')
    for name, text in LEARNING_HELP.items():
        sub.add_parser(name, help=text)
    p_bag = sub.add_parser('bag', help='bag tools')
    bag_sub = p_bag.add_subparsers(dest='bag_cmd', required=True)
    p_recover = bag_sub.add_parser('recover', help='finalise a bag left by a killed recorder (no metadata.yaml)')
    p_recover.add_argument('bag', type=Path)
    args = sys.argv[1:] if argv is None else list(argv)
    if args and args[0] in LEARNING_HELP:          # their own parsers (and --help)
        from anyteleop_bringup.learning import collect, evaluate, train
        return {'collect': collect, 'train': train, 'evaluate': evaluate}[args[0]].main(args[1:])
    ns = parser.parse_args(args)

    if ns.cmd == 'bag':
        try:
            r = recover_bag(ns.bag)
        except BagError as e:
            print(f'anyteleop: error: {e}', file=sys.stderr)
            return 2
        counts = ', '.join(f'{t}: {n}' for t, n in r.topics.items()) or 'no messages'
        print(f'recovered {r.bag} ({r.storage}, {(r.end_ns - r.start_ns) * 1e-9:.2f} s; {counts}); '
              f'the damaged original is in {r.damaged}')
        return 0

    if ns.cmd == 'replay':
        from anyteleop_bringup.replay import replay
        if not (ns.bag / 'metadata.yaml').exists():
            print(f'anyteleop: error: {ns.bag} is not a rosbag2 folder (no metadata.yaml)', file=sys.stderr)
            return 2
        try:
            st = replay(ns.bag, ns.out, ns.robot, ns.operator_ns, ns.robot_ns, ns.storage,
                        scene=ns.scene or None, scene_robot=ns.scene_robot)
        except (ValueError, RobotConfigError) as e:
            print(f'anyteleop: error: {e}', file=sys.stderr)
            return 2
        print(f'replayed {st.hands} operator hand frames ({st.accepted} accepted, {st.rejected} rejected) onto '
              f'{ns.robot}: {st.cycles} commands, {st.duration_s:.1f} s of demo in {st.wall_s:.1f} s '
              f'({st.speedup:.1f}x real time) -> {ns.out}')
        return 0

    if ns.cmd == 'export':
        from anyteleop_bringup import demos
        for b in ns.bags:
            if not (b / 'metadata.yaml').exists():
                print(f'anyteleop: error: {b} is not a rosbag2 folder (no metadata.yaml)', file=sys.stderr)
                return 2
        try:
            ex = demos.prepare_export(ns.bags, ns.robot_ns, ns.operator_ns, ns.rate, whole_bag=ns.whole_bag,
                                      robot=ns.robot, scene=ns.scene, seed=ns.seed, progress=True)
            if ns.format == 'lerobot':
                n = demos.export_lerobot(ex, ns.out, chunks_size=ns.chunks_size,
                                         data_files_size_in_mb=ns.file_size_mb, codebase=ns.lerobot_version)
            else:
                n = demos.export_robomimic(ex, ns.out)
        except demos.ExportError as e:
            print(f'anyteleop: error: {e}', file=sys.stderr)
            return 2
        for w in ex.warnings:
            print(f'anyteleop: warning: {w}', file=sys.stderr)
        frames = sum(len(e.frames) for e in ex.episodes)
        print(f'wrote {n} episode(s), {frames} frames at {ns.rate:g} Hz ({ex.robot}, joints in the order of '
              f'{ns.robot_ns}/joint_states) to {ns.out}')
        return 0

    if ns.cmd == 'list':
        print('graphs:', ', '.join(list_configs('graphs')) or 'none')
        print('robots:', ', '.join(list_robots()) or 'none')
        try:
            reg = load_registry()
            print('arms:  ', ', '.join(sorted(reg.arms)))
            print('hands: ', ', '.join(sorted(reg.hands)))
        except RobotConfigError as e:
            print(f'registry: {e}', file=sys.stderr)
            return 2
        return 0

    try:
        graph = load_graph(_resolve_graph_path(ns.graph), _parse_overrides(ns.overrides),
                           executable_check=executables.resolve)
    except GraphError as e:
        print(f'anyteleop: error: {e}', file=sys.stderr)
        print('anyteleop: nothing was started', file=sys.stderr)
        return 2
    if ns.cmd == 'check':
        from anyteleop_bringup.launcher import ManagedNode  # noqa: F401 (import check)
        for spec in graph.nodes:
            argv = executables.resolve(spec.package, spec.executable) + spec.arguments + spec.ros_args(None)
            where = f' (in container {spec.container})' if spec.container else ''
            sched = (f' [nice {spec.nice:+d}]' if spec.nice else '') + (f' [cpus {spec.cpus}]' if spec.cpus else '')
            print(f'{spec.fqn}{where}{sched}: {" ".join(argv)}')
            if spec.parameters:
                print('    parameters: ' + ', '.join(f'{k}={v!r}' for k, v in spec.parameters.items()))
        print(f'{graph.path}: {len(graph.nodes)} node(s), ok')
        return 0

    return Launcher(graph, shutdown_timeout=ns.shutdown_timeout, bridge_grace=ns.bridge_grace).run(
        duration=ns.duration)


if __name__ == '__main__':
    sys.exit(main())
