"""
Offline replay: run a recorded bag's inputs through the node's Solver and compare outputs.

No DDS. The exact recorded bytes of the inputs (``cylinder_command``,
``bucket_trajectory``) are deserialized into the rclpy message classes and
fed to :class:`~wheel_loader_kinematics.ros.messages.Solver`, the per-tick code
of ``kinematics_node``. The tick times are the recorded ``loop_state``
header stamps (the node stamps each tick with the time it solved for); an
input is applied at its recorded receive time, before the first tick whose
time is after it. Every replayed tick is compared with the recorded one:
position and velocity of every loop variable (``loop_state``), of every URDF
joint (``joint_states``, :meth:`~wheel_loader_kinematics.ros.messages.Solver.joint_values`
of the replayed state), acceleration (``joint_accelerations``) and the loop
errors of Eqs. 17-23 (``/diagnostics``).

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

The machine comes from ``--mechanism`` or else from the bag: the recorded
``robot_description`` is compared with the URDF of every built-in machine
(:func:`recorded_machine`); without one, the node's default machine
(:data:`~wheel_loader_kinematics.names.DEFAULT_MECHANISM`, loader_5t). A
built-in ``--mechanism`` that is not the machine the bag names is refused
in one line. The report says which machine it used and why.

Solver settings come from the command line or else from the recorded data
itself: joint prefix and frame from ``loop_state``, tolerance and the
trajectory clock's ``time_scale`` from the diagnostics (``time_scale`` is the
rate of the reported ``trajectory_time``, rounded to 6 significant digits). A trajectory with a
zero header stamp starts when the node received it; its start is recovered
exactly from the ``trajectory_time`` the node reported.

Speed: the bag is read record by record (:mod:`~wheel_loader_kinematics.bag.mcapfile`,
only the topics compared), the node's outputs of one layout are decoded all at
once (:func:`~wheel_loader_kinematics.bag.cdr.joint_state_block`), the diagnostics
by key lookup within the kinematics status
(:class:`~wheel_loader_kinematics.bag.cdr.DiagnosticReader`), and each tick
runs :meth:`~wheel_loader_kinematics.ros.messages.Solver.advance`, the kinematics
of the node's ``Solver.tick`` without building the messages; the ``joint_states``
of all ticks are compared at once
(:meth:`~wheel_loader_kinematics.ros.messages.Solver.joint_value_arrays`). A race
tries the fewer inputs first (see :meth:`_Feeder.best`) on a copy of the Solver
that shares what never changes (:func:`_snapshot`).

Many bags (:func:`replay_many`): each bag is checked on its own, in this
process, in ``--jobs`` local processes or on a Dask distributed cluster
(``--scheduler``); one table sums them up and a JUnit XML file can report
them to CI.
"""

from __future__ import annotations

import argparse
from bisect import bisect_left, bisect_right
from collections.abc import Iterator, Sequence
import copy
import copyreg
from dataclasses import dataclass, field
import functools
import gc
import glob
import math
from operator import attrgetter, sub
import os
from pathlib import Path
import sys
import time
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
    TOPIC_LOOP_STATE,
    TOPIC_ROBOT_DESCRIPTION,
)
from wheel_loader_kinematics.names import DEFAULT_MECHANISM
from wheel_loader_kinematics.subcommand import ArgumentParser

__all__ = ['BagOutcome', 'DEFAULT_TOLERANCE', 'LOOP_ERRORS', 'find_bags', 'junit_xml',
           'replay', 'replay_main', 'replay_many', 'ReplayOptions', 'ReplayReport',
           'summary_table']

#: Relative tolerance on every compared value:
#: abs(replayed - recorded) <= tol * max(1, abs(recorded)).
#: The replay runs the same code on the same bytes, so on the recording machine the
#: difference is exactly 0; 1e-9 leaves room for another platform's libm (a few ulp,
#: amplified near the dead point) and is still six orders of magnitude below a 1 mm
#: change of one link.
DEFAULT_TOLERANCE = 1e-9

#: How much earlier (s) than the recorder the node may have received an input.
DEFAULT_RACE_WINDOW = 1.0

#: Diagnostics keys of the loop errors (m).
LOOP_ERRORS = ('e_loop1', 'e_loop2', 'e_loop3', 'e_total')

#: Diagnostics keys the replay reads (loop errors, settings, trajectory clock).
_DIAGNOSTIC_KEYS = (*LOOP_ERRORS, 'tolerance', 'mode', 'trajectory_time', 'input_age')

_TYPES = {
    TOPIC_CYLINDER_COMMAND: 'sensor_msgs/msg/JointState',
    TOPIC_BUCKET_TRAJECTORY: 'trajectory_msgs/msg/JointTrajectory',
    TOPIC_JOINT_STATES: 'sensor_msgs/msg/JointState',
    TOPIC_LOOP_STATE: 'sensor_msgs/msg/JointState',
    TOPIC_JOINT_ACCELERATIONS: 'trajectory_msgs/msg/JointTrajectory',
    TOPIC_DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
    TOPIC_ROBOT_DESCRIPTION: 'std_msgs/msg/String',
}

_INPUTS = (TOPIC_CYLINDER_COMMAND, TOPIC_BUCKET_TRAJECTORY)

#: The node's outputs the replay compares, and what of them.
_OUTPUTS = {TOPIC_LOOP_STATE: 'positions, velocities',
            TOPIC_JOINT_STATES: 'URDF joint positions, velocities',
            TOPIC_JOINT_ACCELERATIONS: 'accelerations',
            TOPIC_DIAGNOSTICS: 'loop errors',
            TOPIC_ROBOT_DESCRIPTION: 'the URDF'}


@dataclass
class ReplayReport:
    """What the replay found: largest differences, counts, and the verdict."""

    bag: str
    mechanism: str
    tolerance: float
    #: Where the machine came from: 'given', "the bag's robot_description", ...
    machine_source: str = 'given'
    ticks: int = 0
    inputs: dict[str, int] = field(default_factory=dict)
    diagnostics: int = 0
    #: joint -> {'position': max abs(d), 'velocity': ..., 'acceleration': ...}
    joints: dict[str, dict[str, float]] = field(default_factory=dict)
    #: loop-error key -> max abs(d) (m)
    loops: dict[str, float] = field(default_factory=dict)
    reassigned: int = 0
    failed_ticks: int = 0
    first_failure: str = ''
    #: Largest difference between the numbers of the recorded robot_description and
    #: the URDF of the replayed mechanism (urdf.description_difference; inf: another
    #: robot); None if none was recorded.
    description: float | None = None
    params: dict[str, Any] = field(default_factory=dict)
    #: Output topics compared (bag topic names) and the package topics absent.
    compared: list[str] = field(default_factory=list)
    absent: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Tell whether every compared value is within the tolerance."""
        return self.failed_ticks == 0 and not self.description_differs

    @property
    def description_differs(self) -> bool:
        """Tell whether the recorded robot_description is not the mechanism's URDF."""
        return self.description is not None and not self.description <= self.tolerance

    def max_difference(self) -> float:
        """Largest absolute difference of any compared value."""
        values = [v for d in self.joints.values() for v in d.values()] + list(
            self.loops.values())
        return max(values, default=0.0)

    def text(self) -> str:
        """Return the report as printed by ``replay``."""
        inputs = ', '.join(f'{k} {v}' for k, v in self.inputs.items()) or 'none'
        lines = [
            f'replay {self.bag}: mechanism {self.mechanism} ({self.machine_source}), '
            f'{self.ticks} ticks, inputs: '
            f'{inputs}, {self.diagnostics} diagnostics',
            'compared: ' + ', '.join(self.compared) + '; absent: '
            + (', '.join(f'{t} ({_OUTPUTS[t]} not compared)' for t in self.absent)
               or 'none'),
            'solver: ' + ', '.join(f'{k} {v}' for k, v in self.params.items()),
            f'{"joint":<27}{"max |d position|":>18}{"max |d velocity|":>18}'
            f'{"max |d acceleration|":>22}',
        ]
        for joint, d in self.joints.items():
            # joint_states (URDF joints) carries no accelerations: '-'.
            acceleration = f'{d["acceleration"]:>22.3e}' if 'acceleration' in d else f'{"-":>22}'
            lines.append(f'{joint:<27}{d["position"]:>18.3e}{d["velocity"]:>18.3e}'
                         f'{acceleration}')
        if self.loops:
            lines.append('loop errors max |d| (m): ' + ', '.join(
                f'{k} {v:.3e}' for k, v in self.loops.items()))
        if self.reassigned:
            lines.append(f'ticks matched with a racing input on the other side of the tick: '
                         f'{self.reassigned}')
        if self.description is not None:
            lines.append('robot_description: ' + (
                f'another robot than the URDF of {self.mechanism}'
                if self.description == math.inf else
                f'max |d| of its numbers {self.description:.3e}'))
        if self.ok:
            lines.append(f'OK: every tick within tolerance {self.tolerance:g} '
                         f'(largest difference {self.max_difference():.3e})')
        elif self.failed_ticks:
            lines.append(f'FAIL: {self.failed_ticks} of {self.ticks} ticks beyond tolerance '
                         f'{self.tolerance:g}; first: {self.first_failure}')
        else:
            lines.append(f'FAIL: the recorded robot_description is not the URDF of '
                         f'{self.mechanism} (tolerance {self.tolerance:g})')
        return '\n'.join(lines)


