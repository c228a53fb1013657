"""Operator wrist -> robot wrist target mapping."""
import numpy as np
import pytest

from anyteleop_bringup.transforms import make_transform, rotation_angle_deg, so3_exp
from anyteleop_retargeting.wrist_mapping import WristMapper, WristMappingConfig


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


@pytest.mark.parametrize('kw', [dict(mode='teleport'), dict(scale=0.0), dict(workspace_min=(1, 1, 1)),
                                dict(offset=(0, np.nan, 0))])
def test_bad_mapping_config(kw):
    with pytest.raises(ValueError):
        WristMappingConfig(**kw)
