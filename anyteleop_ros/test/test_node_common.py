"""AnyteleopNode: float parameters accept integers (params files, name:=value), reject non-numbers."""
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from anyteleop_ros.node_common import AnyteleopNode


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def _node(context, **overrides):
    return AnyteleopNode('param_test', context=context, start_parameter_services=False,
                         parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def test_integer_for_a_float_parameter_is_a_float(context):
    node = _node(context, rate_hz=30, gains=[1, 2, 3])
    try:
        p = node.declare_parameter('rate_hz', 60.0)
        assert p.value == 30.0 and isinstance(p.value, float)
        assert node.get_parameter('rate_hz').type_ == Parameter.Type.DOUBLE
        g = node.declare_parameter('gains', [0.0])
        assert list(g.value) == [1.0, 2.0, 3.0] and all(isinstance(v, float) for v in g.value)
        assert node.declare_parameter('untouched', 0.5).value == 0.5
    finally:
        node.destroy_node()


def test_a_string_for_a_float_parameter_names_the_parameter(context):
    node = _node(context, rate_hz='fast', gains=['a'], flag=True)
    try:
        with pytest.raises(ValueError, match="parameter 'rate_hz' must be a number"):
            node.declare_parameter('rate_hz', 60.0)
        with pytest.raises(ValueError, match="'gains' must be a list of numbers"):
            node.declare_parameter('gains', [0.0])
        with pytest.raises(ValueError, match="'flag' must be a number"):
            node.declare_parameter('flag', 1.0)
    finally:
        node.destroy_node()


def test_other_types_keep_rclpy_behaviour(context):
    from rclpy.exceptions import InvalidParameterTypeException
    node = _node(context, count='three', name='x')
    try:
        with pytest.raises(InvalidParameterTypeException):
            node.declare_parameter('count', 3)        # an int parameter stays strictly typed
        assert node.declare_parameter('name', '').value == 'x'
    finally:
        node.destroy_node()


_BUSY_NODE = '''
import sys, time
from anyteleop_ros.node_common import AnyteleopNode, make_executor, run_node


class Busy(AnyteleopNode):
    def __init__(self):
        super().__init__('busy_node')
        self.create_timer(0.002, self.work)
        print('ready', flush=True)

    def work(self):                       # Python code running almost all the time, inside callbacks
        t = time.perf_counter()
        while time.perf_counter() - t < 0.05:
            pass


sys.exit(run_node(Busy, executor_factory=make_executor if sys.argv[1] == 'events' else None))
'''


@pytest.mark.parametrize('executor', ['events', 'single'])
@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM'])
def test_a_signal_during_a_callback_stops_the_node_cleanly(executor, sig):
    """Ctrl-C / SIGTERM while a callback runs: exit code 0, no exception report, no traceback."""
    import signal
    import subprocess
    import sys
    import time
    proc = subprocess.Popen([sys.executable, '-c', _BUSY_NODE, executor], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout.readline().strip() == 'ready'
        time.sleep(0.5)
        proc.send_signal(getattr(signal, sig))
        out, _ = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    assert 'Traceback' not in out and 'Exception in' not in out and 'FATAL' not in out, out
