"""Shared fixtures of the motion tests: generators are built once per robot per session."""
from __future__ import annotations

import functools

import pytest

from anyteleop_core.robots import list_robots

ROBOTS = [r for r in list_robots()]


@functools.lru_cache(maxsize=None)
def _generator(name: str):
    from anyteleop_motion.generator import MotionGenerator
    return MotionGenerator(name)


@pytest.fixture
def make_generator():
    """A fresh MotionGenerator per call (the robot model build is cheap; state must not leak)."""
    from anyteleop_motion.generator import MotionGenerator
    return MotionGenerator


@pytest.fixture(scope='session')
def cached_generator():
    """A shared generator per robot, for read-only use (model, collision model)."""
    return _generator
