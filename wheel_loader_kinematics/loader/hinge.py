"""
Hinge-point description of a loader front end and its conversion to a Mechanism.

The machine frame follows REP 103: x forward, z up, the linkage in the x-z
plane (y to the left, out of the drawing).  A description gives the pin
centres at one assembled pose, the *layout*, and the cylinders' strokes:

* front frame: ``A`` lift-arm pivot, ``B`` lift-cylinder base, ``D``
  bucket-cylinder base (on the lift arm instead with
  ``bucket_cylinder: {base: lift_arm}``);
* lift arm: ``C`` lift-cylinder rod pin, ``F`` bellcrank pivot (the paper's
  O4), ``O5`` bucket pivot;
* bellcrank: ``E`` bucket-cylinder rod pin, ``G`` link pin;
* bucket: ``H`` link pin, ``T`` cutting-edge tip, optional ``heel`` (rear end
  of the bucket floor; without it the floor is horizontal at the layout).

The three vector loops of Li, Liu & Frimpong (2015), Eq. 3, follow from the
pins: loop 1 r1 = A - B, r2 = C - A, r3 = B - C; loop 2 r8 = E - D,
r9 = F - E, r10 = A - F, r11 = D - A; loop 3 in the lift-arm frame O4 (X4
along F -> O5) r12 = G - F, r13 = H - G, r14 = O5 - H, r15 = F - O5 (so
theta15 = 180 deg).  With the bucket cylinder's base D on the lift arm,
loop 2 closes as r8 + r9 + (D - F) = 0 with D - F turning with the lift arm:
the same equations with r10 = D - F (theta10 = theta2 + const) and r11 = 0.
Every printed value of the resulting
:class:`~wheel_loader_kinematics.kinematics.mechanism.Mechanism` is the exact value of
the layout, so its initial configuration closes to machine precision.

What the loops do not hold (where the lift arm and bucket are in the machine
frame, the tip, the ground, the cylinders' bores) is kept in a
:class:`Linkage` next to the Mechanism.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from pathlib import Path
from typing import Any

import numpy as np
from wheel_loader_kinematics.keys import Key
from wheel_loader_kinematics.kinematics.compound import forward, KinematicsError
from wheel_loader_kinematics.kinematics.mechanism import (
    Mechanism,
    mechanism_from_dict,
    MechanismError,
    read_yaml,
    refuse_unknown,
)

__all__ = [
    'BODY_NAMES',
    'Body',
    'BucketData',
    'Cylinder',
    'HingeLayout',
    'Lateral',
    'LATERAL_KEYS',
    'MachineData',
    'FRAME_PINS',
    'HINGE_SCHEMA',
    'Linkage',
    'PIN_NAMES',
    'builtin_loader_path',
    'lateral_gap',
    'lateral_planes',
    'layout_with',
    'linkage_from_hinge_dict',
    'linkage_from_layout',
    'loader_5t',
    'loader_5t_linkage',
    'mechanism_from_hinge_dict',
    'read_layout',
]

#: Pins a description must give, in the order of the docstring.
PIN_NAMES: tuple[str, ...] = ('A', 'B', 'D', 'C', 'F', 'O5', 'E', 'G', 'H', 'T')
#: Pins fixed to the front frame.
FRAME_PINS: tuple[str, ...] = ('A', 'B', 'D')
#: Which body each pin belongs to (the second body of a joint in brackets).
PIN_BODIES: dict[str, str] = {
    'A': 'front frame / lift arm', 'B': 'front frame / lift cylinder',
    'D': 'front frame (or lift arm) / bucket cylinder', 'C': 'lift cylinder / lift arm',
    'F': 'lift arm / bellcrank', 'O5': 'lift arm / bucket',
    'E': 'bucket cylinder / bellcrank', 'G': 'bellcrank / link', 'H': 'link / bucket',
    'T': 'bucket (cutting-edge tip)', 'heel': 'bucket (floor heel)',
}

#: Two pins closer than this (m) are taken as coincident (except D on A).
COINCIDENT = 1e-3
#: Smallest transmission angle (rad) a layout may have: 1 degree.
LAYOUT_MIN_TRANSMISSION = math.radians(1.0)
_GRAVITY = 9.80665
_DATA_DIR = Path(__file__).resolve().parent.parent / 'data'


def _wrap(angle: float) -> float:
    """Wrap an angle into (-pi, pi]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def _angle(v: np.ndarray) -> float:
    return math.atan2(float(v[1]), float(v[0]))


def _norm(v: np.ndarray) -> float:
    return math.hypot(float(v[0]), float(v[1]))


