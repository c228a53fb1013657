"""Every node's parameter table, its defaults file and its document; writes the documents' parameter tables.

    .venv/bin/python test/parameter_docs.py          # rewrite the tables in docs/*.md from the declarations
    .venv/bin/python test/parameter_docs.py --check  # exit 1 if a document's table differs

A document shows a node's table between ``<!-- parameters: <node> -->`` and
``<!-- /parameters -->``; everything between the two markers is generated.
``test/test_parameters.py`` checks the documents and ``config/nodes/*.yaml``
against the declarations.
"""
from __future__ import annotations

import importlib
import re
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class NodeEntry:
    executable: str          # the console script (= the node's default name)
    module: str              # where its PARAMETERS table is
    params_file: str | None  # config/nodes/<file>.yaml: defaults every graph passes it (None: no such file)
    doc: str                 # the document showing its table

    def table(self):
        return importlib.import_module(self.module).PARAMETERS


NODES = [
    NodeEntry('camera_driver', 'anyteleop_detection.camera_driver_node', 'config/nodes/camera_driver.yaml',
              'docs/detection.md'),
    NodeEntry('hand_detector', 'anyteleop_detection.hand_detector_node', 'config/nodes/hand_detector.yaml',
              'docs/detection.md'),
    NodeEntry('synthetic_camera', 'anyteleop_detection.synthetic.node', 'config/nodes/synthetic_camera.yaml',
              'docs/synthetic.md'),
    NodeEntry('fusion_node', 'anyteleop_fusion.fusion_node', 'config/nodes/fusion_node.yaml', 'docs/fusion.md'),
    NodeEntry('retargeting_node', 'anyteleop_retargeting.retargeting_node', 'config/nodes/retargeting_node.yaml',
              'docs/retargeting.md'),
    NodeEntry('motion_node', 'anyteleop_motion.motion_node', 'config/nodes/motion_node.yaml', 'docs/motion.md'),
    NodeEntry('joint_state_feeder', 'anyteleop_motion.joint_state_feeder', None, 'docs/motion.md'),
    NodeEntry('sim_bridge', 'anyteleop_sim_bridge.sim_node', 'config/nodes/sim_bridge.yaml', 'docs/sim.md'),
    NodeEntry('real_bridge', 'anyteleop_sim_bridge.real_node', 'config/nodes/real_bridge.yaml', 'docs/sim.md'),
    NodeEntry('fake_ros2_control', 'anyteleop_sim_bridge.fake_controller_node',
              'config/nodes/fake_ros2_control.yaml', 'docs/sim.md'),
    NodeEntry('web_viewer', 'anyteleop_web.web_viewer', 'config/nodes/web_viewer.yaml', 'docs/web.md'),
    NodeEntry('recorder', 'anyteleop_bringup.recorder_node', None, 'docs/interfaces.md'),
    NodeEntry('monitor', 'anyteleop_bringup.monitor_node', None, 'docs/interfaces.md'),
    NodeEntry('sequence_publisher', 'anyteleop_bringup.sequence_publisher', None, 'docs/interfaces.md'),
]

BLOCK = re.compile(r'(<!-- parameters: (?P<node>[\w]+) -->\n)(?P<body>.*?)(<!-- /parameters -->)', re.S)


def blocks(text: str) -> dict[str, str]:
    """node -> the generated part of its block in a document."""
    out = {}
    for m in BLOCK.finditer(text):
        if m['node'] in out:
            raise ValueError(f'two parameter blocks for {m["node"]}')
        out[m['node']] = m['body']
    return out


def render(text: str) -> str:
    """``text`` with every parameter block regenerated from the declarations."""
    tables = {n.executable: n for n in NODES}

    def one(m: re.Match) -> str:
        node = tables.get(m['node'])
        if node is None:
            raise ValueError(f'parameter block for an unknown node {m["node"]!r}')
        return m.group(1) + node.table().markdown() + m.group(4)
    return BLOCK.sub(one, text)


def main(argv: list[str]) -> int:
    check = '--check' in argv
    differ = []
    for doc in sorted({n.doc for n in NODES}):
        path = ROOT / doc
        text = path.read_text()
        new = render(text)
        if new != text:
            differ.append(doc)
            if not check:
                path.write_text(new)
    print(('differ: ' if check else 'rewritten: ') + (', '.join(differ) or 'none'))
    return 1 if check and differ else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
