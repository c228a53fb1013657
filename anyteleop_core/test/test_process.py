"""process.spawn's scheduling (niceness, CPU affinity) and what check_scheduling names when the kernel refuses it."""
import os
import resource
import shutil
import subprocess
import sys

import pytest

from anyteleop_core import process

SLEEP = ['sleep', '30']


def spawned(**kw) -> subprocess.Popen:
    return process.spawn(SLEEP, **kw)


def test_nice_and_cpus_are_applied_before_exec():
    cpu = sorted(os.sched_getaffinity(0))[-1]
    p = spawned(nice=4, cpus=[cpu])
    try:
        assert os.getpriority(os.PRIO_PROCESS, p.pid) == min(19, os.getpriority(os.PRIO_PROCESS, 0) + 4)
        assert os.sched_getaffinity(p.pid) == {cpu}
        assert process.check_scheduling(p.pid, 4, [cpu]) == []
    finally:
        process.stop(p, timeout=2)


def test_a_cpu_the_machine_lacks_is_named_and_the_process_runs_on_the_allowed_ones():
    p = spawned(cpus=[4095])
    try:
        assert p.poll() is None
        assert os.sched_getaffinity(p.pid) == os.sched_getaffinity(0)
        (problem,) = process.check_scheduling(p.pid, 0, [4095])
        assert problem.startswith('CPU affinity [4095] not applied')
    finally:
        process.stop(p, timeout=2)


@pytest.mark.skipif(shutil.which('setpriv') is None, reason='util-linux setpriv is needed to drop CAP_SYS_NICE')
def test_a_negative_nice_without_the_privilege_is_named_and_the_process_runs_at_its_parents():
    """Without CAP_SYS_NICE (dropped from the bounding set) and with RLIMIT_NICE 0 the kernel refuses nice -3."""
    code = ('import os\n'
            'from anyteleop_core import process\n'
            'p = process.spawn(["sleep", "5"], nice=-3)\n'
            'print(os.getpriority(os.PRIO_PROCESS, p.pid), process.check_scheduling(p.pid, -3))\n'
            'process.stop(p, timeout=1)\n')
    r = subprocess.run(['setpriv', '--bounding-set=-sys_nice', '--inh-caps=-sys_nice', sys.executable, '-c', code],
                       capture_output=True, text=True, timeout=60,
                       preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_NICE, (0, 0)))
    assert r.returncode == 0, r.stderr
    base = os.getpriority(os.PRIO_PROCESS, 0)
    assert r.stdout.startswith(f'{base} '), r.stdout
    assert 'niceness' in r.stdout and 'not granted' in r.stdout and 'CAP_SYS_NICE' in r.stdout, r.stdout
