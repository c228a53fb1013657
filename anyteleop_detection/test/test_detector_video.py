"""Real MediaPipe on the real video (../shared/data/human_hand_video.mp4, one right hand, unmirrored)."""
import cv2
import numpy as np
import pytest

from anyteleop_core.hand import MIDDLE_MCP, wrist_frame
from anyteleop_ros.testing import shared_data
from anyteleop_detection.camera_model import CameraIntrinsics
from anyteleop_detection.detector import (POSE_SOURCE_RGB, STATE_LOST, STATE_REACQUIRED, DetectorConfig,
                                          HandDetector)


def _frames(step=1, limit=None):
    cap = cv2.VideoCapture(str(shared_data('human_hand_video.mp4')))
    i = 0
    while True:
        ok, bgr = cap.read()
        if not ok or (limit is not None and i >= limit * step):
            break
        if i % step == 0:
            yield cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        i += 1
    cap.release()


@pytest.fixture(scope='module')
def video_run():
    det = HandDetector(DetectorConfig(model='full', hands='right'))
    intr = CameraIntrinsics.from_fov(1280, 720, 60.0)
    results = [det.process(rgb, i / 30.0, intr)[0] for i, rgb in enumerate(_frames())]
    det.close()
    return results


def test_hand_in_99_percent_of_frames_right_handed_metric_palm(video_run):
    n = len(video_run)
    assert n == 621
    detected = [r for r in video_run if r.state != STATE_LOST]
    assert len(detected) >= 0.99 * n
    assert all(r.handedness == 'right' for r in detected)
    palm = np.array([np.linalg.norm(r.keypoints_wrist[MIDDLE_MCP]) for r in detected])
    print(f'\nvideo: {len(detected)}/{n} frames, palm {np.median(palm):.4f} m median '
          f'[{palm.min():.4f}, {palm.max():.4f}], re-acquisitions '
          f'{sum(r.state == STATE_REACQUIRED for r in video_run)}')
    assert 0.08 <= np.median(palm) <= 0.11
    assert np.mean((palm >= 0.08) & (palm <= 0.11)) >= 0.97


def test_no_nan_and_consistent_frames(video_run):
    for r in video_run:
        assert r.is_finite()
        if r.state == STATE_LOST:
            continue
        # keypoints really are in their own wrist frame
        assert np.allclose(r.keypoints_wrist[0], 0.0)
        assert np.allclose(wrist_frame(r.keypoints_wrist, 'right'), np.eye(3), atol=1e-9)
        assert r.pose_source == POSE_SOURCE_RGB
        R = r.wrist_pose[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0
        assert 0.2 < r.wrist_pose[2, 3] < 2.0            # the hand is in front of the camera
        assert r.shape_descriptor.shape == (20,)
        assert 0.0 <= r.confidence <= 1.0


def test_wrist_pose_reprojects_onto_the_image_keypoints(video_run):
    intr = CameraIntrinsics.from_fov(1280, 720, 60.0)
    errs = []
    for r in video_run[::10]:
        if r.state == STATE_LOST:
            continue
        P = r.keypoints_wrist @ r.wrist_pose[:3, :3].T + r.wrist_pose[:3, 3]
        errs.append(np.sqrt(np.mean(np.sum((intr.project(P) - r.keypoints_image) ** 2, axis=1))))
    assert np.median(errs) < 15.0          # px RMS at 1280x720


def test_shape_descriptor_is_stable_for_one_operator(video_run):
    desc = np.array([r.shape_descriptor for r in video_run if r.state != STATE_LOST])
    rel = np.std(desc, axis=0) / np.mean(desc, axis=0)
    assert np.median(rel) < 0.1


def test_handedness_convention_unmirrored_mirrored_and_flipped():
    """A right hand: 'right' unmirrored; the same frames flipped are a left hand's unmirrored view ->
    'left'; flipped frames declared mirrored (a selfie view of the right hand) -> 'right'."""
    frames = list(_frames(step=20, limit=15))
    flipped = [np.ascontiguousarray(f[:, ::-1]) for f in frames]

    def labels(config, imgs):
        det = HandDetector(config)
        out = [det.process(f, i / 30.0)[0] for i, f in enumerate(imgs)]
        det.close()
        return [r.handedness for r in out if r.state != STATE_LOST]

    assert set(labels(DetectorConfig(hands='any', static_image_mode=True), frames)) == {'right'}
    assert set(labels(DetectorConfig(hands='any', static_image_mode=True), flipped)) == {'left'}
    mirrored = labels(DetectorConfig(hands='any', static_image_mode=True, image_mirrored=True), flipped)
    assert set(mirrored) == {'right'} and len(mirrored) >= 12


def test_left_only_config_reports_the_right_hand_lost():
    frames = list(_frames(step=1, limit=20))
    det = HandDetector(DetectorConfig(hands='left'))
    out = [det.process(f, i / 30.0)[0] for i, f in enumerate(frames)]
    det.close()
    assert all(r.state == STATE_LOST and r.handedness == 'left' for r in out)
    assert det.counts['wrong_hand'] >= 15


def test_mirrored_keypoints_refer_to_the_unmirrored_image():
    frames = list(_frames(step=30, limit=5))
    det_a = HandDetector(DetectorConfig(static_image_mode=True))
    det_b = HandDetector(DetectorConfig(static_image_mode=True, image_mirrored=True))
    for i, f in enumerate(frames):
        a = det_a.process(f, i)[0]
        b = det_b.process(np.ascontiguousarray(f[:, ::-1]), i)[0]
        if a.state == STATE_LOST or b.state == STATE_LOST:
            continue
        assert np.median(np.linalg.norm(a.keypoints_image - b.keypoints_image, axis=1)) < 8.0
        # MediaPipe is not exactly flip-equivariant: compare medians, and against the wrong chirality
        same = np.median(np.linalg.norm(a.keypoints_wrist - b.keypoints_wrist, axis=1))
        wrong = np.median(np.linalg.norm(a.keypoints_wrist - b.keypoints_wrist * [1, -1, 1], axis=1))
        assert same < 0.02 and wrong > 2 * same
    det_a.close()
    det_b.close()


def test_redetect_on_loss_finds_a_hand_the_tracking_graph_dropped():
    """The hand jumps half the image width between two frames (the first video frame, then the same frame
    rolled by W/2): the tracking graph looks where the hand was and reports nothing for that frame; with
    ``redetect_on_loss`` the frame also goes through palm detection and the hand is found where it is now."""
    from anyteleop_detection.mediapipe_hands import MediaPipeHands
    first = next(_frames())
    w = first.shape[1]
    jumped = np.ascontiguousarray(np.roll(first, w // 2, axis=1))
    found = {}
    for redetect in (False, True):
        with MediaPipeHands(min_tracking_confidence=0.2, redetect_on_loss=redetect) as mp:
            before, after = mp.process(first), mp.process(jumped)
            found[redetect] = (before, after, dict(mp.redetections))
    before, after, counts = found[False]
    assert len(before) == 1 and after == [] and counts == {'attempts': 0, 'recovered': 0}   # tracking drops it
    before, after, counts = found[True]
    assert len(before) == 1 and len(after) == 1 and counts == {'attempts': 1, 'recovered': 1}
    u_moved = (before[0].image_points[0, 0] + w // 2) % w
    assert abs(after[0].image_points[0, 0] - u_moved) < 20                 # the hand where it moved to
