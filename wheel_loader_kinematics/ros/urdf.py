"""
The front end as a ROS robot model: a URDF generated from the hinge points.

Links: ``base_link`` (the front frame, origin at the machine-frame origin),
``lift_arm``, ``bellcrank``, ``link``, ``bucket``, the barrel and rod of
each cylinder, and a fixed frame at every pin (``pin_A`` ... ``pin_O5``)
and at ``bucket_tip``.  Every link frame is parallel to ``base_link`` at the
layout (the description's assembled pose, ``compound.initial_state``) and
has its origin at the pin of its joint, so every joint value is zero at the
layout.

A URDF is a tree; the three vector loops of Li, Liu & Frimpong (2015),
Eq. 3, are closed chains.  The spanning tree keeps the joints at A (lift
arm on the frame), F (bellcrank on the lift arm), G (link on the
bellcrank), O5 (bucket on the lift arm), B and D (cylinder barrels) and the
two rods' slides, and cuts each loop at one pin (:data:`CUT_PINS`): loop 1
at C (lift-cylinder rod / lift arm), loop 2 at E (bucket-cylinder rod /
bellcrank), loop 3 at H (link / bucket).  A cut pin has a frame on each
side (``pin_C`` on the lift arm, ``pin_C_lift_cylinder_rod`` on the rod,
...); :func:`joint_positions` gives joint values that close them.

The linkage lies in the x-z plane of REP 103 (x forward, z up): an angle
counter-clockwise from +x toward +z (the paper's convention) is a rotation
about -y, so every revolute axis is (0, -1, 0).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass, replace
import math
from pathlib import Path
import sys
from typing import Any
import xml.etree.ElementTree as ET

import numpy as np
from wheel_loader_kinematics.descriptions import builtin_names, load_machine
from wheel_loader_kinematics.hydraulics.circuit import Circuit
from wheel_loader_kinematics.kinematics.compound import (
    BRANCH_BAND,
    closes,
    forward,
    initial_state,
    KinematicsError,
    State,
)
from wheel_loader_kinematics.kinematics.mechanism import MechanismError
from wheel_loader_kinematics.loader.geometry import pin_positions
from wheel_loader_kinematics.loader.hinge import Linkage
from wheel_loader_kinematics.loader.joints import (
    body_angles,
    joint_positions,
    JointMap,
    JOINTS,
    parent_of,
)
from wheel_loader_kinematics.names import DEFAULT_MECHANISM
from wheel_loader_kinematics.subcommand import ArgumentParser, write_atomically

__all__ = [
    'CUT_PINS',
    'Drive',
    'drive_of',
    'inertia_tensor',
    'JOINTS',
    'PIN_FRAMES',
    'RobotModel',
    'description_difference',
    'joint_positions',
    'load_model_inputs',
    'main',
    'model_xml',
    'robot_description',
    'robot_model',
    'urdf_xml',
    'xacro_macro',
]

#: Axis of every revolute joint: counter-clockwise in the x-z plane (REP 103).
REVOLUTE_AXIS = (0.0, -1.0, 0.0)

#: Where each loop is cut: pin -> (loop, link of the frame ``pin_X``, link of the other side).
CUT_PINS: dict[str, tuple[str, str, str]] = {
    'C': ('loop 1 (lift slider-crank)', 'lift_arm', 'lift_cylinder_rod'),
    'E': ('loop 2 (bucket-cylinder slider-crank)', 'bellcrank', 'bucket_cylinder_rod'),
    'H': ('loop 3 (four-bar on the lift arm)', 'bucket', 'link'),
}

#: Fixed frames: frame -> (link it is fixed to, point).  The bucket-cylinder
#: base D is on the lift arm when the description says ``base: lift_arm``.
PIN_FRAMES: dict[str, tuple[str, str]] = {
    'pin_A': ('base_link', 'A'), 'pin_B': ('base_link', 'B'), 'pin_D': ('base_link', 'D'),
    'pin_C': ('lift_arm', 'C'), 'pin_F': ('lift_arm', 'F'), 'pin_O5': ('lift_arm', 'O5'),
    'pin_E': ('bellcrank', 'E'), 'pin_G': ('bellcrank', 'G'), 'pin_H': ('bucket', 'H'),
    'pin_C_lift_cylinder_rod': ('lift_cylinder_rod', 'C'),
    'pin_E_bucket_cylinder_rod': ('bucket_cylinder_rod', 'E'),
    'pin_H_link': ('link', 'H'),
    'bucket_tip': ('bucket', 'T'),
}

#: Visual sizes (m): plate height in the linkage plane and thickness across it.
PLATE_HEIGHT = 0.10
PLATE_THICKNESS = 0.08
BUCKET_PLATE = 0.025
#: Bucket width when the description gives none (li2015), m.
DEFAULT_BUCKET_WIDTH = 1.0
#: Cylinder diameters when the description gives none (bore, rod), m.
DEFAULT_BORE, DEFAULT_ROD = 0.12, 0.06
#: Margin added to the sampled range of each revolute joint, rad.
LIMIT_MARGIN = math.radians(1.0)
#: Samples per stroke for the revolute limits (the validation grid of hinge.py).
LIMIT_SAMPLES = 41

_MATERIALS = {
    'frame': (0.35, 0.35, 0.35, 1.0), 'arm': (0.95, 0.70, 0.05, 1.0),
    'bucket': (0.25, 0.25, 0.25, 1.0), 'barrel': (0.15, 0.30, 0.60, 1.0),
    'rod': (0.80, 0.80, 0.82, 1.0),
}

Pair = tuple[float, float]


@dataclass(frozen=True)
class Shape:
    """
    One visual and collision primitive of a link, in the link frame.

    ``kind`` is ``box`` (``size`` = x, y, z extents, x along the segment) or
    ``cylinder`` (``size`` = radius, length, 0; axis along the segment);
    ``xyz`` its centre, ``pitch`` the rotation about y of its origin.
    """

    kind: str
    xyz: tuple[float, float, float]
    pitch: float
    size: tuple[float, float, float]
    material: str


@dataclass(frozen=True)
class Inertial:
    """
    Mass (kg), centre of mass in the link frame (m), inertia tensor at it (kg m^2).

    ``inertia`` is (ixx, ixy, ixz, iyy, iyz, izz), :func:`inertia_tensor`;
    iyy (about the revolute axes) is the description's planar ``inertia``.
    """

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Link:
    """A URDF link: its shapes and, where the description gives masses, its inertial."""

    name: str
    shapes: tuple[Shape, ...] = ()
    inertial: Inertial | None = None


@dataclass(frozen=True)
class Joint:
    """
    A URDF joint; ``xyz`` the child frame's origin in the parent frame (m).

    ``lower``/``upper`` in rad or m, ``effort`` in N m or N, ``velocity``
    in rad/s or m/s (:func:`_limits`).
    """

    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    axis: tuple[float, float, float] = REVOLUTE_AXIS
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0
    velocity: float = 0.0


@dataclass(frozen=True)
class RobotModel:
    """The robot model of one Linkage: links, joints and the pins where loops are cut."""

    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    comment: str


# --------------------------------------------------------------------------
# Joint values


def _layout(linkage: Linkage) -> State:
    return initial_state(linkage.mechanism)


@dataclass(frozen=True)
class Drive:
    """
    What moves the cylinders: each one's top speed (m/s) and largest push (N).

    With a ``hydraulics:`` section, the pump's whole delivered flow Q into
    one cylinder's piston side: ``speed = Q / piston_area`` (the extending
    speed, the slower way: the annulus is smaller), and the main relief on
    the piston area: ``force = p_relief * piston_area``; so ``speed * force
    = p_relief * Q`` for both, the circuit's corner power.  Without one
    (li2015: no pump, bores or relief), the declared
    :data:`NO_FLOW_CYLINDER_SPEED` and :data:`NO_DATA_RELIEF_PRESSURE` on the
    drawn cylinders (:data:`DEFAULT_BORE` where the description gives none).
    ``source`` says which, for the URDF's comment.
    """

    lift_speed: float
    bucket_speed: float
    lift_force: float
    bucket_force: float
    source: str


#: Top speed (m/s) of a cylinder of a description without pump data (li2015): the
#: node's default bound ``max_cylinder_speed``, the fastest rate it accepts.
NO_FLOW_CYLINDER_SPEED = 2.0
#: Relief pressure (Pa) declared for a description without one (li2015): the main
#: relief of the built-in 5-t class (data/loader_5t.yaml), 18 MPa.
NO_DATA_RELIEF_PRESSURE = 18.0e6


def drive_of(linkage: Linkage, circuit: Circuit | None = None) -> Drive:
    """Return the cylinders' top speeds and largest pushes (see :class:`Drive`)."""
    lift, bucket = linkage.cylinders()

    def area(cyl: Any) -> float:
        bore = cyl.bore if cyl.bore > 0.0 else DEFAULT_BORE
        return float(cyl.count * math.pi * bore ** 2 / 4.0)

    if circuit is not None:
        flow, relief = circuit.pump.flow, circuit.relief.pressure
        return Drive(flow / area(lift), flow / area(bucket), relief * area(lift),
                     relief * area(bucket),
                     f'pump flow {flow:.6g} m3/s into the piston side, relief {relief:.6g} Pa')
    relief = linkage.relief_pressure or NO_DATA_RELIEF_PRESSURE
    return Drive(NO_FLOW_CYLINDER_SPEED, NO_FLOW_CYLINDER_SPEED, relief * area(lift),
                 relief * area(bucket),
                 f'no pump data: declared cylinder speed {NO_FLOW_CYLINDER_SPEED:g} m/s, '
                 f'relief {relief:.6g} Pa' + ('' if linkage.relief_pressure else ' (declared)'))


