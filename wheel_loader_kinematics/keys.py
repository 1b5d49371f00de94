"""
The keys of a description: kind, range, default, and their JSON Schema.

A :class:`Key` is one key of a description's table: the hinge-point keys
(:data:`~wheel_loader_kinematics.loader.hinge.HINGE_SCHEMA`), the ``hydraulics:``
section's (:data:`~wheel_loader_kinematics.hydraulics.section.HYDRAULICS_KEYS`),
the ``material:`` section's
(:data:`~wheel_loader_kinematics.digging.material.MATERIAL_KEYS`) and the
``drive:`` section's (:data:`~wheel_loader_kinematics.digging.drive.DRIVE_KEYS`).  Each
table is the one definition of its keys: the section's reader checks a
value against it, with the section's own one-line messages, and
:meth:`Key.json_schema` gives the same key as JSON Schema (draft 2020-12),
from which :func:`~wheel_loader_kinematics.schema.json_schema` builds the
published ``doc/description.schema.json``.

This module imports nothing of the package, so that every section's reader
can hold its table here without importing another reader.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
import math
from typing import Any

__all__ = ['is_number', 'Key', 'PAIR_REF', 'PAIR_SCHEMA', 'section_json_schema']

#: Where the JSON Schema of a pair ``[x, z]`` is kept (its ``$defs``).
PAIR_REF = '#/$defs/pair'

#: The JSON Schema of a pair ``[x, z]`` of numbers.
PAIR_SCHEMA: dict[str, Any] = {
    'type': 'array', 'prefixItems': [{'type': 'number'}, {'type': 'number'}],
    'items': False, 'minItems': 2, 'description': 'a pair of numbers [x, z]'}


def is_number(value: Any) -> bool:
    """Say whether ``value`` is a finite number (an int or a float, not a bool)."""
    return (not isinstance(value, bool) and isinstance(value, (int, float))
            and math.isfinite(value))


@dataclass(frozen=True)
class Key:
    """
    One key of a description.

    ``kind``: ``number`` (finite; ``low`` and ``high`` bounds, ``strict``
    excludes ``low``, ``high_included`` includes ``high``), ``count`` (an
    integer >= 1), ``pair`` (two finite numbers ``[x, z]``), ``points`` (a
    list of at least ``least`` pairs), ``choice`` (one of ``choices``),
    ``sign`` (the integer 1 or -1), ``text`` (a string or a number),
    ``texts`` (a list of strings), ``name`` (a non-empty string),
    ``section`` (a mapping of the keys ``keys``; ``empty_ok``: ``null`` or
    ``{}`` stand for a section not given) or ``any`` (read by its own
    reader).  ``default`` is the value taken when the key is not given (for
    the readers that take one), ``unit`` the SI unit of a number.
    """

    kind: str
    required: bool = False
    low: float | None = None
    strict: bool = False
    high: float | None = None
    high_included: bool = False
    choices: tuple[str, ...] = ()
    least: int = 0
    keys: Mapping[str, Key] = field(default_factory=dict)
    empty_ok: bool = False
    default: Any = None
    unit: str = ''

    def expected(self) -> str:
        """Say what a value must be, for the message."""
        if self.kind == 'number':
            text = 'a number'
            if self.low is not None:
                text += f' {">" if self.strict else ">="} {self.low:g}'
            if self.high is not None:
                text += (f'{" and" if self.low is not None else ""} '
                         f'{"<=" if self.high_included else "<"} {self.high:g}')
            return text
        if self.kind == 'count':
            return 'an integer >= 1'
        if self.kind == 'pair':
            return 'a pair of finite numbers [x, z]'
        if self.kind == 'points':
            return f'a list of at least {self.least} points [x, z]'
        if self.kind == 'choice':
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        if self.kind == 'sign':
            return '1 or -1'
        if self.kind == 'text':
            return 'a text'
        if self.kind == 'texts':
            return 'a list of texts'
        if self.kind == 'name':
            return 'a non-empty string'
        if self.kind == 'section':
            return 'a mapping of ' + ', '.join(self.keys)
        return 'a value'

    def below(self, value: float) -> bool:
        """Say whether a number lies below the range (at ``low`` itself if ``strict``)."""
        return self.low is not None and (value <= self.low if self.strict else value < self.low)

    def above(self, value: float) -> bool:
        """Say whether a number lies above the range (at ``high`` unless ``high_included``)."""
        return self.high is not None and (value > self.high if self.high_included
                                          else value >= self.high)

    def json_schema(self) -> dict[str, Any]:
        """Return the key as JSON Schema (draft 2020-12; a pair refers to :data:`PAIR_REF`)."""
        out: dict[str, Any]
        if self.kind == 'number':
            out = {'type': 'number'}
            if self.low is not None:
                out['exclusiveMinimum' if self.strict else 'minimum'] = self.low
            if self.high is not None:
                out['maximum' if self.high_included else 'exclusiveMaximum'] = self.high
        elif self.kind == 'count':
            out = {'type': 'integer', 'minimum': 1}
        elif self.kind == 'pair':
            out = {'$ref': PAIR_REF}
        elif self.kind == 'points':
            out = {'type': 'array', 'minItems': self.least, 'items': {'$ref': PAIR_REF}}
        elif self.kind == 'choice':
            out = {'enum': list(self.choices)}
        elif self.kind == 'sign':
            out = {'enum': [1, -1]}
        elif self.kind == 'text':
            out = {'type': ['string', 'number']}
        elif self.kind == 'texts':
            out = {'type': 'array', 'items': {'type': 'string'}}
        elif self.kind == 'name':
            out = {'type': 'string', 'minLength': 1}
        elif self.kind == 'section':
            out = section_json_schema(self.keys, empty_ok=self.empty_ok)
        else:
            out = {}
        if self.default is not None:
            out['default'] = self.default
        if self.unit:
            out['description'] = f'{self.expected()}, {self.unit}'
        return out


def section_json_schema(keys: Mapping[str, Key], *, empty_ok: bool = False) -> dict[str, Any]:
    """
    Return the JSON Schema of a mapping of ``keys``: their schemas, the required, no other.

    ``empty_ok``: ``null`` and ``{}`` are taken too (a section not given);
    a mapping with any key needs the required ones.
    """
    required = [name for name, key in keys.items() if key.required]
    out: dict[str, Any] = {
        'type': ['object', 'null'] if empty_ok else 'object',
        'properties': {name: key.json_schema() for name, key in keys.items()},
        'additionalProperties': False}
    if required and empty_ok:
        out['if'] = {'type': 'object', 'minProperties': 1}
        out['then'] = {'required': required}
    elif required:
        out['required'] = required
    return out
