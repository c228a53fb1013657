"""Fixtures of the web viewer tests: a real viewer process, a real headless Chromium, artifacts.

Screenshots go to ``$ANYTELEOP_ARTIFACTS/web`` (default ``/tmp/artifacts/web``).
"""
from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import pytest
import yaml

from anyteleop_ros.testing import NodeProcess, wait_for

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = os.environ.get('ANYTELEOP_CHROMIUM', '/usr/bin/chromium')
CHROMIUM_ARGS = ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
                 '--disable-sync', '--no-first-run', '--disable-dev-shm-usage']
URL_LINE = re.compile(r'web viewer at (http://\S+/)')


@pytest.fixture(scope='session')
def artifacts() -> Path:
    d = Path(os.environ.get('ANYTELEOP_ARTIFACTS', '/tmp/artifacts')) / 'web'
    d.mkdir(parents=True, exist_ok=True)
    return d


@pytest.fixture(scope='module')
def browser():
    """A real headless Chromium (Debian's, driven by Playwright)."""
    if not Path(CHROMIUM).exists() and not shutil.which('chromium'):
        pytest.skip(f'chromium not installed ({CHROMIUM}); scripts/setup.sh installs it')
    from playwright.sync_api import sync_playwright
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM if Path(CHROMIUM).exists() else shutil.which('chromium'),
                               headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


def fake_camera(video: Path) -> list[str]:
    """Chromium flags: a camera that plays ``video`` (Y4M or MJPEG), allowed without asking."""
    return ['--use-fake-device-for-media-stream', '--use-fake-ui-for-media-stream',
            f'--use-file-for-fake-video-capture={video}']


def page_state(page) -> dict:
    """``window.operateState`` of an ``/operate`` page (role, frames processed / detected / sent, ...)."""
    return json.loads(page.evaluate('JSON.stringify(window.operateState || {})'))


def open_operate(ctx, viewer: 'Viewer', min_detected: int, timeout: float):
    """``/operate`` of ``viewer`` in a new page of the Playwright context ``ctx`` (camera allowed), once it
    has tracked the hand in ``min_detected`` frames."""
    ctx.grant_permissions(['camera'], origin=viewer.url.rstrip('/'))
    page = ctx.new_page()
    page.goto(viewer.url + 'operate')
    wait_for(lambda: page_state(page).get('detected', 0) >= min_detected, timeout, 'the page tracking the hand',
             viewer.proc)
    return page


class Viewer:
    """A running ``web_viewer`` process and its URL."""

    def __init__(self, proc: NodeProcess, url: str) -> None:
        self.proc = proc
        self.url = url
        self.port = int(url.rsplit(':', 1)[1].strip('/'))

    def log_has(self, text: str) -> bool:
        return any(text in line for line in self.proc.lines())


def start_viewer(tmp_path: Path, params: dict, name: str = 'web_viewer', timeout: float = 60.0) -> Viewer:
    """Start the node with config/nodes/web_viewer.yaml then ``params`` (port 0 unless given)."""
    p = {'port': 0}
    p.update(params)
    pfile = tmp_path / f'{name}_params.yaml'
    pfile.write_text(yaml.safe_dump({'/**': {'ros__parameters': p}}))
    proc = NodeProcess('anyteleop_web', 'web_viewer', name=name,
                       ros_args=['-r', f'__node:={name}', '--params-file', str(REPO / 'config/nodes/web_viewer.yaml'),
                                 '--params-file', str(pfile)])
    url: list[str] = []

    def ready() -> bool:
        for line in proc.lines():
            m = URL_LINE.search(line)
            if m:
                url.append(m.group(1))
                return True
        return False
    try:
        wait_for(ready, timeout, 'the viewer URL in the log', proc)
    except AssertionError:
        proc.stop()
        raise
    return Viewer(proc, url[0])


@pytest.fixture(scope='session')
def viewer_factory():
    """``viewer_factory(tmp_path, params, name=...)`` starts a viewer process (stop it yourself)."""
    return start_viewer