def _limits(linkage: Linkage, drive: Drive
            ) -> dict[str, tuple[float, float, float, float]]:
    """
    Joint limits from the strokes, the flow and the reliefs: (lower, upper, effort, velocity).

    Positions.  Prismatic: the stroke ends less the layout length.
    Revolute: the range of the joint value over a grid of the stroke
    rectangle, on both branches of loop 3 where the strokes reach its dead
    point (a grid point within ``BRANCH_BAND`` of it, or one where the
    four-bar cannot close: the two branches meet at the boundary), where the
    branch rule lets the four-bar change branch; on the initial branch alone
    otherwise.  Widened by :data:`LIMIT_MARGIN`.

    Velocity and effort (:class:`Drive`).  A rod: its cylinder's top speed
    and largest push.  A revolute joint q, through the transmission
    g_k = dq/dr_k (rad/m, the joint rates of forward kinematics at a unit
    rate of cylinder k) at every grid point: the pump's whole flow into the
    cylinder that turns q fastest there, d = argmax_k |g_k| v_k, turns it at
    |g_d| v_d and, at relief, with F_d / |g_d| (virtual work: tau dq = F dr).
    Both cylinders at once share the flow (|r3_dot| / v_3 + |r8_dot| / v_8
    <= 1), so |q_dot| <= max_k |g_k| v_k: ``velocity`` is the largest of
    that over the grid (a bound q never exceeds), ``effort`` the smallest
    F_d / |g_d| (the torque the circuit gives everywhere on the stroke).
    With the flow data velocity x effort is p_relief x Q for every joint.
    """
    m = linkage.mechanism
    r3, r8 = np.meshgrid(np.linspace(m.r3_min, m.r3_max, LIMIT_SAMPLES),
                         np.linspace(m.r8_min, m.r8_max, LIMIT_SAMPLES))
    r3, r8 = r3.ravel(), r8.ravel()
    joint_map = JointMap(linkage)
    values: dict[str, list[np.ndarray]] = {name: [np.zeros(1)] for name in JOINTS}
    speeds: dict[str, list[np.ndarray]] = {name: [] for name in JOINTS}
    efforts: dict[str, list[np.ndarray]] = {name: [] for name in JOINTS}
    v = np.array([drive.lift_speed, drive.bucket_speed])
    f = np.array([drive.lift_force, drive.bucket_force])

    def sample(branch: Any) -> tuple[int, bool]:
        """Add the grid's closing poses on a branch; return how many, and if near a dead point."""
        mask = closes(m, r3, r8, branch=branch)
        if not mask.any():
            return 0, False
        a, b = r3[mask], r8[mask]
        per_lift = forward(m, a, b, 1.0, 0.0, branch=branch)
        per_bucket = forward(m, a, b, 0.0, 1.0, branch=branch)
        g = (joint_map.velocities(per_lift), joint_map.velocities(per_bucket))
        for name, value in joint_positions(linkage, per_lift).items():
            values[name].append(np.atleast_1d(value))
            ratio = np.abs(np.vstack([np.broadcast_to(g[0][name], a.shape),
                                      np.broadcast_to(g[1][name], a.shape)]))
            fastest = np.argmax(ratio * v[:, None], axis=0)
            columns = np.arange(a.size)
            speeds[name].append(ratio[fastest, columns] * v[fastest])
            with np.errstate(divide='ignore'):
                efforts[name].append(f[fastest] / ratio[fastest, columns])
        near = bool(np.any(np.asarray(per_lift.transmission_bucket) < BRANCH_BAND))
        return int(mask.sum()), near

    closed, near = sample(m.branch)
    if closed < r3.size or near:
        sample(replace(m.branch, bucket=-m.branch.bucket))
    out = {}
    for name, (kind, _, _, _) in JOINTS.items():
        if kind == 'prismatic':
            r0 = float(body_angles(linkage, _layout(linkage))[JOINTS[name][2]])
            lift = name.startswith('lift')
            low, high = (m.r3_min, m.r3_max) if lift else (m.r8_min, m.r8_max)
            out[name] = (low - r0, high - r0, float(f[0] if lift else f[1]),
                         float(v[0] if lift else v[1]))
        else:
            sampled = np.concatenate(values[name])
            out[name] = (float(sampled.min()) - LIMIT_MARGIN,
                         float(sampled.max()) + LIMIT_MARGIN,
                         float(np.min(np.concatenate(efforts[name]))),
                         float(np.max(np.concatenate(speeds[name]))))
    return out