class _Tick:
    """One recorded tick: time, joint names and values, the matching outputs if recorded."""

    __slots__ = ('time', 'names', 'position', 'velocity', 'acceleration', 'loops', 'values',
                 'diagnostics_time')

    def __init__(self, time: int, names: list[str], position: tuple, velocity: tuple) -> None:
        self.time = time
        self.names = names
        self.position = position
        self.velocity = velocity
        self.acceleration: tuple | None = None
        self.loops: tuple | None = None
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


def _deserialize(data: bytes, cls: Any, topic: str, log_time: int) -> Any:
    """Deserialize a message exactly as the node's subscription does (rclpy)."""
    from rclpy.serialization import deserialize_message
    try:
        return deserialize_message(data, cls)
    except Exception as exc:  # noqa: BLE001 - corrupt bytes raise several kinds
        raise BagError(f'corrupt {topic} message at log time {log_time} ns '
                       f'({exc})') from None


def _stamp(header: Any) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _mcap_storage(path: Path) -> Path | None:
    """Return the MCAP file of a bag (bare file or directory), None for other storage."""
    if path.is_file():
        return path if path.suffix == '.mcap' else None
    meta = path / 'metadata.yaml'
    if not meta.is_file():
        if any(p.suffix in ('.mcap', '.db3') for p in path.iterdir()):
            raise BagError(f'{path}: no metadata.yaml: an unfinished recording (make it '
                           f'complete with `wheel-loader-kinematics reindex {path}`)')
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    import yaml
    loader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
    try:
        info = yaml.load(meta.read_text(encoding='utf-8'),
                         Loader=loader)['rosbag2_bagfile_information']  # noqa: S506
        storage, files = info['storage_identifier'], info['relative_file_paths']
        compression = info.get('compression_mode') or ''
    except Exception as exc:  # noqa: BLE001 - any YAML or structure error
        raise BagError(f'{meta}: not rosbag2 metadata ({type(exc).__name__})') from None
    if storage != 'mcap' or len(files) != 1 or compression:
        return None  # rosbags reads the rest
    return path / str(files[0])


_WANTED = frozenset(('cylinder_command', 'bucket_trajectory', 'valve_command', 'joint_states',
                     'loop_state', 'joint_accelerations', 'diagnostics',
                     'robot_description'))


def _wanted(topic: str) -> bool:
    return topic.rstrip('/').rsplit('/', 1)[-1] in _WANTED


def _refuse_duplicates(path: Path, channels: dict[str, int]) -> None:
    """Raise BagError if a topic the replay reads has several channels (connections)."""
    for topic, count in channels.items():
        if count > 1 and _wanted(topic):
            raise BagError(f'{path}: {topic} is recorded on {count} channels: one topic '
                           'recorded twice (two recorders, or a bag merged from two), so '
                           'its ticks cannot be told apart')


def _read(path: Path) -> tuple[dict[str, str], dict[str, list[tuple[int, bytes]]]]:
    """Return the bag's topic types and the messages (log time, bytes) of the topics used."""
    from wheel_loader_kinematics.bag import mcapfile

    if not path.exists():
        raise BagError(f'{path}: no such file or directory')
    storage = _mcap_storage(path)
    by_topic: dict[str, list[tuple[int, bytes]]] = {}
    if storage is None:
        contents = read_bag(path)
        _refuse_duplicates(path, contents.channels)
        for msg in contents.messages:
            if _wanted(msg.topic):
                by_topic.setdefault(msg.topic, []).append((msg.log_time, msg.data))
        return contents.types, by_topic
    try:
        data = storage.read_bytes()
    except OSError as exc:
        raise BagError(f'{storage}: cannot be read ({exc.strerror})') from None
    if not mcapfile.is_complete(data):
        if data.startswith(mcapfile.MAGIC) or not data:
            raise BagError(f'{storage}: no MCAP footer: an unfinished recording (make it '
                           f'complete with `wheel-loader-kinematics reindex {path}`)')
        raise BagError(f'{storage}: not an MCAP file')
    try:
        found = mcapfile.scan(data, keep=_wanted)
    except mcapfile.McapError as exc:
        raise BagError(f'{storage}: {exc}') from None
    if found.damage:
        raise BagError(f'{storage}: a damaged MCAP file ({found.damage})')
    damage = mcapfile.summary_damage(data)
    if damage:
        raise BagError(f'{storage}: a damaged MCAP file ({damage})')
    channels: dict[str, int] = {}
    for channel in found.channels.values():
        channels[channel.topic] = channels.get(channel.topic, 0) + 1
    _refuse_duplicates(storage, channels)
    schemas = found.schemas
    types = {}
    for cid, channel in found.channels.items():
        schema = schemas.get(channel.schema_id)
        if schema is None:
            raise BagError(f'{storage}: channel {channel.topic} has no schema')
        types[channel.topic] = schema.name
        if cid not in found.skipped:
            by_topic.setdefault(channel.topic, [])
    topic_of = {cid: c.topic for cid, c in found.channels.items()}
    for msg in found.messages:
        by_topic[topic_of[msg.channel_id]].append((msg.log_time, msg.data))
    for items in by_topic.values():
        items.sort(key=lambda item: item[0])
    return types, by_topic


@dataclass
class _Recorded:
    """What the replay needs of a bag: inputs in receive order, the recorded ticks."""

    topics: dict[str, str | None]
    inputs: list[tuple[int, int, Any]]
    counts: dict[str, int]
    ticks: list[_Tick]
    frame_id: str
    diagnostics: int
    #: The recorded joint_states (URDF joints) by stamp; empty if not recorded.
    urdf: dict[int, _Tick] = field(default_factory=dict)
    #: The last recorded robot_description (URDF text); None if not recorded.
    description: str | None = None


