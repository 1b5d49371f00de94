"""
Helpers for tests that talk to kinematics_node over real DDS.

The node runs in a subprocess (its console script, or ``python -m``); the
test side is a :class:`Probe`: an rclpy node in its own Context that
publishes commands and collects every output message.  Traffic stays on
this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) in the domain the
test module picks.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
import contextlib
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from rclpy.context import Context
from rclpy.executors import ShutdownException, SingleThreadedExecutor, TimeoutException
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from wheel_loader_kinematics.ros.messages import DIAGNOSTIC_NAME

REPO = Path(__file__).resolve().parents[1]

#: The ROS_DOMAIN_ID of each test module (and node benchmark) that talks DDS is
#: ``WLK_TEST_DOMAIN_BASE`` (default 50) plus its offset here, 0 to 4: the test modules
#: run one after another in one pytest process and each stops its nodes before the
#: next starts, so modules share a domain; the benchmarks, which may run beside the
#: suite, have offset 4 with the storm test.  Two copies of the suite on one machine
#: (two checkouts, CI beside a developer) stay apart with bases at least 5 apart.
DOMAIN_OFFSETS = {'node': 0, 'efforts': 0, 'guard': 0, 'robot': 0,
                  'colcon': 1, 'fastdds': 1, 'launch': 1, 'tutorial': 1, 'markers': 1,
                  'bag': 2, 'replay': 2, 'pipeline': 2, 'recovery': 2,
                  'hydraulic': 3, 'weighing': 3,
                  'storm': 4, 'bench_node': 4, 'bench_node_hydraulic': 4,
                  'bench_memory': 4}


#: s: how long :meth:`SideNode.wait_for` takes ready callbacks between looks at its predicate.
BATCH_S = 0.05


def domain_for(module: str) -> int:
    """Return the ROS_DOMAIN_ID of a test module (see DOMAIN_OFFSETS)."""
    base = int(os.environ.get('WLK_TEST_DOMAIN_BASE', '50'))
    return base + DOMAIN_OFFSETS[module]


def ros_env(domain_id: int, python_path: Sequence[str] | None = None) -> dict[str, str]:
    """
    Return os.environ for a DDS process confined to this host and ``domain_id``.

    PYTHONPATH gets the repository in front (for the ``python -m`` fallback)
    unless ``python_path`` gives it exactly.
    """
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='wlk_roslog_'))
    env.setdefault('PYTHONUNBUFFERED', '1')
    if python_path is None:
        python_path = [str(REPO), env.get('PYTHONPATH', '')]
    env['PYTHONPATH'] = os.pathsep.join(p for p in python_path if p)
    return env


def script_command(script: str, module: str) -> list[str]:
    """Return the command of a console script, or ``python -m module`` if not installed."""
    for candidate in (REPO / '.venv' / 'bin' / script, Path(sys.executable).parent / script):
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return [str(candidate)]
    found = shutil.which(script)
    if found:
        return [found]
    return [sys.executable, '-m', module]


def node_command() -> list[str]:
    """Return the command that starts kinematics_node (console script if installed)."""
    return script_command('kinematics_node', 'wheel_loader_kinematics.ros.node')


def commander_command() -> list[str]:
    """Return the command that starts the commander (console script if installed)."""
    return script_command('commander', 'wheel_loader_kinematics.ros.commander')


def cpu_seconds(pid: int) -> float:
    """Return the user + system CPU time of a running process (s, from /proc/<pid>/stat)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class NodeProcess:
    """A process started with ``--ros-args`` arguments; stdout/stderr go to files."""

    def __init__(self, command: Sequence[str], domain_id: int, log_dir: Path,
                 ros_args: Sequence[str] = (), name: str = 'node',
                 python_path: Sequence[str] | None = None) -> None:
        """Start ``command`` with ``--ros-args *ros_args`` in ``domain_id``."""
        log_dir.mkdir(parents=True, exist_ok=True)
        self.stdout_path = log_dir / f'{name}.stdout'
        self.stderr_path = log_dir / f'{name}.stderr'
        env = ros_env(domain_id, python_path)
        self.env = env
        env['ROS_LOG_DIR'] = str(log_dir / 'ros_log')
        args = list(command) + (['--ros-args', *ros_args] if ros_args else [])
        with self.stdout_path.open('wb') as out, self.stderr_path.open('wb') as err:
            self.process = subprocess.Popen(args, env=env, stdout=out, stderr=err,
                                            cwd=str(log_dir))

    @property
    def pid(self) -> int:
        """Return the process id."""
        return self.process.pid

    def alive(self) -> bool:
        """Return True while the process runs."""
        return self.process.poll() is None

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig``, wait up to ``timeout`` s (then kill); return the exit code."""
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        return self.process.returncode

    def stderr(self) -> str:
        """Return what the process wrote to stderr so far."""
        return self.stderr_path.read_text(errors='replace')

    def stdout(self) -> str:
        """Return what the process wrote to stdout so far."""
        return self.stdout_path.read_text(errors='replace')


def diag_values(msg: DiagnosticArray) -> dict[str, str] | None:
    """Return the key-values of the node's DiagnosticStatus in ``msg`` (None if absent)."""
    for status in msg.status:
        if status.name == DIAGNOSTIC_NAME:
            return {kv.key: kv.value for kv in status.values}
    return None


