"""Robot model registry and arm + hand composition (pure Python, no rclpy).

A robot of the teleop system is an arm (or a free-floating 6-DOF wrist) with a
hand mounted on its flange. Models are named in ``robots/registry.yaml``::

    arms:
      ur5: {urdf: "erd://ur_description/urdf/ur5_robot.urdf",
            base_link: base_link, tip_link: tool0}
    hands:
      allegro_right: {urdf: "erd://allegro_hand_description/urdf/allegro_right_hand.urdf",
                      root_link: palm_link}

and a robot configuration (``config/robots/<name>.yaml``) composes them::

    robot:
      arm: ur5                 # a registry arm name, or "floating"
      hand: allegro_right      # a registry hand name (optional)
      mount: {xyz: [0, 0, 0.095], rpy: [0, 0, 0]}   # hand root in the arm tip frame
      home: {shoulder_lift_joint: -1.57, ...}       # initial joint positions (rad/m); others 0
    motion: {...}              # sections owned by the modules that read them (SECTIONS);
    retargeting: {config: ..}  # any other top-level key is an error

URDF locations are URIs:

* ``erd://<path>``          file of example-robot-data (``.../example-robot-data/robots/<path>``)
* ``pybullet_data://<path>`` file of the pybullet_data package
* ``project://<path>``      file of this repository (e.g. ``project://robots/hands/x.urdf``)
* a plain path (absolute, or relative to the registry file)

``compose_urdf`` returns one URDF text with every mesh path made absolute (so
pybullet, pinocchio and meshcat load it from anywhere) and the hand attached
by a fixed joint ``<hand root>_mount``.
"""
from __future__ import annotations

import copy
import hashlib
import os
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from anyteleop_core.config import REQUIRED, ConfigError, Pose, Reader, read_config
from anyteleop_core.paths import config_path, list_configs, project_root, registry_files

FLOATING_ARM = 'floating'
FLOATING_JOINTS = ('float_x', 'float_y', 'float_z', 'float_roll', 'float_pitch', 'float_yaw')
#: top-level sections of a robot config besides ``robot``, each validated by the module that reads it
SECTIONS = ('motion', 'retargeting')


class RobotConfigError(ConfigError):
    """A registry or robot configuration is wrong; the message names file and key."""


# --------------------------------------------------------------------------- paths

def example_robot_data_dir() -> Path:
    """``.../share/example-robot-data/robots`` of the installed example-robot-data."""
    for base in [Path(sys.prefix)] + [Path(p) for p in sys.path if p]:
        for cand in (base / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}'
                     / 'site-packages' / 'cmeel.prefix', base / 'cmeel.prefix'):
            robots = cand / 'share' / 'example-robot-data' / 'robots'
            if robots.is_dir():
                return robots
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        robots = Path(prefix) / 'share' / 'example-robot-data' / 'robots'
        if prefix and robots.is_dir():
            return robots
    raise RobotConfigError('example-robot-data is not installed (no share/example-robot-data/robots '
                           'found in the Python prefix); run scripts/setup.sh')


def pybullet_data_dir() -> Path:
    import pybullet_data  # local import: only needed for pybullet_data:// URIs
    return Path(pybullet_data.getDataPath())


def resolve_uri(uri: str, relative_to: Path | None = None) -> Path:
    """Turn a registry URI into an existing absolute path (or raise naming it)."""
    if uri.startswith('erd://'):
        path = example_robot_data_dir() / uri[len('erd://'):]
    elif uri.startswith('pybullet_data://'):
        path = pybullet_data_dir() / uri[len('pybullet_data://'):]
    elif uri.startswith('project://'):
        path = project_root() / uri[len('project://'):]
    else:
        path = Path(uri)
        if not path.is_absolute():
            path = (relative_to or project_root()) / path
    if not path.exists():
        raise RobotConfigError(f'{uri!r} resolves to {path}, which does not exist')
    return path.resolve()


def _package_roots(urdf_path: Path) -> list[Path]:
    """Directories that may hold ``<package>`` for ``package://<package>/...``."""
    roots = [urdf_path.parent.parent.parent, urdf_path.parent.parent, urdf_path.parent]
    try:
        erd = example_robot_data_dir()
        roots += [erd.parent.parent, erd]          # share/ (example-robot-data/...), robots/
    except RobotConfigError:
        pass
    try:
        roots.append(pybullet_data_dir())
        roots.append(pybullet_data_dir() / 'xarm')
    except ImportError:
        pass
    roots.append(project_root() / 'robots')
    return roots


