"""Operator wrist -> robot wrist target mapping."""
import numpy as np
import pytest

from anyteleop_core.transforms import make_transform, rotation_angle_deg, so3_exp
from anyteleop_retargeting.wrist_mapping import (PARAMETERS, WristMapper, WristMappingConfig, config_kwargs,
                                                  parameter_defaults)


def pose(p, w=(0, 0, 0)):
    return make_transform(so3_exp(np.array(w, dtype=float)), np.array(p, dtype=float))


def test_default_rotation_maps_camera_axes_to_base_axes():
    m = WristMapper(WristMappingConfig(mode='absolute', offset=(0, 0, 0), workspace_min=(-9, -9, -9),
                                       workspace_max=(9, 9, 9)))
    assert np.allclose(m.R_bo @ [0, 0, -1], [1, 0, 0])     # towards the camera -> robot forward
    assert np.allclose(m.R_bo @ [1, 0, 0], [0, 1, 0])
    assert np.allclose(m.R_bo @ [0, -1, 0], [0, 0, 1])     # up in the image -> robot up
    T = m.map(pose([0.1, -0.2, 0.5]))
    assert np.allclose(T[:3, 3], [-0.5, 0.1, 0.2])


def test_absolute_scale_offset_and_clamping():
    cfg = WristMappingConfig(mode='absolute', scale=2.0, offset=(0.4, 0, 0.3), workspace_min=(0.2, -0.3, 0.1),
                             workspace_max=(0.7, 0.3, 0.6))
    m = WristMapper(cfg)
    assert np.allclose(m.map(pose([0.05, 0, 0]))[:3, 3], [0.4, 0.1, 0.3])
    far = m.map(pose([10.0, -10.0, -10.0]))[:3, 3]
    assert np.all(far >= cfg.workspace_min) and np.all(far <= cfg.workspace_max)


def test_relative_mode_starts_at_home_and_does_not_jump_on_reanchor():
    cfg = WristMappingConfig(mode='relative')
    m = WristMapper(cfg)
    first = m.map(pose([0.0, 0.0, 0.5], [0.1, 0.2, 0.3]))
    assert np.allclose(first, m.home)
    moved = m.map(pose([0.05, 0.0, 0.5], [0.1, 0.2, 0.3]))
    assert np.allclose(moved[:3, 3] - first[:3, 3], m.R_bo @ [0.05, 0, 0])
    # tracking lost, the operator's hand reappears elsewhere: re-anchored, no jump
    again = m.map(pose([-0.3, 0.2, 0.9], [1.0, -0.5, 0.0]), reanchor=True)
    assert np.allclose(again, moved)
    turned = m.map(pose([-0.3, 0.2, 0.9], [1.0, -0.5, 0.3]))
    assert rotation_angle_deg(turned[:3, :3], moved[:3, :3]) > 1.0


def test_short_gap_with_a_small_catch_up_keeps_the_anchor():
    """A detector starved for 0.8 s while the hand moved 4 cm: the target follows the hand (no drift)."""
    m = WristMapper(WristMappingConfig(mode='relative'))
    start = m.map(pose([0.0, 0.0, 0.5]), stamp=10.0)
    m.map(pose([0.02, 0.0, 0.5]), stamp=10.1)
    resumed = m.map(pose([0.06, 0.0, 0.5]), reanchor=True, stamp=10.9)
    assert np.allclose(resumed[:3, 3] - start[:3, 3], m.R_bo @ [0.06, 0, 0])
    assert m.anchors == 1 and m.anchors_kept == 1


@pytest.mark.parametrize('later, moved', [(3.5, 0.04),    # a long gap: re-anchored whatever the motion
                                          (10.9, 0.30)])  # a short gap but a 30 cm catch-up: re-anchored
def test_long_gap_or_big_catch_up_re_anchors_without_a_jump(later, moved):
    m = WristMapper(WristMappingConfig(mode='relative'))
    m.map(pose([0.0, 0.0, 0.5]), stamp=10.0)
    before = m.map(pose([0.02, 0.0, 0.5]), stamp=10.1)
    resumed = m.map(pose([0.02 + moved, 0.0, 0.5]), reanchor=True, stamp=later)
    assert np.allclose(resumed, before)
    assert m.anchors == 2 and m.anchors_kept == 0


