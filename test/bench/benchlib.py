"""What every benchmark records (../shared/notes/benchmarks.md): the machine, package versions,
the git commit; and how it writes its JSON. Import from a bench script with
``sys.path.insert(0, str(Path(__file__).parent))`` then ``import benchlib``."""
from __future__ import annotations

import contextlib
import json
import os
import platform
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DEFAULT_PACKAGES = ('numpy', 'ros-jazzy-rclpy', 'mediapipe', 'opencv-python-headless', 'pin', 'coal', 'proxsuite',
                    'ruckig', 'pybullet', 'meshcat')


@contextlib.contextmanager
def cpu_burners(n: int):
    """``n`` busy processes (killed, by their pid, on exit)."""
    procs = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(n)]
    try:
        yield procs
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()


def git_commit() -> str:
    """The checkout's HEAD commit ('unknown' without git)."""
    try:
        out = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=REPO, capture_output=True, text=True).stdout.strip()
    except OSError:
        out = ''
    return out or 'unknown'


def git_dirty(*paths: str) -> bool:
    out = subprocess.run(['git', 'status', '--porcelain', '--', *paths], cwd=REPO, capture_output=True, text=True)
    return bool(out.stdout.strip())


def versions(packages=DEFAULT_PACKAGES) -> dict[str, str]:
    out = {}
    for pkg in packages:
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = 'not installed'
    return out


def host() -> dict:
    """The processor, its core count and the Python version."""
    return {'processor': platform.processor() or platform.machine(), 'cpu_count': os.cpu_count(),
            'python': platform.python_version()}


def machine(packages=DEFAULT_PACKAGES, dirty_paths: tuple[str, ...] = ()) -> dict:
    """The machine and software a benchmark ran on."""
    info = {**host(), 'versions': versions(packages), 'git_commit': git_commit(), 'loadavg_start': os.getloadavg()}
    if dirty_paths:
        info['git_dirty'] = git_dirty(*dirty_paths)
    return info


def write_json(path: str | Path | None, result: dict) -> None:
    if path:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(result, indent=2, default=float))
        print(f'wrote {path}')