#: Width across the linkage plane (m) of a body's mass model, besides the bucket's.
INERTIA_WIDTH = PLATE_THICKNESS


def _body_points(linkage: Linkage, pins: dict[str, Pair], body: str) -> list[Pair]:
    """Return the points that span a body in the linkage plane (its pins, the bucket's T, heel)."""
    d_on_arm = linkage.bucket_cylinder_base == 'lift_arm'
    spans = {
        'lift_arm': ['A', 'C', 'F', 'O5'] + (['D'] if d_on_arm else []),
        'bellcrank': ['E', 'F', 'G'], 'link': ['G', 'H'],
        'bucket': ['O5', 'H', 'heel', 'T'],
        'lift_cylinder_barrel': ['B', 'C'], 'lift_cylinder_rod': ['B', 'C'],
        'bucket_cylinder_barrel': ['D', 'E'], 'bucket_cylinder_rod': ['D', 'E'],
    }
    return [pins[p] for p in spans[body]]


def inertia_tensor(mass: float, planar: float, points: Sequence[Pair], width: float
                   ) -> np.ndarray:
    """
    Return a body's 3-D inertia tensor (kg m^2, URDF axes x, y across, z up) at its centre.

    The body is a slab of uniform ``width`` across the linkage plane (y)
    whose in-plane mass distribution has the shape of the spread of its
    ``points`` (x, z) and the given ``planar`` moment about y.  With the
    second moments S_ab = integral a b dm about the centre: S_yy = m w^2 / 12
    (a uniform slab, Gere & Goodno, Mechanics of Materials, App. D), and the
    in-plane S (2 x 2) the points' covariance scaled to trace ``planar``
    (``planar`` / 2 in each direction when the points have no spread: one
    point, or all at one place).
    Then I_xx = S_yy + S_zz, I_yy = S_xx + S_zz = ``planar``, I_zz = S_xx +
    S_yy, I_xz = -S_xz (Meriam & Kraige, Engineering Mechanics: Dynamics,
    Eq. 7/10): positive definite and within the triangle inequalities,
    since S is positive semidefinite and S_yy > 0.
    """
    xz = np.asarray(points, dtype=float)
    spread = np.cov(xz.T, bias=True) if len(xz) > 1 else np.zeros((2, 2))
    trace = float(np.trace(spread))
    s = spread * (planar / trace) if trace > 0.0 else np.eye(2) * (planar / 2.0)
    syy = mass * width ** 2 / 12.0
    return np.array([[syy + s[1, 1], 0.0, -s[0, 1]],
                     [0.0, planar, 0.0],
                     [-s[0, 1], 0.0, s[0, 0] + syy]])


