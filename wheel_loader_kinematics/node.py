"""
The ``kinematics_node``: a thin rclpy adapter over :class:`messages.Solver`.

Subscribes ``cylinder_command`` (sensor_msgs/JointState) and
``bucket_trajectory`` (trajectory_msgs/JointTrajectory); a timer at
``rate_hz`` calls :meth:`Solver.tick` and publishes ``joint_states``,
``joint_accelerations``, ``bucket_tip`` (the cutting-edge tip in the machine
frame) and, at ``diagnostics_rate_hz``, ``/diagnostics`` and, at
``markers_rate_hz``, ``linkage_markers`` (RViz; built by
:mod:`wheel_loader_kinematics.markers`).  All topics but ``/diagnostics``
are relative (remap or push a namespace as usual).

Time: the node's clock (ROS time, so ``use_sim_time`` with ``/clock`` works
as for any node).  The trajectory clock runs ``time_scale`` times faster
than that clock (tests play the 18 s case study in a few seconds).

Run: ``ros2 run wheel_loader_kinematics kinematics_node --ros-args
--params-file config/kinematics.yaml`` (or the console script
``kinematics_node`` from the venv).
"""

from __future__ import annotations

from dataclasses import replace
import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray
from wheel_loader_kinematics.descriptions import load_mechanism
from wheel_loader_kinematics.markers import delete_all_markers, LinkageMessages
from wheel_loader_kinematics.mechanism import MechanismError
from wheel_loader_kinematics.messages import Solver, SolverParams

NODE_NAME = 'wheel_loader_kinematics'

#: Parameters: name -> (default, description, range (lo, hi) or None, read_only).
PARAMETERS: dict[str, tuple[Any, str, tuple[float, float] | None, bool]] = {
    'mechanism': ('li2015', "built-in mechanism name ('li2015') or path of a mechanism "
                  'YAML file; read at start-up only', None, True),
    'rate_hz': (100, 'output rate of joint_states and joint_accelerations (Hz)',
                (1, 1000), False),
    'tolerance': (1e-2, 'Eq. 23 loop-closure error (m) above which diagnostics report '
                  'ERROR', (0.0, 1.0), False),
    'frame_id': ('base_link', 'header.frame_id of the output messages', None, False),
    'joint_prefix': ('', 'prefix of every output joint name (inputs accept names with '
                     'or without it)', None, False),
    'input_timeout': (0.5, 'a cylinder_command stream older than this (s) is stale: '
                      'diagnostics WARN', (1e-3, 3600.0), False),
    'diagnostics_rate_hz': (10.0, 'publish rate of /diagnostics (Hz)', (0.1, 1000.0),
                            False),
    'time_scale': (1.0, 'the trajectory clock runs this many times faster than the '
                   "node's clock (1.0: real time)", (1e-3, 1000.0), False),
    'markers_rate_hz': (10.0, 'publish rate of linkage_markers (Hz; at most rate_hz; '
                        '0 disables)', (0.0, 1000.0), False),
    'payload_mass': (0.0, 'payload at the load centre (kg) in the cylinder efforts of a '
                     'description with masses', (0.0, 1e5), False),
}

_SOLVER_KEYS = ('tolerance', 'frame_id', 'joint_prefix', 'input_timeout', 'time_scale',
                'payload_mass')


def _descriptor(name: str) -> ParameterDescriptor:
    default, description, bounds, read_only = PARAMETERS[name]
    descriptor = ParameterDescriptor(name=name, description=description, read_only=read_only)
    if bounds is not None:
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(
                from_value=int(bounds[0]), to_value=int(bounds[1]), step=1)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(bounds[0]), to_value=float(bounds[1]), step=0.0)]
    return descriptor


def _check_markers_rate(rate_hz: Any) -> None:
    """Raise ValueError unless ``rate_hz`` is a finite number in [0, 1000]."""
    if not (isinstance(rate_hz, float) and math.isfinite(rate_hz)
            and 0.0 <= rate_hz <= 1000.0):
        raise ValueError(f'markers_rate_hz must be a number in [0, 1000] (0 disables), '
                         f'got {rate_hz!r}')


def _period_ns(rate_hz: float) -> int | None:
    """Return the publish period (ns) of a rate in Hz, None for 0 (disabled)."""
    return None if rate_hz == 0.0 else round(1e9 / rate_hz)


