"""The rendered hand is a hand to MediaPipe: detected through the project's detector, the right side, accurately.

Real MediaPipe 0.10.21 on real renders (a few seconds of motion per case).
"""
import numpy as np
import pytest

from anyteleop_detection.synthetic import SyntheticOperator
from anyteleop_detection.synthetic.evaluate import evaluate, summarize


@pytest.mark.parametrize('hand,background,rig', [('left', 'office', 'front_far'), ('right', 'plain', 'front_near')])
def test_detector_finds_the_rendered_hand(hand, background, rig):
    op = SyntheticOperator('teleop_demo', hand, rig=rig, background=background)
    try:
        # spread fingers, reach and the power grasp: 8 s at 5 fps
        res = evaluate(op, fps=5, end=8.0)
    finally:
        op.close()
    s = summarize(res)
    assert s['detection_rate'] >= 0.9
    assert all(r.handedness == hand for r in res if r.detected)      # anatomical side, unmirrored camera
    assert s['keypoint_2d_px']['median'] < 10
    assert s['wrist_position_mm']['rgbd']['median'] < 40
    assert s['wrist_rotation_deg']['rgbd']['median'] < 30
    # the motion stays in the distance band the rig promises
    lo, hi = s['distance_m']['min'], s['distance_m']['max']
    assert (0.29 <= lo and hi <= 0.55) if rig == 'front_near' else (0.6 <= lo and hi <= 0.85)


def test_the_wrong_side_is_not_reported():
    """A detector configured for the right hand does not report the rendered left hand."""
    from anyteleop_detection.detector import DetectorConfig, HandDetector
    from anyteleop_detection.synthetic.evaluate import detector_intrinsics
    op = SyntheticOperator('calibration', 'left', rig='front')
    det = HandDetector(DetectorConfig(hands='right'))
    try:
        reported = []
        for t in np.arange(0.0, 2.0, 0.25):
            v = op.frame(float(t)).views['cam0']
            r = det.process(v.rgb, float(t), detector_intrinsics(v.camera))[0]
            reported.append(r.detected)
    finally:
        det.close()
        op.close()
    assert not any(reported)