# --------------------------------------------------------------------------
# Geometry


def _xyz(p: Pair) -> tuple[float, float, float]:
    return (float(p[0]), 0.0, float(p[1]))


def _sub(p: Pair, q: Pair) -> Pair:
    return (float(p[0]) - float(q[0]), float(p[1]) - float(q[1]))


def _box(p: Pair, q: Pair, origin: Pair, height: float, thickness: float,
         material: str) -> Shape | None:
    """Return a box from p to q (machine frame) in the frame of a link at ``origin``."""
    dx, dz = _sub(q, p)
    length = math.hypot(dx, dz)
    if length < 1e-3:
        return None
    centre = _sub(((p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0), origin)
    return Shape('box', _xyz(centre), -math.atan2(dz, dx), (length, thickness, height),
                 material)


def _cylinder(start: Pair, direction: Pair, length: float, radius: float, origin: Pair,
              material: str) -> Shape:
    """Return a cylinder from ``start`` along the unit ``direction`` (machine frame)."""
    centre = (start[0] + direction[0] * length / 2.0, start[1] + direction[1] * length / 2.0)
    pitch = math.pi / 2.0 - math.atan2(direction[1], direction[0])
    return Shape('cylinder', _xyz(_sub(centre, origin)), pitch, (radius, length, 0.0),
                 material)


def _bucket_shapes(linkage: Linkage, pins: dict[str, Pair]) -> list[Shape | None]:
    """Extrude the bucket section (outline, else O5-heel-tip-H) to the bucket's width."""
    o5 = pins['O5']
    psi0 = float(body_angles(linkage, _layout(linkage))['bucket'])
    c, s = math.cos(psi0), math.sin(psi0)

    def place(u: Pair) -> Pair:
        return (o5[0] + c * u[0] - s * u[1], o5[1] + s * u[0] + c * u[1])

    width = linkage.bucket.width or DEFAULT_BUCKET_WIDTH
    if len(linkage.outline) >= 2:
        section = [place(u) for u in linkage.outline]
        edges = list(zip(section[:-1], section[1:], strict=True))
    else:
        edges = [(pins['O5'], pins['heel']), (pins['heel'], pins['T']), (pins['H'], pins['T'])]
    shapes = [_box(p, q, o5, BUCKET_PLATE, width, 'bucket') for p, q in edges]
    shapes.append(_box(pins['H'], pins['O5'], o5, PLATE_HEIGHT, PLATE_THICKNESS, 'bucket'))
    return shapes


def _cylinder_shapes(linkage: Linkage, pins: dict[str, Pair], which: str
                     ) -> tuple[list[Shape], list[Shape]]:
    """Return the barrel (from the base pin) and rod (from the rod-end pin) of a cylinder."""
    lift, bucket = linkage.cylinders()
    cyl, base, end = (lift, 'B', 'C') if which == 'lift' else (bucket, 'D', 'E')
    dx, dz = _sub(pins[end], pins[base])
    length = math.hypot(dx, dz)
    u = (dx / length, dz / length)
    barrel = max(cyl.min_length - 0.05, 0.5 * cyl.min_length)
    rod = min(cyl.max_length - barrel + 0.05, cyl.min_length)
    bore = (cyl.bore or DEFAULT_BORE) / 2.0
    rod_radius = (cyl.rod or DEFAULT_ROD) / 2.0
    return ([_cylinder(pins[base], u, barrel, bore, pins[base], 'barrel')],
            [_cylinder(pins[end], (-u[0], -u[1]), rod, rod_radius, pins[end], 'rod')])


def _inertial(linkage: Linkage, pins: dict[str, Pair], body: str, origin: Pair
              ) -> Inertial | None:
    if linkage.bodies is None or body not in linkage.bodies:
        return None
    props = linkage.bodies[body]
    if props.mass <= 0.0:
        return None
    width = (linkage.bucket.width or DEFAULT_BUCKET_WIDTH) if body == 'bucket' \
        else INERTIA_WIDTH
    i = inertia_tensor(props.mass, props.inertia, _body_points(linkage, pins, body), width)
    tensor = (i[0, 0], i[0, 1], i[0, 2], i[1, 1], i[1, 2], i[2, 2])
    return Inertial(props.mass, _xyz(_sub(props.com, origin)),
                    tuple(float(x) for x in tensor))  # type: ignore[arg-type]


def robot_model(linkage: Linkage, circuit: Circuit | None = None) -> RobotModel:
    """
    Build the robot model of a Linkage at its layout (see the module docstring).

    ``circuit``: the description's hydraulic circuit, whose pump flow and
    relief give the joints' velocity and effort limits (:class:`Drive`).
    """
    pins = {k: (float(v[0]), float(v[1]))
            for k, v in pin_positions(linkage, _layout(linkage)).items()}
    origin_pin = {child: pin for _, (_, _, child, pin) in JOINTS.items()}
    origins: dict[str, Pair] = {'base_link': (0.0, 0.0)}
    origins.update({child: pins[pin] for child, pin in origin_pin.items()})
    d_body = 'lift_arm' if linkage.bucket_cylinder_base == 'lift_arm' else 'base_link'

    def boxes(link: str, pairs: list[tuple[str, str]], material: str) -> list[Shape | None]:
        return [_box(pins[p], pins[q], origins[link], PLATE_HEIGHT, PLATE_THICKNESS, material)
                for p, q in pairs]

    frame = [('A', 'B')] + ([('A', 'D')] if d_body == 'base_link' else [])
    arm = [('A', 'C'), ('C', 'F'), ('A', 'F'), ('F', 'O5')]
    arm += [('F', 'D')] if d_body == 'lift_arm' else []
    lift_barrel, lift_rod = _cylinder_shapes(linkage, pins, 'lift')
    bucket_barrel, bucket_rod = _cylinder_shapes(linkage, pins, 'bucket')
    shapes: dict[str, list[Shape | None]] = {
        'base_link': boxes('base_link', frame, 'frame'),
        'lift_arm': boxes('lift_arm', arm, 'arm'),
        'bellcrank': boxes('bellcrank', [('E', 'F'), ('F', 'G')], 'arm'),
        'link': boxes('link', [('G', 'H')], 'arm'),
        'bucket': _bucket_shapes(linkage, pins),
        'lift_cylinder_barrel': lift_barrel, 'lift_cylinder_rod': lift_rod,
        'bucket_cylinder_barrel': bucket_barrel, 'bucket_cylinder_rod': bucket_rod,
    }
    links = [Link(name, tuple(s for s in shapes[name] if s is not None),
                  _inertial(linkage, pins, name, origins[name]) if name != 'base_link'
                  else None)
             for name in shapes]
    drive = drive_of(linkage, circuit)
    limits = _limits(linkage, drive)
    joints = []
    for name, (kind, _, child, _) in JOINTS.items():
        parent = parent_of(linkage, name)
        xyz = _xyz(_sub(origins[child], origins[parent]))
        axis = REVOLUTE_AXIS
        if kind == 'prismatic':
            dx, dz = _sub(origins[child], origins[parent])
            length = math.hypot(dx, dz)
            axis = (dx / length, 0.0, dz / length)
        joints.append(Joint(name, kind, parent, child, xyz, axis, *limits[name]))
    frames = dict(PIN_FRAMES)
    frames['pin_D'] = (d_body, 'D')
    for frame_name, (link, pin) in frames.items():
        links.append(Link(frame_name))
        joints.append(Joint(f'{frame_name}_joint', 'fixed', link, frame_name,
                            _xyz(_sub(pins[pin], origins[link]))))
    cuts = '; '.join(f'{loop} at pin {pin} ({a} / {b}: frames pin_{pin} and pin_{pin}_{b})'
                     for pin, (loop, a, b) in CUT_PINS.items())
    comment = (f' {linkage.name}: generated by wheel_loader_kinematics from the hinge points. '
               f'Closed loops cut (the URDF is a tree): {cuts}. Joint values are each '
               f"child's angle (rad, about -y) or slide (m) relative to its parent, zero at "
               f'the layout; wheel_loader_kinematics.ros.urdf.joint_positions gives values that '
               f'close the cut pins. Joint velocity and effort limits from the strokes '
               f'and the drive ({drive.source}), revolute ones through the linkage: '
               f'wheel_loader_kinematics.ros.urdf._limits. ')
    return RobotModel(linkage.name, tuple(links), tuple(joints), comment)


# --------------------------------------------------------------------------
# XML


def _comment(text: str) -> str:
    """Make text fit an XML comment (no ``--`` inside)."""
    while '--' in text:
        text = text.replace('--', '- -')
    return text


def _num(value: float) -> str:
    value = float(value)
    return '0' if value == 0.0 else repr(value)


def _nums(values: tuple[float, ...]) -> str:
    return ' '.join(_num(v) for v in values)


def _origin(parent: ET.Element, xyz: tuple[float, float, float], pitch: float = 0.0) -> None:
    attrs = {'xyz': _nums(xyz)}
    if pitch:
        attrs['rpy'] = _nums((0.0, pitch, 0.0))
    ET.SubElement(parent, 'origin', attrs)


def _geometry(parent: ET.Element, shape: Shape) -> None:
    geometry = ET.SubElement(parent, 'geometry')
    if shape.kind == 'box':
        ET.SubElement(geometry, 'box', {'size': _nums(shape.size)})
    else:
        ET.SubElement(geometry, 'cylinder',
                      {'radius': _num(shape.size[0]), 'length': _num(shape.size[1])})


def _tree(model: RobotModel, prefix: str) -> ET.Element:
    robot = ET.Element('robot', {'name': model.name})
    robot.append(ET.Comment(_comment(model.comment)))
    for name, rgba in _MATERIALS.items():
        material = ET.SubElement(robot, 'material', {'name': f'{prefix}{name}'})
        ET.SubElement(material, 'color', {'rgba': _nums(rgba)})
    for link in model.links:
        element = ET.SubElement(robot, 'link', {'name': prefix + link.name})
        if link.inertial is not None:
            inertial = ET.SubElement(element, 'inertial')
            _origin(inertial, link.inertial.com)
            ET.SubElement(inertial, 'mass', {'value': _num(link.inertial.mass)})
            ET.SubElement(inertial, 'inertia', {
                key: _num(value) for key, value in zip(
                    ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz'), link.inertial.inertia,
                    strict=True)})
        for tag in ('visual', 'collision'):
            for shape in link.shapes:
                element_shape = ET.SubElement(element, tag)
                _origin(element_shape, shape.xyz, shape.pitch)
                _geometry(element_shape, shape)
                if tag == 'visual':
                    ET.SubElement(element_shape, 'material', {'name': prefix + shape.material})
    for joint in model.joints:
        element = ET.SubElement(robot, 'joint', {'name': prefix + joint.name,
                                                 'type': joint.kind})
        ET.SubElement(element, 'parent', {'link': prefix + joint.parent})
        ET.SubElement(element, 'child', {'link': prefix + joint.child})
        _origin(element, joint.xyz)
        if joint.kind != 'fixed':
            ET.SubElement(element, 'axis', {'xyz': _nums(joint.axis)})
            ET.SubElement(element, 'limit', {
                'lower': _num(joint.lower), 'upper': _num(joint.upper),
                'effort': _num(joint.effort), 'velocity': _num(joint.velocity)})
    return robot


def urdf_xml(linkage: Linkage, prefix: str = '', circuit: Circuit | None = None) -> str:
    """
    Return the URDF of a Linkage as XML text; ``prefix`` goes before every name.

    ``circuit`` as for :func:`robot_model`; :func:`robot_description` reads
    both from a description.
    """
    return model_xml(robot_model(linkage, circuit), prefix)


def description_difference(first: str, second: str) -> float:
    """
    Largest difference between the numbers of two URDF texts of the same structure.

    The documents must have the same elements, in order, with the same
    attribute names and the same non-numeric values and text (comments are
    ignored); the numbers (``xyz``, ``rpy``, limits, inertias, sizes...) are
    compared as floats.  Returns the largest absolute difference, 0.0 for
    equal documents and ``inf`` if the structures differ or either text is not
    XML.  Replay checks a recorded ``robot_description`` with it, so that a
    change of the last digit of a joint limit is not a different robot.
    """
    try:
        a, b = ET.fromstring(first), ET.fromstring(second)
    except ET.ParseError:
        return math.inf
    worst = 0.0
    left, right = list(a.iter()), list(b.iter())
    if len(left) != len(right):
        return math.inf
    for x, y in zip(left, right, strict=True):
        if x.tag != y.tag or set(x.attrib) != set(y.attrib) \
                or (x.text or '').strip() != (y.text or '').strip():
            return math.inf
        for key, value in x.attrib.items():
            other = y.attrib[key]
            if value == other:
                continue
            try:
                u = [float(v) for v in value.split()]
                v = [float(v) for v in other.split()]
            except ValueError:
                return math.inf
            if len(u) != len(v):
                return math.inf
            for d in (abs(p - q) for p, q in zip(u, v, strict=True)):
                if not d <= worst:  # NaN (a non-finite number) counts as different
                    worst = d if d == d else math.inf
    return worst


def model_xml(model: RobotModel, prefix: str = '') -> str:
    """
    Return the URDF of a built robot model as XML text; ``prefix`` goes before every name.

    A caller that writes one model with several prefixes (the node when
    ``joint_prefix`` changes) builds it (:func:`robot_model`) once.
    """
    robot = _tree(model, prefix)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding='unicode') + '\n'


