"""Two 'hosts' on one machine: network namespaces joined by a veth pair (root only).

Traffic between them crosses the veth (10.x.0.1 <-> 10.x.0.2), never the
machine's network. Fast DDS's shared-memory transport would bypass the network
between processes of one machine, so tests that use this set
``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``.
"""
from __future__ import annotations

import os
import random
import shutil
import subprocess
from dataclasses import dataclass


def available() -> str | None:
    """None when netns tests can run here, else the reason they cannot."""
    if os.geteuid() != 0:
        return 'network namespaces need root'
    if not shutil.which('ip'):
        return 'iproute2 (ip) is not installed'
    return None


def _ip(*args: str) -> None:
    subprocess.run(['ip', *args], check=True, capture_output=True, text=True)


@dataclass
class Host:
    netns: str
    address: str

    def prefix(self) -> list[str]:
        """argv prefix that runs a command inside this host's namespace."""
        return ['ip', 'netns', 'exec', self.netns]


class VethPair:
    """``with VethPair() as (a, b):`` two hosts a (x.1) and b (x.2); torn down on exit."""

    def __init__(self) -> None:
        tag = f'{os.getpid() % 10000}{random.randint(0, 99)}'
        subnet = random.randint(20, 250)
        self.a = Host(f'at{tag}a', f'10.{subnet}.0.1')
        self.b = Host(f'at{tag}b', f'10.{subnet}.0.2')
        self._veth = (f'va{tag}', f'vb{tag}')

    def __enter__(self) -> tuple[Host, Host]:
        va, vb = self._veth
        _ip('netns', 'add', self.a.netns)
        _ip('netns', 'add', self.b.netns)
        try:
            _ip('link', 'add', va, 'type', 'veth', 'peer', 'name', vb)
            for host, dev in ((self.a, va), (self.b, vb)):
                _ip('link', 'set', dev, 'netns', host.netns)
                _ip('-n', host.netns, 'addr', 'add', f'{host.address}/24', 'dev', dev)
                _ip('-n', host.netns, 'link', 'set', 'lo', 'up')
                _ip('-n', host.netns, 'link', 'set', dev, 'up')
        except subprocess.CalledProcessError:
            self.__exit__()
            raise
        return self.a, self.b

    def __exit__(self, *exc) -> None:
        for host in (self.a, self.b):
            subprocess.run(['ip', 'netns', 'del', host.netns], capture_output=True)
