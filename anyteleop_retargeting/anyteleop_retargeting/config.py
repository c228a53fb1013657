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
    solver: {max_iterations: 30, cost_tolerance: 1.0e-10, step_tolerance: 1.0e-6, curvature: exact}
    filter: {low_pass_alpha: 1.0}    # y += alpha (x - y); 1 = no filter
    input: {min_palm_length_m: 0.03, max_palm_length_m: 0.25, max_extent_m: 0.45}

dex-retargeting's format (a top-level ``retargeting:`` mapping with its keys:
``type``, ``urdf_path``, ``target_origin_link_names``, ``target_task_link_names``,
``target_link_human_indices``, ``target_link_names``, ``wrist_link_name``,
``finger_tip_link_names``, ``scaling_factor``, ``normal_delta``, ``huber_delta``,
``project_dist``, ``escape_dist``, ``has_joint_limits``, ``ignore_mimic_joint``,
``add_dummy_free_joint``, ``target_joint_names``, ``low_pass_alpha``) is read by
:func:`load_config` too; its ``urdf_path`` is resolved against ``urdf_dir`` (or the
config's folder). Every error names the file and the key.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from anyteleop_core.robots import RobotConfigError, resolve_uri
from anyteleop_core.transforms import rpy_to_matrix
from anyteleop_core.config import read_yaml_mapping


class ConfigError(ValueError):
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


# ----------------------------------------------------------------------------- helpers

def _get(d: dict, key: str, where: str, kind=None, default: Any = ..., required: bool = False):
    if not isinstance(d, dict):
        raise ConfigError(f'{where}: expected a mapping, got {type(d).__name__}')
    if key not in d or d[key] is None:
        if required or default is ...:
            if required:
                raise ConfigError(f'{where}.{key}: missing (required)')
            return None
        return default
    v = d[key]
    if kind is float:
        try:
            return float(v)
        except (TypeError, ValueError) as e:
            raise ConfigError(f'{where}.{key}: expected a number, got {v!r}') from e
    if kind is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ConfigError(f'{where}.{key}: expected an integer, got {v!r}')
        return v
    if kind is bool:
        if not isinstance(v, bool):
            raise ConfigError(f'{where}.{key}: expected true/false, got {v!r}')
        return v
    if kind is str:
        if not isinstance(v, str):
            raise ConfigError(f'{where}.{key}: expected a string, got {v!r}')
        return v
    if kind is list:
        if not isinstance(v, list):
            raise ConfigError(f'{where}.{key}: expected a list, got {v!r}')
        return v
    if kind is dict:
        if not isinstance(v, dict):
            raise ConfigError(f'{where}.{key}: expected a mapping, got {v!r}')
        return v
    return v


def _check_keys(d: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise ConfigError(f'{where}: unknown key(s) {unknown}; allowed: {sorted(allowed)}')


def _str_list(v, where: str) -> list[str]:
    if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
        raise ConfigError(f'{where}: expected a list of link/joint names, got {v!r}')
    return list(v)


def _keypoint_index(v, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 20:
        raise ConfigError(f'{where}: expected a human keypoint index 0..20, got {v!r}')
    return v


def _resolve_urdf(uri: str, base: Path, where: str) -> Path:
    try:
        return resolve_uri(uri, base)
    except RobotConfigError as e:
        raise ConfigError(f'{where}: {e}') from e


def _read_yaml(path: Path) -> dict:
    return read_yaml_mapping(path, ConfigError, 'retargeting config')


# ----------------------------------------------------------------------------- own format

_HAND_KEYS = {'urdf', 'side', 'wrist_to_root_rpy', 'root_link', 'extra_links'}
_OPT_KEYS = {'type', 'scaling', 'smoothness', 'loss', 'vectors', 'links', 'offset', 'wrist_link',
             'fingertip_links', 'human_fingertips', 'project_dist', 'escape_dist', 'eta1', 'eta2', 'pairs',
             'target_joints', 'fixed_joints', 'has_joint_limits', 'ignore_mimic_joint', 'add_dummy_free_joint'}
_SOLVER_KEYS = {'max_iterations', 'cost_tolerance', 'step_tolerance', 'trust_radius', 'curvature'}


def parse_config(data: dict, source: str = '<dict>', base_dir: Path | None = None) -> RetargetingConfig:
    """This project's format (a dict as loaded from YAML) -> RetargetingConfig."""
    base = base_dir or Path.cwd()
    _check_keys(data, {'hand', 'optimizer', 'solver', 'filter', 'input', 'description'}, source)
    hand = _get(data, 'hand', source, dict, required=True)
    _check_keys(hand, _HAND_KEYS, f'{source}: hand')
    opt = _get(data, 'optimizer', source, dict, required=True)
    _check_keys(opt, _OPT_KEYS, f'{source}: optimizer')
    w = f'{source}: optimizer'
    kind = _get(opt, 'type', w, str, required=True).lower()
    if kind not in TYPES:
        raise ConfigError(f'{w}.type: {kind!r} is not one of {list(TYPES)}')
    cfg = RetargetingConfig(type=kind, urdf=_resolve_urdf(_get(hand, 'urdf', f'{source}: hand', str, required=True),
                                                          base, f'{source}: hand.urdf'), source=source)
    side = _get(hand, 'side', f'{source}: hand', str, 'right').lower()
    if side not in ('right', 'left'):
        raise ConfigError(f'{source}: hand.side: expected right or left, got {side!r}')
    cfg.side = side
    rpy = _get(hand, 'wrist_to_root_rpy', f'{source}: hand', list, [0.0, 0.0, 0.0])
    if len(rpy) != 3:
        raise ConfigError(f'{source}: hand.wrist_to_root_rpy: expected 3 angles, got {rpy!r}')
    cfg.wrist_to_root = rpy_to_matrix(*[float(a) for a in rpy])
    cfg.root_link = _get(hand, 'root_link', f'{source}: hand', str, None)
    extra = _get(hand, 'extra_links', f'{source}: hand', dict, {})
    for name, spec in extra.items():
        we = f'{source}: hand.extra_links.{name}'
        _check_keys(spec, {'parent', 'xyz'}, we)
        xyz = _get(spec, 'xyz', we, list, [0.0, 0.0, 0.0])
        if len(xyz) != 3:
            raise ConfigError(f'{we}.xyz: expected [x, y, z], got {xyz!r}')
        cfg.extra_links[str(name)] = (_get(spec, 'parent', we, str, required=True), tuple(float(v) for v in xyz))
    cfg.scaling = _get(opt, 'scaling', w, float, 1.0)
    cfg.smoothness = _get(opt, 'smoothness', w, float, 4e-3)
    loss = _get(opt, 'loss', w, dict, {'type': 'huber'})
    _check_keys(loss, {'type', 'delta'}, f'{w}.loss')
    cfg.loss = _get(loss, 'type', f'{w}.loss', str, 'huber').lower()
    if cfg.loss not in ('huber', 'squared'):
        raise ConfigError(f'{w}.loss.type: expected huber or squared, got {cfg.loss!r}')
    cfg.huber_delta = _get(loss, 'delta', f'{w}.loss', float, 0.02)
    if kind == 'vector':
        vecs = _get(opt, 'vectors', w, list, required=True)
        if not vecs:
            raise ConfigError(f'{w}.vectors: needs at least one vector')
        hi = []
        weights = []
        for i, v in enumerate(vecs):
            wv = f'{w}.vectors[{i}]'
            _check_keys(v, {'origin', 'task', 'human', 'weight'}, wv)
            cfg.origin_links.append(_get(v, 'origin', wv, str, required=True))
            cfg.task_links.append(_get(v, 'task', wv, str, required=True))
            h = _get(v, 'human', wv, list, required=True)
            if len(h) != 2:
                raise ConfigError(f'{wv}.human: expected [from, to] keypoint indices, got {h!r}')
            hi.append([_keypoint_index(h[0], f'{wv}.human[0]'), _keypoint_index(h[1], f'{wv}.human[1]')])
            weights.append(_get(v, 'weight', wv, float, 1.0))
        cfg.human_indices = np.array(hi, dtype=int).T
        cfg.weights = weights
    elif kind == 'position':
        links = _get(opt, 'links', w, list, required=True)
        idx, weights = [], []
        for i, v in enumerate(links):
            wv = f'{w}.links[{i}]'
            _check_keys(v, {'link', 'human', 'weight'}, wv)
            cfg.links.append(_get(v, 'link', wv, str, required=True))
            idx.append(_keypoint_index(_get(v, 'human', wv, required=True), f'{wv}.human'))
            weights.append(_get(v, 'weight', wv, float, 1.0))
        cfg.human_indices = np.array(idx, dtype=int)
        cfg.weights = weights
        off = _get(opt, 'offset', w, list, [0.0, 0.0, 0.0])
        if len(off) != 3:
            raise ConfigError(f'{w}.offset: expected [x, y, z], got {off!r}')
        cfg.offset = tuple(float(o) for o in off)
    elif kind == 'dexpilot':
        cfg.wrist_link = _get(opt, 'wrist_link', w, str, required=True)
        cfg.fingertip_links = _str_list(_get(opt, 'fingertip_links', w, list, required=True), f'{w}.fingertip_links')
        hf = _get(opt, 'human_fingertips', w, list, None)
        if hf is not None:
            cfg.human_fingertips = [_keypoint_index(h, f'{w}.human_fingertips') for h in hf]
        for key in ('project_dist', 'escape_dist', 'eta1', 'eta2'):
            setattr(cfg, key, _get(opt, key, w, float, getattr(cfg, key)))
    elif kind == 'distance':
        pairs = _get(opt, 'pairs', w, list, required=True)
        for i, p in enumerate(pairs):
            wv = f'{w}.pairs[{i}]'
            _check_keys(p, {'links', 'human'}, wv)
            links = _str_list(_get(p, 'links', wv, list, required=True), f'{wv}.links')
            h = _get(p, 'human', wv, list, required=True)
            if len(links) != 2 or len(h) != 2:
                raise ConfigError(f'{wv}: expected links: [a, b] and human: [i, j]')
            cfg.link_pairs.append((links[0], links[1]))
            cfg.human_pairs.append((_keypoint_index(h[0], f'{wv}.human[0]'), _keypoint_index(h[1], f'{wv}.human[1]')))
        cfg.distance_offset = _get(opt, 'offset', w, float, 0.0)
    tj = _get(opt, 'target_joints', w, list, None)
    cfg.target_joints = _str_list(tj, f'{w}.target_joints') if tj is not None else None
    fj = _get(opt, 'fixed_joints', w, dict, {})
    cfg.fixed_joints = {str(k): _get(fj, k, f'{w}.fixed_joints', float) for k in fj}
    cfg.has_joint_limits = _get(opt, 'has_joint_limits', w, bool, True)
    cfg.ignore_mimic_joint = _get(opt, 'ignore_mimic_joint', w, bool, False)
    cfg.add_dummy_free_joint = _get(opt, 'add_dummy_free_joint', w, bool, False)
    solver = _get(data, 'solver', source, dict, {})
    _check_keys(solver, _SOLVER_KEYS, f'{source}: solver')
    cfg.solver = dict(solver)
    filt = _get(data, 'filter', source, dict, {})
    _check_keys(filt, {'low_pass_alpha'}, f'{source}: filter')
    cfg.low_pass_alpha = _get(filt, 'low_pass_alpha', f'{source}: filter', float, 1.0)
    if not 0.0 < cfg.low_pass_alpha <= 1.0:
        raise ConfigError(f'{source}: filter.low_pass_alpha: must be in (0, 1], got {cfg.low_pass_alpha}')
    inp = _get(data, 'input', source, dict, {})
    _check_keys(inp, {'min_palm_length_m', 'max_palm_length_m', 'max_extent_m'}, f'{source}: input')
    for key in ('min_palm_length_m', 'max_palm_length_m', 'max_extent_m'):
        setattr(cfg, key, _get(inp, key, f'{source}: input', float, getattr(cfg, key)))
    return cfg


# ----------------------------------------------------------------------------- dex-retargeting format

_DEX_KEYS = {'type', 'urdf_path', 'add_dummy_free_joint', 'target_link_human_indices', 'wrist_link_name',
             'target_link_names', 'target_joint_names', 'target_origin_link_names', 'target_task_link_names',
             'finger_tip_link_names', 'scaling_factor', 'normal_delta', 'huber_delta', 'project_dist',
             'escape_dist', 'has_joint_limits', 'ignore_mimic_joint', 'low_pass_alpha'}


def parse_dex_config(data: dict, source: str = '<dict>', urdf_dir: Path | None = None) -> RetargetingConfig:
    """dex-retargeting's ``retargeting:`` mapping -> RetargetingConfig (same defaults as dex-retargeting)."""
    w = f'{source}: retargeting'
    if not isinstance(data, dict):
        raise ConfigError(f'{w}: expected a mapping')
    _check_keys(data, _DEX_KEYS, w)
    kind = _get(data, 'type', w, str, required=True).lower()
    if kind not in ('vector', 'position', 'dexpilot'):
        raise ConfigError(f'{w}.type: {kind!r} is not one of vector, position, dexpilot')
    base = urdf_dir or Path(source).parent
    urdf = _resolve_urdf(_get(data, 'urdf_path', w, str, required=True), base, f'{w}.urdf_path')
    cfg = RetargetingConfig(type=kind, urdf=urdf, source=source, format='dex_retargeting')
    cfg.scaling = _get(data, 'scaling_factor', w, float, 1.0)
    cfg.smoothness = _get(data, 'normal_delta', w, float, 4e-3)
    cfg.huber_delta = _get(data, 'huber_delta', w, float, 0.03 if kind == 'dexpilot' else 0.02)
    hi = _get(data, 'target_link_human_indices', w, list, None)
    if kind == 'vector':
        cfg.origin_links = _str_list(_get(data, 'target_origin_link_names', w, list, required=True),
                                     f'{w}.target_origin_link_names')
        cfg.task_links = _str_list(_get(data, 'target_task_link_names', w, list, required=True),
                                   f'{w}.target_task_link_names')
        if hi is None:
            raise ConfigError(f'{w}.target_link_human_indices: missing (required for vector retargeting)')
        arr = np.asarray(hi)
        if arr.shape != (2, len(cfg.task_links)) or len(cfg.origin_links) != len(cfg.task_links):
            raise ConfigError(f'{w}.target_link_human_indices: shape {arr.shape} does not match '
                              f'{len(cfg.origin_links)} origin and {len(cfg.task_links)} task links')
        cfg.human_indices = arr.astype(int)
    elif kind == 'position':
        cfg.links = _str_list(_get(data, 'target_link_names', w, list, required=True), f'{w}.target_link_names')
        if hi is None:
            raise ConfigError(f'{w}.target_link_human_indices: missing (required for position retargeting)')
        arr = np.asarray(hi).reshape(-1)
        if arr.shape != (len(cfg.links),):
            raise ConfigError(f'{w}.target_link_human_indices: {arr.shape[0]} indices for {len(cfg.links)} links')
        cfg.human_indices = arr.astype(int)
    else:
        cfg.wrist_link = _get(data, 'wrist_link_name', w, str, required=True)
        cfg.fingertip_links = _str_list(_get(data, 'finger_tip_link_names', w, list, required=True),
                                        f'{w}.finger_tip_link_names')
        cfg.project_dist = _get(data, 'project_dist', w, float, 0.03)
        cfg.escape_dist = _get(data, 'escape_dist', w, float, 0.05)
        if hi is not None:
            raise ConfigError(f'{w}.target_link_human_indices: custom indices for dexpilot are not supported')
    tj = _get(data, 'target_joint_names', w, list, None)
    cfg.target_joints = _str_list(tj, f'{w}.target_joint_names') if tj is not None else None
    cfg.has_joint_limits = _get(data, 'has_joint_limits', w, bool, True)
    cfg.ignore_mimic_joint = _get(data, 'ignore_mimic_joint', w, bool, False)
    cfg.add_dummy_free_joint = _get(data, 'add_dummy_free_joint', w, bool, False)
    alpha = _get(data, 'low_pass_alpha', w, float, 0.1)
    cfg.low_pass_alpha = alpha if 0.0 < alpha <= 1.0 else 1.0    # dex-retargeting: outside [0, 1] = no filter
    return cfg


def load_config(path: str | Path, urdf_dir: str | Path | None = None) -> RetargetingConfig:
    """Load a retargeting config file in either format (detected by its top-level keys)."""
    path = Path(path).resolve()
    data = _read_yaml(path)
    if 'retargeting' in data:
        return parse_dex_config(data['retargeting'], str(path), Path(urdf_dir) if urdf_dir else None)
    return parse_config(data, str(path), path.parent)


@dataclass
class HandTarget:
    """Which hand a retargeting setup drives and with which config (see :func:`resolve_hand`)."""
    spec: object                 # anyteleop_core.robots.HandSpec
    base_link: str | None        # the arm's base link (None for a hand on its own)
    config_path: Path


def resolve_hand(robot: str = '', hand: str = '', config: str = '') -> HandTarget:
    """The hand and retargeting config of a robot config (``robot``) or a registry hand (``hand``).

    Exactly one of ``robot`` and ``hand``. ``config`` overrides the default, which is the
    robot config's ``retargeting.config`` entry, else the hand's registry ``retargeting:``.
    """
    from anyteleop_core.robots import load_registry, load_robot_config
    if bool(robot) == bool(hand):
        raise ValueError("set exactly one of 'robot' (config/robots/<name>.yaml) "
                         "and 'hand' (a hand of robots/registry.yaml)")
    if robot:
        from anyteleop_core.robots import HandSpec
        rcfg = load_robot_config(robot)
        section = rcfg.section('retargeting')
        if not config and section.get('config'):
            config = str((rcfg.path.parent / section['config']).resolve())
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