def _joint_state_ticks(path: Path, topic: str, items: list[tuple[int, bytes]],
                       cls: Any) -> tuple[dict[int, _Tick], str]:
    """Decode recorded JointStates (all at once when they share a layout)."""
    datas = [d for _, d in items]
    try:
        block = cdr.joint_state_block(datas)
    except cdr.CdrError:
        block = None
    if block is not None:
        names = block.names
        n = len(names)
        if n == 0 or block.arrays[0].shape[1] != n or block.arrays[1].shape[1] != n:
            raise BagError(f'{path}: {topic} messages hold {n} joint names, '
                           f'{block.arrays[0].shape[1]} positions and '
                           f'{block.arrays[1].shape[1]} velocities: not the node output')
        ticks: dict[int, _Tick] = {}
        for stamp, pos, vel in zip(block.stamps, map(tuple, block.arrays[0].tolist()),
                                   map(tuple, block.arrays[1].tolist()), strict=True):
            if stamp not in ticks:
                ticks[stamp] = _Tick(stamp, names, pos, vel)
        return ticks, block.frame_id
    ticks = {}
    frame_id = ''
    for k, (log_time, data) in enumerate(items):
        try:
            js = cdr.joint_state(data)
            stamp, frame, f = js.stamp, js.frame_id, js.fields
        except cdr.CdrError:
            msg = _deserialize(data, cls, topic, log_time)
            stamp, frame = _stamp(msg.header), msg.header.frame_id
            f = {'name': list(msg.name), 'position': list(msg.position),
                 'velocity': list(msg.velocity)}
        n = len(f['name'])
        if n == 0 or len(f['position']) != n or len(f['velocity']) != n:
            raise BagError(f'{path}: {topic} message at log time {log_time} ns holds {n} '
                           f'joint names, {len(f["position"])} positions and '
                           f'{len(f["velocity"])} velocities: not the node output')
        if k == 0:
            frame_id = frame
        if stamp not in ticks:
            ticks[stamp] = _Tick(stamp, f['name'], tuple(f['position']), tuple(f['velocity']))
    return ticks, frame_id


def _add_accelerations(ticks: dict[int, _Tick], topic: str,
                       items: list[tuple[int, bytes]], cls: Any) -> None:
    datas = [d for _, d in items]
    try:
        block = cdr.joint_trajectory_block(datas)
        rows = zip(block.stamps, map(tuple, block.arrays[2].tolist()), strict=True)
    except cdr.CdrError:
        rows = []
        for log_time, data in items:
            try:
                jt = cdr.joint_trajectory(data)
                stamp, accelerations = jt.stamp, jt.fields['accelerations']
            except cdr.CdrError:
                msg = _deserialize(data, cls, topic, log_time)
                stamp = _stamp(msg.header)
                accelerations = [list(p.accelerations) for p in msg.points]
            if accelerations:
                rows.append((stamp, tuple(accelerations[0])))
    for stamp, acc in rows:
        tick = ticks.get(stamp)
        if tick is not None:
            tick.acceleration = acc


def _add_diagnostics(ticks: dict[int, _Tick], topic: str,
                     items: list[tuple[int, bytes]], cls: Any) -> int:
    from wheel_loader_kinematics.ros.messages import DIAGNOSTIC_NAME

    # Diagnostics run on their own timer: each describes the latest tick before it.
    stamps = sorted(ticks)
    count = 0
    read = cdr.DiagnosticReader(DIAGNOSTIC_NAME, _DIAGNOSTIC_KEYS)  # the layouts of this bag
    for log_time, data in items:
        try:
            stamp, values = read(data)
        except cdr.CdrError:
            msg = _deserialize(data, cls, topic, log_time)
            stamp, values = _stamp(msg.header), None
            for st in msg.status:
                if st.name == DIAGNOSTIC_NAME:
                    values = {kv.key: kv.value for kv in st.values}
        index = bisect_right(stamps, stamp) - 1
        if index < 0 or values is None:
            continue
        tick = ticks[stamps[index]]
        if tick.loops is not None:
            continue
        try:
            tick.loops = tuple(float(values[k]) for k in LOOP_ERRORS)
        except (KeyError, ValueError):
            raise BagError(f'diagnostics at stamp {stamp} ns lack the loop errors '
                           f'{", ".join(LOOP_ERRORS)}') from None
        tick.values = values
        tick.diagnostics_time = stamp
        count += 1
    return count


def _load(path: str | os.PathLike[str], namespace: str | None) -> _Recorded:
    """Read, check and decode what the replay needs; raise BagError if unusable."""
    path = Path(path)
    types, by_topic = _read(path)
    valves = [t for t in types if t.rstrip('/').rsplit('/', 1)[-1] == 'valve_command'
              and by_topic.get(t)]
    if valves:  # (an empty channel, the recorder's default topic list, replays)
        raise BagError(f'{path}: {valves[0]} was recorded: the hydraulic mode cannot be '
                       'replayed (the ticks integrate the circuit from state the recording '
                       'does not hold: spools, chamber pressures, plant steps)')
    topics = {name: _find_topic(types, name, namespace) for name in _TYPES}
    js_topic = topics[TOPIC_LOOP_STATE]
    if js_topic is None or not by_topic.get(js_topic):
        present = [t for t in (topics[n] for n in _OUTPUTS) if t and by_topic.get(t)]
        what = 'no loop_state topic' if js_topic is None else f'{js_topic} has no messages'
        raise BagError(f'{path}: {what} (topics: {", ".join(types) or "none"}): '
                       + ('nothing the node publishes to compare' if not present else
                          'no ticks to compare'))
    if topics[TOPIC_CYLINDER_COMMAND] is None and topics[TOPIC_BUCKET_TRAJECTORY] is None:
        raise BagError(f'{path}: neither cylinder_command nor bucket_trajectory was recorded: '
                       'no inputs to replay')
    for name, topic in topics.items():
        if topic is not None and types[topic] != _TYPES[name]:
            raise BagError(f'{path}: {topic} has type {types[topic]}, expected {_TYPES[name]}')
    classes = {name: message_class(msgtype) for name, msgtype in _TYPES.items()}
    inputs = []
    counts = {}
    for kind, name in enumerate(_INPUTS):
        items = by_topic.get(topics[name], []) if topics[name] else []
        counts[name] = len(items)
        inputs += [(t, kind, _deserialize(d, classes[name], topics[name], t))
                   for t, d in items]
    inputs.sort(key=lambda item: item[0])
    ticks, frame_id = _joint_state_ticks(path, js_topic, by_topic[js_topic],
                                         classes[TOPIC_LOOP_STATE])
    urdf: dict[int, _Tick] = {}
    urdf_topic = topics[TOPIC_JOINT_STATES]
    if urdf_topic and by_topic.get(urdf_topic):
        urdf, _ = _joint_state_ticks(path, urdf_topic, by_topic[urdf_topic],
                                     classes[TOPIC_JOINT_STATES])
    acc_topic = topics[TOPIC_JOINT_ACCELERATIONS]
    if acc_topic and by_topic.get(acc_topic):
        _add_accelerations(ticks, acc_topic, by_topic[acc_topic],
                           classes[TOPIC_JOINT_ACCELERATIONS])
    diagnostics = 0
    diag_topic = topics[TOPIC_DIAGNOSTICS]
    if diag_topic and by_topic.get(diag_topic):
        diagnostics = _add_diagnostics(ticks, diag_topic, by_topic[diag_topic],
                                       classes[TOPIC_DIAGNOSTICS])
    description = None
    desc_topic = topics[TOPIC_ROBOT_DESCRIPTION]
    if desc_topic and by_topic.get(desc_topic):
        t, data = by_topic[desc_topic][-1]
        description = _deserialize(data, classes[TOPIC_ROBOT_DESCRIPTION], desc_topic, t).data
    out = {n: t for n, t in topics.items() if n in _OUTPUTS}
    out.update({n: (t if t and by_topic.get(t) else None) for n, t in out.items()})
    topics.update(out)
    return _Recorded(topics, inputs, counts, [ticks[k] for k in sorted(ticks)], frame_id,
                     diagnostics, urdf, description)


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


