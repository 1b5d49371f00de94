"""
The ``commander`` console script: play a motion into ``kinematics_node``.

Examples::

    commander --case li2015 --time-scale 6      # the paper's case study
    commander --csv lengths.csv --as cylinder --rate 50
    commander --csv angles.csv --as trajectory

``--case li2015`` sends the case study of Li, Liu & Frimpong (2015) as one
``bucket_trajectory`` (lift arm th2, bucket th14 with velocities and
accelerations every ``--step`` s).  ``--csv FILE --as cylinder`` streams
the columns ``t, r3, r8[, r3_dot, r8_dot]`` (m, m/s) as
``cylinder_command`` at ``--rate`` Hz, linearly interpolated;
``--as trajectory`` sends ``t, theta2, theta14[, omega2, omega14, alpha2,
alpha14]`` (rad, rad/s, rad/s^2) as one ``bucket_trajectory``.
``--time-scale`` must match the node's ``time_scale`` parameter: streamed
commands are played that many times faster, and the commander waits for a
trajectory to finish in scaled time.  Waits up to ``--timeout`` s until
``--wait-for-subscribers`` subscriptions (default 1, the node; 2 for the
node and a ``bag_recorder``) are matched before sending, sends reliably and
waits until every subscriber has acknowledged the data; exits 0 when done,
1 on bad input, too few subscribers or unacknowledged data.
"""

from __future__ import annotations

import argparse
import sys
import time

from builtin_interfaces.msg import Duration
import numpy as np
import rclpy
from rclpy.duration import Duration as RclpyDuration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from wheel_loader_kinematics.compound import initial_state
from wheel_loader_kinematics.csvio import (
    CsvError,
    FORWARD_REQUIRED,
    INVERSE_REQUIRED,
    read_inputs,
)
from wheel_loader_kinematics.descriptions import load_mechanism
from wheel_loader_kinematics.mechanism import MechanismError
from wheel_loader_kinematics.messages import CYLINDER_JOINTS, TRAJECTORY_JOINTS
from wheel_loader_kinematics.motion import LI2015_CASE, li2015_case
from wheel_loader_kinematics.subcommand import ArgumentParser


def duration(seconds: float) -> Duration:
    """Return a builtin_interfaces/Duration of ``seconds`` (>= 0)."""
    ns = round(seconds * 1e9)
    return Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def trajectory_message(t: np.ndarray, q1: np.ndarray, q2: np.ndarray,
                       v1: np.ndarray | None = None, v2: np.ndarray | None = None,
                       a1: np.ndarray | None = None,
                       a2: np.ndarray | None = None) -> JointTrajectory:
    """Build a bucket_trajectory: th2 (lift_arm), th14 (bucket) at times ``t`` (s)."""
    msg = JointTrajectory(joint_names=list(TRAJECTORY_JOINTS))
    for k, tk in enumerate(t):
        point = JointTrajectoryPoint(positions=[float(q1[k]), float(q2[k])],
                                     time_from_start=duration(float(tk)))
        if v1 is not None and v2 is not None:
            point.velocities = [float(v1[k]), float(v2[k])]
            if a1 is not None and a2 is not None:
                point.accelerations = [float(a1[k]), float(a2[k])]
        msg.points.append(point)
    return msg


#: After a jump of the printed accelerations a second point follows this much later (s).
JUMP_S = 1e-3


