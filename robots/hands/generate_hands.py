#!/usr/bin/env python3
"""Writes the project's robot hand URDFs (robots/hands/*.urdf) from the specs below.

Run from anywhere: ``python robots/hands/generate_hands.py``. The URDFs are
committed; this script is how they were made and how to change them
consistently (geometry, inertials and mirrored left hands come from one spec).

Conventions (the same as the human wrist frame of anyteleop_core.hand, so
vector retargeting needs no extra rotation): the root link's +z points from
the wrist along the fingers, +x is the palm normal on the palm side (fingers
flex towards +x), +y points towards the thumb on a right hand. Left hands are
the mirror image (y -> -y). Geometry is primitive (boxes, cylinders, spheres)
for both visual and collision; inertials are those of the primitives with the
link's mass. Dimensions, ranges and masses approximate the published
specifications named in each spec (see docs/retargeting.md).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


# ----------------------------------------------------------------------------- math

def rpy_to_matrix(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def matrix_to_rpy(R):
    pitch = math.asin(-max(-1.0, min(1.0, R[2, 0])))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:
        roll, yaw = math.atan2(-R[1, 2], R[1, 1]), 0.0
    return roll, pitch, yaw


MIRROR = np.diag([1.0, -1.0, 1.0])


# ----------------------------------------------------------------------------- spec

@dataclass
class Geom:
    kind: str                  # box (size xyz) | cylinder (radius, length along z) | sphere (radius)
    size: tuple
    xyz: tuple = (0.0, 0.0, 0.0)
    rpy: tuple = (0.0, 0.0, 0.0)


@dataclass
class Link:
    name: str
    mass: float
    geoms: list[Geom] = field(default_factory=list)
    color: str = '0.75 0.75 0.78 1'


@dataclass
class Joint:
    name: str
    parent: str
    child: str
    kind: str = 'revolute'     # revolute | prismatic | fixed
    xyz: tuple = (0.0, 0.0, 0.0)
    rpy: tuple = (0.0, 0.0, 0.0)
    axis: tuple = (0.0, 1.0, 0.0)
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 1.0
    velocity: float = 3.0
    mimic: tuple | None = None  # (source joint, multiplier, offset)


@dataclass
class Hand:
    name: str
    source: str
    links: list[Link]
    joints: list[Joint]


def inertia(link: Link):
    """Mass-weighted primitive inertia about the link origin's centroid (first geometry dominant)."""
    vols, tensors, centres = [], [], []
    for g in link.geoms:
        if g.kind == 'box':
            x, y, z = g.size
            v = x * y * z
            Ic = np.diag([y * y + z * z, x * x + z * z, x * x + y * y]) / 12.0
        elif g.kind == 'cylinder':
            r, h = g.size
            v = math.pi * r * r * h
            Ic = np.diag([(3 * r * r + h * h) / 12.0, (3 * r * r + h * h) / 12.0, r * r / 2.0])
        else:
            r = g.size[0]
            v = 4.0 / 3.0 * math.pi * r ** 3
            Ic = np.eye(3) * 0.4 * r * r
        R = rpy_to_matrix(*g.rpy)
        vols.append(v)
        tensors.append(R @ Ic @ R.T)
        centres.append(np.array(g.xyz, dtype=float))
    vols = np.array(vols)
    share = vols / vols.sum()
    com = sum(s * c for s, c in zip(share, centres))
    I = np.zeros((3, 3))
    for s, T, c in zip(share, tensors, centres):
        m = s * link.mass
        d = c - com
        I += m * T + m * (d @ d * np.eye(3) - np.outer(d, d))
    I = I + np.eye(3) * 1e-7          # never singular
    return com, I


def mirror_hand(hand: Hand, name: str, rename=lambda s: s) -> Hand:
    """The mirror image (y -> -y) of a hand: positions, rotations and joint axes."""
    links = []
    for lk in hand.links:
        geoms = [replace(g, xyz=tuple(MIRROR @ np.array(g.xyz)),
                         rpy=matrix_to_rpy(MIRROR @ rpy_to_matrix(*g.rpy) @ MIRROR)) for g in lk.geoms]
        links.append(replace(lk, name=rename(lk.name), geoms=geoms))
    joints = []
    for j in hand.joints:
        R = MIRROR @ rpy_to_matrix(*j.rpy) @ MIRROR
        axis = tuple(float(a) for a in -(MIRROR @ np.array(j.axis))) if j.kind == 'revolute' \
            else tuple(float(a) for a in MIRROR @ np.array(j.axis))
        mimic = (rename(j.mimic[0]), j.mimic[1], j.mimic[2]) if j.mimic else None
        joints.append(replace(j, name=rename(j.name), parent=rename(j.parent), child=rename(j.child),
                              xyz=tuple(MIRROR @ np.array(j.xyz)), rpy=matrix_to_rpy(R), axis=axis, mimic=mimic))
    return Hand(name, hand.source + ' (mirrored: left hand)', links, joints)


