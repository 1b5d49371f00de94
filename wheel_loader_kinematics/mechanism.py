"""
What the machine is: the three-loop description of the front-end mechanism.

A :class:`Mechanism` holds the link lengths and fixed angles of the three
vector loops of Li, Liu & Frimpong (2015), the rigid-body offsets that couple
them, the stroke limits of both cylinders and the assembly branch of each
loop.  The paper's Table 1 is the built-in :func:`li2015`; any other
description loads from YAML with :func:`load_mechanism`, validated field by
field.

Loop notation (Eq. 3, every angle counter-clockwise from +x, drawn to the
tail of its vector):

* loop 1, lift slider-crank:  r1 e^(i th1) + r2 e^(i th2) + r3 e^(i th3) = 0
  (Eqs. 4-5), r1 frame, r2 lift-arm crank, r3 lift cylinder;
* loop 2, bucket-cylinder slider-crank:
  r8 e^(i th8) + r9 e^(i th9) + r10 e^(i th10) + r11 e^(i th11) = 0 (Eqs. 8-9),
  r8 bucket cylinder, r9 bellcrank upper arm, r10 lift-arm side, r11 frame;
* loop 3, four-bar on the lift arm, angles in the lift-arm frame O4:
  r12 e^(i th12) + r13 e^(i th13) + r14 e^(i th14) + r15 e^(i th15) = 0
  (Eqs. 12-13), r12 bellcrank lower arm, r13 link, r14 bucket crank,
  r15 lift arm O4O5.

Couplings: the lift arm is rigid, ``th10 = th2 + lift_arm_offset``; the
bellcrank is rigid and pivots on the lift arm, ``th9 = th12 + th2 +
bellcrank_offset``.  Both offsets come from the printed initial
configuration.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
import math
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    'Branch',
    'Mechanism',
    'MechanismError',
    'PrintedConfiguration',
    'builtin_names',
    'li2015',
    'load_mechanism',
    'mechanism_from_dict',
]


class MechanismError(ValueError):
    """A mechanism description is invalid; the message names the field."""


@dataclass(frozen=True)
class Branch:
    """
    Assembly branch of each dyad, +1 or -1: the sign of a cross product.

    * ``lift``: r2 x r3 in loop 1 (which side of the lift cylinder the
      lift-arm crank is on);
    * ``bellcrank``: r8 x r9 in loop 2;
    * ``bucket``: r13 x r14 in loop 3, the branch of the forward problem
      (link and bucket crank), which changes at a dead point;
    * ``link``: r12 x r13 in loop 3, the branch of the reverse problem
      (bellcrank and link).

    A mechanism's branch is that of its printed initial configuration.
    """

    lift: int = 1
    bellcrank: int = 1
    bucket: int = 1
    link: int = 1


@dataclass(frozen=True)
class PrintedConfiguration:
    """
    The initial configuration as printed (Table 1), in metres and radians.

    The printed values are rounded, so the loops close only to about 1e-4 m.
    The exact solver keeps ``theta2`` and ``theta14`` and solves the rest; the
    paper-style ODE integration starts from every value exactly as printed.
    """

    r3: float
    theta2: float
    theta3: float
    r8: float
    theta8: float
    theta9: float
    theta10: float
    theta12: float
    theta13: float
    theta14: float


@dataclass(frozen=True)
class Mechanism:
    """A compound three-loop front-end mechanism (lengths in m, angles in rad)."""

    name: str
    # loop 1: lift slider-crank
    r1: float
    theta1: float
    r2: float
    # loop 2: bucket-cylinder slider-crank
    r9: float
    r10: float
    r11: float
    theta11: float
    # loop 3: four-bar on the lift arm (lift-arm frame)
    r12: float
    r13: float
    r14: float
    r15: float
    theta15: float
    # rigid-body couplings
    lift_arm_offset: float
    bellcrank_offset: float
    # cylinder strokes
    r3_min: float
    r3_max: float
    r8_min: float
    r8_max: float
    initial: PrintedConfiguration
    branch: Branch = Branch()

    def to_dict(self) -> dict[str, Any]:
        """Return the description as plain data (the YAML schema, radians)."""
        data = asdict(self)
        data['angle_unit'] = 'rad'
        return data


# Fields of the YAML schema, in order: (name, kind) where kind is 'length',
# 'angle' or 'stroke'.
_TOP_FIELDS: tuple[tuple[str, str], ...] = (
    ('r1', 'length'), ('theta1', 'angle'), ('r2', 'length'),
    ('r9', 'length'), ('r10', 'length'), ('r11', 'offset'), ('theta11', 'angle'),
    ('r12', 'length'), ('r13', 'length'), ('r14', 'length'), ('r15', 'length'),
    ('theta15', 'angle'),
    ('r3_min', 'length'), ('r3_max', 'length'), ('r8_min', 'length'), ('r8_max', 'length'),
)
_INITIAL_FIELDS: tuple[tuple[str, str], ...] = (
    ('r3', 'length'), ('theta2', 'angle'), ('theta3', 'angle'),
    ('r8', 'length'), ('theta8', 'angle'), ('theta9', 'angle'), ('theta10', 'angle'),
    ('theta12', 'angle'), ('theta13', 'angle'), ('theta14', 'angle'),
)


def li2015() -> Mechanism:
    """
    Return Table 1 of Li, Liu & Frimpong (2015) as a :class:`Mechanism`.

    The paper gives no cylinder strokes; the limits here are chosen to cover
    the case study with margin and to stay short of the stroke-end dead
    points of loops 1 and 2 (r3 < r1 + r2, r8 > r10 - r9).
    """
    return mechanism_from_dict(_LI2015, source='li2015')


_LI2015: dict[str, Any] = {
    'name': 'li2015',
    'angle_unit': 'deg',
    'r1': 1.994, 'theta1': -180.0, 'r2': 0.925,
    'r9': 1.0, 'r10': 2.6, 'r11': 0.0, 'theta11': -180.0,
    'r12': 1.0, 'r13': 1.1, 'r14': 0.521, 'r15': 1.258, 'theta15': -180.0,
    'r3_min': 1.90, 'r3_max': 2.90, 'r8_min': 1.90, 'r8_max': 2.60,
    'initial': {
        'r3': 2.177, 'theta2': 88.57, 'theta3': 334.86,
        'r8': 2.4, 'theta8': 90.0, 'theta9': 180.0, 'theta10': -67.38,
        'theta12': 38.318, 'theta13': -78.254, 'theta14': 61.347,
    },
}


def _loader_5t() -> Mechanism:
    """Return the built-in 5-tonne-class loader (a hinge-point description)."""
    from wheel_loader_kinematics.loader.hinge import loader_5t

    return loader_5t()


_BUILTINS = {'li2015': li2015, 'loader_5t': _loader_5t}


def builtin_names() -> list[str]:
    """Names accepted by :func:`load_mechanism` besides YAML paths."""
    return sorted(_BUILTINS)


def register_builtin(name: str, factory: Any) -> None:
    """Register another built-in description (used by the hinge-point module)."""
    _BUILTINS[name] = factory


def load_mechanism(name_or_path: str | Path) -> Mechanism:
    """Return a built-in mechanism by name, or load and validate a YAML file."""
    key = str(name_or_path)
    if key in _BUILTINS:
        return _BUILTINS[key]()
    path = Path(key)
    if not path.is_file():
        raise MechanismError(
            f'{key!r} is neither a built-in mechanism ({", ".join(builtin_names())}) '
            'nor a readable YAML file')
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise MechanismError(f'{path}: cannot read YAML: {exc}') from None
    if isinstance(data, dict) and 'hinge_points' in data:
        from wheel_loader_kinematics.loader.hinge import mechanism_from_hinge_dict
        return mechanism_from_hinge_dict(data, source=str(path))
    return mechanism_from_dict(data, source=str(path))


def _number(data: dict[str, Any], key: str, where: str) -> float:
    if key not in data:
        raise MechanismError(f'{where}: missing field {key!r}')
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MechanismError(f'{where}: field {key!r} must be a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise MechanismError(f'{where}: field {key!r} must be finite, got {value!r}')
    return value


def mechanism_from_dict(data: Any, source: str = '<dict>') -> Mechanism:
    """
    Build and validate a :class:`Mechanism` from plain data (the YAML schema).

    ``angle_unit`` is ``rad`` (default) or ``deg``; lengths are metres.  Every
    problem raises :class:`MechanismError` naming the field.
    """
    if not isinstance(data, dict):
        raise MechanismError(f'{source}: a mechanism description must be a mapping')
    unit = data.get('angle_unit', 'rad')
    if unit not in ('rad', 'deg'):
        raise MechanismError(f"{source}: angle_unit must be 'rad' or 'deg', got {unit!r}")
    scale = math.pi / 180.0 if unit == 'deg' else 1.0
    known = {name for name, _ in _TOP_FIELDS} | {
        'name', 'angle_unit', 'initial', 'branch', 'lift_arm_offset', 'bellcrank_offset'}
    unknown = sorted(set(data) - known)
    if unknown:
        raise MechanismError(f'{source}: unknown field(s) {", ".join(unknown)}')

    values: dict[str, float] = {}
    for key, kind in _TOP_FIELDS:
        value = _number(data, key, source)
        if kind == 'length' and value <= 0.0:
            raise MechanismError(f'{source}: length {key!r} must be positive, got {value}')
        if kind == 'offset' and value < 0.0:
            raise MechanismError(f'{source}: length {key!r} must not be negative, got {value}')
        values[key] = value * scale if kind == 'angle' else value

    initial_data = data.get('initial')
    if not isinstance(initial_data, dict):
        raise MechanismError(f"{source}: missing mapping 'initial' (the initial configuration)")
    unknown = sorted(set(initial_data) - {name for name, _ in _INITIAL_FIELDS})
    if unknown:
        raise MechanismError(f'{source}: unknown field(s) in initial: {", ".join(unknown)}')
    initial_values = {}
    for key, kind in _INITIAL_FIELDS:
        value = _number(initial_data, key, f'{source}: initial')
        if kind == 'length' and value <= 0.0:
            raise MechanismError(
                f'{source}: initial length {key!r} must be positive, got {value}')
        initial_values[key] = value * scale if kind == 'angle' else value
    initial = PrintedConfiguration(**initial_values)

    branch = _branch_of_printed(initial)
    branch_data = data.get('branch', {})
    if not isinstance(branch_data, dict):
        raise MechanismError(f'{source}: branch must be a mapping')
    unknown = sorted(set(branch_data) - {f.name for f in fields(Branch)})
    if unknown:
        raise MechanismError(f'{source}: unknown field(s) in branch: {", ".join(unknown)}')
    for key, sign in branch_data.items():
        if sign != getattr(branch, key):
            raise MechanismError(
                f'{source}: branch {key!r} = {sign!r} disagrees with the initial '
                f'configuration, which is on branch {getattr(branch, key)}')

    for low, high in (('r3_min', 'r3_max'), ('r8_min', 'r8_max')):
        if values[low] >= values[high]:
            raise MechanismError(
                f'{source}: stroke {low} = {values[low]} must be below {high} = {values[high]}')

    offsets = {}
    for key, default in (
            ('lift_arm_offset', initial.theta10 - initial.theta2),
            ('bellcrank_offset', initial.theta9 - initial.theta12 - initial.theta2)):
        offsets[key] = _number(data, key, source) * scale if key in data else default

    mechanism = Mechanism(
        name=str(data.get('name', Path(source).stem)), initial=initial,
        branch=branch, **values, **offsets)
    _check_assembles(mechanism, source)
    return mechanism


def _branch_of_printed(initial: PrintedConfiguration) -> Branch:
    def sign(a: float, b: float) -> int:
        return 1 if math.sin(b - a) >= 0.0 else -1

    return Branch(lift=sign(initial.theta2, initial.theta3),
                  bellcrank=sign(initial.theta8, initial.theta9),
                  bucket=sign(initial.theta13, initial.theta14),
                  link=sign(initial.theta12, initial.theta13))


#: Largest loop residual (m) the printed initial configuration may have: the
#: paper's acceptance tolerance.  A larger one means a mistyped value.
PRINTED_CLOSURE_TOLERANCE = 1e-2


def _check_assembles(mechanism: Mechanism, source: str) -> None:
    """Reject a description whose initial configuration cannot be assembled."""
    from wheel_loader_kinematics.compound import initial_state, KinematicsError, loop_errors

    p = mechanism.initial
    errors = loop_errors(mechanism, p.r3, p.r8, p.theta2, p.theta3, p.theta8, p.theta9,
                         p.theta10, p.theta12, p.theta13, p.theta14)[:3]
    for loop, error in enumerate(errors, start=1):
        if error > PRINTED_CLOSURE_TOLERANCE:
            raise MechanismError(
                f'{source}: loop {loop} of the initial configuration does not close: '
                f'residual {error:.4g} m > {PRINTED_CLOSURE_TOLERANCE:g} m '
                '(check its lengths and angles)')
    try:
        state = initial_state(mechanism)
    except KinematicsError as exc:
        raise MechanismError(f'{source}: the initial configuration cannot close: {exc}') from None
    for name, value, low, high in (
            ('r3', state.r3, mechanism.r3_min, mechanism.r3_max),
            ('r8', state.r8, mechanism.r8_min, mechanism.r8_max)):
        if not low <= value <= high:
            raise MechanismError(
                f'{source}: initial {name} = {value:.6g} m lies outside its stroke '
                f'[{low:g}, {high:g}] m')
