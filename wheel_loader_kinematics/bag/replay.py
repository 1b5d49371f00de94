"""
Offline replay: run a recorded bag's inputs through the node's Solver and compare outputs.

No DDS. The exact recorded bytes of the inputs (``cylinder_command``,
``bucket_trajectory``) are deserialized into the rclpy message classes and
fed to :class:`~wheel_loader_kinematics.messages.Solver`, the per-tick code
of ``kinematics_node``. The tick times are the recorded ``joint_states``
header stamps (the node stamps each tick with the time it solved for); an
input is applied at its recorded receive time, before the first tick whose
time is after it. Every replayed tick is compared with the recorded one:
position and velocity of every joint (``joint_states``), acceleration
(``joint_accelerations``) and the loop errors of Eqs. 17-23 (``/diagnostics``).

Races. The recorder and the node receive an input in two processes, not at
the same moment: the node may apply an input after a tick that the recorder
saw it before (callback latency), or long before the recorder got it (a
reliable sample repaired late to the recorder: 0.3 s seen at the start of a
stream). When a tick does not match under the nominal assignment, the
replay evaluates it with fewer inputs (back to what the previous tick
showed) and with more (those the recorder received up to ``race_window``
after the tick) and keeps the matching assignment nearest to the nominal
one; such ticks are counted in the report. Inputs are applied in order and
never taken back across ticks, as in the node. A race only changes which
command a tick shows, never the values computed from it, so a changed
mechanism or solver still fails every tick.

Solver settings come from the command line or else from the recorded data
itself: joint prefix and frame from ``joint_states``, tolerance and the
trajectory clock's ``time_scale`` from the diagnostics (``time_scale`` is the
rate of the reported ``trajectory_time``, rounded to 6 significant digits). A trajectory with a
zero header stamp starts when the node received it; its start is recovered
exactly from the ``trajectory_time`` the node reported.
"""

from __future__ import annotations

import argparse
from bisect import bisect_left, bisect_right
from collections.abc import Sequence
import copy
from dataclasses import dataclass, field
import math
import os
import sys
from typing import Any

from wheel_loader_kinematics.bag import cdr
from wheel_loader_kinematics.bag.common import (
    BagError,
    message_class,
    read_bag,
    TOPIC_BUCKET_TRAJECTORY,
    TOPIC_CYLINDER_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_JOINT_ACCELERATIONS,
    TOPIC_JOINT_STATES,
)

__all__ = ['DEFAULT_TOLERANCE', 'LOOP_ERRORS', 'replay', 'replay_main',
           'ReplayReport']

#: Relative tolerance on every compared value: |replayed - recorded| <= tol * max(1, |recorded|).
#: The replay runs the same code on the same bytes, so on the recording machine the
#: difference is exactly 0; 1e-9 leaves room for another platform's libm (a few ulp,
#: amplified near the dead point) and is still six orders of magnitude below a 1 mm
#: change of one link.
DEFAULT_TOLERANCE = 1e-9

#: How much earlier (s) than the recorder the node may have received an input.
DEFAULT_RACE_WINDOW = 1.0

#: Diagnostics keys of the loop errors (m).
LOOP_ERRORS = ('e_loop1', 'e_loop2', 'e_loop3', 'e_total')

_TYPES = {
    TOPIC_CYLINDER_COMMAND: 'sensor_msgs/msg/JointState',
    TOPIC_BUCKET_TRAJECTORY: 'trajectory_msgs/msg/JointTrajectory',
    TOPIC_JOINT_STATES: 'sensor_msgs/msg/JointState',
    TOPIC_JOINT_ACCELERATIONS: 'trajectory_msgs/msg/JointTrajectory',
    TOPIC_DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
}


