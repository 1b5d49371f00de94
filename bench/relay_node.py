"""
A bare rclpy relay: the baseline that bench_node.py compares kinematics_node with.

Subscribes ``cylinder_command`` and, on a timer at ``rate_hz``, republishes
the latest command as ``loop_state`` (same names and positions, stamped
with the tick time): the same topics, queue depths, timer and clean
shutdown as kinematics_node, and no kinematics.
"""

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState


class RelayNode(Node):
    """Republish the latest cylinder_command as loop_state at rate_hz."""

    def __init__(self) -> None:
        """Create the subscription, publisher and timer."""
        super().__init__('relay')
        rate = self.declare_parameter('rate_hz', 100).value
        self.latest = JointState(name=['lift_cylinder', 'bucket_cylinder'],
                                 position=[0.0, 0.0])
        self.pub = self.create_publisher(JointState, 'loop_state', 10)
        self.create_subscription(JointState, 'cylinder_command', self._on_command, 10)
        self.create_timer(1.0 / rate, self._on_timer)

    def _on_command(self, msg: JointState) -> None:
        self.latest = msg

    def _on_timer(self) -> None:
        msg = JointState(name=self.latest.name, position=self.latest.position,
                         velocity=self.latest.velocity)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)


def main() -> int:
    """Spin until Ctrl-C or SIGTERM."""
    rclpy.init()
    node = RelayNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if rclpy.ok():
            raise  # not the RCLError of a signal-time shutdown
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
