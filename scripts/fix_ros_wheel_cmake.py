"""Rewrite the build-machine paths baked into the ROS 2 wheels' cmake exports.

The ros-jazzy-* wheels export cmake files that name the wheel builder's Python
include directory and numpy include directory. Building a custom interface
package (anyteleop_msgs) against them needs this venv's paths instead.
Idempotent: prints how many files it changed.
"""
import glob
import os
import sys
import sysconfig

import numpy

WHEEL_PY_INCLUDE = '/opt/python/cp311-cp311/include/python3.11'
WHEEL_NUMPY_INCLUDE = '/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include'


def main() -> int:
    prefix = sys.prefix
    replacements = {
        WHEEL_NUMPY_INCLUDE: numpy.get_include(),
        WHEEL_PY_INCLUDE: sysconfig.get_paths()['include'],
    }
    changed = 0
    for path in glob.glob(os.path.join(prefix, 'share', '*', 'cmake', '*.cmake')):
        with open(path, encoding='utf-8') as f:
            text = f.read()
        new = text
        for old, repl in replacements.items():
            new = new.replace(old, repl)
        if new != text:
            with open(path, 'w', encoding='utf-8') as f:
                f.write(new)
            changed += 1
    print(f'fix_ros_wheel_cmake: rewrote {changed} cmake file(s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