def _params(recorded: _Recorded, overrides: dict[str, Any]) -> dict[str, Any]:
    """Solver settings: the command line's, else what the recorded data shows."""
    from wheel_loader_kinematics.ros.messages import LOOP_NAMES

    ticks = recorded.ticks
    inferred: dict[str, Any] = {}
    names = ticks[0].names
    if names and names[0].endswith(LOOP_NAMES[0]):
        inferred['joint_prefix'] = names[0][:-len(LOOP_NAMES[0])]
    inferred['frame_id'] = recorded.frame_id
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
        from wheel_loader_kinematics.ros.messages import LOOP_FIELDS

        self.tolerance = tolerance
        self.names = list(joints)
        self.joints = {j: {'position': 0.0, 'velocity': 0.0, 'acceleration': 0.0}
                       for j in joints}
        self.loops = dict.fromkeys(LOOP_ERRORS, 0.0)
        self.position = attrgetter(*(f[1] for f in LOOP_FIELDS))
        self.velocity = attrgetter(*(f[2] for f in LOOP_FIELDS))
        self.acceleration = attrgetter(*(f[3] for f in LOOP_FIELDS))
        self.loop_errors = attrgetter(*LOOP_ERRORS)
        self._state: Any = None
        self._cached: tuple[tuple, tuple, tuple, tuple] = ((), (), (), ())

    def _columns(self, tick: _Tick, state: Any) -> list[tuple[str, tuple, tuple]] | None:
        """Replayed and recorded values side by side (None if the joints differ)."""
        if tick.names is not self.names and tick.names != self.names:
            return None
        pos, vel, acc, loops = self._values(state)
        columns = [('position', pos, tick.position), ('velocity', vel, tick.velocity)]
        if tick.acceleration is not None:
            columns.append(('acceleration', acc, tick.acceleration))
        if tick.loops is not None:
            columns.append(('loops', loops, tick.loops))
        return columns

    def _values(self, state: Any) -> tuple[tuple, tuple, tuple, tuple]:
        """Return the replayed values of a State (cached: held ticks repeat one State)."""
        if state is not self._state:
            self._state = state
            self._cached = (self.position(state), self.velocity(state),
                            self.acceleration(state), self.loop_errors(state))
        return self._cached

    def score(self, tick: _Tick, state: Any) -> float:
        """Largest scaled difference |d| / max(1, |recorded|) of a candidate tick."""
        if tick.names is self.names or tick.names == self.names:
            pos, vel, acc, loops = self._values(state)
            if (pos == tick.position and vel == tick.velocity
                    and (tick.acceleration is None or acc == tick.acceleration)):
                # the usual case: bit-identical joints; loop errors printed to 7 digits
                recorded = tick.loops
                if recorded is None or loops == recorded:
                    return 0.0
                if len(loops) == len(recorded) and max(map(abs, recorded)) <= 1.0:
                    worst = max(map(abs, map(sub, loops, recorded)))  # scale 1 below 1 m
                    return worst if worst == worst else math.inf
        columns = self._columns(tick, state)
        if columns is None:
            return math.inf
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

    def record_urdf_all(self, rows: list[tuple[int, _Tick, Any]], names: list[str],
                        solver: Any) -> dict[int, str]:
        """
        Fold every recorded joint_states into the maxima at once; return the notes by tick.

        ``rows``: (tick index, recorded joint_states, replayed State). The replayed
        values of all the States come
        from one :meth:`~wheel_loader_kinematics.ros.messages.Solver.joint_value_arrays`
        (the same numbers as ``joint_values``), the differences and the tolerance
        test are taken on arrays; a tick's note names its first joint beyond the
        tolerance, positions before velocities.
        """
        import numpy as np

        notes: dict[int, str] = {}
        for k, tick, _ in rows:
            if tick.names != names:
                notes[k] = f'joint_states names differ: recorded {tick.names}, replayed {names}'
        rows = [row for row in rows if row[0] not in notes] if notes else rows
        if not rows:
            return notes
        replayed = solver.joint_value_arrays([state for _, _, state in rows])
        tolerance = self.tolerance
        for what, a_all, b_all in (
                ('position', replayed[0], np.array([t.position for _, t, _ in rows])),
                ('velocity', replayed[1], np.array([t.velocity for _, t, _ in rows]))):
            d_all = np.abs(a_all - b_all)
            for j, name in enumerate(names):
                column = d_all[:, j]
                entry = self.joints.setdefault(name, {'position': 0.0, 'velocity': 0.0})
                worst = math.inf if np.isnan(column).any() else float(column.max())
                if not worst <= entry[what]:
                    entry[what] = worst
            beyond = ~(d_all <= tolerance * np.maximum(1.0, np.abs(b_all)))
            for i in np.flatnonzero(beyond.any(axis=1)).tolist():
                k = rows[i][0]
                if k in notes:  # a position before a velocity
                    continue
                j = int(np.flatnonzero(beyond[i])[0])
                a, b = float(a_all[i, j]), getattr(rows[i][1], what)[j]
                notes[k] = (f'{names[j]} {what}: replayed {a!r}, recorded {b!r} '
                            f'(|d| {abs(a - b):.3e})')
        return notes

    def record(self, tick: _Tick, state: Any) -> str:
        """Fold a chosen candidate into the maxima; return a failure note or ''."""
        pos, vel, acc, loops = self._values(state)
        recorded = tick.loops
        if ((tick.names is self.names or tick.names == self.names) and pos == tick.position
                and vel == tick.velocity
                and (tick.acceleration is None or acc == tick.acceleration)
                and recorded is not None and len(recorded) == len(loops)):
            note = ''  # only the loop errors differ (printed to 7 digits)
            maxima, tolerance = self.loops, self.tolerance
            for key, a, b in zip(LOOP_ERRORS, loops, recorded, strict=True):
                d = abs(a - b)
                if not d <= maxima[key]:
                    maxima[key] = d if d == d else math.inf
                if not note and not d <= tolerance * max(1.0, abs(b)):
                    note = f'{key}: replayed {a!r}, recorded {b!r} m (|d| {d:.3e})'
            return note
        columns = self._columns(tick, state)
        if columns is None:
            return f'joint names differ: recorded {tick.names}, replayed {self.names}'
        note = ''
        for what, replayed, recorded in columns:
            if replayed == recorded:
                continue
            if len(replayed) != len(recorded):
                return f'{what}: {len(recorded)} values recorded, {len(replayed)} replayed'
            keys = LOOP_ERRORS if what == 'loops' else tick.names
            for name, a, b in zip(keys, replayed, recorded, strict=True):
                d = abs(a - b)
                entry = (self.loops if what == 'loops' else self.joints.setdefault(
                    name, {'position': 0.0, 'velocity': 0.0, 'acceleration': 0.0}))
                key = name if what == 'loops' else what
                if not d <= entry[key]:
                    entry[key] = d if d == d else math.inf
                if not note and not d <= self.tolerance * max(1.0, abs(b)):
                    unit = ' m' if what == 'loops' else ''
                    label = name if what == 'loops' else f'{name} {what}'
                    note = f'{label}: replayed {a!r}, recorded {b!r}{unit} (|d| {d:.3e})'
        return note


