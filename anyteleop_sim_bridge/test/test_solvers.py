"""The scripted controllers solve every task through the joint-command path (the physics allow it)."""
import pytest

from anyteleop_core.scenes import load_scene
from anyteleop_sim_bridge.simulation import Simulation
from anyteleop_sim_bridge.solvers import make_solver


@pytest.mark.slow
@pytest.mark.parametrize('scene, seed', [('relocate', 0), ('relocate', 5), ('relocate_floating', 1), ('flip_mug', 0),
                                         ('open_door', 0), ('handover', 0)])
def test_scripted_controller_solves_the_task(scene, seed):
    sim = Simulation(load_scene(scene), seed=seed)
    try:
        assert not sim.evaluate().success, 'the initial state must not already be a success'
        solver = make_solver(sim)
        ok = solver.run()
        status = sim.evaluate()
        assert ok, f'{scene} (seed {seed}) not solved: {status.detail}'
        assert status.progress > 0.9
        assert solver.runner.rejections == 0          # every command passed the validator
        assert solver.runner.ik_misses == 0           # every scripted pose was reachable
    finally:
        sim.close()