def resolve_mesh(filename: str, urdf_path: Path) -> str:
    """Absolute path of a mesh referenced by ``filename`` inside ``urdf_path``."""
    if filename.startswith('file://'):
        filename = filename[len('file://'):]
    if filename.startswith('package://'):
        rel = filename[len('package://'):]
        for root in _package_roots(urdf_path):
            cand = root / rel
            if cand.exists():
                return str(cand.resolve())
        raise RobotConfigError(f'mesh {filename!r} of {urdf_path} not found under any package root')
    path = Path(filename)
    if not path.is_absolute():
        path = urdf_path.parent / path
    if not path.exists():
        raise RobotConfigError(f'mesh {filename!r} of {urdf_path} not found ({path})')
    return str(path.resolve())


# --------------------------------------------------------------------------- registry

@dataclass(frozen=True)
class ArmSpec:
    name: str
    urdf: Path
    base_link: str
    tip_link: str
    srdf: Path | None = None


@dataclass(frozen=True)
class HandSpec:
    name: str
    urdf: Path
    root_link: str
    retargeting: Path | None = None   # default retargeting config of this hand


@dataclass
class Registry:
    arms: dict[str, ArmSpec]
    hands: dict[str, HandSpec]
    path: Path

    def arm(self, name: str) -> ArmSpec:
        if name not in self.arms:
            raise RobotConfigError(f'{self.path}: unknown arm {name!r}; known: {sorted(self.arms)}')
        return self.arms[name]

    def hand(self, name: str) -> HandSpec:
        if name not in self.hands:
            raise RobotConfigError(f'{self.path}: unknown hand {name!r}; known: {sorted(self.hands)}')
        return self.hands[name]


def uri_field(r: Reader, key: str, base: Path, default: Any = REQUIRED) -> Path | None:
    """The file the URI field ``key`` of ``r`` names (:func:`resolve_uri` relative to ``base``; None when an
    optional field is absent), a missing file an error naming r's file and key."""
    uri = r.string(key, default, allow_none=default is not REQUIRED)
    if not uri:
        return None
    try:
        return resolve_uri(uri, base)
    except RobotConfigError as e:
        raise r.fail(key, str(e)) from e


def load_registry(path: str | Path | None = None) -> Registry:
    """One registry file, or (no path) every data root's ``robots/registry.yaml`` merged (anyteleop_core.paths)."""
    if path is None:
        files = registry_files() or [project_root() / 'robots' / 'registry.yaml']
        return merge_registries([load_registry(f) for f in files])
    path = Path(path)
    r = read_config(path, RobotConfigError, 'robot registry')
    arms: dict[str, ArmSpec] = {}
    hands: dict[str, HandSpec] = {}
    for name, a in r.sub('arms').entries():
        arms[name] = ArmSpec(name, uri_field(a, 'urdf', path.parent), a.string('base_link'), a.string('tip_link'),
                             uri_field(a, 'srdf', path.parent, None))
        a.finish()
    for name, h in r.sub('hands').entries():
        hands[name] = HandSpec(name, uri_field(h, 'urdf', path.parent), h.string('root_link'),
                               uri_field(h, 'retargeting', path.parent, None))
        h.finish()
    r.finish()
    return Registry(arms, hands, path)


def merge_registries(registries: list[Registry]) -> Registry:
    """The arms and hands of several registries (path: the first one's); a name defined twice is an error."""
    merged = Registry({}, {}, registries[0].path)
    origin: dict[tuple[str, str], Path] = {}
    for reg in registries:
        for kind, src, dst in (('arm', reg.arms, merged.arms), ('hand', reg.hands, merged.hands)):
            for name, spec in src.items():
                if name in dst:
                    raise RobotConfigError(f'{reg.path}: {kind} {name!r} is already defined in '
                                           f'{origin[kind, name]}; give it another name')
                dst[name] = spec
                origin[kind, name] = reg.path
    return merged


# --------------------------------------------------------------------------- robot config

@dataclass(frozen=True)
class Workspace:
    """Axis-aligned box (robot base frame, m) the wrist target position is clamped into: the robot
    config's ``motion.workspace: {min: [x, y, z], max: [x, y, z]}``, the one workspace box of a robot."""
    min: tuple[float, float, float] = (-1.0, -1.0, 0.0)
    max: tuple[float, float, float] = (1.0, 1.0, 1.0)


def read_workspace(r: Reader) -> Workspace:
    """The workspace box from its Reader (``motion.workspace``); absent keys keep the defaults."""
    ws = Workspace(r.vec('min', 3, Workspace.min), r.vec('max', 3, Workspace.max))  # type: ignore[arg-type]
    if any(lo >= hi for lo, hi in zip(ws.min, ws.max)):
        raise r.fail(None, f'min {ws.min} must be below max {ws.max}')
    r.finish()
    return ws


