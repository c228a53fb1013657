"""Retargeting configuration: this project's YAML format and dex-retargeting's.

This project's format (``config/retargeting/<hand>.yaml``)::

    hand:
      urdf: project://robots/hands/inspire_right.urdf   # registry URI or path (relative to this file)
      side: right                # the human hand the robot hand corresponds to; the other is mirrored
      wrist_to_root_rpy: [0, 0, 0]   # rotation of the robot root frame in the human wrist frame
      extra_links: {wrist: {parent: palm_link, xyz: [0, 0, -0.095]}}   # virtual points the URDF lacks
    optimizer:
      type: vector               # vector | position | dexpilot | distance
      scaling: 1.2               # human -> robot size
      smoothness: 4.0e-3         # beta of beta |q - q_prev|^2
      loss: {type: huber, delta: 0.02}   # or {type: squared}
      vectors:                   # vector: origin/task links, human keypoints [from, to], weight
        - {origin: base_link, task: thumb_tip, human: [0, 4]}
      # position: links: [{link: .., human: 4}], offset: [x, y, z]
      # dexpilot: wrist_link, fingertip_links (thumb first), human_fingertips, project_dist, escape_dist, eta1, eta2
      # distance: pairs: [{links: [a, b], human: [4, 8]}], offset
      target_joints: null        # optimised joints (default: every non-mimic joint)
      fixed_joints: {}           # values of joints that are not optimised
      has_joint_limits: true
      ignore_mimic_joint: false
      add_dummy_free_joint: false
    solver: {max_iterations: 30, cost_tolerance: 1.0e-10, step_tolerance: 1.0e-6, gradient_tolerance: 1.0e-5,
             trust_radius: 0.2, curvature: newton}    # newton | gauss_newton | irls (solver.SolverOptions)
    filter: {low_pass_alpha: 1.0}    # y += alpha (x - y); 1 = no filter
    input: {min_palm_length_m: 0.03, max_palm_length_m: 0.25, max_extent_m: 0.45}

dex-retargeting's format (a top-level ``retargeting:`` mapping with its keys:
``type``, ``urdf_path``, ``target_origin_link_names``, ``target_task_link_names``,
``target_link_human_indices``, ``target_link_names``, ``wrist_link_name``,
``finger_tip_link_names``, ``scaling_factor``, ``normal_delta``, ``huber_delta``,
``project_dist``, ``escape_dist``, ``has_joint_limits``, ``ignore_mimic_joint``,
``add_dummy_free_joint``, ``target_joint_names``, ``low_pass_alpha``) is read by
:func:`load_config` too; its ``urdf_path`` is resolved against ``urdf_dir`` (or the
config's folder). Both are read with :class:`anyteleop_core.config.Reader`: every error names the
file and the key, and an unknown key is an error.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from anyteleop_core import config as core_config
from anyteleop_core.config import REQUIRED, Reader, read_config
from anyteleop_core.robots import HandSpec, RobotConfigError, load_registry, load_robot_config, uri_field
from anyteleop_core.transforms import rpy_to_matrix

from anyteleop_retargeting.solver import CURVATURES, SolverOptions


class ConfigError(core_config.ConfigError):
    """A retargeting config is wrong; the message names the file and the key."""


TYPES = ('vector', 'position', 'dexpilot', 'distance')


@dataclass
class RetargetingConfig:
    type: str
    urdf: Path
    source: str = '<dict>'                     # file the config came from (for error messages)
    format: str = 'anyteleop'                  # 'anyteleop' or 'dex_retargeting'
    side: str = 'right'
    wrist_to_root: np.ndarray = field(default_factory=lambda: np.eye(3))
    root_link: str | None = None
    extra_links: dict[str, tuple[str, tuple[float, float, float]]] = field(default_factory=dict)
    scaling: float = 1.0
    smoothness: float = 4e-3
    loss: str = 'huber'
    huber_delta: float = 0.02
    # vector
    origin_links: list[str] = field(default_factory=list)
    task_links: list[str] = field(default_factory=list)
    human_indices: np.ndarray | None = None    # (2, k) vector; (k,) position
    weights: list[float] | None = None
    # position
    links: list[str] = field(default_factory=list)
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # dexpilot
    wrist_link: str | None = None
    fingertip_links: list[str] = field(default_factory=list)
    human_fingertips: list[int] | None = None
    project_dist: float = 0.03
    escape_dist: float = 0.05
    eta1: float = 1e-4
    eta2: float = 3e-2
    # distance
    link_pairs: list[tuple[str, str]] = field(default_factory=list)
    human_pairs: list[tuple[int, int]] = field(default_factory=list)
    distance_offset: float = 0.0
    # joints
    target_joints: list[str] | None = None
    fixed_joints: dict[str, float] = field(default_factory=dict)
    has_joint_limits: bool = True
    ignore_mimic_joint: bool = False
    add_dummy_free_joint: bool = False
    # solver, filter, input checks
    solver: dict[str, Any] = field(default_factory=dict)
    low_pass_alpha: float = 1.0
    min_palm_length_m: float = 0.03
    max_palm_length_m: float = 0.25
    max_extent_m: float = 0.45

    def err(self, key: str, msg: str) -> ConfigError:
        return ConfigError(f'{self.source}: {key}: {msg}')


# ----------------------------------------------------------------------------- own format

KEYPOINT = {'minimum': 0, 'maximum': 20}      # a human keypoint index (MediaPipe's 21 landmarks)


def parse_config(data: dict, source: str = '<dict>', base_dir: Path | None = None) -> RetargetingConfig:
    """This project's format (a dict as loaded from YAML) -> RetargetingConfig."""
    r = Reader(data, '', source, ConfigError)
    r.string('description', '')
    hand = r.sub('hand', REQUIRED)
    opt = r.sub('optimizer', REQUIRED)
    kind = opt.string('type').lower()
    if kind not in TYPES:
        raise opt.fail('type', f'{kind!r} is not one of {list(TYPES)}')
    cfg = RetargetingConfig(type=kind, urdf=uri_field(hand, 'urdf', base_dir or Path.cwd()), source=source)
    cfg.side = hand.string('side', 'right').lower()
    if cfg.side not in ('right', 'left'):
        raise hand.fail('side', f'expected right or left, got {cfg.side!r}')
    cfg.wrist_to_root = rpy_to_matrix(*hand.vec('wrist_to_root_rpy', 3, (0.0, 0.0, 0.0)))
    cfg.root_link = hand.string('root_link', None, allow_none=True)
    for name, link in hand.sub('extra_links').entries():
        cfg.extra_links[name] = (link.string('parent'), link.vec('xyz', 3, (0.0, 0.0, 0.0)))  # type: ignore[assignment]
        link.finish()
    hand.finish()
    cfg.scaling = opt.number('scaling', 1.0, positive=True)
    cfg.smoothness = opt.number('smoothness', 4e-3, minimum=0.0)
    loss = opt.sub('loss')
    cfg.loss = loss.string('type', 'huber').lower()
    if cfg.loss not in ('huber', 'squared'):
        raise loss.fail('type', f'expected huber or squared, got {cfg.loss!r}')
    cfg.huber_delta = loss.number('delta', 0.02, positive=True)
    loss.finish()
    if kind == 'vector':
        vectors = list(opt.items('vectors', REQUIRED))
        if not vectors:
            raise opt.fail('vectors', 'needs at least one vector')
        pairs, cfg.weights = [], []
        for v in vectors:
            cfg.origin_links.append(v.string('origin'))
            cfg.task_links.append(v.string('task'))
            pairs.append(v.integers('human', 2, **KEYPOINT))
            cfg.weights.append(v.number('weight', 1.0, minimum=0.0))
            v.finish()
        cfg.human_indices = np.array(pairs, dtype=int).T
    elif kind == 'position':
        idx, cfg.weights = [], []
        for v in opt.items('links', REQUIRED):
            cfg.links.append(v.string('link'))
            idx.append(v.integer('human', **KEYPOINT))
            cfg.weights.append(v.number('weight', 1.0, minimum=0.0))
            v.finish()
        cfg.human_indices = np.array(idx, dtype=int)
        cfg.offset = opt.vec('offset', 3, (0.0, 0.0, 0.0))    # type: ignore[assignment]
    elif kind == 'dexpilot':
        cfg.wrist_link = opt.string('wrist_link')
        cfg.fingertip_links = opt.strings('fingertip_links')
        if opt.raw('human_fingertips') is not None:
            cfg.human_fingertips = opt.integers('human_fingertips', len(cfg.fingertip_links), **KEYPOINT)
        for key in ('project_dist', 'escape_dist', 'eta1', 'eta2'):
            setattr(cfg, key, opt.number(key, getattr(cfg, key), minimum=0.0))
    elif kind == 'distance':
        for p in opt.items('pairs', REQUIRED):
            links = p.strings('links')
            if len(links) != 2:
                raise p.fail('links', f'expected [link, link], got {links!r}')
            cfg.link_pairs.append((links[0], links[1]))
            cfg.human_pairs.append(tuple(p.integers('human', 2, **KEYPOINT)))   # type: ignore[arg-type]
            p.finish()
        cfg.distance_offset = opt.number('offset', 0.0)
    cfg.target_joints = opt.strings('target_joints', None, allow_none=True)
    fixed = opt.sub('fixed_joints')
    cfg.fixed_joints = {name: fixed.number(name) for name in fixed.keys()}
    cfg.has_joint_limits = opt.flag('has_joint_limits', True)
    cfg.ignore_mimic_joint = opt.flag('ignore_mimic_joint', False)
    cfg.add_dummy_free_joint = opt.flag('add_dummy_free_joint', False)
    opt.finish()
    solver, d = r.sub('solver'), SolverOptions()
    cfg.solver = {'max_iterations': solver.integer('max_iterations', d.max_iterations, minimum=1),
                  'cost_tolerance': solver.number('cost_tolerance', d.cost_tolerance, minimum=0.0),
                  'step_tolerance': solver.number('step_tolerance', d.step_tolerance, minimum=0.0),
                  'gradient_tolerance': solver.number('gradient_tolerance', d.gradient_tolerance, minimum=0.0),
                  'trust_radius': solver.number('trust_radius', d.trust_radius, positive=True),
                  'curvature': solver.string('curvature', d.curvature, choices=CURVATURES)}
    solver.finish()
    filt = r.sub('filter')
    cfg.low_pass_alpha = filt.number('low_pass_alpha', 1.0, positive=True, maximum=1.0)
    filt.finish()
    inp = r.sub('input')
    for key in ('min_palm_length_m', 'max_palm_length_m', 'max_extent_m'):
        setattr(cfg, key, inp.number(key, getattr(cfg, key), positive=True))
    inp.finish()
    r.finish()
    return cfg


