"""
bag_recorder and bag_player over real DDS (subprocesses, this module's own domain).

Truth is what the test side published or what the bag holds: message counts,
the exact bytes (rosbags' strict CDR reader accepts only unpadded bytes) and
the values in publication order.
"""

from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

import pytest
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_helpers import domain_for, NodeProcess, ros_env, SideNode
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
from sensor_msgs.msg import JointState
from wheel_loader_kinematics.bag.common import read_bag, resolve_topic
from wheel_loader_kinematics.bag.player import select_topics

DOMAIN_ID = domain_for('bag')
DATA = Path(__file__).resolve().parent / 'data'
FORWARD_BAG = DATA / 'dead_point_forward.mcap'
STORE = get_typestore(Stores.ROS2_JAZZY)


def bag_tool(*args: str) -> list[str]:
    """Return the command line of ``python -m wheel_loader_kinematics.bag ARGS``."""
    return [sys.executable, '-m', 'wheel_loader_kinematics.bag', *args]


def run_tool(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    """Run a bag tool to the end in this module's domain."""
    return subprocess.run(bag_tool(*args), env=ros_env(DOMAIN_ID), capture_output=True,
                          text=True, timeout=timeout)


class Side(SideNode):
    """The test side: an rclpy node in its own Context in this module's domain."""

    timeout = 20.0

    def __init__(self) -> None:
        super().__init__(DOMAIN_ID, 'test_bag_side')


@pytest.fixture
def side():
    s = Side()
    try:
        yield s
    finally:
        s.close()


def command(i: int) -> JointState:
    """Return the i-th test message (values identify it)."""
    return JointState(name=['lift_cylinder', 'bucket_cylinder'],
                      position=[2.2 + 1e-4 * i, 2.4 - 1e-4 * i], velocity=[float(i), -1.0])


def publish_and_interrupt(side: Side, tmp_path: Path, n: int, sig: int,
                          extra: tuple[str, ...] = ()) -> tuple[NodeProcess, Path]:
    """Start a recorder, publish n messages, wait for the acks, then send ``sig``."""
    out = tmp_path / 'bag'
    recorder = NodeProcess(bag_tool('record', '-o', str(out), 'cylinder_command', *extra),
                           DOMAIN_ID, tmp_path / 'logs', name='recorder')
    try:
        qos = QoSProfile(depth=n, reliability=ReliabilityPolicy.RELIABLE)
        pub = side.node.create_publisher(JointState, '/cylinder_command', qos)
        assert side.wait_for(lambda: pub.get_subscription_count() > 0), recorder.stderr()
        for i in range(n):
            pub.publish(command(i))
        assert pub.wait_for_all_acked(Duration(seconds=10))
        assert recorder.alive(), 'the recorder stopped by itself'
        code = recorder.stop(sig, timeout=20.0)
    finally:
        recorder.stop(signal.SIGKILL)
    assert code == 0, recorder.stderr()
    assert 'Traceback' not in recorder.stderr()
    return recorder, out


def assert_complete(out: Path, n: int) -> None:
    """Check that the bag is finalised and holds the n messages, exact bytes, in order."""
    assert (out / 'metadata.yaml').is_file()
    with Reader(out) as reader:
        assert reader.message_count == n
        (conn,) = [c for c in reader.connections if c.topic == '/cylinder_command']
        assert conn.msgtype == 'sensor_msgs/msg/JointState'
        assert 'float64[] position' in conn.msgdef.data
        assert conn.digest.startswith('RIHS01_')
        stamps = []
        for i, (_, stamp, data) in enumerate(reader.messages([conn])):
            msg = STORE.deserialize_cdr(data, conn.msgtype)  # strict: exact bytes only
            assert list(msg.position) == list(command(i).position)
            assert list(msg.velocity) == [float(i), -1.0]
            stamps.append(stamp)
    assert stamps == sorted(stamps)


def test_sigint_mid_run_keeps_every_message(side, tmp_path):
    n = 500
    recorder, out = publish_and_interrupt(side, tmp_path, n, signal.SIGINT)
    assert_complete(out, n)
    assert f'/cylinder_command {n}' in recorder.stdout()


def test_sigterm_sqlite3_keeps_every_message(side, tmp_path):
    n = 200
    recorder, out = publish_and_interrupt(side, tmp_path, n, signal.SIGTERM,
                                          ('--storage', 'sqlite3'))
    assert list(out.glob('*.db3'))
    assert_complete(out, n)


def test_max_messages_ends_the_recording(side, tmp_path):
    out = tmp_path / 'bag'
    recorder = NodeProcess(bag_tool('record', '-o', str(out), '--max-messages', '30',
                                    'cylinder_command'),
                           DOMAIN_ID, tmp_path / 'logs', name='recorder')
    try:
        pub = side.node.create_publisher(JointState, '/cylinder_command', QoSProfile(depth=100))
        assert side.wait_for(lambda: pub.get_subscription_count() > 0), recorder.stderr()
        for i in range(60):
            pub.publish(command(i))
        pub.wait_for_all_acked(Duration(seconds=10))
        recorder.process.wait(timeout=20)
    finally:
        code = recorder.stop(signal.SIGKILL)
    assert code == 0, recorder.stderr()
    assert_complete(out, 30)


def test_a_topic_of_unknown_type_is_recorded_once_its_type_shows(side, tmp_path):
    from std_msgs.msg import String

    out = tmp_path / 'bag'
    recorder = NodeProcess(bag_tool('record', '-o', str(out), 'chatter'), DOMAIN_ID,
                           tmp_path / 'logs', name='recorder')
    try:
        pub = side.node.create_publisher(String, '/chatter', QoSProfile(depth=100))
        assert side.wait_for(lambda: pub.get_subscription_count() > 0), recorder.stderr()
        for i in range(20):
            pub.publish(String(data=f'hello {i}'))
        assert pub.wait_for_all_acked(Duration(seconds=10))
        code = recorder.stop(signal.SIGINT, timeout=20.0)
    finally:
        recorder.stop(signal.SIGKILL)
    assert code == 0, recorder.stderr()
    contents = read_bag(out)
    assert contents.types == {'/chatter': 'std_msgs/msg/String'}
    assert [STORE.deserialize_cdr(m.data, m.msgtype).data for m in contents.messages] == \
        [f'hello {i}' for i in range(20)]


def test_duration_ends_an_empty_recording(tmp_path):
    out = tmp_path / 'bag'
    result = run_tool('record', '-o', str(out), '--duration', '0.5', '--namespace', 'quiet_ns')
    assert result.returncode == 0, result.stderr
    types = read_bag(out).types
    assert types['/quiet_ns/cylinder_command'] == 'sensor_msgs/msg/JointState'
    assert types['/diagnostics'] == 'diagnostic_msgs/msg/DiagnosticArray'
    assert '/quiet_ns/joint_states 0' in result.stdout


def refused(result: subprocess.CompletedProcess) -> bool:
    """Tell whether the recorder refused with exit 2 and one line, no traceback."""
    return (result.returncode == 2 and 'Traceback' not in result.stderr
            and len(result.stderr.strip().splitlines()) == 1)


def test_refuses_an_existing_output(tmp_path):
    taken = tmp_path / 'taken'
    taken.mkdir()
    (taken / 'notes.txt').write_text('not a bag')
    result = run_tool('record', '-o', str(taken), '--duration', '0.2')
    assert refused(result) and 'exists' in result.stderr
    bag = tmp_path / 'bag'
    assert run_tool('record', '-o', str(bag), '--duration', '0.2').returncode == 0
    assert refused(run_tool('record', '-o', str(bag), '--duration', '0.2'))


def test_overwrite_replaces_only_a_bag(tmp_path):
    bag = tmp_path / 'bag'
    assert run_tool('record', '-o', str(bag), '--duration', '0.2').returncode == 0
    files = sorted(p.name for p in bag.iterdir())
    assert files == ['bag.mcap', 'metadata.yaml']
    snapshot = {p.name: p.read_bytes() for p in bag.iterdir()}

    regular = tmp_path / 'f.txt'
    regular.write_text('keep me')
    link = tmp_path / 'link'
    link.symlink_to(bag, target_is_directory=True)
    other = tmp_path / 'other'
    other.mkdir()
    (other / 'notes.txt').write_text('keep me')
    extra = tmp_path / 'extra'
    shutil.copytree(bag, extra)
    (extra / 'notes.txt').write_text('keep me')
    unfinished = tmp_path / 'unfinished'
    unfinished.mkdir()
    (unfinished / 'unfinished.mcap').write_bytes(b'\x89MCAP0\r\n')
    for target, why in ((regular, 'not a directory'), (link, 'symbolic link'),
                        (other, 'not a rosbag2 bag'), (extra, 'does not name'),
                        (unfinished, 'no metadata.yaml')):
        result = run_tool('record', '-o', str(target), '--duration', '0.2', '--overwrite')
        assert refused(result), (target, result.stderr)
        assert why in result.stderr, result.stderr
    assert regular.read_text() == 'keep me'
    assert link.is_symlink() and {p.name: p.read_bytes() for p in bag.iterdir()} == snapshot
    assert (other / 'notes.txt').read_text() == 'keep me'
    assert (extra / 'notes.txt').is_file() and (extra / 'bag.mcap').is_file()
    assert (unfinished / 'unfinished.mcap').is_file()

    result = run_tool('record', '-o', str(bag), '--duration', '0.2', '--overwrite')
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in bag.iterdir()) == files
    assert read_bag(bag).types  # a new, complete bag
    assert run_tool('record', '-o', str(tmp_path / 'b2'), '--flush-interval', '0',
                    '--duration', '0.2').returncode == 2


