"""
Load cases of the front end: the pin loads of a front-frame finite-element analysis.

The strength calculation of a loader's working device and front frame takes
the loads of its typical working conditions, with the bucket on the ground
in the dig pose (lift arm lowered, bucket floor flat, cutting edge at ground
level: the pose of ISO 14397-2 and of
:func:`~wheel_loader_kinematics.loader.statics.breakout_force`).  The
symmetric conditions, the whole cutting edge loaded alike (the planar model
shares them equally among the parallel members), are:

* **insertion**: the bucket is driven into the pile and stalls; the pile
  holds it back with a horizontal force at the cutting-edge tip equal to
  the machine's traction limit.  With all wheels driven (a four-wheel-drive
  loader) the traction limit is the adhesion coefficient times the weight
  on all axles, F_x = mu m g (the adhesion limit of the rimpull: Wong,
  *Theory of Ground Vehicles*, 4th ed., 2008, Sec. 3.1: the maximum
  tractive effort of a tyre is the coefficient of traction times its normal
  load).  The default mu = 0.65 is the traction factor of rubber tyres in
  a quarry pit, Caterpillar Performance Handbook (ed. 44, 2014, "Tables":
  traction factors; firm earth 0.55, loose earth 0.45, concrete 0.90);
  ``m`` is the operating mass of the description's ``machine:`` section;
* **breakout**: the bucket rolls back (or the lift arm lifts) at the relief
  pressure against the material: the ISO 14397-2 breakout force, vertical,
  0.1 m behind the tip along the floor (the smaller of the bucket and the
  lift cylinders' figures, :attr:`~wheel_loader_kinematics.loader.statics.Breakout.effective`);
* **combined**: the two at once, the insertion's horizontal force with the
  breakout's vertical force, the usual third symmetric condition of loader
  strength calculations (the bucket still in the pile as it breaks out).

In the dig pose the floor is horizontal at ground level, so the tip and the
breakout point lie on one horizontal line: the combined load is one force
(-mu m g, -F_breakout) at the breakout point, where the two lines of action
meet (the moment of the horizontal force is the same about any pivot).

Each case gives the pose, the cylinder forces (virtual work,
:func:`~wheel_loader_kinematics.loader.statics.cylinder_forces`), every
pin's force by per-body equilibrium
(:func:`~wheel_loader_kinematics.loader.statics.pin_forces`) and, with a
``bodies:`` section, the same with the member weights
(:func:`~wheel_loader_kinematics.loader.statics.pin_forces_with_weights`,
Newton-Euler at rest), and whether the cylinders hold it: the pressure each
needs (piston side when pushing, annulus when pulling) against the relief
pressure.  The eccentric conditions of the same practice (the load at one
end of the cutting edge) twist the lift arms and the front frame and need a
three-dimensional model: they are outside this planar one.

The command line::

    wheel-loader-kinematics loadcases [DESCRIPTION] [--adhesion MU] [--machine-mass KG]
                                      [--breakout-force N] [--pressure PA] [--json]

Exit status 0, or 2 with one line on stderr (a bad description or option).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
import json
import math
import sys
from typing import Any

from wheel_loader_kinematics.kinematics.compound import KinematicsError, State
from wheel_loader_kinematics.kinematics.mechanism import MechanismError
from wheel_loader_kinematics.loader.dynamics import DynamicPinForces
from wheel_loader_kinematics.loader.geometry import (
    bucket_angle,
    bucket_point,
    pose_inverse,
    psi,
    require_linkage,
)
from wheel_loader_kinematics.loader.hinge import gravity, Linkage
from wheel_loader_kinematics.loader.statics import (
    breakout_force,
    breakout_local,
    pin_forces,
    pin_forces_with_weights,
    PinForces,
    pins_per_joint,
)
from wheel_loader_kinematics.subcommand import ArgumentParser, finite_or_none, run_subcommand

__all__ = [
    'CASES',
    'CaseResult',
    'DEFAULT_ADHESION',
    'CylinderCheck',
    'LoadCase',
    'LoadCases',
    'PIN_NAMES',
    'cylinder_check',
    'dig_pose',
    'load_cases',
    'main',
    'to_dict',
    'format_load_cases',
    'traction_limit',
]

#: Traction factor of rubber tyres in a quarry pit (Caterpillar Performance Handbook, ed. 44).
DEFAULT_ADHESION = 0.65

#: Largest adhesion coefficient accepted (rubber on dry concrete is about 0.9).
MAX_ADHESION = 1.5

#: The load cases, in the order they are reported.
CASES = ('insertion', 'breakout', 'combined')

#: The joints of the front end, in the order they are reported.
PIN_NAMES = ('A', 'B', 'C', 'D', 'E', 'F', 'G', 'H', 'O5')

#: A cylinder within the relief by this fraction still holds (the breakout is at the relief).
_HOLD_TOLERANCE = 1e-9

Pair = tuple[float, float]


@dataclass(frozen=True)
class LoadCase:
    """
    One external load on the bucket: ``force`` (fx, fz) in N at ``point``.

    ``point`` is in the machine frame (m), ``local`` the same point in the
    bucket frame (what the statics take).  ``force_with_weights`` is the
    load that goes with the member weights: the same, except that the
    breakout force is what the circuit has left after holding the weights
    (:func:`~wheel_loader_kinematics.loader.statics.breakout_force` with
    ``weights=True``), as in the report.
    """

    name: str
    force: Pair
    point: Pair
    local: Pair
    force_with_weights: Pair | None = None


@dataclass(frozen=True)
class CylinderCheck:
    """
    Whether the cylinders hold a case: forces (N, + push), pressures (Pa), use of the relief.

    ``lift_pressure``/``bucket_pressure`` are the pressures the cylinders
    need on their loaded side, ``None`` without a bore; the utilisations
    are those divided by ``relief_pressure``, ``None`` without a relief;
    ``holds`` is True when both are at most 1, ``None`` if not checked.
    """

    lift_force: float
    bucket_force: float
    lift_pressure: float | None
    bucket_pressure: float | None
    relief_pressure: float | None
    lift_utilisation: float | None
    bucket_utilisation: float | None
    holds: bool | None


@dataclass(frozen=True)
class CaseResult:
    """A case's load and its pin forces without and (with ``bodies:``) with member weights."""

    case: LoadCase
    without_weights: PinForces
    with_weights: DynamicPinForces | None
    check_without: CylinderCheck
    check_with: CylinderCheck | None