def _described_ticks(log_time: int, until: int, ticks: list[_Tick], times: list[int],
                     mode: str) -> Iterator[_Tick]:
    """Ticks from ``log_time`` up to ``until`` whose diagnostics report ``mode``, in order."""
    for i in range(bisect_left(times, log_time), len(ticks)):
        tick = ticks[i]
        if tick.time >= until:
            return
        if tick.values is not None and tick.values.get('mode') == mode:
            yield tick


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
    for tick in _described_ticks(log_time, until, ticks, times, 'trajectory'):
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
    for tick in _described_ticks(log_time, until, ticks, times, 'cylinder'):
        age = _float(tick.values.get('input_age'))
        if age is not None and tick.diagnostics_time < until:
            found = tick.diagnostics_time - round(age * 1e9)
    return found


#: Values a Solver replaces but never changes: a copy of the Solver shares them.
_ATOMIC = (type(None), bool, int, float, str)


def _snapshot(solver: Any) -> Any:
    """
    Return a deep copy of a Solver that shares its immutable parts (10x faster).

    Shared: the mechanism, the settings, the machine's frozen Linkage and the
    JointMap built from it at the start (copying those two was 90 % of the copy),
    the joint names and their index (which new settings replace whole), the frozen
    States (also those the solver or its parts hold in a tuple, as the last one
    checked is), the tracker's
    branch and a trajectory's sampler; numbers and strings are taken as they are.
    The rest (counters, the inbox, the tracker, a prepared trajectory) is copied,
    with one memo, as copy.deepcopy does.
    """
    from wheel_loader_kinematics.kinematics.compound import State

    keep = [solver.mech, solver.params]
    keep += [getattr(solver, name, None) for name in ('_linkage', '_joint_map', '_names',
                                                      '_urdf_names', '_index')]
    tracker = getattr(solver, '_tracker', None)
    if tracker is not None:
        keep += [getattr(tracker, 'mech', None), getattr(tracker, 'branch', None)]
    trajectory = getattr(solver, '_trajectory', None)
    if trajectory is not None:
        keep.append(getattr(trajectory, 'sampler', None))
    twin = copy.copy(solver)
    attributes = twin.__dict__
    # The solver's values and those of its parts (the gate's last State checked, the
    # last efforts solved): the States among them held in a tuple.
    held = list(attributes.values())
    held += [item for value in attributes.values() if type(value) is not State
             for item in getattr(value, '__dict__', {}).values()]
    for value in held:
        if type(value) is tuple:
            keep += [item for item in value if type(item) is State]
    memo = {id(x): x for x in keep if x is not None}
    for key, value in attributes.items():
        kind = type(value)
        if kind not in _ATOMIC and kind is not State and id(value) not in memo:
            attributes[key] = _copy(value, memo, State)
    return twin


@functools.cache
def _plain(kind: type) -> bool:
    """Tell whether copy.deepcopy copies instances of ``kind`` attribute by attribute."""
    if (kind in copy._deepcopy_dispatch or kind in copyreg.dispatch_table
            or issubclass(kind, type)):
        return False  # functions, methods, classes, registered reducers: deepcopy's own way
    return all(getattr(kind, name, None) is getattr(object, name, None) for name in (
        '__deepcopy__', '__reduce_ex__', '__reduce__', '__getstate__', '__setstate__',
        '__slots__'))


def _copy(value: Any, memo: dict[int, Any], state: type) -> Any:
    """
    Return copy.deepcopy(value, memo) the quick way for dicts, lists and plain objects.

    A dict or list of numbers and strings is copied whole (a tuple of them, or of
    States, is itself); a plain object (no copy hooks, no slots: a counter, the
    tracker) attribute by attribute, as deepcopy copies it, without its generic
    reduce step; an immutable State is shared; anything else goes to
    copy.deepcopy. The memo keeps an object met twice one copy, as in deepcopy.
    """
    kind = type(value)
    if kind in _ATOMIC or kind is state:
        return value
    found = memo.get(id(value))
    if found is not None:
        return found
    atomic = _ATOMIC
    if kind is tuple and all(type(item) in atomic or type(item) is state for item in value):
        return value  # as deepcopy returns a tuple whose items all copy to themselves
    if kind is dict:
        if all(type(k) in atomic and type(v) in atomic for k, v in value.items()):
            out: Any = value.copy()
        else:
            out = {}
            memo[id(value)] = out
            for key, item in value.items():
                out[_copy(key, memo, state)] = _copy(item, memo, state)
    elif kind is list:
        if all(type(item) in atomic for item in value):
            out = value.copy()
        else:
            out = []
            memo[id(value)] = out
            out.extend(_copy(item, memo, state) for item in value)
    elif _plain(kind) and hasattr(value, '__dict__'):
        out = object.__new__(kind)
        memo[id(value)] = out
        out.__dict__.update({k: _copy(v, memo, state) for k, v in value.__dict__.items()})
    else:
        return copy.deepcopy(value, memo)
    memo[id(value)] = out
    copy._keep_alive(value, memo)  # as deepcopy does, so that no id in the memo is reused
    return out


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
        #: Each input's receive time at the node (ns), found once: a race tries it again.
        self._receive: dict[int, int] = {}

    def receive_ns(self, index: int) -> int:
        """Return when the node received input ``index`` (from the diagnostics)."""
        found = self._receive.get(index)
        if found is None:
            log_time, kind, msg = self.inputs[index]
            nxt = index + 1
            until = self.inputs[nxt][0] if nxt < len(self.inputs) else 2**63
            if kind == 0:
                found = _cylinder_receive_ns(log_time, until, self.ticks, self.times)
            else:
                found = _trajectory_receive_ns(msg, log_time, until, self.ticks, self.times,
                                               self.time_scale)
            self._receive[index] = found
        return found

    def apply_until(self, count: int) -> None:
        """Apply the inputs up to index ``count`` (exclusive)."""
        while self.applied < count:
            _, kind, msg = self.inputs[self.applied]
            if kind == 0:
                self.solver.on_cylinder_command(msg, self.receive_ns(self.applied))
            else:
                self.solver.on_bucket_trajectory(msg, self.receive_ns(self.applied))
            self.applied += 1

    def _evaluate(self, tick: _Tick, score: Any) -> tuple[float, Any, float]:
        state = self.solver.advance(tick.time)
        value = score(tick, state)
        return value, state, value

    def best(self, tick: _Tick, nominal: int, latest: int, score: Any,
             tolerance: float) -> tuple[bool, Any, Any]:
        """
        Return (reassigned, score, state) of the tick as the node most likely ran it.

        Inputs before ``nominal`` were received (by the recorder) before the tick, those
        before ``latest`` within the race window after it. The nominal assignment wins
        if it matches within the tolerance; else the matching one nearest to it (the
        node may have lagged any number of inputs behind the recorder, back to what the
        previous tick showed, or received inputs up to the window earlier; of two as
        near, the one with fewer inputs); else the nominal one is kept and reported.

        The fewer inputs are tried first, from a copy taken before the racing inputs:
        they are few (back to the previous tick), and a match among them bounds how
        many more inputs are worth trying (the usual race, the node one input behind
        the recorder, tries none). Each assignment is evaluated on the same sequence
        of solver calls whichever side is tried first, and the solver goes on from the
        same calls, so the order changes no value.
        """
        floor = self.applied
        nominal = max(nominal, floor)
        latest = max(latest, nominal)
        before = _snapshot(self.solver) if floor < nominal else None
        self.apply_until(nominal)
        result = self._evaluate(tick, score)
        if result[2] <= tolerance:
            return False, result[0], result[1]
        tried = {nominal: result}
        quicker = self.solver  # nominal inputs applied, the tick evaluated
        limit = latest
        if before is not None:  # the node was slower than the recorder
            self._restore(before, floor)
            for count in range(floor, nominal):
                self.apply_until(count)
                tried[count] = self._evaluate(tick, score)
            slower = [c for c in range(floor, nominal) if tried[c][2] <= tolerance]
            if slower:  # only a nearer assignment can win: max(slower) wins ties
                limit = min(latest, 2 * nominal - max(slower) - 1)
            # the solver goes on from these calls, whatever the choice (as it did when
            # the quicker side was tried first)
            slower_solver, slower_applied = self.solver, self.applied
        at_nominal = _snapshot(quicker) if before is None and nominal < limit else None
        self.solver, self.applied = quicker, nominal
        while self.applied < limit:  # the node was quicker than the recorder
            self.apply_until(self.applied + 1)
            tried[self.applied] = self._evaluate(tick, score)
            if tried[self.applied][2] <= tolerance:
                break
        matches = [c for c in tried if tried[c][2] <= tolerance]
        choice = min(matches, key=lambda c: (abs(c - nominal), c)) if matches else nominal
        if before is not None:
            self.solver, self.applied = slower_solver, slower_applied
            if choice < self.applied:
                self._restore(before, floor)
        elif choice < self.applied:  # choice is nominal: back to its evaluated state
            self.solver, self.applied = at_nominal, nominal
        self.apply_until(choice)
        return choice != nominal, tried[choice][0], tried[choice][1]

    def _restore(self, snapshot: Any, applied: int) -> None:
        self.solver = _snapshot(snapshot)
        self.applied = applied


