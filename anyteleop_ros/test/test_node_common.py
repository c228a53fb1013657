"""AnyteleopNode: parameter tables (descriptors, unknown names, checked values); float parameters accept
integers (params files, name:=value) and reject non-numbers; clean stop on signals; stamp conversions."""
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_ros.node_common import AnyteleopNode, ns_to_duration, ns_to_time, stamp_to_ns, stamp_to_sec


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


@pytest.mark.parametrize('ns', [0, 1, 999_999_999, 1_000_000_000, 1_765_000_000_123_456_789])
def test_nanoseconds_round_trip_through_time(ns):
    t = ns_to_time(ns)
    assert 0 <= t.nanosec < 1_000_000_000
    assert stamp_to_ns(t) == ns
    assert stamp_to_sec(t) == pytest.approx(ns * 1e-9, abs=1e-6)      # a double keeps ~0.2 us at 2026


def test_duration_splits_seconds_and_clamps_a_negative_span_to_zero():
    d = ns_to_duration(8_333_333)                     # one 120 Hz period
    assert (d.sec, d.nanosec) == (0, 8_333_333)
    d = ns_to_duration(2_500_000_000)
    assert (d.sec, d.nanosec) == (2, 500_000_000)
    d = ns_to_duration(-5)
    assert (d.sec, d.nanosec) == (0, 0)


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
        with pytest.raises(ValueError, match="/param_test: parameter rate_hz: expected a number, got 'fast'"):
            node.declare_parameter('rate_hz', 60.0)
        with pytest.raises(ValueError, match="/param_test: parameter gains: expected a list of numbers"):
            node.declare_parameter('gains', [0.0])
        with pytest.raises(ValueError, match="/param_test: parameter flag: expected a number"):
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



TABLE = ParameterTable('param_test', [
    Param('rate_hz', 60.0, 'loop rate', positive=True),
    Param('depth', 2, 'queue depth', minimum=1, maximum=100),
    Param('mode', 'fast', 'how', choices=('fast', 'slow')),
    Param('device', '0', 'webcam index or path', text=True),
    Param('gains', [0.5, 0.5], 'gains'),
    Param('topics', [''], 'topics'),
    Param('live', True, 'live', read_only=False),
])


def test_a_table_declares_every_parameter_with_its_descriptor(context):
    node = _node(context, rate_hz=30, device=2, gains=[1, 2])
    try:
        values = node.declare_table(TABLE)
        assert values == {'rate_hz': 30.0, 'depth': 2, 'mode': 'fast', 'device': '2', 'gains': [1.0, 2.0],
                          'topics': [''], 'live': True}
        assert node.get_parameter('rate_hz').type_ == Parameter.Type.DOUBLE
        assert node.get_parameter('device').value == '2'
        assert list(node.get_parameter('gains').value) == [1.0, 2.0]
        d = node.describe_parameter('rate_hz')
        assert d.description == 'loop rate' and d.read_only and d.additional_constraints == '> 0'
        assert d.floating_point_range[0].from_value == 0.0 and d.floating_point_range[0].to_value == float('inf')
        d = node.describe_parameter('depth')
        assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (1, 100)
        assert node.describe_parameter('mode').additional_constraints == 'one of `fast`, `slow`'
        assert not node.describe_parameter('live').read_only
        assert not node.set_parameters([Parameter('depth', value=3)])[0].successful     # read-only
        with pytest.raises(RuntimeError, match="'extra' is not in the node's parameter table"):
            node.declare_parameter('extra', 1)
    finally:
        node.destroy_node()


@pytest.mark.parametrize('overrides, message', [
    ({'rate_hzz': 30.0}, "/param_test: unknown parameter 'rate_hzz' \\(did you mean 'rate_hz'\\?\\)"),
    ({'colour': 'red'}, "/param_test: unknown parameter 'colour'$"),
    ({'rate_hz': 0.0}, '/param_test: parameter rate_hz: must be > 0, got 0.0'),
    ({'depth': 101}, '/param_test: parameter depth: must be <= 100, got 101'),
    ({'mode': 'medium'}, "/param_test: parameter mode: expected one of fast, slow, got 'medium'"),
    ({'topics': 'a'}, "/param_test: parameter topics: expected a list of strings, got 'a'"),
    ({'live': 1}, '/param_test: parameter live: expected true or false, got 1'),
])
def test_a_table_rejects_unknown_names_and_bad_values_naming_node_and_parameter(context, overrides, message):
    node = _node(context, **overrides)
    try:
        with pytest.raises(ValueError, match=message):
            node.declare_table(TABLE)
    finally:
        node.destroy_node()


def test_rclpy_own_parameters_are_not_unknown(context):
    node = _node(context, use_sim_time=False)
    try:
        assert node.declare_table(TABLE)['depth'] == 2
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
