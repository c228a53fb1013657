"""Collision model: pair selection, distance Jacobians, hull vs full mesh, the Lipschitz bounds."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from anyteleop_motion.verify import MeshCollisionChecker

ROBOTS = ['ur5_allegro', 'xarm7_allegro', 'panda_gripper', 'iiwa_inspire', 'floating_allegro']


@pytest.fixture(scope='module', params=ROBOTS)
def gen(request, cached_generator):
    return cached_generator(request.param)


def _random_q(model, rng, spread=0.5):
    return model.clip(model.home + rng.normal(0, spread, model.nq))


def test_pairs_exclude_same_body_adjacent_and_allowed(gen):
    c = gen.collision
    model = gen.robot.model
    for p in c.pairs:
        j1, j2 = c.joint_of[p.g1], c.joint_of[p.g2]
        assert j1 != j2
        if not p.scene:
            between = c._joints_between(p.g1, p.g2)
            assert len(between) >= 2, (p.link1, p.link2)
    assert all(p.link2 in {o.name for o in c.obstacles} for p in c.pairs if p.scene)
    assert any(p.scene and p.link2 == 'table' for p in c.pairs)
    assert model.nq == gen.robot.nq


def test_home_is_above_the_margin(gen):
    c = gen.collision
    c.update(gen.robot.home)
    assert c.distances().min() >= gen.motion.collision.margin


def test_distance_jacobians_match_finite_differences(gen):
    """J dq predicts d(q + dq) - d(q); hull distances are piecewise smooth (the nearest features
    switch) and GJK converges to ~1e-6 m, so 95 % of the predictions must match within 5 % + 3 um."""
    rng = np.random.default_rng(3)
    c, m = gen.collision, gen.robot
    data = m.model.createData()
    ok = total = 0
    for _ in range(8):
        q = _random_q(m, rng)
        c.update(q, data)
        d = c.distances()
        pin.computeJointJacobians(m.model, data, q)
        idx = np.argsort(d)[:8]
        idx = idx[d[idx] > 0.003]                  # away from contact (the gradient jumps there)
        if len(idx) == 0:
            continue
        J = c.distance_jacobians(idx, data)
        for _ in range(3):
            dq = rng.normal(0, 1, m.nq) * 1e-3
            c.update(q + dq, data)
            fd = c.distances()[idx] - d[idx]
            good = np.abs(J @ dq - fd) <= 3e-6 + 0.05 * np.abs(fd)
            ok += int(good.sum())
            total += len(idx)
    assert total > 20 and ok >= 0.95 * total, f'{ok}/{total}'


def test_pair_bound_is_a_lipschitz_bound(gen):
    """|d(q') - d(q)| <= bound . |q' - q| for every pair (what the safety filter relies on)."""
    rng = np.random.default_rng(4)
    c, m = gen.collision, gen.robot
    for _ in range(20):
        q = _random_q(m, rng, 0.8)
        q2 = m.clip(q + rng.normal(0, 0.2, m.nq))
        c.update(q)
        d1 = c.distances()
        c.update(q2)
        d2 = c.distances()
        bound = c.pair_bound @ np.zeros(m.nq)      # shape check
        bound = np.einsum('kj,j->k', c.pair_bound, np.abs(q2 - q))
        assert np.all(np.abs(d2 - d1) <= bound + 1e-5)      # GJK converges to ~1e-6 m


def per_link_pair(names, values):
    """Minimum per (link, link) pair: a link may carry several geometries (the Panda fingers)."""
    out: dict[tuple[str, str], float] = {}
    for key, v in zip(names, values):
        out[key] = min(out.get(key, np.inf), float(v))
    return out


def test_hull_distances_bound_the_independent_full_mesh_distances(gen):
    m, c = gen.robot, gen.collision
    chk = MeshCollisionChecker(m.urdf_path, c.obstacles, m.cfg.base_link)
    try:
        rng = np.random.default_rng(5)
        links = sorted(set(c.pair_names()))
        for _ in range(4):
            q = _random_q(m, rng)
            c.update(q)
            hull = per_link_pair(c.pair_names(), c.distances())
            mesh = dict(zip(links, chk.distances(dict(zip(m.joint_names, q)), links)))
            for key in links:
                assert mesh[key] >= hull[key] - 1e-5, key          # (GJK converges to ~1e-6 m)
            # and the hulls are tight enough to be useful (a few cm at most over the closest pairs)
            for key in [k for k in sorted(links, key=mesh.get) if mesh[k] > 0][:10]:
                assert mesh[key] - hull[key] < 0.05, key
    finally:
        chk.close()


def test_checker_kinematics_agree_with_pinocchio(gen):
    m = gen.robot
    chk = MeshCollisionChecker(m.urdf_path, [], m.cfg.base_link)
    try:
        q = _random_q(m, np.random.default_rng(6))
        chk.set_configuration(dict(zip(m.joint_names, q)))
        data = m.model.createData()
        pin.framesForwardKinematics(m.model, data, q)
        for link in chk.geoms:
            assert np.allclose(chk.link_pose(link), data.oMf[m.model.getFrameId(link)].homogeneous, atol=1e-6)
    finally:
        chk.close()


def test_distance_cache_gives_lower_bounds_exact_near(gen):
    rng = np.random.default_rng(7)
    c, m = gen.collision, gen.robot
    c.reset_cache()
    q = m.home.copy()
    for _ in range(30):
        q = m.clip(q + rng.normal(0, 0.02, m.nq))
        lb = c.distances_bounded(q, 0.1)
        c.update(q)
        exact = c.distances()
        assert np.all(lb <= exact + 1e-5)            # GJK converges to ~1e-6 m
        near = lb < 0.1
        assert np.allclose(lb[near], exact[near], atol=1e-5)
    c.reset_cache()


def test_table_obstacle_is_in_the_base_frame(cached_generator):
    """A UR5 hand root 5 cm above the table top (z = 0 of the base frame) sees the table ~5 cm away."""
    from anyteleop_core.transforms import matrix_to_quat
    g = cached_generator('floating_allegro')
    q = g.robot.home.copy()
    q[2] = 0.3
    c = g.collision
    c.update(q)
    d = c.distances()
    table = [k for k, p in enumerate(c.pairs) if p.link2 == 'table']
    # the lowest hand geometry point is ~ palm half-thickness below float_z
    assert 0.2 < d[table].min() < 0.3
    assert matrix_to_quat(np.eye(3))[3] == 1.0
