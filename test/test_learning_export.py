"""The exports load in the real learning libraries: lerobot 0.4.4 (LeRobotDataset, codebase v3.0,
through a torch DataLoader), lerobot 0.3.3 (codebase v2.1) and robomimic 0.3.0
(get_env_metadata_from_dataset, SequenceDataset), installed in their own venv by
scripts/setup_learning.sh (the first run installs them: 1-4 minutes). Here on the two-episode bag of
anyteleop_bringup/test/test_demos.py, exported with one data file (v2.1: one episode) per chunk, so
the second episode is read from data/chunk-001/ (the chunking LeRobot looks up);
test/test_demo_graph.py does the same on a bag recorded by the demo graph."""
import importlib.util
import json

import numpy as np
import pytest

from anyteleop_bringup import demos
from learning_env import ROOT, learning_python, load

pytestmark = pytest.mark.slow

_spec = importlib.util.spec_from_file_location('bringup_test_demos', ROOT / 'anyteleop_bringup/test/test_demos.py')
bag_demos = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bag_demos)


@pytest.fixture(scope='module')
def python():
    return learning_python()


@pytest.fixture(scope='module')
def export(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('learn')
    # stamps received up to 0.3 s late: what the libraries deliver must follow the stamps
    delays = np.random.default_rng(5).uniform(0.0, 0.3, 2000)
    bag_demos.make_bag(tmp / 'bag', delay=lambda t: float(delays[int(round(t * 100))]))
    ex = demos.prepare_export([tmp / 'bag'], seed=3)
    demos.export_lerobot(ex, tmp / 'lerobot', chunks_size=1, data_files_size_in_mb=1e-4)
    demos.export_lerobot(ex, tmp / 'lerobot21', chunks_size=1, codebase='v2.1')
    demos.export_robomimic(ex, tmp / 'demos.h5')
    return tmp, ex


@pytest.mark.parametrize('kind, folder, version, chunk_file', [
    ('lerobot', 'lerobot', '0.4.', 'chunk-001/file-000.parquet'),
    ('lerobot-0.3', 'lerobot21', '0.3.', 'chunk-001/episode_000001.parquet')])
def test_lerobot_loads_the_chunked_export_and_batches_it(python, export, tmp_path, kind, folder, version, chunk_file):
    tmp, ex = export
    assert (tmp / folder / 'data' / chunk_file).exists()
    summary, got = load(python, kind, tmp / folder, tmp_path)
    assert summary['version'].startswith(version) and summary['episodes'] == 2 and summary['frames'] == 212
    assert summary['codebase'] == ('v3.0' if kind == 'lerobot' else 'v2.1')
    assert summary['robot_type'] == 'ur5_allegro' and summary['fps'] == 30 and summary['task'] == 'relocate'
    assert summary['names']['observation.state'] == summary['names']['action'] == bag_demos.JOINTS
    assert summary['delta_action_shape'] == [8, 2, 3] and 'observation.state' in summary['stats_keys']
    assert list(np.unique(got['episode'])) == [0, 1] and np.sum(got['episode'] == 1) == 121
    # the state LeRobot delivers is the joint states at the frames' stamps (the ramp of the bag)
    t = np.concatenate([e.frames.start + np.arange(len(e.frames)) / 30 for e in ex.episodes])
    np.testing.assert_allclose(got['state'], np.stack([bag_demos.positions(x) for x in t]), atol=1e-5)
    # the action in the state's joint order: command = state + 10 (held 50 Hz command: at most 0.02 s old)
    assert np.all(np.abs(got['action'] - got['state'] - 10) <= 2 * 0.02 + 1e-4)


def test_robomimic_loads_the_export_and_batches_it(python, export, tmp_path):
    tmp, ex = export
    summary, got = load(python, 'robomimic', tmp / 'demos.h5', tmp_path)
    assert summary['version'] == '0.3.0' and summary['demos'] == 2 and summary['samples'] == 212
    env = summary['env_meta']
    assert env == json.loads(json.dumps(ex.env_args())) and env['env_kwargs']['seed'] == 3
    assert env['env_kwargs']['scene'] == 'relocate' and env['env_kwargs']['robot'] == 'ur5_allegro'
    assert summary['batch_actions_shape'] == [16, 10, 3] and summary['batch_obs_shape'] == [16, 10, 3]
    assert 'joint_positions' in summary['batch_next_obs_keys'] and summary['action_dim'] == 3
    t = np.concatenate([e.frames.start + np.arange(len(e.frames)) / 30 for e in ex.episodes])
    np.testing.assert_allclose(got['state'], np.stack([bag_demos.positions(x) for x in t]), atol=1e-9)
