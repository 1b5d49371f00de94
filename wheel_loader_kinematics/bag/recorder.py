"""
`bag_recorder`: record topics into a rosbag2 bag (MCAP by default) with rosbags.

Subscriptions are raw (the exact CDR bytes on the wire go into the bag, no
re-serialization), reliable, with a deep queue; every message is written as it
arrives with its DDS receive time as log time. Message definitions come from
the rosbags ROS 2 Jazzy typestore, so Foxglove and ``ros2 bag`` can decode the
bag. Ctrl-C, SIGTERM, ``--duration`` and ``--max-messages`` all end the same
way: the last messages already received are taken, the writer is closed
(``metadata.yaml`` written) and a one-line summary is printed.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
import shutil
import signal
import sys
import time
from typing import Any

from wheel_loader_kinematics.bag.common import (
    BagError,
    DEFAULT_TOPICS,
    ensure_local_ros_env,
    known_type,
    message_class,
    resolve_topic,
)

__all__ = ['Recorder', 'recorder_main']

#: Subscription queue depth: a few seconds of every topic at the node's rates.
QUEUE_DEPTH = 10000


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='bag_recorder',
        description='Record topics into a rosbag2 bag (exact bytes, receive time as log time).')
    parser.add_argument('topics', nargs='*', metavar='TOPIC',
                        help='topics to record, relative to --namespace '
                             f'(default: {" ".join(DEFAULT_TOPICS)})')
    parser.add_argument('-o', '--output', type=Path, default=None,
                        help='bag directory to create (default: wheel_loader_<date-time>)')
    parser.add_argument('--namespace', default='', help='namespace of relative topic names')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap',
                        help='storage plugin (default: mcap)')
    parser.add_argument('--duration', type=float, default=None, metavar='SEC',
                        help='stop after this many seconds')
    parser.add_argument('--max-messages', type=int, default=None, metavar='N',
                        help='stop after this many messages in total')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace an existing bag at the output path')
    parser.add_argument('--quiet', action='store_true', help='print only the summary')
    return parser


def _qos() -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=QUEUE_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _prepare_output(path: Path, overwrite: bool) -> None:
    """Refuse an existing path, or remove it when it is a bag and --overwrite is given."""
    if not path.exists() and not path.is_symlink():
        return
    if not overwrite:
        raise BagError(f'{path} exists (use --overwrite to replace it)')
    if path.is_dir():
        entries = list(path.iterdir())
        is_bag = all(e.name == 'metadata.yaml' or e.suffix in ('.mcap', '.db3', '.zstd')
                     for e in entries)
        if not is_bag:
            raise BagError(f'{path} is a directory that is not a bag; not replacing it')
        shutil.rmtree(path)
    else:
        path.unlink()


class Recorder:
    """Raw subscriptions on a node that write every message into an open rosbags Writer."""

    def __init__(self, node: Any, writer: Any, topics: Sequence[str], namespace: str = '',
                 quiet: bool = False) -> None:
        """Subscribe to the topics whose types are known now; look the others up later."""
        from rosbags.typesys import get_typestore, Stores

        self.node = node
        self.writer = writer
        self.quiet = quiet
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.pending = [resolve_topic(t, namespace) for t in topics]
        self.pending = list(dict.fromkeys(self.pending))
        self.order = list(self.pending)
        self.counts: dict[str, int] = {}
        self.subscriptions: list[Any] = []
        self.total = 0
        self.last_receive = time.monotonic()
        for topic in list(self.pending):
            msgtype = known_type(topic)
            if msgtype is not None:
                self._subscribe(topic, msgtype)
        if self.pending:
            self.discovery = node.create_timer(0.2, self._discover)

    def _subscribe(self, topic: str, msgtype: str) -> None:
        self.pending.remove(topic)
        try:
            cls = message_class(msgtype)
            # No offered QoS in the metadata: players then use their defaults
            # (reliable, volatile, as recorded here); reading a bag parses every
            # profile with a YAML parser, which would cost more than the replay.
            conn = self.writer.add_connection(topic, msgtype, typestore=self.typestore)
        except Exception as exc:  # noqa: BLE001 - unknown type in the typestore, bad name
            print(f'bag_recorder: not recording {topic}: {exc}', file=sys.stderr)
            return
        self.counts[topic] = 0
        clock = self.node.get_clock()

        def on_message(data: bytes, info: dict[str, Any]) -> None:
            stamp = int(info.get('received_timestamp') or 0) or clock.now().nanoseconds
            self.writer.write(conn, stamp, data)
            self.counts[topic] += 1
            self.total += 1
            self.last_receive = time.monotonic()

        self.subscriptions.append(
            self.node.create_subscription(cls, topic, on_message, _qos(), raw=True))
        if not self.quiet:
            print(f'bag_recorder: recording {topic} [{msgtype}]', file=sys.stderr)

    def _discover(self) -> None:
        """Subscribe to topics of unknown type once a publisher shows their type."""
        types = dict(self.node.get_topic_names_and_types())
        for topic in list(self.pending):
            if types.get(topic):
                self._subscribe(topic, types[topic][0])
        if not self.pending:
            self.discovery.cancel()

    def summary(self) -> str:
        """One line: messages per topic and the total."""
        parts = [f'{t} {self.counts[t]}' for t in self.order if t in self.counts]
        parts += [f'{t} (type never seen) 0' for t in self.order if t in self.pending]
        return ', '.join(parts) + f'; total {self.total}'


def recorder_main(argv: Sequence[str] | None = None) -> int:
    """Run `bag_recorder`; return the exit code (0 recorded, 2 bad arguments or output)."""
    args = _parser().parse_args(argv)
    if args.duration is not None and args.duration <= 0:
        print('bag_recorder: --duration must be positive', file=sys.stderr)
        return 2
    if args.max_messages is not None and args.max_messages <= 0:
        print('bag_recorder: --max-messages must be positive', file=sys.stderr)
        return 2
    output = args.output or Path(datetime.now().strftime('wheel_loader_%Y_%m_%d-%H_%M_%S'))
    try:
        _prepare_output(output, args.overwrite)
    except BagError as exc:
        print(f'bag_recorder: {exc}', file=sys.stderr)
        return 2

    ensure_local_ros_env()
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from rosbags.rosbag2 import StoragePlugin, Writer

    stop = {'signal': None}

    def on_signal(signum: int, _frame: Any) -> None:
        stop['signal'] = signum

    # Own handlers: a signal only sets a flag, so the loop below can still take the
    # messages DDS already received before the writer is closed.
    rclpy.init(args=None, signal_handler_options=SignalHandlerOptions.NO)
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    plugin = StoragePlugin.MCAP if args.storage == 'mcap' else StoragePlugin.SQLITE3
    writer = Writer(output, version=9, storage_plugin=plugin)
    node = None
    recorder = None
    try:
        writer.open()
        node = rclpy.create_node('bag_recorder', namespace=args.namespace or None)
        recorder = Recorder(node, writer, args.topics or DEFAULT_TOPICS, args.namespace,
                            args.quiet)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        start = time.monotonic()

        def finished() -> bool:
            if stop['signal'] is not None:
                return True
            if args.duration is not None and time.monotonic() - start >= args.duration:
                return True
            return args.max_messages is not None and recorder.total >= args.max_messages

        try:
            while not finished():
                executor.spin_once(timeout_sec=0.05)
            if args.max_messages is None:
                # Take what DDS has already delivered: stop after 0.1 s of silence (<= 1 s).
                stopped = time.monotonic()
                while (time.monotonic() < stopped + 1.0
                       and time.monotonic() < max(stopped, recorder.last_receive) + 0.1):
                    executor.spin_once(timeout_sec=0.02)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
    except Exception as exc:  # noqa: BLE001 - report, still finalise the bag
        print(f'bag_recorder: error: {exc}', file=sys.stderr)
        return_code = 1
    else:
        return_code = 0
    finally:
        if writer.storage is not None:
            writer.close()
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    summary = recorder.summary() if recorder is not None else 'nothing recorded'
    print(f'bag_recorder: {output} ({args.storage}): {summary}', flush=True)
    return return_code
