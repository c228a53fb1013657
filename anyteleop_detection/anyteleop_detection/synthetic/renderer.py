"""CPU rasteriser for the synthetic hand: Mesa's software OpenGL (llvmpipe) through EGL, via moderngl.

One offscreen OpenGL 3.3 context per renderer (no display needed). The skin
is skinned on the "GPU" (the vertex shader, linear blend skinning with the
same weights as ``HandMesh.pose``), shaded with a key, fill and rim light,
soft wrap diffuse, ambient and a weak specular, in linear light with sRGB
output; per-pixel sensor noise is added in the shader, a slight blur after
read-back. A second colour attachment receives the optical-frame z of every
fragment (float32): that is the ground-truth depth image (background pixels
get the background's depth, 0 = no return).

Pixel convention: row 0 of the returned images is the top image row, pixel
(i, j) is centred at (i + 0.5, j + 0.5) (``camera.Intrinsics``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anyteleop_detection.synthetic import hand_model as hm
from anyteleop_detection.synthetic.backgrounds import Background
from anyteleop_detection.synthetic.camera import VirtualCamera
from anyteleop_detection.synthetic.hand_mesh import HandMesh, hand_mesh

_VERT = """
#version 330
uniform mat4 bones[16];
uniform mat4 model_view;   // wrist frame -> optical frame
uniform mat4 proj;
uniform float rest_scale;
in vec3 in_pos;
in vec3 in_normal;
in vec3 in_color;
in ivec4 in_bones;
in vec4 in_weights;
out vec3 v_pos;
out vec3 v_normal;
out vec3 v_color;
void main() {
    mat4 M = in_weights.x * bones[in_bones.x] + in_weights.y * bones[in_bones.y]
           + in_weights.z * bones[in_bones.z] + in_weights.w * bones[in_bones.w];
    vec4 p = model_view * (M * vec4(in_pos * rest_scale, 1.0));
    v_pos = p.xyz;
    v_normal = mat3(model_view) * (mat3(M) * in_normal);
    v_color = in_color;
    gl_Position = proj * p;
}
"""

# per-pixel uniform noise in [-noise_amp, noise_amp] per channel, new with each seed (both colour shaders)
_PIXEL_NOISE = """
float hash(vec2 p) {
    vec3 p3 = fract(vec3(p.xyx) * 0.1031 + seed);
    p3 += dot(p3, p3.yzx + 33.33);
    return fract((p3.x + p3.y) * p3.z);
}
vec3 pixel_noise() {
    return (vec3(hash(gl_FragCoord.xy), hash(gl_FragCoord.yx + 7.0), hash(gl_FragCoord.xy + 13.0)) - 0.5)
           * 2.0 * noise_amp;
}
"""

_FRAG = """
#version 330
uniform vec3 key_dir;      // towards the lights, optical frame
uniform vec3 fill_dir;
uniform vec3 rim_dir;
uniform vec3 light_levels; // key, fill, rim
uniform float ambient;
uniform float noise_amp;   // uniform noise half-width, 0..1 units
uniform float seed;
in vec3 v_pos;
in vec3 v_normal;
in vec3 v_color;
layout(location = 0) out vec4 f_color;
layout(location = 1) out float f_depth;
""" + _PIXEL_NOISE + """
void main() {
    vec3 n = normalize(v_normal);
    vec3 view = normalize(-v_pos);
    vec3 albedo = pow(v_color, vec3(2.2));
    float wrap = 0.35;
    float key = max((dot(n, key_dir) + wrap) / (1.0 + wrap), 0.0);
    float fill = max((dot(n, fill_dir) + wrap) / (1.0 + wrap), 0.0);
    float rim = pow(1.0 - max(dot(n, view), 0.0), 3.0) * max(dot(n, rim_dir) * 0.5 + 0.5, 0.0);
    vec3 h = normalize(key_dir + view);
    float spec = pow(max(dot(n, h), 0.0), 24.0) * 0.06;
    vec3 lin = albedo * (ambient + light_levels.x * key + light_levels.y * fill)
             + vec3(light_levels.z * rim * 0.6) * albedo + vec3(spec * light_levels.x);
    vec3 c = pow(clamp(lin, 0.0, 1.0), vec3(1.0 / 2.2));
    c += pixel_noise();
    f_color = vec4(c, 1.0);
    f_depth = v_pos.z;
}
"""

_BG_VERT = """
#version 330
in vec2 in_xy;
out vec2 v_uv;
void main() { v_uv = vec2(in_xy.x * 0.5 + 0.5, 0.5 - in_xy.y * 0.5); gl_Position = vec4(in_xy, 0.999, 1.0); }
"""

_BG_FRAG = """
#version 330
uniform sampler2D tex;
uniform float bg_depth;
uniform float noise_amp;
uniform float seed;
in vec2 v_uv;
layout(location = 0) out vec4 f_color;
layout(location = 1) out float f_depth;
""" + _PIXEL_NOISE + """
void main() {
    vec3 c = texture(tex, v_uv).rgb;
    c += pixel_noise();
    f_color = vec4(c, 0.0);   // alpha 0: background
    f_depth = bg_depth;
}
"""

_MARK_VERT = """
#version 330
uniform mat4 proj;
uniform float radius;
in vec3 in_pos;       // unit sphere
in vec3 in_centre;    // per instance, optical frame
out vec3 v_pos;
out vec3 v_normal;
void main() {
    v_normal = in_pos;
    v_pos = in_centre + radius * in_pos;
    gl_Position = proj * vec4(v_pos, 1.0);
}
"""

_MARK_FRAG = """
#version 330
uniform vec3 colour;
in vec3 v_pos;
in vec3 v_normal;
layout(location = 0) out vec4 f_color;
layout(location = 1) out float f_depth;
void main() {
    float l = 0.4 + 0.6 * max(dot(normalize(v_normal), normalize(-v_pos)), 0.0);
    f_color = vec4(colour * l, 1.0);
    f_depth = v_pos.z;
}
"""


@dataclass
class HandInstance:
    """One posed hand to draw: its model, joint angles and wrist pose in the world."""

    model: hm.HandModel
    angles: np.ndarray
    T_world_wrist: np.ndarray


@dataclass
class Markers:
    """Spheres to draw at world points (debugging, tests)."""

    points_world: np.ndarray
    radius: float = 0.004
    colour: tuple = (0.1, 0.9, 0.2)


@dataclass
class RenderResult:
    rgb: np.ndarray      # (H, W, 3) uint8
    depth: np.ndarray    # (H, W) float32, metres along the optical axis; 0 = no return
    mask: np.ndarray     # (H, W) bool, pixels covered by the hand (or markers)


def _icosphere(subdiv: int = 2) -> np.ndarray:
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
         (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    tris = np.array([[v[i] for i in face] for face in f], dtype=float)
    for _ in range(subdiv):
        a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
        ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
        tris = np.concatenate([np.stack(x, 1) for x in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    tris /= np.linalg.norm(tris, axis=2, keepdims=True)
    return tris.reshape(-1, 3).astype(np.float32)


def _gl(m: np.ndarray) -> bytes:
    """A numpy 4x4 (row-major, acting on column vectors) as OpenGL column-major bytes."""
    return np.ascontiguousarray(np.asarray(m, dtype=np.float32).T).tobytes()


class Renderer:
    """Renders posed hands seen by virtual cameras; one EGL context, reused for every frame.

    Not thread-safe: use one renderer per thread.
    """

    def __init__(self, mesh: HandMesh | None = None, skin: str = 'light', sleeve: str = 'navy',
                 noise_sigma: float = 2.0, blur_sigma: float = 0.6, near: float = 0.03, far: float = 8.0) -> None:
        import moderngl
        self.mesh = mesh or hand_mesh()
        self.near, self.far = near, far
        self.noise_sigma = float(noise_sigma)
        self.blur_sigma = float(blur_sigma)
        self._mgl = moderngl
        self.ctx = moderngl.create_standalone_context(backend='egl')
        self.prog = self.ctx.program(vertex_shader=_VERT, fragment_shader=_FRAG)
        self.bg_prog = self.ctx.program(vertex_shader=_BG_VERT, fragment_shader=_BG_FRAG)
        self.mark_prog = self.ctx.program(vertex_shader=_MARK_VERT, fragment_shader=_MARK_FRAG)
        self._hand_vaos: dict[str, object] = {}
        self._fbos: dict[tuple[int, int], object] = {}
        self._bg_tex: dict[int, object] = {}
        self._frame = 0
        self.set_skin(skin, sleeve)
        quad = np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype=np.float32)
        self._bg_vao = self.ctx.vertex_array(self.bg_prog, [(self.ctx.buffer(quad.tobytes()), '2f', 'in_xy')])
        self._sphere = self.ctx.buffer(_icosphere().tobytes())
        # lights (optical frame: x right, y down, z forward); directions towards the light
        self.lights = {
            'key_dir': np.array([-0.45, -0.55, -0.70]), 'fill_dir': np.array([0.75, -0.1, -0.65]),
            'rim_dir': np.array([0.2, -0.6, 0.75]), 'levels': np.array([0.80, 0.28, 0.35]), 'ambient': 0.25,
        }

    # ------------------------------------------------------------------ resources
    def set_skin(self, skin: str = 'light', sleeve: str = 'navy') -> None:
        colours = self.mesh.colours(skin, sleeve)
        self._hand_vaos.clear()
        for handedness in ('right', 'left'):
            m = np.array([1.0, -1.0, 1.0], dtype=np.float32) if handedness == 'left' else np.ones(3, np.float32)
            data = np.concatenate([self.mesh.vertices * m, self.mesh.normals * m, colours], axis=1)
            vbo = self.ctx.buffer(np.ascontiguousarray(data, dtype=np.float32).tobytes())
            bbo = self.ctx.buffer(np.ascontiguousarray(self.mesh.bone_ids, dtype=np.int32).tobytes())
            wbo = self.ctx.buffer(np.ascontiguousarray(self.mesh.bone_weights, dtype=np.float32).tobytes())
            ibo = self.ctx.buffer(np.ascontiguousarray(self.mesh.triangles, dtype=np.int32).tobytes())
            self._hand_vaos[handedness] = self.ctx.vertex_array(
                self.prog, [(vbo, '3f 3f 3f', 'in_pos', 'in_normal', 'in_color'),
                            (bbo, '4i', 'in_bones'), (wbo, '4f', 'in_weights')],
                index_buffer=ibo, index_element_size=4)

    def _fbo(self, w: int, h: int):
        key = (w, h)
        if key not in self._fbos:
            colour = self.ctx.texture((w, h), 4)
            depth_out = self.ctx.texture((w, h), 1, dtype='f4')
            zbuf = self.ctx.depth_renderbuffer((w, h))
            self._fbos[key] = self.ctx.framebuffer(color_attachments=[colour, depth_out], depth_attachment=zbuf)
        return self._fbos[key]

    def _background_texture(self, bg: Background, w: int, h: int):
        key = id(bg)
        entry = self._bg_tex.get(key)
        if entry is None or entry[0] is not bg or entry[1] != (w, h):
            img = bg.image(w, h)
            tex = self.ctx.texture((w, h), 3, np.ascontiguousarray(img).tobytes())
            tex.filter = (self._mgl.NEAREST, self._mgl.NEAREST)
            if entry is not None:
                entry[2].release()
            entry = (bg, (w, h), tex)
            self._bg_tex[key] = entry
        return entry[2]

    # ------------------------------------------------------------------ rendering
    def render(self, camera: VirtualCamera, hands: list[HandInstance], background: Background,
               markers: Markers | None = None, noise: bool = True, draw_hands: bool = True) -> RenderResult:
        import cv2
        intr = camera.intrinsics
        W, Hh = intr.width, intr.height
        fbo = self._fbo(W, Hh)
        fbo.use()
        self.ctx.viewport = (0, 0, W, Hh)
        self.ctx.disable(self.ctx.CULL_FACE)
        self._frame += 1
        seed = (self._frame * 0.61803398875) % 1.0
        amp = (self.noise_sigma * np.sqrt(3.0) / 255.0) if noise else 0.0
        fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        # background
        self.ctx.disable(self.ctx.DEPTH_TEST)
        self._background_texture(background, W, Hh).use(0)
        self.bg_prog['tex'].value = 0
        self.bg_prog['bg_depth'].value = float(background.depth_m)
        self.bg_prog['noise_amp'].value = amp
        self.bg_prog['seed'].value = seed
        self._bg_vao.render(self.ctx.TRIANGLE_STRIP)
        # hands
        self.ctx.enable(self.ctx.DEPTH_TEST)
        proj = intr.gl_projection(self.near, self.far)
        T_cam_world = np.linalg.inv(camera.T_world_camera)
        self.prog['proj'].write(_gl(proj))
        for name, value in (('key_dir', self.lights['key_dir']), ('fill_dir', self.lights['fill_dir']),
                            ('rim_dir', self.lights['rim_dir'])):
            self.prog[name].value = tuple(float(x) for x in value / np.linalg.norm(value))
        self.prog['light_levels'].value = tuple(float(x) for x in self.lights['levels'])
        self.prog['ambient'].value = float(self.lights['ambient'])
        self.prog['noise_amp'].value = amp
        self.prog['seed'].value = seed
        if draw_hands:
            for inst in hands:
                S = inst.model.skinning_matrices(inst.angles)
                self.prog['bones'].write(b''.join(_gl(m) for m in S))
                self.prog['model_view'].write(_gl(T_cam_world @ inst.T_world_wrist))
                self.prog['rest_scale'].value = float(inst.model.scale)
                self._hand_vaos[inst.model.handedness].render(self.ctx.TRIANGLES)
        if markers is not None and len(markers.points_world):
            centres = camera.world_to_camera(markers.points_world).astype(np.float32)
            ibuf = self.ctx.buffer(centres.tobytes())
            vao = self.ctx.vertex_array(self.mark_prog, [(self._sphere, '3f', 'in_pos'),
                                                         (ibuf, '3f/i', 'in_centre')])
            self.mark_prog['proj'].write(_gl(proj))
            self.mark_prog['radius'].value = float(markers.radius)
            self.mark_prog['colour'].value = tuple(float(c) for c in markers.colour)
            vao.render(self.ctx.TRIANGLES, instances=len(centres))
            vao.release()
            ibuf.release()
        rgba = np.frombuffer(fbo.read(components=4, attachment=0), dtype=np.uint8).reshape(Hh, W, 4)[::-1]
        depth = np.frombuffer(fbo.read(components=1, attachment=1, dtype='f4'),
                              dtype=np.float32).reshape(Hh, W)[::-1]
        rgb = np.ascontiguousarray(rgba[:, :, :3])
        mask = rgba[:, :, 3] > 127
        if self.blur_sigma > 0:
            rgb = cv2.GaussianBlur(rgb, (3, 3), self.blur_sigma)
        depth = np.ascontiguousarray(depth)
        return RenderResult(rgb, depth, mask)

    def release(self) -> None:
        self.ctx.release()
