"""The skin of the synthetic hand: one smooth blended surface, skinned to the hand's bones (numpy).

The rest-pose hand (``hand_model.rest_angles()``) is described as a signed
distance field: tapered capsules for the finger segments, a palm made of
metacarpal capsules, a rounded slab, thenar and hypothenar bulges and a
palmar pad, a thin thumb-index web, a wrist and a forearm with a sleeve.
Palm parts blend with a ~1 cm smooth minimum, a finger with the palm with
0.7 cm, a finger's segments with each other with 0.35 cm, fingers with each
other not at all (the recipe of ``../shared/notes/synthetic-hand.md``). The
zero level set is meshed by surface nets, its vertices projected onto the
surface, normals taken from the field's gradient.

Skinning: every vertex gets up to four bones, weighted by a soft minimum of
its distances to the bone-attached primitives (so joints blend where two
segments meet) and smoothed over the mesh; a pose moves the skin by linear
blend skinning with ``HandModel.skinning_matrices``. Vertex colours: back of
hand, palm, nails, sleeve.

The mesh is built at scale 1 for a right hand (~1.5 s) and cached on disk;
other scales scale it, a left hand mirrors it.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anyteleop_detection.synthetic import hand_model as hm
from anyteleop_detection.synthetic.surface_nets import surface_nets

MESH_VERSION = 3  # bump when the geometry code changes (invalidates caches)

#: sRGB colours (the note's palette), and a dark sleeve
SKIN_TONES = {
    'light': {'back': (214, 160, 128), 'palm': (232, 178, 156), 'nail': (222, 158, 150)},
    'medium': {'back': (176, 120, 86), 'palm': (200, 146, 118), 'nail': (205, 150, 140)},
    'dark': {'back': (110, 72, 50), 'palm': (150, 104, 80), 'nail': (170, 125, 110)},
}
SLEEVE_COLOURS = {'navy': (38, 44, 66), 'grey': (90, 92, 96), 'black': (28, 28, 30), 'red': (120, 30, 34)}


def _smin(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Polynomial smooth minimum (blend radius k)."""
    if k <= 0:
        return np.minimum(a, b)
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b + (a - b) * h - k * h * (1.0 - h)


# ---------------------------------------------------------------------- primitives