def test_big_rotation_after_a_short_gap_re_anchors():
    m = WristMapper(WristMappingConfig(mode='relative'))
    m.map(pose([0.0, 0.0, 0.5]), stamp=10.0)
    before = m.map(pose([0.0, 0.0, 0.5]), stamp=10.1)
    resumed = m.map(pose([0.0, 0.0, 0.5], [0.0, 0.0, 1.0]), reanchor=True, stamp=10.6)   # 57 deg turn
    assert np.allclose(resumed, before) and m.anchors == 2


def test_without_stamps_every_resumption_re_anchors():
    m = WristMapper(WristMappingConfig(mode='relative'))
    m.map(pose([0.0, 0.0, 0.5]))
    before = m.map(pose([0.02, 0.0, 0.5]))
    assert np.allclose(m.map(pose([0.03, 0.0, 0.5]), reanchor=True), before) and m.anchors == 2


def test_without_a_box_nothing_is_clamped():
    m = WristMapper(WristMappingConfig(mode='absolute', offset=(0, 0, 0)))
    assert np.allclose(m.map(pose([10.0, -10.0, -10.0]))[:3, 3], m.R_bo @ [10.0, -10.0, -10.0])


@pytest.mark.parametrize('kw', [dict(mode='teleport'), dict(scale=0.0),
                                dict(workspace_min=(1, 1, 1), workspace_max=(0.5, 2, 2)),
                                dict(workspace_min=(0, 0, 0)),
                                dict(workspace_min=(0, 0, 0), workspace_max=(1, 1, 1, 1)),
                                dict(offset=(0, np.nan, 0)), dict(reanchor_after_s=-1.0),
                                dict(reanchor_max_jump_m=np.inf)])
def test_bad_mapping_config(kw):
    with pytest.raises(ValueError):
        WristMappingConfig(**kw)


def test_node_parameters_file_and_config_defaults_agree():
    """config/nodes/retargeting_node.yaml, the node's parameter defaults and WristMappingConfig say the same."""
    import os

    import yaml
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    params = yaml.safe_load(open(os.path.join(root, 'config/nodes/retargeting_node.yaml')))['/**']['ros__parameters']
    assert set(PARAMETERS) <= set(params)
    defaults = WristMappingConfig()
    for values in (parameter_defaults(), {k: params[k] for k in PARAMETERS}):
        cfg = WristMappingConfig(**config_kwargs(values))
        for f in PARAMETERS.values():
            assert np.allclose(getattr(cfg, f), getattr(defaults, f)) if f != 'mode' else cfg.mode == defaults.mode


@pytest.mark.parametrize('mode', ['absolute', 'relative'])
def test_inverse_round_trip_within_1_mm_and_0_1_deg(mode):
    """operator hand -> robot target -> operator hand, and robot target -> operator hand -> robot target."""
    rng = np.random.default_rng(3)
    m = WristMapper(WristMappingConfig(mode=mode, scale=1.3, wrist_to_root=so3_exp(np.array([0.2, -0.1, 0.3]))))
    m.map(pose([0.02, -0.05, 0.5], [0.3, 0.1, -0.2]))                  # anchors (relative)
    m.anchor(pose([0.0, 0.0, 0.45]), pose([0.45, 0.1, 0.25], [0.0, 1.5, 0.0]))   # anchored at a measured pose
    for _ in range(20):
        T_op = pose(rng.uniform(-0.2, 0.2, 3) + [0, 0, 0.5], rng.uniform(-1.0, 1.0, 3))
        back = m.inverse(m.map(T_op))
        assert np.linalg.norm(back[:3, 3] - T_op[:3, 3]) < 1e-3
        assert rotation_angle_deg(back[:3, :3], T_op[:3, :3]) < 0.1
        T_robot = pose(rng.uniform(-0.2, 0.2, 3) + [0.4, 0, 0.3], rng.uniform(-1.0, 1.0, 3))
        again = m.map(m.inverse(T_robot))
        assert np.linalg.norm(again[:3, 3] - T_robot[:3, 3]) < 1e-3
        assert rotation_angle_deg(again[:3, :3], T_robot[:3, :3]) < 0.1


def test_relative_inverse_needs_an_anchor():
    with pytest.raises(ValueError, match='anchor'):
        WristMapper(WristMappingConfig()).inverse(pose([0.4, 0.0, 0.4]))