def case_trajectory(mechanism: str = 'li2015', step: float = 0.1) -> JointTrajectory:
    """
    Return the paper's case study (Fig. 8) as one bucket_trajectory, a point per ``step`` s.

    Each point carries the positions, velocities and accelerations of the
    printed profile (:func:`~wheel_loader_kinematics.motion.li2015_case`).
    Where a printed acceleration jumps (9 s: the lift ramp ends at
    -0.078 rad/s^2, the bucket ramp starts at 0.13 rad/s^2) one point holds
    the values just before the jump and a second one :data:`JUMP_S` later
    those after it, so the quintic segments reproduce the profile everywhere
    but in that millisecond; the last point holds the end values of the
    ramps (the bucket's -0.13 rad/s^2 at 18 s).
    """
    start = initial_state(load_mechanism(mechanism))
    profile = LI2015_CASE
    n = round(profile.duration / step)
    t = np.linspace(0.0, n * step, n + 1)
    ramps = ((0.0, profile.lift_duration, profile.lift_start, profile.lift_end),
             (profile.bucket_start_time, profile.bucket_end_time, profile.bucket_start,
              profile.bucket_end))
    jumps = sorted({e for ramp in ramps for e in ramp[:2] if 0.0 < e < t[-1]})
    extra = [v for j in jumps for v in (j, j + JUMP_S)]
    t = np.unique(np.concatenate([t, extra]))
    t = t[np.concatenate([[True], np.diff(t) > 1e-9])]
    m = li2015_case(t, start.theta2, start.theta14)

    def before(t0: float, t1: float, a0: float, a1: float) -> np.ndarray:
        """Acceleration of a ramp at each point, the value just before the time (after at 0)."""
        inside = (t > t0) & (t <= t1) | (t == t0) & (t == 0.0)
        return np.where(inside, a0 + (a1 - a0) * (t - t0) / (t1 - t0), 0.0)

    return trajectory_message(t, m.q1, m.q2, m.q1_dot, m.q2_dot, before(*ramps[0]),
                              before(*ramps[1]))


def _parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog='commander', description=__doc__.split('\n')[1])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('--case', choices=['li2015'], help="play the paper's case study")
    source.add_argument('--csv', metavar='FILE', help='play a CSV file')
    parser.add_argument('--as', dest='kind', choices=['cylinder', 'trajectory'],
                        default='cylinder', help='how to send --csv (default cylinder)')
    parser.add_argument('--rate', type=float, default=50.0,
                        help='cylinder_command rate, Hz (default 50)')
    parser.add_argument('--step', type=float, default=0.1,
                        help='--case waypoint spacing, s (default 0.1)')
    parser.add_argument('--mechanism', default='li2015',
                        help='mechanism for --case (name or YAML path)')
    parser.add_argument('--time-scale', type=float, default=1.0,
                        help="the node's time_scale (default 1)")
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='seconds to wait for the subscribers and for their '
                             'acknowledgements (default 10)')
    parser.add_argument('--wait-for-subscribers', type=int, default=1, metavar='N',
                        help='send once N subscriptions are matched (default 1; 2 with '
                             'a bag_recorder)')
    parser.add_argument('--no-wait', action='store_true',
                        help='exit once a trajectory is delivered, without waiting for its end')
    return parser


#: Reliable, the last 10 messages kept for retransmission, volatile (the ROS default).
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class DeliveryError(RuntimeError):
    """Too few subscribers matched, or the data was not acknowledged in time."""


def _wait_for_subscribers(node: Node, publisher: Publisher, count: int,
                          timeout: float) -> None:
    """Spin until ``count`` subscriptions are matched; raise DeliveryError on timeout."""
    deadline = time.monotonic() + timeout
    while publisher.get_subscription_count() < count:
        if time.monotonic() > deadline:
            raise DeliveryError(
                f'{publisher.get_subscription_count()} of {count} subscriber(s) matched on '
                f'{publisher.topic_name} after {timeout:g} s (is kinematics_node running?)')
        rclpy.spin_once(node, timeout_sec=0.05)


def _wait_for_acks(publisher: Publisher, timeout: float) -> None:
    """Block until every matched subscriber has acknowledged the data (raise if not)."""
    if not publisher.wait_for_all_acked(RclpyDuration(seconds=timeout)):
        raise DeliveryError(f'{publisher.topic_name}: not acknowledged by every '
                            f'subscriber within {timeout:g} s')


def _sleep(node: Node, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=min(0.05, max(deadline - time.monotonic(), 0.0)))


