"""Image / CameraInfo message conversion and the rejection reason of every bad input (no rclpy init)."""
import numpy as np
import pytest
from sensor_msgs.msg import CameraInfo, Image

from anyteleop_detection.camera_model import CameraIntrinsics
from anyteleop_detection.ros_convert import (FrameRejected, camera_info_to_intrinsics, check_sizes,
                                             fill_camera_info, fill_image, image_to_depth, image_to_rgb)


def _img(array, encoding):
    return fill_image(Image(), array, encoding)


def test_colour_encodings_round_trip_to_rgb():
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (6, 8, 3), dtype=np.uint8)
    assert np.array_equal(image_to_rgb(_img(rgb, 'rgb8')), rgb)
    assert np.array_equal(image_to_rgb(_img(np.ascontiguousarray(rgb[:, :, ::-1]), 'bgr8')), rgb)
    rgba = np.concatenate([rgb, np.full((6, 8, 1), 255, np.uint8)], axis=2)
    assert np.array_equal(image_to_rgb(_img(rgba, 'rgba8')), rgb)
    gray = rgb[:, :, 0].copy()
    assert np.array_equal(image_to_rgb(_img(gray, 'mono8'))[:, :, 1], gray)


def test_padded_rows_are_handled():
    rgb = np.arange(4 * 5 * 3, dtype=np.uint8).reshape(4, 5, 3)
    padded = np.zeros((4, 16), np.uint8)
    padded[:, :15] = rgb.reshape(4, 15)
    msg = Image(height=4, width=5, encoding='rgb8', step=16, data=padded.tobytes())
    assert np.array_equal(image_to_rgb(msg), rgb)


@pytest.mark.parametrize('msg, reason', [
    (Image(height=0, width=0, encoding='rgb8', step=0, data=b''), 'empty_frame'),
    (Image(height=4, width=4, encoding='yuv422', step=8, data=bytes(32)), 'encoding'),
    (Image(height=4, width=4, encoding='rgb8', step=12, data=bytes(20)), 'corrupt_frame'),
    (Image(height=4, width=4, encoding='rgb8', step=6, data=bytes(48)), 'corrupt_frame'),
])
def test_bad_colour_images_are_rejected_with_a_reason(msg, reason):
    with pytest.raises(FrameRejected) as e:
        image_to_rgb(msg)
    assert e.value.reason == reason


def test_depth_encodings_and_byte_order():
    mm = np.array([[0, 1000], [2500, 65535]], dtype=np.uint16)
    arr, enc = image_to_depth(_img(mm, '16UC1'))
    assert enc == '16UC1' and np.array_equal(arr, mm)
    big = Image(height=2, width=2, encoding='16UC1', step=4, is_bigendian=1, data=mm.astype('>u2').tobytes())
    assert np.array_equal(image_to_depth(big)[0], mm)
    m = np.array([[0.5, 1.0], [np.nan, 2.0]], dtype=np.float32)
    arr, enc = image_to_depth(_img(m, '32FC1'))
    assert enc == '32FC1' and np.allclose(arr, m, equal_nan=True)
    with pytest.raises(FrameRejected) as e:
        image_to_depth(_img(mm.astype(np.uint8), '8UC1'))
    assert e.value.reason == 'depth_encoding'


def test_camera_info_conversion_and_rejections():
    intr = CameraIntrinsics(640, 480, 600.0, 601.0, 320.5, 240.5, (0.1, 0.0, 0.0, 0.0, 0.0))
    back = camera_info_to_intrinsics(fill_camera_info(CameraInfo(), intr))
    assert np.allclose(back.K, intr.K) and np.allclose(back.D, intr.D) and back.source == 'camera_info'
    with pytest.raises(FrameRejected) as e:
        camera_info_to_intrinsics(CameraInfo(width=640, height=480))        # K all zeros
    assert e.value.reason == 'camera_info_invalid'
    rgb = np.zeros((480, 320, 3), np.uint8)
    with pytest.raises(FrameRejected) as e:
        check_sizes(rgb, intr, None)
    assert e.value.reason == 'camera_info_size'
    with pytest.raises(FrameRejected) as e:
        check_sizes(np.zeros((480, 640, 3), np.uint8), intr, np.zeros((240, 320)))
    assert e.value.reason == 'depth_size_mismatch'


def test_an_image_larger_than_max_pixels_is_rejected_before_its_data_is_read():
    # 8000 x 8000 declared with 1 byte of data: rejected for its size, not read (that would be corrupt_frame)
    for convert, enc in ((image_to_rgb, 'rgb8'), (image_to_depth, '16UC1')):
        msg = Image(height=8000, width=8000, encoding=enc, step=8000 * 3, data=b'\x00')
        with pytest.raises(FrameRejected) as e:
            convert(msg, 4096 * 4096)
        assert e.value.reason == 'image_too_large' and '8000x8000' in e.value.detail
    ok = np.zeros((4, 5, 3), np.uint8)
    assert image_to_rgb(_img(ok, 'rgb8'), 20).shape == (4, 5, 3)          # exactly at the limit: accepted
    with pytest.raises(FrameRejected):
        image_to_rgb(_img(ok, 'rgb8'), 19)
