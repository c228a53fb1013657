"""The browser operator of ``/operate``: what a page sends, checked, and turned into detector results (no rclpy).

The page runs MediaPipe Hands for the browser (npm ``@mediapipe/hands``) on
the browser's camera and sends, per frame, one JSON message over the
``/ws/operate`` WebSocket::

    {"type": "frame", "seq": 17, "capture_ms": 1765938000123.4, "width": 640, "height": 480,
     "hands": [{"landmarks": [63 numbers], "world": [63 numbers], "label": "Left", "score": 0.97}]}

``landmarks``: MediaPipe's 21 image landmarks (x, y normalised to the image
size, z relative), ``world``: its 21 metric landmarks (m), ``label``: its
handedness label of an unmirrored frame (``selfieMode`` off), ``capture_ms``:
the frame's capture time on the page's clock (ms since the epoch,
``performance.timeOrigin + performance.now()``). The server pings the page
(NTP-style, :class:`ClockSync`) to put that stamp on its own clock.

Every frame is checked before anything uses it; a frame that fails a check
is dropped and counted under its reason (``BrowserOperator.rejected``):

=====================  =======================================================================
reason                 input
=====================  =======================================================================
``too_large``          a message longer than ``MAX_MESSAGE_BYTES``
``not_json``           not JSON, or JSON with ``NaN`` / ``Infinity`` constants
``bad_message``        not an object, an unknown ``type``, a missing or mistyped field
``rate_limited``       more frames than ``max_rate_hz`` (token bucket of ``burst`` frames)
``not_driver``         a frame from a page that does not hold the operator slot
``too_many_hands``     more than ``MAX_HANDS`` hands
``wrong_length``       ``landmarks`` or ``world`` not 63 numbers
``non_finite``         NaN, inf or null in a number (``JSON.stringify`` turns NaN into null)
``bad_image_size``     width or height not an integer in [``MIN_IMAGE_SIDE``, ``MAX_IMAGE_SIDE``]
``absurd_value``       an image landmark further than one image size outside the frame, a
                       metric landmark further than ``MAX_WORLD_M`` from MediaPipe's origin,
                       a score outside [0, 1], a hand smaller than ``MIN_HAND_M``
``bad_handedness``     a label other than ``Left`` / ``Right``
``no_clock``           a frame before the first clock sample (the page's clock is not known)
``stamp_in_past``      captured more than ``max_age_s`` before now (server clock)
``stamp_in_future``    captured after now by more than ``anyteleop_core.timing.FUTURE_TOLERANCE_S``
``out_of_order``       a capture stamp not newer than the last accepted one
``processing_error``   the detector's pipeline raised on the frame (kept running)
``slow_pong``          a pong more than ``max_rtt_ms`` after its ping: no clock sample (a busy page)
=====================  =======================================================================

Accepted frames become :class:`anyteleop_detection.detector.HandResult` through
the detector's own pipeline (:meth:`HandDetector.assemble`: wrist frame,
RGB-only wrist pose from the metric landmarks, shape, confidence, tracking,
filter) with intrinsics from a stated horizontal field of view
(:meth:`CameraIntrinsics.from_fov`), so the node publishes the same
``HandDetection`` a camera + detector pair does.

Driving is a privilege (:class:`OperatorSlot`): one page at a time holds the
slot, a second page watches; where the viewer is not loopback-only the slot
needs an access token; the slot is released when its page goes away.
"""
from __future__ import annotations

import collections
import dataclasses
import itertools
import json
import math
import threading
from typing import Any, Callable

import numpy as np

from anyteleop_core.hand import NUM_KEYPOINTS, palm_length
from anyteleop_core.stats import RejectionCounter, RollingStats
from anyteleop_core.timing import FUTURE_TOLERANCE_S, StampOrder
from anyteleop_detection.camera_model import CameraIntrinsics
from anyteleop_detection.detector import HandDetector, HandResult
from anyteleop_detection.mediapipe_hands import RawHand, anatomical_handedness
from anyteleop_detection.ros_convert import FrameRejected

MAX_MESSAGE_BYTES = 32_768
MAX_HANDS = 2
MIN_IMAGE_SIDE = 16
MAX_IMAGE_SIDE = 4096
#: metric landmarks are within this distance (m) of MediaPipe's origin (near the hand centre) on any axis
MAX_WORLD_M = 0.3
#: a hand whose wrist-to-middle-MCP distance is below this (m) is not a hand
MIN_HAND_M = 0.02
#: image landmarks (normalised) may lie at most one image size outside the frame
IMAGE_MARGIN = 1.0
LABELS = ('Left', 'Right')


