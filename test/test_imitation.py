"""Imitation learning end to end on a tiny scale: two short trials through the teleoperation chain
(synthetic operator -> live render -> MediaPipe -> fusion -> retargeting -> motion -> pybullet) recorded
as bags by learning.collect, exported and trained with robomimic's BC (its config and training loop, in
the learning venv of scripts/setup_learning.sh; skipped only where that venv cannot be installed), and
the checkpoint loaded by robomimic's own loader and run in the pybullet scene for two trials by
learning.evaluate. It checks the pipeline, not a success rate (bench_imitation.py measures that)."""
import json

import h5py
import numpy as np
import pytest

from anyteleop_bringup.learning import collect, evaluate, train
from anyteleop_bringup.teleop_trial import TrialConfig
from anyteleop_detection.synthetic.renderer import Renderer
from learning_env import learning_python

pytestmark = pytest.mark.slow


def test_demos_through_the_chain_train_a_robomimic_policy_that_runs_in_the_sim(tmp_path, monkeypatch):
    python = learning_python()
    monkeypatch.setenv('ANYTELEOP_LEARN_PYTHON', python)
    renderer = Renderer()
    bags = []
    for seed, timeout in ((0, 1.5), (1, 1.0)):
        path = tmp_path / f'seed_{seed}'
        r = collect.record_trial(TrialConfig(seed=seed, timeout_s=timeout), path, renderer, keep_failed=True)
        assert r.frames >= 15 and r.detected_frames > 0
        bags.append(path)
    meta = train.train(bags, tmp_path / 'model', seed=1, epochs=2, steps=5, batch=16, hidden=(32, 32))
    assert meta['demos'] == 2 and meta['algo'] == 'bc' and meta['robomimic'] == '0.3.0'
    assert meta['joint_names'][:1] == ['shoulder_pan_joint'] and len(meta['action_scale']) == 7 + 16
    assert meta['obs_keys'] == list(train.OBS_KEYS) and meta['action_keys'] == ['wrist_target', 'hand_target']
    # the hand targets' columns: the hand's joints in the joint order (retargeting lists the thumb after joint_3.0)
    assert meta['hand_target_names'] == [n for n in meta['joint_names'] if n.startswith('joint_')]
    assert meta['rate'] == TrialConfig().fps                 # the camera rate: a new target every frame
    with h5py.File(tmp_path / 'model' / 'train.h5', 'r') as f:
        assert sorted(f['data']) == ['demo_0', 'demo_1']
        a = np.concatenate([f['data'][k]['actions'][()] for k in f['data']])
        assert a.shape[1] == 23 and np.all(np.abs(a) <= 1.0) and np.abs(a).max() > 0.5
        sizes = {k: f['data/demo_0/obs'][k].shape[1] for k in train.OBS_KEYS}
        t = f['data/demo_0/obs/time'][()] * meta['obs_stats']['time']['std'][0] + meta['obs_stats']['time']['mean'][0]
        assert np.allclose(np.diff(t[:, 0]), 1.0 / meta['rate'])          # seconds since the episode's start
        assert json.loads(f['data'].attrs['env_args'])['env_kwargs']['scene'] == 'relocate'
    policy = evaluate.Policy.load(tmp_path / 'model')       # the same observation, the same action
    policy.client.reset()
    obs = {k: np.linspace(-1, 1, n) for k, n in sizes.items()}
    a1, a2 = policy.client.act(obs), policy.client.act(obs)
    a3 = policy.client.act({k: -v for k, v in obs.items()})
    assert a1.shape == (23,) and np.array_equal(a1, a2) and not np.allclose(a1, a3)
    res = evaluate.evaluate_model(tmp_path / 'model', trials=2, first_seed=evaluate.FIRST_SEED, timeout_s=1.0,
                                  policy=policy)
    assert policy.client.proc.returncode == 0               # closed at the end
    assert res['trials'] == 2 and [r['seed'] for r in res['rows']] == [evaluate.FIRST_SEED, evaluate.FIRST_SEED + 1]
    for r in res['rows']:
        assert r['frames'] == round(1.0 * meta['rate']) and r['rejected'] == 0 and not r['success']
    assert 'relocate | arm-hand (ur5_allegro) | 2 | 2 |' in evaluate.table([res])
    # the training demonstrations: their recorded actions replayed open loop on their own seeds, the policy on
    # their recorded observations
    rep = evaluate.replay_demos(tmp_path / 'model', timeout_s=1.0)
    assert [r['seed'] for r in rep['rows']] == [0, 1] and rep['replayed'] == 2
    assert all(r['frames'] == round(1.0 * meta['rate']) and r['rejected'] == 0 for r in rep['rows'])
    err = evaluate.offline_error(tmp_path / 'model')
    assert sorted(err) == ['demo_0', 'demo_1'] and all(0 < v['mean_abs'] <= v['max_abs'] <= 2 for v in err.values())


def test_a_checkpoint_robomimic_cannot_load_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv('ANYTELEOP_LEARN_PYTHON', learning_python())
    (tmp_path / 'model.pth').write_bytes(b'not a checkpoint')
    with pytest.raises(train.LearningError, match='did not start'):
        evaluate.PolicyClient(tmp_path / 'model.pth', tmp_path / 'serve.log')
