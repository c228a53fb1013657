"""Helpers for graph-level tests: real node processes, real DDS, waits with timeouts.

The root ``conftest.py`` gives every pytest run a random ``ROS_DOMAIN_ID`` and
loopback-only discovery (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``); child
processes inherit both.

    with NodeProcess('anyteleop_detection', 'camera_driver',
                     ros_args=['-p', 'source:=video']) as cam:
        probe = TopicProbe()                        # an rclpy node in the test process
        probe.subscribe('/cam0/color/image_raw', Image)
        wait_for(lambda: probe.count('/cam0/color/image_raw') >= 10, 20, 'images', cam)
"""
from __future__ import annotations

import collections
import os
import signal as _signal
import threading
import time
from pathlib import Path
from typing import Callable, Sequence

from anyteleop_core import executables, process

REPO_ROOT = Path(__file__).resolve().parents[2]
SHARED_DATA = Path(os.environ.get('ANYTELEOP_SHARED_DATA', REPO_ROOT.parent / 'shared' / 'data'))


def shared_data(name: str) -> Path:
    """Path of a file of ../shared/data; pytest.skip naming it when absent."""
    path = SHARED_DATA / name
    if not path.exists():
        import pytest
        pytest.skip(f'shared data file {path} is absent (tests read ../shared/data; not in this checkout)')
    return path


def video_to_y4m(src: Path, dst: Path, width: int = 640, max_frames: int | None = None) -> tuple[int, int, int]:
    """A video file -> an uncompressed Y4M (I420) file Chromium's fake camera plays
    (``--use-file-for-fake-video-capture=<dst>``), scaled to ``width`` (even sizes); (width, height, frames)."""
    import cv2
    import numpy as np
    cap = cv2.VideoCapture(str(src))
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    n = 0
    w = h = 0
    try:
        with open(dst, 'wb') as out:
            while max_frames is None or n < max_frames:
                ok, bgr = cap.read()
                if not ok:
                    break
                if not n:
                    w = width - width % 2
                    h = int(round(bgr.shape[0] * w / bgr.shape[1])) // 2 * 2
                    out.write(f'YUV4MPEG2 W{w} H{h} F{int(round(fps))}:1 Ip A1:1 C420jpeg\n'.encode())
                small = cv2.resize(bgr, (w, h), interpolation=cv2.INTER_AREA)
                out.write(b'FRAME\n')
                out.write(np.ascontiguousarray(cv2.cvtColor(small, cv2.COLOR_BGR2YUV_I420)).tobytes())
                n += 1
    finally:
        cap.release()
    if not n:
        raise ValueError(f'{src}: no frames could be read')
    return w, h, n


class NodeProcess:
    """One node executable in its own process (tied to the test process).

    Output is collected line by line in a thread; ``lines()`` returns it.
    """

    def __init__(self, package: str, executable: str, args: Sequence[str] = (),
                 ros_args: Sequence[str] = (), env: dict | None = None, name: str | None = None):
        argv = executables.resolve(package, executable) + list(args)
        if ros_args:
            argv += ['--ros-args', *ros_args]
        self.argv = argv
        self.name = name or executable
        full_env = dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')
        full_env.update(env or {})
        self.proc = process.spawn(argv, env=full_env)
        self._lines: collections.deque[str] = collections.deque(maxlen=5000)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self._lines.append(line.rstrip('\n'))

    def lines(self) -> list[str]:
        return list(self._lines)

    def output(self, last: int = 60) -> str:
        return '\n'.join(self.lines()[-last:])

    def alive(self) -> bool:
        return self.proc.poll() is None

    def signal(self, sig: int) -> None:
        process.signal_group(self.proc, sig)

    def stop(self, timeout: float = 10.0, sig: int = _signal.SIGINT) -> int:
        code = process.stop(self.proc, timeout=timeout, first=sig)
        self._reader.join(timeout=2)
        return code

    def wait(self, timeout: float) -> int:
        code = self.proc.wait(timeout=timeout)
        self._reader.join(timeout=2)
        return code

    def __enter__(self) -> 'NodeProcess':
        return self

    def __exit__(self, *exc) -> None:
        if self.alive():
            self.stop()


def wait_for(predicate: Callable[[], bool], timeout: float, what: str = 'condition',
             *procs: NodeProcess, interval: float = 0.05) -> None:
    """Poll predicate until true; on timeout raise AssertionError with the processes' output."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        for p in procs:
            if not p.alive():
                raise AssertionError(f'{p.name} exited with {p.proc.returncode} while waiting for '
                                     f'{what}:\n{p.output()}')
        time.sleep(interval)
    out = '\n'.join(f'--- {p.name} ---\n{p.output()}' for p in procs)
    raise AssertionError(f'timed out after {timeout:.0f} s waiting for {what}\n{out}')


class TopicProbe:
    """An rclpy node spun in a background thread that records messages per topic.

    Initialises rclpy in the test process if needed; ``close()`` shuts it down.
    """

    def __init__(self, name: str = 'test_probe') -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self._rclpy = rclpy
        self._own_context = not rclpy.ok()
        if self._own_context:
            rclpy.init()
        self.node = rclpy.create_node(f'{name}_{os.getpid()}')
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(self.node)
        self._lock = threading.Lock()
        self.messages: dict[str, list] = collections.defaultdict(list)
        self.stamps: dict[str, list[float]] = collections.defaultdict(list)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop and self._rclpy.ok():
            self._executor.spin_once(timeout_sec=0.05)

    def subscribe(self, topic: str, msg_type, qos=None, keep: int = 100000) -> None:
        from anyteleop_ros.node_common import QOS_STREAM

        def cb(msg, topic=topic):
            with self._lock:
                lst = self.messages[topic]
                lst.append(msg)
                self.stamps[topic].append(time.monotonic())
                if len(lst) > keep:
                    del lst[0]
                    del self.stamps[topic][0]
        self.node.create_subscription(msg_type, topic, cb, qos or QOS_STREAM)

    def publisher(self, topic: str, msg_type, qos=None):
        from anyteleop_ros.node_common import QOS_STREAM
        return self.node.create_publisher(msg_type, topic, qos or QOS_STREAM)

    def count(self, topic: str) -> int:
        with self._lock:
            return len(self.messages[topic])

    def last(self, topic: str):
        with self._lock:
            lst = self.messages[topic]
            return lst[-1] if lst else None

    def get(self, topic: str) -> list:
        with self._lock:
            return list(self.messages[topic])

    def wait_for_subscribers(self, topic: str, n: int = 1, timeout: float = 15.0) -> None:
        wait_for(lambda: self.node.count_subscribers(topic) >= n, timeout, f'{n} subscriber(s) on {topic}')

    def wait_for_publishers(self, topic: str, n: int = 1, timeout: float = 15.0) -> None:
        wait_for(lambda: self.node.count_publishers(topic) >= n, timeout, f'{n} publisher(s) on {topic}')

    def call_trigger(self, service: str, timeout: float = 10.0):
        from std_srvs.srv import Trigger
        client = self.node.create_client(Trigger, service)
        if not client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f'service {service} not available after {timeout} s')
        future = client.call_async(Trigger.Request())
        wait_for(future.done, timeout, f'reply of {service}')
        return future.result()

    def close(self) -> None:
        self._stop = True
        self._thread.join(timeout=2)
        self._executor.remove_node(self.node)
        self.node.destroy_node()
        if self._own_context and self._rclpy.ok():
            self._rclpy.try_shutdown()

    def __enter__(self) -> 'TopicProbe':
        return self

    def __exit__(self, *exc) -> None:
        self.close()
