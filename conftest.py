"""pytest setup for the whole workspace.

Every test run gets its own random ROS_DOMAIN_ID (so parallel runs on one
machine do not see each other's nodes) and loopback-only DDS discovery. Node
processes started by the tests inherit both.
"""
import os
import random

os.environ['ROS_DOMAIN_ID'] = os.environ.get('ANYTELEOP_TEST_DOMAIN_ID') or str(random.randint(1, 200))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_LOCALHOST_ONLY', None)
os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
os.environ.setdefault('PYTHONUNBUFFERED', '1')