@dataclass
class ReplayReport:
    """What the replay found: largest differences, counts, and the verdict."""

    bag: str
    mechanism: str
    tolerance: float
    ticks: int = 0
    inputs: dict[str, int] = field(default_factory=dict)
    diagnostics: int = 0
    #: joint -> {'position': max |d|, 'velocity': ..., 'acceleration': ...}
    joints: dict[str, dict[str, float]] = field(default_factory=dict)
    #: loop-error key -> max |d| (m)
    loops: dict[str, float] = field(default_factory=dict)
    reassigned: int = 0
    failed_ticks: int = 0
    first_failure: str = ''
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Tell whether every compared value is within the tolerance."""
        return self.failed_ticks == 0

    def max_difference(self) -> float:
        """Largest absolute difference of any compared value."""
        values = [v for d in self.joints.values() for v in d.values()] + list(
            self.loops.values())
        return max(values, default=0.0)

    def text(self) -> str:
        """Return the report as printed by ``replay``."""
        inputs = ', '.join(f'{k} {v}' for k, v in self.inputs.items()) or 'none'
        lines = [
            f'replay {self.bag}: mechanism {self.mechanism}, {self.ticks} ticks, inputs: '
            f'{inputs}, {self.diagnostics} diagnostics',
            'solver: ' + ', '.join(f'{k} {v}' for k, v in self.params.items()),
            f'{"joint":<24}{"max |d position|":>18}{"max |d velocity|":>18}'
            f'{"max |d acceleration|":>22}',
        ]
        for joint, d in self.joints.items():
            lines.append(f'{joint:<24}{d["position"]:>18.3e}{d["velocity"]:>18.3e}'
                         f'{d["acceleration"]:>22.3e}')
        lines.append('loop errors max |d| (m): ' + ', '.join(
            f'{k} {v:.3e}' for k, v in self.loops.items()))
        if self.reassigned:
            lines.append(f'ticks matched with a racing input on the other side of the tick: '
                         f'{self.reassigned}')
        if self.ok:
            lines.append(f'OK: every tick within tolerance {self.tolerance:g} '
                         f'(largest difference {self.max_difference():.3e})')
        else:
            lines.append(f'FAIL: {self.failed_ticks} of {self.ticks} ticks beyond tolerance '
                         f'{self.tolerance:g}; first: {self.first_failure}')
        return '\n'.join(lines)


class _Tick:
    """One recorded tick: time, joint_states, and the matching outputs if recorded."""

    __slots__ = ('time', 'joint_state', 'accelerations', 'loops', 'values',
                 'diagnostics_time')

    def __init__(self, time: int, joint_state: Any) -> None:
        self.time = time
        self.joint_state = joint_state
        self.accelerations: Any = None
        self.loops: dict[str, float] | None = None
        self.values: dict[str, str] | None = None
        self.diagnostics_time = 0  # stamp of the diagnostics that describe this tick


def _find_topic(types: dict[str, str], name: str, namespace: str | None) -> str | None:
    """Return the bag topic for a package topic name (namespace given or unique match)."""
    if name.startswith('/'):
        return name if name in types else None
    if namespace is not None:
        topic = '/' + '/'.join([p for p in namespace.strip('/').split('/') if p] + [name])
        return topic if topic in types else None
    hits = [t for t in types if t == '/' + name or t.endswith('/' + name)]
    if len(hits) > 1:
        raise BagError(f'several {name} topics in the bag ({", ".join(hits)}): '
                       'choose one with --namespace')
    return hits[0] if hits else None


def _deserialize(msg: Any, cls: Any) -> Any:
    """Deserialize an input exactly as the node's subscription does (rclpy)."""
    from rclpy.serialization import deserialize_message
    try:
        return deserialize_message(msg.data, cls)
    except Exception as exc:  # noqa: BLE001 - corrupt bytes raise several kinds
        raise BagError(f'corrupt {msg.topic} message at log time {msg.log_time} ns '
                       f'({exc})') from None


_READERS = {TOPIC_JOINT_STATES: cdr.joint_state,
            TOPIC_JOINT_ACCELERATIONS: cdr.joint_trajectory,
            TOPIC_DIAGNOSTICS: cdr.diagnostic_array}