@dataclass(frozen=True)
class LoadCases:
    """
    Every load case of a description in the dig pose.

    ``cases[name]`` is ``None`` where the description lacks what the case
    needs (``notes`` say what); ``traction_limit`` and ``breakout`` are the
    external forces (N), ``breakout_parts`` the ISO 14397-2 figures by the
    bucket and the lift cylinders (``None`` when the force was given).
    """

    name: str
    state: State
    in_stroke: bool
    tip: Pair
    floor_angle: float
    adhesion: float
    machine_mass: float | None
    traction_limit: float | None
    breakout: float | None
    breakout_parts: dict[str, float] | None
    relief_pressure: float | None
    pins_per_joint: dict[str, int]
    cases: dict[str, CaseResult | None]
    notes: tuple[str, ...]


def traction_limit(mass: float, adhesion: float = DEFAULT_ADHESION,
                   g: float | None = None) -> float:
    """
    Largest tractive effort of a machine with every axle driven (N): mu m g.

    Wong, *Theory of Ground Vehicles* (2008), Sec. 3.1: the tractive effort
    is bounded by the coefficient of traction times the normal load on the
    driven wheels, here the whole weight (four-wheel drive, level ground).
    """
    return adhesion * mass * (gravity() if g is None else g)


def dig_pose(linkage: Linkage) -> tuple[State, bool]:
    """
    Return the dig pose (bucket floor flat, tip at ground level) and whether it is in the strokes.

    The pose of ISO 14397-2's breakout force
    (:func:`~wheel_loader_kinematics.loader.statics.breakout_parts`).
    Raises ``ValueError`` if the tip cannot reach the ground flat.
    """
    require_linkage(linkage)
    state = pose_inverse(linkage, 0.0, 0.0, check_stroke=False)
    m = linkage.mechanism
    tol = 1e-9
    inside = bool(m.r3_min - tol <= float(state.r3) <= m.r3_max + tol
                  and m.r8_min - tol <= float(state.r8) <= m.r8_max + tol)
    return state, inside


