"""How camera images travel between processes (pure Python, no rclpy).

Measured here (docs/detection.md "Image transport"): with Fast DDS's default
transports a 640x480 rgb8 image takes 13-16 ms per hop because it does not fit
the 512 KiB shared-memory segment and falls back to fragmented UDP; best
effort over that path loses most frames. A participant profile with a large
shared-memory segment on the PUBLISHING side brings the hop to ~2.5-3.5 ms
with reliable QoS and no loss. Image publishers call
:func:`configure_fastdds` before ``rclpy.init``.
"""
from __future__ import annotations

import os
from pathlib import Path

PROFILE = Path(__file__).resolve().parent / 'fastdds' / 'images_shm.xml'
_PROFILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def configure_fastdds(environ: dict | None = None, free_large_samples: bool = False) -> str:
    """Point Fast DDS at the large-segment SHM profile for this process; returns what was done.

    ``free_large_samples``: also take the profile's endpoint settings (``RMW_FASTRTPS_USE_QOS_FROM_XML=1``):
    rmw_fastrtps_cpp's own, except that a reader frees each sample's payload once taken, so one huge
    message does not leave its size allocated in the process (measured: a hand detector sent one
    8000 x 8000 image kept +225 MB of RSS with rmw's default, +34 MB with this).

    Respects a profile file the user set already, ``ANYTELEOP_FASTDDS_PROFILE=off``
    (keep Fast DDS defaults) or ``=<path>`` (another profile), and any
    RMW other than Fast DDS.
    """
    env = os.environ if environ is None else environ
    rmw = env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    if 'fastrtps' not in rmw and 'fastdds' not in rmw:
        return f'not Fast DDS ({rmw}): untouched'
    for var in _PROFILE_VARS:
        if env.get(var) == str(PROFILE) and free_large_samples:
            env['RMW_FASTRTPS_USE_QOS_FROM_XML'] = '1'
            return f'{var} already set: {env[var]}; RMW_FASTRTPS_USE_QOS_FROM_XML=1'
        if env.get(var):
            return f'{var} already set: {env[var]}'
    choice = env.get('ANYTELEOP_FASTDDS_PROFILE', '')
    if choice.lower() in ('off', 'none', 'default', '0'):
        return 'ANYTELEOP_FASTDDS_PROFILE=off: Fast DDS defaults'
    path = Path(choice) if choice else PROFILE
    if not path.is_file():
        raise FileNotFoundError(f'Fast DDS profile {path} (ANYTELEOP_FASTDDS_PROFILE) does not exist')
    # Fast DDS 2.14 (ROS 2 Jazzy) reads the FASTRTPS_ name
    env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(path)
    if free_large_samples and path == PROFILE:
        env['RMW_FASTRTPS_USE_QOS_FROM_XML'] = '1'
        return f'FASTRTPS_DEFAULT_PROFILES_FILE={path}, RMW_FASTRTPS_USE_QOS_FROM_XML=1'
    return f'FASTRTPS_DEFAULT_PROFILES_FILE={path}'
