"""
Design metrics of a loader front end, with ISO 7131 terms where they exist.

All metrics are computed from the kinematics (closed form, no integration)
of a :class:`~wheel_loader_kinematics.loader.hinge.Linkage`; angles are
returned in radians, lengths in metres, forces in newtons.  The definitions
(see the README, "Design metrics"):

* *hinge pin height* (ISO 7131): bucket pivot O5 above the ground, at
  maximum lift;
* *dump clearance at maximum height and 45 deg discharge* (ISO 7131): the
  cutting-edge tip above the ground with the lift arm at full lift and the
  bucket floor 45 deg below horizontal; *dump reach* there: the tip ahead
  of the machine's foremost point (``front_x``);
* *discharge angle at maximum height*: the largest angle of the floor below
  horizontal the bucket cylinder's stroke gives at full lift;
* *rollback angle* at ground level, in the carry position and at maximum
  height: floor angle above horizontal with the bucket cylinder fully
  extended (fully retracted if that rolls back further);
* *digging depth* (ISO 7131): tip below the ground at the lowest lift-arm
  position with the floor horizontal;
* *levelling*: change of the floor angle over the full lift with the bucket
  cylinder held (the parallel-lift property of the linkage);
* *transmission angle* of each loop: angle between the two links of its
  dyad folded into [0, 90 deg]; 0 is a dead point;
* *stroke used*: span of cylinder lengths the working cycle needs (dig pose
  with the floor on the ground, full rollback = bucket cylinder fully
  extended, full lift, 45 deg dump at maximum height), against the
  available stroke.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from wheel_loader_kinematics.compound import (
    DEAD_POINT_ANGLE,
    forward,
    inverse,
    KinematicsError,
    State,
    track_forward,
)
from wheel_loader_kinematics.loader.geometry import (
    bucket_angle,
    lift_arm_angle,
    pin_positions,
    pose_inverse,
    tip_kinematics,
)
from wheel_loader_kinematics.loader.hinge import Linkage, linkage_of
from wheel_loader_kinematics.loader.statics import (
    breakout_force,
    cylinder_forces,
    lift_capacity,
    payload_force,
    pin_forces,
)
from wheel_loader_kinematics.mechanism import Mechanism

__all__ = [
    'DISCHARGE_ANGLE',
    'bucket_capacity',
    'design_metrics',
    'levelling',
    'lift_sweep',
    'mass_figures',
    'pose_at',
    'transmission_survey',
]

#: The ISO 7131 discharge angle of the dump clearance and reach (45 deg).
DISCHARGE_ANGLE = math.radians(45.0)


def pose_at(linkage: Linkage, theta2: Any, floor_angle: Any, check_stroke: bool = False
            ) -> State:
    """State with lift-arm angle th2 and bucket floor angle to the ground (rad)."""
    psi_ = linkage.psi_flat + linkage.facing * np.asarray(floor_angle, dtype=float)
    th14 = psi_ - np.asarray(theta2, dtype=float) - linkage.x4_offset
    init = linkage.mechanism.initial.theta14
    th14 = init + np.angle(np.exp(1j * (th14 - init)))
    if np.ndim(th14) == 0 and np.ndim(theta2) == 0:
        return inverse(linkage.mechanism, float(theta2), float(th14), check_stroke=check_stroke)
    th2, th14 = np.broadcast_arrays(np.asarray(theta2, dtype=float), th14)
    return inverse(linkage.mechanism, th2, th14, check_stroke=check_stroke)


def _theta2_of_r3(linkage: Linkage, r3: float) -> float:
    """Lift-arm angle th2 at a lift-cylinder length (loop 1, the mechanism's branch)."""
    m = linkage.mechanism
    return float(forward(m, r3, m.initial.r8 if m.r8_min <= m.initial.r8 <= m.r8_max
                         else 0.5 * (m.r8_min + m.r8_max)).theta2)


def lift_sweep(linkage: Linkage, r8: float, samples: int = 81) -> State:
    """Full lift (r3 from min to max) with the bucket cylinder held at ``r8``."""
    m = linkage.mechanism
    r3 = np.linspace(m.r3_min, m.r3_max, samples)
    return track_forward(m, r3, np.full_like(r3, r8))


def levelling(linkage: Linkage, r8: float, samples: int = 81) -> dict[str, float]:
    """Floor-angle change over the full lift with the bucket cylinder held at ``r8``."""
    state = lift_sweep(linkage, r8, samples)
    beta = np.unwrap(bucket_angle(linkage, state))
    return {'r8': float(r8), 'start': float(beta[0]), 'end': float(beta[-1]),
            'change': float(beta[-1] - beta[0]), 'range': float(beta.max() - beta.min())}


def transmission_survey(linkage: Linkage, samples: int = 61) -> dict[str, dict[str, float]]:
    """
    Smallest transmission angle of each loop over the stroke rectangle.

    ``lift`` (loop 1: r2, r3), ``bellcrank`` (loop 2: r8, r9), ``bucket``
    (loop 3: r13, r14, the forward dead point) and ``link`` (loop 3: r12,
    r13, where the bucket stops and turns back: a toggle of the forward
    motion, a dead point of the reverse one).  Each with the cylinder
    lengths where it occurs and whether it is below the dead-point angle.
    """
    m = linkage.mechanism
    r3, r8 = np.meshgrid(np.linspace(m.r3_min, m.r3_max, samples),
                         np.linspace(m.r8_min, m.r8_max, samples), indexing='ij')
    state, mask = forward_where_closed(m, r3, r8)
    out: dict[str, Any] = {'closed_fraction': float(mask.mean())}
    if state is None:
        return out
    r3, r8 = r3.ravel()[mask], r8.ravel()[mask]
    for name in ('lift', 'bellcrank', 'bucket', 'link'):
        mu = np.asarray(getattr(state, f'transmission_{name}'))
        k = int(np.argmin(mu))
        out[name] = {'min': float(mu[k]), 'r3': float(r3[k]), 'r8': float(r8[k]),
                     'dead_point': bool(mu[k] < DEAD_POINT_ANGLE)}
    return out


def bucket_capacity(linkage: Linkage) -> dict[str, float]:
    """
    Struck and heaped capacity (m^3, ISO 7546) from the bucket outline and width.

    Struck: section area inside the outline (closed by the strike plane from
    the top of the back to the cutting edge) times the width.  Heaped: plus
    the 2:1 heap over the strike plane, b^2 W / 8 - b^3 / 24, b the strike
    plane's length.  Zero without an outline or width.
    """
    pts = np.asarray(linkage.outline, dtype=float)
    width = linkage.bucket.width
    if len(pts) < 3 or width <= 0.0:
        return {'struck': 0.0, 'heaped': 0.0, 'section': 0.0}
    x, z = pts[:, 0], pts[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(z, -1)) - np.dot(z, np.roll(x, -1))))
    b = float(np.hypot(*(pts[-1] - pts[0])))
    struck = area * width
    return {'struck': struck, 'heaped': struck + b * b * width / 8.0 - b ** 3 / 24.0,
            'section': area}