@dataclasses.dataclass(frozen=True)
class OperateConfig:
    max_rate_hz: float = 60.0           # frames per second a page may send (token bucket)
    burst: int = 10                     # frames above the rate it may send at once
    max_age_s: float = 0.5              # older frames (server clock) are stale
    future_s: float = FUTURE_TOLERANCE_S
    hfov_deg: float = 60.0              # the browser camera's horizontal field of view
    ping_window: int = 20               # clock samples kept; the offset is the lowest-RTT one's
    max_rtt_ms: float = 2000.0          # slower pings are not clock samples
    require_token: bool = False         # the viewer is not loopback-only: driving needs the access token

    def __post_init__(self) -> None:
        if not self.max_rate_hz > 0 or self.burst < 1:
            raise ValueError(f'max_rate_hz must be > 0 and burst >= 1, got {self.max_rate_hz}, {self.burst}')
        if not self.max_age_s > 0:
            raise ValueError(f'max_age_s must be > 0, got {self.max_age_s}')
        if not 10.0 <= self.hfov_deg <= 170.0:
            raise ValueError(f'hfov_deg must be in [10, 170], got {self.hfov_deg}')


@dataclasses.dataclass
class BrowserHand:
    landmarks: np.ndarray              # (21, 3) MediaPipe's normalised image landmarks (x, y in [0, 1])
    world: np.ndarray                  # (21, 3) m
    label: str                         # MediaPipe's label of an unmirrored frame
    score: float


@dataclasses.dataclass
class BrowserFrame:
    seq: int
    capture_ms: float                  # the page's clock
    width: int
    height: int
    hands: list[BrowserHand]


# --------------------------------------------------------------------------- parsing

def no_json_constants(name: str) -> None:
    """``json.loads(..., parse_constant=no_json_constants)``: NaN / Infinity literals are not JSON."""
    raise ValueError(f'{name} is not JSON')


def decode_message(text: str | bytes) -> dict:
    """One WebSocket message -> a JSON object (FrameRejected ``too_large``, ``not_json``, ``bad_message``)."""
    if len(text) > MAX_MESSAGE_BYTES:
        raise FrameRejected('too_large', f'{len(text)} bytes > {MAX_MESSAGE_BYTES}')
    try:
        msg = json.loads(text, parse_constant=no_json_constants)
    except (ValueError, UnicodeDecodeError) as e:
        raise FrameRejected('not_json', str(e)[:80]) from None
    if not isinstance(msg, dict):
        raise FrameRejected('bad_message', f'a JSON {type(msg).__name__}, not an object')
    return msg


def _number(msg: dict, key: str) -> float:
    v = msg.get(key)
    if v is None and key in msg:
        raise FrameRejected('non_finite', f'{key} is null')
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise FrameRejected('bad_message', f'{key} is {type(v).__name__}, not a number')
    if not math.isfinite(v):
        raise FrameRejected('non_finite', f'{key} = {v}')
    return float(v)


def _points(hand: dict, key: str) -> np.ndarray:
    v = hand.get(key)
    if not isinstance(v, list):
        raise FrameRejected('bad_message', f'{key} is {type(v).__name__}, not a list')
    if len(v) != 3 * NUM_KEYPOINTS:
        raise FrameRejected('wrong_length', f'{key} has {len(v)} numbers, not {3 * NUM_KEYPOINTS}')
    if any(isinstance(x, (bool, str, list, dict)) for x in v):
        raise FrameRejected('bad_message', f'{key} holds something that is not a number')
    a = np.array(v, dtype=float)                 # null -> NaN
    if not np.all(np.isfinite(a)):
        raise FrameRejected('non_finite', f'{key}: {int(np.sum(~np.isfinite(a)))} values are NaN, inf or null')
    return a.reshape(NUM_KEYPOINTS, 3)