def fmt(v) -> str:
    return ' '.join(f'{float(x):.6g}' if abs(float(x)) > 1e-12 else '0' for x in v)


def to_urdf(hand: Hand) -> str:
    root = ET.Element('robot', name=hand.name)
    root.append(ET.Comment(f' generated by robots/hands/generate_hands.py: {hand.source} '))
    for lk in hand.links:
        el = ET.SubElement(root, 'link', name=lk.name)
        com, I = inertia(lk)
        ine = ET.SubElement(el, 'inertial')
        ET.SubElement(ine, 'origin', xyz=fmt(com), rpy='0 0 0')
        ET.SubElement(ine, 'mass', value=f'{lk.mass:.6g}')
        ET.SubElement(ine, 'inertia', ixx=f'{I[0, 0]:.6g}', ixy=f'{I[0, 1]:.6g}', ixz=f'{I[0, 2]:.6g}',
                      iyy=f'{I[1, 1]:.6g}', iyz=f'{I[1, 2]:.6g}', izz=f'{I[2, 2]:.6g}')
        for tag in ('visual', 'collision'):
            for g in lk.geoms:
                v = ET.SubElement(el, tag)
                ET.SubElement(v, 'origin', xyz=fmt(g.xyz), rpy=fmt(g.rpy))
                geo = ET.SubElement(v, 'geometry')
                if g.kind == 'box':
                    ET.SubElement(geo, 'box', size=fmt(g.size))
                elif g.kind == 'cylinder':
                    ET.SubElement(geo, 'cylinder', radius=f'{g.size[0]:.6g}', length=f'{g.size[1]:.6g}')
                else:
                    ET.SubElement(geo, 'sphere', radius=f'{g.size[0]:.6g}')
                if tag == 'visual':
                    mat = ET.SubElement(v, 'material', name=f'{lk.name}_color')
                    ET.SubElement(mat, 'color', rgba=lk.color)
    for j in hand.joints:
        el = ET.SubElement(root, 'joint', name=j.name, type=j.kind)
        ET.SubElement(el, 'parent', link=j.parent)
        ET.SubElement(el, 'child', link=j.child)
        ET.SubElement(el, 'origin', xyz=fmt(j.xyz), rpy=fmt(j.rpy))
        if j.kind != 'fixed':
            ET.SubElement(el, 'axis', xyz=fmt(j.axis))
            ET.SubElement(el, 'limit', lower=f'{j.lower:.6g}', upper=f'{j.upper:.6g}',
                          effort=f'{j.effort:.6g}', velocity=f'{j.velocity:.6g}')
            ET.SubElement(el, 'dynamics', damping='0.01', friction='0')
            if j.mimic:
                ET.SubElement(el, 'mimic', joint=j.mimic[0], multiplier=f'{j.mimic[1]:.6g}',
                              offset=f'{j.mimic[2]:.6g}')
    ET.indent(root, space='  ')
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding='unicode') + '\n'


def tip_link(name: str) -> Link:
    return Link(name, 0.002, [Geom('sphere', (0.003,))], '0.9 0.3 0.2 1')


# ----------------------------------------------------------------------------- Inspire-style five-finger hand

