"""RobotVisualModel: visuals of the composed URDF posed by named joint positions."""
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from anyteleop_core.robots import compose_urdf, example_robot_data_dir, load_robot_config
from anyteleop_core.transforms import rpy_to_matrix
from anyteleop_web import meshcat_codec
from anyteleop_web.robot_geometry import RobotVisualModel, ZCylinder


@pytest.fixture(scope='module')
def ur5():
    return RobotVisualModel.from_robot_config('ur5_allegro', 'robot0')


def test_joints_are_the_movable_urdf_joints(ur5):
    urdf = ET.fromstring(compose_urdf(load_robot_config('ur5_allegro')))
    movable = {j.get('name') for j in urdf.findall('joint') if j.get('type') != 'fixed'}
    assert set(ur5.joint_names) == movable and len(movable) == 22


def test_shoulder_pan_rotates_every_visual_about_the_base_z_axis(ur5):
    ur5.set_joint_positions(ur5.joint_names, [0.0] * 22)
    ur5.set_joint_positions(['elbow_joint', 'wrist_2_joint', 'joint_1.0'], [0.7, -0.4, 0.5])
    before = {k: v.copy() for k, v in ur5.placements().items()}
    a = 0.8
    ur5.set_joint_positions(['shoulder_pan_joint'], [a])
    after = ur5.placements()
    Rz = np.eye(4)
    Rz[:3, :3] = rpy_to_matrix(0, 0, a)
    for name in before:
        if name.startswith('base_link'):
            assert np.allclose(after[name], before[name])      # the base does not move
        else:
            assert np.allclose(after[name], Rz @ before[name], atol=1e-9), name


def test_unknown_and_non_finite_joints_are_reported_not_applied(ur5):
    ur5.set_joint_positions(['elbow_joint'], [0.3])
    applied, unknown, bad = ur5.set_joint_positions(['elbow_joint', 'bogus', 'wrist_1_joint'],
                                                    [0.5, 1.0, float('nan')])
    assert (applied, unknown, bad) == (1, ['bogus'], ['wrist_1_joint'])
    q = ur5.joint_positions()
    assert q['elbow_joint'] == 0.5 and np.isfinite(q['wrist_1_joint'])
    with pytest.raises(ValueError):
        ur5.set_joint_positions(['elbow_joint'], [0.1, 0.2])


def test_placements_are_rigid_transforms(ur5):
    ur5.set_joint_positions(ur5.joint_names, np.linspace(-0.5, 0.5, 22))
    for T in ur5.placements().values():
        R = T[:3, :3]
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(R), 1.0)


def _stl_vertices(path: Path) -> np.ndarray:
    data = path.read_bytes()
    n = struct.unpack('<I', data[80:84])[0]
    if len(data) == 84 + 50 * n:                                   # binary STL
        rec = np.frombuffer(data[84:], dtype=np.dtype([('n', '<3f4'), ('v', '<9f4'), ('a', '<u2')]), count=n)
        return rec['v'].reshape(-1, 3).astype(float)
    pts = [list(map(float, ln.split()[1:4])) for ln in data.decode().splitlines() if ln.strip().startswith('vertex')]
    return np.array(pts)


def test_mesh_vertices_match_the_mesh_file(ur5):
    tip = example_robot_data_dir() / 'allegro_hand_description/meshes/link_3.0_tip.STL'
    if not tip.exists():
        pytest.skip(f'{tip} missing')
    raw = _stl_vertices(tip)
    vis = {v.name: v for v in ur5.visuals()}
    g = vis['link_3.0_tip_0'].geometry
    assert isinstance(g, meshcat_codec.mg.TriangularMeshGeometry)
    assert np.allclose(g.vertices.min(0), raw.min(0), atol=1e-5) and np.allclose(g.vertices.max(0), raw.max(0),
                                                                                   atol=1e-5)
    assert g.faces.max() < len(g.vertices) and vis['link_3.0_tip_0'].triangles == len(g.faces)


def _tiny_urdf(body: str) -> str:
    return f'<robot name="t"><link name="base"/>{body}</robot>'


