"""Shared fixtures of the motion tests: generators are built once per robot per session.

Each robot stands in a provided scene (robot slot robot0), so its collision world is that
scene's static geometry (the table)."""
from __future__ import annotations

import functools

import pytest

from anyteleop_core.robots import list_robots

ROBOTS = [r for r in list_robots()]
#: the scene each robot stands in (slot robot0): the floating hand has its own, the arms the relocate scene
SCENE_OF = {'floating_allegro': 'relocate_floating'}


def in_scene(robot, motion=None, **kw):
    """A MotionGenerator of ``robot`` (a name or a RobotConfig) in slot robot0 of its scene."""
    from anyteleop_motion.generator import MotionGenerator
    name = robot if isinstance(robot, str) else robot.name
    return MotionGenerator(robot, motion, scene=SCENE_OF.get(name, 'relocate'), **kw)


@functools.lru_cache(maxsize=None)
def _generator(name: str):
    return in_scene(name)


@pytest.fixture
def make_generator():
    """A fresh MotionGenerator per call, placed in its scene (the robot model build is cheap; state must not
    leak)."""
    return in_scene


@pytest.fixture(scope='session')
def cached_generator():
    """A shared generator per robot, for read-only use (model, collision model)."""
    return _generator
