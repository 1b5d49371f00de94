"""
Statics of the front end: cylinder forces by virtual work, pin forces per body.

The linkage has two degrees of freedom, q = (th2, th14): the lift-arm angle
and the bucket angle relative to the lift arm.  The cylinders' lengths
depend on them through the loops (Eqs. 4-15):

* dr3/dth2 = -r2 sin(th3 - th2) (loop 1, projected on r3), dr3/dth14 = 0;
* dr8 = -r9 sin(th8 - th9) dth9 - r10 sin(th8 - th10) dth2 (loop 2,
  projected on r8), with dth9 = dth12 + dth2 (bellcrank rigid) and
  dth12/dth14 = -r14 sin(th13 - th14) / (r12 sin(th13 - th12)) (loop 3,
  projected on r13).

A force W at a bucket point P does virtual work W . dP with
dP/dth2 = i (P - A) and dP/dth14 = i (P - O5).  Equilibrium (virtual work,
the cylinders' forces F positive when pushing the pins apart):

    F3 dr3 + F8 dr8 + W . dP = 0  for every (dth2, dth14),

two linear equations for F3 and F8.  The pin forces then follow from the
equilibrium of each body in turn (bucket, bellcrank, lift arm; the link and
the cylinders are two-force members), and the moment balances left over
check the virtual-work forces.  :func:`cylinder_forces` and :func:`pin_forces`
take loads on the bucket only; :func:`member_weight_forces`,
:func:`pin_forces_with_weights` and ``weights=True`` of :func:`lift_capacity`
and :func:`breakout_force` add the member weights of the description's
``bodies:`` (:mod:`~wheel_loader_kinematics.loader.dynamics` at rest).  All
functions broadcast over array States.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import reduce
import math
from typing import Any

import numpy as np
from wheel_loader_kinematics.kinematics.compound import inverse, State
from wheel_loader_kinematics.loader.dynamics import (
    DynamicPinForces,
    frame_pins,
    inverse_dynamics,
    pin_forces_dynamic,
    PinLoads,
)
from wheel_loader_kinematics.loader.geometry import (
    bucket_point,
    pin_positions,
    pose_inverse,
    require_linkage,
)
from wheel_loader_kinematics.loader.hinge import gravity, Linkage

__all__ = [
    'BREAKOUT_OFFSET',
    'Breakout',
    'PinForces',
    'breakout_force',
    'breakout_parts',
    'breakout_local',
    'cylinder_forces',
    'cylinder_jacobian',
    'lift_capacity',
    'load_local',
    'member_weight_forces',
    'pin_forces',
    'pin_forces_with_weights',
    'pins_per_joint',
    'virtual_power',
]

#: ISO 14397-2: the breakout force acts 0.1 m behind the cutting-edge tip.
BREAKOUT_OFFSET = 0.1

Pair = tuple[Any, Any]


def _cross(a: Pair, b: Pair) -> Any:
    return a[0] * b[1] - a[1] * b[0]


def _sub(a: Pair, b: Pair) -> Pair:
    return (np.asarray(a[0]) - b[0], np.asarray(a[1]) - b[1])


def _unit(a: Pair) -> Pair:
    n = np.hypot(a[0], a[1])
    return (a[0] / n, a[1] / n)


def load_local(linkage: Linkage, point: str | tuple[float, float]) -> tuple[float, float]:
    """
    Bucket-frame coordinates of a named load point: ``tip``, ``load``, ``mass``, ``heel``.

    ``load`` is the load centre of the description (default: midway between
    O5 and the tip), ``mass`` the bucket's centre of mass; a pair is taken as
    bucket-frame coordinates already.
    """
    if not isinstance(point, str):
        if isinstance(point[0], np.ndarray):  # a batch of designs: one point per design
            return (point[0], point[1])
        return (float(point[0]), float(point[1]))
    if point == 'tip':
        return linkage.tip
    if point == 'heel':
        return linkage.heel
    if point == 'load':
        return linkage.bucket.load_point or (0.5 * linkage.tip[0], 0.5 * linkage.tip[1])
    if point == 'mass':
        if linkage.bodies is not None:
            from wheel_loader_kinematics.loader.dynamics import body_local
            return body_local(linkage, 'bucket')
        return linkage.bucket.mass_point or load_local(linkage, 'load')
    raise ValueError(f'unknown load point {point!r} (tip, load, mass, heel or (u, w))')


def cylinder_jacobian(linkage: Linkage, state: State) -> tuple[Any, Any, Any]:
    """Return (dr3/dth2, dr8/dth2, dr8/dth14) at a State (dr3/dth14 = 0)."""
    m = require_linkage(linkage).mechanism
    s = state
    a = -m.r2 * np.sin(s.theta3 - s.theta2)
    dth12 = -m.r14 * np.sin(s.theta13 - s.theta14) / (m.r12 * np.sin(s.theta13 - s.theta12))
    k9 = -m.r9 * np.sin(s.theta8 - s.theta9)
    b = k9 - m.r10 * np.sin(s.theta8 - s.theta10)
    c = k9 * dth12
    return a, b, c


def _generalized(linkage: Linkage, state: State, force: Pair, local: tuple[float, float]
                 ) -> tuple[Any, Any, Pair]:
    """Generalised forces (Q2, Q14) of a force at a bucket point, and the point."""
    pins = pin_positions(linkage, state)
    p = bucket_point(linkage, state, local).position
    a = (linkage.origin[0], linkage.origin[1])
    rel_a = _sub(p, a)
    rel_o = _sub(p, pins['O5'])
    # dP/dq = i (P - pivot) = (-(z), x): W . dP/dq = cross(P - pivot, W).
    return _cross(rel_a, force), _cross(rel_o, force), p


def cylinder_forces(linkage: Linkage, state: State, force: Pair,
                    point: str | tuple[float, float] = 'load') -> tuple[Any, Any]:
    """
    Total cylinder forces (N, + pushing) that hold a force on the bucket.

    ``force`` (fx, fz) in N acts at ``point`` (see :func:`load_local`); for
    a payload of mass m use (0, -m g).  Virtual work: with Q the generalised
    forces of the load and (a, b, c) from :func:`cylinder_jacobian`,
    F8 = -Q14 / c and F3 = -(Q2 + b F8) / a.  The lift force is that of all
    lift cylinders together (divide by their count for one).
    """
    require_linkage(linkage)
    local = load_local(linkage, point)
    q2, q14, _ = _generalized(linkage, state, force, local)
    a, b, c = cylinder_jacobian(linkage, state)
    f8 = -q14 / c
    f3 = -(q2 + b * f8) / a
    return f3, f8


def virtual_power(linkage: Linkage, state: State, force: Pair,
                  point: str | tuple[float, float] = 'load') -> Any:
    """Sum of the powers F3 r3' + F8 r8' + W . v_P at a moving State (W)."""
    require_linkage(linkage)
    f3, f8 = cylinder_forces(linkage, state, force, point)
    v = bucket_point(linkage, state, load_local(linkage, point)).velocity
    return f3 * state.r3_dot + f8 * state.r8_dot + force[0] * v[0] + force[1] * v[1]


@dataclass(frozen=True)
class PinForces(PinLoads):
    """
    Pin and cylinder forces of one load case (N), with the equilibrium residuals.

    ``pins[name]`` is (fx, fz) acting on the first body named:

    A: front frame on lift arm; B: front frame on lift cylinder; C: lift
    cylinder on lift arm; D: front frame (the lift arm, if the bucket
    cylinder is based on it) on bucket cylinder; E: bucket cylinder on
    bellcrank; F: lift arm on bellcrank; G: link on bellcrank; H: link on
    bucket; O5: lift arm on bucket.  Every force is the planar model's
    total over the parallel members (two lift arms share A and O5, the
    lift cylinders B and C); :meth:`per_pin` divides by
    :func:`pins_per_joint`.

    ``lift_force``/``bucket_force`` are the cylinders' total forces (+ push),
    ``link_force`` the link's (+ tension).  ``residuals[body]`` is
    (abs(sum of forces), abs(sum of moments)) divided by the largest force (and
    that times the largest lever) acting on the body.  ``frame_pins``: the
    pins between the front end and the front frame (A, B and D; A and B when
    the bucket cylinder is based on the lift arm).
    """

    pins: dict[str, Pair]
    lift_force: Any
    bucket_force: Any
    link_force: Any
    residuals: dict[str, tuple[Any, Any]]
    frame_pins: tuple[str, ...] = ('A', 'B', 'D')

    def per_pin(self, counts: dict[str, int]) -> dict[str, Any]:
        """Return the force magnitude on one pin (N): the total / the pins sharing it."""
        return {k: v / counts[k] for k, v in self.magnitudes().items()}


def pins_per_joint(linkage: Linkage) -> dict[str, int]:
    """
    How many pins share each joint's total force in the planar model.

    A and O5: one per lift arm (``Linkage.lift_arms``); B and C: one per
    lift cylinder; D and E: one per bucket cylinder; F, G and H: one per
    bellcrank and link (``Linkage.bellcranks``).  Equal sharing assumes the
    parallel members are alike and loaded symmetrically.
    """
    require_linkage(linkage)
    lift, bucket = linkage.cylinders()
    return {'A': linkage.lift_arms, 'O5': linkage.lift_arms, 'B': lift.count, 'C': lift.count,
            'D': bucket.count, 'E': bucket.count, 'F': linkage.bellcranks,
            'G': linkage.bellcranks, 'H': linkage.bellcranks}


def pin_forces(linkage: Linkage, state: State, force: Pair,
               point: str | tuple[float, float] = 'load') -> PinForces:
    """
    Pin forces of every joint for a force on the bucket (per-body equilibrium).

    Bucket: moments about O5 give the link force, forces give O5.
    Bellcrank: forces give F (its moment balance is a check).  Lift arm:
    forces give A (its moment balance about A is a check).  The cylinder
    forces come from :func:`cylinder_forces` (virtual work).
    """
    require_linkage(linkage)
    local = load_local(linkage, point)
    f3, f8 = cylinder_forces(linkage, state, force, point)
    pins = pin_positions(linkage, state)
    p = bucket_point(linkage, state, local).position
    w = (np.asarray(force[0], dtype=float), np.asarray(force[1], dtype=float))
    a, c, d, e = linkage.origin, pins['C'], pins['D'], pins['E']
    f, g, h, o5, b = pins['F'], pins['G'], pins['H'], pins['O5'], pins['B']
    u_bc = _unit(_sub(c, b))
    u_de = _unit(_sub(e, d))
    u_hg = _unit(_sub(g, h))
    # Bucket: W at P, link tension s along H -> G at H, pin O5.
    s = -_cross(_sub(p, o5), w) / _cross(_sub(h, o5), u_hg)
    f_h = (s * u_hg[0], s * u_hg[1])
    r_o5 = (-(w[0] + f_h[0]), -(w[1] + f_h[1]))
    # Bellcrank: cylinder at E, link at G (tension pulls G toward H), pin F.
    f_e = (f8 * u_de[0], f8 * u_de[1])
    f_g = (-s * u_hg[0], -s * u_hg[1])
    r_f = (-(f_e[0] + f_g[0]), -(f_e[1] + f_g[1]))
    # Lift arm: lift cylinder at C, bellcrank at F, bucket at O5, frame at A.
    f_c = (f3 * u_bc[0], f3 * u_bc[1])
    # With the bucket cylinder based on the lift arm, the arm carries D's reaction.
    on_arm = linkage.bucket_cylinder_base == 'lift_arm'
    f_d = (-f_e[0], -f_e[1]) if on_arm else (0.0, 0.0)
    r_a = (-(f_c[0] - r_f[0] - r_o5[0] + f_d[0]), -(f_c[1] - r_f[1] - r_o5[1] + f_d[1]))

    def residual(forces: list[tuple[Pair, Pair]], pivot: Pair) -> tuple[Any, Any]:
        fx = sum(fv[0] for _, fv in forces)
        fz = sum(fv[1] for _, fv in forces)
        moment = sum(_cross(_sub(at, pivot), fv) for at, fv in forces)
        scale = reduce(np.maximum, [np.hypot(fv[0], fv[1]) for _, fv in forces])
        lever = reduce(np.maximum, [np.hypot(*_sub(at, pivot)) for at, _ in forces])
        return np.hypot(fx, fz) / scale, np.abs(moment) / (scale * lever)

    neg = lambda v: (-v[0], -v[1])  # noqa: E731
    residuals = {
        'bucket': residual([(p, w), (h, f_h), (o5, r_o5)], o5),
        'bellcrank': residual([(e, f_e), (g, f_g), (f, r_f)], f),
        'lift_arm': residual([(c, f_c), (f, neg(r_f)), (o5, neg(r_o5)), (a, r_a)]
                             + ([(d, f_d)] if on_arm else []), a),
        'front_end': residual([(p, w), (a, r_a), (b, f_c)]
                              + ([] if on_arm else [(d, f_e)]), a),
    }
    return PinForces(
        pins={'A': r_a, 'B': f_c, 'C': f_c, 'D': f_e, 'E': f_e, 'F': r_f, 'G': f_g, 'H': f_h,
              'O5': r_o5},
        lift_force=f3, bucket_force=f8, link_force=s, residuals=residuals,
        frame_pins=frame_pins(linkage))


def lift_capacity(linkage: Linkage, state: State,
                  pressure: float | None = None,
                  point: str | tuple[float, float] = 'load', *, weights: bool = False) -> Any:
    """
    Largest vertical load (N) the lift cylinders can hold at a bucket point.

    The bucket cylinder is held; the lift cylinders act at ``pressure`` (Pa,
    default the description's relief pressure) on the piston side (or the
    rod side if holding needs pulling).  Capacity = available force / force
    needed per newton of load (virtual work); ``inf`` where the lift
    cylinders carry none of the load.  ``weights=True``: the cylinders also
    hold the member weights (:func:`member_weight_forces`), F3 = F3_w +
    L f3 for a load L, and the capacity is the largest L >= 0 that keeps F3
    within the available force (0 if the weights alone exceed it).
    """
    require_linkage(linkage)
    lift, _ = linkage.cylinders()
    p = linkage.relief_pressure if pressure is None else pressure
    f3_unit, _ = cylinder_forces(linkage, state, (0.0, -1.0), point)
    f3_w = member_weight_forces(linkage, state)[0] if weights else 0.0
    return _capacity(f3_unit, f3_w, p * lift.piston_area, p * lift.annulus_area)


def _capacity(unit: Any, held: Any, push: float, pull: float) -> Any:
    """Largest load L >= 0 with held + L unit within [-pull, push] (N; inf if unit = 0)."""
    unit = np.asarray(unit, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        cap = np.where(unit >= 0.0, (push - held) / unit, (pull + held) / -unit)
    cap = np.where(unit == 0.0, math.inf, np.maximum(cap, 0.0))
    return float(cap) if cap.ndim == 0 else cap


@dataclass(frozen=True)
class Breakout:
    """
    Breakout force (ISO 14397-2) by the bucket and by the lift cylinders (N).

    ``by_bucket_cylinder``: rolling the bucket back with the lift arm held;
    ``by_lift_cylinders``: lifting with the bucket held, which is also the
    largest edge force the held lift arm can take.  The machine sustains the
    smaller of the two (:attr:`effective`) without opening a relief valve.
    """

    by_bucket_cylinder: float
    by_lift_cylinders: float
    state: State
    point: tuple[float, float]   # machine-frame position where it acts
    local: tuple[float, float]   # the same point in the bucket frame

    @property
    def effective(self) -> float:
        """Return the smaller breakout force, sustained with both circuits at the pressure."""
        return min(self.by_bucket_cylinder, self.by_lift_cylinders)


def breakout_force(linkage: Linkage,
                   pressure: float | None = None, *, weights: bool = False) -> Breakout:
    """
    Breakout force at the cutting edge, bucket floor on the ground (ISO 14397-2).

    Pose: bucket floor horizontal with the cutting edge at ground level.
    The vertical upward force acts ``BREAKOUT_OFFSET`` (0.1 m) behind the tip
    along the floor.  By the bucket cylinder (rollback, lift cylinders
    held): available bucket-cylinder force / force per newton; by the lift
    cylinders (bucket cylinder held): likewise.  Pressure default: the
    description's relief pressure.  ``weights=True``: the cylinders also
    hold the member weights in that pose (the force each circuit has left
    for breakout is its available force less the weights' share).
    """
    require_linkage(linkage)
    by_bucket, by_lift, state, local = breakout_parts(linkage, pressure, weights=weights)
    where = bucket_point(linkage, state, local).position
    return Breakout(by_bucket_cylinder=float(by_bucket), by_lift_cylinders=float(by_lift),
                    state=state, point=(float(where[0]), float(where[1])), local=local)


def breakout_parts(linkage: Linkage, pressure: float | None = None, *,
                   weights: bool = False) -> tuple[Any, Any, State, tuple[Any, Any]]:
    """
    Return (by bucket cylinder, by lift cylinders, pose, bucket point) of :func:`breakout_force`.

    The same figures as arrays when ``linkage`` is a batch of designs
    (:mod:`~wheel_loader_kinematics.loader.batch`).
    """
    lift, bucket = linkage.cylinders()
    p = linkage.relief_pressure if pressure is None else pressure
    state = pose_inverse(linkage, 0.0, 0.0, check_stroke=False)
    local = breakout_local(linkage)
    # The bucket pushes the material up: the material pushes the bucket down.
    f3, f8 = cylinder_forces(linkage, state, (0.0, -1.0), local)
    f3_w, f8_w = member_weight_forces(linkage, state) if weights else (0.0, 0.0)

    def capacity(unit: Any, held: Any, cyl: Any) -> Any:
        return _capacity(unit, held, p * cyl.piston_area, p * cyl.annulus_area)

    return capacity(f8, f8_w, bucket), capacity(f3, f3_w, lift), state, local


def breakout_local(linkage: Linkage) -> tuple[float, float]:
    """Bucket-frame point ``BREAKOUT_OFFSET`` behind the tip along the floor."""
    tx, tz = linkage.tip
    hx, hz = linkage.heel
    hypot = np.hypot if isinstance(tx, np.ndarray) else math.hypot  # arrays: a batch
    n = hypot(tx - hx, tz - hz)
    return (tx - BREAKOUT_OFFSET * (tx - hx) / n, tz - BREAKOUT_OFFSET * (tz - hz) / n)


def payload_force(linkage: Linkage, mass: float | None = None) -> Pair:
    """Gravity force (N) of a payload (default: the rated load) as (fx, fz)."""
    m = linkage.bucket.rated_load if mass is None else mass
    return (0.0, -m * gravity())


def member_weight_forces(linkage: Linkage, state: State) -> tuple[Any, Any]:
    """
    Cylinder forces (N, + push) that hold the member weights alone at a pose.

    The bodies of the description (lift arm, bellcrank, link, empty bucket,
    cylinder barrels and rods) at rest in the State's pose (its rates are
    ignored): :func:`~wheel_loader_kinematics.loader.dynamics.inverse_dynamics`
    at q' = q'' = 0, the virtual work of the weights.  Raises
    :class:`~wheel_loader_kinematics.loader.dynamics.DynamicsError` without
    ``bodies:``.  Add :func:`cylinder_forces` of a payload for the total.
    """
    require_linkage(linkage)
    rest = inverse(linkage.mechanism, state.theta2, state.theta14, check_stroke=False)
    return inverse_dynamics(linkage, rest)


def pin_forces_with_weights(linkage: Linkage, state: State, force: Pair,
                            point: str | tuple[float, float] = 'load') -> DynamicPinForces:
    """
    Pin forces for a force on the bucket with the member weights, at rest.

    Newton-Euler of all eight bodies
    (:func:`~wheel_loader_kinematics.loader.dynamics.pin_forces_dynamic`) at
    the State's pose with zero rates; the pins are named as in
    :class:`PinForces` (B and D act on the cylinder barrels, C and E from
    the rods).
    """
    require_linkage(linkage)
    rest = inverse(linkage.mechanism, state.theta2, state.theta14, check_stroke=False)
    return pin_forces_dynamic(linkage, rest, 0.0, force, load_local(linkage, point))