def parse_frame(msg: dict) -> BrowserFrame:
    """A ``frame`` message -> BrowserFrame; FrameRejected (reason, detail) on anything wrong (module doc)."""
    seq = msg.get('seq')
    if isinstance(seq, bool) or not isinstance(seq, int):
        raise FrameRejected('bad_message', 'seq is not an integer')
    capture_ms = _number(msg, 'capture_ms')
    size = []
    for key in ('width', 'height'):
        v = _number(msg, key)
        if v != int(v) or not MIN_IMAGE_SIDE <= v <= MAX_IMAGE_SIDE:
            raise FrameRejected('bad_image_size',
                                f'{key} {v} is not an integer in [{MIN_IMAGE_SIDE}, {MAX_IMAGE_SIDE}]')
        size.append(int(v))
    hands_in = msg.get('hands')
    if not isinstance(hands_in, list):
        raise FrameRejected('bad_message', 'hands is not a list')
    if len(hands_in) > MAX_HANDS:
        raise FrameRejected('too_many_hands', f'{len(hands_in)} hands > {MAX_HANDS}')
    hands = []
    for h in hands_in:
        if not isinstance(h, dict):
            raise FrameRejected('bad_message', 'a hand is not an object')
        lm, world = _points(h, 'landmarks'), _points(h, 'world')
        score = _number(h, 'score')
        label = h.get('label')
        if label not in LABELS:
            raise FrameRejected('bad_handedness', f'label {str(label)[:20]!r} is not Left/Right')
        if not 0.0 <= score <= 1.0:
            raise FrameRejected('absurd_value', f'score {score} is not in [0, 1]')
        if np.any(lm[:, :2] < -IMAGE_MARGIN) or np.any(lm[:, :2] > 1.0 + IMAGE_MARGIN):
            raise FrameRejected('absurd_value', 'an image landmark is more than one image size outside the frame')
        if np.any(np.abs(lm[:, 2]) > 1.0 + IMAGE_MARGIN):
            raise FrameRejected('absurd_value', 'a relative landmark depth is beyond one image width')
        if np.any(np.abs(world) > MAX_WORLD_M):
            raise FrameRejected('absurd_value', f'a metric landmark is more than {MAX_WORLD_M} m from the hand')
        if not palm_length(world) >= MIN_HAND_M:
            raise FrameRejected('absurd_value', f'the hand is smaller than {MIN_HAND_M} m (wrist to middle MCP)')
        hands.append(BrowserHand(lm, world, label, score))
    return BrowserFrame(seq, capture_ms, size[0], size[1], hands)


def raw_hands(frame: BrowserFrame) -> list[RawHand]:
    """The page's hands as the detector's RawHand (pixels, corner origin; anatomical handedness)."""
    w, h = frame.width, frame.height
    return [RawHand(image_points=hand.landmarks[:, :2] * (w, h), image_depth=hand.landmarks[:, 2] * w,
                    world_points=hand.world, handedness=anatomical_handedness(hand.label, False),
                    handedness_score=hand.score, mediapipe_label=hand.label) for hand in frame.hands]


# --------------------------------------------------------------------------- clock, rate, slot

class ClockSync:
    """The page's clock relative to the server's from NTP-style pings.

    The server sends ``{"type": "ping", "id", "server_ms"}``; the page answers at
    once ``{"type": "pong", "id", "browser_ms"}``. With t0 / t1 the server's send /
    receive times, the page's clock read ``browser_ms`` at about (t0 + t1) / 2:
    offset = browser_ms - (t0 + t1) / 2, uncertain by RTT / 2. The offset in use is
    that of the lowest-RTT sample of the last ``window``.
    """

    def __init__(self, window: int = 20, max_rtt_ms: float = 2000.0, max_pending: int = 32) -> None:
        self.max_rtt_ms = max_rtt_ms
        self.max_pending = max_pending
        self._ids = itertools.count(1)
        self._pending: collections.OrderedDict[int, float] = collections.OrderedDict()
        self._samples: collections.deque[tuple[float, float]] = collections.deque(maxlen=window)

    def ping(self, now_ms: float) -> dict:
        i = next(self._ids)
        self._pending[i] = now_ms
        while len(self._pending) > self.max_pending:
            self._pending.popitem(last=False)
        return {'type': 'ping', 'id': i, 'server_ms': now_ms}

    def pong(self, msg: dict, now_ms: float) -> None:
        """Take a pong; FrameRejected ``bad_message`` (no such ping), ``non_finite``, ``slow_pong`` (not a sample)."""
        i = msg.get('id')
        if isinstance(i, bool) or not isinstance(i, int) or i not in self._pending:
            raise FrameRejected('bad_message', f'pong of an unknown ping {str(i)[:20]}')
        browser_ms = _number(msg, 'browser_ms')
        t0 = self._pending.pop(i)
        rtt = now_ms - t0
        if not 0.0 <= rtt <= self.max_rtt_ms:
            raise FrameRejected('slow_pong', f'ping round trip {rtt:.0f} ms > {self.max_rtt_ms:.0f} ms')
        self._samples.append((rtt, browser_ms - (t0 + now_ms) / 2.0))

    @property
    def known(self) -> bool:
        return bool(self._samples)

    @property
    def offset_ms(self) -> float:
        """page clock - server clock (ms); NaN before the first sample."""
        return min(self._samples)[1] if self._samples else math.nan

    @property
    def rtt_ms(self) -> float:
        return min(self._samples)[0] if self._samples else math.nan

    def to_server_ms(self, browser_ms: float) -> float:
        return browser_ms - self.offset_ms


