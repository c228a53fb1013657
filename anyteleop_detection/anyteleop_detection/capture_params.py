"""Camera-source parameters shared by ``camera_driver`` and the detector's in-process capture mode.

The source rows of both nodes' parameter tables, the :class:`~anyteleop_detection.sources.SourceConfig`
built from their values, and the intrinsics (device > calibration file > stated field of view).
"""
from __future__ import annotations

from dataclasses import dataclass

from rclpy.node import Node

from anyteleop_core.parameters import Param

from anyteleop_detection.camera_model import CameraIntrinsics, load_camera_info_yaml
from anyteleop_detection.sources import FrameResizer, FrameSource, SourceConfig

#: the camera-source rows of the camera_driver's and the hand_detector's parameter tables
SOURCE_PARAMETERS = [
    Param('source', 'video', 'the camera source', choices=('video', 'images', 'webcam', 'realsense')),
    Param('video_path', '', 'source video: the file'),
    Param('image_dir', '', 'source images: a folder, or a glob pattern'),
    Param('loop', True, 'files: loop, or play once'),
    Param('pace', 'realtime', 'files: `realtime` (the file\'s rate or `rate`), `max` (as fast as it reads), '
          '`consumer` (next frame when the detector has published the previous one\'s detection: offline '
          'processing of every frame); live devices pace themselves', choices=('realtime', 'max', 'consumer')),
    Param('rate', 0.0, 'Hz; 0 = the file\'s / device\'s rate (image folders: 30)', minimum=0.0),
    Param('width', 0, 'webcam/RealSense: requested capture width; files: output width (centre crop to the '
          'aspect ratio, then resize; intrinsics follow); 0 = native', minimum=0),
    Param('height', 0, 'requested capture / output height, as `width`; 0 = native', minimum=0),
    Param('device', '0', 'webcam index or `/dev/videoN`', text=True),
    Param('serial', '', 'RealSense serial number ("" = the first)', text=True),
    Param('enable_depth', True, 'RealSense depth aligned to colour (16UC1, mm)'),
    Param('camera_info_file', '', 'calibration in the ROS camera_info YAML format ("" = device intrinsics or '
          'the FOV guess)'),
    Param('fov_deg', 60.0, 'horizontal FOV used when neither device nor file gives intrinsics (logged as a guess; '
          'diagnostics `intrinsics_source: fov_guess`)', positive=True, maximum=180.0),
    Param('max_frames', 0, 'stop after this many frames (0 = no limit)', minimum=0),
]


@dataclass
class CaptureSetup:
    config: SourceConfig
    pace: str
    rate: float
    resizer: FrameResizer | None
    camera_info_file: str
    fov_deg: float
    max_frames: int


def capture_setup(p: dict) -> CaptureSetup:
    """The capture settings from the node's parameter values (the ``SOURCE_PARAMETERS`` rows)."""
    kind = str(p['source'])
    path = str(p['video_path'] if kind == 'video' else p['image_dir'])
    live = kind in ('webcam', 'realsense')
    w, h = int(p['width']), int(p['height'])
    cfg = SourceConfig(kind=kind, path=path, loop=bool(p['loop']), device=str(p['device']),
                       serial=str(p['serial']), width=w if live else 0, height=h if live else 0,
                       fps=float(p['rate']) if live or kind == 'images' else 0.0,
                       enable_depth=bool(p['enable_depth']))
    resizer = FrameResizer(w, h) if (w and h and not live) else None
    return CaptureSetup(cfg, str(p['pace']), float(p['rate']), resizer, str(p['camera_info_file']),
                        float(p['fov_deg']), int(p['max_frames']))


def resolve_intrinsics(source: FrameSource, setup: CaptureSetup, size: tuple[int, int]) -> CameraIntrinsics:
    """Intrinsics of the published frames (after any resize): device, else file, else the FOV guess."""
    intr = source.intrinsics
    if intr is None and setup.camera_info_file:
        intr = load_camera_info_yaml(setup.camera_info_file)
        src_size = source.size or size
        if (intr.width, intr.height) != tuple(src_size):
            raise ValueError(f'camera_info_file {setup.camera_info_file} is for {intr.width}x{intr.height}, '
                             f'the source delivers {src_size[0]}x{src_size[1]}')
    if intr is None:
        w, h = source.size or size
        intr = CameraIntrinsics.from_fov(w, h, setup.fov_deg)
    if setup.resizer is not None:
        intr = setup.resizer.intrinsics(intr)
    return intr


def optical_frame_id(node: Node, camera_id: str, frame_id: str = '') -> str:
    """``<operator>/<camera>_optical_frame`` from the node's namespace (docs/interfaces.md)."""
    if frame_id:
        return frame_id
    ns = node.get_namespace().strip('/')
    return f'{ns}/{camera_id}_optical_frame' if ns else f'{camera_id}_optical_frame'
