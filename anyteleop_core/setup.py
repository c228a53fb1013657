import os
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = 'anyteleop_core'
#: the source tree's data root (config/ and robots/), installed whole into share/anyteleop_core
TREE = Path(__file__).resolve().parent.parent


def data_tree(*dirs: str) -> list[tuple[str, list[str]]]:
    """data_files entries installing every file under ``dirs`` (globbed: new files are picked up) into
    ``share/<package>/<dir>/...``; sources relative to the working directory, as setuptools wants."""
    out: dict[str, list[str]] = {}
    for d in dirs:
        for f in sorted((TREE / d).rglob('*')):
            if f.is_file() and '__pycache__' not in f.parts:
                dest = f'share/{PACKAGE}/{f.parent.relative_to(TREE).as_posix()}'
                out.setdefault(dest, []).append(os.path.relpath(f))
    return list(out.items())


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        *data_tree('config', 'robots'),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='AnyTeleop developers',
    maintainer_email='anyteleop@example.com',
    description='Pure ground of AnyTeleop: hand conventions, transforms, config reader, robots, scenes, bag I/O.',
    license='Apache-2.0',
)
