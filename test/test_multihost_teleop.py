"""Collaborative setup across hosts: an operator unit (camera driver on the real hand video ->
hand detector -> fusion) on one host and the server (retargeting, motion, pybullet sim,
recorder) on another, in network namespaces joined by a veth pair. DDS runs over UDP
across the veth (shared memory off); the discovery recipe for networks without multicast
is used: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST + ROS_STATIC_PEERS=<the other host>."""
import os
import sys

import numpy as np
import pytest
import yaml

import netns
from anyteleop_core import process
from anyteleop_core.bag import read_bag
from anyteleop_ros.testing import shared_data

pytestmark = [pytest.mark.graph, pytest.mark.slow,
              pytest.mark.skipif(netns.available() is not None, reason=str(netns.available()))]
DURATION = 45


def graph(tmp_path, name, data):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def test_operator_unit_and_server_on_two_hosts(tmp_path):
    video = shared_data('human_hand_video.mp4')
    bag = tmp_path / 'server_bag'
    op_graph = graph(tmp_path, 'operator.yaml', {'include': [
        {'file': 'config/graphs/parts/operator_camera.yaml',
         'args': {'operator': '/operator0', 'source': 'video', 'video_path': str(video), 'depth': False}}]})
    server_graph = graph(tmp_path, 'server.yaml', {
        'include': [{'file': 'config/graphs/parts/robot.yaml',
                     'args': {'robot_ns': '/robot0', 'robot': 'ur5_allegro', 'operator': '/operator0'}}],
        'nodes': [
            {'name': 'sim', 'package': 'anyteleop_sim_bridge', 'executable': 'sim_bridge',
             'params_files': ['config/nodes/sim_bridge.yaml'], 'parameters': {'scene': 'relocate'}},
            {'name': 'recorder', 'package': 'anyteleop_bringup', 'executable': 'recorder',
             'parameters': {'output': str(bag), 'topics': ['/operator0/operator_hand', '/robot0/hand_target',
                                                           '/robot0/joint_command', '/robot0/joint_states']}}]})
    base = dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS='UDPv4', PYTHONUNBUFFERED='1',
                ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    launch = [sys.executable, '-m', 'anyteleop_bringup.cli', 'launch']
    with netns.VethPair() as (op_host, server_host):
        server = process.spawn(server_host.prefix() + launch + [str(server_graph), '--duration', str(DURATION + 10)],
                               env=dict(base, ROS_STATIC_PEERS=op_host.address))
        op = process.spawn(op_host.prefix() + launch + [str(op_graph), '--duration', str(DURATION)],
                           env=dict(base, ROS_STATIC_PEERS=server_host.address))
        try:
            op_out, _ = op.communicate(timeout=DURATION + 60)
            server_out, _ = server.communicate(timeout=60)
        finally:
            process.stop(op)
            process.stop(server)
    assert op.returncode == 0, op_out[-4000:]
    assert server.returncode == 0, server_out[-4000:]
    msgs = read_bag(bag)
    hands = [m for _, m in msgs.get('/operator0/operator_hand', [])]
    # the fused hand crossed the veth from the operator host and drove the server's robot
    assert len(hands) > 100, server_out[-3000:]
    assert sum(h.state != 0 for h in hands) > 0.9 * len(hands)
    assert len(msgs.get('/robot0/hand_target', [])) > 100
    cmds = [m for _, m in msgs.get('/robot0/joint_command', [])]
    assert len(cmds) > 1000
    q = np.array([m.position for _, m in msgs['/robot0/joint_states']])
    finger = q[:, 6:]          # Allegro joints follow the operator's fingers
    assert np.ptp(finger, axis=0).max() > 0.3
