"""
The schema of a hinge-point description, and its one validation.

:data:`~wheel_loader_kinematics.loader.hinge.HINGE_SCHEMA` lists every key of a
description (doc/machine.md, "Description file"), kept with the reader that
refuses any other key (:func:`~wheel_loader_kinematics.loader.hinge.read_layout`),
so that the keys are written once: its kind (a number with its range, a positive integer,
a pair ``[x, z]``, a list of points, a choice, a text, a section of further
keys) and whether it is required.  :func:`check_description` holds a parsed
description to it before anything is built, so that every structural error
(a missing or misspelt key, a list for a number, a number out of its range)
is one line naming the key path, the value and what is expected::

    loader_5t.yaml: lift_cylinder.max_length = -2.19: expected a number > 0
    loader_5t.yaml: bodies.link: missing field 'inertia' (expected a number >= 0)
    loader_5t.yaml: hinge_points: unknown field(s) Q (allowed: A, B, ...)

The ``hydraulics:`` section has its own schema and reader,
:func:`~wheel_loader_kinematics.hydraulics.section.circuit_from_dict`, with
the same form of message.  What needs the pins together (coincident pins, a
cylinder outside its stroke at the layout, a dead point, strokes the linkage
cannot follow) is checked when the linkage is built
(:func:`~wheel_loader_kinematics.loader.hinge.linkage_from_hinge_dict`); its
errors carry the key path too (``MechanismError.path``).

:data:`PLACEMENT_SCHEMA` is the ``placement:`` section of a loop
description (li2015), held to it by :func:`check_placement`.

:func:`json_schema` gives the same keys as JSON Schema (draft 2020-12), from
:data:`~wheel_loader_kinematics.loader.hinge.HINGE_SCHEMA`, the ``hydraulics:``
section's table, the ``material:`` section's and the ``placement:`` section's: the published
``doc/description.schema.json`` (doc/machine.md, "The published JSON
Schema").  :data:`NOT_COVERED` says
what it cannot say, which is checked here and by the readers in code.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from wheel_loader_kinematics.digging.drive import DRIVE_KEYS
from wheel_loader_kinematics.digging.material import MATERIAL_KEYS, PRESETS
from wheel_loader_kinematics.hydraulics.section import HYDRAULICS_KEYS
from wheel_loader_kinematics.keys import (
    is_number,
    Key,
    PAIR_SCHEMA,
    section_json_schema,
)
from wheel_loader_kinematics.kinematics.mechanism import MechanismError
from wheel_loader_kinematics.loader.hinge import HINGE_SCHEMA, PIN_BODIES

__all__ = ['check_description', 'check_placement', 'json_schema', 'Key',
           'NOT_COVERED', 'PLACEMENT_SCHEMA']


_PAIR = Key('pair', required=True)
_NUMBER = Key('number', required=True)

#: The ``placement:`` section of a loop description: the Mechanism in the machine frame
#: (:class:`~wheel_loader_kinematics.loader.hinge.Linkage`'s fields; angles in the
#: description's ``angle_unit``, lengths in metres).  Without it the description is placed by
#: :func:`~wheel_loader_kinematics.loader.geometry.assumed_linkage`.
PLACEMENT_SCHEMA: dict[str, Key] = {
    'origin': _PAIR,
    'x4_offset': _NUMBER,
    'tip': _PAIR,
    'heel': _PAIR,
    'psi_flat': _NUMBER,
    'facing': Key('sign', required=True),
    'ground_z': _NUMBER,
    'front_x': _NUMBER,
    'assumptions': Key('texts'),
}


def check_placement(data: dict[Any, Any], source: str = '<dict>') -> None:
    """
    Hold the ``placement:`` section of a loop description to :data:`PLACEMENT_SCHEMA`.

    ``data`` is the whole description; one line naming the key path
    (``placement.facing``) as :func:`check_description` gives.
    """
    _check_section({'placement': Key('section', required=True, keys=PLACEMENT_SCHEMA)},
                   {'placement': data.get('placement')}, '', source)


def _fail(source: str, path: str, message: str) -> MechanismError:
    return MechanismError(f'{source}: {path}{message}', path=path)


def _is_pair(value: Any) -> bool:
    return isinstance(value, (list, tuple)) and len(value) == 2 and all(map(is_number, value))


def _check_value(key: Key, value: Any, path: str, source: str) -> None:
    def wrong() -> MechanismError:
        return _fail(source, path, f' = {value!r}: expected {key.expected()}')

    if key.kind == 'number':
        if not is_number(value) or key.below(value) or key.above(value):
            raise wrong()
    elif key.kind == 'count':
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise wrong()
    elif key.kind == 'pair':
        if not _is_pair(value):
            raise wrong()
    elif key.kind == 'points':
        if not isinstance(value, list) or len(value) < key.least:
            raise wrong()
        for k, point in enumerate(value):
            if not _is_pair(point):
                raise _fail(source, f'{path}[{k}]',
                            f' = {point!r}: expected a pair of finite numbers [x, z]')
    elif key.kind == 'choice':
        if not isinstance(value, str) or value not in key.choices:
            raise wrong()
    elif key.kind == 'sign':
        if isinstance(value, bool) or not isinstance(value, int) or value not in (1, -1):
            raise wrong()
    elif key.kind == 'text':
        if isinstance(value, bool) or not isinstance(value, (str, int, float)):
            raise wrong()
    elif key.kind == 'texts':
        if not isinstance(value, list):
            raise wrong()
        for k, text in enumerate(value):
            if not isinstance(text, str):
                raise _fail(source, f'{path}[{k}]', f' = {text!r}: expected a text')
    elif key.kind == 'section':
        if not isinstance(value, dict):
            raise wrong()
        _check_section(key.keys, value, path, source)


def _missing(name: str, key: Key, path: str, source: str) -> MechanismError:
    parent, _, _ = path.rpartition('.')
    if parent == 'hinge_points':
        what = f'missing hinge point {name!r} ({PIN_BODIES[name]}; expected [x, z])'
    elif key.kind == 'section':
        what = f'missing mapping {name!r} (expected {key.expected()})'
    else:
        what = f'missing field {name!r} (expected {key.expected()})'
    return _fail(source, path, f': {what}')


def _check_section(keys: Mapping[str, Key], data: dict[Any, Any], where: str,
                   source: str) -> None:
    unknown = sorted(str(name) for name in data if name not in keys)
    if unknown:
        head = f'{source}: {where}' if where else source
        raise MechanismError(f'{head}: unknown field(s) {", ".join(unknown)} '
                             f'(allowed: {", ".join(sorted(keys))})',
                             path=f'{where}.{unknown[0]}' if where else unknown[0])
    for name, key in keys.items():
        path = f'{where}.{name}' if where else name
        value = data.get(name)
        if value is None or (key.empty_ok and value == {}):
            if key.required:
                raise _missing(name, key, path, source)
            if value is None and name in data and not key.empty_ok and key.kind != 'any':
                raise _fail(source, path, f' = None: expected {key.expected()}')
            continue
        _check_value(key, value, path, source)


def check_description(data: Any, source: str = '<dict>') -> None:
    """
    Hold a parsed hinge-point description to its table of keys; return if it is valid.

    The table is :data:`~wheel_loader_kinematics.loader.hinge.HINGE_SCHEMA`.  Raises
    :class:`~wheel_loader_kinematics.kinematics.mechanism.MechanismError` with
    one line naming the key path (``path``), the value and what is expected,
    for the first key that is missing, misspelt, of the wrong type or out of
    its range; then for a cylinder whose ``min_length`` is not below its
    ``max_length`` or whose ``rod`` is not thinner than its ``bore``.
    """
    if not isinstance(data, dict):
        raise MechanismError(f'{source}: a hinge-point description must be a mapping, '
                             f'got {data!r}', path='')
    _check_section(HINGE_SCHEMA, data, '', source)
    for name in ('lift_cylinder', 'bucket_cylinder'):
        cyl = data[name]
        if cyl['min_length'] >= cyl['max_length']:
            raise _fail(source, f'{name}.max_length',
                        f' = {cyl["max_length"]!r}: expected a length above min_length = '
                        f'{cyl["min_length"]!r}')
        bore, rod = cyl.get('bore', 0.0), cyl.get('rod', 0.0)
        if bore and rod >= bore:
            raise _fail(source, f'{name}.rod',
                        f' = {rod!r}: expected a rod diameter smaller than bore = {bore!r}')


#: What the JSON Schema cannot say, checked by the package in code (the schema's description).
NOT_COVERED = (
    "the rules between keys: a cylinder's min_length below its max_length and its rod thinner "
    'than its bore; the pins together (no two within 1 mm, the cylinders within their strokes '
    'at the layout, no dead point, strokes the linkage can follow); the machine centre between '
    'the axles, a machine: section only with a bodies: section, the lateral: layout against '
    'the bucket; the bores and rods above 0 that a hydraulics: section needs; in hydraulics: '
    'vapour_pressure < tank_pressure < relief_pressure, relief_pressure required unless the '
    'description gives one, a port_relief_pressure of 0 or above tank_pressure; in a material, '
    'repose and soil-metal friction angles at most friction_angle, adhesion at most cohesion, '
    'cohesion 0 for granular and above 0 for cohesive, loose_density at most bank_density, '
    'unit_weight between the loose and bank densities times g; in drive:, the rimpull points '
    'from speed 0 (a rimpull above 0 there), speeds increasing, forces at least 0 and not '
    'increasing, and nowhere more power (rimpull times speed) than rated_power. '
    'What JSON cannot tell: NaN and infinity (not JSON; YAML .nan and .inf are refused) and an '
    'integer written 2.0 (JSON Schema takes it as an integer; the package asks for 2). '
    'A loop description (r1, ..., initial: Mechanism.to_dict) is another format; '
    'its placement: section is $defs/placement'
)


def _material_json_schema() -> dict[str, Any]:
    """Return the ``material:`` section's JSON Schema: a preset's name, or a mapping."""
    preset = Key('choice', choices=tuple(PRESETS)).json_schema()
    mapping = section_json_schema({'preset': Key('choice', choices=tuple(PRESETS)),
                                   **MATERIAL_KEYS})
    required = mapping.pop('required')
    mapping['if'] = {'not': {'required': ['preset']}}
    mapping['then'] = {'required': required}
    return {'description': 'the material: section of a description or of a material file '
                           "(digging.material.load_material): a preset's name, or every key, "
                           'or a preset and the keys it overrides',
            'anyOf': [preset, mapping]}


def _placement_json_schema() -> dict[str, Any]:
    """Return the JSON Schema of a loop description's ``placement:`` section."""
    return {'description': 'the placement: section of a loop description (li2015): the '
                           'Mechanism in the machine frame, angles in its angle_unit, lengths '
                           'in metres; without it the package places it by assumption',
            **section_json_schema(PLACEMENT_SCHEMA)}


