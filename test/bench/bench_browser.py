#!/usr/bin/env python3
"""Benchmark of the browser operator (the web viewer's ``/operate`` page) with a real browser and real DDS.

    .venv/bin/python test/bench/bench_browser.py [--json PATH] [--window S] [--quick]

Debian's Chromium, headless with software rendering (``--disable-gpu``),
plays the shared real hand video (../shared/data/human_hand_video.mp4,
converted to Y4M, 640 px wide) as its fake camera; the page runs MediaPipe
Hands for the browser (vendored npm ``@mediapipe/hands``, CPU inference) and
streams its frames to a ``web_viewer`` process (default parameters but
``operate_operator: operator0`` and ``operate_model``), which publishes
``/operator0/browser/hand_detection``; a subscriber in this process takes them.
Per variant (``full``, ``lite``: the model; ``full_webgl``: the full model with
``operate_cpu_inference: false``, MediaPipe's WebGL inference on the software
renderer; ``--quick``: full only):

* ``browser_fps``: frames the page tracked per second over the window;
* ``browser_to_server_ms``: the frame's capture time in the page (on the
  server's clock through the page's NTP-style clock offset) -> the HandDetection
  received by this process's subscriber (so: published, plus one DDS hop),
  median / p99 over the window; ``server_publish_ms``: the same to the viewer's
  hand-off to its publisher (its own statistic);
* ``frames_lost``: frames the page sent that were not published as a
  HandDetection (rejected by the viewer or lost), over the whole run, plus
  ``page_dropped`` (frames the page did not send because the socket was
  backed up) and the viewer's rejection counts by reason.
* ``page_track_ms``: the page's time per ``hands.send`` (tracking + drawing).

Everything runs on this one machine (browser, viewer, subscriber): the load
average is recorded with every run.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import random
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 200)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
sys.path.insert(0, str(Path(__file__).resolve().parent))

import benchlib  # noqa: E402
from anyteleop_core.stats import summarize_ms  # noqa: E402
from anyteleop_ros.testing import SHARED_DATA, TopicProbe, video_to_y4m, wait_for  # noqa: E402

_spec = importlib.util.spec_from_file_location('web_conftest', REPO / 'anyteleop_web' / 'test' / 'conftest.py')
web_test = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(web_test)           # start_viewer, CHROMIUM, CHROMIUM_ARGS of the web viewer's tests
TOPIC = '/operator0/browser/hand_detection'


VARIANTS = {'full': {'operate_model': 'full'}, 'lite': {'operate_model': 'lite'},
            'full_webgl': {'operate_model': 'full', 'operate_cpu_inference': False}}


def run_variant(params: dict, y4m: Path, window: float, tmp: Path) -> dict:
    from anyteleop_msgs.msg import HandDetection
    from playwright.sync_api import sync_playwright

    from anyteleop_ros.node_common import QOS_STREAM, stamp_to_ns
    load_start = os.getloadavg()
    viewer = web_test.start_viewer(tmp, {'operate_operator': 'operator0', **params,
                                         'robots': ['robot0:ur5_allegro'], 'discover': False}, timeout=90)
    received: list[tuple[int, int, int]] = []            # (receipt ns, stamp ns, state)
    try:
        with TopicProbe('bench_browser') as probe, sync_playwright() as pw:
            probe.node.create_subscription(
                HandDetection, TOPIC,
                lambda m: received.append((time.time_ns(), stamp_to_ns(m.header.stamp), m.state)), QOS_STREAM)
            browser = pw.chromium.launch(executable_path=web_test.CHROMIUM, headless=True,
                                         args=web_test.CHROMIUM_ARGS + web_test.fake_camera(y4m))
            try:
                page = web_test.open_operate(browser.new_context(), viewer, 5, 180)
                s0, n0, t0 = web_test.page_state(page), len(received), time.monotonic()
                time.sleep(window)
                s1, n1, t1 = web_test.page_state(page), len(received), time.monotonic()
                page.evaluate("window.operateState.role = 'stopped'")      # the page stops sending
                time.sleep(0.5)
                api = json.loads(urllib.request.urlopen(viewer.url + 'api/operate', timeout=10).read())
                s2 = web_test.page_state(page)                    # all the page sent
                t_close = time.time_ns()
                page.close()
                # the viewer's lost hand for the page going away: stamped after every frame the page captured
                wait_for(lambda: any(s >= t_close for _, s, _ in received), 10, 'the lost hand of the closed page')
            finally:
                browser.close()
    finally:
        viewer.proc.stop()
    in_window = received[n0:n1]
    lat = [(r - s) * 1e-6 for r, s, state in in_window if state != HandDetection.STATE_LOST]
    # one message per accepted frame (hands: right), captured before the page closed
    published = sum(1 for _, s, _ in received if s < t_close)
    track = sorted(s1.get('trackMs', []))
    return {
        'browser_fps': (s1['processed'] - s0['processed']) / (t1 - t0),
        'browser_to_server_ms': summarize_ms(lat),
        'server_publish_ms': {'median': api['latency_ms_median'], 'p99': api['latency_ms_p99']},
        'frames_lost': int(s2['sent'] - published),
        'frames_sent': s2['sent'],
        'frames_published': published,
        'page_dropped': s1['dropped'],
        'rejected': api['rejected'],
        'detected_fraction': (s1['detected'] - s0['detected']) / max(1, s1['processed'] - s0['processed']),
        'page_track_ms': summarize_ms(track),
        'clock_rtt_ms': api['clock_rtt_ms'],
        'window_s': t1 - t0,
        'loadavg': {'start': load_start, 'end': os.getloadavg()},
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--json', default=None)
    ap.add_argument('--window', type=float, default=20.0, help='s of measurement per model')
    ap.add_argument('--quick', action='store_true', help='full model only, 10 s')
    args = ap.parse_args(argv)
    video = SHARED_DATA / 'human_hand_video.mp4'
    if not video.exists():
        print(f'{video} is absent: this benchmark needs the shared real hand video')
        return 2
    models = ['full'] if args.quick else list(VARIANTS)
    window = 10.0 if args.quick else args.window
    result = {'machine': benchlib.machine(), 'variants': {m: VARIANTS[m] for m in models}, 'window_s': window,
              'per_model': {}}
    with tempfile.TemporaryDirectory(prefix='bench_browser_') as tmp:
        y4m = Path(tmp) / 'hand.y4m'
        w, h, n = video_to_y4m(video, y4m, width=640)
        result['camera'] = {'width': w, 'height': h, 'frames': n, 'fps': 30}
        for model in models:
            r = run_variant(VARIANTS[model], y4m, window, Path(tmp))
            result['per_model'][model] = r
            lat = r['browser_to_server_ms']
            print(f'{model}: browser_fps {r["browser_fps"]:.1f}, browser_to_server_ms median / p99 '
                  f'{lat["median"]} / {lat["p99"]}, frames_lost {r["frames_lost"]} of {r["frames_sent"]}, '
                  f'page track median {r["page_track_ms"]["median"]} ms, load {r["loadavg"]}')
    for key in ('browser_fps', 'browser_to_server_ms', 'frames_lost'):
        result[key] = {m: result['per_model'][m][key] for m in models}
    benchlib.write_json(args.json, result)
    return 0


if __name__ == '__main__':
    sys.exit(main())
