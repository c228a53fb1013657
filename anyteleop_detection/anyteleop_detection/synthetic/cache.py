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

    def __init__(self, op: SyntheticOperator, fps: float = 30.0, root: str | Path | None = None,
                 decoded: bool = False) -> None:
        """``decoded``: play back from decoded frames (:class:`DecodedFrames`) once a frame was decoded."""
        if fps <= 0:
            raise ValueError(f'fps must be positive, got {fps}')
        self.decoded = decoded
        self._decoded: dict[str, DecodedFrames] = {}
        self.op = op
        self.fps = float(fps)
        self.times = op.motion.times(self.fps)
        self.root = Path(root) if root else hand_mesh.cache_dir() / 'frames'
        self.dir = self.root / cache_key(op, self.fps)
        self._played: dict[str, int] = {}       # camera -> the frame index loaded last (decoded playback)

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
        """Frame ``index`` of a camera: (rgb uint8 (H, W, 3), depth_mm uint16 (H, W)); from the decoded
        frames when :attr:`decoded` holds them (arrays of a read-only memory map then: copy to modify)."""
        if not self.complete:
            raise RuntimeError(f'cache {self.dir} is not built')
        frames = self._decoded.get(camera_id) if self.decoded else None
        if frames is not None and frames.has(index):
            rgb, depth = frames.get(index)
        else:
            rgb, depth = self._decode(index, camera_id)
            if self.decoded:
                if frames is None:
                    frames = self._decoded[camera_id] = DecodedFrames(self.dir, camera_id, len(self.times),
                                                                      rgb.shape, depth.shape)
                frames.put(index, rgb, depth)
        if frames is not None and frames.building:
            self._fill_skipped(frames, camera_id, index)
        return rgb, depth

    def _fill_skipped(self, frames: 'DecodedFrames', camera_id: str, index: int) -> None:
        """Decode the frames a player skipped between its previous frame and ``index`` (a real-time player
        drops frames when it runs late; on a loop, the end of the motion and its start), so one loop completes
        the decoded files however many frames the player dropped: each frame is decoded once."""
        last = self._played.get(camera_id)
        self._played[camera_id] = index
        if last is None or index == last:
            return
        n = len(self.times)
        skipped = list(range(last + 1, index)) if index > last else [*range(last + 1, n), *range(index)]
        for i in skipped:
            if not frames.has(i):
                frames.put(i, *self._decode(i, camera_id))

    def close(self) -> None:
        """Remove the unfinished decoded-frame files of this process (see :class:`DecodedFrames`)."""
        for frames in self._decoded.values():
            frames.discard()

    def _decode(self, index: int, camera_id: str) -> tuple[np.ndarray, np.ndarray]:
        import cv2
        jpg = np.frombuffer((self.dir / camera_id / f'rgb_{index:05d}.jpg').read_bytes(), np.uint8)
        png = np.frombuffer((self.dir / camera_id / f'depth_{index:05d}.png').read_bytes(), np.uint8)
        rgb = cv2.imdecode(jpg, cv2.IMREAD_COLOR)[:, :, ::-1]
        depth = cv2.imdecode(png, cv2.IMREAD_UNCHANGED)
        if rgb is None or depth is None:
            raise RuntimeError(f'cache {self.dir}: frame {index} of {camera_id} is unreadable')
        return np.ascontiguousarray(rgb), depth


def _pid_alive(pid: str) -> bool:
    try:
        os.kill(int(pid), 0)
    except (ValueError, ProcessLookupError):
        return False
    except PermissionError:
        return True
    return True


class DecodedFrames:
    """The decoded frames of one camera of a cache entry, memory-mapped from two ``.npy`` files beside it.

    JPEG + 16-bit PNG decoding takes ~8 ms per 640x480 RGB-D frame, a quarter of a core at 30 Hz; a
    decoded frame is a copy. The first playback decodes each frame once and writes it into a private
    file (``decoded_<camera>_{rgb,depth}.npy.<pid>``); when every frame is in, the files are renamed to
    their final names, and later playbacks (any process) map those read-only. 1.5 MB per 640x480 RGB-D
    frame on disk (e.g. 1.3 GB for the 27.5 s demo motion); the page cache keeps it in memory.
    A final file of another shape (a different cache layout) is ignored and rewritten.
    """

    def __init__(self, cache_dir: Path, camera_id: str, n: int, rgb_shape: tuple, depth_shape: tuple) -> None:
        self.final = [cache_dir / f'decoded_{camera_id}_{kind}.npy' for kind in ('rgb', 'depth')]
        shapes = [(n, *rgb_shape), (n, *depth_shape)]
        dtypes = [np.uint8, np.uint16]
        self.arrays = None
        if all(f.exists() for f in self.final):
            try:
                arrays = [np.load(f, mmap_mode='r') for f in self.final]
                if [a.shape for a in arrays] == shapes and [a.dtype for a in arrays] == [np.dtype(d) for d in dtypes]:
                    self.arrays, self.ready, self.tmp = arrays, np.ones(n, bool), None
            except (OSError, ValueError):
                pass
        if self.arrays is None:
            for f in self.final:                 # private files of processes that ended unfinished
                for stale in f.parent.glob(f'{f.name}.*'):
                    if not _pid_alive(stale.suffix[1:]):
                        stale.unlink(missing_ok=True)
            self.tmp = [f.with_name(f'{f.name}.{os.getpid()}') for f in self.final]
            self.arrays = [np.lib.format.open_memmap(t, mode='w+', dtype=d, shape=sh)
                           for t, d, sh in zip(self.tmp, dtypes, shapes)]
            self.ready = np.zeros(n, bool)

    @property
    def building(self) -> bool:
        """Frames are still being written into this process's private files."""
        return self.tmp is not None

    def has(self, index: int) -> bool:
        return bool(self.ready[index])

    def get(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        return self.arrays[0][index], self.arrays[1][index]

    def put(self, index: int, rgb: np.ndarray, depth: np.ndarray) -> None:
        if self.tmp is None or self.ready[index]:
            return
        self.arrays[0][index] = rgb
        self.arrays[1][index] = depth
        self.ready[index] = True
        if self.ready.all():
            for a in self.arrays:
                a.flush()
            for t, f in zip(self.tmp, self.final):      # depth first: the rgb file's arrival completes it
                os.replace(t, f)
            self.tmp = None

    def discard(self) -> None:
        """Remove an unfinished private file (the process ends before every frame was played)."""
        for t in self.tmp or []:
            t.unlink(missing_ok=True)
        self.tmp = None
