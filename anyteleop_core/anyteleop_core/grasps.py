"""Grasp geometry of the Allegro (right) palm, shared by the sim's scripted solvers and the synthetic operator.

Pure numpy. Frames: the palm frame is the Allegro's ``palm_link`` (the hand root of the robot configs:
+x the palm normal, +y towards the thumb/index side, +z along the fingers); positions and rotations
are in one world-aligned frame chosen by the caller (the sim's world, or a robot's base frame).

A lateral power grasp of a cylinder (:func:`lateral_pick`) is a list of :class:`Waypoint` s: above
the pre-grasp, pre-grasp, at the grasp, thumb in, power grasp, settle, lift. Each names the palm
pose, the robot-hand posture (``open``, ``thumb_in``, ``power``; None keeps the current one) and the
time a scripted controller gives it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The palm of the lateral (side) power grasp: palm normal (+x palm) along world +y,
#: fingers (+z palm) along world +x, thumb side (+y palm) up.
LATERAL = np.column_stack([(0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)])
#: The same grasp from the other side: palm normal along world -y, fingers +x, thumb down.
LATERAL_MIRRORED = np.column_stack([(0.0, -1.0, 0.0), (0.0, 0.0, -1.0), (1.0, 0.0, 0.0)])

#: pre-grasp stand-off along the approach direction, and the extra height above it (m)
APPROACH_STANDOFF = 0.12
APPROACH_ABOVE = 0.06


def grasp_offset(radius: float, along: float = -0.015) -> np.ndarray:
    """Where a cylinder of ``radius`` sits in the palm frame in the lateral power grasp.

    ``along`` is the grasp point's offset along the palm's y axis (the cylinder axis).
    """
    return np.array([0.011 + radius + 0.005, along, -0.036])


@dataclass(frozen=True)
class Waypoint:
    """One palm target of a grasp: ``name``, position (3), rotation (3x3), robot posture, scripted time (s)."""
    name: str
    position: np.ndarray
    rotation: np.ndarray
    posture: str | None
    duration: float


def lateral_pick(center: np.ndarray, radius: float, R: np.ndarray, approach: np.ndarray,
                 lift: float = 0.15, lift_s: float = 1.0) -> list[Waypoint]:
    """The lateral power grasp of a cylinder whose grasp point (on its axis) is ``center``.

    ``R``: the palm rotation (e.g. :data:`LATERAL`); ``approach``: the unit direction the palm comes
    from; ``lift`` (m, 0 = no lift) raises the palm along +z at the end.
    """
    grasp = np.asarray(center, dtype=float) - R @ grasp_offset(radius)
    back = grasp - APPROACH_STANDOFF * np.asarray(approach, dtype=float)
    out = [Waypoint('above', back + [0.0, 0.0, APPROACH_ABOVE], R, 'open', 1.5),
           Waypoint('pregrasp', back, R, 'open', 0.6),
           Waypoint('reach', grasp, R, 'open', 1.0),
           Waypoint('thumb_in', grasp, R, 'thumb_in', 0.4),
           Waypoint('close', grasp, R, 'power', 0.8),
           Waypoint('settle', grasp, R, None, 0.3)]
    if lift:
        out.append(Waypoint('lift', grasp + [0.0, 0.0, lift], R, None, lift_s))
    return out