def test_player_publishes_the_exact_bytes_in_order(side, tmp_path):
    """Play the cylinder commands of the committed bag (4x) and compare what arrives."""
    recorded = [m.data for m in read_bag(FORWARD_BAG, ['/cylinder_command']).messages]
    received: list[bytes] = []
    side.node.create_subscription(JointState, '/cylinder_command', received.append,
                                  QoSProfile(depth=1000), raw=True)
    player = NodeProcess(bag_tool('play', str(FORWARD_BAG), '--topics', 'cylinder_command',
                                  '--rate', '4', '--wait-for-subscribers', '1'),
                         DOMAIN_ID, tmp_path / 'logs', name='player')
    try:
        assert side.wait_for(lambda: player.process.poll() is not None, 60.0)
        assert side.wait_for(lambda: len(received) >= len(recorded), 5.0)
    finally:
        code = player.stop(signal.SIGKILL)
    assert code == 0, player.stderr()
    assert received == recorded


def test_player_start_offset_skips_the_beginning(side, tmp_path):
    messages = read_bag(FORWARD_BAG, ['/cylinder_command']).messages
    first = read_bag(FORWARD_BAG).messages[0].log_time  # offsets count from the bag start
    offset = round((messages[40].log_time - first) * 1e-9, 3)
    expected = [m.data for m in messages if m.log_time >= first + round(offset * 1e9)]
    assert 0 < len(expected) < len(messages) - 30
    received: list[bytes] = []
    side.node.create_subscription(JointState, '/cylinder_command', received.append,
                                  QoSProfile(depth=1000), raw=True)
    player = NodeProcess(bag_tool('play', str(FORWARD_BAG), '--topics', '/cylinder_command',
                                  '--fast', '--start-offset', str(offset),
                                  '--wait-for-subscribers', '1'),
                         DOMAIN_ID, tmp_path / 'logs', name='player')
    try:
        assert side.wait_for(lambda: player.process.poll() is not None, 60.0)
        assert side.wait_for(lambda: len(received) >= len(expected), 5.0)
    finally:
        player.stop(signal.SIGKILL)
    assert received == expected


