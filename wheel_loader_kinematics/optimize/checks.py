"""
The constraints a designer checks by hand, as margins (>= 0 met, SI units).

Over the duty cycle (:func:`~wheel_loader_kinematics.loader.drawing.work_cycle`:
dig, roll back, lift, dump, lower):

* **interference** (``clearance`` margin): the bucket (its outline; tip,
  heel, H and O5 without one) against the front tyre (a circle of
  ``tyre_radius`` standing on the ground with its face at ``front_x``) and
  the front frame (the polygon of its pins A, B and D); and, where two
  members share a plane of the machine (equal counts across the machine:
  ``lift_arms``, ``bellcranks``, ``count`` of each cylinder), the link G-H
  against the lift arm (A-F, F-O5), each cylinder against the lift arm's
  segments that do not carry it, and the cylinders against each other.
  Members in different planes (a single central bucket cylinder between two
  lift arms) cannot touch and are not checked;
* **dead points**: the smallest transmission angle of the three forward
  loops minus the dead-point angle (5 deg,
  :data:`~wheel_loader_kinematics.compound.DEAD_POINT_ANGLE`);
* **reach**: every duty pose (dig pose: floor on the ground, tip at ground
  level; 45 deg discharge at full lift; carry: bucket pivot at
  ``carry_height`` rolled back) inside both strokes.

And on the cylinders and stops:

* **closed length**: closed (minimum) length minus (stroke + ``dead_length``)
  (a cylinder cannot be shorter closed than its stroke plus its piston,
  gland and eyes);
* **limit stops** inside the strokes: the lift-arm stops (angle of A -> O5
  above the horizontal) and the bucket stops (floor angle less lift-arm
  angle; the rollback stop acting at the lower lift stop, the dump stop at
  the upper one) must be reached with stroke left on the cylinder: margin
  the smaller distance of the cylinder length there to either stroke end.
  Default stops: the start design's at ``cushion`` from its stroke ends.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from wheel_loader_kinematics.compound import DEAD_POINT_ANGLE, forward, inverse, KinematicsError
from wheel_loader_kinematics.loader.geometry import (
    _arm_geometry,
    bucket_angle,
    bucket_point,
    lift_arm_angle,
    pin_positions,
    pose_inverse,
)
from wheel_loader_kinematics.loader.hinge import Linkage
from wheel_loader_kinematics.loader.metrics import DISCHARGE_ANGLE, pose_at

__all__ = ['CHECK_NAMES', 'default_stops', 'hand_checks', 'polygon_distance',
           'segment_distance']

#: Every hand-checked margin, in the order of pareto.csv.
CHECK_NAMES: tuple[str, ...] = (
    'interference.bucket_tyre', 'interference.bucket_frame', 'interference.link_arm',
    'interference.lift_cylinder_arm', 'interference.bucket_cylinder_arm',
    'interference.cylinders', 'dead_point.duty_cycle', 'reach.dig', 'reach.dump_45',
    'reach.carry', 'closed_length.lift_cylinder', 'closed_length.bucket_cylinder',
    'stops.lift_low', 'stops.lift_high', 'stops.bucket_rollback', 'stops.bucket_dump')
#: Margin given to a check whose pose cannot be formed at all (m or rad).
UNFORMED = -1.0


def _cross(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) \
        - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    length2 = np.sum(ab * ab, axis=-1)
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.where(length2 > 0.0, length2, 1.0), 0, 1)
    closest = a + t[..., None] * ab
    return np.hypot(*np.moveaxis(closest - p, -1, 0))


def segment_distance(p1: Any, p2: Any, q1: Any, q2: Any) -> np.ndarray:
    """Return the distance between segments p1-p2 and q1-q2 (``(..., 2)``); 0 if crossed."""
    p1, p2, q1, q2 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (p1, p2, q1, q2)))
    d = np.minimum(np.minimum(_point_segment(p1, q1, q2), _point_segment(p2, q1, q2)),
                   np.minimum(_point_segment(q1, p1, p2), _point_segment(q2, p1, p2)))
    crossed = (_cross(p1, p2, q1) * _cross(p1, p2, q2) < 0.0) \
        & (_cross(q1, q2, p1) * _cross(q1, q2, p2) < 0.0)
    return np.where(crossed, 0.0, d)


def _inside(point: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Tell by the even-odd rule whether ``point`` (..., 2) is inside ``polygon`` (k, ..., 2)."""
    inside = np.zeros(point.shape[:-1], dtype=bool)
    k = polygon.shape[0]
    for i in range(k):
        a, b = polygon[i], polygon[(i + 1) % k]
        up = (a[..., 1] > point[..., 1]) != (b[..., 1] > point[..., 1])
        dz = np.where(b[..., 1] != a[..., 1], b[..., 1] - a[..., 1], 1.0)
        x = a[..., 0] + (point[..., 1] - a[..., 1]) * (b[..., 0] - a[..., 0]) / dz
        inside ^= up & (point[..., 0] < x)
    return inside


