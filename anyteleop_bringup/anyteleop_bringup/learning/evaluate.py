"""Run trained policies in the pybullet scene and report their success rate (``anyteleop evaluate``).

    anyteleop evaluate runs/relocate_bc_s1 runs/relocate_bc_s2 runs/relocate_bc_s3 --trials 100 \\
        --first-seed 5000 [--json results.json]

Each model directory (``anyteleop train``'s output) holds robomimic's checkpoint and ``policy.json``.
The policy runs in the learning venv (robomimic's own checkpoint loader,
``robomimic_side.py serve``) and answers over a pipe; the scene runs here:
:class:`~anyteleop_sim_bridge.simulation.Simulation` of the training data's scene, randomised by the
trial's seed (``first_seed + i``: seeds no demonstration was collected on). Once per frame (the
training data's rate: the collection's camera rate, 15 Hz) the policy sees its observation keys: the
measured joint positions, the object poses, the time since the start and, if it was trained with them,
the targets in force (at the start the demonstrations' mean first targets), standardised as in the
training file; its action, ``centre + scale * action``, becomes the wrist
target and the hand joint targets of a :class:`~anyteleop_motion.generator.MotionGenerator` of the
scene's robot, which runs its 120 Hz cycles over the frame (velocity, acceleration and collision
limits, as the motion node does for teleoperation); each cycle's command goes through the sim's
command validation. A trial succeeds when the task's own success test holds ``success_hold_s`` (the sim
node's episode rule); it ends then or after ``timeout_s`` of simulated time. The table has the
form of the paper's Table IV: per task and embodiment the success rate of each training seed and
their mean and standard deviation.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anyteleop_bringup.learning.palm import DERIVED_OBS, PalmKinematics
from anyteleop_bringup.learning.train import SIDE, LearningError, learning_python, normalise
from anyteleop_core.interfaces import EPISODE_RUNNING
from anyteleop_core.robots import load_robot_config
from anyteleop_core.scenes import load_scene
from anyteleop_core.transforms import canonical_quat
from anyteleop_motion.generator import MotionGenerator
from anyteleop_motion.targets import TargetRejected
from anyteleop_sim_bridge.episode import EpisodeTracker
from anyteleop_sim_bridge.commands import Rejection, TrajectoryPoint
from anyteleop_sim_bridge.simulation import Simulation

FIRST_SEED = 5000


class PolicyClient:
    """robomimic's policy from a checkpoint, in the learning venv, one JSON line each way."""

    def __init__(self, checkpoint: Path, log: Path) -> None:
        self.log = log
        with open(log, 'w') as err:         # robomimic's messages
            self.proc = subprocess.Popen([learning_python(), str(SIDE), 'serve', str(checkpoint)],
                                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=err, text=True,
                                         bufsize=1)
        if not self.proc.stdout.readline():
            self.proc.wait()
            raise LearningError(f'the policy server did not start: {log.read_text()[-3000:]}')

    def _ask(self, req: dict) -> dict:
        self.proc.stdin.write(json.dumps(req) + '\n')
        line = self.proc.stdout.readline()
        if not line:
            raise LearningError(f'the policy server exited ({self.proc.wait()}): {self.log.read_text()[-3000:]}')
        return json.loads(line)

    def reset(self) -> None:
        self._ask({'reset': True})

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return np.asarray(self._ask({'obs': {k: v.tolist() for k, v in obs.items()}})['action'], dtype=float)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


@dataclass
class Policy:
    meta: dict
    client: PolicyClient

    @classmethod
    def load(cls, model_dir: Path) -> 'Policy':
        meta = json.loads((Path(model_dir) / 'policy.json').read_text())
        return cls(meta, PolicyClient(Path(model_dir) / 'model.pth', Path(model_dir) / 'serve.log'))