def _as_stamped(name: str, msg: Any) -> cdr.Stamped:
    """Turn an rclpy output message into what the fast readers return."""
    stamp, frame_id = _stamp(msg.header), msg.header.frame_id
    if name == TOPIC_JOINT_STATES:
        return cdr.Stamped(stamp, frame_id, {'name': list(msg.name),
                                             'position': list(msg.position),
                                             'velocity': list(msg.velocity)})
    if name == TOPIC_JOINT_ACCELERATIONS:
        return cdr.Stamped(stamp, frame_id, {
            'joint_names': list(msg.joint_names),
            'accelerations': [list(p.accelerations) for p in msg.points]})
    return cdr.Stamped(stamp, frame_id, {'status': [
        (st.name, {kv.key: kv.value for kv in st.values}) for st in msg.status]})


def _decode_output(msg: Any, name: str, cls: Any) -> cdr.Stamped:
    """Read a recorded output for comparison: fast CDR reader, else rclpy."""
    try:
        return _READERS[name](msg.data)
    except cdr.CdrError:
        return _as_stamped(name, _deserialize(msg, cls))


def _stamp(header: Any) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _load(path: str | os.PathLike[str], namespace: str | None) -> dict[str, Any]:
    """Read, check and deserialize what the replay needs; raise BagError if unusable."""
    contents = read_bag(path)
    types = contents.types
    topics = {name: _find_topic(types, name, namespace) for name in _TYPES}
    if topics[TOPIC_JOINT_STATES] is None:
        raise BagError(f'{path}: no joint_states topic (topics: '
                       f'{", ".join(types) or "none"}); it is not a recording of the node')
    if topics[TOPIC_CYLINDER_COMMAND] is None and topics[TOPIC_BUCKET_TRAJECTORY] is None:
        raise BagError(f'{path}: neither cylinder_command nor bucket_trajectory was recorded: '
                       'no inputs to replay')
    for name, topic in topics.items():
        if topic is not None and types[topic] != _TYPES[name]:
            raise BagError(f'{path}: {topic} has type {types[topic]}, expected {_TYPES[name]}')
    classes = {name: message_class(msgtype) for name, msgtype in _TYPES.items()}
    by_topic = {t: n for n, t in topics.items() if t is not None}
    data: dict[str, Any] = {name: [] for name in _TYPES}
    inputs = (TOPIC_CYLINDER_COMMAND, TOPIC_BUCKET_TRAJECTORY)
    for msg in contents.messages:
        name = by_topic.get(msg.topic)
        if name in inputs:
            data[name].append((msg.log_time, _deserialize(msg, classes[name])))
        elif name is not None:
            data[name].append((msg.log_time, _decode_output(msg, name, classes[name])))
    if not data[TOPIC_JOINT_STATES]:
        raise BagError(f'{path}: {topics[TOPIC_JOINT_STATES]} has no messages')
    return data


def _ticks(data: dict[str, Any]) -> list[_Tick]:
    """Collect the recorded ticks by joint_states stamp with their other outputs."""
    from wheel_loader_kinematics.messages import DIAGNOSTIC_NAME

    ticks: dict[int, _Tick] = {}
    for _, js in data[TOPIC_JOINT_STATES]:
        ticks.setdefault(js.stamp, _Tick(js.stamp, js))
    for _, jt in data[TOPIC_JOINT_ACCELERATIONS]:
        tick = ticks.get(jt.stamp)
        if tick is not None and jt.fields['accelerations']:
            tick.accelerations = jt.fields['accelerations'][0]
    # Diagnostics run on their own timer: each describes the latest tick before it.
    stamps = sorted(ticks)
    for _, diag in data[TOPIC_DIAGNOSTICS]:
        index = bisect_right(stamps, diag.stamp) - 1
        if index < 0 or ticks[stamps[index]].loops is not None:
            continue
        tick = ticks[stamps[index]]
        for name, values in diag.fields['status']:
            if name != DIAGNOSTIC_NAME:
                continue
            try:
                tick.loops = {k: float(values[k]) for k in LOOP_ERRORS}
            except (KeyError, ValueError):
                raise BagError(f'diagnostics at stamp {tick.time} ns lack the loop errors '
                               f'{", ".join(LOOP_ERRORS)}') from None
            tick.values = values
            tick.diagnostics_time = diag.stamp
    return [ticks[k] for k in sorted(ticks)]