def polygon_distance(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Distance between two polygons (k, ..., 2) and (j, ..., 2); 0 if they overlap."""
    d = None
    for i in range(first.shape[0]):
        a, b = first[i], first[(i + 1) % first.shape[0]]
        for j in range(second.shape[0]):
            c, e = second[j], second[(j + 1) % second.shape[0]]
            value = segment_distance(a, b, c, e)
            d = value if d is None else np.minimum(d, value)
    overlap = _inside(first[0], second) | _inside(second[0], first)
    return np.where(overlap, 0.0, d)


def _circle_distance(polygon: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """Distance from a polygon (k, ..., 2) to a circle; negative when they overlap."""
    k = polygon.shape[0]
    d = np.min([_point_segment(centre, polygon[i], polygon[(i + 1) % k]) for i in range(k)],
               axis=0)
    d = np.where(_inside(np.broadcast_to(centre, polygon.shape[1:]), polygon), -d, d)
    return d - radius


def _bucket_polygon(linkage: Linkage, cycle: Any) -> np.ndarray:
    """Bucket outline over the poses, shape (points, poses, 2)."""
    local = list(linkage.outline) or [linkage.tip, linkage.heel]
    pts = [np.stack(bucket_point(linkage, cycle, p).position, axis=-1) for p in local]
    if not linkage.outline:
        pins = pin_positions(linkage, cycle)
        pts += [np.stack(pins['O5'], axis=-1), np.stack(pins['H'], axis=-1)]
    return np.stack(pts)


def _stroke_margin(value: float, low: float, high: float) -> float:
    return float(min(value - low, high - value))


def _theta2_at_arm_angle(linkage: Linkage, angle: float) -> float:
    """Lift-arm crank angle th2 at which A -> O5 stands ``angle`` above the horizontal."""
    _, gamma = _arm_geometry(linkage)
    direction = angle if linkage.facing > 0 else math.pi - angle
    ref = linkage.mechanism.initial.theta2
    return ref + math.remainder(direction - gamma - ref, 2.0 * math.pi)


def default_stops(linkage: Linkage, cushion: float) -> dict[str, tuple[float, float]]:
    """
    Limit stops of a design placed ``cushion`` (m) inside its strokes.

    ``lift_arm``: the angles of A -> O5 above the horizontal at r3_min +
    cushion and r3_max - cushion; ``bucket``: (rollback, dump) floor angles
    less the lift-arm angle, at (lower lift stop, r8_max - cushion) and
    (upper lift stop, r8_min + cushion).
    """
    m = linkage.mechanism
    poses = forward(m, np.array([m.r3_min + cushion, m.r3_min + cushion,
                                 m.r3_max - cushion, m.r3_max - cushion]),
                    np.array([m.r8_max - cushion, m.r8_min + cushion,
                              m.r8_max - cushion, m.r8_min + cushion]))
    arm = np.asarray(lift_arm_angle(linkage, poses))
    rel = np.asarray(bucket_angle(linkage, poses)) - arm
    return {'lift_arm': (float(arm[0]), float(arm[2])), 'bucket': (float(rel[0]), float(rel[3]))}


def hand_checks(linkage: Linkage, clearance: float, dead_length: dict[str, float],
                stops: dict[str, tuple[float, float]], tyre_radius: float,
                cycle: Any = None) -> dict[str, float]:
    """
    Return every margin of :data:`CHECK_NAMES` for one design (>= 0 met).

    A check whose members share no plane (see the module docstring) has the
    margin ``inf``; a pose that cannot be formed gives :data:`UNFORMED`.
    """
    from wheel_loader_kinematics.loader.drawing import work_cycle

    m = linkage.mechanism
    lift, bucket = linkage.cylinders()
    out = dict.fromkeys(CHECK_NAMES, math.inf)
    try:
        cycle = work_cycle(linkage) if cycle is None else cycle
    except KinematicsError:
        cycle = None
    if cycle is None:
        for key in CHECK_NAMES[:7]:
            out[key] = UNFORMED
    else:
        pins = {k: np.stack(v, axis=-1) for k, v in pin_positions(linkage, cycle).items()}
        polygon = _bucket_polygon(linkage, cycle)
        centre = np.array([linkage.front_x - linkage.facing * tyre_radius,
                           linkage.ground_z + tyre_radius])
        out['interference.bucket_tyre'] = float(
            np.min(_circle_distance(polygon, centre, tyre_radius))) - clearance
        frame_pins = ['A', 'B'] + (['D'] if linkage.bucket_cylinder_base == 'frame' else [])
        frame = np.stack([np.broadcast_to(pins[k], pins['A'].shape) for k in frame_pins])
        out['interference.bucket_frame'] = float(
            np.min(polygon_distance(polygon, frame))) - clearance
        arm = (('A', 'F'), ('F', 'O5'))

        def against_arm(p: str, q: str, skip: str = '') -> float:
            return float(min(np.min(segment_distance(pins[p], pins[q], pins[a], pins[b]))
                             for a, b in arm if skip not in (a, b))) - clearance

        planes = {'arm': linkage.lift_arms, 'link': linkage.bellcranks,
                  'lift_cylinder': lift.count, 'bucket_cylinder': bucket.count}
        if planes['link'] == planes['arm']:
            out['interference.link_arm'] = against_arm('G', 'H')
        if planes['lift_cylinder'] == planes['arm']:
            out['interference.lift_cylinder_arm'] = against_arm('B', 'C')
        if planes['bucket_cylinder'] == planes['arm']:
            out['interference.bucket_cylinder_arm'] = against_arm(
                'D', 'E', 'F' if linkage.bucket_cylinder_base == 'lift_arm' else '')
        if planes['lift_cylinder'] == planes['bucket_cylinder']:
            out['interference.cylinders'] = float(np.min(segment_distance(
                pins['B'], pins['C'], pins['D'], pins['E']))) - clearance
        smallest = np.minimum(np.minimum(cycle.transmission_lift, cycle.transmission_bellcrank),
                              cycle.transmission_bucket)
        out['dead_point.duty_cycle'] = float(np.min(smallest)) - DEAD_POINT_ANGLE

    def reach(state_of: Any, lift_end: bool = False, bucket_end: bool = False) -> float:
        # A pose defined at a stroke end (full lift, full rollback) checks the other cylinder.
        try:
            s = state_of()
        except (KinematicsError, ValueError):
            return UNFORMED
        margins = [] if lift_end else [_stroke_margin(float(s.r3), m.r3_min, m.r3_max)]
        if not bucket_end:
            margins.append(_stroke_margin(float(s.r8), m.r8_min, m.r8_max))
        return min(margins)

    th2_hi = float(forward(m, m.r3_max, 0.5 * (m.r8_min + m.r8_max)).theta2)
    out['reach.dig'] = reach(lambda: pose_inverse(linkage, 0.0, 0.0, check_stroke=False))
    out['reach.dump_45'] = reach(lambda: pose_at(linkage, th2_hi, -DISCHARGE_ANGLE),
                              lift_end=True)
    carry_angle = math.asin(max(-1.0, min(1.0, (
        linkage.carry_height + linkage.ground_z - linkage.origin[1]) / _arm_geometry(linkage)[0])))
    th2_carry = _theta2_at_arm_angle(linkage, carry_angle)

    def carry() -> Any:
        r3 = float(inverse(m, th2_carry, m.initial.theta14, check_stroke=False).r3)
        if not m.r3_min <= r3 <= m.r3_max:
            return inverse(m, th2_carry, m.initial.theta14, check_stroke=False)
        return forward(m, r3, m.r8_max)
    out['reach.carry'] = reach(carry, bucket_end=True)
    for key, cyl in (('lift_cylinder', lift), ('bucket_cylinder', bucket)):
        out[f'closed_length.{key}'] = cyl.min_length - (cyl.stroke + dead_length[key])

    arm_low, arm_high = stops['lift_arm']
    rollback, dump = stops['bucket']
    for key, arm_angle, bucket_stop in (('low', arm_low, rollback), ('high', arm_high, dump)):
        th2 = _theta2_at_arm_angle(linkage, arm_angle)
        r3 = float(inverse(m, th2, m.initial.theta14, check_stroke=False).r3)
        out[f'stops.lift_{key}'] = _stroke_margin(r3, m.r3_min, m.r3_max)
        name = 'stops.bucket_rollback' if key == 'low' else 'stops.bucket_dump'
        try:
            state = pose_at(linkage, th2, bucket_stop + arm_angle)
            out[name] = _stroke_margin(float(state.r8), m.r8_min, m.r8_max)
        except (KinematicsError, ValueError):
            out[name] = UNFORMED
    return {k: float(v) for k, v in out.items()}
