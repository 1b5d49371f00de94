"""
The published JSON Schema of a description, held to the package by a validator of its own.

``doc/description.schema.json`` is :func:`schema.json_schema` (compared as
parsed JSON, numbers to a relative 1e-12).  The ``jsonschema`` library, an
independent implementation of draft 2020-12, then judges descriptions
against it: the built-in loader_5t and every description example of the
manual pass; every broken copy of ``test/test_broken_descriptions.py``
that the package refuses for a structural reason (a missing key, a wrong
type, a number out of range, an unknown key) is refused with the error at
the key path of the package's message, and the others (rules between keys)
pass, as the schema's description says; seeded random mutations of
loader_5t are refused by both or accepted by both.
"""

import copy
from dataclasses import asdict
import json
import math
from pathlib import Path
import random
import re

import jsonschema
import pytest
from test_broken_descriptions import BROKEN
from wheel_loader_kinematics.descriptions import load_machine
from wheel_loader_kinematics.digging.drive import DRIVE_KEYS
from wheel_loader_kinematics.digging.material import (
    material_from_dict,
    MaterialError,
    PRESETS,
)
from wheel_loader_kinematics.hydraulics.section import HYDRAULICS_KEYS
from wheel_loader_kinematics.kinematics.mechanism import MechanismError
from wheel_loader_kinematics.loader.hinge import builtin_loader_path, HINGE_SCHEMA, read_layout
from wheel_loader_kinematics.schema import json_schema, Key
import yaml

REPO = Path(__file__).resolve().parents[1]
PUBLISHED = REPO / 'doc' / 'description.schema.json'
VALIDATOR = jsonschema.Draft202012Validator


def _five_t():
    return yaml.safe_load(builtin_loader_path().read_text(encoding='utf-8'))


@pytest.fixture(scope='module')
def validator():
    schema = json.loads(PUBLISHED.read_text(encoding='utf-8'))
    VALIDATOR.check_schema(schema)
    return VALIDATOR(schema)


@pytest.fixture(scope='module')
def material_validator():
    schema = json.loads(PUBLISHED.read_text(encoding='utf-8'))
    return VALIDATOR({'$defs': schema['$defs'], '$ref': '#/$defs/material'})


def _same(published, generated, where='$'):
    """Assert two parsed JSON documents equal, numbers to a relative 1e-12."""
    if isinstance(generated, dict):
        assert isinstance(published, dict) and set(published) == set(generated), where
        for key, value in generated.items():
            _same(published[key], value, f'{where}.{key}')
    elif isinstance(generated, list):
        assert isinstance(published, list) and len(published) == len(generated), where
        for k, (a, b) in enumerate(zip(published, generated, strict=True)):
            _same(a, b, f'{where}[{k}]')
    elif isinstance(generated, (int, float)) and not isinstance(generated, bool):
        assert isinstance(published, (int, float)) and not isinstance(published, bool), where
        assert published == pytest.approx(generated, rel=1e-12, abs=0.0), where
    else:
        assert type(published) is type(generated) and published == generated, where


def test_the_published_schema_is_the_generated_one():
    published = json.loads(PUBLISHED.read_text(encoding='utf-8'))
    _same(published, json.loads(json.dumps(json_schema())))
    assert published['$schema'] == 'https://json-schema.org/draft/2020-12/schema'


def test_the_comparison_sees_a_changed_bound():
    # The check above can fail: one bound moved in its last digits but one is a difference.
    generated = json.loads(json.dumps(json_schema()))
    moved = copy.deepcopy(generated)
    machine = moved['properties']['machine']['properties']['articulation_angle']
    assert machine['exclusiveMaximum'] == pytest.approx(math.pi / 2, rel=1e-15)
    machine['exclusiveMaximum'] *= 1.0 + 1e-15
    _same(moved, generated)
    machine['exclusiveMaximum'] *= 1.0 + 1e-9
    with pytest.raises(AssertionError):
        _same(moved, generated)