def test_player_gives_up_without_subscribers():
    result = run_tool('play', str(FORWARD_BAG), '--topics', 'joint_accelerations',
                      '--wait-for-subscribers', '1', '--wait-timeout', '0.5')
    assert result.returncode == 1
    assert 'timed out' in result.stderr and 'Traceback' not in result.stderr


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_player_stops_cleanly_on_a_signal(tmp_path, sig):
    player = NodeProcess(bag_tool('play', str(FORWARD_BAG)), DOMAIN_ID, tmp_path / 'logs',
                         name='player')
    try:
        deadline = time.monotonic() + 30.0
        while 'playing' not in player.stderr() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert player.alive(), player.stderr()  # the bag lasts several seconds at rate 1
        code = player.stop(sig, timeout=10.0)
    finally:
        player.stop(signal.SIGKILL)
    assert code == 130
    assert 'Traceback' not in player.stderr()
    assert 'published' in player.stderr()


@pytest.mark.parametrize('args', [
    ('missing.mcap',),
    ('garbage.mcap',),
    (str(FORWARD_BAG), '--topics', 'no_such_topic'),
    (str(FORWARD_BAG), '--rate', '-1'),
])
def test_player_rejects_bad_input(tmp_path, args):
    (tmp_path / 'garbage.mcap').write_bytes(b'\x89MCAP0\r\n' + bytes(range(256)) * 4)
    args = tuple(str(tmp_path / a) if a.endswith('.mcap') and '/' not in a else a
                 for a in args)
    result = run_tool('play', *args)
    assert result.returncode == 2
    assert result.stderr.strip() and 'Traceback' not in result.stderr


def test_topic_names():
    assert resolve_topic('joint_states') == '/joint_states'
    assert resolve_topic('joint_states', '/loader/') == '/loader/joint_states'
    assert resolve_topic('/diagnostics', 'loader') == '/diagnostics'
    topics = ['/a/joint_states', '/joint_states', '/diagnostics']
    assert select_topics(topics, ['joint_states']) == ['/a/joint_states', '/joint_states']
    assert select_topics(topics, ['/joint_states']) == ['/joint_states']
    assert select_topics(topics, None) == topics
