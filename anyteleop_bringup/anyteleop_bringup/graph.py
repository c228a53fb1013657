"""Node graph files: schema, substitutions, validation (pure Python, no rclpy).

A graph file (``config/graphs/<name>.yaml``) describes the node processes of
one teleoperation setup::

    args:                          # optional; overridable as name:=value
      video: ${shared_data}/human_hand_video.mp4
    nodes:
      - name: cam0_driver          # ROS node name
        package: anyteleop_detection
        executable: camera_driver
        namespace: /operator0      # optional
        parameters: {source: video, video_path: "${arg:video}"}   # optional
        params_files: [config/nodes/camera_driver.yaml]            # optional
        remappings: {image: /camera/image}                         # optional
        arguments: []              # optional extra argv before --ros-args
        env: {FOO: bar}            # optional extra environment
        respawn: false             # optional: restart when it dies
        respawn_delay: 1.0         # optional, seconds
        nice: 10                   # optional, -20..19, added to the launcher's niceness: > 0 lower CPU priority
                                   #   (nodes off the critical path), < 0 higher (needs CAP_SYS_NICE)
        cpus: [1]                  # optional: the CPUs the process may run on ([] or "" = all; from the
                                   #   command line an arg takes cpus:=1 or cpus:=0,1)
        shutdown_on_exit: false    # optional: a clean exit (code 0) ends the graph
        role: node                 # optional: node, bridge or recorder (default: by executable, see ROLES)
        container: operator_unit   # optional: nodes with the same container run in one process ("" = own)
        enabled: true              # optional: a bool or "${arg:...}" that is true/false
    include:                       # optional: other graph files whose nodes are added
      - file: config/graphs/parts/robot.yaml     # repo-relative (or relative to this file)
        args: {robot_ns: /robot0, robot: "${arg:robot}"}   # the included file's args

Substitutions in any string: ``${repo}`` (the repository root),
``${shared_data}`` (``../shared/data`` beside it), ``${arg:NAME}``,
``${env:NAME}`` (``${env:NAME:-default}``). A string that is exactly one
substitution takes the type of the value (an arg declared as a list stays a
list) or of a YAML scalar when it looks like one ("30" -> 30, "true" -> True).

:func:`load_graph` returns a :class:`Graph` of :class:`NodeSpec`; every
problem is a :class:`GraphError` naming the file, the key and what was
expected, raised before anything is started.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import yaml

from anyteleop_core.robots import project_root
from anyteleop_core.config import read_yaml

_SUBST = re.compile(r'\$\{([^}]*)\}')
_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
_NAMESPACE = re.compile(r'^(/[A-Za-z][A-Za-z0-9_]*)*/?$')
NODE_KEYS = {'name', 'package', 'executable', 'namespace', 'parameters', 'params_files', 'remappings',
             'arguments', 'env', 'respawn', 'respawn_delay', 'shutdown_on_exit', 'enabled', 'nice', 'role',
             'container', 'cpus'}
#: A node's role decides the launcher's shutdown order and what its exit means: ``node`` (upstream: stopped
#: first), ``bridge`` (drives a robot: stopped after the upstream nodes and a grace period in which it brakes
#: the robot to a stop), ``recorder`` (stopped last, so the bag holds the stop; its exit while the graph runs
#: is a failure: the graph stops, exit 1). Default by executable; a graph sets ``role`` for other drivers.
ROLES = ('node', 'bridge', 'recorder')
DEFAULT_ROLES = {('anyteleop_sim_bridge', 'sim_bridge'): 'bridge', ('anyteleop_sim_bridge', 'real_bridge'): 'bridge',
                 ('anyteleop_bringup', 'recorder'): 'recorder'}
TOP_KEYS = {'args', 'nodes', 'description', 'include'}
MAX_INCLUDE_DEPTH = 8


class GraphError(ValueError):
    """A graph file is wrong. The message names the file, the key and what was expected."""


@dataclass
class NodeSpec:
    name: str
    package: str
    executable: str
    namespace: str = '/'
    parameters: dict[str, Any] = field(default_factory=dict)
    params_files: list[Path] = field(default_factory=list)
    remappings: dict[str, str] = field(default_factory=dict)
    arguments: list[str] = field(default_factory=list)
    env: dict[str, str] = field(default_factory=dict)
    respawn: bool = False
    respawn_delay: float = 1.0
    shutdown_on_exit: bool = False
    nice: int = 0
    cpus: list[int] = field(default_factory=list)   # [] = every CPU the launcher may use
    role: str = ''                 # '' = by executable (DEFAULT_ROLES), else 'node'
    container: str = ''            # '' = its own process, else the container process it runs in

    def __post_init__(self) -> None:
        self.role = self.role or DEFAULT_ROLES.get((self.package, self.executable), 'node')

    def command_prefix(self) -> list[str]:
        """The command prefix that gives a process another launcher starts (``ros2 launch``) this node's
        ``nice`` and ``cpus``; ``anyteleop launch`` applies them itself. Like the launcher, what the kernel
        refuses (a negative niceness without CAP_SYS_NICE) is a warning of ``nice`` and the node runs anyway."""
        return ((['nice', '-n', str(self.nice)] if self.nice else [])
                + (['taskset', '--cpu-list', ','.join(str(c) for c in self.cpus)] if self.cpus else []))

    @property
    def fqn(self) -> str:
        ns = self.namespace.rstrip('/')
        return f'{ns}/{self.name}'

    def ros_params_yaml(self) -> str:
        """The inline parameters as a standard ROS 2 params file (for --params-file)."""
        return yaml.safe_dump({self.fqn: {'ros__parameters': self.parameters}}, sort_keys=False)

    def ros_args(self, inline_params_file: Path | None) -> list[str]:
        """``--ros-args`` part of the argv."""
        args = ['--ros-args', '-r', f'__node:={self.name}']
        if self.namespace not in ('', '/'):
            args += ['-r', f'__ns:={self.namespace}']
        for f in self.params_files:
            args += ['--params-file', str(f)]
        if inline_params_file is not None:
            args += ['--params-file', str(inline_params_file)]
        for src, dst in self.remappings.items():
            args += ['-r', f'{src}:={dst}']
        return args


@dataclass
class Graph:
    path: Path
    nodes: list[NodeSpec]
    args: dict[str, Any]
    description: str = ''


# --------------------------------------------------------------------------- substitutions

def _yaml_scalar(text: str) -> Any:
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    return value if isinstance(value, (bool, int, float)) else text


def substitute(value: Any, args: Mapping[str, Any], where: str, path: Path) -> Any:
    """Apply ${...} substitutions recursively."""
    if isinstance(value, dict):
        return {k: substitute(v, args, f'{where}.{k}', path) for k, v in value.items()}
    if isinstance(value, list):
        return [substitute(v, args, f'{where}[{i}]', path) for i, v in enumerate(value)]
    if not isinstance(value, str) or '${' not in value:
        return value

    def lookup(expr: str) -> str:
        if expr == 'repo':
            return str(project_root())
        if expr == 'shared_data':
            return str(Path(os.environ.get('ANYTELEOP_SHARED_DATA', project_root().parent / 'shared' / 'data')))
        kind, _, rest = expr.partition(':')
        if kind == 'arg':
            if rest not in args:
                raise GraphError(f'{path}: {where}: unknown argument ${{arg:{rest}}}; '
                                 f'declared args: {sorted(args) or "none"}')
            return str(args[rest])
        if kind == 'env':
            name, sep, default = rest.partition(':-')
            if name in os.environ:
                return os.environ[name]
            if sep:
                return default
            raise GraphError(f'{path}: {where}: environment variable {name!r} is not set '
                             f'(use ${{env:{name}:-default}} for a default)')
        raise GraphError(f'{path}: {where}: unknown substitution ${{{expr}}}; expected ${{repo}}, '
                         f'${{shared_data}}, ${{arg:NAME}} or ${{env:NAME}}')

    whole = _SUBST.fullmatch(value)
    if whole:
        expr = whole.group(1)
        if expr.startswith('arg:') and expr[4:] in args and not isinstance(args[expr[4:]], str):
            return args[expr[4:]]          # a typed arg (number, bool, list) keeps its type
        return _yaml_scalar(lookup(expr))
    return _SUBST.sub(lambda m: lookup(m.group(1)), value)


# --------------------------------------------------------------------------- parameter checks

def _check_param_value(value: Any, where: str, path: Path) -> None:
    """ROS parameters: bool, int, float, str, or a non-empty list of one of those; nested
    mappings are parameter namespaces (dotted names)."""
    if isinstance(value, dict):
        for k, v in value.items():
            if not isinstance(k, str):
                raise GraphError(f'{path}: {where}: parameter names must be strings, got {k!r}')
            _check_param_value(v, f'{where}.{k}', path)
        return
    if isinstance(value, (bool, int, float, str)):
        return
    if isinstance(value, list):
        if not value:
            raise GraphError(f'{path}: {where}: an empty list has no ROS parameter type; '
                             f'omit the parameter or give at least one element')
        kinds = {bool if isinstance(v, bool) else type(v) for v in value}
        if kinds <= {int, float} and bool not in kinds:
            return
        if len(kinds) != 1 or not kinds <= {bool, int, float, str}:
            raise GraphError(f'{path}: {where}: a ROS parameter list must hold one scalar type '
                             f'(all bool, all numbers or all strings), got {value!r}')
        return
    raise GraphError(f'{path}: {where}: a ROS parameter must be a bool, number, string, list or mapping, '
                     f'got {type(value).__name__} {value!r}')


def check_params_file(file: Path, where: str, path: Path) -> None:
    """A standard ROS 2 params file: {node_name: {ros__parameters: {...}}}."""
    if not file.exists():
        raise GraphError(f'{path}: {where}: params file {file} does not exist')
    try:
        data = yaml.safe_load(file.read_text())
    except yaml.YAMLError as e:
        raise GraphError(f'{path}: {where}: params file {file} is malformed YAML: {e}') from e
    if not isinstance(data, dict) or not data:
        raise GraphError(f'{path}: {where}: params file {file} must map node names to '
                         f'{{ros__parameters: {{...}}}}')
    for node, body in data.items():
        if not isinstance(body, dict) or 'ros__parameters' not in body:
            raise GraphError(f'{path}: {where}: params file {file}: entry {node!r} needs a '
                             f'"ros__parameters" mapping')
        _check_param_value(body['ros__parameters'] or {}, f'{where} ({file.name}: {node})', path)


# --------------------------------------------------------------------------- loading

def _typed(d: dict, key: str, types: tuple, where: str, path: Path, default: Any = None) -> Any:
    value = d.get(key, default)
    if value is not None and not isinstance(value, types):
        names = ' or '.join(t.__name__ for t in types)
        raise GraphError(f'{path}: {where}.{key}: expected {names}, got {type(value).__name__} {value!r}')
    return value


def _nice(value: Any, where: str, path: Path) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not -20 <= value <= 19:
        raise GraphError(f'{path}: {where}: expected an integer niceness -20..19, got {value!r}')
    return value


def _cpus(value: Any, where: str, path: Path) -> list[int]:
    if isinstance(value, str) and re.fullmatch(r'\s*\[?[\d\s,]*\]?\s*', value):
        value = [int(c) for c in value.strip().strip('[]').split(',') if c.strip()]   # cpus:=0,1 / [0,1] / ""
    elif isinstance(value, int) and not isinstance(value, bool):
        value = [value]                                                                # cpus:=1
    if value in (None, []):
        return []
    if not isinstance(value, list) or not all(isinstance(c, int) and not isinstance(c, bool) and c >= 0
                                              for c in value):
        raise GraphError(f'{path}: {where}: expected a list of CPU numbers like [0, 1] (or [] for all), '
                         f'got {value!r}')
    return sorted(set(value))


def _role(raw: dict, where: str, path: Path) -> str:
    role = raw.get('role', '')
    if role and role not in ROLES:
        raise GraphError(f'{path}: {where}.role: expected one of {", ".join(ROLES)}, got {role!r}')
    return role


def _container(raw: dict, where: str, path: Path) -> str:
    name = raw.get('container', '') or ''
    if not isinstance(name, str) or (name and not _NAME.match(name)):
        raise GraphError(f'{path}: {where}.container: expected a name like operator_unit (or ""), got {name!r}')
    return name


def containers(nodes: list[NodeSpec]) -> dict[str, list[NodeSpec]]:
    """Container name -> its nodes, in graph order (nodes without a container are not listed)."""
    out: dict[str, list[NodeSpec]] = {}
    for n in nodes:
        if n.container:
            out.setdefault(n.container, []).append(n)
    return out


def check_containers(nodes: list[NodeSpec], path: Path) -> None:
    """Nodes that share a process: upstream nodes only (a bridge and a recorder stop in their own order,
    so they keep their own process), none respawned, one niceness, one CPU set and one environment."""
    for name, group in containers(nodes).items():
        for n in group:
            if n.role != 'node':
                raise GraphError(f'{path}: {n.fqn}: container {name!r}: a {n.role} runs in its own process '
                                 f'(the launcher stops it after the upstream nodes); remove its container')
            if n.respawn:
                raise GraphError(f'{path}: {n.fqn}: container {name!r}: a node in a container cannot respawn '
                                 f'alone; remove respawn or the container')
        for key in ('nice', 'cpus', 'env'):
            values = {repr(getattr(n, key)) for n in group}
            if len(values) > 1:
                raise GraphError(f'{path}: container {name!r}: its nodes differ in {key} '
                                 f'({", ".join(f"{n.fqn}: {getattr(n, key)!r}" for n in group)}); one process has one')


def _truthy(value: Any, where: str, path: Path) -> bool:
    if isinstance(value, bool):
        return value
    raise GraphError(f'{path}: {where}: expected true or false, got {value!r}')


def load_graph(path: str | Path, overrides: Mapping[str, object] | None = None,
               executable_check: Callable[[str, str], None] | None = None, _depth: int = 0) -> Graph:
    """Parse and validate a graph file.

    ``overrides`` are ``name:=value`` arguments from the command line (they must
    name declared args). ``executable_check(package, executable)`` raises when
    an executable does not exist (the launcher passes the real resolver).
    """
    path = Path(path)
    data = read_yaml(path, GraphError, 'graph file')
    if not isinstance(data, dict):
        raise GraphError(f'{path}: expected a mapping with a "nodes" list at the top level')
    unknown = set(data) - TOP_KEYS
    if unknown:
        raise GraphError(f'{path}: unknown top-level key(s) {sorted(unknown)}; expected {sorted(TOP_KEYS)}')
    declared = data.get('args') or {}
    if not isinstance(declared, dict):
        raise GraphError(f'{path}: args: expected a mapping name -> default value')
    args: dict[str, Any] = {}
    for k, v in declared.items():
        args[k] = substitute(v, args, f'args.{k}', path)
    for k, v in (overrides or {}).items():
        if k not in args:
            raise GraphError(f'{path}: argument {k}:={v} is not declared; '
                             f'declared args: {sorted(args) or "none"}')
        args[k] = _yaml_scalar(v) if isinstance(v, str) else v
    nodes_raw = data.get('nodes') or []
    includes = data.get('include') or []
    if not isinstance(nodes_raw, list) or not isinstance(includes, list) or not (nodes_raw or includes):
        raise GraphError(f'{path}: nodes: expected a non-empty list of node entries (or an include list)')

    root = project_root()
    nodes: list[NodeSpec] = []
    seen: set[str] = set()
    for i, raw in enumerate(nodes_raw):
        where = f'nodes[{i}]'
        if not isinstance(raw, dict):
            raise GraphError(f'{path}: {where}: expected a mapping, got {raw!r}')
        raw = substitute(raw, args, where, path)
        unknown = set(raw) - NODE_KEYS
        if unknown:
            raise GraphError(f'{path}: {where}: unknown key(s) {sorted(unknown)}; expected {sorted(NODE_KEYS)}')
        if not _truthy(raw.get('enabled', True), f'{where}.enabled', path):
            continue
        for key in ('name', 'package', 'executable'):
            if not isinstance(raw.get(key), str) or not raw[key]:
                raise GraphError(f'{path}: {where}.{key}: required, a non-empty string')
        name = raw['name']
        where = f'nodes[{i}] ({name})'
        if not _NAME.match(name):
            raise GraphError(f'{path}: {where}.name: {name!r} is not a valid ROS node name')
        ns = _typed(raw, 'namespace', (str,), where, path, '/')
        if not _NAMESPACE.match(ns):
            raise GraphError(f'{path}: {where}.namespace: {ns!r} is not an absolute ROS namespace like /operator0')
        params = _typed(raw, 'parameters', (dict,), where, path, {}) or {}
        _check_param_value(params, f'{where}.parameters', path)
        files = []
        for j, f in enumerate(_typed(raw, 'params_files', (list,), where, path, []) or []):
            fp = Path(f)
            fp = fp if fp.is_absolute() else root / fp
            check_params_file(fp, f'{where}.params_files[{j}]', path)
            files.append(fp)
        remaps = _typed(raw, 'remappings', (dict,), where, path, {}) or {}
        for src, dst in remaps.items():
            if not isinstance(src, str) or not isinstance(dst, str) or not src or not dst:
                raise GraphError(f'{path}: {where}.remappings: expected topic -> topic strings, '
                                 f'got {src!r}: {dst!r}')
        arguments = [str(a) for a in (_typed(raw, 'arguments', (list,), where, path, []) or [])]
        env = {str(k): str(v) for k, v in (_typed(raw, 'env', (dict,), where, path, {}) or {}).items()}
        spec = NodeSpec(
            name=name, package=raw['package'], executable=raw['executable'], namespace=ns,
            parameters=params, params_files=files, remappings=remaps, arguments=arguments, env=env,
            respawn=_truthy(raw.get('respawn', False), f'{where}.respawn', path),
            respawn_delay=float(_typed(raw, 'respawn_delay', (int, float), where, path, 1.0)),
            shutdown_on_exit=_truthy(raw.get('shutdown_on_exit', False), f'{where}.shutdown_on_exit', path),
            nice=_nice(raw.get('nice', 0), f'{where}.nice', path),
            cpus=_cpus(raw.get('cpus'), f'{where}.cpus', path),
            role=_role(raw, where, path),
            container=_container(raw, where, path),
        )
        if spec.role == 'recorder' and spec.respawn:
            raise GraphError(f'{path}: {where}: a recorder cannot respawn (its exit stops the graph: a demo is '
                             f'never left unrecorded); remove respawn')
        if spec.fqn in seen:
            raise GraphError(f'{path}: {where}: duplicate node {spec.fqn}')
        seen.add(spec.fqn)
        if executable_check is not None:
            try:
                executable_check(spec.package, spec.executable)
            except LookupError as e:
                raise GraphError(f'{path}: {where}: {e}') from e
        nodes.append(spec)
    for i, inc in enumerate(includes):
        where = f'include[{i}]'
        if not isinstance(inc, dict) or not isinstance(inc.get('file'), str) or set(inc) - {'file', 'args'}:
            raise GraphError(f'{path}: {where}: expected {{file: <graph file>, args: {{...}}}}, got {inc!r}')
        if _depth >= MAX_INCLUDE_DEPTH:
            raise GraphError(f'{path}: {where}: includes nested deeper than {MAX_INCLUDE_DEPTH} (a cycle?)')
        inc = substitute(inc, args, where, path)
        file = Path(inc['file'])
        if not file.is_absolute():
            file = root / file if (root / file).exists() else path.parent / file
        if not isinstance(inc.get('args', {}), dict):
            raise GraphError(f'{path}: {where}.args: expected a mapping')
        try:
            sub = load_graph(file, inc.get('args') or {}, executable_check, _depth + 1)
        except GraphError as e:
            raise GraphError(f'{path}: {where}: {e}') from e
        for spec in sub.nodes:
            if spec.fqn in seen:
                raise GraphError(f'{path}: {where} ({file.name}): duplicate node {spec.fqn}')
            seen.add(spec.fqn)
            nodes.append(spec)
    if not nodes:
        raise GraphError(f'{path}: every node is disabled')
    if _depth == 0:
        check_containers(nodes, path)
    return Graph(path=path, nodes=nodes, args=args, description=str(data.get('description', '')))
