"""Depth images: units and a robust per-keypoint depth lookup (pure numpy, no rclpy).

Depth images arrive as 16UC1 in millimetres (RealSense, 0 = no depth) or
32FC1 in metres (NaN / 0 / inf = no depth); :func:`depth_to_metres` turns both
into float32 metres with NaN where there is no measurement.
"""
from __future__ import annotations

import dataclasses

import numpy as np

DEPTH_ENCODINGS = ('16UC1', 'mono16', '32FC1')


def depth_to_metres(depth: np.ndarray, encoding: str) -> np.ndarray:
    """16UC1/mono16 (mm) or 32FC1 (m) -> float32 metres, NaN where invalid."""
    if encoding in ('16UC1', 'mono16'):
        if depth.dtype != np.uint16:
            raise ValueError(f'{encoding} depth must be uint16, got {depth.dtype}')
        out = depth.astype(np.float32) * np.float32(0.001)
        out[depth == 0] = np.nan
        return out
    if encoding == '32FC1':
        if depth.dtype != np.float32:
            raise ValueError(f'32FC1 depth must be float32, got {depth.dtype}')
        out = depth.astype(np.float32, copy=True)
        out[~np.isfinite(out) | (out <= 0)] = np.nan
        return out
    raise ValueError(f'depth encoding must be one of {DEPTH_ENCODINGS}, got {encoding!r}')


@dataclasses.dataclass(frozen=True)
class DepthLookup:
    """Depth at image keypoints from a small window, rejecting invalid and outlier depths.

    For each keypoint the (2r+1)^2 window around its pixel is read; depths
    outside ``[min_depth, max_depth]`` or missing are dropped; of the rest,
    those farther than ``tolerance`` from the window median are dropped (the
    background behind a fingertip, a flying pixel), and the median of what
    remains is the keypoint's depth. Fewer than ``min_valid`` surviving pixels
    make the keypoint invalid (NaN). A keypoint outside the image is invalid.
    """
    radius: int = 2
    min_depth: float = 0.1
    max_depth: float = 3.0
    tolerance: float = 0.02
    min_valid: int = 3

    def __post_init__(self) -> None:
        if self.radius < 0 or self.min_valid < 1 or not 0 < self.min_depth < self.max_depth or self.tolerance <= 0:
            raise ValueError(f'invalid DepthLookup settings: {self}')

    def __call__(self, depth_m: np.ndarray, uv_corner: np.ndarray) -> np.ndarray:
        """Depth image (H, W) float metres (NaN invalid), corner-origin pixels (N, 2) -> depths (N,)."""
        h, w = depth_m.shape
        uv = np.asarray(uv_corner, dtype=float).reshape(-1, 2)
        n = len(uv)
        out = np.full(n, np.nan)
        finite = np.all(np.isfinite(uv), axis=1)
        col = np.floor(np.where(finite, uv[:, 0], -1)).astype(int)
        row = np.floor(np.where(finite, uv[:, 1], -1)).astype(int)
        inside = finite & (col >= 0) & (col < w) & (row >= 0) & (row < h)
        if not inside.any():
            return out
        r = self.radius
        off = np.arange(-r, r + 1)
        rr = np.clip(row[inside, None, None] + off[None, :, None], 0, h - 1)
        cc = np.clip(col[inside, None, None] + off[None, None, :], 0, w - 1)
        win = depth_m[rr, cc].reshape(int(inside.sum()), -1).astype(float)
        win[~((win >= self.min_depth) & (win <= self.max_depth))] = np.nan
        med = _row_nanmedian(win)
        ok = np.sum(np.isfinite(win), axis=1) >= self.min_valid
        win[~(np.abs(win - med[:, None]) <= self.tolerance)] = np.nan
        vals = _row_nanmedian(win)
        vals[~ok | (np.sum(np.isfinite(win), axis=1) < self.min_valid)] = np.nan
        out[inside] = vals
        return out


def _row_nanmedian(a: np.ndarray) -> np.ndarray:
    """Median of each row ignoring NaN (NaN for an all-NaN row), without numpy's slow masked path."""
    s = np.sort(a, axis=1)                 # NaN sorts last
    n = np.sum(np.isfinite(s), axis=1)
    rows = np.arange(len(s))
    lo = s[rows, np.maximum(n - 1, 0) // 2]
    hi = s[rows, np.maximum(n, 1) // 2 - (n == 0)]
    med = 0.5 * (lo + hi)
    med[n == 0] = np.nan
    return med