def inspire_right() -> Hand:
    """Five fingers, 6 actuators, 12 joints: each finger's distal (intermediate) joint mimics its proximal
    joint; the thumb has yaw and pitch, its intermediate and distal joints mimic the pitch. Outline, ranges
    and couplings approximate the Inspire RH56DFX (hand about 0.18 m long, 0.54 kg; finger flexion
    0-1.47 rad with coupling 1.13 (ring 1.08); thumb yaw 0-1.308 rad, pitch 0-0.6 rad, thumb couplings
    1.334 and 0.667)."""
    links = [Link('base_link', 0.35, [Geom('box', (0.030, 0.074, 0.100), (0.0, 0.0, 0.050))], '0.2 0.2 0.22 1')]
    joints = []
    fingers = [  # name, y, z of MCP, proximal length, intermediate length, coupling
        ('index', 0.0280, 0.100, 0.032, 0.044, 1.13),
        ('middle', 0.0093, 0.103, 0.034, 0.047, 1.13),
        ('ring', -0.0093, 0.100, 0.032, 0.044, 1.08),
        ('little', -0.0280, 0.094, 0.027, 0.037, 1.13),
    ]
    for name, y, z, lp, li, k in fingers:
        links += [Link(f'{name}_proximal', 0.012, [Geom('cylinder', (0.0075, lp), (0.0, 0.0, lp / 2))]),
                  Link(f'{name}_intermediate', 0.010, [Geom('cylinder', (0.0068, li), (0.0, 0.0, li / 2))]),
                  tip_link(f'{name}_tip')]
        joints += [Joint(f'{name}_proximal_joint', 'base_link', f'{name}_proximal', xyz=(0.0, y, z),
                         lower=0.0, upper=1.47, effort=1.5),
                   Joint(f'{name}_intermediate_joint', f'{name}_proximal', f'{name}_intermediate',
                         xyz=(0.0, 0.0, lp), lower=0.0, upper=round(1.47 * k, 4) + 0.0001, effort=1.5,
                         mimic=(f'{name}_proximal_joint', k, 0.0)),
                   Joint(f'{name}_tip_joint', f'{name}_intermediate', f'{name}_tip', 'fixed', xyz=(0.0, 0.0, li))]
    # thumb: yaw about the palm's long axis (towards the palm side), then flexion
    links += [Link('thumb_proximal_base', 0.010, [Geom('box', (0.016, 0.016, 0.014), (0.0, 0.0, 0.0))]),
              Link('thumb_proximal', 0.018, [Geom('cylinder', (0.0085, 0.050), (0.0, 0.0, 0.025))]),
              Link('thumb_intermediate', 0.008, [Geom('cylinder', (0.0078, 0.028), (0.0, 0.0, 0.014))]),
              Link('thumb_distal', 0.006, [Geom('cylinder', (0.0072, 0.026), (0.0, 0.0, 0.013))]),
              tip_link('thumb_tip')]
    joints += [Joint('thumb_proximal_yaw_joint', 'base_link', 'thumb_proximal_base', xyz=(-0.010, 0.026, 0.045),
                     axis=(0.0, 0.0, -1.0), lower=0.0, upper=1.308, effort=1.0),
               Joint('thumb_proximal_pitch_joint', 'thumb_proximal_base', 'thumb_proximal', xyz=(0.0, 0.006, 0.004),
                     rpy=(-0.6, 0.0, 0.0), lower=0.0, upper=0.6, effort=1.0),
               Joint('thumb_intermediate_joint', 'thumb_proximal', 'thumb_intermediate', xyz=(0.0, 0.0, 0.050),
                     lower=0.0, upper=0.8005, mimic=('thumb_proximal_pitch_joint', 1.334, 0.0)),
               Joint('thumb_distal_joint', 'thumb_intermediate', 'thumb_distal', xyz=(0.0, 0.0, 0.028),
                     lower=0.0, upper=0.4003, mimic=('thumb_proximal_pitch_joint', 0.667, 0.0)),
               Joint('thumb_tip_joint', 'thumb_distal', 'thumb_tip', 'fixed', xyz=(0.0, 0.0, 0.026))]
    return Hand('inspire_right', 'Inspire RH56DFX-style five-finger hand, right', links, joints)


# ----------------------------------------------------------------------------- LEAP-style four-finger hand

