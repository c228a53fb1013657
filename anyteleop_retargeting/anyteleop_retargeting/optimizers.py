"""The retargeting optimisers (pure numpy + pinocchio, no rclpy).

Each optimiser turns the human keypoints (21 x 3, already expressed in the
robot hand's root frame, see :class:`retargeter.Retargeter`) into residual
blocks on robot links and solves

    min_x  sum_i c_i rho(|f_i(q(x)) - t_i|) + beta |x - x_prev|^2,   x_lower <= x <= x_upper

with :class:`solver.RobustGaussNewton`, warm-started from the previous
solution. ``q(x)`` includes the mimic joints (:class:`kinematics.JointMap`).

* :class:`VectorOptimizer`   f_i = p(task_i) - p(origin_i), t_i = scaling * (human[b_i] - human[a_i])
* :class:`PositionOptimizer` f_i = p(link_i),               t_i = scaling * human[h_i] + offset
* :class:`DexPilotOptimizer` fingertip-pair and wrist-to-tip vectors; a pair whose human
  distance drops below ``project_dist`` is switched to a near-zero target with a high
  weight until it rises above ``escape_dist`` (hysteresis), as in DexPilot.
* :class:`DistanceOptimizer` f_i = |p(a_i) - p(b_i)|,       t_i = max(scaling * |human[a] - human[b]| + offset, 0)
  (a parallel-jaw gripper's opening from the thumb-index distance).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anyteleop_retargeting.kinematics import HandModel, JointMap, LinkKinematics
from anyteleop_retargeting.losses import Loss
from anyteleop_retargeting.solver import RobustGaussNewton, SolveResult, SolverOptions


@dataclass
class OptimizerResult:
    x: np.ndarray
    q: np.ndarray                 # full configuration, URDF joint order
    cost: float
    error_m: float                # mean residual norm |f_i - t_i| (m), the "fingertip-vector error"
    iterations: int
    evaluations: int
    converged: bool


class Optimizer:
    """Common part: links, solver, warm start bookkeeping. Subclasses define the residuals."""

    kind = 'base'

    def __init__(self, hand: HandModel, joint_map: JointMap, links: list[str], loss: Loss,
                 smoothness: float, solver: SolverOptions | None = None) -> None:
        if smoothness < 0:
            raise ValueError(f'smoothness weight must be >= 0, got {smoothness}')
        self.hand = hand
        self.map = joint_map
        self.kin = LinkKinematics(hand, joint_map, links)
        self.loss = loss
        self.beta = float(smoothness)
        self.solver = RobustGaussNewton(solver)

    # subclasses -------------------------------------------------------------
    def prepare(self, keypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Targets and per-block weights for this frame (may update internal state)."""
        raise NotImplementedError

    def residuals(self, P: np.ndarray, J: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    # common -----------------------------------------------------------------
    #: residual = S @ link positions - targets (set by linear subclasses), enabling Newton curvature
    S: np.ndarray | None = None

    def residual_fn(self, targets: np.ndarray):
        S = self.S

        def fn(x):
            _, P, J, second_order = self.kin.evaluate(x)
            r, Jr = self.residuals(P, J, targets)
            if S is None:
                return r, Jr, None
            return r, Jr, lambda lam: second_order(S.T @ lam)
        return fn

    def solve(self, keypoints: np.ndarray, x_prev: np.ndarray, x_init: np.ndarray | None = None) -> OptimizerResult:
        targets, weights = self.prepare(np.asarray(keypoints, dtype=float))
        res: SolveResult = self.solver.solve(self.residual_fn(targets), x_prev if x_init is None else x_init,
                                             self.map.x_lower, self.map.x_upper, weights, self.loss,
                                             self.beta, x_prev)
        err = float(np.mean(np.sqrt(np.einsum('kd,kd->k', res.residuals, res.residuals))))
        return OptimizerResult(res.x, self.map.q_of(res.x), res.cost, err, res.iterations,
                               res.evaluations, res.converged)

    def evaluate(self, keypoints: np.ndarray, x: np.ndarray, x_prev: np.ndarray | None = None) -> tuple[float, float]:
        """``(cost, error_m)`` of a given solution (for comparisons); stateless for DexPilot."""
        targets, weights = self.prepare_stateless(np.asarray(keypoints, dtype=float))
        r = self.residual_fn(targets)(np.asarray(x, dtype=float))[0]
        xp = x if x_prev is None else x_prev
        cost = RobustGaussNewton.cost(r, x, weights, self.loss, self.beta, xp)
        return cost, float(np.mean(np.linalg.norm(r, axis=1)))

    def prepare_stateless(self, keypoints: np.ndarray):
        return self.prepare(keypoints)

    def reset(self) -> None:
        """Forget per-sequence state (DexPilot's pinch flags)."""


def _link_index(links: list[str], names: list[str]) -> np.ndarray:
    return np.array([links.index(n) for n in names], dtype=int)


def _selection(n_links: int, plus: np.ndarray, minus: np.ndarray | None = None) -> np.ndarray:
    """S (k x n_links) with S[i, plus_i] += 1 and S[i, minus_i] -= 1."""
    S = np.zeros((len(plus), n_links))
    S[np.arange(len(plus)), plus] += 1.0
    if minus is not None:
        S[np.arange(len(minus)), minus] -= 1.0
    return S


class VectorOptimizer(Optimizer):
    kind = 'vector'

    def __init__(self, hand, joint_map, origin_links: list[str], task_links: list[str],
                 human_indices: np.ndarray, loss, smoothness, scaling: float = 1.0,
                 weights: np.ndarray | None = None, solver=None) -> None:
        human_indices = np.asarray(human_indices, dtype=int)
        if len(origin_links) != len(task_links) or human_indices.shape != (2, len(task_links)):
            raise ValueError(f'vector retargeting needs as many origin links ({len(origin_links)}) as task links '
                             f'({len(task_links)}) and human indices of shape (2, {len(task_links)}), got '
                             f'{human_indices.shape}')
        links = list(dict.fromkeys(list(origin_links) + list(task_links)))
        super().__init__(hand, joint_map, links, loss, smoothness, solver)
        self.origin_links, self.task_links = list(origin_links), list(task_links)
        self.io = _link_index(links, origin_links)
        self.it = _link_index(links, task_links)
        self.S = _selection(len(links), self.it, self.io)
        self.human = human_indices
        self.scaling = float(scaling)
        k = len(task_links)
        w = np.ones(k) if weights is None else np.asarray(weights, dtype=float)
        self.weights = w / k                     # mean over the vectors, as the peer

    def prepare(self, kp):
        return self.scaling * (kp[self.human[1]] - kp[self.human[0]]), self.weights

    def residuals(self, P, J, targets):
        return P[self.it] - P[self.io] - targets, J[self.it] - J[self.io]


class PositionOptimizer(Optimizer):
    kind = 'position'

    def __init__(self, hand, joint_map, links: list[str], human_indices, loss, smoothness,
                 scaling: float = 1.0, offset=(0.0, 0.0, 0.0), weights=None, solver=None) -> None:
        human_indices = np.asarray(human_indices, dtype=int).reshape(-1)
        if human_indices.shape != (len(links),):
            raise ValueError(f'position retargeting needs one human index per link: {len(links)} links, '
                             f'{human_indices.shape[0]} indices')
        uniq = list(dict.fromkeys(links))
        super().__init__(hand, joint_map, uniq, loss, smoothness, solver)
        self.idx = _link_index(uniq, list(links))
        self.S = _selection(len(uniq), self.idx)
        self.human = human_indices
        self.scaling = float(scaling)
        self.offset = np.asarray(offset, dtype=float)
        w = np.ones(len(links)) if weights is None else np.asarray(weights, dtype=float)
        self.weights = w / len(links)

    def prepare(self, kp):
        return self.scaling * kp[self.human] + self.offset, self.weights

    def residuals(self, P, J, targets):
        return P[self.idx] - targets, J[self.idx]


class DexPilotOptimizer(Optimizer):
    """DexPilot-style retargeting for 2-5 fingers (thumb first in ``fingertip_links``).

    Vectors: every fingertip pair (i < j: from finger j to finger i) then wrist
    to every fingertip. Pair (thumb, j) is *projected* (target = its human
    direction times ``eta1``, weight ``w_thumb_pair``) once the human distance
    drops below ``project_dist`` and stays so until it exceeds ``escape_dist``.
    A pair of two non-thumb fingers is projected (target length ``eta2``,
    weight ``w_finger_pair``) while both are pinched with the thumb and their
    human distance is at most ``project_dist``. Wrist-to-tip vectors get
    weight ``n_pairs + n_fingers``, non-projected pairs 1; all divided by the
    number of vectors. Projected targets are not scaled (they are contact
    distances on the robot).
    """

    kind = 'dexpilot'

    def __init__(self, hand, joint_map, wrist_link: str, fingertip_links: list[str], loss, smoothness,
                 scaling: float = 1.0, human_fingertips: list[int] | None = None, project_dist: float = 0.03,
                 escape_dist: float = 0.05, eta1: float = 1e-4, eta2: float = 3e-2,
                 w_thumb_pair: float = 200.0, w_finger_pair: float = 400.0, solver=None) -> None:
        n = len(fingertip_links)
        if not 2 <= n <= 5:
            raise ValueError(f'DexPilot retargeting needs 2 to 5 fingertip links, got {n}')
        if escape_dist < project_dist:
            raise ValueError(f'escape_dist ({escape_dist}) must be >= project_dist ({project_dist})')
        links = [wrist_link] + list(fingertip_links)
        super().__init__(hand, joint_map, links, loss, smoothness, solver)
        human = list(human_fingertips) if human_fingertips is not None else [4, 8, 12, 16, 20][:n]
        if len(human) != n:
            raise ValueError(f'DexPilot: {n} fingertip links but {len(human)} human fingertip indices')
        pts = [0] + human                         # human keypoint of each link (wrist = 0)
        origin, task = [], []
        for i in range(1, n):                     # pairs, thumb pairs first
            for j in range(i + 1, n + 1):
                origin.append(j)
                task.append(i)
        self.n_pairs = len(origin)
        self.n_thumb = n - 1
        for i in range(1, n + 1):
            origin.append(0)
            task.append(i)
        self.io = np.array(origin)
        self.it = np.array(task)
        self.S = _selection(len(links), self.it, self.io)
        self.h_origin = np.array([pts[i] for i in origin])
        self.h_task = np.array([pts[i] for i in task])
        # finger-finger pair p <-> the two thumb pairs of its fingers
        thumb_pair_of = {j: idx for idx, (o, t) in enumerate(zip(origin[:self.n_thumb], task[:self.n_thumb]))
                         for j in (o,)}
        self.ff_a = np.array([thumb_pair_of[t] for o, t in zip(origin[self.n_thumb:self.n_pairs],
                                                              task[self.n_thumb:self.n_pairs])], dtype=int)
        self.ff_b = np.array([thumb_pair_of[o] for o, t in zip(origin[self.n_thumb:self.n_pairs],
                                                              task[self.n_thumb:self.n_pairs])], dtype=int)
        self.scaling = float(scaling)
        self.project_dist, self.escape_dist = float(project_dist), float(escape_dist)
        self.eta = np.array([eta1] * self.n_thumb + [eta2] * (self.n_pairs - self.n_thumb))
        self.w_high = np.array([w_thumb_pair] * self.n_thumb + [w_finger_pair] * (self.n_pairs - self.n_thumb))
        self.projected = np.zeros(self.n_pairs, dtype=bool)
        self.n_vectors = len(origin)

    def reset(self) -> None:
        self.projected[:] = False

    def _targets(self, kp, projected):
        v = kp[self.h_task] - kp[self.h_origin]
        dist = np.linalg.norm(v[:self.n_pairs], axis=1)
        targets = self.scaling * v
        pv = v[:self.n_pairs] / (dist[:, None] + 1e-9) * self.eta[:, None]
        targets[:self.n_pairs] = np.where(projected[:, None], pv, targets[:self.n_pairs])
        w = np.ones(self.n_vectors)
        w[:self.n_pairs] = np.where(projected, self.w_high, 1.0)
        w[self.n_pairs:] = self.n_pairs + (self.n_vectors - self.n_pairs)
        return targets, w / self.n_vectors

    def update_pinch(self, kp) -> np.ndarray:
        v = kp[self.h_task[:self.n_pairs]] - kp[self.h_origin[:self.n_pairs]]
        dist = np.linalg.norm(v, axis=1)
        t = slice(0, self.n_thumb)
        p = self.projected
        p[t] = np.where(dist[t] < self.project_dist, True, np.where(dist[t] > self.escape_dist, False, p[t]))
        if self.n_pairs > self.n_thumb:
            p[self.n_thumb:] = p[self.ff_a] & p[self.ff_b] & (dist[self.n_thumb:] <= self.project_dist)
        return p

    def prepare(self, kp):
        return self._targets(kp, self.update_pinch(kp))

    def prepare_stateless(self, kp):
        return self._targets(kp, self.projected.copy())

    def residuals(self, P, J, targets):
        return P[self.it] - P[self.io] - targets, J[self.it] - J[self.io]


class DistanceOptimizer(Optimizer):
    """Distances between link pairs follow scaled human keypoint distances (grippers)."""

    kind = 'distance'

    def __init__(self, hand, joint_map, link_pairs: list[tuple[str, str]], human_pairs: list[tuple[int, int]],
                 loss, smoothness, scaling: float = 1.0, offset: float = 0.0, solver=None) -> None:
        if len(link_pairs) != len(human_pairs) or not link_pairs:
            raise ValueError(f'distance retargeting needs one human pair per link pair, got {len(link_pairs)} '
                             f'link pairs and {len(human_pairs)} human pairs')
        links = list(dict.fromkeys([n for pair in link_pairs for n in pair]))
        super().__init__(hand, joint_map, links, loss, smoothness, solver)
        self.ia = _link_index(links, [a for a, _ in link_pairs])
        self.ib = _link_index(links, [b for _, b in link_pairs])
        hp = np.asarray(human_pairs, dtype=int)
        self.ha, self.hb = hp[:, 0], hp[:, 1]
        self.scaling, self.offset = float(scaling), float(offset)
        self.weights = np.ones(len(link_pairs)) / len(link_pairs)

    def prepare(self, kp):
        d = np.linalg.norm(kp[self.ha] - kp[self.hb], axis=1)
        return np.maximum(self.scaling * d + self.offset, 0.0), self.weights

    def residuals(self, P, J, targets):
        v = P[self.ia] - P[self.ib]
        dist = np.linalg.norm(v, axis=1)
        u = v / np.maximum(dist, 1e-9)[:, None]
        Jd = np.einsum('kd,kdn->kn', u, J[self.ia] - J[self.ib])
        return (dist - targets)[:, None], Jd[:, None, :]
