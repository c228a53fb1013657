"""The robomimic side of training and evaluation, run by the learning venv's python (scripts/setup_learning.sh):

    .venv-learn/bin/python robomimic_side.py train DATA.h5 OUT_DIR --seed S --epochs E [--steps N] [--obs k ...]
    .venv-learn/bin/python robomimic_side.py serve CHECKPOINT.pth

``train``: robomimic's behaviour cloning (algorithm ``bc``: an MLP from the low-dimensional observation
keys to the action, tanh-bounded in [-1, 1]) configured through robomimic's own ``config_factory`` and
trained by its own training loop (``robomimic.scripts.train.train``; no rollouts: the environment is
this project's pybullet scene, evaluated by ``anyteleop evaluate``). The observations come normalised
(robomimic 0.3.0's ``hdf5_normalize_obs`` fails in its training loop: ``normalize_obs`` asserts the
statistics' shape (1, D) equals the batch's (B, D)). The last epoch's
checkpoint is copied to ``OUT_DIR/model.pth``; the last line printed is a JSON summary.

``serve``: loads the checkpoint with robomimic's loader (``FileUtils.policy_from_checkpoint``) and
answers one JSON line per JSON line on stdin: ``{"reset": true}`` -> ``{"ok": true}`` (the policy's
``start_episode``), ``{"obs": {key: [...]}}`` -> ``{"action": [...]}``. Everything else the libraries
print goes to stderr.

This file imports nothing of the project (the learning venv does not have it).
"""
import argparse
import json
import os
import shutil
import sys
import time

import torch

LOW_DIM_KEYS = ('joint_positions', 'joint_velocities', 'object_poses')


def torchvision_without_ops() -> None:
    """torchvision's PyPI wheels are CUDA builds: their C++ ops (``_C.so``) need libtorch_cuda, which the
    CPU torch lacks, so torchvision imports without its ops. torchvision 0.28 then still registers fake
    kernels for two of those ops (``nms``, ``qnms``) unconditionally, which fails when the op is not
    defined. Defining the two schemas (no kernel) lets ``import torchvision`` finish; calling those ops
    would still fail. Neither dataset loading nor low-dimensional behaviour cloning uses them."""
    for op in ('nms', 'qnms'):
        try:
            torch.library.define(f'torchvision::{op}', '(Tensor dets, Tensor scores, float iou_threshold) -> Tensor')
        except RuntimeError:        # a torchvision whose ops did load defines them itself
            pass


def bc_config(data: str, out_dir: str, seed: int, epochs: int, steps: int, obs_keys, batch: int, hidden, lr: float):
    from robomimic.config import config_factory
    config = config_factory('bc')
    with config.values_unlocked():
        config.experiment.name = f'bc_seed{seed}'
        config.experiment.validate = False
        config.experiment.logging.terminal_output_to_txt = False
        config.experiment.logging.log_tb = False
        config.experiment.logging.log_wandb = False
        config.experiment.rollout.enabled = False
        config.experiment.render_video = False
        config.experiment.save.enabled = True
        config.experiment.save.every_n_epochs = epochs
        config.experiment.save.every_n_seconds = None
        config.experiment.save.on_best_validation = False
        config.experiment.epoch_every_n_steps = steps
        config.train.data = data
        config.train.output_dir = out_dir
        config.train.seed = seed
        config.train.num_epochs = epochs
        config.train.batch_size = batch
        config.train.num_data_workers = 0
        config.train.hdf5_cache_mode = 'all'
        config.train.hdf5_normalize_obs = False      # 0.3.0's normalize_obs refuses batched obs: done outside
        config.train.cuda = False
        config.algo.optim_params.policy.learning_rate.initial = lr
        config.algo.actor_layer_dims = tuple(hidden)
        config.observation.modalities.obs.low_dim = list(obs_keys)
        config.observation.modalities.obs.rgb = []
    config.lock()
    return config


def train(a) -> int:
    torchvision_without_ops()
    import robomimic
    from robomimic.scripts.train import train as robomimic_train
    import robomimic.utils.torch_utils as TorchUtils
    config = bc_config(os.path.abspath(a.data), os.path.abspath(a.out), a.seed, a.epochs, a.steps, a.obs, a.batch,
                       a.hidden, a.lr)
    t0 = time.time()
    stdout = sys.stdout
    sys.stdout = sys.stderr                         # robomimic's progress and config dumps
    try:
        robomimic_train(config, device=TorchUtils.get_torch_device(try_to_use_cuda=False))
    finally:
        sys.stdout = stdout
    train_s = time.time() - t0
    ckpts = [os.path.join(d, f) for d, _, fs in os.walk(a.out) for f in fs if f == f'model_epoch_{a.epochs}.pth']
    if not ckpts:
        print(json.dumps({'error': f'no checkpoint model_epoch_{a.epochs}.pth under {a.out}'}))
        return 1
    latest = max(ckpts, key=os.path.getmtime)
    shutil.copy(latest, os.path.join(a.out, 'model.pth'))
    print(json.dumps({'checkpoint': os.path.join(a.out, 'model.pth'), 'train_s': train_s, 'seed': a.seed,
                      'epochs': a.epochs, 'steps_per_epoch': a.steps, 'robomimic': robomimic.__version__,
                      'torch': torch.__version__, 'algo': 'bc', 'obs': list(a.obs)}))
    return 0


def serve(a) -> int:
    out = os.fdopen(os.dup(1), 'w')             # the replies; whatever else is printed goes to stderr
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    torchvision_without_ops()
    import numpy as np
    import robomimic.utils.file_utils as FileUtils
    torch.set_num_threads(1)
    policy, _ = FileUtils.policy_from_checkpoint(ckpt_path=a.checkpoint, device=torch.device('cpu'))
    out.write(json.dumps({'ready': True}) + '\n')
    out.flush()
    for line in sys.stdin:
        req = json.loads(line)
        if req.get('reset'):
            policy.start_episode()
            reply = {'ok': True}
        else:
            obs = {k: np.asarray(v, dtype=np.float64) for k, v in req['obs'].items()}
            reply = {'action': np.asarray(policy(ob=obs), dtype=float).tolist()}
        out.write(json.dumps(reply) + '\n')
        out.flush()
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description='robomimic behaviour cloning: train / serve')
    sub = ap.add_subparsers(dest='cmd', required=True)
    t = sub.add_parser('train')
    t.add_argument('data')
    t.add_argument('out')
    t.add_argument('--seed', type=int, default=1)
    t.add_argument('--epochs', type=int, default=50)
    t.add_argument('--steps', type=int, default=100, help='gradient steps per epoch')
    t.add_argument('--batch', type=int, default=100)
    t.add_argument('--hidden', type=int, nargs='+', default=[256, 256])
    t.add_argument('--lr', type=float, default=1e-4)
    t.add_argument('--obs', nargs='+', default=list(LOW_DIM_KEYS))
    s = sub.add_parser('serve')
    s.add_argument('checkpoint')
    a = ap.parse_args(argv)
    return train(a) if a.cmd == 'train' else serve(a)


if __name__ == '__main__':
    sys.exit(main())