def recorded_machine(description: str, prefix: str = '',
                     tolerance: float = DEFAULT_TOLERANCE) -> str | None:
    """
    Return the built-in machine whose URDF a recorded robot_description is, or None.

    The URDF of each built-in (with the node's ``joint_prefix``) is compared number
    by number (:func:`~wheel_loader_kinematics.ros.urdf.description_difference`): the same
    structure and every number within ``tolerance``.
    """
    from wheel_loader_kinematics.descriptions import builtin_names

    for name in builtin_names():
        if _description_difference(description, _builtin_urdf(name, prefix)) <= tolerance:
            return name
    return None


@functools.lru_cache(maxsize=16)
def _description_difference(recorded: str, urdf: str) -> float:
    """
    Return urdf.description_difference of two texts, found once per pair of texts.

    A replay compares the recorded robot_description with the URDF of the machine it
    names and then with the replayed one's, the same pair (and many bags of one
    machine record the same text).
    """
    from wheel_loader_kinematics.ros.urdf import description_difference

    return description_difference(recorded, urdf)


@functools.cache
def _builtin_urdf(name: str, prefix: str) -> str:
    """Return the URDF of a built-in machine, built once per process (many bags replayed)."""
    from wheel_loader_kinematics.ros.urdf import robot_description

    return robot_description(name, prefix)


def _machine_urdf(mech: Any, name: str | None, prefix: str) -> str:
    """
    Return the URDF of the replayed machine, with its description's hydraulics if known.

    The description is the ``--mechanism`` given (a name or a file), else the
    built-in of the machine's name where it is that machine; a Linkage of no
    known description gets its own URDF alone.
    """
    from wheel_loader_kinematics.descriptions import builtin_names, load_linkage
    from wheel_loader_kinematics.ros.urdf import robot_description, urdf_xml

    if name is not None:
        return robot_description(name, prefix)
    if mech.name in builtin_names() and load_linkage(mech.name) == mech:
        return _builtin_urdf(mech.name, prefix)
    return urdf_xml(mech, prefix)


def _robot_name(description: str) -> str | None:
    from xml.etree import ElementTree as ET  # noqa: N817 - the usual name
    try:
        return ET.fromstring(description).get('name')
    except ET.ParseError:
        return None


def _machine(path: Any, description: str | None, name: str | None, given: Any,
             prefix: str, tolerance: float) -> tuple[Any, str]:
    """
    Return the Linkage to replay with and where it came from; BagError if they disagree.

    ``given`` is the Linkage asked for (None: the bag's), ``name`` the name it was
    asked for by, if any.
    """
    from wheel_loader_kinematics.descriptions import builtin_names, load_linkage

    found = recorded_machine(description, prefix, tolerance) if description else None
    if given is not None:
        if found is not None and name in builtin_names() and name != found:
            raise BagError(f'{path} was recorded from {found} (its robot_description), not '
                           f'from {name} (--mechanism): leave --mechanism out or give {found}')
        return given, 'given'
    if description is None:
        return (load_linkage(DEFAULT_MECHANISM),
                "the node's default: the bag has no robot_description")
    if found is not None:
        return load_linkage(found), "the bag's robot_description"
    robot = _robot_name(description)
    if robot in builtin_names():  # its name, not its numbers: the replay says how it differs
        return load_linkage(robot), "named by the bag's robot_description"
    raise BagError(f'{path}: the recorded robot_description is robot {robot!r}, none of the '
                   f'built-in machines ({", ".join(builtin_names())}): give its description '
                   'with --mechanism FILE.yaml')


def replay(path: str | os.PathLike[str], mechanism: Any = None,
           tolerance: float = DEFAULT_TOLERANCE, *, namespace: str | None = None,
           race_window: float = DEFAULT_RACE_WINDOW,
           params: dict[str, Any] | None = None) -> ReplayReport:
    """
    Replay a bag offline through messages.Solver and compare with its recorded outputs.

    ``mechanism`` is a Linkage (``Machine.linkage``), a built-in name or a YAML
    path; None: the machine the bag's robot_description names (li2015 if none was
    recorded). ``params`` overrides solver settings. Raises BagError for a bag that
    cannot be replayed or a built-in ``mechanism`` that is not the bag's machine (and
    MechanismError for a bad mechanism).
    """
    from wheel_loader_kinematics.descriptions import load_linkage
    from wheel_loader_kinematics.loader.geometry import require_linkage

    name = mechanism if isinstance(mechanism, str) else None
    mech = None if mechanism is None else load_linkage(mechanism) \
        if isinstance(mechanism, (str, os.PathLike)) \
        else require_linkage(mechanism)  # a bad one refused before the bag is read
    paused = gc.isenabled()
    gc.disable()  # the replay makes many small objects and keeps them: no cycles to find
    try:
        return _replay(path, name, mech, tolerance, namespace, race_window, params or {})
    finally:
        if paused:
            gc.enable()