def _rotate(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


@dataclass(frozen=True)
class Cylinder:
    """
    A hydraulic cylinder (or a set of equal ones acting together).

    Lengths are pin-to-pin (m), ``bore`` and ``rod`` diameters (m), ``count``
    the number of cylinders in parallel (two lift cylinders act as one
    vector r3 of the planar model); ``base`` the body that carries the
    base pin (``frame``; ``lift_arm`` for a bucket cylinder based on the
    lift arm).
    """

    min_length: float
    max_length: float
    bore: float = 0.0
    rod: float = 0.0
    count: int = 1
    base: str = 'frame'          # body of the base pin: 'frame' or 'lift_arm'

    @property
    def piston_area(self) -> float:
        """Total piston-side area of all cylinders (m^2)."""
        return self.count * math.pi * self.bore ** 2 / 4.0

    @property
    def annulus_area(self) -> float:
        """Total rod-side (annulus) area of all cylinders (m^2)."""
        return self.count * math.pi * (self.bore ** 2 - self.rod ** 2) / 4.0

    @property
    def stroke(self) -> float:
        """Return the available stroke in metres."""
        return self.max_length - self.min_length

    def pressure(self, force: Any) -> Any:
        """Pressure (Pa) that produces a total force (N, + pushes) on the loaded side."""
        force = np.asarray(force, dtype=float)
        if isinstance(self.bore, np.ndarray):  # a batch of designs: one bore per design
            with np.errstate(divide='ignore', invalid='ignore'):
                annulus = np.where(self.annulus_area > 0.0, self.annulus_area, math.nan)
                value = np.where(force >= 0.0, force / self.piston_area, -force / annulus)
            return np.where(self.bore > 0.0, value, math.nan)
        if self.bore <= 0.0:
            return np.full_like(force, math.nan)
        annulus = self.annulus_area if self.annulus_area > 0.0 else math.nan
        return np.where(force >= 0.0, force / self.piston_area, -force / annulus)


@dataclass(frozen=True)
class BucketData:
    """Bucket and load data for the statics (all optional)."""

    capacity: float = 0.0        # heaped capacity, m^3 (ISO 7546)
    width: float = 0.0           # bucket width, m
    rated_load: float = 0.0      # rated operating load, kg (ISO 14397-1)
    mass: float = 0.0            # empty bucket mass, kg
    load_point: tuple[float, float] | None = None   # load centre in the bucket frame, m
    mass_point: tuple[float, float] | None = None   # bucket centre of mass, bucket frame


#: Wall thickness of a cylinder barrel as a fraction of its bore, where ``lateral`` gives no
#: outer diameter: outer diameter = bore (1 + 2 x 0.10).  Barlow's thin-wall formula
#: t = p d / (2 sigma) (Shigley's Mechanical Engineering Design, 10th ed., Sec. 3-13) at the
#: 21 MPa port relief with E355 tube (EN 10305-1, yield 355 MPa) and a safety factor of 3
#: gives t / d = 0.089; rounded up for the honing allowance, 0.10 (e.g. 160 mm bore, 192 mm
#: barrel).
CYLINDER_WALL_RATIO = 0.10
#: Default lift-arm centre spacing as a fraction of the bucket width (or, without one, of the
#: lift-arm length A-O5).
ARM_SPACING_RATIO = 0.5
#: Default lift-arm plate thickness as a fraction of the lift-arm length A-O5.
ARM_THICKNESS_RATIO = 1.0 / 30.0
#: Default bellcrank and link thickness across the machine, in lift-arm thicknesses (a
#: two-plate bellcrank around the bucket-cylinder rod eye).
BELLCRANK_THICKNESS_RATIO = 2.0
#: The members of the lateral layout: (``lateral`` key prefix, what it is).
LATERAL_MEMBERS: tuple[str, ...] = ('lift_arm', 'bellcrank', 'lift_cylinder', 'bucket_cylinder')
LATERAL_KEYS = {'lift_arm_spacing', 'lift_arm_thickness', 'bellcrank_thickness',
                'lift_cylinder_diameter', 'bucket_cylinder_diameter', 'bellcrank_spacing',
                'lift_cylinder_spacing', 'bucket_cylinder_spacing'}


@dataclass(frozen=True)
class Lateral:
    """
    Where the members lie across the machine (y), as the description's ``lateral:`` gives it.

    Every field in m, ``None`` where the description leaves it to its
    default (resolved by :func:`lateral_planes` from the design's numbers,
    so that a design with another bore or bucket keeps the rule, not the
    value):

    * ``lift_arm_spacing``: between the centre planes of the outermost two
      lift arms (default :data:`ARM_SPACING_RATIO` of the bucket width, or of
      the lift-arm length A-O5 without a width; 0 for one lift arm);
    * ``lift_arm_thickness``: of a lift arm's plate (default
      :data:`ARM_THICKNESS_RATIO` of A-O5);
    * ``bellcrank_thickness``: of the bellcrank and its link across the
      machine, over the outer faces (default :data:`BELLCRANK_THICKNESS_RATIO`
      lift-arm thicknesses);
    * ``lift_cylinder_diameter``, ``bucket_cylinder_diameter``: the barrels'
      outer diameters (default the bore (1 + 2 :data:`CYLINDER_WALL_RATIO`));
    * ``bellcrank_spacing``, ``lift_cylinder_spacing``,
      ``bucket_cylinder_spacing``: between the centre planes of the outermost
      two of a set of two or more members that lies in planes of its own
      (a count other than ``lift_arms``); default: spread with equal gaps
      between the lift arms' inner faces, or, with one lift arm, flanking it
      at twice the sum of the arm's and the member's thickness.
    """

    lift_arm_spacing: float | None = None
    lift_arm_thickness: float | None = None
    bellcrank_thickness: float | None = None
    lift_cylinder_diameter: float | None = None
    bucket_cylinder_diameter: float | None = None
    bellcrank_spacing: float | None = None
    lift_cylinder_spacing: float | None = None
    bucket_cylinder_spacing: float | None = None


#: The moving bodies of the front end that carry mass (``bodies:`` of a description).
BODY_NAMES: tuple[str, ...] = (
    'lift_arm', 'bellcrank', 'link', 'bucket', 'lift_cylinder_barrel', 'lift_cylinder_rod',
    'bucket_cylinder_barrel', 'bucket_cylinder_rod')


@dataclass(frozen=True)
class Body:
    """
    Mass properties of one body of the front end, at the layout.

    ``mass`` (kg), ``com`` (x, z) the centre of mass in the machine frame at
    the layout (m), ``inertia`` the moment of inertia about the centre of
    mass for rotation in the linkage plane (about y, kg m^2).  Parallel
    members (two lift arms, two lift cylinders) are one body with the total.
    """

    mass: float
    com: tuple[float, float]
    inertia: float


@dataclass(frozen=True)
class MachineData:
    """
    The whole machine for the static tipping load (ISO 14397-1), machine frame.

    * ``mass`` (kg) and ``com`` (x, z): operating mass and its centre of mass
      with the empty bucket in the carry pose (bucket pivot at
      ``carry_height``, bucket cylinder at its rollback end);
    * ``front_axle_x``, ``rear_axle_x``: axle centres (tyre contacts below
      them), ``track_width``: tyre-contact distance across the machine (m);
    * ``articulation_x``: the articulation (steering) joint on the centre
      line; ``articulation_angle`` the full articulation (rad);
    * ``front_mass``, ``front_com``: the part that turns with the front frame
      (front frame, front axle and tyres, the whole front end), same pose;
      the rest is the rear frame.
    """

    mass: float
    com: tuple[float, float]
    front_axle_x: float
    rear_axle_x: float
    articulation_x: float
    track_width: float
    articulation_angle: float
    front_mass: float
    front_com: tuple[float, float]


@dataclass(frozen=True)
class Linkage:
    """
    A Mechanism with its placement in the machine frame.

    * ``origin``: the lift-arm pivot A in the machine frame (m);
    * ``x4_offset``: direction of X4 (F -> O5) minus theta2 (rad);
    * ``tip``, ``heel``: cutting-edge tip and floor heel in the bucket frame
      (origin O5, x along r14 = O5 - H), m;
    * ``psi_flat``: bucket absolute angle (theta14 + X4 direction) at which
      the bucket floor is horizontal;
    * ``facing``: +1 if the bucket faces +x (REP 103 forward), -1 if -x;
    * ``ground_z``: height of the ground plane in the machine frame (m);
    * ``front_x``: foremost point of the machine other than the linkage (front
      tyres), the reference of the dump reach (m);
    * ``outline``: bucket outline points in the bucket frame (for drawings);
    * ``carry_height``: bucket-pivot height of the carry position (m);
    * ``relief_pressure``: main relief pressure (Pa, 0 if not given);
    * ``pins``: the layout's pin positions as given (machine frame);
    * ``assumptions``: notes on placements the description did not give;
    * ``lift_arms``, ``bellcranks``: how many of each act in parallel (the
      pins A and O5 are shared by the lift arms, F, G and H by the
      bellcranks and links);
    * ``arm_pivot``: (length, angle from theta2) of F - A, given when loop
      2's r10 is not A - F (the bucket cylinder based on the lift arm).
    * ``bodies``: mass properties of the moving bodies (:data:`BODY_NAMES`),
      ``None`` if the description gives none;
    * ``machine``: the whole machine for tipping (``None`` if not given);
    * ``lateral``: the members' layout across the machine (:class:`Lateral`).
    """

    mechanism: Mechanism
    origin: tuple[float, float]
    x4_offset: float
    tip: tuple[float, float]
    heel: tuple[float, float]
    psi_flat: float
    facing: int = 1
    ground_z: float = 0.0
    front_x: float = 0.0
    lift_cylinder: Cylinder | None = None
    bucket_cylinder: Cylinder | None = None
    bucket: BucketData = BucketData()
    outline: tuple[tuple[float, float], ...] = ()
    pins: dict[str, tuple[float, float]] = field(default_factory=dict, compare=False)
    assumptions: tuple[str, ...] = ()
    carry_height: float = 0.5
    relief_pressure: float = 0.0
    lift_arms: int = 1
    bellcranks: int = 1
    arm_pivot: tuple[float, float] | None = None
    bodies: dict[str, Body] | None = field(default=None, compare=False)
    machine: MachineData | None = None
    lateral: Lateral = Lateral()

    def __hash__(self) -> int:
        """Hash by the mechanism (pins are a dict)."""
        return hash((self.mechanism, self.origin, self.x4_offset, self.tip))

    @property
    def name(self) -> str:
        """Return the mechanism's name."""
        return self.mechanism.name

    @property
    def bucket_cylinder_base(self) -> str:
        """Body carrying the bucket cylinder's base pin D: ``frame`` or ``lift_arm``."""
        return self.bucket_cylinder.base if self.bucket_cylinder else 'frame'

    def cylinders(self) -> tuple[Cylinder, Cylinder]:
        """Return (lift, bucket) cylinders; strokes from the Mechanism if no data."""
        m = self.mechanism
        lift = self.lift_cylinder or Cylinder(m.r3_min, m.r3_max)
        bucket = self.bucket_cylinder or Cylinder(m.r8_min, m.r8_max)
        return lift, bucket


# --------------------------------------------------------------------------
# Reading a description.


def _point(data: Any, key: str, where: str) -> np.ndarray:
    if key not in data:
        raise MechanismError(f'{where}: missing hinge point {key!r} ({PIN_BODIES[key]})')
    value = data[key]
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
        raise MechanismError(
            f'{where}: hinge point {key!r} must be a pair of numbers [x, z], got {value!r}')
    point = np.array([float(value[0]), float(value[1])])
    if not np.all(np.isfinite(point)):
        raise MechanismError(f'{where}: hinge point {key!r} must be finite, got {value!r}')
    return point


def _positive(data: dict[str, Any], key: str, where: str, default: float | None = None,
              allow_zero: bool = False) -> float:
    if key not in data:
        if default is None:
            raise MechanismError(f'{where}: missing field {key!r}')
        return default
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MechanismError(f'{where}: field {key!r} must be a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        raise MechanismError(f'{where}: field {key!r} must be a positive number, got {value!r}')
    return value


def _number(data: dict[str, Any], key: str, where: str, default: float) -> float:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(float(value)):
        raise MechanismError(f'{where}: field {key!r} must be a finite number, got {value!r}')
    return float(value)


def _mapping(data: dict[str, Any], key: str, where: str, required: bool) -> dict[str, Any]:
    value = data.get(key)
    if value is None:
        if required:
            raise MechanismError(f'{where}: missing mapping {key!r}')
        return {}
    if not isinstance(value, dict):
        raise MechanismError(f'{where}: {key!r} must be a mapping, got {value!r}')
    return value


#: Bodies a cylinder's base pin may belong to.
CYLINDER_BASES: dict[str, tuple[str, ...]] = {
    'lift_cylinder': ('frame',), 'bucket_cylinder': ('frame', 'lift_arm')}


def _cylinder(data: dict[str, Any], key: str, where: str) -> Cylinder:
    spec = _mapping(data, key, where, required=True)
    here = f'{where}: {key}'
    refuse_unknown(spec, HINGE_SCHEMA[key].keys, here)
    base = spec.get('base', 'frame')
    allowed = CYLINDER_BASES[key]
    if not isinstance(base, str) or base not in allowed:
        raise MechanismError(
            f'{here}: base must be {" or ".join(repr(b) for b in allowed)} (the body that '
            f'carries the base pin), got {base!r}')
    low = _positive(spec, 'min_length', here)
    high = _positive(spec, 'max_length', here)
    if low >= high:
        raise MechanismError(
            f'{here}: min_length = {low:g} m must be below max_length = {high:g} m')
    bore = _positive(spec, 'bore', here, default=0.0, allow_zero=True)
    rod = _positive(spec, 'rod', here, default=0.0, allow_zero=True)
    if bore and rod >= bore:
        raise MechanismError(f'{here}: rod = {rod:g} m must be smaller than bore = {bore:g} m')
    count = spec.get('count', 1)
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise MechanismError(f'{here}: count must be a positive integer, got {count!r}')
    return Cylinder(low, high, bore, rod, count, base)


def _scaled_cylinder(data: dict[str, Any], key: str, where: str, scale: float) -> Cylinder:
    """Read a cylinder (:func:`_cylinder`) given in the description's length unit, in m."""
    cyl = _cylinder(data, key, where)
    if scale != 1.0:
        cyl = replace(cyl, min_length=cyl.min_length * scale,
                      max_length=cyl.max_length * scale, bore=cyl.bore * scale,
                      rod=cyl.rod * scale)
    return cyl


def _number_key(low: float | None = None, *, strict: bool = False, high: float | None = None,
                required: bool = False) -> Key:
    return Key('number', required=required, low=low, strict=strict, high=high)


_PAIR_KEY = Key('pair', required=True)
_MASS_KEYS = {'mass': _number_key(0.0, required=True), 'com': _PAIR_KEY,
              'inertia': _number_key(0.0, required=True)}


def _cylinder_key(name: str) -> Key:
    return Key('section', required=True, keys={
        'min_length': _number_key(0.0, strict=True, required=True),
        'max_length': _number_key(0.0, strict=True, required=True),
        'bore': _number_key(0.0), 'rod': _number_key(0.0), 'count': Key('count'),
        'base': Key('choice', choices=CYLINDER_BASES[name])})


#: Every key of a hinge-point description (lengths in its ``length_unit``): the one table
#: of its keys, read here by :func:`read_layout` (which refuses any other) and held to by
#: :func:`~wheel_loader_kinematics.schema.check_description`, from which
#: :func:`~wheel_loader_kinematics.schema.json_schema` publishes them.
HINGE_SCHEMA: dict[str, Key] = {
    'name': Key('text'),
    'description': Key('text'),
    'length_unit': Key('choice', choices=('m', 'mm')),
    'ground_z': _number_key(),
    'front_x': _number_key(),
    'carry_height': _number_key(),
    'relief_pressure': _number_key(0.0),
    'lift_arms': Key('count'),
    'bellcranks': Key('count'),
    'hinge_points': Key('section', required=True, keys={
        **dict.fromkeys(PIN_NAMES, _PAIR_KEY), 'heel': Key('pair')}),
    'lift_cylinder': _cylinder_key('lift_cylinder'),
    'bucket_cylinder': _cylinder_key('bucket_cylinder'),
    'bucket': Key('section', empty_ok=True, keys={
        'capacity': _number_key(0.0), 'width': _number_key(0.0),
        'rated_load': _number_key(0.0), 'mass': _number_key(0.0), 'load_point': Key('pair'),
        'mass_point': Key('pair'), 'outline': Key('points', least=3)}),
    'bodies': Key('section', keys={
        name: Key('section', required=True, keys=_MASS_KEYS) for name in BODY_NAMES}),
    'machine': Key('section', empty_ok=True, keys={
        'mass': _number_key(0.0, strict=True, required=True), 'com': _PAIR_KEY,
        'front_axle_x': _number_key(required=True), 'rear_axle_x': _number_key(required=True),
        'articulation_x': _number_key(required=True),
        'track_width': _number_key(0.0, strict=True, required=True),
        'articulation_angle': _number_key(0.0, strict=True, high=0.5 * math.pi,
                                          required=True),
        'front_mass': _number_key(0.0, strict=True, required=True), 'front_com': _PAIR_KEY}),
    'lateral': Key('section', empty_ok=True, keys={
        name: _number_key(0.0, strict=True) for name in sorted(LATERAL_KEYS)}),
    'hydraulics': Key('any'),
    'material': Key('any'),
    'drive': Key('any'),
}


@dataclass(frozen=True)
class HingeLayout:
    """
    A hinge-point description read and checked field by field, lengths in m.

    What :func:`linkage_from_layout` builds a :class:`Linkage` from: the
    layout's pins, the cylinders, the bucket's data and points (machine
    frame), the ground, the counts, bodies and machine.  The checks that need
    the pins together (coincident pins, cylinders at the layout, dead points,
    strokes) are the build's.  :func:`layout_with` changes pins and
    cylinders, so that designs that differ only there are read once.
    """

    source: str
    name: str
    scale: float
    pins: dict[str, np.ndarray]
    lift_cylinder: Cylinder
    bucket_cylinder: Cylinder
    bucket: BucketData                        # its points below, in the machine frame (m)
    load_point: np.ndarray | None
    mass_point: np.ndarray | None
    outline: tuple[np.ndarray, ...]
    ground_z: float
    front_x: float | None                     # None: not given (A's x)
    carry_height: float
    relief_pressure: float
    lift_arms: int
    bellcranks: int
    bodies: dict[str, Body] | None
    machine: MachineData | None
    lateral: Lateral = Lateral()


def read_layout(data: Any, source: str = '<dict>') -> HingeLayout:
    """
    Read and check a hinge-point description field by field (see :func:`linkage_from_hinge_dict`).

    Raises :class:`~wheel_loader_kinematics.kinematics.mechanism.MechanismError` naming
    the field for a missing, unknown or malformed one.
    """
    if not isinstance(data, dict):
        raise MechanismError(f'{source}: a hinge-point description must be a mapping')
    refuse_unknown(data, HINGE_SCHEMA, source)
    unit = data.get('length_unit', 'm')
    if unit not in ('m', 'mm'):
        raise MechanismError(f"{source}: length_unit must be 'm' or 'mm', got {unit!r}")
    scale = 1e-3 if unit == 'mm' else 1.0
    hinge = _mapping(data, 'hinge_points', source, required=True)
    where = f'{source}: hinge_points'
    refuse_unknown(hinge, HINGE_SCHEMA['hinge_points'].keys, where)
    pins = {key: _point(hinge, key, where) * scale for key in PIN_NAMES}
    if 'heel' in hinge:
        pins['heel'] = _point(hinge, 'heel', where) * scale
    lift = _scaled_cylinder(data, 'lift_cylinder', source, scale)
    bucket_cyl = _scaled_cylinder(data, 'bucket_cylinder', source, scale)

    bucket_data = _mapping(data, 'bucket', source, required=False)
    here = f'{source}: bucket'
    refuse_unknown(bucket_data, HINGE_SCHEMA['bucket'].keys, here)
    ground_z = _number(data, 'ground_z', source, 0.0) * scale
    front_x = _number(data, 'front_x', source, 0.0) * scale if 'front_x' in data else None
    carry = _number(data, 'carry_height', source, 0.5 / scale) * scale
    relief = _positive(data, 'relief_pressure', source, 0.0, True)
    counts = {key: data.get(key, default)
              for key, default in (('lift_arms', 2), ('bellcranks', 1))}
    for key, value in counts.items():
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise MechanismError(f'{source}: {key} must be a positive integer, got {value!r}')

    outline: tuple[np.ndarray, ...] = ()
    if 'outline' in bucket_data:
        raw = bucket_data['outline']
        if not isinstance(raw, list) or len(raw) < 3:
            raise MechanismError(f'{source}: bucket: outline must be a list of >= 3 points')
        outline = tuple(_point({'outline': p}, 'outline', here) * scale for p in raw)

    def point(key: str) -> np.ndarray | None:
        return _point(bucket_data, key, here) * scale if key in bucket_data else None

    bucket = BucketData(
        capacity=_positive(bucket_data, 'capacity', here, 0.0, True),
        width=_positive(bucket_data, 'width', here, 0.0, True) * scale,
        rated_load=_positive(bucket_data, 'rated_load', here, 0.0, True),
        mass=_positive(bucket_data, 'mass', here, 0.0, True))
    load_point, mass_point = point('load_point'), point('mass_point')
    bodies = _bodies(data, bucket_data, scale, source)
    machine = _machine(data, scale, source, bodies)
    lateral = _lateral(data, scale, source, counts)
    return HingeLayout(
        source=source, name=str(data.get('name', Path(source).stem)), scale=scale, pins=pins,
        lift_cylinder=lift, bucket_cylinder=bucket_cyl, bucket=bucket, load_point=load_point,
        mass_point=mass_point, outline=outline, ground_z=ground_z, front_x=front_x,
        carry_height=carry, relief_pressure=relief, bodies=bodies, machine=machine,
        lateral=lateral, **counts)


def layout_with(layout: HingeLayout, pins: dict[str, Any] | None = None,
                cylinders: dict[str, dict[str, Any]] | None = None,
                name: str | None = None) -> HingeLayout:
    """
    Return ``layout`` with pins, cylinders (and the name) replaced, read as a description's.

    ``pins`` maps pin names to [x, z] and ``cylinders`` cylinder names
    (``lift_cylinder``, ``bucket_cylinder``) to their whole mapping, both in
    the description's length unit, checked as :func:`read_layout` checks them.
    """
    where = f'{layout.source}: hinge_points'
    new_pins = dict(layout.pins)
    for key, value in (pins or {}).items():
        if key not in new_pins and key != 'heel':
            raise MechanismError(f'{where}: unknown pin {key!r}')
        new_pins[key] = _point({key: value}, key, where) * layout.scale
    changed = {key: _scaled_cylinder(cylinders, key, layout.source, layout.scale)
               for key in (cylinders or {})}
    return replace(layout, pins=new_pins, name=layout.name if name is None else name,
                   **changed)


def linkage_from_hinge_dict(data: Any, source: str = '<dict>', *,
                            check_range: bool = True) -> Linkage:
    """
    Build and validate a :class:`Linkage` from a hinge-point description.

    Raises :class:`~wheel_loader_kinematics.kinematics.mechanism.MechanismError` with a
    message naming the field or pin for every problem: missing or non-finite
    pins, coincident pins, a layout at a dead point, a cylinder outside its
    stroke at the layout, strokes the linkage cannot follow (the last check,
    :func:`check_working_range`, is skipped with ``check_range=False``).
    :func:`read_layout` reads the fields, :func:`linkage_from_layout` builds.
    """
    return linkage_from_layout(read_layout(data, source), check_range=check_range)


def linkage_from_layout(layout: HingeLayout, *, check_range: bool = True) -> Linkage:
    """Build and validate the :class:`Linkage` of a read description (see above)."""
    source, pins = layout.source, layout.pins
    where = f'{source}: hinge_points'
    names = list(pins)
    xz = np.array([pins[k] for k in names])
    apart = np.hypot(*(xz[:, None, :] - xz[None, :, :]).transpose(2, 0, 1))
    near = np.any(np.triu(apart < 2.0 * COINCIDENT, 1))    # else no pair can be closer
    for i, a in enumerate(names if near else ()):
        for b in names[i + 1:]:
            if {a, b} == {'A', 'D'} or 'heel' in (a, b):
                continue
            if _norm(pins[a] - pins[b]) < COINCIDENT:
                raise MechanismError(
                    f'{where}: pins {a!r} ({PIN_BODIES[a]}) and {b!r} ({PIN_BODIES[b]}) '
                    f'coincide ({_norm(pins[a] - pins[b]):.3g} m apart); the linkage '
                    'cannot be formed', path=f'hinge_points.{b}')
    lift, bucket_cyl = layout.lift_cylinder, layout.bucket_cylinder
    for key, cyl, (p, q) in (('lift_cylinder', lift, ('B', 'C')),
                             ('bucket_cylinder', bucket_cyl, ('D', 'E'))):
        length = _norm(pins[q] - pins[p])
        if not cyl.min_length - 1e-9 <= length <= cyl.max_length + 1e-9:
            end = 'min_length' if length < cyl.min_length else 'max_length'
            raise MechanismError(
                f'{source}: {key} length at the layout |{q} - {p}| = {length:.4f} m lies '
                f'outside its stroke [{cyl.min_length:g}, {cyl.max_length:g}] m',
                path=f'{key}.{end}')
    front_x = layout.front_x
    if front_x is None:
        front_x = float(pins['A'][0]) / layout.scale * layout.scale
    mech = _mechanism_from_pins(pins, lift, bucket_cyl, layout.name, source)
    linkage = _placement(mech, layout, front_x)
    _check_lateral(linkage, source)
    if check_range:
        check_working_range(linkage, source)
    return linkage


def _pair(data: dict[str, Any], key: str, where: str) -> np.ndarray:
    """Read a finite [x, z] pair (a centre of mass)."""
    if key not in data:
        raise MechanismError(f'{where}: missing field {key!r} ([x, z] at the layout)')
    value = data[key]
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
            or not all(math.isfinite(float(v)) for v in value)):
        raise MechanismError(f'{where}: field {key!r} must be a pair of finite numbers [x, z], '
                             f'got {value!r}')
    return np.array([float(value[0]), float(value[1])])


def _bodies(data: dict[str, Any], bucket_data: dict[str, Any], scale: float,
            source: str) -> dict[str, Body] | None:
    """Read the optional ``bodies:`` section: every body of :data:`BODY_NAMES`."""
    spec = _mapping(data, 'bodies', source, required=False)
    if not spec:
        if 'bodies' in data:
            raise MechanismError(f'{source}: bodies must list {", ".join(BODY_NAMES)}')
        return None
    where = f'{source}: bodies'
    refuse_unknown(spec, set(BODY_NAMES), where)
    missing = [name for name in BODY_NAMES if name not in spec]
    if missing:
        raise MechanismError(f'{where}: missing body(ies) {", ".join(missing)} (give mass 0 '
                             'for a body to leave out)')
    for key in ('mass', 'mass_point'):
        if key in bucket_data:
            raise MechanismError(
                f'{source}: bucket: {key!r} cannot be honoured together with bodies: '
                "the bucket's mass properties are bodies.bucket (remove bucket." + key + ')',
                path=f'bucket.{key}')
    out = {}
    for name in BODY_NAMES:
        entry = _mapping(spec, name, where, required=True)
        here = f'{where}: {name}'
        refuse_unknown(entry, _MASS_KEYS, here)
        mass = _positive(entry, 'mass', here, allow_zero=True)
        com = _pair(entry, 'com', here) * scale
        inertia = _positive(entry, 'inertia', here, allow_zero=True) * scale * scale
        out[name] = Body(mass, (float(com[0]), float(com[1])), inertia)
    return out


def _machine(data: dict[str, Any], scale: float, source: str,
             bodies: dict[str, Body] | None) -> MachineData | None:
    """Read and check the optional ``machine:`` section (ISO 14397-1 tipping)."""
    spec = _mapping(data, 'machine', source, required=False)
    if not spec:
        return None
    where = f'{source}: machine'
    keys = HINGE_SCHEMA['machine'].keys
    refuse_unknown(spec, keys, where)
    missing = sorted(set(keys) - set(spec))
    if missing:
        raise MechanismError(f'{where}: missing field(s) {", ".join(missing)}')
    if bodies is None:
        raise MechanismError(f'{where}: needs bodies: (the front end moves the centre of mass)',
                             path='bodies')
    mass = _positive(spec, 'mass', where)
    front_mass = _positive(spec, 'front_mass', where)
    com = _pair(spec, 'com', where) * scale
    front_com = _pair(spec, 'front_com', where) * scale
    front = _number(spec, 'front_axle_x', where, 0.0) * scale
    rear = _number(spec, 'rear_axle_x', where, 0.0) * scale
    joint = _number(spec, 'articulation_x', where, 0.0) * scale
    track = _positive(spec, 'track_width', where) * scale
    angle = _positive(spec, 'articulation_angle', where)
    if angle >= 0.5 * math.pi:
        raise MechanismError(f'{where}: articulation_angle = {angle:g} rad must be below '
                             'pi/2 (radians, e.g. 0.6632 for 38 deg)',
                             path='machine.articulation_angle')
    if front == rear:
        raise MechanismError(f'{where}: front_axle_x and rear_axle_x coincide',
                             path='machine.rear_axle_x')
    if not min(front, rear) < joint < max(front, rear):
        raise MechanismError(f'{where}: articulation_x = {joint:g} m must lie between the axles',
                             path='machine.articulation_x')
    moving = sum(b.mass for b in bodies.values())
    if not moving < front_mass < mass:
        raise MechanismError(
            f"{where}: front_mass = {front_mass:g} kg must exceed the bodies' "
            f'{moving:g} kg and be below mass = {mass:g} kg', path='machine.front_mass')
    if not min(front, rear) < com[0] < max(front, rear):
        raise MechanismError(
            f'{where}: com x = {com[0]:g} m must lie between the axles (the empty machine '
            'must stand on both)', path='machine.com')
    return MachineData(mass, (float(com[0]), float(com[1])), front, rear, joint, track, angle,
                       front_mass, (float(front_com[0]), float(front_com[1])))


def _lateral(data: dict[str, Any], scale: float, source: str,
             counts: dict[str, int]) -> Lateral:
    """Read the optional ``lateral:`` section (each field a positive length)."""
    spec = _mapping(data, 'lateral', source, required=False)
    where = f'{source}: lateral'
    refuse_unknown(spec, LATERAL_KEYS, where)
    values = {key: _positive(spec, key, where) * scale for key in spec}
    if 'lift_arm_spacing' in values and counts['lift_arms'] < 2:
        raise MechanismError(f'{where}: lift_arm_spacing needs two or more lift arms '
                             f'(lift_arms = {counts["lift_arms"]})',
                             path='lateral.lift_arm_spacing')
    return Lateral(**values)


def _member_counts(linkage: Linkage) -> dict[str, int]:
    lift, bucket = linkage.cylinders()
    return {'lift_arm': linkage.lift_arms, 'bellcrank': linkage.bellcranks,
            'lift_cylinder': lift.count, 'bucket_cylinder': bucket.count}


def _per_design(value: Any) -> Any:
    """Return a number as it is, a batch's column (N, 1) as (N,)."""
    value = np.asarray(value, dtype=float)
    return value.reshape(-1) if value.ndim else value


def _evenly(centre_spacing: Any, count: int) -> list[Any]:
    """Centre planes of ``count`` members spread evenly over ``centre_spacing`` (y = 0 mid)."""
    if count == 1:
        return [0.0 * centre_spacing]
    return [(i / (count - 1) - 0.5) * centre_spacing for i in range(count)]


def lateral_planes(linkage: Linkage, arm_length: Any) -> dict[str, tuple[list[Any], Any]]:
    """
    Resolve a design's :class:`Lateral`: per member, (centre planes y, thickness), m.

    Members (:data:`LATERAL_MEMBERS`): ``lift_arm``, ``bellcrank`` (with
    its link), ``lift_cylinder``, ``bucket_cylinder``; a cylinder's thickness
    is its outer diameter.  The lift arms' centre planes are spread evenly
    over ``lift_arm_spacing`` (one arm on the centre line y = 0); a member
    whose count equals ``lift_arms`` lies in their planes; any other is
    spread over its own spacing (see :class:`Lateral`).  Works on a batch
    (``linkage`` of :func:`~wheel_loader_kinematics.loader.batch.stack_linkages`,
    ``arm_length`` A-O5 per design, (N,) or a number): every value
    broadcasts over the designs.
    """
    lat = linkage.lateral
    counts = _member_counts(linkage)
    lift, bucket = linkage.cylinders()
    arm_length = _per_design(arm_length)
    width = _per_design(linkage.bucket.width)

    def given(value: float | None, default: Any) -> Any:
        return default if value is None else value + 0.0 * arm_length

    thickness = {
        'lift_arm': given(lat.lift_arm_thickness, ARM_THICKNESS_RATIO * arm_length)}
    thickness['bellcrank'] = given(lat.bellcrank_thickness,
                                   BELLCRANK_THICKNESS_RATIO * thickness['lift_arm'])
    for key, cyl in (('lift_cylinder', lift), ('bucket_cylinder', bucket)):
        bore = _per_design(cyl.bore)
        thickness[key] = given(getattr(lat, f'{key}_diameter'),
                               bore * (1.0 + 2.0 * CYLINDER_WALL_RATIO) + 0.0 * arm_length)
    arms = counts['lift_arm']
    spacing = 0.0 * arm_length
    if arms > 1:
        spacing = given(lat.lift_arm_spacing, np.where(
            width > 0.0, ARM_SPACING_RATIO * width, ARM_SPACING_RATIO * arm_length))
    planes = {'lift_arm': (_evenly(spacing, arms), thickness['lift_arm'])}
    for key in LATERAL_MEMBERS[1:]:
        count = counts[key]
        if count == arms:
            planes[key] = (planes['lift_arm'][0], thickness[key])
            continue
        own = getattr(lat, f'{key}_spacing')
        if own is not None:
            centres = _evenly(own + 0.0 * arm_length, count)
        elif arms > 1:   # equal gaps between the lift arms' inner faces
            inner = spacing - thickness['lift_arm']
            gap = (inner - count * thickness[key]) / (count + 1)
            centres = [-0.5 * inner + (i + 1) * gap + (i + 0.5) * thickness[key]
                       for i in range(count)]
        else:            # flanking the single lift arm
            centres = _evenly(2.0 * (thickness['lift_arm'] + thickness[key]), count)
        planes[key] = (centres, thickness[key])
    return planes


def lateral_gap(planes: dict[str, tuple[list[Any], Any]], first: str, second: str) -> Any:
    """
    Smallest gap across the machine between two members' plates (m; < 0 where they overlap).

    min over the pairs of centre planes abs(y_i - y_j) less half of each thickness.
    """
    (ys, ts), (yo, to) = planes[first], planes[second]
    return np.min([np.abs(a - b) for a in ys for b in yo], axis=0) - 0.5 * (ts + to)


def _check_lateral(linkage: Linkage, source: str) -> None:
    """Refuse a lateral layout that cannot be built: arms apart, inside the bucket, barrels."""
    lat, where = linkage.lateral, f'{source}: lateral'
    counts = _member_counts(linkage)
    for key, cyl in zip(('lift_cylinder', 'bucket_cylinder'), linkage.cylinders(), strict=True):
        value = getattr(lat, f'{key}_diameter')
        if value is not None and value <= cyl.bore:
            raise MechanismError(f'{where}: {key}_diameter = {value:g} m must exceed the '
                                 f'{key} bore = {cyl.bore:g} m (the barrel outer diameter)',
                                 path=f'lateral.{key}_diameter')
        if getattr(lat, f'{key}_spacing') is not None and (
                counts[key] < 2 or counts[key] == counts['lift_arm']):
            raise MechanismError(
                f'{where}: {key}_spacing needs two or more of them in planes of their own '
                f'(count = {counts[key]}, lift_arms = {counts["lift_arm"]})',
                path=f'lateral.{key}_spacing')
    if lat.bellcrank_spacing is not None and (
            counts['bellcrank'] < 2 or counts['bellcrank'] == counts['lift_arm']):
        raise MechanismError(
            f'{where}: bellcrank_spacing needs two or more bellcranks in planes of their own '
            f'(bellcranks = {counts["bellcrank"]}, lift_arms = {counts["lift_arm"]})',
            path='lateral.bellcrank_spacing')
    if counts['lift_arm'] < 2:
        return
    pins = linkage.pins
    arm_length = _norm(np.subtract(pins['O5'], pins['A'])) if pins else 1.0
    planes = lateral_planes(linkage, arm_length)
    spacing = float(np.max(planes['lift_arm'][0]) - np.min(planes['lift_arm'][0]))
    arm = float(planes['lift_arm'][1])
    if spacing <= arm:
        raise MechanismError(f'{where}: lift_arm_spacing = {spacing:g} m must exceed the '
                             f'lift_arm_thickness = {arm:g} m (the lift arms overlap)',
                             path='lateral.lift_arm_spacing')
    width = float(linkage.bucket.width)
    if width > 0.0 and spacing + arm > width:
        raise MechanismError(
            f'{where}: lift_arm_spacing + lift_arm_thickness = {spacing + arm:g} m must not '
            f'exceed the bucket width = {width:g} m (the lift arms lie inside the bucket)',
            path='lateral.lift_arm_spacing')


def mechanism_from_hinge_dict(data: Any, source: str = '<dict>') -> Mechanism:
    """
    Convert a hinge-point description to a validated Mechanism.

    What :func:`wheel_loader_kinematics.descriptions.load_mechanism` calls
    for YAML files with a top-level ``hinge_points`` key.  The placement
    (pins, tip, cylinders) is the Linkage's: :func:`linkage_from_hinge_dict`.
    """
    return linkage_from_hinge_dict(data, source).mechanism


def _mechanism_from_pins(pins: dict[str, np.ndarray], lift: Cylinder, bucket: Cylinder,
                         name: str, source: str) -> Mechanism:
    """Return the loop description of a layout; every initial value exact."""
    a, b, c, d = pins['A'], pins['B'], pins['C'], pins['D']
    e, f, g, h, o5 = pins['E'], pins['F'], pins['G'], pins['H'], pins['O5']
    r1, r2, r3, r8, r9, r10 = a - b, c - a, b - c, e - d, f - e, a - f
    r11 = d - a
    if bucket.base == 'lift_arm':
        # D on the lift arm: r8 + r9 + (D - F) = 0, D - F turning with the arm.
        r10, r11 = d - f, np.zeros(2)
    x4 = _angle(o5 - f)
    rel = {'theta12': _wrap(_angle(g - f) - x4), 'theta13': _wrap(_angle(h - g) - x4),
           'theta14': _wrap(_angle(o5 - h) - x4)}
    theta2 = _angle(r2)
    initial = {'r3': _norm(r3), 'theta2': theta2, 'theta3': _angle(r3), 'r8': _norm(r8),
               'theta8': _angle(r8), 'theta9': _angle(r9), 'theta10': _angle(r10), **rel}
    data = {
        'name': name, 'angle_unit': 'rad',
        'r1': _norm(r1), 'theta1': _angle(r1), 'r2': _norm(r2),
        'r9': _norm(r9), 'r10': _norm(r10), 'r11': _norm(r11),
        'theta11': _angle(r11) if _norm(r11) > 0.0 else math.pi,
        'r12': _norm(g - f), 'r13': _norm(h - g), 'r14': _norm(o5 - h),
        'r15': _norm(f - o5), 'theta15': math.pi,
        'r3_min': lift.min_length, 'r3_max': lift.max_length,
        'r8_min': bucket.min_length, 'r8_max': bucket.max_length,
        'initial': initial,
    }
    # Dead points at the layout: the assembly branch would be undefined.
    for loop, (what, u, v) in {
            1: ('lift-arm crank C - A and lift cylinder B - C', r2, r3),
            2: ('bucket cylinder E - D and bellcrank arm F - E', r8, r9),
            3: ('link H - G and bucket crank O5 - H', h - g, o5 - h),
            4: ('bellcrank arm G - F and link H - G', g - f, h - g)}.items():
        cross = abs(float(u[0] * v[1] - u[1] * v[0])) / (_norm(u) * _norm(v))
        if cross < math.sin(LAYOUT_MIN_TRANSMISSION):
            raise MechanismError(
                f'{source}: hinge_points: {what} are in line at the layout (dead point, '
                f'transmission angle {math.degrees(math.asin(min(cross, 1.0))):.2f} deg); '
                'move a pin so the loop has a definite assembly', path='hinge_points')
        del loop
    try:
        return mechanism_from_dict(data, source=source)
    except MechanismError as exc:
        raise MechanismError(f'{exc} (derived from the hinge points)',
                             path='hinge_points') from None


def _placement(mech: Mechanism, layout: HingeLayout, front_x: float) -> Linkage:
    """Placement of a Mechanism from its layout pins."""
    pins, source = layout.pins, layout.source
    o5, h, t = pins['O5'], pins['H'], pins['T']
    x4 = _angle(o5 - pins['F'])
    psi0 = _angle(o5 - h)                     # bucket absolute angle at the layout
    tip = _rotate(t - o5, -psi0)
    assumptions: list[str] = []
    if 'heel' in pins:
        heel_point = pins['heel']
        if _norm(t - heel_point) < COINCIDENT:
            raise MechanismError(f'{source}: hinge_points: heel and T coincide',
                                 path='hinge_points.heel')
    else:
        ahead = 1.0 if t[0] >= o5[0] else -1.0
        heel_point = t - np.array([ahead * 0.5 * _norm(t - o5), 0.0])
        assumptions.append('no heel given: the bucket floor is horizontal at the layout')
    facing = 1 if t[0] >= heel_point[0] else -1
    floor0 = _angle(t - heel_point)
    psi_flat = _wrap(psi0 - (floor0 - (0.0 if facing > 0 else math.pi)))
    heel = _rotate(heel_point - o5, -psi0)

    def local(point: np.ndarray | None) -> tuple[float, float] | None:
        """Return a point of the machine frame at the layout in the bucket frame."""
        if point is None:
            return None
        return tuple(float(v) for v in _rotate(point - o5, -psi0))

    outline: tuple[tuple[float, float], ...] = ()
    if layout.outline:   # every point at once, each as local() turns it
        u, w = _rotate((np.array(layout.outline) - o5).T, -psi0)
        outline = tuple(zip(u.tolist(), w.tolist(), strict=True))
    bucket = replace(layout.bucket, load_point=local(layout.load_point),
                     mass_point=local(layout.mass_point))
    lift, bucket_cyl = layout.lift_cylinder, layout.bucket_cylinder
    arm_pivot = None
    if bucket_cyl.base == 'lift_arm':
        f_a = pins['F'] - pins['A']
        arm_pivot = (_norm(f_a), _wrap(_angle(f_a) - mech.initial.theta2))
    return Linkage(
        mechanism=mech, origin=(float(pins['A'][0]), float(pins['A'][1])),
        arm_pivot=arm_pivot,
        x4_offset=_wrap(x4 - mech.initial.theta2), tip=(float(tip[0]), float(tip[1])),
        heel=(float(heel[0]), float(heel[1])), psi_flat=psi_flat, facing=facing,
        ground_z=layout.ground_z, front_x=front_x, lift_cylinder=lift,
        bucket_cylinder=bucket_cyl, bucket=bucket, outline=outline,
        pins={k: (float(v[0]), float(v[1])) for k, v in pins.items()},
        assumptions=tuple(assumptions), carry_height=layout.carry_height,
        relief_pressure=layout.relief_pressure, bodies=layout.bodies, machine=layout.machine,
        lift_arms=layout.lift_arms, bellcranks=layout.bellcranks, lateral=layout.lateral)


#: Samples per cylinder stroke in the working-range check.
RANGE_SAMPLES = 41


def check_working_range(linkage: Linkage, source: str = '<linkage>') -> None:
    """
    Reject strokes the linkage cannot follow.

    Every combination of lift- and bucket-cylinder lengths within the
    strokes (a grid of :data:`RANGE_SAMPLES` squared poses) must close all
    three loops; otherwise the message names the cylinder length and loop.
    """
    mech = linkage.mechanism
    r3 = np.linspace(mech.r3_min, mech.r3_max, RANGE_SAMPLES)
    r8 = np.linspace(mech.r8_min, mech.r8_max, RANGE_SAMPLES)
    g3, g8 = np.meshgrid(r3, r8, indexing='ij')
    try:
        forward(mech, g3.ravel(), g8.ravel(), rates=False)
    except KinematicsError as exc:
        k = exc.index if exc.index is not None else 0
        what = {'loop1_open': 'the lift cylinder cannot reach the lift arm',
                'loop2_open': 'the bucket cylinder cannot reach the bellcrank',
                'loop3_open': 'the link cannot reach the bucket crank'}.get(exc.reason, str(exc))
        r3_at, r8_at = float(g3.ravel()[k]), float(g8.ravel()[k])
        if exc.reason == 'loop1_open':
            end = 'min_length' if r3_at - mech.r3_min < mech.r3_max - r3_at else 'max_length'
            path = f'lift_cylinder.{end}'
        else:
            end = 'min_length' if r8_at - mech.r8_min < mech.r8_max - r8_at else 'max_length'
            path = f'bucket_cylinder.{end}'
        raise MechanismError(
            f'{source}: the strokes cannot be reached: at lift cylinder length '
            f'{r3_at:.4f} m and bucket cylinder length {r8_at:.4f} m '
            f'{what} ({exc.reason}); shorten the stroke or move the pins', path=path) from None


# --------------------------------------------------------------------------
# The built-ins.


def builtin_loader_path() -> Path:
    """Path of the built-in 5-tonne-class description (package data)."""
    return _DATA_DIR / 'loader_5t.yaml'


def loader_5t_linkage() -> Linkage:
    """Return the built-in 5-tonne-class wheel loader (``data/loader_5t.yaml``)."""
    path = builtin_loader_path()
    return linkage_from_hinge_dict(read_yaml(path), source='loader_5t')


def loader_5t() -> Mechanism:
    """Return the built-in 5-tonne-class wheel loader as a Mechanism."""
    return loader_5t_linkage().mechanism


def gravity() -> float:
    """Return standard gravity in metres per second squared."""
    return _GRAVITY