def forward_where_closed(mech: Mechanism, r3: np.ndarray, r8: np.ndarray
                         ) -> tuple[State | None, np.ndarray]:
    """Forward kinematics of the samples that close; returns (State, mask of those)."""
    r3, r8 = np.broadcast_arrays(np.asarray(r3, dtype=float), np.asarray(r8, dtype=float))
    r3, r8 = r3.ravel(), r8.ravel()
    try:
        return forward(mech, r3, r8), np.ones(r3.size, dtype=bool)
    except KinematicsError:
        pass
    mask = np.zeros(r3.size, dtype=bool)
    for k in range(r3.size):
        try:
            forward(mech, float(r3[k]), float(r8[k]))
            mask[k] = True
        except KinematicsError:
            pass
    if not mask.any():
        return None, mask
    return forward(mech, r3[mask], r8[mask]), mask


def _at_r8_extremes(linkage: Linkage, theta2: float) -> tuple[float, float]:
    """Extreme floor angles over the bucket-cylinder stroke at a lift-arm angle."""
    m = linkage.mechanism
    r3 = float(inverse(m, theta2, m.initial.theta14, check_stroke=False).r3)
    r8 = np.linspace(m.r8_min, m.r8_max, 201)
    state, _ = forward_where_closed(m, np.full_like(r8, r3), r8)
    if state is None:
        return math.nan, math.nan
    beta = np.asarray(bucket_angle(linkage, state))
    return float(beta.min()), float(beta.max())


