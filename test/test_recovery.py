"""
bag_recorder after SIGKILL and SIGINT, over real DDS (this module's own domain).

Truth is what an independent raw subscriber in the test process received: the
exact bytes of every message of a 500 Hz stream (30 Hz at least on a loaded
machine) whose header stamp is its publication time. Recorders are killed at
seeded random moments; ``reindex`` must give back, byte for byte, every message
stamped more than one flush interval (and DDS's delivery) before the kill (from
the bag's first message on: what came before the recorder had discovered the
stream cannot be asked of it).
"""

import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import time

from mcap.reader import make_reader
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_helpers import domain_for, NodeProcess, ros_env, SideNode
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
from sensor_msgs.msg import JointState

DOMAIN_ID = domain_for('recovery')
STORE = get_typestore(Stores.ROS2_JAZZY)
TOPIC = '/crash_stream'
RATE_HZ = 500.0
ROUNDS = 5
RECORDERS_PER_ROUND = 4  # 20 trials, one sqlite3 recorder per round
DELIVERY = 0.1  # s: allowed for DDS delivery beyond the longest the bag itself logged


def bag_tool(*args: str) -> list[str]:
    """Return the command line of ``python -m wheel_loader_kinematics.bag ARGS``."""
    return [sys.executable, '-m', 'wheel_loader_kinematics.bag', *args]


class Stream(SideNode):
    """Publisher and independent raw subscriber of the test stream."""

    timeout = 30.0

    def __init__(self, topic: str = TOPIC) -> None:
        super().__init__(DOMAIN_ID, 'test_recovery_stream')
        self.topic = topic
        self.qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        self.received: list[bytes] = []
        self.use(topic)
        self.count = 0
        self.skipped = 0  # published before received was last cleared

    def use(self, topic: str) -> None:
        """Publish and subscribe on ``topic`` (a fresh one: killed recorders linger in DDS)."""
        self.topic = topic
        self.pub = self.node.create_publisher(JointState, topic, self.qos)
        self.node.create_subscription(JointState, topic, self.received.append, self.qos,
                                      raw=True)

    def publish(self) -> None:
        """Publish the next message, stamped now (system time), numbered in position."""
        msg = JointState(name=['lift_cylinder', 'bucket_cylinder'],
                         position=[float(self.count), 2.3])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)
        self.count += 1

    def run(self, seconds: float, events: list | None = None) -> None:
        """Stream at RATE_HZ for ``seconds``; call each (time offset, action) when due."""
        events = sorted(events or [], key=lambda e: e[0])
        start = time.monotonic()
        period = 1.0 / RATE_HZ
        k = 0
        while True:
            now = time.monotonic() - start
            if now >= seconds:
                break
            while events and events[0][0] <= now:
                events.pop(0)[1]()
            while k * period <= now:  # catch up after a stall: 500 Hz on average
                self.publish()
                k += 1
            self.executor.spin_once(timeout_sec=0.0005)
        for action in (e[1] for e in events):
            action()

    def drain(self, timeout: float = 10.0) -> None:
        """Spin until our own subscription has every message published."""
        deadline = time.monotonic() + timeout
        while len(self.received) < self.count - self.skipped and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def wait_subscribers(self, n: int) -> bool:
        """Wait until ``n`` subscriptions (the recorders and our own) are matched."""
        return bool(self.wait_for(lambda: self.pub.get_subscription_count() >= n))


@pytest.fixture
def stream():
    s = Stream()
    try:
        yield s
    finally:
        s.close()


def stamp_of(data: bytes) -> int:
    """Return the header stamp (ns) of a JointState from its CDR bytes."""
    msg = STORE.deserialize_cdr(data, 'sensor_msgs/msg/JointState')
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def bag_messages(bag: Path) -> list[bytes]:
    """Return the bytes of every message of the bag (rosbags), in log-time order."""
    with Reader(bag) as reader:
        return [bytes(data) for _, _, data in reader.messages()]


def longest_delivery(bag: Path) -> float:
    """Return the longest a message took from its stamp to the recorder (s), from the log times."""
    with Reader(bag) as reader:
        return max(((t - stamp_of(bytes(d))) * 1e-9 for _, t, d in reader.messages()),
                   default=0.0)


def reindex(bag: Path) -> subprocess.CompletedProcess:
    """Run ``wheel-loader-kinematics reindex BAG``."""
    return subprocess.run([sys.executable, '-m', 'wheel_loader_kinematics.cli', 'reindex',
                           str(bag)], capture_output=True, text=True, timeout=120,
                          env=ros_env(DOMAIN_ID))


def seeking_reader_count(bag: Path) -> int:
    """Return the number of messages mcap's seeking reader reads from the bag's file."""
    (path,) = bag.glob('*.mcap')
    with path.open('rb') as f:
        return sum(1 for _ in make_reader(f).iter_messages())