def _float(text: str | None) -> float | None:
    try:
        value = float(text) if text is not None else None
    except ValueError:
        return None
    return value if value is not None and math.isfinite(value) else None


def _infer_time_scale(ticks: list[_Tick]) -> float | None:
    """Infer the trajectory clock rate from the reported trajectory_time (6 digits)."""
    points = [(t.diagnostics_time, _float(t.values.get('trajectory_time'))) for t in ticks
              if t.values is not None and t.values.get('mode') == 'trajectory']
    points = [(time, v) for time, v in points if v is not None]
    best = None
    for (t0, v0), (t1, v1) in zip(points, points[1:], strict=False):
        if t1 - t0 > 0 and v1 > v0 >= 0.0 and (best is None or t1 - t0 > best[0]):
            # Pairs across a trajectory change are caught by the later comparison.
            best = (t1 - t0, (v1 - v0) / ((t1 - t0) * 1e-9))
    if best is None:
        return None
    return float(f'{best[1]:.6g}')


def _params(ticks: list[_Tick], overrides: dict[str, Any]) -> dict[str, Any]:
    """Solver settings: the command line's, else what the recorded data shows."""
    from wheel_loader_kinematics.messages import JOINT_NAMES

    inferred: dict[str, Any] = {}
    first = ticks[0].joint_state
    names = first.fields['name']
    if names and names[0].endswith(JOINT_NAMES[0]):
        inferred['joint_prefix'] = names[0][:-len(JOINT_NAMES[0])]
    inferred['frame_id'] = first.frame_id
    for tick in ticks:
        if tick.values is not None:
            tolerance = _float(tick.values.get('tolerance'))
            if tolerance is not None:
                inferred['tolerance'] = tolerance
            break
    scale = _infer_time_scale(ticks)
    if scale is not None:
        inferred['time_scale'] = scale
    merged = {**inferred, **{k: v for k, v in overrides.items() if v is not None}}
    keep = ('tolerance', 'frame_id', 'joint_prefix', 'input_timeout', 'time_scale')
    return {k: merged[k] for k in keep if k in merged}


class _Comparison:
    """Running maxima of the differences and the failure count."""

    def __init__(self, joints: Sequence[str], tolerance: float) -> None:
        self.tolerance = tolerance
        self.joints = {j: {'position': 0.0, 'velocity': 0.0, 'acceleration': 0.0}
                       for j in joints}
        self.loops = dict.fromkeys(LOOP_ERRORS, 0.0)

    @staticmethod
    def _columns(tick: _Tick, out: Any) -> list[tuple[str, list[float], list[float]]] | None:
        """Replayed and recorded values side by side (None if the joints differ)."""
        fields = tick.joint_state.fields
        js = out.joint_state
        if list(js.name) != fields['name']:
            return None
        columns = [('position', js.position.tolist(), fields['position']),
                   ('velocity', js.velocity.tolist(), fields['velocity'])]
        if tick.accelerations is not None:
            columns.append(('acceleration', out.accelerations.points[0].accelerations.tolist(),
                            tick.accelerations))
        return columns

    def score(self, tick: _Tick, out: Any, state: Any) -> float:
        """Largest scaled difference |d| / max(1, |recorded|) of a candidate tick output."""
        columns = self._columns(tick, out)
        if columns is None:
            return math.inf
        if tick.loops is not None:
            columns.append(('loops', [getattr(state, k) for k in LOOP_ERRORS],
                            [tick.loops[k] for k in LOOP_ERRORS]))
        worst = 0.0
        for _, replayed, recorded in columns:
            if replayed == recorded:  # the usual case: bit-identical
                continue
            if len(replayed) != len(recorded):
                return math.inf
            for a, b in zip(replayed, recorded, strict=True):
                d = abs(a - b) / max(1.0, abs(b))
                if not d <= worst:
                    worst = d if d == d else math.inf  # NaN counts as infinite
        return worst

    def record(self, tick: _Tick, out: Any, state: Any) -> str:
        """Fold a chosen candidate into the maxima; return a failure note or ''."""
        columns = self._columns(tick, out)
        names = tick.joint_state.fields['name']
        if columns is None:
            return f'joint names differ: recorded {names}, replayed {list(out.joint_state.name)}'
        note = ''
        for what, replayed, recorded in columns:
            if replayed == recorded:
                continue
            if len(replayed) != len(recorded):
                return f'{what}: {len(recorded)} values recorded, {len(replayed)} replayed'
            for name, a, b in zip(names, replayed, recorded, strict=False):
                d = abs(a - b)
                entry = self.joints.setdefault(
                    name, {'position': 0.0, 'velocity': 0.0, 'acceleration': 0.0})
                if not d <= entry[what]:
                    entry[what] = d if d == d else math.inf
                if not note and not d <= self.tolerance * max(1.0, abs(b)):
                    note = f'{name} {what}: replayed {a!r}, recorded {b!r} (|d| {d:.3e})'
        if tick.loops is not None:
            for key in LOOP_ERRORS:
                a, b = getattr(state, key), tick.loops[key]
                d = abs(a - b)
                if not d <= self.loops[key]:
                    self.loops[key] = d if d == d else math.inf
                if not note and not d <= self.tolerance * max(1.0, abs(b)):
                    note = f'{key}: replayed {a!r}, recorded {b!r} m (|d| {d:.3e})'
        return note