def observe(sim: Simulation, robot: str, meta: dict, kin: PalmKinematics | None = None) -> dict[str, np.ndarray]:
    """The training observations from the sim (joint_states order, object poses as ObjectPoses gives them;
    with ``kin`` the :data:`~.palm.DERIVED_OBS` the policy takes)."""
    q, dq, _ = sim.robots[robot].state()
    poses = sim.object_poses()
    rows = [np.r_[poses[n][0], canonical_quat(poses[n][1])] for n in meta['object_names']]
    out = {'joint_positions': np.asarray(q, float), 'joint_velocities': np.asarray(dq, float),
           'object_poses': np.concatenate(rows)}
    for key in set(meta['obs_keys']) & set(DERIVED_OBS) if kin is not None else ():
        out[key] = kin.observation(key, out['joint_positions'], out['object_poses'])
    return out


@dataclass
class EvalTrial:
    seed: int
    success: bool
    time_to_success_s: float | None
    frames: int
    rejected: int
    wall_s: float
    detail: str


def run_policy_trial(policy: Policy, scene: str, seed: int, timeout_s: float = 25.0,
                     success_hold_s: float = 0.5, start_at: float = 0.0) -> EvalTrial:
    """One trial (see the module doc); ``start_at``: the policy's first frame at this time of the sim's clock
    (which starts after the scene's settling; the robot holds still before), the episode's start at the
    sim's first time."""
    meta = policy.meta
    t0 = time.perf_counter()
    sim = Simulation(load_scene(scene), seed=seed)
    try:
        robot = next(iter(sim.robots))
        sr = sim.robots[robot]
        names = list(sr.joint_names)
        if names != meta['joint_names']:
            raise LearningError(f'the scene\'s joints {names} are not the policy\'s {meta["joint_names"]}')
        hand_names = meta['hand_target_names']          # the action's hand columns, by joint name
        gen = MotionGenerator(sr.cfg, scene=sim.spec, scene_robot=robot)
        kin = PalmKinematics(scene, names, robot) if set(meta['obs_keys']) & set(DERIVED_OBS) else None
        dt = 1.0 / meta['rate']
        cycles = max(int(round(gen.motion.rate_hz * dt)), 1)
        dt_motion = dt / cycles
        steps = max(int(round(dt_motion / sim.dt)), 1)
        centre, scale = np.asarray(meta['action_centre']), np.asarray(meta['action_scale'])
        stats = meta['obs_stats']
        gen.start(np.asarray(sr.state()[0], float))
        # the targets in force (observations of the same names): at the start the demonstrations' first (mean)
        held = {k: np.asarray(v, float) for k, v in meta['start_targets'].items()}
        episode = EpisodeTracker(success_hold_s)
        t_start = sim.time
        episode.start(t_start)
        policy.client.reset()
        frames = rejected = 0

        def motion_cycle() -> bool:
            """One 120 Hz cycle: measured state in, the generator's command to the sim, physics; rejected?"""
            now = sim.time
            gen.set_measured(np.asarray(sr.state()[0], float), now)
            c = gen.step(now)
            out = sim.command(robot, gen.joint_names, [TrajectoryPoint(dt_motion, c.state.q.tolist(),
                                                                       c.state.v.tolist())])
            sim.step(steps)
            return isinstance(out, Rejection)

        while sim.time < start_at - 1e-9:
            motion_cycle()
        while frames < int(round(timeout_s * meta['rate'])) and episode.state == EPISODE_RUNNING:
            obs = observe(sim, robot, meta, kin) | held | {'time': np.array([frames * dt])}
            a = policy.client.act({k: normalise(obs[k], stats[k]) for k in meta['obs_keys']})
            target = centre + scale * np.clip(a, -1.0, 1.0)
            now = sim.time
            quat = canonical_quat(target[3:7] / np.linalg.norm(target[3:7]))
            try:
                gen.set_wrist_target(target[:3], quat, stamp=now, now=now)
                gen.set_hand_target(hand_names, target[7:], now=now)
                held = {'wrist_target': np.r_[target[:3], quat], 'hand_target': target[7:]}
            except TargetRejected:
                rejected += 1
            for _ in range(cycles):
                rejected += motion_cycle()
            frames += 1
            episode.update(sim.time, bool(sim.evaluate().success))
        status = sim.evaluate()
        ok = episode.state != EPISODE_RUNNING
        tts = (episode.end_time - success_hold_s - t_start) if ok else None
        return EvalTrial(seed, ok, tts, frames, rejected, time.perf_counter() - t0, status.detail)
    finally:
        sim.close()