# ----------------------------------------------------------------------------- dex-retargeting format

def parse_dex_config(data: dict, source: str = '<dict>', urdf_dir: Path | None = None) -> RetargetingConfig:
    """dex-retargeting's ``retargeting:`` mapping -> RetargetingConfig (same defaults as dex-retargeting).

    Every key of dex-retargeting's schema is accepted for every type (dex-retargeting ignores the ones a
    type does not use, and so does this reader); any other key is an error.
    """
    r = Reader(data, 'retargeting', source, ConfigError)
    kind = r.string('type').lower()
    if kind not in ('vector', 'position', 'dexpilot'):
        raise r.fail('type', f'{kind!r} is not one of vector, position, dexpilot')
    urdf = uri_field(r, 'urdf_path', urdf_dir or Path(source).parent)
    cfg = RetargetingConfig(type=kind, urdf=urdf, source=source, format='dex_retargeting')
    cfg.scaling = r.number('scaling_factor', 1.0, positive=True)
    cfg.smoothness = r.number('normal_delta', 4e-3, minimum=0.0)
    cfg.huber_delta = r.number('huber_delta', 0.03 if kind == 'dexpilot' else 0.02, positive=True)
    cfg.project_dist = r.number('project_dist', 0.03, minimum=0.0)
    cfg.escape_dist = r.number('escape_dist', 0.05, minimum=0.0)
    names = {key: r.strings(key, None, allow_none=True) for key in (
        'target_origin_link_names', 'target_task_link_names', 'target_link_names', 'finger_tip_link_names')}
    wrist = r.string('wrist_link_name', None, allow_none=True)
    hi = r.raw('target_link_human_indices')
    key = 'target_link_human_indices'

    def need(name: str) -> list[str]:
        if names[name] is None:
            raise r.fail(None, f'missing key {name!r} (required for {kind} retargeting)')
        return names[name]   # type: ignore[return-value]

    if kind == 'vector':
        cfg.origin_links, cfg.task_links = need('target_origin_link_names'), need('target_task_link_names')
        if hi is None:
            raise r.fail(key, 'missing (required for vector retargeting)')
        arr = np.asarray(hi)
        if arr.shape != (2, len(cfg.task_links)) or len(cfg.origin_links) != len(cfg.task_links) \
                or arr.dtype.kind not in 'iu' or arr.min() < 0 or arr.max() > 20:
            raise r.fail(key, f'expected 2 rows of {len(cfg.task_links)} keypoint indices 0..20 (one column '
                              f'per origin/task link pair: {len(cfg.origin_links)} origin, '
                              f'{len(cfg.task_links)} task links), got {hi!r}')
        cfg.human_indices = arr.astype(int)
    elif kind == 'position':
        cfg.links = need('target_link_names')
        if hi is None:
            raise r.fail(key, 'missing (required for position retargeting)')
        cfg.human_indices = np.array(r.integers(key, len(cfg.links), **KEYPOINT), dtype=int)
    else:
        if wrist is None:
            raise r.fail(None, "missing key 'wrist_link_name' (required for dexpilot retargeting)")
        cfg.wrist_link, cfg.fingertip_links = wrist, need('finger_tip_link_names')
        if hi is not None:
            raise r.fail(key, 'custom indices for dexpilot are not supported')
    cfg.target_joints = r.strings('target_joint_names', None, allow_none=True)
    cfg.has_joint_limits = r.flag('has_joint_limits', True)
    cfg.ignore_mimic_joint = r.flag('ignore_mimic_joint', False)
    cfg.add_dummy_free_joint = r.flag('add_dummy_free_joint', False)
    alpha = r.number('low_pass_alpha', 0.1)
    cfg.low_pass_alpha = alpha if 0.0 < alpha <= 1.0 else 1.0    # dex-retargeting: outside [0, 1] = no filter
    r.finish()
    return cfg