def test_the_schema_holds_the_ranges_of_the_tables():
    # Independent figures: the bounds the manual states (doc/machine.md, doc/hydraulics.md,
    # doc/digging.md), read from the published file.
    schema = json.loads(PUBLISHED.read_text(encoding='utf-8'))
    top = schema['properties']
    assert set(top) == set(HINGE_SCHEMA)
    assert schema['additionalProperties'] is False
    assert set(schema['required']) == {'hinge_points', 'lift_cylinder', 'bucket_cylinder'}
    assert top['machine']['properties']['articulation_angle']['exclusiveMaximum'] == \
        pytest.approx(math.pi / 2)
    assert top['machine']['type'] == ['object', 'null']
    assert top['length_unit']['enum'] == ['m', 'mm']
    hydraulics = top['hydraulics']['properties']
    assert hydraulics['engine_speed_rpm']['maximum'] == 10000.0
    assert hydraulics['volumetric_efficiency'] == {'type': 'number', 'exclusiveMinimum': 0.0,
                                                   'maximum': 1.0}
    assert hydraulics['vapour_pressure']['exclusiveMinimum'] == -101325.0
    assert hydraulics['lift_spool']['properties']['overlap']['default'] == 0.15
    material = schema['$defs']['material']['anyOf'][1]['properties']
    assert material['friction_angle']['maximum'] == pytest.approx(math.radians(60.0))
    assert material['unit_weight']['maximum'] == 50.0e3


def _allowed(error: Exception) -> list[str]:
    """Return the keys a refusal of an unknown key lists as allowed."""
    found = re.search(r'unknown field\(s\) zz_unknown \(allowed: (.*)\)$', str(error))
    assert found, str(error)
    return found.group(1).split(', ')


@pytest.mark.parametrize('section', [
    (), ('hinge_points',), ('lift_cylinder',), ('bucket_cylinder',), ('bucket',), ('bodies',),
    ('bodies', 'link'), ('machine',), ('lateral',)], ids=lambda path: '.'.join(path) or 'top')
def test_the_hinge_reader_takes_the_published_keys_and_no_other(section):
    # The keys as the published file documents them (read as JSON, not the package's table):
    # the hinge-point reader (read_layout, which optimize's designs go through without
    # check_description) takes a description that gives every top-level one, and refuses a key
    # outside a section naming exactly the section's published keys as the allowed ones.
    schema = json.loads(PUBLISHED.read_text(encoding='utf-8'))
    documented = schema
    for name in section:
        documented = documented['properties'][name]
    data = _five_t()
    data['material'] = schema['$defs']['material']['anyOf'][0]['enum'][0]
    assert set(data) == set(schema['properties'])
    read_layout(data, 'loader_5t')
    target = data
    for name in section:
        target = target[name]
    target['zz_unknown'] = 1.0
    where = ': '.join(('loader_5t', *section))
    with pytest.raises(MechanismError, match=rf'^{where}: unknown field\(s\) zz_unknown ') as err:
        read_layout(data, 'loader_5t')
    assert _allowed(err.value) == sorted(documented['properties'])


def _yaml_blocks():
    for page in (REPO / 'README.md', *sorted((REPO / 'doc').glob('*.md'))):
        for block in re.findall(r'```yaml\n(.*?)```', page.read_text(encoding='utf-8'), re.S):
            yield page.name, yaml.safe_load(block)


def _doc_descriptions():
    """
    Return the manual's description examples: whole ones, and parts merged into the first.

    A block is a description (or a part of one) if every top-level key is a
    description's; a part (no ``hinge_points``) stands in the first whole
    example (its ``bodies.bucket`` replaces the ``bucket``'s mass, as
    doc/machine.md says).
    """
    blocks = [(page, data) for page, data in _yaml_blocks()
              if isinstance(data, dict) and set(data) <= set(HINGE_SCHEMA)]
    whole = [(page, data) for page, data in blocks if 'hinge_points' in data]
    found = {f'{page} example {k}': data for k, (page, data) in enumerate(whole)}
    for k, (page, part) in enumerate(blocks):
        if 'hinge_points' not in part:
            merged = copy.deepcopy(whole[0][1])
            if 'bodies' in part:
                for key in ('mass', 'mass_point'):
                    merged['bucket'].pop(key, None)
            merged.update(copy.deepcopy(part))
            found[f'{page} part {k} in the first example'] = merged
    return found


def test_the_builtin_and_every_doc_example_validate(tmp_path, validator):
    examples = {'loader_5t': _five_t(), **_doc_descriptions()}
    assert len(examples) >= 3, sorted(examples)   # loader_5t, the example, its masses
    for label, data in examples.items():
        path = tmp_path / 'example.yaml'
        path.write_text(yaml.safe_dump(data), encoding='utf-8')
        load_machine(path)                          # the package takes it
        errors = [e.message for e in validator.iter_errors(data)]
        assert errors == [], (label, errors)