def design_metrics(mech_or_linkage: Mechanism | Linkage, *, samples: int = 81,
                   load_mass: float | None = None) -> dict[str, Any]:
    """
    Compute every design metric of a linkage as a nested dict (SI units, rad).

    Sections: ``lift_arm``, ``dump``, ``rollback``, ``digging``,
    ``levelling``, ``transmission``, ``strokes``, ``bucket_range``,
    ``statics``, ``capacity``.  Poses a stroke cannot reach are reported as
    ``None`` with a note in ``notes``.
    """
    linkage = linkage_of(mech_or_linkage)
    m = linkage.mechanism
    notes: list[str] = []
    ground = linkage.ground_z
    th2_lo, th2_hi = _theta2_of_r3(linkage, m.r3_min), _theta2_of_r3(linkage, m.r3_max)
    low = pose_at(linkage, th2_lo, 0.0)
    high = pose_at(linkage, th2_hi, 0.0)
    o5_lo = pin_positions(linkage, low)['O5']
    o5_hi = pin_positions(linkage, high)['O5']
    out: dict[str, Any] = {'name': m.name}
    out['lift_arm'] = {
        'theta2_min': th2_lo, 'theta2_max': th2_hi, 'swing': abs(th2_hi - th2_lo),
        'angle_min': float(lift_arm_angle(linkage, low)),
        'angle_max': float(lift_arm_angle(linkage, high)),
        'hinge_pin_height_min': float(o5_lo[1]) - ground,
        'hinge_pin_height_max': float(o5_hi[1]) - ground,
    }

    # Dump at maximum height.
    dump: dict[str, Any] = {}
    lowest, highest = _at_r8_extremes(linkage, th2_hi)
    dump['discharge_angle_max_height'] = -lowest
    state45 = pose_at(linkage, th2_hi, -DISCHARGE_ANGLE)
    reachable = m.r8_min - 1e-9 <= float(state45.r8) <= m.r8_max + 1e-9 \
        and -lowest >= DISCHARGE_ANGLE - 1e-9
    tip = tip_kinematics(linkage, state45).position
    dump['clearance_45'] = float(tip[1]) - ground if reachable else None
    dump['reach_45'] = linkage.facing * (float(tip[0]) - linkage.front_x) if reachable else None
    dump['r8_45'] = float(state45.r8)
    if not reachable:
        notes.append('45 deg discharge at maximum height is not reachable: it needs '
                     f'r8 = {float(state45.r8):.3f} m (stroke {m.r8_min:g} .. {m.r8_max:g} m); '
                     f'largest discharge in the stroke {math.degrees(-lowest):.1f} deg')
    out['dump'] = dump

    # Dig pose: floor on the ground, tip at ground level.
    try:
        dig = pose_inverse(linkage, 0.0, 0.0, check_stroke=False)
    except ValueError as exc:
        dig = None
        notes.append(f'dig pose: {exc}')
    carry_th2 = _theta2_at_pin_height(linkage, linkage.carry_height + ground)
    rollback = {}
    for key, th2 in (('ground', None if dig is None else float(dig.theta2)),
                     ('carry', carry_th2), ('max_height', th2_hi)):
        rollback[key] = None if th2 is None else _at_r8_extremes(linkage, th2)[1]
    out['rollback'] = rollback

    depth_state = pose_at(linkage, th2_lo, 0.0)
    out['digging'] = {
        'digging_depth': ground - float(tip_kinematics(linkage, depth_state).position[1]),
        'r3_dig': None if dig is None else float(dig.r3),
        'r8_dig': None if dig is None else float(dig.r8),
        'reach_at_ground': None if dig is None else linkage.facing * (
            float(tip_kinematics(linkage, dig).position[0]) - linkage.front_x),
    }

    # Levelling: held at the dig length and at full extension.
    lev = {}
    for key, r8 in (('held_at_dig', None if dig is None else float(dig.r8)),
                    ('held_at_full_rollback', m.r8_max)):
        if r8 is None or not m.r8_min <= r8 <= m.r8_max:
            lev[key] = None
            continue
        try:
            lev[key] = levelling(linkage, r8, samples)
        except KinematicsError as exc:
            lev[key] = None
            notes.append(f'levelling {key}: {exc}')
    out['levelling'] = lev
    out['transmission'] = transmission_survey(linkage)

    # Strokes: duty poses.
    duty = {}
    if dig is not None:
        duty['dig'] = (float(dig.r3), float(dig.r8))
    duty['dump_45_max_height'] = (float(state45.r3), float(state45.r8))
    lift, bucket = linkage.cylinders()
    # Full rollback and full lift use the stroke ends by definition.
    r3_need = [v[0] for v in duty.values()] + [m.r3_max]
    r8_need = [v[1] for v in duty.values()] + [m.r8_max]
    out['strokes'] = {
        'duty_poses': duty,
        'lift': {'available': lift.stroke, 'used': max(r3_need) - min(r3_need),
                 'min_length': lift.min_length, 'max_length': lift.max_length},
        'bucket': {'available': bucket.stroke, 'used': max(r8_need) - min(r8_need),
                   'min_length': bucket.min_length, 'max_length': bucket.max_length,
                   'needed_min': min(r8_need), 'needed_max': max(r8_need)},
    }
    for key, (r3, r8) in duty.items():
        if not (m.r8_min - 1e-9 <= r8 <= m.r8_max + 1e-9 and m.r3_min - 1e-9 <= r3
                <= m.r3_max + 1e-9):
            notes.append(f'duty pose {key} needs r3 = {r3:.3f} m, r8 = {r8:.3f} m: outside '
                         'the strokes')

    r3g, r8g = np.meshgrid(np.linspace(m.r3_min, m.r3_max, 41),
                           np.linspace(m.r8_min, m.r8_max, 41), indexing='ij')
    grid, _ = forward_where_closed(m, r3g, r8g)
    out['bucket_range'] = {} if grid is None else {
        'theta14_min': float(np.min(grid.theta14)), 'theta14_max': float(np.max(grid.theta14)),
        'floor_angle_min': float(np.min(bucket_angle(linkage, grid))),
        'floor_angle_max': float(np.max(bucket_angle(linkage, grid))),
    }
    out['statics'] = _statics_summary(linkage, load_mass, samples)
    out['pin_forces'] = _pin_force_cases(linkage, load_mass, carry_th2)
    out['capacity'] = bucket_capacity(linkage)
    out.update(mass_figures(linkage, load_mass, samples, carry_th2, notes))
    out['notes'] = notes
    return out


