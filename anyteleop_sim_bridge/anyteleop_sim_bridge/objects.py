"""Authored task objects as URDF text (pure Python, no pybullet, no rclpy).

Every object of the task scenes is built here from primitives (boxes,
cylinders, spheres); nothing is downloaded. Each builder returns the URDF of
one model; :func:`write_urdf` caches it content-addressed on disk so pybullet
can load it.

Frames (each model's root link):

* ``box``, ``cylinder``, ``sphere``: origin at the geometric centre.
* ``mug``: origin at the centre of its body cylinder (also its centre of
  mass), +z the mug axis (towards the opening), handle on +x.
* ``door``: origin on the floor of the door frame, at the hinge line; the
  door panel lies in the x-z plane, extends along +x from the hinge, and
  opens towards -y (a pull from the -y side) on joint ``door_hinge``
  (0 closed, positive open). The lever handle sits on the -y face at the
  free edge on joint ``door_lever`` (0 horizontal pointing towards the hinge,
  positive = turned down).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from anyteleop_core.robots import write_cached_urdf


def _fmt(v) -> str:
    return ' '.join(f'{float(x):.6g}' for x in v)


@dataclass(frozen=True)
class Inertia:
    mass: float
    ixx: float
    iyy: float
    izz: float
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)


def box_inertia(mass: float, size) -> Inertia:
    x, y, z = size
    return Inertia(mass, mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12)


def cylinder_inertia(mass: float, radius: float, length: float, com=(0.0, 0.0, 0.0)) -> Inertia:
    side = mass * (3 * radius * radius + length * length) / 12
    return Inertia(mass, side, side, mass * radius * radius / 2, tuple(com))


def sphere_inertia(mass: float, radius: float) -> Inertia:
    i = 2 * mass * radius * radius / 5
    return Inertia(mass, i, i, i)


class UrdfBuilder:
    """Minimal URDF writer: links with primitive visual/collision shapes, joints."""

    def __init__(self, name: str) -> None:
        self.root = ET.Element('robot', name=name)
        self._materials: set[str] = set()

    def material(self, name: str, rgba) -> str:
        if name not in self._materials:
            m = ET.SubElement(self.root, 'material', name=name)
            ET.SubElement(m, 'color', rgba=_fmt(rgba))
            self._materials.add(name)
        return name

    def link(self, name: str, inertia: Inertia | None = None) -> ET.Element:
        link = ET.SubElement(self.root, 'link', name=name)
        if inertia is not None:
            inertial = ET.SubElement(link, 'inertial')
            ET.SubElement(inertial, 'origin', xyz=_fmt(inertia.com), rpy='0 0 0')
            ET.SubElement(inertial, 'mass', value=f'{inertia.mass:.6g}')
            ET.SubElement(inertial, 'inertia', ixx=f'{inertia.ixx:.6g}', iyy=f'{inertia.iyy:.6g}',
                          izz=f'{inertia.izz:.6g}', ixy='0', ixz='0', iyz='0')
        return link

    @staticmethod
    def _geometry(parent: ET.Element, shape: str, dims: dict) -> None:
        g = ET.SubElement(parent, 'geometry')
        if shape == 'box':
            ET.SubElement(g, 'box', size=_fmt(dims['size']))
        elif shape == 'cylinder':
            ET.SubElement(g, 'cylinder', radius=f"{dims['radius']:.6g}", length=f"{dims['length']:.6g}")
        elif shape == 'sphere':
            ET.SubElement(g, 'sphere', radius=f"{dims['radius']:.6g}")
        else:
            raise ValueError(f'unknown primitive {shape!r}')

    def shape(self, link: ET.Element, shape: str, xyz=(0, 0, 0), rpy=(0, 0, 0), material: str | None = None,
              collision: bool = True, visual: bool = True, **dims) -> None:
        if visual:
            v = ET.SubElement(link, 'visual')
            ET.SubElement(v, 'origin', xyz=_fmt(xyz), rpy=_fmt(rpy))
            self._geometry(v, shape, dims)
            if material:
                ET.SubElement(v, 'material', name=material)
        if collision:
            c = ET.SubElement(link, 'collision')
            ET.SubElement(c, 'origin', xyz=_fmt(xyz), rpy=_fmt(rpy))
            self._geometry(c, shape, dims)

    def joint(self, name: str, kind: str, parent: str, child: str, xyz=(0, 0, 0), rpy=(0, 0, 0),
              axis=(0, 0, 1), lower: float = 0.0, upper: float = 0.0, effort: float = 100.0,
              velocity: float = 10.0) -> None:
        j = ET.SubElement(self.root, 'joint', name=name, type=kind)
        ET.SubElement(j, 'parent', link=parent)
        ET.SubElement(j, 'child', link=child)
        ET.SubElement(j, 'origin', xyz=_fmt(xyz), rpy=_fmt(rpy))
        if kind != 'fixed':
            ET.SubElement(j, 'axis', xyz=_fmt(axis))
            ET.SubElement(j, 'limit', lower=f'{lower:.6g}', upper=f'{upper:.6g}',
                          effort=f'{effort:.6g}', velocity=f'{velocity:.6g}')

    def text(self) -> str:
        return ET.tostring(self.root, encoding='unicode')


# ----------------------------------------------------------------------------- single rigid objects

def box_urdf(size=(0.05, 0.05, 0.05), mass: float = 0.1, rgba=(0.8, 0.3, 0.2, 1.0), name: str = 'box') -> str:
    b = UrdfBuilder(name)
    m = b.material(f'{name}_color', rgba)
    link = b.link('body', box_inertia(mass, size))
    b.shape(link, 'box', material=m, size=size)
    return b.text()


def cylinder_urdf(radius: float = 0.03, length: float = 0.1, mass: float = 0.1,
                  rgba=(0.2, 0.5, 0.8, 1.0), name: str = 'cylinder') -> str:
    b = UrdfBuilder(name)
    m = b.material(f'{name}_color', rgba)
    link = b.link('body', cylinder_inertia(mass, radius, length))
    b.shape(link, 'cylinder', material=m, radius=radius, length=length)
    return b.text()


def sphere_urdf(radius: float = 0.03, mass: float = 0.1, rgba=(0.3, 0.7, 0.3, 1.0), name: str = 'sphere') -> str:
    b = UrdfBuilder(name)
    m = b.material(f'{name}_color', rgba)
    link = b.link('body', sphere_inertia(mass, radius))
    b.shape(link, 'sphere', material=m, radius=radius)
    return b.text()


def marker_urdf(radius: float = 0.02, rgba=(0.1, 0.9, 0.1, 0.5), name: str = 'marker') -> str:
    """A visual-only sphere (no collision, no mass): a target position marker."""
    b = UrdfBuilder(name)
    m = b.material(f'{name}_color', rgba)
    link = b.link('body', Inertia(0.001, 1e-7, 1e-7, 1e-7))
    b.shape(link, 'sphere', material=m, collision=False, radius=radius)
    return b.text()


def mug_urdf(radius: float = 0.04, height: float = 0.10, wall: float = 0.006, bottom: float = 0.008,
             mass: float = 0.15, segments: int = 16, handle: bool = True,
             rgba=(0.9, 0.9, 0.85, 1.0), name: str = 'mug') -> str:
    """A mug: a ring of ``segments`` wall boxes on a bottom disc, a C-shaped handle on +x."""
    if segments < 6:
        raise ValueError('a mug needs at least 6 wall segments')
    b = UrdfBuilder(name)
    m = b.material(f'{name}_color', rgba)
    link = b.link('body', cylinder_inertia(mass, radius, height))
    z0 = -height / 2          # the bottom face
    b.shape(link, 'cylinder', xyz=(0, 0, z0 + bottom / 2), material=m, radius=radius, length=bottom)
    mid = radius - wall / 2
    # chord width that closes the ring (slight overlap)
    width = 2 * radius * math.tan(math.pi / segments) * 1.02
    for k in range(segments):
        a = 2 * math.pi * k / segments
        b.shape(link, 'box', xyz=(mid * math.cos(a), mid * math.sin(a), 0.0), rpy=(0, 0, a),
                material=m, size=(wall, width, height))
    if handle:
        t = 0.012           # handle bar thickness
        reach = 0.035       # how far the handle stands out of the wall
        span = height * 0.6
        zc = z0 + height * 0.55
        b.shape(link, 'box', xyz=(radius + reach - t / 2, 0, zc), material=m, size=(t, t, span))
        for dz in (-span / 2 + t / 2, span / 2 - t / 2):
            b.shape(link, 'box', xyz=(radius + (reach - t) / 2, 0, zc + dz), material=m,
                    size=(reach - t + 0.004, t, t))
    return b.text()


def table_urdf(size=(1.2, 1.6, 0.05), rgba=(0.55, 0.4, 0.3, 1.0), name: str = 'table') -> str:
    """A table top (a static box; the caller loads it with a fixed base)."""
    b = UrdfBuilder(name)
    m = b.material(f'{name}_color', rgba)
    link = b.link('top', box_inertia(10.0, size))
    b.shape(link, 'box', material=m, size=size)
    return b.text()


# ----------------------------------------------------------------------------- the door

@dataclass(frozen=True)
class DoorGeometry:
    width: float = 0.40        # panel width along +x from the hinge
    height: float = 0.50       # panel height
    thickness: float = 0.025
    gap: float = 0.004         # clearance between panel and frame
    post: float = 0.04         # frame post / lintel thickness
    lever_height: float = 0.25  # lever axis height above the frame floor
    lever_inset: float = 0.06  # lever axis distance from the panel's free edge
    lever_length: float = 0.10  # handle bar length (towards the hinge)
    lever_standoff: float = 0.05  # handle bar distance in front of the panel
    lever_radius: float = 0.011
    panel_mass: float = 1.0
    lever_mass: float = 0.1
    max_open: float = 1.7       # hinge upper limit, rad
    max_lever: float = 1.0      # lever upper limit, rad


def door_urdf(g: DoorGeometry = DoorGeometry(), name: str = 'door') -> str:
    """A door frame (root, fixed), a panel on ``door_hinge`` and a lever on ``door_lever``."""
    b = UrdfBuilder(name)
    frame_m = b.material('door_frame', (0.45, 0.35, 0.3, 1.0))
    panel_m = b.material('door_panel', (0.75, 0.6, 0.4, 1.0))
    lever_m = b.material('door_lever', (0.7, 0.7, 0.75, 1.0))
    frame = b.link('frame', box_inertia(5.0, (g.width, 0.05, g.height)))
    # hinge-side post, free-side post, lintel; thick in y so the closed panel rests in them
    depth = g.thickness + 0.02
    b.shape(frame, 'box', xyz=(-g.gap - g.post / 2, 0, (g.height + g.post) / 2), material=frame_m,
            size=(g.post, depth, g.height + g.post))
    b.shape(frame, 'box', xyz=(g.width + g.gap + g.post / 2, 0, (g.height + g.post) / 2), material=frame_m,
            size=(g.post, depth, g.height + g.post))
    b.shape(frame, 'box', xyz=(g.width / 2, 0, g.height + g.gap + g.post / 2), material=frame_m,
            size=(g.width + 2 * (g.gap + g.post), depth, g.post))
    # a door stop on the +y side of the free post: the panel cannot swing through to +y
    b.shape(frame, 'box', xyz=(g.width - 0.01, depth / 2 + 0.005, g.height / 2), material=frame_m,
            size=(0.03, 0.01, g.height * 0.8))
    pi = box_inertia(g.panel_mass, (g.width, g.thickness, g.height))
    panel = b.link('panel', Inertia(pi.mass, pi.ixx, pi.iyy, pi.izz, com=(g.width / 2, 0.0, g.height / 2)))
    b.shape(panel, 'box', xyz=(g.width / 2, 0, g.height / 2), material=panel_m,
            size=(g.width, g.thickness, g.height))
    # the hinge: z axis at x=0; opening swings the free edge towards -y, i.e. rotation about -z
    b.joint('door_hinge', 'revolute', 'frame', 'panel', xyz=(0, 0, g.gap), axis=(0, 0, -1),
            lower=0.0, upper=g.max_open, effort=50.0, velocity=3.0)
    lever = b.link('lever', cylinder_inertia(g.lever_mass, g.lever_radius, g.lever_length,
                                             com=(-g.lever_length / 2, -g.lever_standoff, 0.0)))
    # spindle from the panel face to the handle bar, then the bar pointing towards the hinge (-x)
    b.shape(lever, 'cylinder', xyz=(0, -g.lever_standoff / 2 - g.thickness / 4, 0), rpy=(math.pi / 2, 0, 0),
            material=lever_m, radius=g.lever_radius * 0.8, length=g.lever_standoff + g.thickness / 2)
    b.shape(lever, 'cylinder', xyz=(-g.lever_length / 2, -g.lever_standoff, 0), rpy=(0, math.pi / 2, 0),
            material=lever_m, radius=g.lever_radius, length=g.lever_length)
    # lever joint axis = the door normal; the bar points to -x, so a positive rotation about -y
    # moves its free end down (checked in the tests)
    b.joint('door_lever', 'revolute', 'panel', 'lever', xyz=(g.width - g.lever_inset, -g.thickness / 2,
                                                             g.lever_height - g.gap),
            axis=(0, -1, 0), lower=0.0, upper=g.max_lever, effort=5.0, velocity=5.0)
    return b.text()


# ----------------------------------------------------------------------------- caching

def write_urdf(text: str, name: str, cache_dir: str | Path | None = None) -> Path:
    """Write URDF text to a content-addressed cache file and return its path."""
    return write_cached_urdf(text, name, 'objects', cache_dir)