def leap_right() -> Hand:
    """Three fingers + thumb, 16 DOF (per finger: MCP abduction, MCP flexion, PIP, DIP), about 1.5x a human
    hand, as the LEAP Hand (Shaw et al., RSS 2023: Dynamixel XC330 modules, finger spacing about 0.045 m;
    ranges: abduction +-1.047, MCP -0.314..2.23, PIP -0.506..1.885, DIP -0.366..2.042 rad; thumb
    -0.349..2.094, -0.47..2.443, -1.20..1.90, -1.34..1.88 rad)."""
    links = [Link('palm', 0.30, [Geom('box', (0.040, 0.130, 0.110), (0.0, -0.005, 0.055))], '0.15 0.15 0.15 1')]
    joints = []
    for name, y in (('index', 0.045), ('middle', 0.0), ('ring', -0.045)):
        links += [Link(f'{name}_mcp', 0.040, [Geom('box', (0.034, 0.026, 0.020), (0.0, 0.0, 0.010))]),
                  Link(f'{name}_proximal', 0.045, [Geom('box', (0.026, 0.034, 0.050), (0.0, 0.0, 0.025))]),
                  Link(f'{name}_middle', 0.040, [Geom('box', (0.024, 0.030, 0.037), (0.0, 0.0, 0.0185))]),
                  Link(f'{name}_distal', 0.030, [Geom('box', (0.022, 0.026, 0.045), (0.0, 0.0, 0.0225))]),
                  tip_link(f'{name}_tip')]
        joints += [Joint(f'{name}_abduction_joint', 'palm', f'{name}_mcp', xyz=(0.0, y, 0.110),
                         axis=(-1.0, 0.0, 0.0), lower=-1.047, upper=1.047, effort=0.95, velocity=8.0),
                   Joint(f'{name}_mcp_joint', f'{name}_mcp', f'{name}_proximal', xyz=(0.0, 0.0, 0.020),
                         lower=-0.314, upper=2.23, effort=0.95, velocity=8.0),
                   Joint(f'{name}_pip_joint', f'{name}_proximal', f'{name}_middle', xyz=(0.0, 0.0, 0.050),
                         lower=-0.506, upper=1.885, effort=0.95, velocity=8.0),
                   Joint(f'{name}_dip_joint', f'{name}_middle', f'{name}_distal', xyz=(0.0, 0.0, 0.037),
                         lower=-0.366, upper=2.042, effort=0.95, velocity=8.0),
                   Joint(f'{name}_tip_joint', f'{name}_distal', f'{name}_tip', 'fixed', xyz=(0.0, 0.0, 0.045))]
    links += [Link('thumb_base', 0.040, [Geom('box', (0.026, 0.026, 0.020), (0.0, 0.0, 0.010))]),
              Link('thumb_proximal', 0.045, [Geom('box', (0.026, 0.030, 0.040), (0.0, 0.0, 0.020))]),
              Link('thumb_middle', 0.040, [Geom('box', (0.024, 0.030, 0.045), (0.0, 0.0, 0.0225))]),
              Link('thumb_distal', 0.030, [Geom('box', (0.022, 0.026, 0.055), (0.0, 0.0, 0.0275))]),
              tip_link('thumb_tip')]
    joints += [Joint('thumb_cmc_joint', 'palm', 'thumb_base', xyz=(0.015, 0.062, 0.030), rpy=(-1.2, 0.0, 0.0),
                     axis=(0.0, 0.0, -1.0), lower=-0.349, upper=2.094, effort=0.95, velocity=8.0),
               Joint('thumb_axl_joint', 'thumb_base', 'thumb_proximal', xyz=(0.0, 0.0, 0.020),
                     lower=-0.47, upper=2.443, effort=0.95, velocity=8.0),
               Joint('thumb_mcp_joint', 'thumb_proximal', 'thumb_middle', xyz=(0.0, 0.0, 0.040),
                     lower=-1.20, upper=1.90, effort=0.95, velocity=8.0),
               Joint('thumb_ip_joint', 'thumb_middle', 'thumb_distal', xyz=(0.0, 0.0, 0.045),
                     lower=-1.34, upper=1.88, effort=0.95, velocity=8.0),
               Joint('thumb_tip_joint', 'thumb_distal', 'thumb_tip', 'fixed', xyz=(0.0, 0.0, 0.055))]
    return Hand('leap_right', 'LEAP Hand-style four-finger hand, right', links, joints)


# ----------------------------------------------------------------------------- DClaw-style three-finger claw

