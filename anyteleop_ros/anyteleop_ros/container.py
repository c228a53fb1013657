"""A container process: several AnyTeleop nodes in one process, like a ROS 2 component container.

    python -m anyteleop_ros.container --node MODULE:FUNC NAME [ARGS...] [--node MODULE:FUNC NAME [ARGS...]]...

Each ``--node`` group is what the launcher would run as its own process
(``python -m anyteleop_core.run_entry MODULE:FUNC NAME ARGS...``): the node's
entry point and its command line (``--ros-args`` with the node name,
namespace, params files and remappings). Every node keeps its own name,
namespace, parameters, topics and threads; they share the process, one
executor (the EventsExecutor when any node uses it) and the GIL. rclpy has no
intra-process transport, so messages between them still go through the RMW
(serialised, over Fast DDS's shared memory). The graph file's ``container:``
key (anyteleop_bringup.graph) groups nodes into one; the launcher starts it.

A constructor error of any node is one ``[FATAL]`` line and exit code 2; one
node's exception while spinning stops them all with exit code 1 (the
launcher then reports the container as a dying node); Ctrl-C / SIGTERM stops
every node cleanly.
"""
from __future__ import annotations

import importlib
import sys
from typing import Sequence

from anyteleop_ros.node_common import collect_composed, run_nodes

USAGE = 'usage: python -m anyteleop_ros.container --node MODULE:FUNC NAME [ARGS...] [--node ...]'


def parse_groups(argv: Sequence[str]) -> list[tuple[str, str, list[str]]]:
    """``--node`` groups of a container command line: (MODULE:FUNC, NAME, ARGS); ValueError when malformed."""
    argv = list(argv)
    if not argv or argv[0] != '--node':
        raise ValueError(f'expected --node first; {USAGE}')
    groups: list[list[str]] = []
    for a in argv:
        if a == '--node':
            groups.append([])
        else:
            groups[-1].append(a)
    out = []
    for g in groups:
        if len(g) < 2 or ':' not in g[0]:
            raise ValueError(f'a --node group needs MODULE:FUNC and NAME, got {g!r}; {USAGE}')
        out.append((g[0], g[1], g[2:]))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    try:
        groups = parse_groups(sys.argv[1:] if argv is None else argv)
        nodes = []
        for target, name, args in groups:
            module, _, func = target.partition(':')
            nodes.append(collect_composed(getattr(importlib.import_module(module), func), [name, *args]))
    except (ValueError, ImportError, AttributeError, RuntimeError) as e:
        print(f'[FATAL] container: {type(e).__name__}: {e}', file=sys.stderr, flush=True)
        return 2
    return run_nodes(nodes)


if __name__ == '__main__':
    sys.exit(main())
