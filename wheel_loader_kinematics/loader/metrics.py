"""
Design metrics of a loader front end, with ISO 7131 terms where they exist.

All metrics are computed from the kinematics (closed form, no integration)
of a :class:`~wheel_loader_kinematics.loader.hinge.Linkage`; angles are
returned in radians, lengths in metres, forces in newtons.  The definitions
(see the manual, doc/machine.md, "Design metrics"):

* *hinge pin height* (ISO 7131): bucket pivot O5 above the ground, at
  maximum lift;
* *dump clearance at maximum height and 45 deg discharge* (ISO 7131): the
  cutting-edge tip above the ground with the lift arm at full lift and the
  bucket floor 45 deg below horizontal; *dump reach* there: the tip ahead
  of the machine's foremost point (``front_x``);
* *discharge angle at maximum height*: the largest angle of the floor below
  horizontal the bucket cylinder's stroke gives at full lift;
* *rollback (tilt-back) angle* at ground level, in the carry position and
  at maximum height: the largest floor angle above horizontal the bucket
  cylinder's stroke gives; at ground level (ISO 7131) with the lift arm
  lowered until the rolled-back bucket rests on the ground (its lowest
  point at ground level), or fully lowered if it cannot reach the ground
  within the lift stroke;
* *digging depth* (ISO 7131): tip below the ground at the lowest lift-arm
  position with the floor horizontal;
* *levelling*: with the bucket cylinder held over the full lift (the
  parallel-lift property of the linkage), the *change* of the floor angle
  (end minus start) and its *range* (largest minus smallest on the way);
* *transmission angle* of each loop: angle between the two links of its
  dyad folded into [0, 90 deg]; 0 is a dead point;
* *stroke used*: span of cylinder lengths the working cycle needs (dig pose
  with the floor on the ground, full rollback = bucket cylinder fully
  extended, full lift, 45 deg dump at maximum height), against the
  available stroke; a duty pose the strokes cannot reach is listed as
  unreachable and adds nothing to the stroke used.

Extrema over the lift or the stroke rectangle are found on a sample grid
and then refined to the continuous extremum by a bounded search
(``scipy.optimize.minimize_scalar``, bounded, between the grid neighbours
of the best sample; for the transmission angles a bounded 2-D search,
``scipy.optimize.minimize`` L-BFGS-B, over the stroke rectangle).
"""

from __future__ import annotations

from collections.abc import Callable
import math
from typing import Any

import numpy as np
from scipy.optimize import brentq, minimize, minimize_scalar
from wheel_loader_kinematics.kinematics.compound import (
    branch_of,
    closes,
    DEAD_POINT_ANGLE,
    forward,
    inverse,
    KinematicsError,
    lift_arm_crank_angle,
    State,
    track_forward,
)
from wheel_loader_kinematics.kinematics.mechanism import Branch, Mechanism
from wheel_loader_kinematics.loader.geometry import (
    _arm_geometry,
    bucket_angle,
    bucket_point,
    lift_arm_angle,
    pin_positions,
    pose_inverse,
    require_linkage,
    tip_kinematics,
)
from wheel_loader_kinematics.loader.hinge import Linkage
from wheel_loader_kinematics.loader.polygon import iso7546_heap_area, polygon_moments
from wheel_loader_kinematics.loader.statics import (
    breakout_force,
    cylinder_forces,
    lift_capacity,
    payload_force,
    pin_forces,
    pins_per_joint,
)