def load_config(path: str | Path, urdf_dir: str | Path | None = None) -> RetargetingConfig:
    """Load a retargeting config file in either format (detected by its top-level keys)."""
    path = Path(path).resolve()
    r = read_config(path, ConfigError, 'retargeting config')
    if not r.has('retargeting'):
        return parse_config(r.data, str(path), path.parent)
    cfg = parse_dex_config(r.raw('retargeting'), str(path), Path(urdf_dir) if urdf_dir else None)
    r.finish()
    return cfg


@dataclass
class HandTarget:
    """Which hand a retargeting setup drives and with which config (see :func:`resolve_hand`)."""
    spec: HandSpec
    base_link: str | None        # the arm's base link (None for a hand on its own)
    config_path: Path


def resolve_hand(robot: str = '', hand: str = '', config: str = '') -> HandTarget:
    """The hand and retargeting config of a robot config (``robot``) or a registry hand (``hand``).

    Exactly one of ``robot`` and ``hand``. ``config`` overrides the default, which is the
    robot config's ``retargeting.config`` entry, else the hand's registry ``retargeting:``.
    """
    if bool(robot) == bool(hand):
        raise ValueError("set exactly one of 'robot' (config/robots/<name>.yaml) "
                         "and 'hand' (a hand of robots/registry.yaml)")
    if robot:
        rcfg = load_robot_config(robot)
        section = Reader(rcfg.sections.get('retargeting'), 'retargeting', rcfg.path, RobotConfigError)
        own = section.string('config', '')        # relative to the robot config
        section.finish()
        if not config and own:
            config = str((rcfg.path.parent / own).resolve())
        if rcfg.hand is not None:
            spec = rcfg.hand
        elif config and rcfg.arm is not None:
            # a gripper that is part of the arm URDF (Panda): the arm's end-effector link is the hand root
            spec = HandSpec(f'{rcfg.name}_hand', rcfg.arm.urdf, rcfg.ee_link, Path(config))
        else:
            raise ValueError(f'robot {robot!r} ({rcfg.path}) has no hand to retarget to (no robot.hand, '
                             f'no retargeting.config)')
        base_link = rcfg.base_link
    else:
        spec, base_link = load_registry().hand(hand), None
    if not config:
        if spec.retargeting is None:
            raise ValueError(f"hand {spec.name!r} has no default retargeting config in the registry; "
                             f"set the parameter 'config'")
        config = str(spec.retargeting)
    return HandTarget(spec, base_link, Path(config))