class KinematicsNode(Node):
    """Forward/reverse kinematics of the wheel-loader front end as a ROS 2 node."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, load the mechanism, create the topics and the timer."""
        super().__init__(NODE_NAME, **kwargs)
        for name, (default, _, _, _) in PARAMETERS.items():
            self.declare_parameter(name, default, _descriptor(name))
        values = {name: self.get_parameter(name).value for name in PARAMETERS}
        self.mechanism = load_mechanism(values['mechanism'])
        params = SolverParams(**{k: values[k] for k in _SOLVER_KEYS})
        self.solver = Solver(self.mechanism, params)
        self._rejections = 0
        self._diag_period_ns = round(1e9 / values['diagnostics_rate_hz'])
        self._next_diag_ns = 0
        _check_markers_rate(values['markers_rate_hz'])
        self.linkage_messages = LinkageMessages(self.mechanism)
        self._marker_period_ns = _period_ns(values['markers_rate_hz'])
        self._next_marker_ns = 0

        self.joint_state_pub = self.create_publisher(JointState, 'joint_states', 10)
        self.accel_pub = self.create_publisher(JointTrajectory, 'joint_accelerations', 10)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.tip_pub = self.create_publisher(PointStamped, 'bucket_tip', 10)
        self.marker_pub = self.create_publisher(MarkerArray, 'linkage_markers', 10)
        self.create_subscription(JointState, 'cylinder_command', self._on_cylinder_command, 10)
        self.create_subscription(JointTrajectory, 'bucket_trajectory',
                                 self._on_bucket_trajectory, 10)
        self.timer = self.create_timer(1.0 / values['rate_hz'], self._on_timer)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.get_logger().info(
            f"mechanism '{self.mechanism.name}', {values['rate_hz']} Hz, "
            f"time_scale {values['time_scale']:g}")

    # ------------------------------------------------------------------
    # Parameters: validated as a whole before anything is applied.

    def _candidate(self, parameters: list[Parameter]) -> tuple[SolverParams, dict[str, Any]]:
        changes = {p.name: p.value for p in parameters if p.name in PARAMETERS}
        solver_changes = {k: v for k, v in changes.items() if k in _SOLVER_KEYS}
        return replace(self.solver.params, **solver_changes), changes

    def _validate_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Reject the whole change if any value is invalid (nothing half-applied)."""
        try:
            candidate, changes = self._candidate(parameters)
            candidate.validate()
            rate = changes.get('rate_hz')
            if rate is not None and not 1 <= rate <= 1000:
                raise ValueError(f'rate_hz must be in [1, 1000], got {rate!r}')
            diag = changes.get('diagnostics_rate_hz')
            if diag is not None and not diag > 0.0:
                raise ValueError(f'diagnostics_rate_hz must be > 0, got {diag!r}')
            markers = changes.get('markers_rate_hz')
            if markers is not None:
                _check_markers_rate(markers)
        except (TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list[Parameter]) -> None:
        """Apply a validated change (post-set callback)."""
        candidate, changes = self._candidate(parameters)
        now = self.get_clock().now().nanoseconds
        self.solver.set_params(candidate, now)
        if 'diagnostics_rate_hz' in changes:
            self._diag_period_ns = round(1e9 / changes['diagnostics_rate_hz'])
            self._next_diag_ns = 0
        if 'markers_rate_hz' in changes:
            period = _period_ns(changes['markers_rate_hz'])
            if period is None and self._marker_period_ns is not None:
                # Clear RViz once: the last markers would otherwise stay.
                self.marker_pub.publish(delete_all_markers(
                    self.get_clock().now().to_msg(), self.solver.params.frame_id))
            self._marker_period_ns = period
            self._next_marker_ns = 0
        if 'rate_hz' in changes and hasattr(self, 'timer'):
            self.destroy_timer(self.timer)
            self.timer = self.create_timer(1.0 / changes['rate_hz'], self._on_timer)
        self.get_logger().info(f'parameters set: {changes}')

    # ------------------------------------------------------------------
    # Inputs and the tick.

    def _log_rejections(self) -> None:
        solver = self.solver
        if solver.rejections != self._rejections:
            self._rejections = solver.rejections
            self.get_logger().warn(f'input rejected: {solver.last_rejection}',
                                   throttle_duration_sec=1.0)

    def _on_cylinder_command(self, msg: JointState) -> None:
        self.solver.on_cylinder_command(msg, self.get_clock().now().nanoseconds)
        self._log_rejections()

    def _on_bucket_trajectory(self, msg: JointTrajectory) -> None:
        self.solver.on_bucket_trajectory(msg, self.get_clock().now().nanoseconds)
        self._log_rejections()

    def _on_timer(self) -> None:
        try:
            self._tick()
        except Exception as exc:  # noqa: BLE001 - keep publishing; report the fault
            self.get_logger().error(f'tick failed: {type(exc).__name__}: {exc}',
                                    throttle_duration_sec=1.0)

    def _tick(self) -> None:
        now = self.get_clock().now().nanoseconds
        due = now >= self._next_diag_ns
        out = self.solver.tick(now, diagnostics=due)
        self.joint_state_pub.publish(out.joint_state)
        self.accel_pub.publish(out.accelerations)
        if out.diagnostics is not None:
            self.diag_pub.publish(out.diagnostics)
            following = self._next_diag_ns + self._diag_period_ns
            self._next_diag_ns = following if following > now else now + self._diag_period_ns
        stamp = out.joint_state.header.stamp
        frame = out.joint_state.header.frame_id
        state = self.solver.state
        self.tip_pub.publish(self.linkage_messages.tip(state, stamp, frame))
        period = self._marker_period_ns
        if period is not None and now >= self._next_marker_ns:
            self.marker_pub.publish(self.linkage_messages.markers(state, stamp, frame))
            following = self._next_marker_ns + period
            self._next_marker_ns = following if following > now else now + period
        self._log_rejections()


def main(args: list[str] | None = None) -> int:
    """Run the node until Ctrl-C or SIGTERM; return the exit code."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = KinematicsNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (MechanismError, OSError) as exc:
        print(f'kinematics_node: cannot load the mechanism: {exc}', file=sys.stderr)
        code = 2
    except (ParameterException, ValueError, TypeError) as exc:
        print(f'kinematics_node: invalid parameters: {exc}', file=sys.stderr)
        code = 2
    except RuntimeError:
        if rclpy.ok():
            raise
        # A signal shut the context down while the executor was between two
        # waits: rclpy then raises RCLError, not ExternalShutdownException.
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
