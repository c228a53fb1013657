"""The synthetic operator's frame cache: rendered once, played back from the decoded frames after their first
decode (memory-mapped files in the cache entry), byte for byte what decoding gives."""
import os
import subprocess
import sys

import numpy as np
import pytest

from anyteleop_detection.synthetic.cache import DecodedFrames, FrameCache
from anyteleop_detection.synthetic.scene import SyntheticOperator

N, RGB, DEPTH = 6, (4, 5, 3), (4, 5)


def frames(seed=0):
    rng = np.random.default_rng(seed)
    return [(rng.integers(0, 256, RGB, dtype=np.uint8), rng.integers(0, 65536, DEPTH, dtype=np.uint16))
            for _ in range(N)]


def test_decoded_frames_are_written_once_and_mapped_by_later_readers(tmp_path):
    src = frames()
    d = DecodedFrames(tmp_path, 'cam0', N, RGB, DEPTH)
    for i in (3, 0, 5, 1, 2):
        d.put(i, *src[i])
        assert d.has(i)
    assert not d.has(4) and not (tmp_path / 'decoded_cam0_rgb.npy').exists()    # unfinished: private file
    d.put(4, *src[4])
    assert (tmp_path / 'decoded_cam0_rgb.npy').exists() and (tmp_path / 'decoded_cam0_depth.npy').exists()
    assert not list(tmp_path.glob('*.npy.*'))                                     # the private files became them
    later = DecodedFrames(tmp_path, 'cam0', N, RGB, DEPTH)
    assert all(later.has(i) for i in range(N))
    for i in range(N):
        rgb, depth = later.get(i)
        assert np.array_equal(rgb, src[i][0]) and np.array_equal(depth, src[i][1])
        assert not rgb.flags.writeable                                            # read-only map
    later.put(0, *frames(1)[0])                                                   # a complete file is not rewritten
    assert np.array_equal(DecodedFrames(tmp_path, 'cam0', N, RGB, DEPTH).get(0)[0], src[0][0])


def test_a_file_of_another_shape_is_rewritten_and_unfinished_files_are_removed(tmp_path):
    d = DecodedFrames(tmp_path, 'cam0', N, RGB, DEPTH)
    for i, (rgb, depth) in enumerate(frames()):
        d.put(i, rgb, depth)
    other = DecodedFrames(tmp_path, 'cam0', N + 1, RGB, DEPTH)                  # another layout: starts over
    assert not other.has(0) and list(tmp_path.glob('*.npy.*'))
    other.discard()                                                               # the process ends early
    assert not list(tmp_path.glob('*.npy.*'))
    # a file left by a process that died (SIGKILL) is removed by the next one
    dead = subprocess.run([sys.executable, '-c', 'import os; print(os.getpid())'], capture_output=True, text=True)
    stale = tmp_path / f'decoded_cam1_rgb.npy.{int(dead.stdout)}'
    stale.write_bytes(b'x' * 100)
    mine = tmp_path / f'decoded_cam1_rgb.npy.{os.getppid()}'                     # a live process's file stays
    mine.write_bytes(b'y')
    DecodedFrames(tmp_path, 'cam1', N, RGB, DEPTH).discard()
    assert not stale.exists() and mine.exists()


def test_a_player_that_drops_frames_completes_the_decoded_files_in_one_loop(tmp_path):
    import cv2
    op = SyntheticOperator('calibration', rig='front')
    cache = FrameCache(op, fps=2.0, root=tmp_path, decoded=True)
    n = len(cache)
    assert n >= 8, n
    (cache.dir / 'cam0').mkdir(parents=True)          # a built entry: n small encoded frames
    for i in range(n):
        rgb, depth = frames(i)[0]
        cv2.imwrite(str(cache.dir / 'cam0' / f'rgb_{i:05d}.jpg'), rgb[:, :, ::-1])
        cv2.imwrite(str(cache.dir / 'cam0' / f'depth_{i:05d}.png'), depth)
    (cache.dir / 'meta.json').write_text('{}')
    plain = FrameCache(op, fps=2.0, root=tmp_path)                     # decoding every time
    start = 3                                                          # a motion played from its middle,
    played = [start, start + 1, start + 3, n - 2]                      # dropping frames, then the loop
    for i in played:
        rgb, depth = cache.load(i, 'cam0')
        assert np.array_equal(rgb, plain.load(i, 'cam0')[0]) and np.array_equal(depth, plain.load(i, 'cam0')[1])
        assert not (cache.dir / 'decoded_cam0_rgb.npy').exists()
    cache.load(0, 'cam0')                                # the loop: the skipped end (n - 1) is decoded too
    cache.load(0, 'cam0')                                # the same frame again: nothing else is decoded
    assert not (cache.dir / 'decoded_cam0_rgb.npy').exists()
    cache.load(start + 1, 'cam0')                        # back where it started: every frame is in
    assert (cache.dir / 'decoded_cam0_rgb.npy').exists() and not list(cache.dir.glob('*.npy.*'))
    later = FrameCache(op, fps=2.0, root=tmp_path, decoded=True)
    later.load(0, 'cam0')
    for i in range(n):
        rgb, depth = later.load(i, 'cam0')
        assert np.array_equal(rgb, plain.load(i, 'cam0')[0]) and np.array_equal(depth, plain.load(i, 'cam0')[1])


@pytest.mark.slow
def test_playback_from_decoded_frames_equals_decoding(tmp_path):
    op = SyntheticOperator('calibration', rig='front')
    cache = FrameCache(op, fps=2.0, root=tmp_path, decoded=True)
    cache.build(progress=False)
    n = len(cache)
    assert 4 <= n <= 60, n
    first = [cache.load(i, 'cam0') for i in range(n)]                 # decodes, fills the decoded files
    plain = FrameCache(op, fps=2.0, root=tmp_path)                     # decoding every time
    for i in range(n):
        rgb, depth = plain.load(i, 'cam0')
        assert np.array_equal(first[i][0], rgb) and np.array_equal(first[i][1], depth)
    assert (cache.dir / 'decoded_cam0_rgb.npy').exists()
    again = FrameCache(op, fps=2.0, root=tmp_path, decoded=True)       # another process later: its first
    again.load(0, 'cam0')                                                # frame decoded (shapes), then mapped
    rgb, depth = again.load(n // 2, 'cam0')
    assert isinstance(rgb.base, np.memmap) or isinstance(rgb, np.memmap)
    assert np.array_equal(rgb, first[n // 2][0]) and np.array_equal(depth, first[n // 2][1])
    again.close()