def _trajectory_receive_ns(msg: Any, log_time: int, until: int, ticks: list[_Tick],
                           times: list[int], time_scale: float) -> int:
    """
    When the node received a zero-stamped trajectory (its start), from its diagnostics.

    ``trajectory_time = (tick - start) * time_scale`` is reported to 1 ns; the first
    diagnostics in trajectory mode after the receive time (before the next input)
    gives the start back to the nanosecond. Falls back to the recorded receive time.
    """
    if _stamp(msg.header) > 0:
        return log_time
    for i in range(bisect_left(times, log_time), len(ticks)):
        tick = ticks[i]
        if tick.time >= until:
            break
        if tick.values is None or tick.values.get('mode') != 'trajectory':
            continue
        elapsed = _float(tick.values.get('trajectory_time'))
        if elapsed is not None:
            return tick.diagnostics_time - round(elapsed / time_scale * 1e9)
    return log_time


def _cylinder_receive_ns(log_time: int, until: int, ticks: list[_Tick],
                         times: list[int]) -> int:
    """
    When the node received a cylinder_command, from its diagnostics.

    The diagnostics report ``input_age``, the time since the node received
    its latest command (to 1 us); the stream's staleness depends on it. The
    last diagnostics in cylinder mode before the next input is taken: one
    just after the recorder's receive time may still describe the previous
    command, which the node had not yet replaced. Falls back to the recorded
    receive time.
    """
    found = log_time
    for i in range(bisect_left(times, log_time), len(ticks)):
        tick = ticks[i]
        if tick.time >= until:
            break
        if tick.values is None or tick.values.get('mode') != 'cylinder':
            continue
        age = _float(tick.values.get('input_age'))
        if age is not None and tick.diagnostics_time < until:
            found = tick.diagnostics_time - round(age * 1e9)
    return found


