"""Procedural backgrounds behind the synthetic hand (numpy + OpenCV, seeded, no assets).

Styles:

* ``plain``: a painted wall, a soft vertical gradient and vignette;
* ``office``: a textured room: wall with posters and a shelf, a monitor, a
  wooden desk at the bottom, fine texture noise;
* ``checker``: a high-contrast checkerboard poster wall (hard for detectors);
* ``noise``: smooth coloured noise (blobs at several scales).

The background is a fronto-parallel plane at ``depth_m`` metres in the depth
image (0: no depth return, as a RealSense reports far walls).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

STYLES = ('plain', 'office', 'checker', 'noise')


def _smooth_noise(rng: np.random.Generator, w: int, h: int, scale: int) -> np.ndarray:
    import cv2
    small = rng.random((max(2, h // scale), max(2, w // scale))).astype(np.float32)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)


@dataclass
class Background:
    style: str = 'plain'
    seed: int = 0
    depth_m: float = 1.6
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.style not in STYLES:
            raise ValueError(f'unknown background style {self.style!r}; known: {", ".join(STYLES)}')
        if not (self.depth_m == 0 or 0.05 < self.depth_m < 8.0):
            raise ValueError(f'background depth {self.depth_m} m: expected 0 (none) or 0.05..8 m')

    def image(self, width: int, height: int) -> np.ndarray:
        """(height, width, 3) uint8 sRGB."""
        key = (width, height)
        if key not in self._cache:
            self._cache[key] = getattr(self, f'_{self.style}')(np.random.default_rng(self.seed), width, height)
        return self._cache[key]

    # ------------------------------------------------------------------ styles
    @staticmethod
    def _plain(rng, w, h):
        palette = np.array([(196, 198, 200), (210, 200, 182), (170, 186, 200), (150, 160, 150), (224, 224, 220)])
        base = palette[rng.integers(len(palette))].astype(np.float32)
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        grad = 1.05 - 0.18 * yy / h
        vignette = 1.0 - 0.25 * (((xx - w / 2) / w) ** 2 + ((yy - h / 2) / h) ** 2)
        img = base[None, None, :] * (grad * vignette)[:, :, None]
        img += (_smooth_noise(rng, w, h, 40)[:, :, None] - 0.5) * 10
        return np.clip(img, 0, 255).astype(np.uint8)

    @staticmethod
    def _office(rng, w, h):
        import cv2
        wall = np.array(rng.choice([(200, 205, 210), (222, 214, 196), (185, 196, 186)]), np.float32)
        img = np.ones((h, w, 3), np.float32) * wall
        img *= (0.92 + 0.16 * _smooth_noise(rng, w, h, 60))[:, :, None]
        for _ in range(int(rng.integers(3, 6))):   # posters / frames
            x0, y0 = int(rng.integers(0, w - 60)), int(rng.integers(0, int(h * 0.55)))
            pw, ph = int(rng.integers(50, w // 3)), int(rng.integers(40, h // 3))
            col = rng.integers(30, 230, 3).astype(float)
            cv2.rectangle(img, (x0, y0), (x0 + pw, y0 + ph), col.tolist(), -1)
            cv2.rectangle(img, (x0, y0), (x0 + pw, y0 + ph), (40, 40, 40), 3)
            for _ in range(int(rng.integers(1, 4))):
                cx, cy = x0 + int(rng.integers(5, max(6, pw - 5))), y0 + int(rng.integers(5, max(6, ph - 5)))
                cv2.circle(img, (cx, cy), int(rng.integers(5, 25)), rng.integers(0, 255, 3).tolist(), -1)
        ys = int(h * rng.uniform(0.25, 0.4))   # a shelf with books
        cv2.rectangle(img, (0, ys), (int(w * rng.uniform(0.3, 0.6)), ys + 10), (90, 70, 50), -1)
        x = 5
        while x < w * 0.3:
            bw = int(rng.integers(8, 20))
            bh = int(rng.integers(30, 60))
            cv2.rectangle(img, (x, ys - bh), (x + bw, ys), rng.integers(20, 220, 3).tolist(), -1)
            x += bw + 2
        mx = int(w * rng.uniform(0.55, 0.75))   # a monitor
        cv2.rectangle(img, (mx, int(h * 0.35)), (mx + w // 4, int(h * 0.62)), (25, 25, 30), -1)
        cv2.rectangle(img, (mx + 6, int(h * 0.35) + 6), (mx + w // 4 - 6, int(h * 0.62) - 6), (60, 90, 130), -1)
        dy = int(h * rng.uniform(0.7, 0.8))   # the desk (wood grain)
        grain = 0.85 + 0.3 * _smooth_noise(rng, w, h - dy, 8) * np.sin(np.linspace(0, 60, w))[None, :] ** 2
        wood = np.array([150, 105, 70], np.float32)[None, None, :] * grain[:, :, None]
        img[dy:] = wood
        img += rng.normal(0, 4, img.shape).astype(np.float32)
        img = cv2.GaussianBlur(img, (0, 0), 1.2)
        return np.clip(img, 0, 255).astype(np.uint8)

    @staticmethod
    def _checker(rng, w, h):
        sq = int(rng.integers(24, 48))
        yy, xx = np.mgrid[0:h, 0:w]
        board = ((yy // sq + xx // sq) % 2).astype(np.float32)
        a, b = rng.integers(20, 90, 3), rng.integers(160, 240, 3)
        img = a[None, None, :] + board[:, :, None] * (b - a)[None, None, :]
        return np.clip(img, 0, 255).astype(np.uint8)

    @staticmethod
    def _noise(rng, w, h):
        img = np.zeros((h, w, 3), np.float32)
        for scale, amp in ((80, 120), (20, 50), (5, 20)):
            for c in range(3):
                img[:, :, c] += (_smooth_noise(rng, w, h, scale) - 0.5) * amp
        img += np.array(rng.integers(90, 170, 3), np.float32)
        return np.clip(img, 0, 255).astype(np.uint8)
