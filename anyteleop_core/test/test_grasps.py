"""The lateral power grasp geometry shared by the sim's scripted solvers and the synthetic operator."""
import numpy as np

from anyteleop_core.grasps import APPROACH_ABOVE, APPROACH_STANDOFF, LATERAL, LATERAL_MIRRORED, grasp_offset, \
    lateral_pick


def test_grasp_frames_are_rotations():
    for R in (LATERAL, LATERAL_MIRRORED):
        assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)


def test_lateral_pick_holds_the_cylinder_at_the_grasp_offset():
    c = np.array([0.5, 0.02, 0.06])
    ways = {w.name: w for w in lateral_pick(c, 0.03, LATERAL, np.array([0.0, 1.0, 0.0]), lift=0.1)}
    assert list(ways) == ['above', 'pregrasp', 'reach', 'thumb_in', 'close', 'settle', 'lift']
    reach = ways['reach']
    assert np.allclose(reach.position + LATERAL @ grasp_offset(0.03), c)          # the cylinder in the palm
    assert np.allclose(ways['pregrasp'].position, reach.position - [0.0, APPROACH_STANDOFF, 0.0])
    assert np.allclose(ways['above'].position, ways['pregrasp'].position + [0.0, 0.0, APPROACH_ABOVE])
    assert np.allclose(ways['lift'].position, reach.position + [0.0, 0.0, 0.1])
    assert [ways[n].posture for n in ('above', 'reach', 'thumb_in', 'close', 'settle')] == \
        ['open', 'open', 'thumb_in', 'power', None]
    assert 'lift' not in {w.name for w in lateral_pick(c, 0.03, LATERAL, np.array([0.0, 1.0, 0.0]), lift=0.0)}
