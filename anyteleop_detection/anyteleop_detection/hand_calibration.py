"""The operator's hand calibration as a file: palm length and palm shape (pure, no rclpy).

What the detector knows of the operator's hand (``DetectorConfig.palm_length_m`` and
``palm_template``, estimated from RGB-D frames by ``wrist_pose.HandSizeEstimator``)
is saved per operator next to the fusion's camera calibration, so a later session,
or an RGB-only camera, starts with the operator's hand size known:

    version: 1
    operator: operator0
    handedness: right
    palm_length_m: 0.0812          # wrist to middle MCP
    palm_template:                 # wrist-frame palm landmarks (wrist_pose.PALM_INDICES), metres
      - [0.0, 0.0, 0.0]
      - ...                        # 6 rows of 3

:func:`save_hand_calibration` writes it atomically (a temporary file renamed into
place: the detectors of one operator's cameras may write the same file);
:func:`load_hand_calibration` reads it (errors name the file and the key);
:func:`with_hand_calibration` puts it into a ``DetectorConfig`` where the config
does not set the value itself; :class:`HandCalibrationSaver` says when an
estimate is new enough to be written.
"""
from __future__ import annotations

import dataclasses
import datetime
import math
import os
from pathlib import Path

import numpy as np
import yaml

from anyteleop_core.config import ConfigError, read_config
from anyteleop_detection.detector import DetectorConfig, HandDetector

FILE_VERSION = 1
#: the palm length range DetectorConfig accepts (m)
PALM_LENGTH_RANGE = (0.03, 0.15)


class HandCalibrationError(ConfigError):
    """A hand calibration file is wrong; the message names the file and the key."""


@dataclasses.dataclass(frozen=True)
class HandCalibration:
    palm_length_m: float
    palm_template: np.ndarray | None = None    # (6, 3) or None (not known)
    handedness: str = ''
    operator: str = ''


def save_hand_calibration(path: str | Path, cal: HandCalibration) -> None:
    """Write ``cal`` as YAML (creates the parent directory; replaces the file atomically)."""
    lo, hi = PALM_LENGTH_RANGE
    if not lo <= cal.palm_length_m <= hi:
        raise ValueError(f'palm_length_m must be in {lo} .. {hi} m, got {cal.palm_length_m}')
    path = Path(path)
    doc = {'version': FILE_VERSION, 'operator': cal.operator, 'handedness': cal.handedness,
           'created': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
           'palm_length_m': round(float(cal.palm_length_m), 6)}
    if cal.palm_template is not None:
        doc['palm_template'] = [[round(float(v), 6) for v in row]
                                for row in np.asarray(cal.palm_template, dtype=float).reshape(6, 3)]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    tmp.write_text('# AnyTeleop operator hand calibration (anyteleop_detection.hand_calibration)\n'
                   + yaml.safe_dump(doc, sort_keys=False))
    os.replace(tmp, path)


def load_hand_calibration(path: str | Path) -> HandCalibration:
    """Read a file written by :func:`save_hand_calibration`; :class:`HandCalibrationError` on bad content."""
    r = read_config(path, HandCalibrationError, 'hand calibration file')
    version = r.integer('version')
    if version != FILE_VERSION:
        raise r.fail('version', f'must be {FILE_VERSION}, got {version}')
    lo, hi = PALM_LENGTH_RANGE
    palm = r.number('palm_length_m', minimum=lo, maximum=hi)
    rows = r.raw('palm_template', None)
    template = None
    if rows is not None:
        if not (isinstance(rows, list) and len(rows) == 6 and all(isinstance(row, list) for row in rows)):
            raise r.fail('palm_template', f'expected 6 rows of 3 numbers, got {rows!r}')
        template = np.array([r.check_vec(row, 3, f'palm_template[{i}]') for i, row in enumerate(rows)])
    cal = HandCalibration(palm_length_m=palm, palm_template=template,
                          handedness=r.string('handedness', '', choices=('', 'right', 'left')),
                          operator=r.string('operator', ''))
    r.string('created', '')
    r.finish()
    return cal


def with_hand_calibration(config: DetectorConfig, cal: HandCalibration) -> DetectorConfig:
    """``config`` with the file's palm length and palm shape where the config does not set them."""
    changes = {}
    if config.palm_length_m == 0:
        changes['palm_length_m'] = float(cal.palm_length_m)
    if not len(config.palm_template) and cal.palm_template is not None:
        changes['palm_template'] = tuple(float(v) for v in np.asarray(cal.palm_template).ravel())
    return dataclasses.replace(config, **changes)


class HandCalibrationSaver:
    """When the detector's own estimate of the hand is worth writing: the first estimate, then whenever the
    palm length moved by more than ``min_change_m`` since the last write."""

    def __init__(self, min_change_m: float = 0.001) -> None:
        self.min_change_m = min_change_m
        self.saved_palm_length_m = math.nan

    def due(self, detector: HandDetector, operator: str = '') -> HandCalibration | None:
        """The calibration to write now, or None (nothing estimated by this detector, or nothing new)."""
        c = detector.config
        if not c.estimate_hand_size or c.palm_length_m > 0:
            return None                                  # the palm length is given, not estimated here
        palm = detector.hand_size.palm_length_m()
        lo, hi = PALM_LENGTH_RANGE
        if not math.isfinite(palm) or not lo <= palm <= hi:
            return None
        if math.isfinite(self.saved_palm_length_m) and abs(palm - self.saved_palm_length_m) <= self.min_change_m:
            return None
        return HandCalibration(palm_length_m=palm, palm_template=detector.hand_size.palm_template(),
                               handedness=c.hands if c.hands in ('right', 'left') else '', operator=operator)

    def saved(self, cal: HandCalibration) -> None:
        self.saved_palm_length_m = float(cal.palm_length_m)
