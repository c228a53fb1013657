"""The fusion on the synthetic operator of anyteleop_detection: rendered camera images of a hand at
known extrinsics, the real MediaPipe detector, its real HandDetection messages.

Skipped (with the reason) where the synthetic operator is not installed. Slow: renders and detects
about 60 frames per camera.
"""
import pytest

from anyteleop_core.transforms import rotation_angle_deg
from anyteleop_fusion.fusion import Fuser
from anyteleop_fusion.observation import CALIBRATION_DONE, observation_from_msg
from anyteleop_fusion.validation import InputGate

synthetic = pytest.importorskip('anyteleop_detection.synthetic', reason='synthetic operator not available')
if not hasattr(synthetic, 'SyntheticOperator'):
    pytest.skip('anyteleop_detection.synthetic has no SyntheticOperator', allow_module_level=True)

pytestmark = pytest.mark.slow
T0_NS = 1_000_000_000_000


def detections(op, depth: bool, seconds: float):
    """Yield (truth frame, {camera: HandDetection}) at 30 Hz, each camera with its own detector."""
    from std_msgs.msg import Header

    from anyteleop_detection.camera_model import CameraIntrinsics
    from anyteleop_detection.detector import DetectorConfig, HandDetector
    from anyteleop_detection.messages import to_msg
    dets = {c: HandDetector(DetectorConfig(model='full', hands='right')) for c in op.cameras}
    intr = {c: CameraIntrinsics(width=cam.intrinsics.width, height=cam.intrinsics.height, fx=cam.intrinsics.fx,
                                fy=cam.intrinsics.fy, cx=cam.intrinsics.cx, cy=cam.intrinsics.cy)
            for c, cam in op.cameras.items()}
    try:
        for fr in op.frames(fps=30, end=seconds):
            msgs = {}
            for k, (c, v) in enumerate(fr.views.items()):
                stamp = T0_NS + int(round(fr.truth.t * 1e9)) + k * 1000
                r = dets[c].process(v.rgb, stamp * 1e-9, intr[c], v.depth.astype(float) if depth else None)[0]
                h = Header(frame_id=f'operator0/{c}_optical_frame')
                h.stamp.sec, h.stamp.nanosec = divmod(stamp, 1_000_000_000)
                msgs[c] = to_msg(r, h, c)
            yield fr, msgs
    finally:
        for d in dets.values():
            d.close()


def true_rotation(op, c):
    Tw = {k: cam.T_world_camera for k, cam in op.cameras.items()}
    ref = next(iter(op.cameras))
    return Tw[ref][:3, :3].T @ Tw[c][:3, :3]


def test_rgbd_stereo_rig_calibrates_within_2_deg_with_the_real_detector():
    with synthetic.SyntheticOperator(motion='calibration', rig='stereo') as op:
        cams = list(op.cameras)
        fuser = Fuser(cams)
        gate = InputGate(cams, max_age_s=1e9, max_future_s=1e9)
        rejected, frames = [], 0
        for _, msgs in detections(op, depth=True, seconds=3.0):
            group = {}
            for c, m in msgs.items():
                stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                obs = observation_from_msg(m, c, stamp)
                reason = gate.check(obs, stamp)
                if reason:
                    rejected.append(reason)
                else:
                    group[c] = obs
            out = fuser.step(group)
            frames += 1
            if out.calibration_state == CALIBRATION_DONE:
                break
        assert not rejected, rejected                   # the real detector's messages pass the gate
        assert fuser.calibration.done and frames <= 80
        e = fuser.calibration.extrinsics['cam1']
        assert e.method == 'keypoints'
        err = rotation_angle_deg(e.R, true_rotation(op, 'cam1'))
        assert err < 2.0, f'calibration error {err:.2f} deg'
