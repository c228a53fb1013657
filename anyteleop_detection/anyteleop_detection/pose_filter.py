"""Temporal filtering of the wrist pose and the keypoints with bounded lag (pure numpy, no rclpy).

    f = PoseFilter()
    T_s, kw_s = f.update(stamp_s, T, keypoints_wrist)    # T: 4x4 wrist pose, keypoints (21, 3)
    f.reset()                                           # on loss / re-acquisition

One Euro filters (Casiez et al. 2012) on SE(3): the position, the rotation
(through the rotation vector of the increment from the last output,
``R_s <- R_s exp(alpha log(R_s^T R))``) and the 21 keypoints, each with a
cutoff that grows with its speed: ``fc = min_cutoff + beta * speed``. At rest
the low cutoff removes the frame-to-frame jitter; in motion the cutoff rises
and the lag falls towards zero. On top, a constant-velocity prediction
(``lead``) adds the filtered velocity times the smoother's own delay
(``(1 - alpha) / alpha`` frames), which cancels the lag of a steady motion;
it is faded out at low speed so the still hand keeps its smoothing.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from anyteleop_core.transforms import make_transform, so3_exp, so3_log


def smoothing_factor(dt: float, cutoff_hz: float) -> float:
    """alpha of a first-order low-pass with this cutoff at sample interval dt."""
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return 1.0 / (1.0 + tau / dt)


@dataclasses.dataclass
class OneEuroParams:
    min_cutoff: float          # Hz at rest
    beta: float                # Hz per (unit / s) of speed
    d_cutoff: float = 4.0      # Hz, the speed estimate's own low-pass
    #: speed (units / s) above which the constant-velocity lead is fully applied (0: never)
    lead_speed: float = 0.0


@dataclasses.dataclass
class PoseFilterConfig:
    #: position, m: 1 Hz at rest; the cutoff doubles at 2 cm/s; full lead from 10 cm/s
    position: OneEuroParams = dataclasses.field(default_factory=lambda: OneEuroParams(1.0, 50.0, 2.0, 0.1))
    #: rotation, rad: 1 Hz at rest; the cutoff doubles at 6 deg/s; full lead from 57 deg/s
    rotation: OneEuroParams = dataclasses.field(default_factory=lambda: OneEuroParams(1.0, 10.0, 2.0, 1.0))
    #: keypoints in the wrist frame, m (finger motion relative to the wrist): no lead
    keypoints: OneEuroParams = dataclasses.field(default_factory=lambda: OneEuroParams(1.5, 60.0, 2.0, 0.0))
    #: a longer gap between updates restarts the filter (s)
    max_gap_s: float = 0.5


class _OneEuro:
    """One Euro on a vector (or on rotation increments, ``rotation=True``)."""

    def __init__(self, p: OneEuroParams, rotation: bool = False) -> None:
        self.p = p
        self.rotation = rotation
        self.x: np.ndarray | None = None     # filtered value (vector or 3x3)
        self.dx: np.ndarray | None = None    # filtered velocity (per second; rotation: rad/s, body frame)

    def reset(self) -> None:
        self.x = self.dx = None

    def _diff(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """a - b (rotation: the body-frame rotation vector of b^T a)."""
        return so3_log(b.T @ a) if self.rotation else a - b

    def _step(self, x: np.ndarray, d: np.ndarray) -> np.ndarray:
        return x @ so3_exp(d) if self.rotation else x + d

    def update(self, value: np.ndarray, dt: float) -> np.ndarray:
        v = np.asarray(value, dtype=float)
        if self.x is None or dt <= 0:
            self.x, self.dx = v.copy(), np.zeros(3 if self.rotation else v.shape)
            return v.copy()
        raw_d = self._diff(v, self.x) / dt
        a_d = smoothing_factor(dt, self.p.d_cutoff)
        self.dx = self.dx + a_d * (raw_d - self.dx)
        speed = (np.linalg.norm(self.dx, axis=-1, keepdims=True) if not self.rotation
                 else np.array(np.linalg.norm(self.dx)))
        cutoff = self.p.min_cutoff + self.p.beta * speed
        tau = 1.0 / (2.0 * np.pi * cutoff)
        alpha = 1.0 / (1.0 + tau / dt)
        self.x = self._step(self.x, alpha * self._diff(v, self.x))
        if self.p.lead_speed <= 0:
            return self.x.copy()
        # constant-velocity lead: the smoother's delay (1 - alpha) / alpha frames times the velocity
        fade = np.clip(speed / self.p.lead_speed, 0.0, 1.0)
        lead = fade * (1.0 - alpha) / alpha * dt * self.dx
        return self._step(self.x, lead)


class PoseFilter:
    """Wrist pose (4x4) and wrist-frame keypoints (21, 3) of one hand over time."""

    def __init__(self, config: PoseFilterConfig | None = None) -> None:
        self.config = c = config or PoseFilterConfig()
        self.position = _OneEuro(c.position)
        self.rotation = _OneEuro(c.rotation, rotation=True)
        self.keypoints = _OneEuro(c.keypoints)
        self.last_stamp: float | None = None

    def reset(self) -> None:
        for f in (self.position, self.rotation, self.keypoints):
            f.reset()
        self.last_stamp = None

    def update(self, stamp_s: float, T: np.ndarray | None, keypoints_wrist: np.ndarray) -> tuple:
        """Filtered ``(T, keypoints_wrist)``; T None passes through (no pose this frame)."""
        dt = 0.0 if self.last_stamp is None else stamp_s - self.last_stamp
        if dt < 0 or dt > self.config.max_gap_s:
            self.reset()
            dt = 0.0
        self.last_stamp = stamp_s
        kw = self.keypoints.update(keypoints_wrist, dt)
        if T is None:
            self.position.reset()
            self.rotation.reset()
            return None, kw
        T = np.asarray(T, dtype=float)
        p = self.position.update(T[:3, 3], dt)
        R = self.rotation.update(T[:3, :3], dt)
        return make_transform(R, p), kw
