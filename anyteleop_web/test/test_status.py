"""Status boards: diagnostics per module, operators, previews, robots (fake clocks, no ROS)."""
import json

import pytest

from anyteleop_web import status as st


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_module_board_values_staleness_and_history():
    c = Clock()
    b = st.ModuleBoard(stale_s=3.0, clock=c)
    for k in range(5):
        b.update('/operator0/cam0_detector', 'detection', 0, 'ok',
                 {'rate_hz': '29.5', 'input_age_ms_median': str(10 + k), 'rejected_total': '2',
                  'rejected.no_hand': '2', 'url': 'x', 'proc_ms_p99': 'nan'})
        c.t += 1.0
    b.update('/robot0/motion_node', 'motion', 1, 'slow', {'rate_hz': '118', 'proc_ms_median': '1.5'})
    rows = {r['name']: r for r in b.snapshot()}
    det = rows['/operator0/cam0_detector']
    assert det['values']['rate_hz'] == 29.5 and det['latency_key'] == 'input_age_ms_median'
    assert det['rejected'] == {'no_hand': 2.0} and det['extra'] == {'url': 'x'}
    assert [v for _, v in det['history']] == [10, 11, 12, 13, 14]
    assert det['history'][-1][0] == pytest.approx(-1.0)              # seconds before now
    assert rows['/robot0/motion_node']['level'] == 'warn' and rows['/robot0/motion_node']['latency_key'] == \
        'proc_ms_median'
    json.dumps(b.snapshot(), allow_nan=False)                       # NaN never reaches the page
    c.t += 2.5
    rows = {r['name']: r for r in b.snapshot()}
    assert rows['/operator0/cam0_detector']['stale'] and rows['/operator0/cam0_detector']['level'] == 'stale'
    assert not rows['/robot0/motion_node']['stale']


def test_operator_of():
    assert st.operator_of('/operator0/cam0_detector', {'operator0'}) == 'operator0'
    assert st.operator_of('/operator1/x', {'operator0'}) is None
    assert st.operator_of('/web_viewer', {'web_viewer'}) is None


def test_operator_board_states_and_bad_numbers():
    c = Clock()
    b = st.OperatorBoard(stale_s=0.5, clock=c)
    b.ensure('operator1')
    b.add_camera('operator0', 'cam1')
    b.add_camera('operator0', 'cam0')
    b.update_hand('operator0', 1, 'right', 'cam0', float('nan'), 1, 1.7, float('inf'))
    ops = {o['operator']: o for o in b.snapshot()}
    o = ops['operator0']
    assert o['tracking'] == 'tracking' and o['calibration'] == 'in_progress'
    assert o['calibration_progress'] == 1.0 and o['confidence'] == 0.0 and o['calibration_residual_deg'] == 0.0
    assert o['cameras'] == ['cam0', 'cam1'] and ops['operator1']['tracking'] == 'no_data'
    b.update_hand('operator0', 2, 'left', 'cam1', 0.5, 2, 1.0, 0.4)
    assert b.snapshot()[0]['tracking'] == 'reacquired' and b.snapshot()[0]['calibration'] == 'done'
    b.update_hand('operator0', 0, 'left', 'cam1', 0.5, 3, 1.0, 0.4)
    assert b.snapshot()[0]['tracking'] == 'lost' and b.snapshot()[0]['calibration'] == 'loaded'
    c.t += 1.0
    assert b.snapshot()[0]['tracking'] == 'stale'
    json.dumps(b.snapshot(), allow_nan=False)


def test_preview_store():
    c = Clock()
    p = st.PreviewStore(clock=c)
    got = []
    p.add_listener(got.append)
    with pytest.raises(ValueError):
        p.put('operator0/cam0', b'\x89PNG....')
    assert p.put('operator0/cam0', b'\xff\xd8abc') == 1
    assert p.put('operator0/cam0', b'\xff\xd8abcd') == 2
    assert p.get('operator0/cam0') == (2, b'\xff\xd8abcd') and p.get('operator0/cam9') is None
    assert got == ['operator0/cam0'] * 2 and p.keys() == ['operator0/cam0']
    assert p.snapshot()['operator0/cam0']['bytes'] == 6


def test_robot_board_transitions():
    c = Clock()
    b = st.RobotBoard(stale_s=2.0, clock=c)
    b.add('robot0', 'ur5_allegro')
    assert b.transitions() == []                                # stale from the start: no change yet
    assert b.snapshot()[0]['stale']
    b.joint_state('robot0')
    assert b.transitions() == [('robot0', False, True)]
    c.t += 2.5
    assert b.transitions() == [('robot0', True, True)]          # it went away
    b.reject('robot0', 'unknown_joint', ['bogus'])
    snap = b.snapshot()[0]
    assert snap['stale'] and snap['unknown_joints'] == ['bogus'] and snap['rejected'] == {'unknown_joint': 1}
