#!/usr/bin/env python3
"""Vendor MediaPipe Hands for the browser (npm ``@mediapipe/hands``) into the web viewer's static files.

    python3 scripts/vendor_mediapipe_hands.py [--dest DIR] [--force]

Fetches the pinned package from the npm registry (``npm pack``; without npm,
the registry's tarball over HTTPS), checks its sha512 integrity against the
pinned value, and extracts the files a page needs (``hands.js``, the SIMD and
non-SIMD WASM with their loaders, ``hands.binarypb``, the two hand landmark
models and the packed assets holding the palm detector) into
``anyteleop_web/anyteleop_web/static/vendor/mediapipe_hands/`` (served by the
viewer under ``/assets/vendor/mediapipe_hands/``; not committed to git).
A ``VERSION`` file there records what was installed; a second run with it in
place does nothing. The viewer never fetches anything from a CDN.
"""
from __future__ import annotations

import argparse
import base64
import hashlib
import io
import shutil
import subprocess
import sys
import tarfile
import tempfile
import urllib.request
from pathlib import Path

PACKAGE = '@mediapipe/hands'
VERSION = '0.4.1675469240'
INTEGRITY = 'sha512-GxoZvL1mmhJxFxjuyj7vnC++JIuInGznHBin5c7ZSq/RbcnGyfEcJrkM/bMu5K1Mz/2Ko+vEX6/+wewmEHPrHg=='
TARBALL_URL = f'https://registry.npmjs.org/{PACKAGE}/-/hands-{VERSION}.tgz'
FILES = ('hands.js', 'hands.binarypb', 'hand_landmark_full.tflite', 'hand_landmark_lite.tflite',
         'hands_solution_packed_assets_loader.js', 'hands_solution_packed_assets.data',
         'hands_solution_simd_wasm_bin.js', 'hands_solution_simd_wasm_bin.wasm', 'hands_solution_simd_wasm_bin.data',
         'hands_solution_wasm_bin.js', 'hands_solution_wasm_bin.wasm', 'package.json')
ROOT = Path(__file__).resolve().parents[1]
DEST = ROOT / 'anyteleop_web' / 'anyteleop_web' / 'static' / 'vendor' / 'mediapipe_hands'
STAMP = f'{PACKAGE}@{VERSION} {INTEGRITY}'


def integrity_of(data: bytes) -> str:
    return 'sha512-' + base64.b64encode(hashlib.sha512(data).digest()).decode()


def fetch_tarball() -> bytes:
    npm = shutil.which('npm')
    if npm:
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run([npm, 'pack', '--silent', f'{PACKAGE}@{VERSION}'], cwd=tmp, check=True,
                           stdout=subprocess.DEVNULL)
            tgz = next(Path(tmp).glob('*.tgz'))
            return tgz.read_bytes()
    with urllib.request.urlopen(TARBALL_URL, timeout=120) as r:     # the npm registry, not a CDN
        return r.read()


def installed(dest: Path) -> bool:
    v = dest / 'VERSION'
    return v.is_file() and v.read_text().strip() == STAMP and all((dest / f).is_file() for f in FILES)


def vendor(dest: Path = DEST, force: bool = False) -> bool:
    """Install the files into ``dest``; False if they were there already."""
    if installed(dest) and not force:
        return False
    data = fetch_tarball()
    got = integrity_of(data)
    if got != INTEGRITY:
        raise SystemExit(f'{PACKAGE}@{VERSION}: integrity {got} is not the pinned {INTEGRITY}')
    tmp = dest.with_name(dest.name + '.partial')
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    with tarfile.open(fileobj=io.BytesIO(data), mode='r:gz') as tar:
        for name in FILES:
            member = tar.getmember(f'package/{name}')
            src = tar.extractfile(member)
            if src is None:
                raise SystemExit(f'{PACKAGE}@{VERSION}: {name} is not a file in the tarball')
            (tmp / name).write_bytes(src.read())
    (tmp / 'VERSION').write_text(STAMP + '\n')
    shutil.rmtree(dest, ignore_errors=True)
    tmp.rename(dest)
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--dest', type=Path, default=DEST)
    ap.add_argument('--force', action='store_true', help='fetch again even if installed')
    args = ap.parse_args(argv)
    did = vendor(args.dest, args.force)
    print(f'[vendor] {PACKAGE}@{VERSION} {"installed into" if did else "already in"} {args.dest}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