def robot_workspace(cfg: 'RobotConfig') -> Workspace:
    """The workspace box of a robot config (its ``motion.workspace``)."""
    motion = Reader(cfg.sections.get('motion'), 'motion', cfg.path, RobotConfigError)
    return read_workspace(motion.sub('workspace'))


def robot_frame(namespace: str, link: str) -> str:
    """The frame name of a robot's ``link``: ``<namespace>/<link>`` (namespace without slashes), ``link`` in
    the root namespace."""
    ns = namespace.strip('/')
    return f'{ns}/{link}' if ns else link


def is_robot_frame(frame: str, namespace: str, link: str) -> bool:
    """A stamped input for this robot's ``link``: the frame is empty (not given), ``link`` or exactly
    ``<namespace>/<link>`` (docs/interfaces.md); another robot's ``robot1/base_link`` is not ``robot0``'s."""
    return frame in ('', link, robot_frame(namespace, link))


@dataclass
class RobotConfig:
    """A composed arm-hand robot. ``sections`` holds the module sections verbatim."""
    name: str
    path: Path
    arm: ArmSpec | None            # None for a floating hand
    hand: HandSpec | None
    mount: Pose                    # the hand root in the arm tip frame
    sections: dict[str, Any] = field(default_factory=dict)
    #: ``robot.home``: joint name -> position (rad or m), the initial/rest posture
    #: (the sim bridge starts there; joints not named start at 0 clipped into their limits).
    home: dict[str, float] = field(default_factory=dict)

    @property
    def floating(self) -> bool:
        return self.arm is None

    def section(self, key: str) -> dict[str, Any]:
        """A module's section (``motion``, ``retargeting``), ``{}`` when absent."""
        return Reader(self.sections.get(key), key, self.path, RobotConfigError).data

    @property
    def base_link(self) -> str:
        return self.arm.base_link if self.arm else 'float_base'

    @property
    def ee_link(self) -> str:
        """The link the wrist target drives: the hand root (or the arm tip with no hand)."""
        if self.hand:
            return self.hand.root_link
        return self.arm.tip_link if self.arm else 'float_wrist'


def robot_config_path(name_or_path: str | Path) -> Path:
    """``config/robots/<name>.yaml`` of the first data root that has it, or a path (anyteleop_core.paths)."""
    return config_path('robots', name_or_path)


def list_robots() -> list[str]:
    return list_configs('robots')


def load_robot_config(name_or_path: str | Path, registry: Registry | None = None) -> RobotConfig:
    """Load ``config/robots/<name>.yaml`` (or a path) into a RobotConfig."""
    path = robot_config_path(name_or_path)
    r = read_config(path, RobotConfigError, 'robot config', hint=lambda: f'known robots: {list_robots()}')
    reg = registry or load_registry()
    robot = r.sub('robot', REQUIRED)
    arm_name = robot.string('arm', FLOATING_ARM)
    hand_name = robot.string('hand', None, allow_none=True)
    try:
        arm = None if arm_name == FLOATING_ARM else reg.arm(arm_name)
    except RobotConfigError as e:
        raise robot.fail('arm', str(e)) from e
    try:
        hand = reg.hand(hand_name) if hand_name else None
    except RobotConfigError as e:
        raise robot.fail('hand', str(e)) from e
    if arm is None and hand is None:
        raise robot.fail(None, 'needs an arm, a hand, or both')
    mount = robot.pose('mount')
    home_r = robot.sub('home')
    home = {name: home_r.number(name) for name in home_r.keys()}
    robot.finish()
    sections = {key: r.raw(key) for key in SECTIONS if r.has(key)}
    r.finish()
    return RobotConfig(path.stem, path, arm, hand, mount, sections, home)


# --------------------------------------------------------------------------- URDF composition

def _absolutise_meshes(root: ET.Element, urdf_path: Path) -> None:
    for mesh in root.iter('mesh'):
        fn = mesh.get('filename')
        if fn:
            mesh.set('filename', resolve_mesh(fn, urdf_path))


def _strip_non_kinematic(root: ET.Element) -> None:
    for tag in ('gazebo', 'transmission', 'ros2_control'):
        for el in list(root.findall(tag)):
            root.remove(el)


def load_urdf_tree(urdf_path: Path) -> ET.Element:
    try:
        root = ET.parse(urdf_path).getroot()
    except ET.ParseError as e:
        raise RobotConfigError(f'{urdf_path}: malformed URDF: {e}') from e
    _strip_non_kinematic(root)
    _absolutise_meshes(root, urdf_path)
    return root