def _to_local(linkage: Linkage, state: State, point: Pair) -> Pair:
    """Bucket-frame coordinates of a machine-frame point at a State (inverse of bucket_point)."""
    o5 = bucket_point(linkage, state, (0.0, 0.0)).position
    angle = float(psi(linkage, state))
    dx, dz = point[0] - float(o5[0]), point[1] - float(o5[1])
    c, s = math.cos(angle), math.sin(angle)
    return (c * dx + s * dz, -s * dx + c * dz)


def _machine_point(linkage: Linkage, state: State, local: Pair) -> Pair:
    p = bucket_point(linkage, state, local).position
    return (float(p[0]), float(p[1]))


def cylinder_check(linkage: Linkage, lift_force: float, bucket_force: float,
                   pressure: float | None) -> CylinderCheck:
    """
    Check two cylinder forces (N, + push) against ``pressure`` (Pa) times the loaded area.

    A pushing cylinder needs F / piston area, a pulling one -F / annulus
    area (:meth:`~wheel_loader_kinematics.loader.hinge.Cylinder.pressure`).
    """
    lift, bucket = linkage.cylinders()

    def need(cyl: Any, force: float) -> float | None:
        value = float(cyl.pressure(force)) if cyl.bore > 0.0 else math.nan
        return value if math.isfinite(value) else None

    p3, p8 = need(lift, lift_force), need(bucket, bucket_force)
    relief = pressure if pressure and pressure > 0.0 else None
    u3 = None if p3 is None or relief is None else p3 / relief
    u8 = None if p8 is None or relief is None else p8 / relief
    holds = None if u3 is None or u8 is None else bool(
        max(u3, u8) <= 1.0 + _HOLD_TOLERANCE)
    return CylinderCheck(float(lift_force), float(bucket_force), p3, p8, relief, u3, u8, holds)


def _case(linkage: Linkage, state: State, case: LoadCase,
          pressure: float | None) -> CaseResult:
    plain = pin_forces(linkage, state, case.force, case.local)
    weighted = None if linkage.bodies is None else pin_forces_with_weights(
        linkage, state, case.force_with_weights or case.force, case.local)
    return CaseResult(
        case=case, without_weights=plain, with_weights=weighted,
        check_without=cylinder_check(linkage, plain.lift_force, plain.bucket_force, pressure),
        check_with=None if weighted is None else cylinder_check(
            linkage, weighted.lift_force, weighted.bucket_force, pressure))