#: Name of the xacro macro, and its parameters.
XACRO_MACRO = 'wheel_loader_front_end'


def xacro_macro(linkage: Linkage, circuit: Circuit | None = None) -> str:
    """
    Return a xacro file defining the macro ``wheel_loader_front_end`` for a Linkage.

    Parameters: ``prefix`` (before every link, joint and material name,
    default empty), ``parent`` (a link to fix ``${prefix}base_link`` to,
    default none) and ``xyz``/``rpy`` of that fixed joint.  Expanded with
    ``prefix=''`` and no parent, it is :func:`urdf_xml`.
    """
    model = robot_model(linkage, circuit)
    robot = _tree(model, '${prefix}')
    macro = ET.Element('xacro:macro', {
        'name': XACRO_MACRO, 'params': "prefix:='' parent:='' xyz:='0 0 0' rpy:='0 0 0'"})
    macro.extend(list(robot))
    condition = ET.SubElement(macro, 'xacro:if', {'value': "${parent != ''}"})
    joint = ET.SubElement(condition, 'joint', {'name': '${prefix}base_joint', 'type': 'fixed'})
    ET.SubElement(joint, 'parent', {'link': '${parent}'})
    ET.SubElement(joint, 'child', {'link': '${prefix}base_link'})
    ET.SubElement(joint, 'origin', {'xyz': '${xyz}', 'rpy': '${rpy}'})
    top = ET.Element('robot', {'xmlns:xacro': 'http://www.ros.org/wiki/xacro'})
    top.append(ET.Comment(_comment(
        f' The front end of {linkage.name} as a xacro macro, written by the '
        f'wheel-loader-kinematics urdf command (its xacro option) from {linkage.name}. ')))
    top.append(macro)
    ET.indent(top)
    return '<?xml version="1.0"?>\n' + ET.tostring(top, encoding='unicode') + '\n'


