"""Config loading (this project's format and dex-retargeting's) and its errors."""
import numpy as np
import pytest

from anyteleop_core.robots import project_root
from anyteleop_core.config import ConfigError as CoreConfigError
from anyteleop_core.robots import RobotConfigError
from anyteleop_retargeting.config import ConfigError, load_config, resolve_hand
from anyteleop_retargeting.retargeter import Retargeter

CONFIGS = project_root() / 'config' / 'retargeting'


@pytest.mark.parametrize('path', sorted(CONFIGS.glob('*.yaml')), ids=lambda p: p.stem)
def test_every_shipped_config_builds(path):
    rt = Retargeter.from_file(path)
    assert rt.config.format == 'anyteleop' and rt.joint_names


def test_own_format_fields():
    cfg = load_config(CONFIGS / 'allegro_right.yaml')
    assert cfg.type == 'vector' and cfg.scaling == 1.6 and cfg.smoothness == 4e-3 and cfg.huber_delta == 0.02
    assert cfg.task_links[0] == 'link_15.0_tip' and cfg.human_indices.tolist() == [[0] * 4, [4, 8, 12, 16]]
    assert cfg.low_pass_alpha == 0.2 and 'wrist' in cfg.extra_links


def write(tmp_path, text, name='c.yaml'):
    p = tmp_path / name
    p.write_text(text)
    return p


DEX_DEXPILOT = '''retargeting:
  type: DexPilot
  urdf_path: allegro_hand_description/urdf/allegro_right_hand.urdf
  wrist_link_name: "palm_link"
  finger_tip_link_names: [ "link_15.0_tip", "link_3.0_tip", "link_7.0_tip", "link_11.0_tip" ]
  scaling_factor: 1.6
  low_pass_alpha: 0.2
'''


def test_dex_format_with_urdf_dir(tmp_path):
    from anyteleop_core.robots import example_robot_data_dir
    p = write(tmp_path, DEX_DEXPILOT, 'allegro_hand_right_dexpilot.yml')
    cfg = load_config(p, urdf_dir=example_robot_data_dir())
    assert cfg.format == 'dex_retargeting' and cfg.type == 'dexpilot' and cfg.huber_delta == 0.03
    assert cfg.fingertip_links[0] == 'link_15.0_tip' and cfg.low_pass_alpha == 0.2
    rt = Retargeter(cfg)
    out = rt.retarget(np.load(project_root().parent / 'shared' / 'data' / 'human_joint_right.npz')['keypoints'][0]) \
        if (project_root().parent / 'shared' / 'data' / 'human_joint_right.npz').exists() else None
    assert out is None or np.all(np.isfinite(out.q))


def test_dex_format_position_and_no_filter(tmp_path):
    p = write(tmp_path, '''retargeting:
  type: position
  urdf_path: erd://allegro_hand_description/urdf/allegro_right_hand.urdf
  target_joint_names: null
  target_link_names: [ "link_15.0_tip", "link_3.0_tip" ]
  target_link_human_indices: [ 4, 8 ]
  add_dummy_free_joint: True
  low_pass_alpha: -1
''')
    cfg = load_config(p)
    assert cfg.add_dummy_free_joint and cfg.low_pass_alpha == 1.0 and cfg.human_indices.tolist() == [4, 8]
    rt = Retargeter(cfg)
    assert rt.hand.dof == 22 and rt.joint_names[0] == 'dummy_x_translation_joint'