def load_cases(linkage: Linkage, adhesion: float = DEFAULT_ADHESION, *,
               machine_mass: float | None = None, breakout: float | None = None,
               pressure: float | None = None) -> LoadCases:
    """
    Return the insertion, breakout and combined cases of a description (see the module).

    ``machine_mass`` (kg) defaults to ``machine.mass``; ``breakout`` (N) to
    the ISO 14397-2 effective breakout force at ``pressure`` (Pa, default
    the description's relief pressure), which also checks the cylinders.
    A case the description cannot give (no machine mass, no bores or
    relief) is ``None`` with a note naming the option that supplies it.
    """
    require_linkage(linkage)
    if not (math.isfinite(adhesion) and 0.0 < adhesion <= MAX_ADHESION):
        raise ValueError(f'adhesion must be a number in (0, {MAX_ADHESION:g}], got {adhesion!r}')
    for key, value in (('machine_mass', machine_mass), ('breakout', breakout),
                       ('pressure', pressure)):
        if value is not None and not (math.isfinite(value) and value > 0.0):
            raise ValueError(f'{key} must be a positive number, got {value!r}')
    notes: list[str] = []
    state, inside = dig_pose(linkage)
    if not inside:
        notes.append(f'the dig pose needs r3 = {float(state.r3):.3f} m, r8 = '
                     f'{float(state.r8):.3f} m: outside the strokes (loads computed there)')
    relief = pressure if pressure is not None else (linkage.relief_pressure or None)
    tip = _machine_point(linkage, state, linkage.tip)

    mass = machine_mass if machine_mass is not None else (
        None if linkage.machine is None else linkage.machine.mass)
    if mass is None:
        notes.append('insertion: no machine: section (operating mass); give --machine-mass')
    traction = None if mass is None else traction_limit(mass, adhesion)

    parts = None
    if breakout is None:
        lift, bucket = linkage.cylinders()
        if relief is None or lift.bore <= 0.0 or bucket.bore <= 0.0:
            notes.append('breakout: no relief pressure or cylinder bores in the description; '
                         'give --breakout-force')
        else:
            brk = breakout_force(linkage, relief)
            breakout = brk.effective
            parts = {'by_bucket_cylinder': brk.by_bucket_cylinder,
                     'by_lift_cylinders': brk.by_lift_cylinders, 'with_weights': None}
            if linkage.bodies is not None:
                parts['with_weights'] = breakout_force(linkage, relief, weights=True).effective
    if relief is None:
        notes.append('cylinders not checked: no relief pressure (give --pressure)')
    elif not all(c.bore > 0.0 for c in linkage.cylinders()):
        notes.append('cylinders not checked: the description has no cylinder bores')
    if linkage.bodies is None:
        notes.append('no bodies: section: member weights not available (pins without them '
                     'only)')

    facing = float(linkage.facing)
    brk_local = breakout_local(linkage)
    brk_point = _machine_point(linkage, state, brk_local)
    # With the weights, the circuit at the relief has less left for breakout (as in the report).
    breakout_w = breakout if parts is None or parts['with_weights'] is None \
        else parts['with_weights']
    cases: dict[str, LoadCase] = {}
    if traction is not None:
        push = -facing * traction
        cases['insertion'] = LoadCase('insertion', (push, 0.0), tip, linkage.tip)
    if breakout is not None:
        cases['breakout'] = LoadCase('breakout', (0.0, -breakout), brk_point, brk_local,
                                     (0.0, -breakout_w))
    if traction is not None and breakout is not None:
        # The horizontal force's line of action (through the tip) meets the vertical one.
        meet = (brk_point[0], tip[1])
        cases['combined'] = LoadCase('combined', (push, -breakout), meet,
                                     _to_local(linkage, state, meet), (push, -breakout_w))
    results = {name: (_case(linkage, state, cases[name], relief) if name in cases else None)
               for name in CASES}
    return LoadCases(
        name=linkage.name, state=state, in_stroke=inside, tip=tip,
        floor_angle=float(bucket_angle(linkage, state)), adhesion=adhesion,
        machine_mass=mass, traction_limit=traction, breakout=breakout, breakout_parts=parts,
        relief_pressure=relief, pins_per_joint=pins_per_joint(linkage), cases=results,
        notes=tuple(notes))


def _variant(force: Pair, forces: PinForces | DynamicPinForces, check: CylinderCheck,
             counts: dict[str, int]) -> dict[str, Any]:
    pins = {}
    for name in PIN_NAMES:
        fx, fz = (float(v) for v in forces.pins[name])
        magnitude = math.hypot(fx, fz)
        pins[name] = {'x': fx, 'z': fz, 'magnitude': magnitude,
                      'per_pin': magnitude / counts[name]}
    frame = [float(v) for v in forces.frame_load()]
    return {'force': [float(force[0]), float(force[1])],
            'lift_force': check.lift_force, 'bucket_force': check.bucket_force,
            'lift_pressure': check.lift_pressure, 'bucket_pressure': check.bucket_pressure,
            'lift_utilisation': check.lift_utilisation,
            'bucket_utilisation': check.bucket_utilisation, 'holds': check.holds,
            'pins': pins, 'frame_load': frame}


def to_dict(result: LoadCases) -> dict[str, Any]:
    """Return the load cases as plain JSON data (SI units, rad; ``None`` where undefined)."""
    s = result.state
    cases: dict[str, Any] = {}
    for name, case in result.cases.items():
        if case is None:
            cases[name] = None
            continue
        load = case.case
        cases[name] = {
            'point': list(load.point),
            'without_weights': _variant(load.force, case.without_weights, case.check_without,
                                        result.pins_per_joint),
            'with_weights': None if case.with_weights is None else _variant(
                load.force_with_weights or load.force, case.with_weights, case.check_with,
                result.pins_per_joint)}
    return {
        'description': result.name, 'adhesion': result.adhesion,
        'machine_mass': result.machine_mass, 'traction_limit': result.traction_limit,
        'breakout': None if result.breakout is None else {
            'force': result.breakout,
            **(result.breakout_parts or {'by_bucket_cylinder': None, 'by_lift_cylinders': None,
                                         'with_weights': None})},
        'relief_pressure': result.relief_pressure,
        'pose': {'r3': float(s.r3), 'r8': float(s.r8), 'theta2': float(s.theta2),
                 'theta14': float(s.theta14), 'floor_angle': result.floor_angle,
                 'tip': list(result.tip), 'in_stroke': result.in_stroke},
        'pins_per_joint': dict(result.pins_per_joint),
        'cases': cases, 'notes': list(result.notes)}


