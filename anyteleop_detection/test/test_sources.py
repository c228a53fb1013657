"""Frame sources (video file, image folder, webcam, RealSense), resizing and the capture loop's pacing."""
import glob
import threading
import time

import cv2
import numpy as np
import pytest

from anyteleop_ros.testing import shared_data, wait_for
from anyteleop_detection.camera_model import CameraIntrinsics
from anyteleop_detection.sources import (CaptureLoop, Frame, FrameResizer, ImageFolderSource, RealSenseSource,
                                         SourceConfig, SourceUnavailable, VideoFileSource, WebcamSource,
                                         make_source)


@pytest.fixture
def image_dir(tmp_path):
    rng = np.random.default_rng(0)
    for i in range(6):
        cv2.imwrite(str(tmp_path / f'frame_{i:03d}.png'), rng.integers(0, 255, (48, 64, 3), dtype=np.uint8))
    (tmp_path / 'frame_002b.png').write_bytes(b'not a png')       # corrupt: skipped and counted
    (tmp_path / 'notes.txt').write_text('ignored')
    return tmp_path


def test_video_file_plays_once_or_loops():
    path = str(shared_data('human_hand_video.mp4'))
    with VideoFileSource(path, loop=False) as src:
        assert src.size == (1280, 720) and src.nominal_fps == 30.0
        n = 0
        while (f := src.read()) is not None:
            n += 1
        assert n == 621
        assert f is None and src.read() is None
    with VideoFileSource(path, loop=True) as src:
        src._cap.set(cv2.CAP_PROP_POS_FRAMES, 619)
        src._index = 619
        idx = [src.read().index for _ in range(4)]
        assert idx == [619, 620, 0, 1]
        f = src.read()
        assert f.rgb.shape == (720, 1280, 3) and f.rgb.dtype == np.uint8 and f.depth_mm is None


def test_missing_video_file_is_named(tmp_path):
    with pytest.raises(SourceUnavailable, match='nope.mp4'):
        VideoFileSource(str(tmp_path / 'nope.mp4')).open()
    bad = tmp_path / 'bad.mp4'
    bad.write_bytes(b'garbage')
    with pytest.raises(SourceUnavailable, match='could not be opened'):
        VideoFileSource(str(bad)).open()


def test_image_folder_sorted_skips_unreadable_and_loops(image_dir):
    src = ImageFolderSource(str(image_dir), loop=True, fps=15)
    src.open()
    assert src.nominal_fps == 15 and len(src.files) == 7
    frames = [src.read() for _ in range(8)]
    assert [f.index for f in frames] == [0, 1, 2, 4, 5, 6, 0, 1]    # file 3 (frame_002b) is corrupt
    assert src.unreadable == 1 and frames[0].rgb.shape == (48, 64, 3)
    once = ImageFolderSource(str(image_dir / 'frame_00[0-1].png'), loop=False)
    once.open()
    assert once.read() is not None and once.read() is not None and once.read() is None


def test_empty_image_folder_is_named(tmp_path):
    with pytest.raises(SourceUnavailable, match=str(tmp_path)):
        ImageFolderSource(str(tmp_path)).open()


def test_missing_webcam_names_the_device():
    if glob.glob('/dev/video*'):
        pytest.skip('a video device exists on this machine')
    with pytest.raises(SourceUnavailable, match='/dev/video0 does not exist'):
        WebcamSource('0').open()
    with pytest.raises(SourceUnavailable, match='/dev/video7'):
        make_source(SourceConfig(kind='webcam', device='/dev/video7')).open()


def test_missing_realsense_is_a_clear_error():
    try:
        serials = RealSenseSource.connected_serials()
    except SourceUnavailable as e:         # pyrealsense2 itself unusable: still a clear, named error
        assert 'RealSense' in str(e)
        return
    if serials:
        pytest.skip(f'RealSense connected: {serials}')
    with pytest.raises(SourceUnavailable, match='no device connected'):
        RealSenseSource().open()
    with pytest.raises(SourceUnavailable, match='serial 12345 requested'):
        RealSenseSource(serial='12345').open()


def test_source_config_validation():
    with pytest.raises(ValueError, match='source must be one of'):
        SourceConfig(kind='kinect')
    with pytest.raises(ValueError, match='width and height'):
        SourceConfig(width=640)


def test_resizer_crops_to_aspect_and_scales_intrinsics():
    rgb = np.zeros((720, 1280, 3), np.uint8)
    rgb[:, 640:] = 255                                   # right half white
    depth = np.full((720, 1280), 800, np.uint16)
    r = FrameResizer(640, 480)
    out = r(Frame(rgb, 1, 0, depth))
    assert out.rgb.shape == (480, 640, 3) and out.depth_mm.shape == (480, 640) and out.depth_mm.dtype == np.uint16
    assert out.rgb[:, 330:].min() == 255 and out.rgb[:, :310].max() == 0   # centre crop keeps the middle
    intr = r.intrinsics(CameraIntrinsics(1280, 720, 900.0, 900.0, 639.5, 359.5))
    assert (intr.width, intr.height) == (640, 480)
    assert np.isclose(intr.fx, 600.0) and np.isclose(intr.cx, 319.5) and np.isclose(intr.cy, 239.5)


def test_capture_loop_realtime_pacing_and_stamps(image_dir):
    src = ImageFolderSource(str(image_dir), loop=True, fps=50)
    src.open()
    got = []
    loop = CaptureLoop(src, got.append, pace='realtime', max_frames=15)
    t0 = time.monotonic()
    loop.start()
    wait_for(lambda: len(got) >= 15, 10, '15 frames')
    elapsed = time.monotonic() - t0
    loop.stop()
    stamps = np.array([f.stamp_ns for f in got]) * 1e-9
    assert np.all(np.diff(stamps) > 0)
    assert elapsed >= 14 / 50 * 0.9                      # paced, not as fast as possible
    assert abs(np.median(np.diff(stamps)) - 0.02) < 0.01


def test_capture_loop_consumer_pacing_waits_for_the_ack(image_dir):
    src = ImageFolderSource(str(image_dir), loop=True)
    src.open()
    ack = threading.Event()
    got = []

    def on_frame(f):
        ack.clear()
        got.append(f)

    loop = CaptureLoop(src, on_frame, pace='consumer', consumer_ready=ack.is_set, consumer_timeout_s=30)
    loop.start()
    wait_for(lambda: len(got) == 1, 5, 'first frame')
    time.sleep(0.2)
    assert len(got) == 1                                  # no ack, no next frame
    for k in range(2, 5):
        ack.set()
        wait_for(lambda k=k: len(got) == k, 5, f'frame {k}')
    loop.stop()
    assert loop.consumer_timeouts == 0


def test_capture_loop_reports_the_end_of_a_file(image_dir):
    src = ImageFolderSource(str(image_dir / 'frame_00[0-2].png'), loop=False)
    src.open()
    ended = threading.Event()
    got = []
    loop = CaptureLoop(src, got.append, pace='max', on_end=ended.set)
    loop.start()
    assert ended.wait(5) and len(got) == 3