def _paths(errors):
    """Return the key paths the errors name (``a.b``, ``a.b[2]``), as the package writes them."""
    found = set()
    for error in errors:
        if error.context:                       # anyOf: the errors of its branches
            found |= _paths(error.context)
            continue
        path = ''.join(f'[{p}]' if isinstance(p, int) else f'.{p}'
                       for p in error.absolute_path).lstrip('.')
        names = []
        if error.validator == 'required':
            names = [re.match(r"'(.+)' is a required property", error.message).group(1)]
        elif error.validator == 'additionalProperties':
            names = sorted(set(error.instance) - set(error.schema.get('properties', {})))
        found |= {f'{path}.{name}' if path else name for name in names} if names else {path}
    return found


#: The broken copies the package refuses for a rule between keys, which the schema passes.
BETWEEN_KEYS = {
    'a stroke ending below its start', 'a rod thicker than its bore',
    'a machine centre ahead of the axles', 'coincident pins', 'lift arms wider than the bucket',
    'pins at a dead point', 'a cylinder outside its stroke at the layout',
    'strokes the loops cannot follow', 'hydraulics without a bore',
    'a rimpull rising with speed', 'an engine weaker than its curve'}
#: Broken copies JSON cannot hold.
NOT_JSON = {'a not-a-number pin'}


@pytest.mark.parametrize(('case', 'edit', 'key_path'), BROKEN, ids=[c for c, _, _ in BROKEN])
def test_every_structural_refusal_is_the_validators_at_the_same_key_path(
        tmp_path, validator, case, edit, key_path):
    data = _five_t()
    edit(data)
    path = tmp_path / 'broken.yaml'
    path.write_text(yaml.safe_dump(data), encoding='utf-8')
    with pytest.raises(MechanismError) as caught:
        load_machine(path)
    assert caught.value.path.startswith(key_path)
    if case in NOT_JSON:
        with pytest.raises(ValueError, match='JSON compliant'):
            json.dumps(data, allow_nan=False)
        return
    errors = list(validator.iter_errors(data))
    if case in BETWEEN_KEYS:
        assert errors == [], (case, [e.message for e in errors])
        return
    assert errors, case
    assert caught.value.path in _paths(errors), (caught.value.path, _paths(errors))


def test_the_structural_cases_are_most_of_the_broken_copies():
    structural = {c for c, _, _ in BROKEN} - BETWEEN_KEYS - NOT_JSON
    assert (BETWEEN_KEYS | NOT_JSON) < {c for c, _, _ in BROKEN}
    assert len(structural) >= 25


def _walk(data, path=()):
    for key, value in data.items():
        yield (*path, key), value
        if isinstance(value, dict):
            yield from _walk(value, (*path, key))


def _key_at(path):
    """Return the package's Key of a key path (the tables its checks read)."""
    key = Key('section', keys={**HINGE_SCHEMA,
                               'hydraulics': Key('section', keys=HYDRAULICS_KEYS),
                               'drive': Key('section', keys=DRIVE_KEYS)})
    for name in path:
        key = key.keys[name]
    return key


def _mutations(data):
    """Every mutation of a description: delete a key, change a type, leave a range, add a key."""
    found = [('unknown', ('x_unknown',), 1.0)]
    for path, value in _walk(data):
        found.append(('delete', path, None))
        found += [('type', path, other) for other in ('x', [1.0], {'x': 1.0}, True, None)
                  if type(other) is not type(value)]
        key = _key_at(path)
        if key.low is not None:
            found.append(('range', path, key.low if key.strict else key.low - 1.0))
        if key.high is not None:
            found.append(('range', path, 1.5 * key.high + 1.0 if key.high_included
                          else key.high))
        if isinstance(value, dict):
            found.append(('unknown', (*path, 'x_unknown'), 1.0))
    return found


def _apply(data, kind, path, value):
    out = copy.deepcopy(data)
    target = out
    for key in path[:-1]:
        target = target[key]
    if kind == 'delete':
        target.pop(path[-1])
    else:
        target[path[-1]] = value
    return out


#: Deletions the package refuses by a rule between keys (the schema's description says so).
DELETIONS_BETWEEN_KEYS = {
    ('lift_cylinder', 'bore'), ('lift_cylinder', 'rod'), ('bucket_cylinder', 'bore'),
    ('bucket_cylinder', 'rod'),      # a hydraulics: section needs the bores and rods
    ('bodies',),                     # a machine: section needs the bodies
}