class TokenBucket:
    """At most ``rate`` events per second on average, ``burst`` at once."""

    def __init__(self, rate: float, burst: int) -> None:
        self.rate = float(rate)
        self.burst = float(burst)
        self._tokens = float(burst)
        self._t: float | None = None

    def allow(self, now_s: float) -> bool:
        if self._t is not None:
            self._tokens = min(self.burst, self._tokens + max(0.0, now_s - self._t) * self.rate)
        self._t = now_s
        if self._tokens >= 1.0 - 1e-9:          # (float steps of exactly 1 / rate)
            self._tokens -= 1.0
            return True
        return False


class OperatorSlot:
    """Who drives: one page at a time; with ``require_token`` only a page that presented the access token."""

    def __init__(self, require_token: bool = False) -> None:
        self.require_token = require_token
        self.holder: int | None = None

    def claim(self, client: int, has_token: bool) -> tuple[bool, str]:
        """(granted, why) for page ``client``."""
        if self.require_token and not has_token:
            return False, ('this viewer is not loopback-only: driving needs its access_token '
                           '(set access_token and open the page with ?token=...)')
        if self.holder is not None and self.holder != client:
            return False, f'page {self.holder} drives; this page watches'
        self.holder = client
        return True, 'driving'

    def release(self, client: int) -> bool:
        """True if ``client`` held the slot (now free)."""
        if self.holder == client:
            self.holder = None
            return True
        return False


# --------------------------------------------------------------------------- the operator

@dataclasses.dataclass
class Accepted:
    """An accepted frame: the detector's results, stamped on the server clock."""
    results: list[HandResult]
    stamp_s: float                     # capture time, server clock (s since the epoch)
    seq: int