class ReplayClient:
    """The recorded actions of one demonstration of a training file, one per frame whatever the observation
    (the last one held after its end): a stand-in for the policy server that checks the evaluation loop,
    the frames, units and normalisation independently of learning."""

    def __init__(self, actions: np.ndarray) -> None:
        self.actions = np.asarray(actions, float)
        self.i = 0

    def reset(self) -> None:
        self.i = 0

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        a = self.actions[min(self.i, len(self.actions) - 1)]
        self.i += 1
        return a

    def close(self) -> None:
        pass


def demo_seed(attrs) -> int:
    """The scene seed of an exported demonstration (its bag is ``.../seed_NNNNN`` of ``anyteleop collect``)."""
    name = Path(str(attrs['bag'])).name
    if not name.startswith('seed_'):
        raise LearningError(f'no seed in the bag name {name!r} (anyteleop collect names its bags seed_NNNNN)')
    return int(name.split('_')[1])


def training_demos(model_dir: Path):
    """(key, scene seed, observations, actions, start time) of every demonstration of ``model_dir/train.h5``
    (normalised as the policy sees them; start time: the first frame's stamp, s on the sim clock)."""
    import h5py
    with h5py.File(Path(model_dir) / 'train.h5', 'r') as f:
        data = f['data']
        for k in sorted(data, key=lambda k: int(k.split('_')[1])):
            d = data[k]
            yield (k, demo_seed(d.attrs), {o: d[f'obs/{o}'][()] for o in d['obs']}, d['actions'][()],
                   float(d.attrs['start_stamp']))


def replay_demos(model_dir: Path, timeout_s: float = 25.0, limit: int = 0, progress=None) -> dict:
    """Every demonstration's recorded actions played open loop in the evaluation loop on the demonstration's
    own scene seed, from its first frame's time on the sim's clock (the robot holds still before): does it
    solve the task again?"""
    meta = json.loads((Path(model_dir) / 'policy.json').read_text())
    scene = meta['env_args']['env_kwargs']['scene']
    rows = []
    for n, (key, seed, _, actions, start) in enumerate(training_demos(model_dir)):
        if limit and n >= limit:
            break
        r = run_policy_trial(Policy(meta, ReplayClient(actions)), scene, seed, timeout_s, start_at=start)
        rows.append({'demo': key, **r.__dict__})
        if progress:
            progress(key, r, rows)
    n_ok = sum(r['success'] for r in rows)
    return {'model': str(model_dir), 'scene': scene, 'replayed': len(rows), 'successes': n_ok,
            'success_rate': n_ok / max(len(rows), 1), 'rows': rows}


def offline_error(model_dir: Path, policy: Policy | None = None) -> dict:
    """The policy on the recorded observations of its training demonstrations: per demonstration the mean
    absolute difference from the recorded actions (normalised units, [-1, 1]), and the largest."""
    policy = policy or Policy.load(model_dir)
    out = {}
    try:
        for key, _, obs, actions, _ in training_demos(model_dir):
            policy.client.reset()
            pred = np.array([policy.client.act({k: obs[k][i] for k in policy.meta['obs_keys']})
                             for i in range(len(actions))])
            err = np.abs(pred - actions)
            out[key] = {'mean_abs': float(err.mean()), 'max_abs': float(err.max())}
    finally:
        policy.client.close()
    return out


