"""Scene files: moved to :mod:`anyteleop_core.scenes` (shared with the web viewer); re-exported here."""
from anyteleop_core.scenes import (MODELS, RANDOM_KEYS, SHAPES, ObjectSpec, PhysicsSpec, Pose, Randomization,
                                      RobotSpec, SceneConfigError, SceneSpec, TableSpec, list_scenes, load_scene,
                                      override_robots, parse_pose, parse_randomization, parse_scene, scene_path)

__all__ = ['MODELS', 'RANDOM_KEYS', 'SHAPES', 'ObjectSpec', 'PhysicsSpec', 'Pose', 'Randomization', 'RobotSpec',
           'SceneConfigError', 'SceneSpec', 'TableSpec', 'list_scenes', 'load_scene', 'override_robots', 'parse_pose',
           'parse_randomization', 'parse_scene', 'scene_path']
