"""Camera-source parameters shared by ``camera_driver`` and the detector's in-process capture mode.

Declares the ROS parameters, builds the :class:`~anyteleop_detection.sources.SourceConfig`,
and resolves the intrinsics (device > calibration file > stated field of view).
"""
from __future__ import annotations

from dataclasses import dataclass

from rclpy.node import Node

from anyteleop_detection.camera_model import CameraIntrinsics, load_camera_info_yaml
from anyteleop_detection.sources import FrameResizer, FrameSource, SourceConfig

SOURCE_PARAMETERS = {
    'source': 'video',            # video | images | webcam | realsense
    'video_path': '',
    'image_dir': '',              # a folder, or a glob pattern
    'loop': True,
    'pace': 'realtime',           # realtime | max | consumer (files; live devices pace themselves)
    'rate': 0.0,                  # Hz; 0 = the file's / device's own rate
    'width': 0,                   # requested capture size (webcam, realsense); files: output size
    'height': 0,                  # (centre crop to the aspect ratio, then resize); 0 = native
    'device': '0',                # webcam index or /dev/videoN
    'serial': '',                 # realsense serial number ('' = the first one)
    'enable_depth': True,         # realsense aligned depth
    'camera_info_file': '',       # ROS camera_info YAML calibration
    'fov_deg': 60.0,              # horizontal FOV guess when no device/file intrinsics exist
    'max_frames': 0,              # stop after this many frames (0 = no limit)
}


#: numeric-looking strings ("0", a RealSense serial) arrive as integers from the command line or YAML
_STRING_OR_NUMBER = ('device', 'serial')


def declare_source_parameters(node: Node) -> None:
    from rcl_interfaces.msg import ParameterDescriptor
    for name, default in SOURCE_PARAMETERS.items():
        if name in _STRING_OR_NUMBER:
            node.declare_parameter(name, default, ParameterDescriptor(dynamic_typing=True))
        else:
            node.declare_parameter(name, default)


@dataclass
class CaptureSetup:
    config: SourceConfig
    pace: str
    rate: float
    resizer: FrameResizer | None
    camera_info_file: str
    fov_deg: float
    max_frames: int


def capture_setup(node: Node) -> CaptureSetup:
    p = {name: node.get_parameter(name).value for name in SOURCE_PARAMETERS}
    kind = str(p['source'])
    path = str(p['video_path'] if kind == 'video' else p['image_dir'])
    live = kind in ('webcam', 'realsense')
    w, h = int(p['width']), int(p['height'])
    cfg = SourceConfig(kind=kind, path=path, loop=bool(p['loop']), device=str(p['device']),
                       serial=str(p['serial']), width=w if live else 0, height=h if live else 0,
                       fps=float(p['rate']) if live or kind == 'images' else 0.0,
                       enable_depth=bool(p['enable_depth']))
    resizer = FrameResizer(w, h) if (w and h and not live) else None
    if float(p['rate']) < 0:
        raise ValueError(f"parameter rate must be >= 0, got {p['rate']}")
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