def test_random_mutations_are_refused_by_both_or_accepted_by_both(tmp_path, validator):
    base = _five_t()
    mutations = _mutations(base)
    assert len(mutations) > 500
    rng = random.Random(20260)
    sample = rng.sample(mutations, 400)
    sample += [m for m in mutations if m[0] == 'delete' and m[1] in DELETIONS_BETWEEN_KEYS]
    verdicts = {'refused': 0, 'accepted': 0}
    path = tmp_path / 'mutated.yaml'
    for kind, keys, value in sample:
        data = _apply(base, kind, keys, value)
        path.write_text(yaml.safe_dump(data), encoding='utf-8')
        try:
            load_machine(path)
            package = None
        except MechanismError as exc:
            package = exc
        errors = list(validator.iter_errors(data))
        what = (kind, '.'.join(keys), value, str(package), [e.message for e in errors])
        if kind == 'delete' and keys in DELETIONS_BETWEEN_KEYS:
            assert package is not None and errors == [], what
            continue
        assert (package is None) == (errors == []), what
        if package is not None:
            assert package.path in _paths(errors), what
        verdicts['accepted' if package is None else 'refused'] += 1
    assert verdicts['refused'] > 250 and verdicts['accepted'] > 5, verdicts


def test_an_integer_written_as_a_float_is_what_json_cannot_tell(tmp_path, validator):
    # Named in the schema's description: JSON Schema takes 2.0 as an integer.
    data = _five_t()
    data['lift_arms'] = 2.0
    path = tmp_path / 'float.yaml'
    path.write_text(yaml.safe_dump(data), encoding='utf-8')
    with pytest.raises(MechanismError, match=r'lift_arms = 2\.0: expected an integer >= 1'):
        load_machine(path)
    assert validator.is_valid(data)
    assert 'integer written 2.0' in validator.schema['description']


def test_the_material_presets_and_their_overrides_validate(material_validator):
    for name, material in PRESETS.items():
        for section in (name, asdict(material), {'preset': name},
                        {'preset': name, 'repose_angle': 0.9 * material.friction_angle}):
            material_from_dict(section)
            assert material_validator.is_valid(section), section


@pytest.mark.parametrize(('change', 'key'), [
    ({'friction_angle': 0.0}, 'friction_angle'),
    ({'friction_angle': math.radians(61.0)}, 'friction_angle'),
    ({'cohesion': -1.0}, 'cohesion'),
    ({'bank_density': 6000.0}, 'bank_density'),
    ({'unit_weight': 'heavy'}, 'unit_weight'),
    ({'kind': 'blasted_rock'}, 'kind'),
    ({'name': ''}, 'name'),
    ({'repose': 0.5}, 'repose'),
    ({'preset': 'peat'}, 'preset'),
])
def test_a_broken_material_is_refused_by_both(material_validator, change, key):
    section = {**asdict(PRESETS['dry_sand']), **change}
    with pytest.raises(MaterialError, match=key):
        material_from_dict(section)
    assert key in _paths(material_validator.iter_errors(section))


def test_a_material_without_a_preset_needs_every_key(material_validator):
    section = asdict(PRESETS['gravel'])
    section.pop('bank_density')
    with pytest.raises(MaterialError, match='missing key.*bank_density'):
        material_from_dict(section)
    assert 'bank_density' in _paths(material_validator.iter_errors(section))
    assert material_validator.is_valid({**section, 'preset': 'gravel'})


@pytest.fixture(scope='module')
def placement_validator():
    schema = json.loads(PUBLISHED.read_text(encoding='utf-8'))
    return VALIDATOR({'$defs': schema['$defs'], 'type': 'object',
                      'properties': {'placement': {'$ref': '#/$defs/placement'}}})


def test_li2015s_placement_validates_and_a_broken_one_is_refused_at_the_same_key(
        tmp_path, placement_validator):
    from test_descriptions import BROKEN_PLACEMENTS
    from wheel_loader_kinematics.kinematics.mechanism import li2015_path

    data = yaml.safe_load(li2015_path().read_text(encoding='utf-8'))
    assert placement_validator.is_valid(data)
    for k, (edit, key) in enumerate(BROKEN_PLACEMENTS):
        copied = copy.deepcopy(data)
        edit(copied['placement'])
        path = tmp_path / f'{k}.yaml'
        path.write_text(yaml.safe_dump(copied), encoding='utf-8')
        with pytest.raises(MechanismError) as info:
            load_machine(path)
        assert info.value.path == key
        if 'nan' in str(copied['placement']):
            continue                                    # no JSON: named in the description
        assert key in _paths(placement_validator.iter_errors(copied)), key