def _link_names(root: ET.Element) -> set[str]:
    return {el.get('name') for el in root.findall('link')}


def _floating_base_urdf() -> ET.Element:
    """Six joints (x, y, z prismatic; roll, pitch, yaw revolute) ending in ``float_wrist``."""
    root = ET.Element('robot', name='floating_base')
    names = ['float_base', 'float_link_x', 'float_link_y', 'float_link_z',
             'float_link_roll', 'float_link_pitch', 'float_wrist']
    for n in names:
        link = ET.SubElement(root, 'link', name=n)
        inertial = ET.SubElement(link, 'inertial')
        ET.SubElement(inertial, 'mass', value='0.01' if n != 'float_base' else '1.0')
        ET.SubElement(inertial, 'inertia', ixx='1e-5', iyy='1e-5', izz='1e-5', ixy='0', ixz='0', iyz='0')
    axes = ['1 0 0', '0 1 0', '0 0 1', '1 0 0', '0 1 0', '0 0 1']
    for i, (jn, axis) in enumerate(zip(FLOATING_JOINTS, axes)):
        prismatic = i < 3
        j = ET.SubElement(root, 'joint', name=jn, type='prismatic' if prismatic else 'revolute')
        ET.SubElement(j, 'parent', link=names[i])
        ET.SubElement(j, 'child', link=names[i + 1])
        ET.SubElement(j, 'origin', xyz='0 0 0', rpy='0 0 0')
        ET.SubElement(j, 'axis', xyz=axis)
        lo, hi = (-1.5, 1.5) if prismatic else (-6.2832, 6.2832)
        ET.SubElement(j, 'limit', lower=str(lo), upper=str(hi),
                      effort='100', velocity='2.0' if prismatic else '6.0')
    return root


def compose_urdf(cfg: RobotConfig) -> str:
    """One URDF text: the arm (or the floating base) with the hand on a fixed mount joint."""
    if cfg.arm is not None:
        root = load_urdf_tree(cfg.arm.urdf)
        tip = cfg.arm.tip_link
        if tip not in _link_names(root):
            raise RobotConfigError(f'{cfg.path}: arm tip link {tip!r} not in {cfg.arm.urdf}')
    else:
        root = _floating_base_urdf()
        tip = 'float_wrist'
    root.set('name', cfg.name)
    if cfg.hand is not None:
        hand_root = load_urdf_tree(cfg.hand.urdf)
        if cfg.hand.root_link not in _link_names(hand_root):
            raise RobotConfigError(f'{cfg.path}: hand root link {cfg.hand.root_link!r} '
                                   f'not in {cfg.hand.urdf}')
        clash = _link_names(root) & _link_names(hand_root)
        if clash:
            raise RobotConfigError(f'{cfg.path}: arm and hand share link names {sorted(clash)}')
        # URDF-level materials may be defined in both with the same name: keep the first.
        known_materials = {m.get('name') for m in root.findall('material')}
        for el in hand_root:
            if el.tag == 'material' and el.get('name') in known_materials:
                continue
            root.append(copy.deepcopy(el))
        j = ET.SubElement(root, 'joint', name=f'{cfg.hand.root_link}_mount', type='fixed')
        ET.SubElement(j, 'parent', link=tip)
        ET.SubElement(j, 'child', link=cfg.hand.root_link)
        ET.SubElement(j, 'origin', xyz=' '.join(map(repr, cfg.mount.xyz)),
                      rpy=' '.join(map(repr, cfg.mount.rpy)))
    return ET.tostring(root, encoding='unicode')


def write_cached_urdf(text: str, name: str, subdir: str, cache_dir: str | Path | None = None) -> Path:
    """Write URDF text to ``<cache>/<subdir>/<name>-<digest>.urdf`` (content-addressed, written atomically).

    ``<cache>``: ``cache_dir``, else ``$ANYTELEOP_CACHE``, else ``~/.cache/anyteleop``.
    """
    cache = Path(cache_dir or os.environ.get('ANYTELEOP_CACHE', Path.home() / '.cache' / 'anyteleop'))
    cache = cache / subdir
    cache.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    path = cache / f'{name}-{digest}.urdf'
    if not path.exists():
        tmp = path.with_suffix(f'.tmp{os.getpid()}')
        tmp.write_text(text)
        tmp.replace(path)
    return path


def composed_urdf_path(cfg: RobotConfig, cache_dir: str | Path | None = None) -> Path:
    """Write the composed URDF to a cache file (content-addressed) and return its path."""
    return write_cached_urdf(compose_urdf(cfg), cfg.name, 'urdf', cache_dir)
