"""Run a console_scripts entry point: ``python -m anyteleop_core.run_entry mod:func name args...``.

Used by the launcher for pip/editable installs, where executables are entry
points rather than files under ``lib/<package>``. ``sys.argv[0]`` becomes the
executable name so ROS argument parsing and logs look as with ``ros2 run``.
"""
import importlib
import sys


def main() -> None:
    if len(sys.argv) < 3:
        sys.exit('usage: python -m anyteleop_core.run_entry module:function name [args...]')
    target, name, *args = sys.argv[1:]
    module, _, func = target.partition(':')
    fn = getattr(importlib.import_module(module), func)
    sys.argv = [name, *args]
    result = fn()
    sys.exit(result if isinstance(result, int) else 0)


if __name__ == '__main__':
    main()