def dclaw() -> Hand:
    """Three identical fingers 120 deg apart on a round base, 3 DOF each (abduction, two flexions), as
    ROBEL's D'Claw (Ahn et al., CoRL 2019: Dynamixel XM430 modules, 28.5 x 46.5 x 34 mm, 0.082 kg each;
    fingers about 0.19 m long). Fingers point along +z and flex towards the base axis; finger f0 sits on the
    +y side (mapped to the human thumb), f1 and f2 on the -y side (index, middle)."""
    links = [Link('base_link', 0.40, [Geom('cylinder', (0.075, 0.012), (0.0, 0.0, -0.006))], '0.3 0.3 0.35 1')]
    joints = []
    for i, az in enumerate((math.pi / 2, -math.pi / 6, 7 * math.pi / 6)):
        f = f'f{i}'
        r = 0.050
        links += [Link(f'{f}_link0', 0.082, [Geom('box', (0.034, 0.0285, 0.0465), (0.0, 0.0, 0.02325))]),
                  Link(f'{f}_link1', 0.082, [Geom('box', (0.034, 0.0285, 0.0680), (0.0, 0.0, 0.034))]),
                  Link(f'{f}_link2', 0.082, [Geom('box', (0.034, 0.0285, 0.0600), (0.0, 0.0, 0.030)),
                                               Geom('cylinder', (0.010, 0.025), (0.0, 0.0, 0.0725))]),
                  tip_link(f'{f}_tip')]
        # finger frame: local x points radially outwards; flexion (about -y) moves the tip inwards
        joints += [Joint(f'{f}_joint0', 'base_link', f'{f}_link0', xyz=(r * math.cos(az), r * math.sin(az), 0.0),
                         rpy=(0.0, 0.0, az), axis=(1.0, 0.0, 0.0), lower=-0.78, upper=0.78, effort=3.0),
                   Joint(f'{f}_joint1', f'{f}_link0', f'{f}_link1', xyz=(0.0, 0.0, 0.0465),
                         axis=(0.0, -1.0, 0.0), lower=-0.6, upper=1.57, effort=3.0),
                   Joint(f'{f}_joint2', f'{f}_link1', f'{f}_link2', xyz=(0.0, 0.0, 0.068),
                         axis=(0.0, -1.0, 0.0), lower=-0.6, upper=1.57, effort=3.0),
                   Joint(f'{f}_tip_joint', f'{f}_link2', f'{f}_tip', 'fixed', xyz=(0.0, 0.0, 0.085))]
    return Hand('dclaw', "D'Claw-style three-finger claw", links, joints)


# ----------------------------------------------------------------------------- parallel-jaw gripper

def parallel_gripper() -> Hand:
    """Two prismatic fingers, the second mimicking the first, 0-0.04 m each (0.08 m stroke), as the Franka
    Hand (0.73 kg, fingers 0.054 m long). Jaws close along y; ``left_pad``/``right_pad`` are the inner
    faces, their distance is the opening."""
    links = [Link('gripper_base', 0.60, [Geom('box', (0.063, 0.204, 0.060), (0.0, 0.0, 0.030))], '0.9 0.9 0.9 1'),
             Link('left_finger', 0.015, [Geom('box', (0.020, 0.010, 0.054), (0.0, 0.005, 0.027))], '0.2 0.2 0.2 1'),
             Link('right_finger', 0.015, [Geom('box', (0.020, 0.010, 0.054), (0.0, -0.005, 0.027))],
                  '0.2 0.2 0.2 1'),
             tip_link('left_pad'), tip_link('right_pad')]
    joints = [Joint('left_finger_joint', 'gripper_base', 'left_finger', 'prismatic', xyz=(0.0, 0.0, 0.060),
                    axis=(0.0, 1.0, 0.0), lower=0.0, upper=0.04, effort=70.0, velocity=0.2),
              Joint('right_finger_joint', 'gripper_base', 'right_finger', 'prismatic', xyz=(0.0, 0.0, 0.060),
                    axis=(0.0, -1.0, 0.0), lower=0.0, upper=0.04, effort=70.0, velocity=0.2,
                    mimic=('left_finger_joint', 1.0, 0.0)),
              Joint('left_pad_joint', 'left_finger', 'left_pad', 'fixed', xyz=(0.0, 0.0, 0.044)),
              Joint('right_pad_joint', 'right_finger', 'right_pad', 'fixed', xyz=(0.0, 0.0, 0.044))]
    return Hand('parallel_gripper', 'Franka Hand-style parallel-jaw gripper', links, joints)


def all_hands() -> list[Hand]:
    inspire = inspire_right()
    leap = leap_right()
    return [inspire, mirror_hand(inspire, 'inspire_left'), leap, mirror_hand(leap, 'leap_left'),
            dclaw(), parallel_gripper()]


def main() -> None:
    for hand in all_hands():
        path = HERE / f'{hand.name}.urdf'
        path.write_text(to_urdf(hand))
        print(f'wrote {path}')


if __name__ == '__main__':
    main()