def evaluate_model(model_dir: Path, trials: int, first_seed: int = FIRST_SEED, timeout_s: float = 25.0,
                   progress=None, policy: Policy | None = None) -> dict:
    """``trials`` trials on seeds ``first_seed`` on; the policy (loaded from ``model_dir`` unless given) is
    closed at the end."""
    policy = policy or Policy.load(model_dir)
    scene = policy.meta['env_args']['env_kwargs']['scene']
    rows = []
    try:
        for i in range(trials):
            r = run_policy_trial(policy, scene, first_seed + i, timeout_s)
            rows.append(r.__dict__)
            if progress:
                progress(model_dir, r, rows)
    finally:
        policy.client.close()
    n_ok = sum(r['success'] for r in rows)
    return {'model': str(model_dir), 'scene': scene, 'robot': policy.meta['env_args']['env_kwargs']['robot'],
            'train_seed': policy.meta.get('seed'), 'demos': policy.meta.get('demos'), 'trials': len(rows),
            'successes': n_ok, 'success_rate': n_ok / max(len(rows), 1), 'first_seed': first_seed,
            'timeout_s': timeout_s, 'rows': rows}


def embodiment(scene: str) -> str:
    """'floating hand' or 'arm-hand': the scene's first robot model has free floating joints or not."""
    return 'floating hand' if load_robot_config(load_scene(scene).robots[0].robot).floating else 'arm-hand'


def table(results: list[dict]) -> str:
    """Markdown in the form of the paper's Table IV (per task and embodiment, success rate per seed)."""
    groups: dict[tuple, list[dict]] = {}
    for r in results:
        groups.setdefault((r['scene'], r['robot']), []).append(r)
    lines = ['| task | embodiment (robot) | demos | trials per seed | success per training seed | mean ± std |',
             '|---|---|---|---|---|---|']
    for (scene, robot), rs in groups.items():
        rates = np.array([r['success_rate'] for r in rs]) * 100
        lines.append(f'| {scene} | {embodiment(scene)} ({robot}) | {rs[0]["demos"]} | {rs[0]["trials"]} | '
                     f'{" / ".join(f"{x:.0f} %" for x in rates)} | {rates.mean():.1f} ± {rates.std():.1f} % |')
    return '\n'.join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='anyteleop evaluate', description=__doc__.split('\n\n')[0])
    ap.add_argument('models', nargs='+', type=Path, help='model directories of anyteleop train')
    ap.add_argument('--trials', type=int, default=100)
    ap.add_argument('--first-seed', type=int, default=FIRST_SEED, help='scene seeds first_seed .. + trials - 1')
    ap.add_argument('--timeout', type=float, default=25.0, help='s of simulated time per trial')
    ap.add_argument('--json', type=Path, default=None, help='write every trial and the summary here')
    ap.add_argument('--replay', action='store_true',
                    help="instead: play each model's training demonstrations' recorded actions open loop on "
                         'their own scene seeds (checks the evaluation loop, not the policy)')
    ap.add_argument('--offline', action='store_true',
                    help="instead: each policy on its training demonstrations' recorded observations: mean "
                         'and largest absolute difference from the recorded actions')
    a = ap.parse_args(argv)
    if a.replay or a.offline:
        report = {}
        for m in a.models:
            if a.replay:
                report[str(m)] = res = replay_demos(m, a.timeout, progress=lambda k, r, rows: print(
                    f'{k} (seed {r.seed}): {"success" if r.success else "fail"} ({r.detail})', flush=True))
                print(f'{m}: {res["successes"]} of {res["replayed"]} demonstrations solved again open loop')
            else:
                report[str(m)] = res = offline_error(m)
                errs = [v['mean_abs'] for v in res.values()]
                print(f'{m}: action error on the training observations {np.mean(errs):.4f} mean, '
                      f'{max(v["max_abs"] for v in res.values()):.3f} largest (normalised units)')
        if a.json:
            a.json.write_text(json.dumps(report, indent=1))
        return 0
    results = []

    def progress(model, r, rows):
        print(f'{model.name} seed {r.seed}: {"success" if r.success else "fail"} ({r.detail}); '
              f'{sum(x["success"] for x in rows)} of {len(rows)}', flush=True)
    try:
        for m in a.models:
            results.append(evaluate_model(m, a.trials, a.first_seed, a.timeout, progress))
            if a.json:
                a.json.write_text(json.dumps({'results': results, 'table': table(results)}, indent=1))
    except LearningError as e:
        print(f'anyteleop evaluate: {e}', file=sys.stderr)
        return 1
    print(table(results))
    return 0


if __name__ == '__main__':
    sys.exit(main())
