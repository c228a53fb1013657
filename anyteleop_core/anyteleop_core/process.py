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


def _child_setup(nice: int = 0, cpus: Sequence[int] | None = None) -> None:
    os.setpgid(0, 0)
    tie_to_parent()
    # before exec, in the only thread: every thread the program starts inherits both settings.
    # A setting the kernel refuses (a negative niceness without CAP_SYS_NICE, a CPU outside the
    # process's allowed set) is left as it was: the program still runs; check_scheduling reports it
    if nice:
        try:
            os.nice(nice)
        except OSError:
            pass
    if cpus:
        try:
            os.sched_setaffinity(0, cpus)
        except OSError:
            pass


def spawn(argv: Sequence[str], env: dict | None = None, cwd: str | None = None,
          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, nice: int = 0,
          cpus: Sequence[int] | None = None) -> subprocess.Popen:
    """Start argv in its own process group, killed if this process dies.

    ``nice`` is added to this process's niceness (> 0: lower CPU priority, for processes off the critical
    path, e.g. a recorder; < 0: higher, needs CAP_SYS_NICE or RLIMIT_NICE); ``cpus``: the CPUs it may run
    on (None / empty: those of this process). Both are set in the child before it execs, for all its
    threads; what the kernel refuses is not applied and :func:`check_scheduling` names it."""
    cpus = sorted(set(cpus)) if cpus else None
    return subprocess.Popen(list(argv), env=env, cwd=cwd, stdout=stdout, stderr=stderr,
                            stdin=subprocess.DEVNULL, preexec_fn=lambda: _child_setup(nice, cpus),
                            text=True, bufsize=1, errors='replace')


def check_scheduling(pid: int, nice: int = 0, cpus: Sequence[int] | None = None) -> list[str]:
    """What of the ``nice`` / ``cpus`` given to :func:`spawn` the process ``pid`` did not get (one sentence
    each; empty when everything was applied or the process is gone). Call it right after spawn."""
    problems = []
    try:
        if nice:
            want = min(19, max(-20, os.getpriority(os.PRIO_PROCESS, 0) + nice))
            got = os.getpriority(os.PRIO_PROCESS, pid)
            if got != want:
                problems.append(f'niceness {want} (nice {nice:+d}) not granted, it runs at {got}'
                                + (' (a negative nice needs CAP_SYS_NICE or RLIMIT_NICE)' if nice < 0 else ''))
        if cpus:
            got_cpus = os.sched_getaffinity(pid)
            if got_cpus != set(cpus):
                problems.append(f'CPU affinity {sorted(set(cpus))} not applied (allowed here: '
                                f'{sorted(os.sched_getaffinity(0))}), it runs on {sorted(got_cpus)}')
    except (ProcessLookupError, PermissionError):
        return []
    return problems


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
