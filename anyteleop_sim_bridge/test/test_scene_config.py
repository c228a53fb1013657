"""Scene robot slots in the simulation: every arm-hand robot loads into a provided scene.

(The scene format itself is tested with its parser, anyteleop_core/test/test_scenes.py.)"""
import numpy as np
import pytest

from anyteleop_core.scenes import load_scene, override_robots
from anyteleop_sim_bridge.simulation import Simulation


@pytest.mark.parametrize('robot', ['xarm7_allegro', 'ur10_allegro', 'iiwa_inspire', 'panda_gripper'])
def test_every_arm_hand_robot_loads_into_the_relocate_scene_and_holds_still(robot):
    sim = Simulation(override_robots(load_scene('relocate'), [f'robot0:{robot}']), seed=0)
    try:
        r = sim.robots['robot0']
        q0 = r.state()[0].copy()
        np.testing.assert_allclose(q0, r.home, atol=1e-3)          # starts at its config's home
        sim.step(240)                                               # 1 s of physics, holding the home
        assert np.all(np.isfinite(r.state()[0]))
        assert np.abs(r.state()[0] - q0).max() < 0.05
    finally:
        sim.close()