def _theta2_at_pin_height(linkage: Linkage, z: float) -> float | None:
    """Lift-arm angle at which the bucket pivot O5 is at height z (machine frame)."""
    from wheel_loader_kinematics.loader.geometry import _arm_geometry
    rho, gamma = _arm_geometry(linkage)
    s = (z - linkage.origin[1]) / rho
    if abs(s) > 1.0:
        return None
    ref = linkage.mechanism.initial.theta2
    cands = [math.asin(s) - gamma, math.pi - math.asin(s) - gamma]
    cands = [ref + math.remainder(c - ref, 2 * math.pi) for c in cands]
    return min(cands, key=lambda c: abs(c - ref))


def _statics_summary(linkage: Linkage, load_mass: float | None, samples: int
                     ) -> dict[str, Any]:
    """Summarise holding forces over the lift, lift capacity, breakout force."""
    m = linkage.mechanism
    lift, bucket = linkage.cylinders()
    mass = linkage.bucket.rated_load if load_mass is None else load_mass
    out: dict[str, Any] = {'load_mass': mass, 'relief_pressure': linkage.relief_pressure}
    if mass <= 0.0:
        return out
    force = payload_force(linkage, mass)
    try:
        sweep = lift_sweep(linkage, m.r8_max, samples)
    except KinematicsError:
        return out
    f3, f8 = cylinder_forces(linkage, sweep, force, 'load')
    out['hold_lift_force_max'] = float(np.max(np.abs(f3)))
    out['hold_bucket_force_max'] = float(np.max(np.abs(f8)))
    out['hold_lift_pressure_max'] = float(np.max(lift.pressure(f3))) if lift.bore else None
    out['hold_bucket_pressure_max'] = float(np.max(bucket.pressure(f8))) \
        if bucket.bore else None
    if linkage.relief_pressure > 0.0 and lift.bore > 0.0:
        cap = lift_capacity(linkage, sweep)
        out['lift_capacity_min'] = float(np.min(cap))
        out['lift_capacity_at_ground'] = float(cap[0])
        out['lift_capacity_at_max'] = float(cap[-1])
    if linkage.relief_pressure > 0.0 and bucket.bore > 0.0 and lift.bore > 0.0:
        try:
            brk = breakout_force(linkage)
            out['breakout_bucket_cylinder'] = brk.by_bucket_cylinder
            out['breakout_lift_cylinders'] = brk.by_lift_cylinders
            out['breakout_effective'] = brk.effective
        except (ValueError, KinematicsError):
            pass
    return out