class Primitive:
    bone: int | None = None  # bone the primitive's skin follows; None: take the neighbours' weights

    def sdf(self, p: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError


@dataclass
class Capsule(Primitive):
    a: np.ndarray
    b: np.ndarray
    ra: float
    rb: float
    bone: int | None = None

    def sdf(self, p):
        a, b = np.asarray(self.a, float), np.asarray(self.b, float)
        ab = b - a
        h = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
        return np.linalg.norm(p - a - h[:, None] * ab, axis=1) - (self.ra + (self.rb - self.ra) * h)


@dataclass
class Ellipsoid(Primitive):
    centre: np.ndarray
    axes: np.ndarray      # 3x3, columns = the ellipsoid's axes
    radii: np.ndarray
    bone: int | None = None

    def sdf(self, p):
        q = (p - np.asarray(self.centre, float)) @ np.asarray(self.axes, float)
        r = np.asarray(self.radii, float)
        k0 = np.linalg.norm(q / r, axis=1)
        k1 = np.linalg.norm(q / (r * r), axis=1)
        return k0 * (k0 - 1.0) / np.maximum(k1, 1e-12)


@dataclass
class RoundedBox(Primitive):
    centre: np.ndarray
    axes: np.ndarray
    half: np.ndarray
    rounding: float
    bone: int | None = None

    def sdf(self, p):
        q = np.abs((p - np.asarray(self.centre, float)) @ np.asarray(self.axes, float)) \
            - np.asarray(self.half, float) + self.rounding
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return outside + np.minimum(q.max(axis=1), 0.0) - self.rounding


@dataclass
class EllipticCylinder(Primitive):
    """Along +z from z0 to z1, elliptical section with semi-axes (ax, ay) varying linearly;
    ends rounded with radius ``rounding`` (0: flat)."""

    centre_xy: tuple
    z0: float
    z1: float
    semi0: tuple
    semi1: tuple
    bone: int | None = None
    rounding: float = 0.0

    def sdf(self, p):
        t = np.clip((p[:, 2] - self.z0) / (self.z1 - self.z0), 0.0, 1.0)
        ax = self.semi0[0] + (self.semi1[0] - self.semi0[0]) * t
        ay = self.semi0[1] + (self.semi1[1] - self.semi0[1]) * t
        dx = (p[:, 0] - self.centre_xy[0]) / ax
        dy = (p[:, 1] - self.centre_xy[1]) / ay
        r = self.rounding
        lateral = (np.sqrt(dx * dx + dy * dy) - 1.0) * np.minimum(ax, ay) + r
        along = np.maximum(self.z0 - p[:, 2], p[:, 2] - self.z1) + r
        outside = np.sqrt(np.maximum(lateral, 0.0) ** 2 + np.maximum(along, 0.0) ** 2)
        return outside + np.minimum(np.maximum(lateral, along), 0.0) - r


@dataclass
class TriangleSlab(Primitive):
    """A triangle thickened by ``thickness`` (distance to the triangle minus it)."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    thickness: float
    bone: int | None = None

    def sdf(self, p):
        a, b, c = (np.asarray(v, float) for v in (self.a, self.b, self.c))
        ba, cb, ac = b - a, c - b, a - c
        pa, pb, pc = p - a, p - b, p - c
        nor = np.cross(ba, ac)

        def seg(e, q):
            h = np.clip((q @ e) / (e @ e), 0.0, 1.0)
            return np.sum((q - h[:, None] * e) ** 2, axis=1)
        s = (np.sign(pa @ np.cross(ba, nor)) + np.sign(pb @ np.cross(cb, nor))
             + np.sign(pc @ np.cross(ac, nor)))
        d_edge = np.minimum(np.minimum(seg(ba, pa), seg(cb, pb)), seg(ac, pc))
        d_face = (pa @ nor) ** 2 / (nor @ nor)
        d = np.sqrt(np.where(s < 2.0, d_edge, d_face))
        return d - self.thickness


# ---------------------------------------------------------------------- the hand field

class HandField:
    """The rest-pose right hand at scale 1 as a signed distance field (metres, anatomical frame)."""

    def __init__(self) -> None:
        model = hm.HandModel('right', 1.0)
        kp, self.rest_bones = model._fk_anatomical(hm.rest_angles())
        kp = kp.copy()
        kp[1] = np.asarray(model.proportions.thumb_cmc)  # the CMC joint itself, not MediaPipe's landmark
        P = model.proportions
        B = hm.BONE_INDEX
        eye = np.eye(3)
        palm: list[Primitive] = []
        # metacarpals (dorsal knuckle ridges) from the carpus to each knuckle
        bases = {'index': (0.001, 0.011, 0.014), 'middle': (0.0, -0.001, 0.012),
                 'ring': (0.002, -0.011, 0.014), 'pinky': (0.004, -0.020, 0.016)}
        for f in hm.FINGERS:
            k = kp[hm.DIGIT_KEYPOINTS[f][0]]
            r_mcp = P.radii[f][0]
            palm.append(Capsule(np.array(bases[f]), k, 0.0095, r_mcp + 0.0008, B['palm']))
        # palm body: a rounded slab, slightly palmar of the knuckle plane
        palm.append(RoundedBox(np.array([0.0035, -0.0065, 0.046]), eye, np.array([0.0115, 0.027, 0.029]),
                               0.009, B['palm']))
        # hypothenar bulge (ulnar, palmar) and the distal palmar pad under the knuckles
        palm.append(Ellipsoid(np.array([0.0075, -0.0265, 0.036]), eye, np.array([0.0105, 0.0115, 0.029]),
                              B['palm']))
        palm.append(Capsule(np.array([0.0085, 0.0175, 0.0745]), np.array([0.0120, -0.0300, 0.0665]),
                            0.0085, 0.0080, B['palm']))
        # carpus / wrist
        palm.append(EllipticCylinder((0.0025, -0.0055), -0.03, 0.030, (0.0175, 0.0265), (0.0165, 0.0285),
                                     B['palm'], rounding=0.014))
        self.palm = palm
        # forearm (skin up to the cuff) and the sleeve
        self.forearm = EllipticCylinder((0.0025, -0.0055), -0.30, 0.0, (0.0245, 0.0345), (0.0178, 0.0268),
                                        B['palm'], rounding=0.012)
        self.sleeve = EllipticCylinder((0.0025, -0.0055), -0.30, -0.070, (0.0290, 0.0395), (0.0235, 0.0330),
                                       B['palm'], rounding=0.004)
        # digits
        self.digits: dict[str, list[Capsule]] = {}
        for d in hm.DIGITS:
            idx = hm.DIGIT_KEYPOINTS[d]
            pts = kp[list(idx)]
            r0, r1 = P.radii[d]
            seglen = np.linalg.norm(np.diff(pts, axis=0), axis=1)
            cum = np.concatenate([[0.0], np.cumsum(seglen)]) / seglen.sum()
            radii = r0 + (r1 - r0) * cum
            caps = []
            for s in range(3):
                a, b = pts[s].copy(), pts[s + 1].copy()
                if s == 2:  # the skin's tip ends at the tip keypoint
                    b = b - (b - a) / np.linalg.norm(b - a) * radii[3] * 0.85
                name = f'{d}_{("proximal", "middle", "distal")[s]}'
                caps.append(Capsule(a, b, radii[s], radii[s + 1], B[name]))
            self.digits[d] = caps
        # the thumb's fleshy metacarpal: thicker than its bone, and the thenar bulge
        t_cmc, t_mcp, t_ip = kp[1], kp[2], kp[3]
        self.digits['thumb'][0] = Capsule(t_cmc, t_mcp, 0.0140, 0.0118, B['thumb_proximal'])
        axis = (t_mcp - t_cmc) / np.linalg.norm(t_mcp - t_cmc)
        frame = hm._frame_from_zx(axis, np.array([1.0, -0.4, 0.0]))
        self.thenar = Ellipsoid(t_cmc + 0.45 * (t_mcp - t_cmc) + np.array([0.0065, -0.0085, 0.003]),
                                frame, np.array([0.0115, 0.0135, 0.026]), None)
        web_a = t_cmc + 0.35 * (t_mcp - t_cmc)
        web_b = t_mcp + 0.30 * (t_ip - t_mcp)
        web_c = kp[5] + np.array([0.0, 0.0035, -0.010])
        self.web = TriangleSlab(web_a, web_b, web_c, 0.0042, None)
        self.primitives = (self.palm + [self.forearm, self.sleeve, self.thenar, self.web]
                           + [c for caps in self.digits.values() for c in caps])

    def sdf(self, p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        palm = self.palm[0].sdf(p)
        for prim in self.palm[1:]:
            palm = _smin(palm, prim.sdf(p), 0.010)
        palm = _smin(palm, self.forearm.sdf(p), 0.012)
        best = None
        for d, caps in self.digits.items():
            digit = caps[0].sdf(p)
            for c in caps[1:]:
                digit = _smin(digit, c.sdf(p), 0.0035)
            if d == 'thumb':
                digit = _smin(digit, self.thenar.sdf(p), 0.008)
                digit = _smin(digit, self.web.sdf(p), 0.006)
                part = _smin(palm, digit, 0.009)
            else:
                part = _smin(palm, digit, 0.007)
            best = part if best is None else np.minimum(best, part)
        return np.minimum(best, self.sleeve.sdf(p))

    def gradient(self, p: np.ndarray, eps: float = 2e-4) -> np.ndarray:
        g = np.empty_like(p)
        for i in range(3):
            e = np.zeros(3)
            e[i] = eps
            g[:, i] = (self.sdf(p + e) - self.sdf(p - e)) / (2 * eps)
        return g


# ---------------------------------------------------------------------- the mesh

@dataclass
class HandMesh:
    """Rest-pose skin (right hand, scale 1): vertices, normals, triangles, bones, weights, colour regions."""

    vertices: np.ndarray     # (V, 3) float32, wrist frame, metres
    normals: np.ndarray      # (V, 3) float32, unit, outward
    triangles: np.ndarray    # (T, 3) int32
    bone_ids: np.ndarray     # (V, 4) int32
    bone_weights: np.ndarray  # (V, 4) float32, rows sum to 1
    region: np.ndarray       # (V, 4) float32: weights of back skin, palm skin, nail, sleeve (rows sum to 1)

    def colours(self, skin: str = 'light', sleeve: str = 'navy') -> np.ndarray:
        """Per-vertex sRGB colours (V, 3) float32 in 0..1."""
        if skin not in SKIN_TONES:
            raise KeyError(f'unknown skin tone {skin!r}; known: {", ".join(SKIN_TONES)}')
        if sleeve not in SLEEVE_COLOURS:
            raise KeyError(f'unknown sleeve colour {sleeve!r}; known: {", ".join(SLEEVE_COLOURS)}')
        t = SKIN_TONES[skin]
        palette = np.array([t['back'], t['palm'], t['nail'], SLEEVE_COLOURS[sleeve]], dtype=np.float32) / 255.0
        return (self.region @ palette).astype(np.float32)

    def pose(self, skinning: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Linear blend skinning on the CPU (the renderer does the same on the GPU): posed vertices, normals."""
        M = np.einsum('vk,vkij->vij', self.bone_weights, skinning[self.bone_ids])
        v = np.einsum('vij,vj->vi', M[:, :3, :3], self.vertices) + M[:, :3, 3]
        n = np.einsum('vij,vj->vi', M[:, :3, :3], self.normals)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        return v, n


def _vertex_adjacency(tris: np.ndarray, nv: int) -> tuple[np.ndarray, np.ndarray]:
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    e = np.concatenate([e, e[:, ::-1]])
    e = np.unique(e, axis=0)
    return e[:, 0], e[:, 1]


def _smooth(values: np.ndarray, src: np.ndarray, dst: np.ndarray, iterations: int, alpha: float = 0.5):
    nv = values.shape[0]
    deg = np.bincount(src, minlength=nv).astype(float)
    for _ in range(iterations):
        acc = np.zeros_like(values)
        np.add.at(acc, src, values[dst])
        values = (1 - alpha) * values + alpha * acc / np.maximum(deg, 1)[:, None]
    return values


def build_hand_mesh(voxel: float = 0.0024, tau: float = 0.0028) -> HandMesh:
    """Mesh and skin the rest-pose hand (right, scale 1). ``voxel``: grid spacing (m)."""
    field = HandField()
    axes = [np.arange(-0.040, 0.055, voxel), np.arange(-0.075, 0.105, voxel)]
    # along the forearm the field hardly changes with z: coarse spacing there
    z_hand = np.arange(-0.040, 0.195, voxel)
    z_arm = -0.040 - np.cumsum(np.minimum(voxel * 1.25 ** np.arange(1, 60), 0.012))
    z_arm = z_arm[z_arm > -0.300]
    axes.append(np.concatenate([[-0.300 - voxel], z_arm[::-1], z_hand]))
    grid = np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1).reshape(-1, 3)
    values = np.empty(len(grid))
    for s in range(0, len(grid), 400_000):  # bounded memory
        values[s:s + 400_000] = field.sdf(grid[s:s + 400_000])
    values = values.reshape(len(axes[0]), len(axes[1]), len(axes[2]))
    if np.any(values[[0, -1]] < 0) or np.any(values[:, [0, -1]] < 0) or np.any(values[:, :, [0, -1]] < 0):
        raise RuntimeError('hand field reaches the meshing box boundary')
    verts, tris = surface_nets(values, axes)
    # project onto the zero set (Newton steps along the gradient)
    for _ in range(3):
        g = field.gradient(verts)
        f = field.sdf(verts)
        verts = verts - (f / np.maximum(np.sum(g * g, axis=1), 1e-9))[:, None] * g
    g = field.gradient(verts)
    normals = g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-12)
    # --- skinning weights: soft minimum of distances to bone-attached primitives
    prims = [p for p in field.primitives if p.bone is not None]
    dist = np.stack([p.sdf(verts) for p in prims], axis=1)
    bones_of = np.array([p.bone for p in prims])
    dmin = dist.min(axis=1, keepdims=True)
    w_prim = np.exp(-(dist - dmin) / tau)
    w = np.zeros((len(verts), hm.NUM_BONES))
    for j, b in enumerate(bones_of):
        w[:, b] += w_prim[:, j]
    w /= w.sum(axis=1, keepdims=True)
    src, dst = _vertex_adjacency(tris, len(verts))
    w = _smooth(w, src, dst, iterations=6)
    order = np.argsort(-w, axis=1)[:, :4]
    top = np.take_along_axis(w, order, axis=1)
    top /= top.sum(axis=1, keepdims=True)
    # --- colour regions: back / palm by the normal, nails on the fingertips' backs, sleeve
    palm_t = np.clip((normals[:, 0] + 0.15) / 0.55, 0.0, 1.0)
    palm_t = palm_t * palm_t * (3 - 2 * palm_t)
    sleeve_t = np.clip((-0.066 - verts[:, 2]) / 0.004, 0.0, 1.0)
    nail_t = np.zeros(len(verts))
    model = hm.HandModel('right', 1.0)
    kp, rest_bones = model._fk_anatomical(hm.rest_angles())
    for d in hm.DIGITS:
        i_dip, i_tip = hm.DIGIT_KEYPOINTS[d][2], hm.DIGIT_KEYPOINTS[d][3]
        cap = field.digits[d][2]
        axis = kp[i_tip] - kp[i_dip]
        L = np.linalg.norm(axis)
        axis /= L
        s = (verts - kp[i_dip]) @ axis / L                       # 0 at the DIP, 1 at the tip
        dorsal = -(normals @ rest_bones[hm.BONE_INDEX[f'{d}_distal']][:3, 0])  # 1 facing the nail side
        nail = np.clip((s - 0.42) / 0.08, 0, 1) * np.clip((0.97 - s) / 0.06, 0, 1) \
            * np.clip((dorsal - 0.55) / 0.15, 0, 1)
        near = cap.sdf(verts) < 0.002
        nail_t = np.maximum(nail_t, np.where(near, nail, 0.0))
    region = np.zeros((len(verts), 4))
    skin = 1.0 - sleeve_t
    region[:, 3] = sleeve_t
    region[:, 2] = skin * nail_t
    rest = skin * (1.0 - nail_t)
    region[:, 0] = rest * (1.0 - palm_t)
    region[:, 1] = rest * palm_t
    # anatomical frame -> wrist frame (the frame of HandModel's outputs)
    R, o = model.T_anatomical_wrist[:3, :3], model.T_anatomical_wrist[:3, 3]
    verts = (verts - o) @ R
    normals = normals @ R
    return HandMesh(verts.astype(np.float32), normals.astype(np.float32), tris.astype(np.int32),
                    order.astype(np.int32), top.astype(np.float32), region.astype(np.float32))


def cache_dir() -> Path:
    return Path(os.environ.get('ANYTELEOP_CACHE', Path.home() / '.cache' / 'anyteleop')) / 'synthetic'


def _mesh_key() -> str:
    src = Path(__file__).read_bytes() + Path(hm.__file__).read_bytes()
    return f'v{MESH_VERSION}-' + hashlib.sha256(src).hexdigest()[:12]


_MESH: HandMesh | None = None


def hand_mesh() -> HandMesh:
    """The rest-pose mesh, built once per machine and cached (``~/.cache/anyteleop/synthetic``)."""
    global _MESH
    if _MESH is not None:
        return _MESH
    path = cache_dir() / f'hand_mesh_{_mesh_key()}.npz'
    if path.exists():
        try:
            with np.load(path) as z:
                _MESH = HandMesh(**{k: z[k] for k in HandMesh.__dataclass_fields__})
            return _MESH
        except (OSError, ValueError, KeyError):
            pass  # a broken cache file is rebuilt
    _MESH = build_hand_mesh()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f'.{os.getpid()}.tmp.npz')
    np.savez(tmp, **{k: getattr(_MESH, k) for k in HandMesh.__dataclass_fields__})
    os.replace(tmp, path)
    return _MESH