def _replay(path: str | os.PathLike[str], name: str | None, mech: Any, tolerance: float,
            namespace: str | None, race_window: float,
            params: dict[str, Any]) -> ReplayReport:
    from wheel_loader_kinematics.ros.messages import LOOP_NAMES, Solver, SolverParams, URDF_JOINTS

    recorded = _load(path, namespace)
    ticks = recorded.ticks
    settings = _params(recorded, params)
    mech, source = _machine(path, recorded.description, name, mech,
                            settings.get('joint_prefix', ''), tolerance)
    try:
        solver_params = SolverParams(**settings)
        solver = Solver(mech, solver_params)
    except (TypeError, ValueError) as exc:
        raise BagError(f'unusable solver settings {settings}: {exc}') from None

    inputs = recorded.inputs
    times = [t.time for t in ticks]
    topics = recorded.topics
    report = ReplayReport(str(path), mech.name, tolerance, source, ticks=len(ticks),
                          inputs=dict(recorded.counts), diagnostics=recorded.diagnostics,
                          params=settings,
                          compared=[topics[n] for n in _OUTPUTS if topics[n]],
                          absent=[n for n in _OUTPUTS if not topics[n]])
    compare = _Comparison([solver_params.joint_prefix + n for n in LOOP_NAMES], tolerance)
    urdf_names = [solver_params.joint_prefix + n for n in URDF_JOINTS]
    for joint in urdf_names if recorded.urdf else ():
        compare.joints[joint] = {'position': 0.0, 'velocity': 0.0}
    if report.absent and TOPIC_DIAGNOSTICS in report.absent:
        compare.loops = {}

    feeder = _Feeder(solver, inputs, ticks, solver_params.time_scale)
    window = race_window * 1e9
    input_times = [item[0] for item in inputs]
    notes: dict[int, str] = {}  # tick index -> what failed
    urdf_rows: list[tuple[int, _Tick, Any]] = []  # the ticks with a recorded joint_states
    for k, tick in enumerate(ticks):
        nominal = bisect_left(input_times, tick.time)
        reassigned = False
        if nominal <= feeder.applied:  # no new input: the tick as the node ran it, if it fits
            state = feeder.solver.advance(tick.time)
            score = compare.score(tick, state)
        if nominal > feeder.applied or score > tolerance:
            latest = bisect_left(input_times, tick.time + window)
            reassigned, score, state = feeder.best(tick, nominal, latest, compare.score,
                                                   tolerance)
        report.reassigned += reassigned
        note = compare.record(tick, state) if score != 0.0 else ''  # 0: bit-identical
        if note:
            notes[k] = note
        urdf = recorded.urdf.get(tick.time)
        if urdf is not None:
            urdf_rows.append((k, urdf, state))
    # joint_states: every tick at once, a tick's loop_state note first
    for k, note in compare.record_urdf_all(urdf_rows, urdf_names, feeder.solver).items():
        notes.setdefault(k, note)
    report.failed_ticks = len(notes)
    if notes:
        k = min(notes)
        report.first_failure = f'tick {k} (t = {(ticks[k].time - times[0]) * 1e-9:.3f} s ' \
                               f'after the first): {notes[k]}'
    report.joints = compare.joints
    report.loops = compare.loops
    if recorded.description is not None:
        report.description = _description_difference(
            recorded.description, _machine_urdf(mech, name, solver_params.joint_prefix))
    return report


# ----------------------------------------------------------------------------
# Many bags.

@dataclass(frozen=True)
class ReplayOptions:
    """The settings every bag of a run is replayed with (picklable for workers)."""

    mechanism: str | None = None
    tolerance: float = DEFAULT_TOLERANCE
    namespace: str | None = None
    race_window: float = DEFAULT_RACE_WINDOW
    time_scale: float | None = None


@dataclass(frozen=True)
class BagOutcome:
    """One bag's line of the summary: ticks, largest difference, verdict and why."""

    bag: str
    verdict: str  # 'OK', 'FAIL' or 'UNUSABLE'
    ticks: int | None = None
    max_difference: float | None = None
    detail: str = ''
    seconds: float = 0.0

    @property
    def code(self) -> int:
        """Exit status of this bag alone: 0 OK, 1 beyond tolerance, 2 unusable."""
        return {'OK': 0, 'FAIL': 1}.get(self.verdict, 2)


def check_bag(bag: str, options: ReplayOptions) -> BagOutcome:
    """Replay one bag; never raises (an unusable bag or mechanism is its verdict)."""
    from wheel_loader_kinematics.kinematics.mechanism import MechanismError

    start = time.perf_counter()
    try:
        report = replay(bag, options.mechanism, options.tolerance,
                        namespace=options.namespace, race_window=options.race_window,
                        params={'time_scale': options.time_scale})
    except BagError as exc:
        return BagOutcome(bag, 'UNUSABLE', detail=str(exc),
                          seconds=time.perf_counter() - start)
    except (MechanismError, OSError) as exc:
        return BagOutcome(bag, 'UNUSABLE', detail=f'mechanism {options.mechanism!r}: {exc}',
                          seconds=time.perf_counter() - start)
    except Exception as exc:  # noqa: BLE001 - one bag never stops the others
        return BagOutcome(bag, 'UNUSABLE', detail=f'{type(exc).__name__}: {exc}',
                          seconds=time.perf_counter() - start)
    detail = ''
    if report.absent:
        detail = 'not compared: ' + ', '.join(report.absent)
    if not report.ok:
        detail = f'{report.failed_ticks} ticks beyond tolerance; first: {report.first_failure}'
    return BagOutcome(bag, 'OK' if report.ok else 'FAIL', report.ticks,
                      report.max_difference(), detail, time.perf_counter() - start)


def _is_bag_dir(path: Path) -> bool:
    """Tell a bag directory (metadata.yaml, or unfinished: DIR/DIR*.mcap) from a folder."""
    return (path / 'metadata.yaml').is_file() or any(
        p.suffix in ('.mcap', '.db3') and p.stem.startswith(path.name) and p.is_file()
        for p in path.iterdir())


def _expand(path: Path) -> list[Path]:
    if path.is_dir() and not _is_bag_dir(path):
        found = []
        for child in sorted(path.iterdir()):
            if child.is_dir() or child.suffix in ('.mcap', '.db3'):
                found += _expand(child)
        return found
    return [path]


def find_bags(patterns: Sequence[str]) -> list[str]:
    """
    Return the bags named by paths, directories and globs, in order, each once.

    A directory that is not itself a bag (no metadata.yaml, no storage file named
    after it) stands for every bag below it: bag directories and bare .mcap or
    .db3 files. A missing path is kept (its replay says so); a
    glob that matches nothing raises BagError.
    """
    bags: list[str] = []
    for pattern in patterns:
        if Path(pattern).exists() or not glob.has_magic(pattern):
            matches = [pattern]
        else:
            matches = sorted(glob.glob(pattern, recursive=True))
            if not matches:
                raise BagError(f'{pattern!r} matches no file or directory')
        for match in matches:
            expanded = _expand(Path(match)) if Path(match).exists() else [Path(match)]
            if not expanded:
                raise BagError(f'{match}: a directory without bags')
            bags += [str(p) for p in expanded]
    return list(dict.fromkeys(bags))


def replay_many(bags: Sequence[str], options: ReplayOptions, *, jobs: int = 1,
                scheduler: str | None = None) -> list[BagOutcome]:
    """
    Check every bag; return the outcomes in the order of ``bags``.

    ``jobs`` > 1 runs that many local processes; ``scheduler`` (a Dask distributed
    scheduler address, e.g. ``tcp://10.0.0.5:8786``) sends each bag to the cluster's
    workers (joined as :class:`~wheel_loader_kinematics.cluster.DaskCluster`
    joins it), which must be able to read the bag paths and have this package
    installed; a bag whose task fails is UNUSABLE, the others are still
    checked. Raises BagError if the scheduler cannot be reached.
    """
    if scheduler is not None:
        from wheel_loader_kinematics.cluster import DaskCluster

        try:
            cluster = DaskCluster(scheduler=scheduler)
        except ImportError:
            raise BagError('--scheduler needs the distributed package') from None
        except ValueError as exc:
            raise BagError(str(exc)) from None
        with cluster:
            futures = cluster.client.map(check_bag, [os.path.abspath(b) for b in bags],
                                         options=options, pure=False)
            outcomes = []
            for bag, future in zip(bags, futures, strict=True):
                try:
                    outcome = future.result()
                    outcomes.append(BagOutcome(bag, outcome.verdict, outcome.ticks,
                                               outcome.max_difference, outcome.detail,
                                               outcome.seconds))
                except Exception as exc:  # noqa: BLE001 - a lost worker, a cancelled task
                    outcomes.append(BagOutcome(bag, 'UNUSABLE',
                                               detail=f'worker failed: {exc}'))
            return outcomes
    if jobs <= 1 or len(bags) <= 1:
        return [check_bag(bag, options) for bag in bags]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(check_bag, bags, [options] * len(bags)))


