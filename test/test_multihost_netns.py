"""Nodes on two hosts: network namespaces joined by a veth pair, DDS over UDP across it.

* default discovery (multicast on the shared subnet) finds the other host;
* the recipe for networks without multicast, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST plus
  ROS_STATIC_PEERS=<other host>, works; and without the peers list the hosts do not see
  each other (the control that shows the peers list is what connects them).
"""
import os

import pytest

import netns
from anyteleop_core import executables, process
from anyteleop_core.bag import read_bag

pytestmark = [pytest.mark.graph,
              pytest.mark.skipif(netns.available() is not None, reason=str(netns.available()))]


def run_pair(a, b, tmp_path, env_a, env_b, timeout=25):
    bag = tmp_path / 'bag'
    base = dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS='UDPv4', PYTHONUNBUFFERED='1')
    for k in ('ROS_STATIC_PEERS', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        base.pop(k, None)
    rec = process.spawn(b.prefix() + executables.resolve('anyteleop_bringup', 'recorder') + [
        '--ros-args', '-p', f'output:={bag}', '-p', 'topics:=[/joint_states,/cam0/hand_detection]'],
        env=dict(base, **env_b))
    pub = process.spawn(a.prefix() + executables.resolve('anyteleop_bringup', 'sequence_publisher') + [
        '--ros-args', '-p', 'joint_states_count:=100', '-p', 'detections_count:=30',
        '-p', 'wait_for_subscribers:=1', '-p', 'wait_timeout:=10.0'], env=dict(base, **env_a))
    try:
        pub_out, _ = pub.communicate(timeout=timeout)
    finally:
        process.stop(pub)
        process.stop(rec, timeout=10)
    rec_out = rec.stdout.read()
    return pub.returncode, pub_out, rec_out, bag


def test_default_discovery_across_hosts(tmp_path):
    with netns.VethPair() as (a, b):
        code, pub_out, rec_out, bag = run_pair(a, b, tmp_path, {}, {})
    assert code == 0, pub_out + rec_out
    msgs = read_bag(bag)
    assert len(msgs['/joint_states']) == 100 and len(msgs['/cam0/hand_detection']) == 30


def test_static_peers_without_automatic_discovery_across_hosts(tmp_path):
    with netns.VethPair() as (a, b):
        env_a = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': b.address}
        env_b = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': a.address}
        code, pub_out, rec_out, bag = run_pair(a, b, tmp_path, env_a, env_b)
    assert code == 0, pub_out + rec_out
    msgs = read_bag(bag)
    assert len(msgs['/joint_states']) == 100 and len(msgs['/cam0/hand_detection']) == 30


def test_localhost_range_without_peers_does_not_cross_hosts(tmp_path):
    with netns.VethPair() as (a, b):
        env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
        code, pub_out, rec_out, _bag = run_pair(a, b, tmp_path, env, env)
    assert code == 3, pub_out       # the publisher gave up: it never saw the other host's subscriber
    assert 'no subscribers' in pub_out