def diag_status(msg: DiagnosticArray) -> Any:
    """Return the node's DiagnosticStatus in ``msg`` (None if absent)."""
    for status in msg.status:
        if status.name == DIAGNOSTIC_NAME:
            return status
    return None


class SideNode:
    """
    An rclpy node of the test side, in its own Context in ``domain_id`` (this host only).

    ``timeout`` is the default of :meth:`wait_for` (s).
    """

    timeout = 10.0

    def __init__(self, domain_id: int, name: str) -> None:
        """Create the Context, the node ``name`` and a single-threaded executor."""
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='wlk_roslog_'))
        self.domain_id = domain_id
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin(self, seconds: float) -> None:
        """Process callbacks for ``seconds``."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.01, max(deadline - time.monotonic(), 0)))

    def wait_for(self, predicate: Callable[[], Any], timeout: float | None = None) -> Any:
        """
        Spin until ``predicate()`` is truthy; return its value (None on timeout).

        Between two looks at the predicate, every callback ready within
        :data:`BATCH_S` is taken: a predicate that scans the records is then
        not run once per message of a backlog (thousands queued while a test
        waited on a subprocess), which on a loaded machine took longer than
        the timeout.  Every message is still recorded.
        """
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while True:
            value = predicate()
            if value:
                return value
            if time.monotonic() > deadline:
                return None
            self.executor.spin_once(timeout_sec=0.01)
            self._take_ready(BATCH_S)

    def _take_ready(self, seconds: float) -> None:
        """Run the callbacks ready now, one after another, for at most ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                handler, _, _ = self.executor.wait_for_ready_callbacks(timeout_sec=0.0)
            except (TimeoutException, ShutdownException):
                return
            handler()
            if handler.exception() is not None:
                raise handler.exception()

    def close(self) -> None:
        """Destroy the node and shut the Context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class Probe(SideNode):
    """A test-side rclpy node: publishes inputs, records every output."""

    def __init__(self, domain_id: int, namespace: str = '') -> None:
        """Create a Context in ``domain_id`` and the publishers/subscriptions."""
        super().__init__(domain_id, 'test_probe')
        self.joint_states: list[JointState] = []
        self.loop_states: list[JointState] = []
        self.accelerations: list[JointTrajectory] = []
        self.diagnostics: list[DiagnosticArray] = []
        self.namespace = namespace
        self.subscribe(namespace)
        qos = QoSProfile(depth=1000)
        self.cylinder_pub = self.node.create_publisher(
            JointState, f'{namespace}/cylinder_command', qos)
        self.trajectory_pub = self.node.create_publisher(
            JointTrajectory, f'{namespace}/bucket_trajectory', qos)

    def subscribe(self, namespace: str) -> None:
        """Record joint_states, loop_state, joint_accelerations (in ``namespace``), diagnostics."""
        node = self.node
        node.create_subscription(JointState, f'{namespace}/joint_states',
                                 self.joint_states.append, 1000)
        node.create_subscription(JointState, f'{namespace}/loop_state',
                                 self.loop_states.append, 1000)
        node.create_subscription(JointTrajectory, f'{namespace}/joint_accelerations',
                                 self.accelerations.append, 1000)
        node.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append,
                                 100)

    def now_ns(self) -> int:
        """Return the probe node's clock in ns."""
        return self.node.get_clock().now().nanoseconds

    def wait_future(self, future: Any, timeout: float = 10.0) -> Any:
        """Spin until ``future`` is done; return its result."""
        self.wait_for(future.done, timeout)
        assert future.done(), 'service call timed out'
        return future.result()

    def wait_matched(self, timeout: float = 15.0) -> bool:
        """Wait until both input publishers are matched with the node's subscriptions."""
        return bool(self.wait_for(lambda: self.cylinder_pub.get_subscription_count() > 0
                                  and self.trajectory_pub.get_subscription_count() > 0,
                                  timeout))

    def latest_diagnostic(self, after: int = 0,
                          predicate: Callable[[Any, dict], bool] | None = None,
                          timeout: float = 5.0) -> tuple[Any, dict[str, str]] | None:
        """Wait for a node diagnostic stamped after ``after`` ns matching ``predicate``."""
        def find() -> tuple[Any, dict[str, str]] | None:
            for msg in reversed(self.diagnostics):
                status = diag_status(msg)
                if status is None:
                    continue
                stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                if stamp <= after:
                    return None
                values = {kv.key: kv.value for kv in status.values}
                if predicate is None or predicate(status, values):
                    return status, values
            return None
        return self.wait_for(find, timeout)