def summary_table(outcomes: Sequence[BagOutcome]) -> str:
    """Return the summary: one line per bag (bag, ticks, largest difference, verdict)."""
    width = max([len('bag')] + [len(o.bag) for o in outcomes])
    lines = [f'{"bag":<{width}}  {"ticks":>7}  {"largest difference":>18}  verdict']
    for o in outcomes:
        ticks = '-' if o.ticks is None else str(o.ticks)
        diff = '-' if o.max_difference is None else f'{o.max_difference:.3e}'
        verdict = o.verdict + (f': {o.detail}' if o.detail else '')
        lines.append(f'{o.bag:<{width}}  {ticks:>7}  {diff:>18}  {verdict}')
    counts = {v: sum(o.verdict == v for o in outcomes) for v in ('OK', 'FAIL', 'UNUSABLE')}
    lines.append(f'{len(outcomes)} bags: {counts["OK"]} OK, {counts["FAIL"]} failed, '
                 f'{counts["UNUSABLE"]} unusable')
    return '\n'.join(lines)


def junit_xml(outcomes: Sequence[BagOutcome]) -> str:
    """Return a JUnit XML report: one testcase per bag, a failure or an error if not OK."""
    from xml.etree import ElementTree as ET

    failures = sum(o.verdict == 'FAIL' for o in outcomes)
    errors = sum(o.verdict == 'UNUSABLE' for o in outcomes)
    total = sum(o.seconds for o in outcomes)
    suites = ET.Element('testsuites', tests=str(len(outcomes)), failures=str(failures),
                        errors=str(errors), time=f'{total:.3f}')
    suite = ET.SubElement(suites, 'testsuite', name='wheel-loader-kinematics replay',
                          tests=str(len(outcomes)), failures=str(failures),
                          errors=str(errors), time=f'{total:.3f}')
    for o in outcomes:
        case = ET.SubElement(suite, 'testcase', classname='replay', name=o.bag,
                             time=f'{o.seconds:.3f}')
        if o.verdict == 'FAIL':
            ET.SubElement(case, 'failure', message=o.detail, type='beyond_tolerance').text = (
                f'largest difference {o.max_difference:.3e} over {o.ticks} ticks')
        elif o.verdict == 'UNUSABLE':
            ET.SubElement(case, 'error', message=o.detail, type='unusable_bag')
        else:
            ET.SubElement(case, 'system-out').text = (
                f'{o.ticks} ticks, largest difference {o.max_difference:.3e}'
                + (f'; {o.detail}' if o.detail else ''))
    ET.indent(suites)
    return ET.tostring(suites, encoding='unicode', xml_declaration=True) + '\n'


def _parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog='wheel-loader-kinematics replay',
        description="Replay recorded bags offline through the node's per-tick solver and "
                    'compare every tick with the recorded outputs. Exit 0 within tolerance, '
                    '1 beyond it, 2 unusable bag or arguments.')
    parser.add_argument('bags', nargs='+', metavar='BAG',
                        help='bag directory, .mcap or .db3 file, a directory of bags, or a '
                             'glob (quoted); several are checked one by one')
    parser.add_argument('--tolerance', type=float, default=DEFAULT_TOLERANCE,
                        help='relative tolerance: |d| <= T * max(1, |recorded|) '
                             f'(default {DEFAULT_TOLERANCE:g})')
    parser.add_argument('--mechanism', default=None,
                        help="built-in mechanism name or YAML file (default: the bag's "
                             "robot_description names the machine; without one the node's "
                             f'default, {DEFAULT_MECHANISM})')
    parser.add_argument('--namespace', default=None,
                        help='namespace of the recorded topics (default: found in the bag)')
    parser.add_argument('--time-scale', type=float, default=None,
                        help="the node's time_scale (default: from the bag)")
    parser.add_argument('--race-window', type=float, default=DEFAULT_RACE_WINDOW,
                        metavar='SEC', help='how much earlier than the recorder the node may '
                                            'have received an input (default '
                                            f'{DEFAULT_RACE_WINDOW:g})')
    parser.add_argument('--jobs', type=int, default=1, metavar='N',
                        help='check the bags in N local processes (default 1)')
    parser.add_argument('--scheduler', default=None, metavar='ADDRESS',
                        help='send the bags to the Dask distributed scheduler at ADDRESS '
                             '(e.g. tcp://10.0.0.5:8786) instead')
    parser.add_argument('--junit', default=None, metavar='FILE',
                        help='write a JUnit XML report (one test case per bag) to FILE')
    return parser


def replay_main(argv: Sequence[str] | None = None) -> int:
    """Run ``wheel-loader-kinematics replay``; return 0 match, 1 mismatch, 2 unusable input."""
    from wheel_loader_kinematics.kinematics.mechanism import MechanismError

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
    if args.jobs < 1:
        print('replay: --jobs must be at least 1', file=sys.stderr)
        return 2
    if args.scheduler is not None and args.jobs != 1:
        print('replay: --jobs and --scheduler exclude each other', file=sys.stderr)
        return 2
    try:
        bags = find_bags(args.bags)
    except BagError as exc:
        print(f'replay: error: {exc}', file=sys.stderr)
        return 2
    options = ReplayOptions(args.mechanism, args.tolerance, args.namespace, args.race_window,
                            args.time_scale)
    if len(bags) == 1 and args.scheduler is None:
        start = time.perf_counter()
        try:
            report = replay(bags[0], args.mechanism, args.tolerance,
                            namespace=args.namespace, race_window=args.race_window,
                            params={'time_scale': args.time_scale})
        except BagError as exc:
            outcomes = [BagOutcome(bags[0], 'UNUSABLE', detail=str(exc))]
            print(f'replay: error: {exc}', file=sys.stderr)
        except (MechanismError, OSError) as exc:
            outcomes = [BagOutcome(bags[0], 'UNUSABLE',
                                   detail=f'mechanism {args.mechanism!r}: {exc}')]
            print(f'replay: error: mechanism {args.mechanism!r}: {exc}', file=sys.stderr)
        else:
            print(report.text())
            outcomes = [BagOutcome(bags[0], 'OK' if report.ok else 'FAIL', report.ticks,
                                   report.max_difference(), report.first_failure,
                                   time.perf_counter() - start)]
    else:
        try:
            outcomes = replay_many(bags, options, jobs=args.jobs, scheduler=args.scheduler)
        except BagError as exc:
            print(f'replay: error: {exc}', file=sys.stderr)
            return 2
        print(summary_table(outcomes))
    if args.junit:
        try:
            Path(args.junit).write_text(junit_xml(outcomes), encoding='utf-8')
        except OSError as exc:
            print(f'replay: error: cannot write {args.junit}: {exc.strerror}', file=sys.stderr)
            return 2
    return max(o.code for o in outcomes)