__all__ = [
    'DISCHARGE_ANGLE',
    'bucket_capacity',
    'design_metrics',
    'full_lift_pose',
    'levelling',
    'lift_sweep',
    'mass_figures',
    'pose_at',
    'refine_extremum',
    'refine_rectangle',
    'rollback_at_ground',
    'signed_samples',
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
    """Lift-arm angle th2 at a lift-cylinder length (loop 1 alone, the mechanism's branch)."""
    return float(lift_arm_crank_angle(linkage.mechanism, float(r3)))


def full_lift_pose(linkage: Linkage, floor_angle: Any) -> State:
    """
    State at maximum height (the lift cylinder at its full stroke), floor at ``floor_angle``.

    At -:data:`DISCHARGE_ANGLE` it is the pose of ISO 7131's dump clearance and reach.
    """
    return pose_at(linkage, _theta2_of_r3(linkage, linkage.mechanism.r3_max), floor_angle)


def lift_sweep(linkage: Linkage, r8: float, samples: int = 81) -> State:
    """Full lift (r3 from min to max) with the bucket cylinder held at ``r8``."""
    m = linkage.mechanism
    r3 = np.linspace(m.r3_min, m.r3_max, samples)
    return track_forward(m, r3, np.full_like(r3, r8))


def signed_samples(values: Any, kind: str) -> tuple[float, np.ndarray]:
    """
    Return (sign, sign * values) for a search of the smallest: ``kind`` ``'min'`` or ``'max'``.

    A sample that is not finite reads +inf, so it is never the best (numpy's
    ``argmin`` returns the index of a NaN).
    """
    sign = 1.0 if kind == 'min' else -1.0
    signed = sign * np.asarray(values, dtype=float)
    return sign, np.where(np.isfinite(signed), signed, np.inf)


def refine_extremum(f: Callable[[float, int], float], x: Any, values: Any,
                    kind: str = 'min') -> tuple[float, float]:
    """
    Refine the extremum of samples ``values`` at grid points ``x`` to the continuous one.

    ``kind`` is ``'min'`` or ``'max'``.  ``f(v, k)`` evaluates the quantity
    at ``v`` near grid sample ``k`` (on that sample's assembly branch); the
    bounded search (``minimize_scalar``, method ``bounded``) runs between
    the grid neighbours of the best sample, and the better of the grid
    value and the search's is returned as ``(x, value)``.  A point where
    ``f`` raises or is not finite counts as no improvement.
    """
    x = np.asarray(x, dtype=float)
    sign, signed = signed_samples(values, kind)
    k = int(np.argmin(signed))
    best_x, best = float(x[k]), float(signed[k])
    lo, hi = float(x[max(k - 1, 0)]), float(x[min(k + 1, x.size - 1)])
    if hi > lo and math.isfinite(best):
        def objective(v: float) -> float:
            try:
                value = sign * float(f(v, k))
            except (KinematicsError, ValueError, ZeroDivisionError):
                return math.inf
            return value if math.isfinite(value) else math.inf

        res = minimize_scalar(objective, bounds=(lo, hi), method='bounded',
                              options={'xatol': 1e-12 * max(1.0, abs(lo), abs(hi))})
        if res.success and res.fun < best:
            best_x, best = float(res.x), float(res.fun)
    return best_x, sign * best


def _near(value: float, reference: float) -> float:
    """Return an angle shifted by whole turns next to ``reference``."""
    return value + 2.0 * math.pi * round((reference - value) / (2.0 * math.pi))


def levelling(linkage: Linkage, r8: float, samples: int = 81) -> dict[str, float]:
    """
    Floor-angle change and range over the full lift with the bucket cylinder held at ``r8``.

    ``change`` = floor angle at full lift minus at the lowest position;
    ``range`` = largest minus smallest floor angle on the way (each extremum
    refined by :func:`refine_extremum` after the ``samples`` grid).
    """
    m = linkage.mechanism
    state = lift_sweep(linkage, r8, samples)
    beta = np.unwrap(bucket_angle(linkage, state))
    r3 = np.asarray(state.r3)

    def floor(v: float, k: int) -> float:
        value = float(bucket_angle(linkage, forward(m, v, r8, branch=branch_of(state.at(k)))))
        return _near(value, float(beta[k]))

    r3_high, high = refine_extremum(floor, r3, beta, 'max')
    r3_low, low = refine_extremum(floor, r3, beta, 'min')
    return {'r8': float(r8), 'start': float(beta[0]), 'end': float(beta[-1]),
            'change': float(beta[-1] - beta[0]), 'range': high - low,
            'max': high, 'r3_at_max': r3_high, 'min': low, 'r3_at_min': r3_low}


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
        field = f'transmission_{name}'
        best = refine_rectangle(linkage, state, r3, r8, samples,
                                lambda s, field=field: getattr(s, field), 'min')
        out[name] = {'min': best[0], 'r3': best[1], 'r8': best[2],
                     'dead_point': bool(best[0] < DEAD_POINT_ANGLE)}
    return out


def refine_rectangle(linkage: Linkage, state: State, r3: np.ndarray, r8: np.ndarray,
                     samples: int, quantity: Callable[[State], Any], kind: str = 'min'
                     ) -> tuple[float, float, float]:
    """
    Refine the extremum of a quantity over a grid of the stroke rectangle.

    ``state`` holds the grid's poses at lengths ``r3``, ``r8`` (flat, the
    closed samples of a ``samples`` x ``samples`` grid).  A bounded 2-D
    search (``scipy.optimize.minimize``, Nelder-Mead with bounds) runs in
    the grid cells around the best sample, on its assembly branch; returns
    (value, r3, r8) of the better of the grid's and the search's.  A sample
    where the quantity is not finite is never the best (as in
    :func:`refine_extremum`); the value is NaN where it is finite at no sample.
    """
    m = linkage.mechanism
    sign, values = signed_samples(quantity(state), kind)
    k = int(np.argmin(values))
    branch = branch_of(state.at(k))

    def objective(v: np.ndarray) -> float:
        try:
            value = sign * float(quantity(forward(m, float(v[0]), float(v[1]),
                                                  branch=branch)))
        except (KinematicsError, ZeroDivisionError):
            return math.inf
        return value if math.isfinite(value) else math.inf

    step3 = (m.r3_max - m.r3_min) / (samples - 1)
    step8 = (m.r8_max - m.r8_min) / (samples - 1)
    bounds = [(max(m.r3_min, r3[k] - step3), min(m.r3_max, r3[k] + step3)),
              (max(m.r8_min, r8[k] - step8), min(m.r8_max, r8[k] + step8))]
    best = (float(values[k]), float(r3[k]), float(r8[k]))
    if not math.isfinite(best[0]):  # the quantity is defined at no sample: no extremum
        return math.nan, best[1], best[2]
    res = minimize(objective, np.array([r3[k], r8[k]]), method='Nelder-Mead', bounds=bounds,
                   options={'xatol': 1e-11, 'fatol': 1e-15, 'maxiter': 2000})
    if np.isfinite(res.fun) and float(res.fun) < best[0]:
        best = (float(res.fun), float(res.x[0]), float(res.x[1]))
    return sign * best[0], best[1], best[2]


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
    area = polygon_moments(pts)[0]
    b = float(np.hypot(*(pts[-1] - pts[0])))
    struck = area * width
    return {'struck': struck, 'heaped': struck + iso7546_heap_area(b) * width - b ** 3 / 24.0,
            'section': area}


def forward_where_closed(mech: Mechanism, r3: np.ndarray, r8: np.ndarray,
                         branch: Branch | None = None) -> tuple[State | None, np.ndarray]:
    """
    Forward kinematics of the samples that close; returns (State, mask of those).

    The mask is :func:`~wheel_loader_kinematics.kinematics.compound.closes` on ``branch``
    (default: the initial configuration's); the State is None if no sample closes.
    """
    r3, r8 = np.broadcast_arrays(np.asarray(r3, dtype=float), np.asarray(r8, dtype=float))
    r3, r8 = r3.ravel(), r8.ravel()
    mask = closes(mech, r3, r8, branch=branch)
    if not mask.any():
        return None, mask
    return forward(mech, r3[mask], r8[mask], branch=branch), mask


def _r3_of_theta2(linkage: Linkage, theta2: float) -> float:
    """Lift-cylinder length at a lift-arm angle (loop 1 only)."""
    m = linkage.mechanism
    return float(inverse(m, theta2, m.initial.theta14, check_stroke=False).r3)


def _floor_extremes(linkage: Linkage, r3: float, refine: bool = True
                    ) -> tuple[tuple[float, float], tuple[float, float]]:
    """
    Extreme floor angles over the bucket-cylinder stroke at a lift-cylinder length.

    Returns ((r8, smallest angle), (r8, largest angle)), each refined by
    :func:`refine_extremum` after a 201-sample grid (the grid's alone with
    ``refine=False``); NaN where no pose closes.
    """
    m = linkage.mechanism
    r8 = np.linspace(m.r8_min, m.r8_max, 201)
    state, mask = forward_where_closed(m, np.full_like(r8, r3), r8)
    if state is None:
        return (math.nan, math.nan), (math.nan, math.nan)
    r8 = r8[mask]
    beta = np.asarray(bucket_angle(linkage, state))

    def floor(v: float, k: int) -> float:
        value = float(bucket_angle(linkage, forward(m, r3, v, branch=branch_of(state.at(k)))))
        return _near(value, float(beta[k]))

    if not refine:
        low, high = int(np.argmin(beta)), int(np.argmax(beta))
        return (float(r8[low]), float(beta[low])), (float(r8[high]), float(beta[high]))
    return refine_extremum(floor, r8, beta, 'min'), refine_extremum(floor, r8, beta, 'max')


def _at_r8_extremes(linkage: Linkage, theta2: float) -> tuple[float, float]:
    """Extreme floor angles over the bucket-cylinder stroke at a lift-arm angle."""
    low, high = _floor_extremes(linkage, _r3_of_theta2(linkage, theta2))
    return low[1], high[1]


def _bucket_points(linkage: Linkage) -> list[tuple[float, float]]:
    """Bucket-frame points whose lowest one rests on the ground: outline, tip, heel."""
    return [*linkage.outline, linkage.tip, linkage.heel]


def lowest_bucket_point(linkage: Linkage, state: State) -> float:
    """Height (machine frame) of the lowest bucket point (outline, tip, heel) of one pose."""
    return min(float(bucket_point(linkage, state, p).position[1])
               for p in _bucket_points(linkage))


def rollback_at_ground(linkage: Linkage, samples: int = 41
                       ) -> dict[str, Any]:
    """
    Rollback (tilt-back) angle at ground level in the sense of ISO 7131.

    The bucket is rolled back as far as the bucket-cylinder stroke allows
    (largest floor angle, :func:`_floor_extremes`) and the lift arm lowered
    until that bucket rests on the ground: its lowest point (outline, tip,
    heel) at ground level.  The lift-cylinder length of that pose is the
    first root, coming down from full lift, of lowest point - ground
    (``brentq`` after a ``samples`` grid); if the rolled-back bucket stays
    above the ground with the arm fully lowered, the arm is fully lowered
    (``on_ground`` False, ``clearance`` > 0).  Returns ``angle`` (rad),
    ``r3``, ``r8``, ``theta2``, ``clearance`` (lowest point above the
    ground, m) and ``on_ground``.
    """
    require_linkage(linkage)
    m = linkage.mechanism

    def rolled_back(r3: float, refine: bool = True) -> tuple[float, float, State]:
        _, (r8, angle) = _floor_extremes(linkage, r3, refine)
        if not math.isfinite(angle):
            raise KinematicsError('loop3_open', f'no bucket pose closes at r3 = {r3:.4f} m')
        return r8, angle, forward(m, r3, r8)

    def clearance(r3: float, refine: bool = True) -> float:
        return lowest_bucket_point(linkage, rolled_back(r3, refine)[2]) - linkage.ground_z

    # Lowering the arm: from the stroke end with the higher bucket pivot to the lower one.
    ends = (m.r3_min, m.r3_max)
    rho, gamma = _arm_geometry(linkage)  # O5 = A + rho e^(i (th2 + gamma)): loop 1 alone
    pivot = [linkage.origin[1] + rho * math.sin(_theta2_of_r3(linkage, v) + gamma) for v in ends]
    top, bottom = (ends[1], ends[0]) if pivot[1] >= pivot[0] else ends
    grid = np.linspace(top, bottom, samples)
    # The scan takes the grid's rollback; the root and the result the refined one.
    heights = [clearance(float(v), refine=False) for v in grid]
    r3 = None
    for k in range(1, samples):
        if not heights[k - 1] > 0.0 >= heights[k]:
            continue
        above, below = clearance(float(grid[k - 1])), clearance(float(grid[k]))
        if above > 0.0 >= below:
            r3 = float(grid[k]) if below == 0.0 else brentq(
                clearance, float(grid[k - 1]), float(grid[k]), xtol=1e-13)
            break
    if r3 is None:
        if min(heights) <= 0.0:
            raise KinematicsError('loop3_open', 'the rolled-back bucket is below the ground '
                                  'over the whole lift (check ground_z)')
        r3 = float(bottom)
    r8, angle, state = rolled_back(r3)
    height = lowest_bucket_point(linkage, state) - linkage.ground_z
    return {'angle': angle, 'r3': r3, 'r8': r8, 'theta2': float(state.theta2),
            'clearance': height, 'on_ground': bool(abs(height) < 1e-9)}


def design_metrics(linkage: Linkage, *, samples: int = 81,
                   load_mass: float | None = None) -> dict[str, Any]:
    """
    Compute every design metric of a linkage as a nested dict (SI units, rad).

    Sections: ``lift_arm``, ``dump``, ``rollback``, ``digging``,
    ``levelling``, ``transmission``, ``strokes``, ``bucket_range``,
    ``statics``, ``capacity``.  Poses a stroke cannot reach are reported as
    ``None`` with a note in ``notes``.
    """
    require_linkage(linkage)
    m = linkage.mechanism
    notes: list[str] = []
    ground = linkage.ground_z
    th2_lo, th2_hi = _theta2_of_r3(linkage, m.r3_min), _theta2_of_r3(linkage, m.r3_max)
    low = pose_at(linkage, th2_lo, 0.0)
    high = full_lift_pose(linkage, 0.0)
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
    state45 = full_lift_pose(linkage, -DISCHARGE_ANGLE)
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
    rollback: dict[str, Any] = {}
    try:
        at_ground = rollback_at_ground(linkage)
    except KinematicsError as exc:
        at_ground = None
        notes.append(f'rollback at ground: {exc}')
    rollback['ground'] = None if at_ground is None else at_ground['angle']
    for key, th2 in (('carry', carry_th2), ('max_height', th2_hi),
                     ('dig_pose', None if dig is None else float(dig.theta2))):
        rollback[key] = None if th2 is None else _at_r8_extremes(linkage, th2)[1]
    rollback['ground_pose'] = at_ground
    if at_ground is not None and not at_ground['on_ground']:
        notes.append('rollback at ground: with the lift arm fully lowered the rolled-back '
                     f"bucket's lowest point stays {at_ground['clearance']:.3f} m above the "
                     'ground; the angle is taken there')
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

    # Strokes: duty poses; a pose outside the strokes is unreachable, not stroke.
    duty: dict[str, tuple[float, float] | None] = {}
    candidates = {} if dig is None else {'dig': (float(dig.r3), float(dig.r8))}
    candidates['dump_45_max_height'] = (float(state45.r3), float(state45.r8))
    unreachable: list[str] = []
    for key, (r3, r8) in candidates.items():
        if m.r8_min - 1e-9 <= r8 <= m.r8_max + 1e-9 and m.r3_min - 1e-9 <= r3 \
                <= m.r3_max + 1e-9:
            duty[key] = (r3, r8)
        else:
            duty[key] = None
            unreachable.append(key)
            notes.append(f'duty pose {key} needs r3 = {r3:.3f} m, r8 = {r8:.3f} m: outside '
                         'the strokes, unreachable')
    lift, bucket = linkage.cylinders()
    # Full rollback and full lift use the stroke ends by definition.
    reached = [v for v in duty.values() if v is not None]
    r3_need = [v[0] for v in reached] + [m.r3_max]
    r8_need = [v[1] for v in reached] + [m.r8_max]
    # With no duty pose reachable the span is unknown, not zero.
    out['strokes'] = {
        'duty_poses': duty,
        'unreachable': unreachable,
        'lift': {'available': lift.stroke,
                 'used': max(r3_need) - min(r3_need) if reached else None,
                 'min_length': lift.min_length, 'max_length': lift.max_length},
        'bucket': {'available': bucket.stroke,
                   'used': max(r8_need) - min(r8_need) if reached else None,
                   'min_length': bucket.min_length, 'max_length': bucket.max_length,
                   'needed_min': min(r8_need) if reached else None,
                   'needed_max': max(r8_need) if reached else None},
    }

    r3g, r8g = np.meshgrid(np.linspace(m.r3_min, m.r3_max, 41),
                           np.linspace(m.r8_min, m.r8_max, 41), indexing='ij')
    grid, closed = forward_where_closed(m, r3g, r8g)
    out['bucket_range'] = {}
    if grid is not None:
        flat3, flat8 = r3g.ravel()[closed], r8g.ravel()[closed]
        for key, quantity in (('theta14', lambda s: s.theta14),
                              ('floor_angle', lambda s: bucket_angle(linkage, s))):
            for kind in ('min', 'max'):
                out['bucket_range'][f'{key}_{kind}'] = refine_rectangle(
                    linkage, grid, flat3, flat8, 41, quantity, kind)[0]
    out['statics'] = _statics_summary(linkage, load_mass, samples)
    out['pin_forces'] = _pin_force_cases(linkage, load_mass, carry_th2)
    out['capacity'] = bucket_capacity(linkage)
    out.update(mass_figures(linkage, load_mass, samples, carry_th2, notes))
    out['notes'] = notes
    return out


def _theta2_at_pin_height(linkage: Linkage, z: float) -> float | None:
    """Lift-arm angle at which the bucket pivot O5 is at height z (machine frame)."""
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
    r3 = np.asarray(sweep.r3)

    def refined(quantity: Callable[[State], Any], values: Any, kind: str) -> float:
        def at(v: float, k: int) -> float:
            return float(quantity(forward(m, v, m.r8_max, branch=branch_of(sweep.at(k)))))
        return refine_extremum(at, r3, values, kind)[1]

    def lift_force(s: State) -> Any:
        return cylinder_forces(linkage, s, force, 'load')[0]

    def bucket_force(s: State) -> Any:
        return cylinder_forces(linkage, s, force, 'load')[1]

    out['hold_lift_force_max'] = refined(lambda s: np.abs(lift_force(s)), np.abs(f3), 'max')
    out['hold_bucket_force_max'] = refined(lambda s: np.abs(bucket_force(s)), np.abs(f8),
                                           'max')
    out['hold_lift_pressure_max'] = refined(
        lambda s: lift.pressure(lift_force(s)), lift.pressure(f3), 'max') if lift.bore else None
    out['hold_bucket_pressure_max'] = refined(
        lambda s: bucket.pressure(bucket_force(s)), bucket.pressure(f8), 'max') \
        if bucket.bore else None
    if linkage.relief_pressure > 0.0 and lift.bore > 0.0:
        cap = lift_capacity(linkage, sweep)
        out['lift_capacity_min'] = refined(lambda s: lift_capacity(linkage, s), cap, 'min')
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
    Return pin-force magnitudes (N) of two load cases, in total and per pin.

    ``carry``: the rated load (or ``load_mass``) at the load centre, bucket
    pivot at the carry height, bucket cylinder fully extended.
    ``breakout``: the effective breakout force (the smaller of bucket and
    lift cylinders at the relief pressure), acting down on the bucket 0.1 m
    behind the tip, in the dig pose.  Each case has ``total`` (the planar
    model's force at the joint: the sum over the parallel lift arms,
    cylinders, bellcranks and links), ``per_pin`` (``total`` divided by the
    pins that share it, :func:`~wheel_loader_kinematics.loader.statics.pins_per_joint`:
    what one pin is sized for) and the link force (+ tension), total and per
    link; ``pins_per_joint`` gives the divisors.
    """
    m = linkage.mechanism
    counts = pins_per_joint(linkage)
    out: dict[str, Any] = {'pins_per_joint': counts}

    def case(result: Any) -> dict[str, Any]:
        total = {k: float(v) for k, v in result.magnitudes().items()}
        return {'total': total, 'per_pin': {k: v / counts[k] for k, v in total.items()},
                'link_total': float(result.link_force),
                'link_per_link': float(result.link_force) / counts['G']}

    mass = linkage.bucket.rated_load if load_mass is None else load_mass
    if mass > 0.0 and carry_th2 is not None:
        r3 = _r3_of_theta2(linkage, carry_th2)
        if m.r3_min <= r3 <= m.r3_max:
            state = forward(m, r3, m.r8_max)
            out['carry'] = case(pin_forces(linkage, state, payload_force(linkage, mass), 'load'))
    if linkage.relief_pressure > 0.0 and all(c.bore > 0.0 for c in linkage.cylinders()):
        try:
            brk = breakout_force(linkage)
        except (ValueError, KinematicsError):
            return out
        out['breakout'] = case(pin_forces(linkage, brk.state, (0.0, -brk.effective),
                                          brk.local))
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
