"""Load an ``anyteleop export`` output with the real learning library and iterate it in batches.

Run by the learning venv's python (``scripts/setup_learning.sh`` prints it), not the project's:

    .venv-learn/bin/python test/learning_load.py lerobot  DATASET_DIR OUT.npz
    .venv-learn/bin/python test/learning_load.py robomimic FILE.h5     OUT.npz

(lerobot 0.4.4 reads codebase v3.0; with PYTHONPATH=.venv-learn/lerobot-0.3, lerobot 0.3.3 reads v2.1.)

Prints a JSON summary on its last line and saves what the library delivered (every frame's state,
action, episode index and timestamp, in dataset order) to OUT.npz for the calling test to compare
with the bag.
"""
import json
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'anyteleop_bringup' / 'anyteleop_bringup' / 'learning'))
from robomimic_side import torchvision_without_ops  # noqa: E402,F401 (the workaround; setup_learning.sh calls it)


def load_lerobot(root: str, out: str) -> dict:
    import lerobot
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    ds = LeRobotDataset('anyteleop/export', root=root)
    fps = ds.meta.fps
    states, actions, episodes, stamps = [], [], [], []
    n_batches = 0
    for batch in torch.utils.data.DataLoader(ds, batch_size=64, shuffle=False, num_workers=0):
        n_batches += 1
        states.append(batch['observation.state'].numpy())
        actions.append(batch['action'].numpy())
        episodes.append(batch['episode_index'].numpy())
        stamps.append(batch['timestamp'].numpy())
    # one more pass with delta_timestamps: LeRobot checks them against fps and the stored timestamps
    ds2 = LeRobotDataset('anyteleop/export', root=root, delta_timestamps={'action': [0.0, 1.0 / fps]})
    codebase = ds.meta.info['codebase_version']
    b2 = next(iter(torch.utils.data.DataLoader(ds2, batch_size=8, shuffle=True, num_workers=0)))
    np.savez(out, state=np.concatenate(states), action=np.concatenate(actions), episode=np.concatenate(episodes),
             timestamp=np.concatenate(stamps))
    return {'library': 'lerobot', 'version': lerobot.__version__, 'codebase': codebase, 'episodes': ds.num_episodes,
            'frames': ds.num_frames, 'fps': fps, 'robot_type': ds.meta.robot_type, 'batches': n_batches,
            'names': {k: v.get('names') for k, v in ds.meta.features.items()},
            'delta_action_shape': list(b2['action'].shape), 'task': b2['task'][0],
            'stats_keys': sorted(ds.meta.stats or {})}


def load_robomimic(path: str, out: str) -> dict:
    import h5py
    import robomimic
    import robomimic.utils.file_utils as FileUtils
    import robomimic.utils.obs_utils as ObsUtils
    from robomimic.utils.dataset import SequenceDataset
    env_meta = FileUtils.get_env_metadata_from_dataset(dataset_path=path)
    with h5py.File(path, 'r') as f:
        keys = sorted(f['data/demo_0/obs'])
        demos = sorted(f['data'], key=lambda d: int(d[5:]))
    ObsUtils.initialize_obs_utils_with_obs_specs({'obs': {'low_dim': keys, 'rgb': []}})
    shapes = FileUtils.get_shape_metadata_from_dataset(dataset_path=path, all_obs_keys=keys, verbose=False)
    ds = SequenceDataset(hdf5_path=path, obs_keys=keys, dataset_keys=('actions', 'rewards', 'dones'),
                         load_next_obs=True, frame_stack=1, seq_length=10, pad_frame_stack=True,
                         pad_seq_length=True, get_pad_mask=False, goal_mode=None, hdf5_cache_mode='all',
                         hdf5_use_swmr=True, hdf5_normalize_obs=False, filter_by_attribute=None)
    loader = torch.utils.data.DataLoader(ds, batch_size=16, shuffle=True, num_workers=0)
    batch = next(iter(loader))
    # every frame, as the dataset gives it (seq_length 1 from each index, in order)
    ds1 = SequenceDataset(hdf5_path=path, obs_keys=keys, dataset_keys=('actions',), load_next_obs=False,
                          frame_stack=1, seq_length=1, pad_frame_stack=True, pad_seq_length=True,
                          get_pad_mask=False, goal_mode=None, hdf5_cache_mode='low_dim', hdf5_use_swmr=True,
                          hdf5_normalize_obs=False, filter_by_attribute=None)
    state, action, episode = [], [], []
    for i in range(len(ds1)):
        item = ds1[i]
        state.append(item['obs']['joint_positions'][0])
        action.append(item['actions'][0])
        episode.append(demos.index(ds1._index_to_demo_id[i]))
    np.savez(out, state=np.array(state), action=np.array(action), episode=np.array(episode))
    return {'library': 'robomimic', 'version': robomimic.__version__, 'env_meta': env_meta, 'obs_keys': keys,
            'action_dim': shapes['ac_dim'], 'samples': len(ds), 'demos': len(demos),
            'batch_actions_shape': list(batch['actions'].shape),
            'batch_obs_shape': list(batch['obs']['joint_positions'].shape),
            'batch_next_obs_keys': sorted(batch['next_obs'])}


if __name__ == '__main__':
    kind, path, out = sys.argv[1:4]
    torchvision_without_ops()       # both libraries import torchvision
    summary = load_lerobot(path, out) if kind == 'lerobot' else load_robomimic(path, out)
    print(json.dumps(summary, default=str))