def load_model_inputs(description: str | Path) -> tuple[Linkage, Circuit | None]:
    """
    Return the Linkage of a description and its circuit (None without ``hydraulics:``).

    The Machine of :func:`~wheel_loader_kinematics.descriptions.load_machine`:
    one validated reading of the file, a broken section refused (a
    MechanismError naming the key).
    """
    machine = load_machine(description)
    return machine.linkage, machine.hydraulics


def robot_description(description: str | Path, prefix: str = '') -> str:
    """Return the URDF of a built-in description or a YAML file (for robot_state_publisher)."""
    linkage, circuit = load_model_inputs(description)
    return urdf_xml(linkage, prefix, circuit)


# --------------------------------------------------------------------------
# Command line: wheel-loader-kinematics urdf

PROG = 'wheel-loader-kinematics urdf'


def _parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog=PROG,
        description='Write the URDF robot model of a loader front end, generated from its '
                    'hinge points (a loop-only description such as li2015 is placed by the '
                    "package's assumptions).  Each closed loop is cut at one pin, named in a "
                    'comment of the URDF.',
        epilog='Exit status: 0 success, 1 the output cannot be written, 2 a bad description '
               'or bad arguments (nothing is written).')
    parser.add_argument('description', nargs='?', default=DEFAULT_MECHANISM,
                        metavar='DESCRIPTION',
                        help=f'built-in description ({", ".join(builtin_names())}) or a YAML '
                             f"file (default {DEFAULT_MECHANISM}, the node's machine)")
    parser.add_argument('-o', '--output', type=Path, metavar='FILE',
                        help='write here (replaced whole, never left half-written) instead '
                             'of standard output')
    parser.add_argument('--xacro', action='store_true',
                        help=f'write a xacro file defining the macro {XACRO_MACRO} '
                             '(parameters prefix, parent, xyz, rpy) instead of a URDF')
    parser.add_argument('--prefix', default='', metavar='PREFIX',
                        help='put PREFIX before every link, joint and material name (URDF '
                             'only; the xacro macro takes it as a parameter)')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``wheel-loader-kinematics urdf``; return the exit status (no traceback)."""
    parser = _parser()
    try:
        args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit as exc:
        return int(exc.code or 0) if exc.code in (0, None) else 2
    try:
        linkage, circuit = load_model_inputs(args.description)
        if args.xacro and args.prefix:
            raise MechanismError('--prefix is a parameter of the xacro macro; give it when '
                                 'expanding, not with --xacro')
        text = xacro_macro(linkage, circuit) if args.xacro \
            else urdf_xml(linkage, args.prefix, circuit)
    except (MechanismError, KinematicsError, ValueError) as exc:
        reason = ' '.join(str(exc).split())   # one line (YAML errors span several)
        print(f'{PROG}: error: {reason}', file=sys.stderr)
        return 2
    if args.output is None:
        sys.stdout.write(text)
        return 0
    try:
        write_atomically(args.output, text)
    except OSError as exc:
        print(f'{PROG}: error: cannot write {args.output}: {exc.strerror or exc}',
              file=sys.stderr)
        return 1
    print(f'wrote {args.output}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
