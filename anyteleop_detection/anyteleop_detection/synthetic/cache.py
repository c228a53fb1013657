"""Render a motion once, store the frames on disk, play them back (no rclpy).

A cache entry is one directory named by a hash of everything that changes the
pixels (motion, hand, rig, background, skin, noise, frame rate, the mesh and
renderer code). Colour frames are stored as JPEG (quality 95, ~3 ms to
decode), depth frames as 16-bit PNG in millimetres (lossless); ``meta.json``
is written last, so a half-built entry (interrupted run) is rebuilt. The
ground truth is not stored: it is recomputed exactly from the motion (cheap).
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from anyteleop_detection.synthetic import hand_mesh
from anyteleop_detection.synthetic.scene import SyntheticOperator

CACHE_VERSION = 1


def _code_hash() -> str:
    here = Path(__file__).parent
    h = hashlib.sha256()
    for name in ('renderer.py', 'backgrounds.py', 'hand_mesh.py', 'hand_model.py', 'motion.py', 'scene.py'):
        h.update((here / name).read_bytes())
    return h.hexdigest()[:12]


def _motion_repr(m) -> list:
    return [(s.name, s.label, s.start, s.duration, s.hold, s.target.angles.round(6).tolist(),
             s.target.position.round(6).tolist(), s.target.quat.round(6).tolist()) for s in m.segments]


def cache_key(op: SyntheticOperator, fps: float) -> str:
    m = op.motion
    motion_repr = _motion_repr(m)
    cams = {cid: (c.intrinsics.__dict__, np.round(c.T_world_camera, 6).tolist(), c.depth)
            for cid, c in op.cameras.items()}
    desc = {
        'v': CACHE_VERSION, 'code': _code_hash(), 'motion': motion_repr,
        'initial': m.initial.angles.round(6).tolist() + m.initial.position.round(6).tolist(),
        'hand': (op.handedness, op.model.scale, op.skin, op.sleeve, op.noise_sigma),
        'cams': cams, 'bg': {cid: (b.style, b.seed, b.depth_m) for cid, b in op.backgrounds.items()},
        'fps': fps, 'offset': op.workspace_offset.tolist(),
    }
    if op.other is not None:     # a bimanual operator: the second hand is in every image
        model, other = op.other
        desc['other'] = (model.handedness, _motion_repr(other),
                         other.initial.angles.round(6).tolist() + other.initial.position.round(6).tolist()
                         + other.initial.quat.round(6).tolist(), op.hand_spacing_m)
    return hashlib.sha256(json.dumps(desc, sort_keys=True, default=str).encode()).hexdigest()[:16]


class FrameCache:
    """The rendered frames of one operator configuration at one frame rate."""

    def __init__(self, op: SyntheticOperator, fps: float = 30.0, root: str | Path | None = None) -> None:
        if fps <= 0:
            raise ValueError(f'fps must be positive, got {fps}')
        self.op = op
        self.fps = float(fps)
        self.times = op.motion.times(self.fps)
        self.root = Path(root) if root else hand_mesh.cache_dir() / 'frames'
        self.dir = self.root / cache_key(op, self.fps)

    def __len__(self) -> int:
        return len(self.times)

    @property
    def complete(self) -> bool:
        return (self.dir / 'meta.json').exists()

    def build(self, progress: bool = True, log=None) -> float:
        """Render every frame of every camera (skipped if complete). Returns the seconds it took."""
        if self.complete:
            return 0.0
        import cv2
        from tqdm import tqdm
        t0 = time.monotonic()
        tmp = self.dir.with_name(self.dir.name + f'.building.{os.getpid()}')
        shutil.rmtree(tmp, ignore_errors=True)
        for cid in self.op.cameras:
            (tmp / cid).mkdir(parents=True, exist_ok=True)
        bar = tqdm(total=len(self.times) * len(self.op.cameras), desc='synthetic_camera: rendering cache',
                   unit='img', file=sys.stderr, disable=not progress, mininterval=1.0)
        for i, t in enumerate(self.times):
            truth = self.op.ground_truth(float(t))
            for cid in self.op.cameras:
                v = self.op.view(truth, cid, render=True)
                ok1, jpg = cv2.imencode('.jpg', v.rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, 95])
                ok2, png = cv2.imencode('.png', v.depth_mm(), [cv2.IMWRITE_PNG_COMPRESSION, 1])
                if not (ok1 and ok2):
                    raise RuntimeError('image encoding failed')
                (tmp / cid / f'rgb_{i:05d}.jpg').write_bytes(jpg.tobytes())
                (tmp / cid / f'depth_{i:05d}.png').write_bytes(png.tobytes())
                bar.update(1)
            if log is not None and i % 100 == 0:
                log(f'rendered {i + 1}/{len(self.times)} frames')
        bar.close()
        seconds = time.monotonic() - t0
        meta = {'frames': len(self.times), 'fps': self.fps, 'cameras': list(self.op.cameras),
                'motion': self.op.motion.name, 'handedness': self.op.handedness, 'build_s': seconds}
        (tmp / 'meta.json').write_text(json.dumps(meta, indent=1))
        if self.dir.exists():          # another process finished first
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            os.replace(tmp, self.dir)
        return seconds

    def load(self, index: int, camera_id: str) -> tuple[np.ndarray, np.ndarray]:
        """Frame ``index`` of a camera: (rgb uint8 (H, W, 3), depth_mm uint16 (H, W))."""
        import cv2
        if not self.complete:
            raise RuntimeError(f'cache {self.dir} is not built')
        jpg = np.frombuffer((self.dir / camera_id / f'rgb_{index:05d}.jpg').read_bytes(), np.uint8)
        png = np.frombuffer((self.dir / camera_id / f'depth_{index:05d}.png').read_bytes(), np.uint8)
        rgb = cv2.imdecode(jpg, cv2.IMREAD_COLOR)[:, :, ::-1]
        depth = cv2.imdecode(png, cv2.IMREAD_UNCHANGED)
        if rgb is None or depth is None:
            raise RuntimeError(f'cache {self.dir}: frame {index} of {camera_id} is unreadable')
        return np.ascontiguousarray(rgb), depth