def _pin_force_cases(linkage: Linkage, load_mass: float | None,
                     carry_th2: float | None) -> dict[str, Any]:
    """
    Return pin-force magnitudes (N) of two load cases.

    ``carry``: the rated load (or ``load_mass``) at the load centre, bucket
    pivot at the carry height, bucket cylinder fully extended.
    ``breakout``: the effective breakout force (the smaller of bucket and
    lift cylinders at the relief pressure), acting down on the bucket 0.1 m
    behind the tip, in the dig pose.
    """
    m = linkage.mechanism
    out: dict[str, Any] = {}
    mass = linkage.bucket.rated_load if load_mass is None else load_mass
    if mass > 0.0 and carry_th2 is not None:
        r3 = float(inverse(m, carry_th2, m.initial.theta14, check_stroke=False).r3)
        if m.r3_min <= r3 <= m.r3_max:
            state = forward(m, r3, m.r8_max)
            result = pin_forces(linkage, state, payload_force(linkage, mass), 'load')
            out['carry'] = {k: float(v) for k, v in result.magnitudes().items()}
            out['carry']['link'] = float(result.link_force)
    if linkage.relief_pressure > 0.0 and all(c.bore > 0.0 for c in linkage.cylinders()):
        try:
            brk = breakout_force(linkage)
        except (ValueError, KinematicsError):
            return out
        result = pin_forces(linkage, brk.state, (0.0, -brk.effective), brk.local)
        out['breakout'] = {k: float(v) for k, v in result.magnitudes().items()}
        out['breakout']['link'] = float(result.link_force)
    return out