_TITLES = {'insertion': 'symmetric insertion: traction limit, horizontal, at the cutting edge',
           'breakout': 'symmetric breakout: ISO 14397-2 force, vertical, 0.1 m behind the tip',
           'combined': 'insertion and breakout together'}


def _m(value: float) -> str:
    return f'{round(value, 6) + 0.0:.3f}'   # no '-0.000' for a round-off below the ground


def _kn(value: float) -> str:
    return f'{round(value / 1e3, 6) + 0.0:9.1f}'


def _check_text(check: CylinderCheck | None) -> list[str]:
    if check is None:
        return ['n/a'] * 3

    def one(force: float, pressure: float | None, use: float | None) -> str:
        text = f'{round(force / 1e3, 6) + 0.0:.1f} kN'
        if pressure is not None:
            text += f', {pressure / 1e6:.1f} MPa'
        if use is not None:
            text += f' ({100 * use:.0f} %)'
        return text

    holds = 'not checked' if check.holds is None else ('yes' if check.holds else 'NO')
    return [one(check.lift_force, check.lift_pressure, check.lift_utilisation),
            one(check.bucket_force, check.bucket_pressure, check.bucket_utilisation), holds]


def format_load_cases(result: LoadCases) -> str:
    """Render :func:`load_cases` as plain-text tables (kN, MPa, m, deg)."""
    data = to_dict(result)
    pose = data['pose']
    lines = [f'Load cases of the front end: {result.name} (pin loads for a front-frame FE '
             'analysis)', '',
             f'Dig pose (bucket floor flat, cutting edge at ground level'
             f'{"" if result.in_stroke else "; OUTSIDE THE STROKES"}): '
             f'r3 = {pose["r3"]:.3f} m, r8 = {pose["r8"]:.3f} m, '
             f'theta2 = {math.degrees(pose["theta2"]):.1f} deg, '
             f'theta14 = {math.degrees(pose["theta14"]):.1f} deg, '
             f'tip at ({_m(pose["tip"][0])}, {_m(pose["tip"][1])}) m']
    if result.traction_limit is not None:
        lines.append(f'Traction limit: adhesion {result.adhesion:g} x {result.machine_mass:.0f} '
                     f'kg x g = {result.traction_limit / 1e3:.1f} kN')
    if result.breakout is not None:
        text = f'Breakout force: {result.breakout / 1e3:.1f} kN'
        parts = result.breakout_parts
        if parts:
            text += (f' (ISO 14397-2 at {result.relief_pressure / 1e6:.1f} MPa: bucket cylinder '
                     f'{parts["by_bucket_cylinder"] / 1e3:.1f} kN, lift cylinders '
                     f'{parts["by_lift_cylinders"] / 1e3:.1f} kN')
            if parts['with_weights'] is not None:
                text += f'; with member weights {parts["with_weights"] / 1e3:.1f} kN'
            text += ')'
        else:
            text += ' (given)'
        lines.append(text)
    lines.append('Pin forces act on the first body named (A frame -> lift arm, B frame -> '
                 'lift cylinder, C lift cylinder -> lift arm, D frame -> bucket cylinder, '
                 'E bucket cylinder -> bellcrank, F lift arm -> bellcrank, G link -> '
                 'bellcrank, H link -> bucket, O5 lift arm -> bucket); totals over the '
                 'parallel members, x forward, z up.')
    for name in CASES:
        case = result.cases[name]
        lines += ['', f'Case {name}: {_TITLES[name]}']
        if case is None:
            lines.append('  not computed (see the notes)')
            continue
        p = case.case.point

        def force(f: Pair | None) -> str:
            return 'n/a' if f is None else f'({f[0] / 1e3:.1f}, {f[1] / 1e3:.1f}) kN'

        lines.append(f'  at ({_m(p[0])}, {_m(p[1])}) m on the bucket')
        plain, weighted = _check_text(case.check_without), _check_text(case.check_with)
        lines.append(f'  {"":26s}{"without member weights":>34s}  {"with member weights":>34s}')
        with_force = None if case.with_weights is None else (
            case.case.force_with_weights or case.case.force)
        for label, a, b in zip(('external force', 'lift cylinders', 'bucket cylinder',
                                'within the relief'),
                               [force(case.case.force), *plain],
                               [force(with_force), *weighted], strict=True):
            lines.append(f'  {label:26s}{a:>34s}  {b:>34s}')
        lines.append(f'  {"pin (kN)":9s}{"x":>9s}{"z":>9s}{"|F|":>9s}{"per pin":>9s}   '
                     f'{"x":>9s}{"z":>9s}{"|F|":>9s}{"per pin":>9s}')
        entry = data['cases'][name]
        for pin in PIN_NAMES:
            row = entry['without_weights']['pins'][pin]
            columns = ('x', 'z', 'magnitude', 'per_pin')
            text = f'  {pin:9s}' + ''.join(_kn(row[k]) for k in columns)
            if entry['with_weights'] is not None:
                row = entry['with_weights']['pins'][pin]
                text += '   ' + ''.join(_kn(row[k]) for k in columns)
            else:
                text += '   ' + f'{"n/a":>9s}' * 4
            lines.append(text)
    if result.notes:
        lines += ['', 'Notes'] + [f'  - {n}' for n in result.notes]
    return '\n'.join(lines)


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(
        prog='wheel-loader-kinematics loadcases',
        description='Pin loads of the typical working conditions (symmetric insertion, '
                    'breakout, both together) in the dig pose: the inputs of a front-frame '
                    'finite-element analysis.')
    p.add_argument('description', nargs='?', default='loader_5t',
                   help='loader_5t (default), li2015 or a YAML description')
    p.add_argument('--adhesion', type=float, default=DEFAULT_ADHESION, metavar='MU',
                   help='adhesion (traction) coefficient of the tyres, 0 < MU <= 1.5 (default '
                        f'{DEFAULT_ADHESION:g}: rubber tyres in a quarry pit, Caterpillar '
                        'Performance Handbook)')
    p.add_argument('--machine-mass', type=float, default=None, metavar='KG',
                   help='operating mass for the traction limit, kg (default: machine.mass)')
    p.add_argument('--breakout-force', type=float, default=None, metavar='N',
                   help='breakout force, N (default: ISO 14397-2 at the relief pressure)')
    p.add_argument('--pressure', type=float, default=None, metavar='PA',
                   help='relief pressure for the breakout force and the cylinder check, Pa '
                        '(default: the relief pressure of the description)')
    p.add_argument('--json', action='store_true', help='print the load cases as JSON')
    return p


def _run(args: argparse.Namespace) -> int:
    from wheel_loader_kinematics.descriptions import load_linkage

    for option, value in (('--adhesion', args.adhesion), ('--machine-mass', args.machine_mass),
                          ('--breakout-force', args.breakout_force),
                          ('--pressure', args.pressure)):
        if value is not None and not (math.isfinite(value) and value > 0.0):
            raise ValueError(f'{option} must be a positive number, got {value}')
    if args.adhesion > MAX_ADHESION:
        raise ValueError(f'--adhesion must be at most {MAX_ADHESION:g} (rubber on dry concrete '
                         f'is about 0.9), got {args.adhesion}')
    linkage = load_linkage(args.description)
    result = load_cases(linkage, args.adhesion, machine_mass=args.machine_mass,
                        breakout=args.breakout_force, pressure=args.pressure)
    if args.json:
        print(json.dumps(finite_or_none(to_dict(result)), indent=2))
    else:
        print(format_load_cases(result))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the loadcases subcommand; return the exit status (0 ok, 2 bad input)."""
    return run_subcommand('loadcases', _parser(), _run,
                          (MechanismError, KinematicsError, ValueError, OSError), argv)


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
