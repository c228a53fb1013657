"""Jacobians, kinematic second-order terms and mimic joints of the hand models."""
import numpy as np
import pinocchio as pin
import pytest

from anyteleop_core.robots import project_root
from anyteleop_retargeting.config import ConfigError, load_config
from anyteleop_retargeting.kinematics import HandModel, JointMap, KinematicsError, LinkKinematics
from anyteleop_retargeting.retargeter import Retargeter

HANDS = project_root() / 'robots' / 'hands'
URDFS = ['inspire_right', 'inspire_left', 'leap_right', 'leap_left', 'dclaw', 'parallel_gripper']


def tip_links(hand):
    return [n for n in hand.link_names if n.endswith('_tip') or n.endswith('_pad')]


@pytest.mark.parametrize('name', URDFS)
def test_jacobian_and_second_order_match_finite_differences(name):
    hand = HandModel(HANDS / f'{name}.urdf')
    jm = JointMap(hand)
    kin = LinkKinematics(hand, jm, tip_links(hand))
    rng = np.random.default_rng(0)
    x = jm.x_lower + rng.uniform(0.2, 0.8, jm.nx) * (jm.x_upper - jm.x_lower)
    _, P, J, so = kin.evaluate(x)
    h = 1e-6
    Jn = np.stack([(kin.positions(x + h * e) - kin.positions(x - h * e)) / (2 * h) for e in np.eye(jm.nx)], -1)
    assert np.allclose(J, Jn, atol=1e-6)
    lam = rng.normal(size=P.shape)

    def grad(xx):
        return np.einsum('kd,kdn->n', lam, kin.evaluate(xx)[2])
    Hn = np.stack([(grad(x + h * e) - grad(x - h * e)) / (2 * h) for e in np.eye(jm.nx)])
    assert np.allclose(so(lam), Hn, atol=1e-5)


@pytest.mark.parametrize('path', sorted((project_root() / 'config' / 'retargeting').glob('*.yaml')),
                         ids=lambda p: p.stem)
def test_link_jacobians_equal_pinocchio_frame_jacobians(path):
    """The Jacobians built from the joints' world Jacobian equal pinocchio's per-frame ones on every config."""
    rt = Retargeter.from_file(path)
    kin = rt.optimizer.kin
    rng = np.random.default_rng(1)
    jm = rt.joint_map
    x = jm.x_lower + rng.uniform(0.1, 0.9, jm.nx) * (np.minimum(jm.x_upper, 3.0) - np.maximum(jm.x_lower, -3.0))
    x = np.clip(x, jm.x_lower, jm.x_upper)
    q, P, J, _ = kin.evaluate(x)
    m, d = kin._model, kin._data
    pin.computeJointJacobians(m, d, q)
    pin.updateFramePlacements(m, d)
    ref = np.array([pin.getFrameJacobian(m, d, f, pin.LOCAL_WORLD_ALIGNED)[:3] for f in kin.frame_ids]) @ jm.A
    assert np.allclose(J, ref, atol=1e-12)
    assert np.allclose(P, np.array([d.oMf[f].translation for f in kin.frame_ids]), atol=1e-12)


def test_kinematics_cache_returns_the_values_of_the_requested_point():
    hand = HandModel(HANDS / 'leap_right.urdf')
    jm = JointMap(hand)
    kin = LinkKinematics(hand, jm, tip_links(hand))
    fresh = LinkKinematics(hand, jm, tip_links(hand))
    x1 = 0.5 * (jm.x_lower + jm.x_upper)
    x2 = x1 + 0.1
    first = kin.evaluate(x1)
    assert kin.evaluate(x1.copy()) is first                      # same point: the kept result
    second = kin.evaluate(x2)
    assert np.allclose(second[1], fresh.evaluate(x2)[1]) and not np.allclose(second[1], first[1])
    x1[0] += 0.05                                                # the caller changes its array afterwards
    again = kin.evaluate(0.5 * (jm.x_lower + jm.x_upper))
    assert np.allclose(again[1], first[1]) and np.allclose(again[2], first[2])
    moved = kin.evaluate(x1)
    assert np.allclose(moved[1], fresh.evaluate(x1)[1])


@pytest.mark.parametrize('name', ['inspire_right', 'parallel_gripper'])
def test_mimic_joints_follow_their_source_and_stay_in_limits(name):
    hand = HandModel(HANDS / f'{name}.urdf')
    assert hand.mimics
    jm = JointMap(hand)
    assert all(m.joint not in jm.target_joints for m in hand.mimics)
    for x in (jm.x_lower, jm.x_upper, 0.5 * (jm.x_lower + jm.x_upper)):
        q = jm.q_of(x)
        assert np.all(q >= hand.lower - 1e-12) and np.all(q <= hand.upper + 1e-12)
        for m in hand.mimics:
            src = q[hand.joint_index(m.source)]
            assert q[hand.joint_index(m.joint)] == pytest.approx(m.multiplier * src + m.offset)


def test_mimic_joint_as_target_is_an_error():
    hand = HandModel(HANDS / 'inspire_right.urdf')
    with pytest.raises(KinematicsError, match='mimic joint'):
        JointMap(hand, target_joints=['index_intermediate_joint'])


def test_unknown_link_error_names_link_and_urdf(tmp_path):
    src = (project_root() / 'config' / 'retargeting' / 'inspire_right.yaml').read_text()
    path = tmp_path / 'bad.yaml'
    path.write_text(src.replace('task: index_tip', 'task: index_fingertip_nonexistent'))
    with pytest.raises(ConfigError) as e:
        Retargeter(load_config(path))
    assert 'index_fingertip_nonexistent' in str(e.value) and 'inspire_right.urdf' in str(e.value)


def test_dummy_free_joint_adds_six_joints():
    hand = HandModel(HANDS / 'dclaw.urdf', add_dummy_free_joint=True)
    assert hand.joint_names[:6] == ['dummy_x_translation_joint', 'dummy_y_translation_joint',
                                    'dummy_z_translation_joint', 'dummy_x_rotation_joint',
                                    'dummy_y_rotation_joint', 'dummy_z_rotation_joint']
    assert hand.dof == 15