@pytest.mark.parametrize('text,fragment', [
    ('hand: {urdf: erd://nope.urdf}\noptimizer: {type: vector, vectors: []}\n', 'nope.urdf'),
    ('hand: {urdf: project://robots/hands/dclaw.urdf}\noptimizer: {type: spline}\n', 'optimizer.type'),
    ('hand: {urdf: project://robots/hands/dclaw.urdf}\noptimizer: {type: vector}\n',
     "optimizer: missing key 'vectors'"),
    ('hand: {urdf: project://robots/hands/dclaw.urdf}\noptimizer: {type: vector, scaling: big, vectors: '
     '[{origin: base_link, task: f0_tip, human: [0, 4]}]}\n', 'optimizer.scaling'),
    ('hand: {urdf: project://robots/hands/dclaw.urdf}\noptimizer: {type: vector, vectors: '
     '[{origin: base_link, task: f0_tip, human: [0, 44]}]}\n', 'human[1]'),
    ('hand: {urdf: project://robots/hands/dclaw.urdf, colour: red}\noptimizer: {type: vector}\n', 'colour'),
    ('hand: {urdf: project://robots/hands/dclaw.urdf}\noptimizer: {type: vector, vectors: '
     '[{origin: base_link, task: f0_tip, human: [0, 4]}]}\nfilter: {low_pass_alpha: 2}\n', 'low_pass_alpha'),
    ('retargeting: {type: vector, urdf_path: erd://allegro_hand_description/urdf/allegro_right_hand.urdf, '
     'target_origin_link_names: [palm_link], target_task_link_names: [link_3.0_tip], '
     'target_link_human_indices: [[0, 0], [4, 8]]}\n', 'target_link_human_indices'),
    ('retargeting: {type: vector, urdf_path: erd://allegro_hand_description/urdf/allegro_right_hand.urdf, '
     'target_origin_link_names: [palm_link], target_task_link_names: [link_3.0_tip], '
     'target_link_human_indices: [[0], [4]], flavour: 1}\n', "retargeting: unknown key(s) ['flavour']"),
    ('hand: [1, 2\n', 'malformed YAML'),
])
def test_bad_configs_name_file_and_key(tmp_path, text, fragment):
    p = write(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert fragment in str(e.value) and str(p) in str(e.value)


DCLAW = 'hand: {urdf: project://robots/hands/dclaw.urdf}\n'
VECTOR = 'optimizer: {type: vector, vectors: [{origin: base_link, task: f0_tip, human: [0, 4]}]}\n'
DEX = ('retargeting: {type: position, urdf_path: erd://allegro_hand_description/urdf/allegro_right_hand.urdf, '
       'target_link_names: [link_3.0_tip], target_link_human_indices: [8]')


@pytest.mark.parametrize('text, key, message', [
    # unknown keys (a typo, or a key of another optimizer type)
    (DCLAW + VECTOR + 'solver: {max_iteration: 5}\n', 'solver', "unknown key(s) ['max_iteration']"),
    (DCLAW + 'optimizer: {type: vector, offset: [0, 0, 0], vectors: [{origin: base_link, task: f0_tip, '
     'human: [0, 4]}]}\n', 'optimizer', "unknown key(s) ['offset']"),
    (DCLAW + 'optimizer: {type: vector, vectors: [{origin: base_link, task: f0_tip, human: [0, 4], wieght: 2}]}\n',
     'optimizer.vectors[0]', "unknown key(s) ['wieght']"),
    (DCLAW + VECTOR + 'filters: {low_pass_alpha: 0.5}\n', '', "unknown key(s) ['filters']"),
    (DEX + ', scaling: 1.2}\n', 'retargeting', "unknown key(s) ['scaling']"),
    # wrong types
    (DCLAW + VECTOR + 'solver: {max_iterations: many}\n', 'solver.max_iterations', 'expected an integer'),
    (DCLAW + VECTOR + 'solver: {curvature: exact}\n', 'solver.curvature', 'expected one of newton'),
    (DCLAW + VECTOR + 'solver: {gradient_tolerance: -1.0e-5}\n', 'solver.gradient_tolerance', '>= 0'),
    ('hand: {urdf: project://robots/hands/dclaw.urdf, wrist_to_root_rpy: [0, 0]}\n' + VECTOR,
     'hand.wrist_to_root_rpy', 'expected 3 numbers'),
    (DCLAW + 'optimizer: {type: vector, has_joint_limits: "no", vectors: [{origin: base_link, task: f0_tip, '
     'human: [0, 4]}]}\n', 'optimizer.has_joint_limits', 'expected true or false'),
    (DEX + ', has_joint_limits: 1}\n', 'retargeting.has_joint_limits', 'expected true or false'),
    (DEX + ', target_link_names: link_3.0_tip}\n', 'retargeting.target_link_names', 'expected a list of strings'),
    (DCLAW + 'optimizer: {type: vector, scaling: .nan, vectors: [{origin: base_link, task: f0_tip, '
     'human: [0, 4]}]}\n', 'optimizer.scaling', 'expected a finite number'),
    # missing required keys
    (VECTOR, '', "missing key 'hand'"),
    ('hand: {side: left}\n' + VECTOR, 'hand', "missing key 'urdf'"),
    (DCLAW + 'optimizer: {type: vector, vectors: [{origin: base_link, human: [0, 4]}]}\n', 'optimizer.vectors[0]',
     "missing key 'task'"),
    ('retargeting: {type: position, urdf_path: erd://allegro_hand_description/urdf/allegro_right_hand.urdf}\n',
     'retargeting', "missing key 'target_link_names'"),
])
def test_config_errors_start_with_file_and_key(tmp_path, text, key, message):
    """Each error kind (unknown key, wrong type, missing key) reads ``<file>: <key>: <message>``."""
    p = write(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert isinstance(e.value, CoreConfigError)
    assert str(e.value).startswith(f'{p}: {key}: ' if key else f'{p}: ') and message in str(e.value), str(e.value)


def test_robot_config_retargeting_section_is_checked(tmp_path):
    p = tmp_path / 'r.yaml'
    p.write_text('robot: {arm: panda}\nretargeting: {confg: ../retargeting/panda_hand.yaml}\n')
    with pytest.raises(RobotConfigError, match=rf"^{p}: retargeting: unknown key\(s\) \['confg'\]"):
        resolve_hand(robot=str(p))
    p.write_text('robot: {arm: panda}\nretargeting: {config: [a]}\n')
    with pytest.raises(RobotConfigError, match=rf'^{p}: retargeting.config: expected a string'):
        resolve_hand(robot=str(p))


def test_missing_file():
    with pytest.raises(ConfigError, match='does not exist'):
        load_config('/nonexistent/retargeting.yaml')


def test_link_missing_in_urdf_names_both(tmp_path):
    p = write(tmp_path, 'hand: {urdf: project://robots/hands/dclaw.urdf}\noptimizer: {type: dexpilot, '
                        'wrist_link: base_link, fingertip_links: [f0_tip, f9_tip]}\n')
    with pytest.raises(ConfigError) as e:
        Retargeter(load_config(p))
    assert 'f9_tip' in str(e.value) and 'dclaw.urdf' in str(e.value)


def test_solver_gradient_tolerance_is_read(tmp_path):
    cfg = load_config(write(tmp_path, DCLAW + VECTOR + 'solver: {gradient_tolerance: 0.0}\n'))
    assert cfg.solver['gradient_tolerance'] == 0.0
    assert Retargeter(cfg).optimizer.solver.options.gradient_tolerance == 0.0
    assert load_config(write(tmp_path, DCLAW + VECTOR)).solver['gradient_tolerance'] == 1e-5