class BrowserOperator:
    """The pages of one operator slot: clock per page, slot, checks, the detector's pipeline.

    ``publish(accepted)`` is called for every accepted frame (the node turns it
    into HandDetection messages), ``released()`` when the driving page goes
    away (the node publishes a lost hand: the robot holds). The server calls
    :meth:`connect`, :meth:`message` (``frame``, ``pong``, ``claim``), :meth:`ping`,
    :meth:`disconnect` (one thread). ``clock()`` is the server's wall clock in seconds.
    """

    def __init__(self, config: OperateConfig, detector: HandDetector, publish: Callable[[Accepted], None],
                 released: Callable[[], None], clock: Callable[[], float]) -> None:
        self.config = config
        self.detector = detector
        self._publish = publish
        self._released = released
        self._clock = clock
        self.slot = OperatorSlot(config.require_token)
        self._clocks: dict[int, ClockSync] = {}
        self._buckets: dict[int, TokenBucket] = {}
        self._has_token: dict[int, bool] = {}
        self._order = StampOrder(config.future_s, strict=True)
        self._intrinsics: dict[tuple[int, int], CameraIntrinsics] = {}
        self.rejected = RejectionCounter()
        self.accepted = 0
        self.latency_ms = RollingStats(600)          # capture (server clock) -> handed to publish
        self.last_reject = ''
        self._lock = threading.Lock()        # the server thread calls, the node's thread reads status()

    # ------------------------------------------------------------------ pages
    def connect(self, client: int, has_token: bool) -> dict:
        """A page opened: its role (``driver`` or ``watcher``) and why."""
        with self._lock:
            return self._connect(client, has_token)

    def _connect(self, client: int, has_token: bool) -> dict:
        self._clocks[client] = ClockSync(self.config.ping_window, self.config.max_rtt_ms)
        self._buckets[client] = TokenBucket(self.config.max_rate_hz, self.config.burst)
        self._has_token[client] = has_token
        return self._role(client, *self.slot.claim(client, has_token))

    def _role(self, client: int, granted: bool, why: str) -> dict:
        if granted:
            self._order.forget()              # a new page's stamps start afresh
        return {'type': 'role', 'role': 'driver' if granted else 'watcher', 'message': why, 'client': client}

    def disconnect(self, client: int) -> None:
        with self._lock:
            self._clocks.pop(client, None)
            self._buckets.pop(client, None)
            self._has_token.pop(client, None)
            if self.slot.release(client):
                self._released()

    def ping(self, client: int) -> dict | None:
        with self._lock:
            c = self._clocks.get(client)
            return c.ping(self._clock() * 1e3) if c is not None else None

    # ------------------------------------------------------------------ messages
    def message(self, client: int, text: str | bytes) -> dict | None:
        """One message of page ``client``; the reply to send back, if any. Never raises on bad input."""
        with self._lock:
            try:
                return self._message(client, text)
            except FrameRejected as e:
                self.rejected.reject(e.reason)
                self.last_reject = str(e)
            except Exception as e:  # noqa: BLE001 - one bad frame never stops the operator
                self.rejected.reject('processing_error')
                self.last_reject = f'processing_error: {type(e).__name__}: {e}'
            return None

    def _message(self, client: int, text: str | bytes) -> dict | None:
        now_s = self._clock()
        msg = decode_message(text)
        kind = msg.get('type')
        if kind == 'pong':
            if client in self._clocks:
                self._clocks[client].pong(msg, now_s * 1e3)
            return None
        if kind == 'claim':                   # a watching page asks to drive (the slot may be free now)
            return self._role(client, *self.slot.claim(client, self._has_token.get(client, False)))
        if kind != 'frame':
            raise FrameRejected('bad_message', f'unknown type {str(kind)[:20]!r}')
        bucket = self._buckets.get(client)
        if bucket is None or not bucket.allow(now_s):
            raise FrameRejected('rate_limited', f'more than {self.config.max_rate_hz:g} frames/s')
        if self.slot.holder != client:
            raise FrameRejected('not_driver', f'page {client} does not hold the operator slot')
        frame = parse_frame(msg)
        clock = self._clocks[client]
        if not clock.known:
            raise FrameRejected('no_clock', 'no clock sample of this page yet')
        stamp_s = clock.to_server_ms(frame.capture_ms) * 1e-3
        if stamp_s < now_s - self.config.max_age_s:
            raise FrameRejected('stamp_in_past', f'captured {now_s - stamp_s:.3f} s ago (> {self.config.max_age_s} s)')
        order = self._order.reason(stamp_s, now_s)
        if order is not None:
            raise FrameRejected(*order)
        self._order.accept(stamp_s)
        size = (frame.width, frame.height)
        intr = self._intrinsics.get(size)
        if intr is None:
            intr = self._intrinsics[size] = CameraIntrinsics.from_fov(frame.width, frame.height, self.config.hfov_deg)
        results = self.detector.assemble(raw_hands(frame), stamp_s, size, intr)
        self.accepted += 1
        self._publish(Accepted(results, stamp_s, frame.seq))
        self.latency_ms.add((self._clock() - stamp_s) * 1e3)
        return {'type': 'ack', 'seq': frame.seq} if frame.seq % 30 == 0 else None

    # ------------------------------------------------------------------ status
    def status(self) -> dict[str, Any]:
        with self._lock:
            return self._status()

    def _status(self) -> dict[str, Any]:
        lat = self.latency_ms.summary()
        holder = self.slot.holder
        clock = self._clocks.get(holder) if holder is not None else None
        return {'driver': holder, 'pages': len(self._clocks), 'accepted': self.accepted,
                'rejected': dict(self.rejected.by_reason), 'last_reject': self.last_reject,
                'latency_ms_median': lat['median'], 'latency_ms_p99': lat['p99'],
                'clock_offset_ms': None if clock is None or not clock.known else round(clock.offset_ms, 2),
                'clock_rtt_ms': None if clock is None or not clock.known else round(clock.rtt_ms, 2)}