def mass_figures(linkage: Linkage, load_mass: float | None, samples: int,
                 carry_th2: float | None, notes: list[str]) -> dict[str, Any]:
    """
    Figures that need the masses: statics with member weights, tipping, capacity.

    ``member_weights``: the keys of ``statics`` and ``pin_forces`` again with
    the member weights of ``bodies:`` (``statics``/``pin_forces`` stay
    weightless for this release, for comparison); ``tipping``: ISO 14397-1
    static tipping loads straight and at full articulation and the rated
    operating capacity (needs ``machine:``).  Empty sections and a note
    name what is missing.
    """
    from wheel_loader_kinematics.loader.dynamics import DynamicsError
    from wheel_loader_kinematics.loader.statics import (
        member_weight_forces,
        pin_forces_with_weights,
    )
    from wheel_loader_kinematics.loader.tipping import rated_operating_capacity
    out: dict[str, Any] = {'member_weights': {}, 'tipping': {}}
    if linkage.bodies is None:
        notes.append('no bodies: section: static figures without member weights, no '
                     'dynamics, no tipping load')
        return out
    m = linkage.mechanism
    lift, bucket = linkage.cylinders()
    mass = linkage.bucket.rated_load if load_mass is None else load_mass
    st: dict[str, Any] = {'load_mass': mass, 'relief_pressure': linkage.relief_pressure}
    try:
        sweep = lift_sweep(linkage, m.r8_max, samples)
    except KinematicsError:
        sweep = None
    if sweep is not None:
        f3w, f8w = member_weight_forces(linkage, sweep)
        st['weights_lift_force_max'] = float(np.max(np.abs(f3w)))
        st['weights_bucket_force_max'] = float(np.max(np.abs(f8w)))
        if mass > 0.0:
            f3, f8 = cylinder_forces(linkage, sweep, payload_force(linkage, mass), 'load')
            f3, f8 = f3 + f3w, f8 + f8w
            st['hold_lift_force_max'] = float(np.max(np.abs(f3)))
            st['hold_bucket_force_max'] = float(np.max(np.abs(f8)))
            st['hold_lift_pressure_max'] = float(np.max(lift.pressure(f3))) if lift.bore \
                else None
            st['hold_bucket_pressure_max'] = float(np.max(bucket.pressure(f8))) \
                if bucket.bore else None
        if linkage.relief_pressure > 0.0 and lift.bore > 0.0:
            cap = lift_capacity(linkage, sweep, weights=True)
            st['lift_capacity_min'] = float(np.min(cap))
            st['lift_capacity_at_ground'] = float(cap[0])
            st['lift_capacity_at_max'] = float(cap[-1])
    if linkage.relief_pressure > 0.0 and bucket.bore > 0.0 and lift.bore > 0.0:
        try:
            brk = breakout_force(linkage, weights=True)
            st['breakout_bucket_cylinder'] = brk.by_bucket_cylinder
            st['breakout_lift_cylinders'] = brk.by_lift_cylinders
            st['breakout_effective'] = brk.effective
        except (ValueError, KinematicsError):
            brk = None
    else:
        brk = None
    pins: dict[str, Any] = {}
    if mass > 0.0 and carry_th2 is not None:
        r3 = float(inverse(m, carry_th2, m.initial.theta14, check_stroke=False).r3)
        if m.r3_min <= r3 <= m.r3_max:
            result = pin_forces_with_weights(linkage, forward(m, r3, m.r8_max),
                                             payload_force(linkage, mass), 'load')
            pins['carry'] = {k: float(v) for k, v in result.magnitudes().items()}
    if brk is not None:
        result = pin_forces_with_weights(linkage, brk.state, (0.0, -brk.effective), brk.local)
        pins['breakout'] = {k: float(v) for k, v in result.magnitudes().items()}
    out['member_weights'] = {'statics': st, 'pin_forces': pins}
    if linkage.machine is None:
        notes.append('no machine: section: no static tipping load or rated operating capacity')
        return out
    try:
        out['tipping'] = rated_operating_capacity(linkage)
    except (DynamicsError, KinematicsError, ValueError) as exc:
        notes.append(f'tipping: {exc}')
    return out