def test_sigkill_at_random_moments_loses_at_most_the_flush_interval(stream, tmp_path):
    required_total = 0
    for round_no in range(ROUNDS):
        rng = random.Random(9000 + round_no)
        topic = f'{TOPIC}_{round_no}'
        stream.use(topic)
        trials = []
        for k in range(RECORDERS_PER_ROUND):
            storage = 'sqlite3' if k == 0 else 'mcap'
            flush = rng.choice((0.2, 0.3, 0.5, 1.0))
            kill_at = rng.uniform(0.3, 2.5)
            out = tmp_path / f'r{round_no}_{k}'
            proc = NodeProcess(bag_tool('record', '-o', str(out), topic, '--storage', storage,
                                        '--flush-interval', str(flush)),
                               DOMAIN_ID, tmp_path / 'logs', name=f'rec{round_no}_{k}')
            trials.append({'out': out, 'flush': flush, 'kill_at': kill_at, 'proc': proc,
                           'storage': storage})
        try:
            for t in trials:
                assert stream.wait_for(lambda t=t: 'recording' in t['proc'].stderr()), \
                    t['proc'].stderr()
            assert stream.wait_subscribers(RECORDERS_PER_ROUND + 1), 'recorders not matched'
            stream.spin(0.3)
            stream.received.clear()
            stream.skipped = stream.count

            def killer(trial):
                def kill():
                    trial['kill_ns'] = time.time_ns()
                    os.kill(trial['proc'].pid, signal.SIGKILL)
                return kill

            stream.run(3.0, [(t['kill_at'], killer(t)) for t in trials])
            stream.drain()
        finally:
            for t in trials:
                t['proc'].stop(signal.SIGKILL)
        received = [(stamp_of(b), b) for b in stream.received]
        # A stream dense against the flush intervals (>= 0.2 s): 30 messages a second at
        # least, for a loaded machine publishes far fewer than the 500 Hz asked for.
        assert stream.count - stream.skipped >= 30 * 3.0
        assert len(received) == stream.count - stream.skipped, 'our own subscriber lost some'
        for t in trials:
            assert t['proc'].process.returncode == -signal.SIGKILL
            result = reindex(t['out'])
            assert result.returncode == 0, (t, result.stderr)
            assert 'recovered' in result.stdout
            repaired = t['out'].with_name(t['out'].name + '.reindexed')  # beside the input
            assert f'wrote {repaired}:' in result.stdout
            recovered = bag_messages(repaired)
            if t['storage'] == 'mcap':
                assert seeking_reader_count(repaired) == len(recovered)
            published = {b for _, b in received}
            assert set(recovered) <= published, 'the bag holds bytes nobody published'
            if t['kill_at'] > t['flush'] + 0.2:
                # matched before the stream began: the first flush came before the kill
                assert recovered, f'nothing recovered: {t}'
            if not recovered:
                first = t['kill_ns'] - int(t['flush'] * 1e9)  # nothing may be required
            else:
                first = stamp_of(recovered[0])
                assert first <= received[0][0] + 200_000_000, 'the bag starts late'
            # The recorder's promise is about what it was handed one flush interval before
            # the kill; DDS hands it a message a little after its stamp, so the last
            # DELIVERY of those stamps may still be in flight, and on a loaded machine as
            # much more as the bag's own log times (DDS's receipt) show it took.
            delivery = DELIVERY + longest_delivery(repaired)
            limit = t['kill_ns'] - int((t['flush'] + delivery) * 1e9)
            required = [b for s, b in received if first <= s < limit]
            missing = set(required) - set(recovered)
            assert not missing, (f'{len(missing)} of {len(required)} messages stamped more '
                                 f'than {t["flush"]} + {delivery:.3f} s before the kill are '
                                 f'lost: {t}')
            required_total += len(required)
    # the trials ask for something: dozens of messages per trial at 30 Hz, hundreds at 500
    assert required_total > 500


def test_sigint_takes_nothing_after_the_signal(stream, tmp_path):
    out = tmp_path / 'bag'
    stream.use(f'{TOPIC}_sigint')
    proc = NodeProcess(bag_tool('record', '-o', str(out), stream.topic), DOMAIN_ID,
                       tmp_path / 'logs', name='recorder')
    sent = {}
    try:
        assert stream.wait_subscribers(2), proc.stderr()
        stream.spin(0.3)
        stream.received.clear()
        stream.skipped = stream.count

        def interrupt():
            sent['ns'] = time.time_ns()
            proc.process.send_signal(signal.SIGINT)

        stream.run(2.5, [(1.0, interrupt)])
        stream.drain()
        assert proc.process.wait(timeout=10) == 0, proc.stderr()
    finally:
        proc.stop(signal.SIGKILL)
    assert 'Traceback' not in proc.stderr()
    assert (out / 'metadata.yaml').is_file()
    recorded = bag_messages(out)
    stamps = [stamp_of(b) for b in recorded]
    # Handled within a spin (50 ms; the margin is for a loaded machine), then nothing
    # received later is taken (before: the drain went on taking for up to 1 s).
    assert max(stamps) <= sent['ns'] + 250_000_000, \
        f'a message stamped {(max(stamps) - sent["ns"]) * 1e-9:.3f} s after the signal'
    # ... and the drain took everything delivered before it.
    wanted = [b for b in stream.received if stamps[0] <= stamp_of(b) <= sent['ns'] - 50_000_000]
    assert len(wanted) > 300
    assert not set(wanted) - set(recorded)
    with Reader(out) as reader:
        assert reader.message_count == len(recorded)
