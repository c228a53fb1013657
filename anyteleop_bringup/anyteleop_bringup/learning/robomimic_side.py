"""The robomimic side of training and evaluation, run by the learning venv's python (scripts/setup_learning.sh):

    .venv-learn/bin/python robomimic_side.py train DATA.h5 OUT_DIR --seed S --epochs E [--steps N] [--obs k ...]
    .venv-learn/bin/python robomimic_side.py serve CHECKPOINT.pth

``train``: robomimic's behaviour cloning (algorithm ``bc``: an MLP from the low-dimensional observation
keys to the action, tanh-bounded in [-1, 1]): the config from robomimic's ``config_factory``, the
shapes and environment metadata read from the file by robomimic's ``FileUtils``, the model from
``algo_factory``, every epoch robomimic's ``TrainUtils.run_epoch`` (its gradient steps and losses) and
the checkpoint written by ``TrainUtils.save_model`` to ``OUT_DIR/model.pth``; no rollouts (the
environment is this project's pybullet scene, evaluated by ``anyteleop evaluate``). The batches come
from robomimic's own ``SequenceDataset`` (``TrainUtils.load_data_for_training``) in a torch DataLoader
(``--loader robomimic``, the default) or from the file held as tensors (``--loader tensor``: the same
samples, 1.7x faster per step). The observations come standardised (robomimic 0.3.0's ``hdf5_normalize_obs`` fails in
its training loop: ``normalize_obs`` asserts the statistics' shape (1, D) equals the batch's (B, D)).
The last line printed is a JSON summary.

``serve``: loads the checkpoint with robomimic's loader (``FileUtils.policy_from_checkpoint``) and
answers one JSON line per JSON line on stdin: ``{"reset": true}`` -> ``{"ok": true}`` (the policy's
``start_episode``), ``{"obs": {key: [...]}}`` -> ``{"action": [...]}``. Everything else the libraries
print goes to stderr.

This file imports nothing of the project (the learning venv does not have it).
"""
import argparse
import json
import os
import sys
import time

import torch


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


class TensorBatches:
    """Random batches of the whole HDF5 file held as tensors, in the form robomimic's SequenceDataset gives
    (``obs/<key>`` and ``actions`` of shape (B, 1, D): sequence length 1) to ``TrainUtils.run_epoch``."""

    def __init__(self, path: str, obs_keys, batch: int, seed: int) -> None:
        import h5py
        import numpy as np
        with h5py.File(path, 'r') as f:
            demos = list(f['data'])
            self.obs = {k: torch.as_tensor(np.concatenate([f['data'][d]['obs'][k][()] for d in demos]),
                                           dtype=torch.float32) for k in obs_keys}
            self.actions = torch.as_tensor(np.concatenate([f['data'][d]['actions'][()] for d in demos]),
                                           dtype=torch.float32)
        self.batch = batch
        self.gen = torch.Generator().manual_seed(seed)

    def __iter__(self):
        while True:
            i = torch.randint(len(self.actions), (self.batch,), generator=self.gen)
            yield {'obs': {k: v[i, None] for k, v in self.obs.items()}, 'actions': self.actions[i, None]}


def train(a) -> int:
    torchvision_without_ops()
    import numpy as np
    import robomimic
    import robomimic.utils.file_utils as FileUtils
    import robomimic.utils.obs_utils as ObsUtils
    import robomimic.utils.torch_utils as TorchUtils
    import robomimic.utils.train_utils as TrainUtils
    from robomimic.algo import algo_factory
    from torch.utils.data import DataLoader
    stdout = sys.stdout
    sys.stdout = sys.stderr                         # robomimic's progress and config dumps
    data = os.path.abspath(a.data)
    config = bc_config(data, os.path.abspath(a.out), a.seed, a.epochs, a.steps, a.obs, a.batch, a.hidden, a.lr)
    np.random.seed(a.seed)
    torch.manual_seed(a.seed)
    torch.set_num_threads(1)
    ObsUtils.initialize_obs_utils_with_config(config)
    env_meta = FileUtils.get_env_metadata_from_dataset(dataset_path=data)
    shape_meta = FileUtils.get_shape_metadata_from_dataset(dataset_path=data, all_obs_keys=config.all_obs_keys)
    device = TorchUtils.get_torch_device(try_to_use_cuda=False)
    model = algo_factory(algo_name=config.algo_name, config=config, obs_key_shapes=shape_meta['all_shapes'],
                         ac_dim=shape_meta['ac_dim'], device=device)
    if a.loader == 'robomimic':
        trainset, _ = TrainUtils.load_data_for_training(config, obs_keys=shape_meta['all_obs_keys'])
        loader = DataLoader(trainset, batch_size=a.batch, shuffle=True, num_workers=0, drop_last=True)
    else:
        loader = TensorBatches(data, shape_meta['all_obs_keys'], a.batch, a.seed)
    t0 = time.time()
    losses = []
    for epoch in range(1, a.epochs + 1):
        log = TrainUtils.run_epoch(model=model, data_loader=loader, epoch=epoch, num_steps=a.steps)
        model.on_epoch_end(epoch)
        losses.append(log['Loss'])
    train_s = time.time() - t0
    os.makedirs(a.out, exist_ok=True)
    ckpt = os.path.join(a.out, 'model.pth')
    TrainUtils.save_model(model=model, config=config, env_meta=env_meta, shape_meta=shape_meta, ckpt_path=ckpt)
    sys.stdout = stdout
    print(json.dumps({'checkpoint': ckpt, 'train_s': train_s, 'seed': a.seed, 'epochs': a.epochs,
                      'steps_per_epoch': a.steps, 'batch': a.batch, 'loader': a.loader, 'loss_first': losses[0],
                      'loss_last': losses[-1], 'robomimic': robomimic.__version__, 'torch': torch.__version__,
                      'algo': config.algo_name, 'obs': list(a.obs)}))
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
    # every value comes from `anyteleop train` (train.py), where the defaults are
    t.add_argument('--seed', type=int, required=True)
    t.add_argument('--epochs', type=int, required=True)
    t.add_argument('--steps', type=int, required=True, help='gradient steps per epoch')
    t.add_argument('--batch', type=int, required=True)
    t.add_argument('--hidden', type=int, nargs='+', required=True)
    t.add_argument('--lr', type=float, required=True)
    t.add_argument('--obs', nargs='+', required=True)
    t.add_argument('--loader', choices=('robomimic', 'tensor'), default='robomimic',
                   help="batches from the file's tensors, or robomimic's SequenceDataset in a torch DataLoader")
    s = sub.add_parser('serve')
    s.add_argument('checkpoint')
    a = ap.parse_args(argv)
    return train(a) if a.cmd == 'train' else serve(a)


if __name__ == '__main__':
    sys.exit(main())