def test_scaled_mesh_and_primitives(tmp_path):
    tip = example_robot_data_dir() / 'allegro_hand_description/meshes/link_3.0_tip.STL'
    urdf = _tiny_urdf(f'''
      <joint name="j" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <link name="a">
        <visual><geometry><mesh filename="{tip}" scale="2 2 2"/></geometry></visual>
        <visual><origin xyz="0 0 0.5"/><geometry><box size="0.1 0.2 0.3"/></geometry></visual>
        <visual><geometry><cylinder radius="0.05" length="0.4"/></geometry></visual>
        <visual><geometry><sphere radius="0.07"/></geometry></visual>
      </link>
      <joint name="c" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>
      <link name="b"><visual><origin xyz="1 0 0"/><geometry><sphere radius="0.01"/></geometry></visual></link>''')
    m = RobotVisualModel(urdf, 't')
    vis = m.visuals()
    mesh = vis[0].geometry
    raw = _stl_vertices(tip)
    assert np.allclose(np.ptp(mesh.vertices, axis=0), 2 * np.ptp(raw, axis=0), rtol=1e-4)
    assert vis[1].geometry.lengths == [0.1, 0.2, 0.3]
    cyl = vis[2].geometry
    assert isinstance(cyl, ZCylinder) and cyl.height == pytest.approx(0.4) and cyl.radiusTop == pytest.approx(0.05)
    # the object matrix meshcat sends (three.js reads it column-major) turns the y-axis cylinder onto z
    lowered = meshcat_codec.mg.Mesh(cyl, meshcat_codec.material()).lower()
    M = np.asarray(lowered['object']['matrix']).reshape(4, 4).T
    assert np.allclose(M[:3, :3] @ [0, 1, 0], [0, 0, 1])
    assert vis[3].geometry.radius == pytest.approx(0.07)
    # continuous joint: set by angle, read back by angle
    m.set_joint_positions(['c', 'j'], [2.5, 0.2])
    assert m.joint_positions()['c'] == pytest.approx(2.5)
    pb = m.placements()[vis[4].name]
    assert np.allclose(pb[:3, 3], [np.cos(2.7), np.sin(2.7), 0], atol=1e-9)


def test_bad_urdf_is_a_clear_error():
    with pytest.raises(ValueError, match='could not be loaded'):
        RobotVisualModel('<robot name="x"><link name="a"/><joint name="j" type="revolute"><parent link="nope"/>'
                         '<child link="a"/></joint></robot>', 'broken')


def test_encoded_visual_is_a_meshcat_set_object(ur5):
    v = ur5.visuals()[0]
    data = meshcat_codec.encode_set_object('/meshcat/robots/r/links/x', v.geometry, meshcat_codec.material(v.rgba))
    cmd = meshcat_codec.decode(data)
    assert cmd['type'] == 'set_object' and cmd['path'] == '/meshcat/robots/r/links/x'
    assert cmd['object']['geometries'][0]['type'] == 'BufferGeometry'


def test_simplify_mesh_properties(ur5):
    from anyteleop_web.robot_geometry import simplify_mesh
    g = {v.name: v for v in ur5.visuals()}['upper_arm_link_0'].geometry
    v0, f0 = g.vertices.astype(float), g.faces.astype(np.int64)
    same_v, same_f = simplify_mesh(v0, f0, 0.0)
    assert same_v is v0 or np.array_equal(same_v, v0)
    cell = 0.003
    v, f = simplify_mesh(v0, f0, cell)
    assert len(f) < len(f0) / 2 and f.max() < len(v) and f.min() >= 0
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]))      # no degenerate faces
    assert len(np.unique(np.sort(f, axis=1), axis=0)) == len(f)                          # no duplicates
    # every output vertex is the mean of input vertices of one cell: within a cell diagonal of the input
    from scipy.spatial import cKDTree
    d, _ = cKDTree(v0).query(v)
    assert d.max() <= cell * np.sqrt(3) + 1e-9
    # most input vertices stay close to an output vertex, and the extents hold to two cells
    d_in, _ = cKDTree(v).query(v0)
    assert np.percentile(d_in, 95) <= cell * np.sqrt(3)
    assert np.allclose(v.min(0), v0.min(0), atol=2 * cell) and np.allclose(v.max(0), v0.max(0), atol=2 * cell)
    # the default visuals of the viewer (3 mm) are a third of the triangles
    total = sum(x.triangles for x in ur5.visuals(0.003))
    assert total < 0.5 * sum(x.triangles for x in ur5.visuals())