def _stream_cylinders(node: Node, columns: dict[str, np.ndarray], rate: float,
                      time_scale: float, subscribers: int, timeout: float) -> int:
    publisher = node.create_publisher(JointState, 'cylinder_command', QOS)
    _wait_for_subscribers(node, publisher, subscribers, timeout)
    t = columns['t']
    rates = 'r3_dot' in columns and 'r8_dot' in columns
    start = time.monotonic()
    sent = 0
    while True:
        now = t[0] + (time.monotonic() - start) * time_scale
        tk = min(now, t[-1])
        msg = JointState(name=list(CYLINDER_JOINTS),
                         position=[float(np.interp(tk, t, columns['r3'])),
                                   float(np.interp(tk, t, columns['r8']))])
        msg.header.stamp = node.get_clock().now().to_msg()
        if rates:
            msg.velocity = [float(np.interp(tk, t, columns['r3_dot'])),
                            float(np.interp(tk, t, columns['r8_dot']))]
        publisher.publish(msg)
        sent += 1
        if now >= t[-1]:
            _wait_for_acks(publisher, timeout)
            return sent
        _sleep(node, 1.0 / rate)


def _send_trajectory(node: Node, msg: JointTrajectory, time_scale: float, wait: bool,
                     subscribers: int, timeout: float) -> int:
    publisher = node.create_publisher(JointTrajectory, 'bucket_trajectory', QOS)
    _wait_for_subscribers(node, publisher, subscribers, timeout)
    publisher.publish(msg)
    _wait_for_acks(publisher, timeout)
    if wait:
        end = msg.points[-1].time_from_start
        _sleep(node, (end.sec + end.nanosec * 1e-9) / time_scale + 0.2)
    return 1


def main(args: list[str] | None = None) -> int:
    """Parse the command line, send the motion, return the exit code."""
    argv = remove_ros_args(sys.argv if args is None else ['commander', *args])[1:]
    options = _parser().parse_args(argv)
    if not (options.rate > 0 and options.step > 0 and options.time_scale > 0
            and options.timeout >= 0 and options.wait_for_subscribers >= 1):
        print('commander: --rate, --step and --time-scale must be > 0, --timeout >= 0, '
              '--wait-for-subscribers >= 1', file=sys.stderr)
        return 1
    try:
        if options.case:
            trajectory = case_trajectory(options.mechanism, options.step)
            columns = None
        elif options.kind == 'trajectory':
            c = read_inputs(options.csv, INVERSE_REQUIRED,
                            ('omega2', 'omega14', 'alpha2', 'alpha14'))
            if c['t'][0] < 0.0:
                raise CsvError(f'{options.csv}: t must start at or after 0 s')
            trajectory = trajectory_message(c['t'], c['theta2'], c['theta14'],
                                            c.get('omega2'), c.get('omega14'),
                                            c.get('alpha2'), c.get('alpha14'))
            columns = None
        else:
            columns = read_inputs(options.csv, FORWARD_REQUIRED, ('r3_dot', 'r8_dot'))
            trajectory = None
    except (CsvError, MechanismError, OSError) as exc:
        print(f'commander: {exc}', file=sys.stderr)
        return 1

    rclpy.init(args=args)
    node = Node('commander')
    code = 0
    try:
        if trajectory is not None:
            sent = _send_trajectory(node, trajectory, options.time_scale,
                                    not options.no_wait, options.wait_for_subscribers,
                                    options.timeout)
        else:
            sent = _stream_cylinders(node, columns, options.rate, options.time_scale,
                                     options.wait_for_subscribers, options.timeout)
        what = 'bucket_trajectory' if trajectory is not None else 'cylinder_command'
        node.get_logger().info(f'sent {sent} {what} message(s)')
    except DeliveryError as exc:
        print(f'commander: {exc}', file=sys.stderr)
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    except RuntimeError:
        if rclpy.ok():
            raise
        code = 130  # a signal shut the context down between two waits (RCLError)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