def parameter_client(probe: Probe, node_name: str = 'wheel_loader_kinematics') -> Any:
    """Return a parameter client of the node under test, its services available."""
    client = AsyncParameterClient(probe.node, node_name)
    assert client.wait_for_services(10.0)
    return client


def set_params(probe: Probe, client: Any, **values: Any) -> Any:
    """Set parameters one by one through the node's service; return the results."""
    response = probe.wait_future(client.set_parameters(
        [Parameter(name, value=value) for name, value in values.items()]))
    return response.results


@contextlib.contextmanager
def probe_in(domain_id: int, namespace: str = '') -> Iterator[Probe]:
    """Yield a Probe in ``domain_id``; close it afterwards."""
    probe = Probe(domain_id, namespace)
    try:
        yield probe
    finally:
        probe.close()


@contextlib.contextmanager
def running_node(probe: Probe, log_dir: Path, args: Sequence[str] = (),
                 name: str = 'kinematics_node', ready: Callable[[], Any] | None = None,
                 matched: Callable[[], Any] | None = None) -> Iterator[NodeProcess]:
    """
    Start kinematics_node with ``--ros-args *args`` in the probe's domain.

    Yields it once it publishes (``ready``, default: joint_states and loop_state arrived) and
    listens (``matched``, default: both input publishers matched); stops it
    with SIGINT afterwards, which must exit 0 without a traceback.
    """
    proc = NodeProcess(node_command(), probe.domain_id, log_dir, list(args), name=name)
    try:
        assert probe.wait_for(ready or (lambda: probe.joint_states and probe.loop_states),
                              20.0), \
            f'no output from {name}; stderr:\n{proc.stderr()}'
        assert (probe.wait_for(matched, 15.0) if matched else probe.wait_matched()), \
            f'{name} subscriptions not matched; stderr:\n{proc.stderr()}'
        yield proc
    finally:
        code = proc.stop(signal.SIGINT)
        assert code == 0, proc.stderr()
        assert 'Traceback' not in proc.stderr()


def cylinder_command(r3: float, r8: float, v3: float | None = None,
                     v8: float | None = None) -> JointState:
    """Return a cylinder_command: lengths (m) and, if given, velocities (m/s)."""
    msg = JointState(name=['lift_cylinder', 'bucket_cylinder'], position=[r3, r8])
    if v3 is not None:
        msg.velocity = [v3, v8]
    return msg


def echo_of(probe: Probe, r3: float, r8: float) -> JointState | None:
    """Wait for the loop_state that echoes the commanded lengths exactly."""
    def find() -> JointState | None:
        for js in reversed(probe.loop_states):
            if js.position[2] == r3 and js.position[3] == r8:
                return js
        return None
    return probe.wait_for(find, 5.0)
