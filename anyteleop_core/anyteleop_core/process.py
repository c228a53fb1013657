"""Child processes tied to their parent (pure Python, no rclpy).

Every node process the launcher (or a test) starts:

* runs in its own process group, so a signal reaches the node and whatever it
  spawned (e.g. meshcat's server) and not the parent;
* gets ``PR_SET_PDEATHSIG = SIGKILL``: if the parent dies, even by SIGKILL,
  the kernel kills the child, so no node is left behind.

A node that starts helper processes of its own should call
:func:`tie_to_parent` in them (``preexec_fn=tie_to_parent``) for the same
guarantee one level down.
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
from typing import Sequence

PR_SET_PDEATHSIG = 1
_libc = ctypes.CDLL(None, use_errno=True)


def tie_to_parent(sig: int = signal.SIGKILL) -> None:
    """In a child (preexec_fn): die with ``sig`` when the parent dies."""
    if _libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), 'prctl(PR_SET_PDEATHSIG) failed')


def _child_setup(nice: int = 0) -> None:
    os.setpgid(0, 0)
    tie_to_parent()
    if nice:
        os.nice(nice)


def spawn(argv: Sequence[str], env: dict | None = None, cwd: str | None = None,
          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, nice: int = 0) -> subprocess.Popen:
    """Start argv in its own process group, killed if this process dies; ``nice`` > 0 lowers
    its CPU priority (for processes off the critical path, e.g. a recorder)."""
    return subprocess.Popen(list(argv), env=env, cwd=cwd, stdout=stdout, stderr=stderr,
                            stdin=subprocess.DEVNULL, preexec_fn=lambda: _child_setup(nice),
                            text=True, bufsize=1, errors='replace')


def signal_group(proc: subprocess.Popen, sig: int) -> None:
    """Send sig to the process group of proc (ignore if it is gone)."""
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def stop(proc: subprocess.Popen, timeout: float = 5.0, first: int = signal.SIGINT) -> int:
    """SIGINT (or ``first``), then SIGTERM, then SIGKILL, each after ``timeout``; returns the code."""
    for sig in (first, signal.SIGTERM, signal.SIGKILL):
        if proc.poll() is not None:
            break
        signal_group(proc, sig)
        try:
            proc.wait(timeout=timeout if sig != signal.SIGKILL else None)
        except subprocess.TimeoutExpired:
            continue
    # reap the rest of the group (grandchildren) quietly
    signal_group(proc, signal.SIGKILL)
    return proc.wait()