def json_schema() -> dict[str, Any]:
    """
    Return the JSON Schema (draft 2020-12) of a hinge-point description.

    Made from :data:`~wheel_loader_kinematics.loader.hinge.HINGE_SCHEMA`, the
    ``hydraulics:`` section's
    :data:`~wheel_loader_kinematics.hydraulics.section.HYDRAULICS_KEYS`,
    the ``material:`` section's
    :data:`~wheel_loader_kinematics.digging.material.MATERIAL_KEYS` (under
    ``$defs/material``), the ``drive:`` section's
    :data:`~wheel_loader_kinematics.digging.drive.DRIVE_KEYS` and a loop
    description's ``placement:`` section
    (:data:`PLACEMENT_SCHEMA`, under ``$defs/placement``): the same tables
    the package's checks read, so the schema and the checks agree on every
    key's kind, range and whether it is required.  Its ``description`` says what it does not cover
    (:data:`NOT_COVERED`).  ``doc/description.schema.json`` is this schema,
    written by ``scripts/description_schema.py``.
    """
    schema = section_json_schema(HINGE_SCHEMA)
    schema['properties']['hydraulics'] = section_json_schema(HYDRAULICS_KEYS)
    schema['properties']['material'] = {'$ref': '#/$defs/material'}
    schema['properties']['drive'] = {
        'description': 'the drive: section: the traction curve, the tyres on the ground, the '
                       "engine's rated power (digging.drive)",
        **section_json_schema(DRIVE_KEYS, empty_ok=True)}
    return {
        '$schema': 'https://json-schema.org/draft/2020-12/schema',
        'title': 'wheel_loader_kinematics hinge-point description',
        'description': ("A hinge-point description of a wheel loader's front end (YAML or "
                        'JSON; lengths in its length_unit, everything else SI; manual: '
                        'doc/machine.md, "Hinge-point description (YAML schema)"). Not '
                        f'covered here, checked by the package: {NOT_COVERED}.'),
        **schema,
        '$defs': {'pair': PAIR_SCHEMA, 'material': _material_json_schema(),
                  'placement': _placement_json_schema()},
    }
