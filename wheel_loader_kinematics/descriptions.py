"""
The description loader: built-in machines by name, and YAML files.

One entry point for every caller (command line, node, replay, loader
report): :func:`load_machine` reads and validates a description once and
returns the :class:`Machine`: the linkage (loops, placement, bodies,
machine data, bucket, cylinders and strokes) and the hydraulic circuit.
:func:`load_mechanism` returns the three-loop
:class:`~wheel_loader_kinematics.kinematics.mechanism.Mechanism`, :func:`load_linkage`
the same machine with its placement in the machine frame
(:class:`~wheel_loader_kinematics.loader.hinge.Linkage`).  A name is a
built-in description (:func:`builtin_names`); anything else is the path of
a YAML file, either a loop description (the schema of
``Mechanism.to_dict()``, with its ``placement:`` section or placed by
:func:`~wheel_loader_kinematics.loader.geometry.assumed_linkage`) or a
hinge-point description (a top-level ``hinge_points`` key).  Every
Machine has its Linkage; the functions of
:mod:`~wheel_loader_kinematics.loader` take it (``machine.linkage``).

Every loader here goes through :func:`load_machine`, so a description that
one command refuses, every command refuses, with the same one line naming
the key path (:mod:`~wheel_loader_kinematics.schema`).

This module sits above :mod:`~wheel_loader_kinematics.kinematics.mechanism`,
:mod:`~wheel_loader_kinematics.loader.hinge` and
:mod:`~wheel_loader_kinematics.hydraulics.section` (the circuit's data and
reader), so that none of them imports another;
:mod:`~wheel_loader_kinematics.hydraulics.circuit` sits above it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
import json
import math
from pathlib import Path
from typing import Any

from wheel_loader_kinematics.digging.drive import Drive, drive_from_dict, DriveError
from wheel_loader_kinematics.digging.material import Material, material_from_dict, MaterialError
from wheel_loader_kinematics.hydraulics.section import Circuit, circuit_from_dict
from wheel_loader_kinematics.kinematics.mechanism import (
    li2015_path,
    Mechanism,
    mechanism_from_dict,
    MechanismError,
    PLACEMENT,
    read_yaml,
)
from wheel_loader_kinematics.loader.geometry import assumed_linkage, placed_linkage
from wheel_loader_kinematics.loader.hinge import (
    Body,
    BucketData,
    builtin_loader_path,
    Cylinder,
    HINGE_SCHEMA,
    Linkage,
    linkage_from_hinge_dict,
)
from wheel_loader_kinematics.schema import check_description, check_placement

__all__ = ['builtin_names', 'description_data', 'load_description', 'load_linkage',
           'load_machine', 'load_mechanism', 'Machine']

#: Built-in descriptions, YAML files of the package: name -> path.
_BUILTIN_FILES: dict[str, Callable[[], Path]] = {'li2015': li2015_path,
                                                 'loader_5t': builtin_loader_path}


def builtin_names() -> list[str]:
    """Names accepted by :func:`load_mechanism` and :func:`load_linkage` besides paths."""
    return sorted(_BUILTIN_FILES)


def _read(name_or_path: str | Path) -> tuple[Any, str]:
    """
    Return the parsed YAML of a description, its source (the built-in name or the path).

    A file that parses to nothing (empty, only comments) is a MechanismError
    naming the file, as every other unusable description is.
    """
    key = str(name_or_path)
    if key in _BUILTIN_FILES:
        return read_yaml(_BUILTIN_FILES[key]()), key
    path = Path(key)
    if not path.is_file():
        raise MechanismError(
            f'{key!r} is neither a built-in mechanism ({", ".join(builtin_names())}) '
            'nor a readable YAML file')
    data = read_yaml(path)
    if data is None:  # an empty file, only comments, or an empty document
        raise MechanismError(
            f'{key}: the file holds no description (empty YAML: expected a mapping with '
            'hinge_points: or the loop fields r1, r2, ...)')
    return data, key


@dataclass(frozen=True, eq=False)
class Machine:
    """
    A machine, read and validated once from its description (:func:`load_machine`).

    * ``name``: the description's ``name`` (the Mechanism's);
    * ``linkage``: the loops and their placement in the machine frame, the
      bodies, the machine data (mass, centre, axles, articulation), the
      bucket, the cylinders and their strokes
      (:class:`~wheel_loader_kinematics.loader.hinge.Linkage`), what every
      function of :mod:`~wheel_loader_kinematics.loader` takes.  Every
      Machine has one: the hinge points' placement, a loop description's
      ``placement:`` section, or, without it,
      :func:`~wheel_loader_kinematics.loader.geometry.assumed_linkage`'s;
    * ``hydraulics``: the working circuit
      (:class:`~wheel_loader_kinematics.hydraulics.section.Circuit`), ``None``
      for a description without a ``hydraulics:`` section;
    * ``description``: the free text of the description (``''`` if none);
    * ``material``: the material the machine digs by default
      (:class:`~wheel_loader_kinematics.digging.material.Material`, from a
      ``material:`` section: a preset's name or its keys), ``None`` without one;
    * ``drive``: the drive train and the tyres on the ground
      (:class:`~wheel_loader_kinematics.digging.drive.Drive`, from a
      ``drive:`` section: the traction curve, adhesion, rolling resistance,
      the engine's rated power), ``None`` without one.  A new section is a
      field here, its reader in :func:`load_machine` and its key in the
      schema;
    * ``source``: the built-in name or the file read (not compared: the same
      machine read from two files is equal);
    * ``document``: the description as read, as JSON (keys in the file's
      order), what :meth:`to_dict` gives back; compared with its keys sorted.

    Optional sections are ``None`` (``bodies``, ``machine_data``,
    ``hydraulics``), never missing attributes.  Equality and the hash cover
    everything the Machine holds but its source: unlike the Linkage's, they
    include the bodies, the layout's pins, the circuit and the description.
    """

    name: str
    linkage: Linkage
    hydraulics: Circuit | None = None
    description: str = ''
    material: Material | None = None
    drive: Drive | None = None
    document: str = field(default='{}', repr=False)
    source: str = ''

    def __repr__(self) -> str:
        """Name, source and the optional sections given (the whole is :meth:`to_dict`)."""
        given = [name for name, present in self.sections().items() if present]
        return (f'Machine({self.name!r}, source={self.source!r}, sections: '
                f'{", ".join(given) or "none"})')

    @cached_property
    def _key(self) -> tuple[Any, ...]:
        bodies = None if self.bodies is None else tuple(sorted(self.bodies.items()))
        canonical = json.dumps(json.loads(self.document), sort_keys=True)
        return (self.name, self.linkage, bodies, tuple(sorted(self.linkage.pins.items())),
                self.hydraulics, self.description, self.material, self.drive, canonical)

    def __eq__(self, other: object) -> bool:
        """Equal if everything but the source is (the bodies and the circuit included)."""
        if not isinstance(other, Machine):
            return NotImplemented
        return self._key == other._key

    def __hash__(self) -> int:
        """Hash what equality compares."""
        return hash(self._key)

    @property
    def mechanism(self) -> Mechanism:
        """Return the three-loop Mechanism (lengths, angles, strokes, initial configuration)."""
        return self.linkage.mechanism

    @property
    def bodies(self) -> dict[str, Body] | None:
        """Return the mass properties of the moving bodies, None without a bodies: section."""
        return self.linkage.bodies

    @property
    def machine_data(self) -> Any:
        """Return the whole machine for tipping (``MachineData``), None without machine:."""
        return self.linkage.machine

    @property
    def bucket(self) -> BucketData:
        """Return the bucket and load data."""
        return self.linkage.bucket

    def cylinders(self) -> tuple[Cylinder, Cylinder]:
        """Return the (lift, bucket) cylinders with their strokes."""
        return self.linkage.cylinders()

    def sections(self) -> dict[str, bool]:
        """Say which optional sections the description gives (False: the field is None)."""
        return {'bodies': self.bodies is not None, 'machine': self.machine_data is not None,
                'hydraulics': self.hydraulics is not None,
                'material': self.material is not None, 'drive': self.drive is not None}

    def to_dict(self) -> dict[str, Any]:
        """
        Return the description (the YAML schema) the Machine was read from.

        :func:`load_machine` of its YAML dump is an equal Machine with the
        same hash.
        """
        return json.loads(self.document)


def _located(exc: MechanismError, source: str) -> MechanismError:
    """Return ``exc`` as one line that names its key path (``exc.path``) after the source."""
    message = ' '.join(str(exc).split())
    path = getattr(exc, 'path', None)
    if path and path not in message:
        head = f'{source}: '
        rest = message[len(head):] if message.startswith(head) else message
        section = f'{path.split(".")[0]}: '
        if rest.startswith(section):  # 'machine: com x = ...': the path says the section
            rest = rest[len(section):]
        message = f'{head}{path}: {rest}'
    if message == str(exc):
        return exc
    located = type(exc)(message)
    located.path = path
    return located


def _text(data: dict[str, Any], key: str) -> str:
    value = data.get(key, '')
    return '' if value is None else str(value)


#: Keys only a hinge-point description has (a loop description has r1, ..., initial).
_HINGE_ONLY = frozenset(HINGE_SCHEMA) - {'name', 'description'}


def _is_hinge_description(data: Any) -> bool:
    """
    Say whether ``data`` is a hinge-point description (else a loop description).

    One with ``hinge_points``, or without it but with other keys of the
    hinge-point schema and none of a loop description's (``r1``,
    ``initial``): its missing ``hinge_points`` is named, not every key.
    """
    if not isinstance(data, dict):
        return False
    if 'hinge_points' in data:
        return True
    return not ({'r1', 'initial'} & set(data)) and bool(_HINGE_ONLY & set(data))


def _machine_of(data: Any, source: str) -> Machine:
    """Validate a description read by :func:`_read` once and build its Machine."""
    hydraulics = material = drive = None
    if _is_hinge_description(data):
        check_description(data, source)
        linkage = linkage_from_hinge_dict(data, source=source)
        if 'hydraulics' in data:
            hydraulics = circuit_from_dict(data['hydraulics'], linkage, source)
        if data.get('material') is not None:
            material = _material(data['material'], source)
        if data.get('drive') not in (None, {}):
            drive = _drive(data['drive'], source)
    else:
        linkage = _loop_linkage(data, source)
    try:
        document = json.dumps(data, allow_nan=False)
    except (TypeError, ValueError) as exc:  # keys or values YAML has and JSON has not
        raise MechanismError(f'{source}: the description holds data that is not plain '
                             f'(mappings with text keys, lists, numbers, text): {exc}') from None
    return Machine(name=linkage.name, linkage=linkage, hydraulics=hydraulics,
                   material=material, drive=drive,
                   description=_text(data, 'description') if isinstance(data, dict) else '',
                   document=document, source=source)


def _loop_linkage(data: Any, source: str) -> Linkage:
    """
    Return the Linkage of a loop description: its ``placement:`` section, else assumed.

    The section is held to :data:`~wheel_loader_kinematics.schema.PLACEMENT_SCHEMA`
    (errors name ``placement.<key>``); its angles are in the description's
    ``angle_unit``, converted as the loops' are, so that a placement written
    in degrees reads back to the same radians.  A description without one is
    placed here, once, by
    :func:`~wheel_loader_kinematics.loader.geometry.assumed_linkage`.
    """
    mech = mechanism_from_dict(data, source=source)
    if PLACEMENT not in data:
        return assumed_linkage(mech)
    check_placement(data, source)
    section = data[PLACEMENT]
    scale = math.pi / 180.0 if data.get('angle_unit') == 'deg' else 1.0

    def pair(key: str) -> tuple[float, float]:
        return float(section[key][0]), float(section[key][1])

    return placed_linkage(
        mech, origin=pair('origin'), x4_offset=float(section['x4_offset']) * scale,
        tip=pair('tip'), heel=pair('heel'), psi_flat=float(section['psi_flat']) * scale,
        facing=int(section['facing']), ground_z=float(section['ground_z']),
        front_x=float(section['front_x']),
        assumptions=tuple(section.get('assumptions') or ()))


def _material(section: Any, source: str) -> Material:
    """Read a description's ``material:`` section; its errors name the key path."""
    try:
        return material_from_dict(section)
    except MaterialError as exc:
        message = str(exc)
        error = MaterialError(f'{source}: {message}')
        error.path = message.split(' ', 1)[0].rstrip(':')
        raise error from None


def _drive(section: Any, source: str) -> Drive:
    """Read a description's ``drive:`` section; its errors name the key path."""
    try:
        return drive_from_dict(section)
    except DriveError as exc:
        error = DriveError(f'{source}: {exc}')
        error.path = exc.path
        raise error from None


def load_machine(name_or_path: str | Path) -> Machine:
    """
    Return the :class:`Machine` of a built-in name or a YAML description, validated once.

    The file is read once; the schema (:func:`~wheel_loader_kinematics.schema
    .check_description`), the linkage's checks (pins, strokes, loops) and the
    ``hydraulics:`` section's are made on that one reading.  Every problem is
    a :class:`~wheel_loader_kinematics.kinematics.mechanism.MechanismError` of one line
    naming the file, the key path, the value and what is expected.
    """
    data, source = _read(name_or_path)
    try:
        return _machine_of(data, source)
    except MechanismError as exc:
        raise _located(exc, source) from None


def description_data(name_or_path: str | Path) -> Any:
    """
    Return the parsed YAML of a description (name or path), for its optional sections.

    The file is not validated: :func:`load_machine` does that, and gives the sections typed.
    """
    return _read(name_or_path)[0]


def load_description(name_or_path: str | Path) -> tuple[Linkage, Any]:
    """
    Return the Linkage of a description and its parsed YAML, the file read once.

    The YAML is :meth:`Machine.to_dict`; the whole description is validated
    (:func:`load_machine`), its ``hydraulics:`` section included.
    """
    machine = load_machine(name_or_path)
    return machine.linkage, machine.to_dict()


def load_mechanism(name_or_path: str | Path) -> Mechanism:
    """Return a built-in mechanism by name, or load and validate a YAML file."""
    return load_machine(name_or_path).mechanism


def load_linkage(name_or_path: str | Path) -> Linkage:
    """
    Return a Linkage by built-in name or YAML path (:func:`load_machine`'s).

    A hinge-point description gives its own placement, a loop description
    its ``placement:`` section (li2015); one without it is placed by
    :func:`~wheel_loader_kinematics.loader.geometry.assumed_linkage`.
    """
    return load_machine(name_or_path).linkage
