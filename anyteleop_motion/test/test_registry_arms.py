"""The arms of robots/registry.yaml: links exist, the tip is below the base, SRDF links exist."""
from __future__ import annotations

import pinocchio as pin
import pytest

from anyteleop_core.robots import load_registry, load_urdf_tree
from anyteleop_motion.collision import srdf_disabled_pairs

REGISTRY = load_registry()


@pytest.mark.parametrize('name', sorted(REGISTRY.arms))
def test_arm_base_and_tip(name):
    import xml.etree.ElementTree as ET
    arm = REGISTRY.arm(name)
    text = ET.tostring(load_urdf_tree(arm.urdf), encoding='unicode')
    model = pin.buildModelFromXML(text)
    assert model.existFrame(arm.base_link), arm.base_link
    assert model.existFrame(arm.tip_link), arm.tip_link
    # the tip is moved by at least 6 joints relative to the base, and the base by none
    base_joint = model.frames[model.getFrameId(arm.base_link)].parentJoint
    j = model.frames[model.getFrameId(arm.tip_link)].parentJoint
    chain = []
    while j > base_joint:
        chain.append(j)
        j = model.parents[j]
    assert j == base_joint
    assert len(chain) >= 6
    if arm.srdf is not None:
        links = {f.name for f in model.frames}
        for a, b in srdf_disabled_pairs(arm.srdf):
            assert a in links and b in links, (a, b)