class _Feeder:
    """
    Feed inputs to the Solver and evaluate a tick under each way a race could have gone.

    ``applied`` inputs have been given to the solver; it only grows, as in the node.
    To try a tick with fewer racing inputs than the nominal assignment the solver is
    restored from a copy taken before the racing inputs were applied.
    """

    def __init__(self, solver: Any, inputs: list[tuple[int, int, Any]], ticks: list[_Tick],
                 time_scale: float) -> None:
        self.solver = solver
        self.inputs = inputs
        self.ticks = ticks
        self.times = [t.time for t in ticks]
        self.time_scale = time_scale
        self.applied = 0

    def apply_until(self, count: int) -> None:
        """Apply the inputs up to index ``count`` (exclusive)."""
        while self.applied < count:
            log_time, kind, msg = self.inputs[self.applied]
            nxt = self.applied + 1
            until = self.inputs[nxt][0] if nxt < len(self.inputs) else 2**63
            if kind == 0:
                self.solver.on_cylinder_command(msg, _cylinder_receive_ns(
                    log_time, until, self.ticks, self.times))
            else:
                self.solver.on_bucket_trajectory(msg, _trajectory_receive_ns(
                    msg, log_time, until, self.ticks, self.times, self.time_scale))
            self.applied += 1

    def _evaluate(self, tick: _Tick, score: Any) -> tuple[Any, Any, float]:
        out = self.solver.tick(tick.time, diagnostics=False)
        return out, self.solver.state, score(tick, out, self.solver.state)

    def best(self, tick: _Tick, nominal: int, latest: int, score: Any,
             tolerance: float) -> tuple[bool, Any, Any]:
        """
        Return (reassigned, output, state) of the tick as the node most likely ran it.

        Inputs before ``nominal`` were received (by the recorder) before the tick, those
        before ``latest`` within the race window after it. The nominal assignment wins
        if it matches within the tolerance; else the matching one nearest to it (the
        node may have lagged any number of inputs behind the recorder, back to what the
        previous tick showed, or received inputs up to the window earlier); else the
        nominal one is kept and reported.
        """
        floor = self.applied
        nominal = max(nominal, floor)
        latest = max(latest, nominal)
        before = copy.deepcopy(self.solver) if floor < nominal else None
        self.apply_until(nominal)
        result = self._evaluate(tick, score)
        if result[2] <= tolerance:
            return False, result[0], result[1]
        tried = {nominal: result}
        at_nominal = copy.deepcopy(self.solver) if nominal < latest else None
        while self.applied < latest:  # the node was quicker than the recorder
            self.apply_until(self.applied + 1)
            tried[self.applied] = self._evaluate(tick, score)
            if tried[self.applied][2] <= tolerance:
                break
        if before is not None:  # the node was slower than the recorder
            self._restore(before, floor)
            for count in range(floor, nominal):
                self.apply_until(count)
                tried[count] = self._evaluate(tick, score)
        matches = [c for c in tried if tried[c][2] <= tolerance]
        choice = min(matches, key=lambda c: (abs(c - nominal), c)) if matches else nominal
        if choice < self.applied:
            if choice >= nominal:
                self._restore(at_nominal, nominal)
            else:
                self._restore(before, floor)
        self.apply_until(choice)
        return choice != nominal, tried[choice][0], tried[choice][1]

    def _restore(self, snapshot: Any, applied: int) -> None:
        self.solver = copy.deepcopy(snapshot)
        self.applied = applied


def replay(path: str | os.PathLike[str], mechanism: Any = 'li2015',
           tolerance: float = DEFAULT_TOLERANCE, *, namespace: str | None = None,
           race_window: float = DEFAULT_RACE_WINDOW,
           params: dict[str, Any] | None = None) -> ReplayReport:
    """
    Replay a bag offline through messages.Solver and compare with its recorded outputs.

    ``mechanism`` is a Mechanism, a built-in name or a YAML path. ``params`` overrides
    solver settings. Raises BagError for a bag that cannot be replayed (and
    MechanismError for a bad mechanism).
    """
    from wheel_loader_kinematics.descriptions import load_mechanism
    from wheel_loader_kinematics.mechanism import Mechanism
    from wheel_loader_kinematics.messages import JOINT_NAMES, Solver, SolverParams

    mech = mechanism if isinstance(mechanism, Mechanism) else load_mechanism(mechanism)
    data = _load(path, namespace)
    ticks = _ticks(data)
    settings = _params(ticks, params or {})
    try:
        solver_params = SolverParams(**settings)
        solver = Solver(mech, solver_params)
    except (TypeError, ValueError) as exc:
        raise BagError(f'unusable solver settings {settings}: {exc}') from None

    inputs = sorted([(t, 0, m) for t, m in data[TOPIC_CYLINDER_COMMAND]]
                    + [(t, 1, m) for t, m in data[TOPIC_BUCKET_TRAJECTORY]],
                    key=lambda item: item[0])
    times = [t.time for t in ticks]
    report = ReplayReport(str(path), mech.name, tolerance, ticks=len(ticks),
                          inputs={TOPIC_CYLINDER_COMMAND: len(data[TOPIC_CYLINDER_COMMAND]),
                                  TOPIC_BUCKET_TRAJECTORY: len(data[TOPIC_BUCKET_TRAJECTORY])},
                          diagnostics=sum(t.loops is not None for t in ticks),
                          params=settings)
    compare = _Comparison([solver_params.joint_prefix + n for n in JOINT_NAMES], tolerance)

    feeder = _Feeder(solver, inputs, ticks, solver_params.time_scale)
    window = race_window * 1e9
    input_times = [item[0] for item in inputs]
    for k, tick in enumerate(ticks):
        nominal = bisect_left(input_times, tick.time)
        latest = bisect_left(input_times, tick.time + window)
        reassigned, out, state = feeder.best(tick, nominal, latest, compare.score, tolerance)
        report.reassigned += reassigned
        note = compare.record(tick, out, state)
        if note:
            report.failed_ticks += 1
            if not report.first_failure:
                report.first_failure = f'tick {k} (t = {(tick.time - times[0]) * 1e-9:.3f} s ' \
                                       f'after the first): {note}'
    report.joints = compare.joints
    report.loops = compare.loops
    return report


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='wheel-loader-kinematics replay',
        description="Replay a recorded bag offline through the node's per-tick solver and "
                    'compare every tick with the recorded outputs. Exit 0 within tolerance, '
                    '1 beyond it, 2 unusable bag or arguments.')
    parser.add_argument('bag', help='bag directory, .mcap or .db3 file')
    parser.add_argument('--tolerance', type=float, default=DEFAULT_TOLERANCE,
                        help='relative tolerance: |d| <= T * max(1, |recorded|) '
                             f'(default {DEFAULT_TOLERANCE:g})')
    parser.add_argument('--mechanism', default='li2015',
                        help='built-in mechanism name or YAML file (default li2015)')
    parser.add_argument('--namespace', default=None,
                        help='namespace of the recorded topics (default: found in the bag)')
    parser.add_argument('--time-scale', type=float, default=None,
                        help="the node's time_scale (default: from the bag)")
    parser.add_argument('--race-window', type=float, default=DEFAULT_RACE_WINDOW,
                        metavar='SEC', help='how much earlier than the recorder the node may '
                                            'have received an input (default '
                                            f'{DEFAULT_RACE_WINDOW:g})')
    return parser


def replay_main(argv: Sequence[str] | None = None) -> int:
    """Run ``wheel-loader-kinematics replay``; return 0 match, 1 mismatch, 2 unusable input."""
    from wheel_loader_kinematics.mechanism import MechanismError

    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return 0 if exc.code == 0 else 2
    if not (math.isfinite(args.tolerance) and args.tolerance >= 0.0):
        print('replay: --tolerance must be a finite number >= 0', file=sys.stderr)
        return 2
    if not (math.isfinite(args.race_window) and args.race_window >= 0.0):
        print('replay: --race-window must be a finite number >= 0', file=sys.stderr)
        return 2
    try:
        report = replay(args.bag, args.mechanism, args.tolerance, namespace=args.namespace,
                        race_window=args.race_window,
                        params={'time_scale': args.time_scale})
    except BagError as exc:
        print(f'replay: error: {exc}', file=sys.stderr)
        return 2
    except (MechanismError, OSError) as exc:
        print(f'replay: error: mechanism {args.mechanism!r}: {exc}', file=sys.stderr)
        return 2
    print(report.text())
    return 0 if report.ok else 1
