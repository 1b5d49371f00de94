"""
The load cases (``wheel-loader-kinematics loadcases``) against independent truth.

* every body's equilibrium (forces and moments), computed here from the pin
  positions, the external force and, with weights, the description's masses;
  for ``loader_5t`` the positions and centres of mass are the YAML's own
  (its layout is the dig pose, which the test checks first), so nothing of
  the package's kinematics or statics enters the check;
* the insertion force is mu m g from the description's operating mass;
* the breakout case puts the limiting circuit exactly at the relief pressure
  (relief x piston area from the YAML's bores), the other at the ratio of
  the two ISO 14397-2 figures;
* superposition: statics is linear, so the combined case is insertion +
  breakout without weights (and insertion without + breakout with weights);
* the ``--json`` keys are the manual's table; bad input is one line and exit 2.
"""

import json
import math
from pathlib import Path
import re

from manual import section
import pytest
from wheel_loader_kinematics import cli
from wheel_loader_kinematics.descriptions import load_linkage
from wheel_loader_kinematics.kinematics.compound import forward, inverse
from wheel_loader_kinematics.loader.geometry import pin_positions
import yaml

TOP = Path(__file__).resolve().parents[1]
YAML = TOP / 'wheel_loader_kinematics' / 'data' / 'loader_5t.yaml'
G = 9.80665      # standard gravity (CGPM 1901)
PINS = ('A', 'B', 'C', 'D', 'E', 'F', 'G', 'H', 'O5')
CASES = ('insertion', 'breakout', 'combined')


def _run(capsys, *argv):
    status = cli.main(['loadcases', *argv])
    out, err = capsys.readouterr()
    return status, out, err


def _json(capsys, *argv):
    status, out, err = _run(capsys, *argv, '--json')
    assert status == 0, err
    return json.loads(out)


@pytest.fixture(scope='module')
def spec():
    return yaml.safe_load(YAML.read_text(encoding='utf-8'))


@pytest.fixture
def loader(capsys):
    return _json(capsys, 'loader_5t')


def _vec(pin):
    return (pin['x'], pin['z'])


def _neg(v):
    return (-v[0], -v[1])


def _balance(forces):
    """Return (|sum F| / max |F|, |sum M about the origin| / (max |F| x max lever))."""
    fx = sum(f[0] for _, f in forces)
    fz = sum(f[1] for _, f in forces)
    moment = sum(p[0] * f[1] - p[1] * f[0] for p, f in forces)
    scale = max(math.hypot(*f) for _, f in forces)
    lever = max(math.hypot(*p) for p, _ in forces)
    return math.hypot(fx, fz) / scale, abs(moment) / (scale * lever)


def _bodies(variant, point, at, weights, on_arm=False):
    """
    Return the forces on each body: (point, force) pairs, pins signed as the manual says.

    ``on_arm``: the bucket cylinder is based on the lift arm, so D acts on the arm.
    """
    p = {k: _vec(variant['pins'][k]) for k in PINS}

    def w(name):
        if weights is None:
            return []
        mass, com = weights[name]
        return [(com, (0.0, -mass * G))]

    return {
        'bucket': [(point, tuple(variant['force'])), (at['H'], p['H']), (at['O5'], p['O5'])]
        + w('bucket'),
        'link': [(at['H'], _neg(p['H'])), (at['G'], _neg(p['G']))] + w('link'),
        'bellcrank': [(at['E'], p['E']), (at['G'], p['G']), (at['F'], p['F'])]
        + w('bellcrank'),
        'lift_arm': [(at['A'], p['A']), (at['C'], p['C']), (at['F'], _neg(p['F'])),
                     (at['O5'], _neg(p['O5']))] + w('lift_arm')
        + ([(at['D'], _neg(p['D']))] if on_arm else []),
        'lift_cylinder': [(at['B'], p['B']), (at['C'], _neg(p['C']))]
        + w('lift_cylinder_barrel') + w('lift_cylinder_rod'),
        'bucket_cylinder': [(at['D'], p['D']), (at['E'], _neg(p['E']))]
        + w('bucket_cylinder_barrel') + w('bucket_cylinder_rod'),
    }


def _check_every_body(data, at, weights=None, tol=1e-9, on_arm=False):
    variant_key = 'without_weights' if weights is None else 'with_weights'
    checked = 0
    for name in CASES:
        case = data['cases'][name]
        variant = case[variant_key]
        for body, forces in _bodies(variant, case['point'], at, weights, on_arm).items():
            force_residual, moment_residual = _balance(forces)
            assert force_residual < tol, (name, variant_key, body, 'forces')
            assert moment_residual < tol, (name, variant_key, body, 'moments')
            checked += 1
        _check_frame_load(variant, weights)
    assert checked == 18


def _check_frame_load(variant, weights=None):
    """Check the whole front end: it puts the load and the weights on the front frame."""
    total = [variant['force'][0], variant['force'][1]]
    for mass, _ in (weights or {}).values():
        total[1] -= mass * G
    assert variant['frame_load'] == pytest.approx(total, rel=1e-9, abs=1e-6)


def test_the_dig_pose_is_loader_5t_layout_and_in_the_strokes(loader, spec):
    """The YAML's layout is its dig pose: its pins and masses are where the test takes them."""
    state = forward(load_linkage('loader_5t').mechanism, loader['pose']['r3'],
                    loader['pose']['r8'])
    at = pin_positions(load_linkage('loader_5t'), state)
    for name, (x, z) in spec['hinge_points'].items():
        assert (float(at[name][0]), float(at[name][1])) == pytest.approx((x, z), abs=1e-12)
    assert loader['pose']['in_stroke'] is True
    assert loader['pose']['floor_angle'] == pytest.approx(0.0, abs=1e-12)
    assert loader['pose']['tip'] == pytest.approx(spec['hinge_points']['T'], abs=1e-12)


def test_loader_5t_pins_balance_every_body_without_weights(loader, spec):
    _check_every_body(loader, spec['hinge_points'])


def test_loader_5t_pins_balance_every_body_with_the_member_weights(loader, spec):
    weights = {name: (body['mass'], tuple(body['com'])) for name, body in spec['bodies'].items()}
    _check_every_body(loader, spec['hinge_points'], weights)


def test_a_wrong_weight_breaks_the_balance(loader, spec):
    """The check can fail: a lift arm 10 kg heavier than the YAML's is out of balance."""
    weights = {name: (body['mass'], tuple(body['com'])) for name, body in spec['bodies'].items()}
    mass, com = weights['lift_arm']
    weights['lift_arm'] = (mass + 10.0, com)
    with pytest.raises(AssertionError):
        _check_every_body(loader, spec['hinge_points'], weights)


def test_the_insertion_force_is_the_traction_limit(capsys, loader, spec):
    mass = spec['machine']['mass']
    insertion = loader['cases']['insertion']
    for variant in ('without_weights', 'with_weights'):
        assert insertion[variant]['force'] == pytest.approx([-0.65 * mass * G, 0.0], rel=1e-12)
    assert loader['traction_limit'] == pytest.approx(0.65 * mass * G, rel=1e-12)
    assert insertion['point'] == pytest.approx(spec['hinge_points']['T'], abs=1e-12)
    other = _json(capsys, 'loader_5t', '--adhesion', '0.8', '--machine-mass', '20000')
    assert other['cases']['insertion']['without_weights']['force'][0] == pytest.approx(
        -0.8 * 20000 * G, rel=1e-12)
    # Linear: the pin forces scale with the force.
    ratio = 0.8 * 20000 / (0.65 * mass)
    for pin in PINS:
        assert other['cases']['insertion']['without_weights']['pins'][pin]['x'] == \
            pytest.approx(ratio * insertion['without_weights']['pins'][pin]['x'], rel=1e-9)


def test_the_breakout_puts_the_limiting_circuit_at_the_relief(loader, spec):
    relief = spec['relief_pressure']
    lift, bucket = spec['lift_cylinder'], spec['bucket_cylinder']
    lift_push = relief * lift['count'] * math.pi * lift['bore'] ** 2 / 4
    brk = loader['breakout']
    assert brk['force'] == min(brk['by_bucket_cylinder'], brk['by_lift_cylinders'])
    assert brk['by_lift_cylinders'] < brk['by_bucket_cylinder']   # loader_5t: the lift limits
    case = loader['cases']['breakout']
    plain, weighted = case['without_weights'], case['with_weights']
    assert plain['force'] == pytest.approx([0.0, -brk['force']], rel=1e-12)
    assert plain['lift_force'] == pytest.approx(lift_push, rel=1e-9)
    assert plain['lift_pressure'] == pytest.approx(relief, rel=1e-9)
    assert plain['lift_utilisation'] == pytest.approx(1.0, rel=1e-9)
    # The bucket cylinder's force per newton is the same: its share is the figures' ratio.
    assert plain['bucket_utilisation'] == pytest.approx(
        brk['force'] / brk['by_bucket_cylinder'], rel=1e-9)
    assert plain['holds'] is True
    # With the weights, the force left for breakout puts the lift cylinders at the relief again.
    assert weighted['force'] == pytest.approx([0.0, -brk['with_weights']], rel=1e-12)
    assert weighted['lift_force'] == pytest.approx(lift_push, rel=1e-9)
    assert weighted['holds'] is True
    # 0.1 m behind the tip along the flat floor (ISO 14397-2).
    tip = spec['hinge_points']['T']
    assert case['point'] == pytest.approx([tip[0] - 0.1, tip[1]], abs=1e-12)
    assert bucket['count'] == 1 and plain['bucket_pressure'] == pytest.approx(
        plain['bucket_force'] / (math.pi * bucket['bore'] ** 2 / 4), rel=1e-12)


def test_combined_is_insertion_plus_breakout(loader):
    """Statics is linear: the two loads together are the sum of each alone."""
    ins, brk, both = (loader['cases'][k] for k in CASES)
    assert both['without_weights']['force'] == pytest.approx(
        [ins['without_weights']['force'][0], brk['without_weights']['force'][1]], rel=1e-12)
    for key in ('lift_force', 'bucket_force'):
        assert both['without_weights'][key] == pytest.approx(
            ins['without_weights'][key] + brk['without_weights'][key], rel=1e-9)
        # With weights: the weights once, plus the two loads.
        assert both['with_weights'][key] == pytest.approx(
            ins['without_weights'][key] + brk['with_weights'][key], rel=1e-9)
    for pin in PINS:
        for axis in ('x', 'z'):
            scale = both['without_weights']['pins'][pin]['magnitude']
            assert both['without_weights']['pins'][pin][axis] == pytest.approx(
                ins['without_weights']['pins'][pin][axis]
                + brk['without_weights']['pins'][pin][axis], abs=1e-9 * scale)
            assert both['with_weights']['pins'][pin][axis] == pytest.approx(
                ins['without_weights']['pins'][pin][axis]
                + brk['with_weights']['pins'][pin][axis], abs=1e-9 * scale)
    # Full traction and full breakout at once is more than the relief holds in loader_5t.
    assert both['without_weights']['holds'] is False
    assert both['without_weights']['lift_utilisation'] > 1.0


def test_per_pin_is_the_total_over_the_parallel_members(loader, spec):
    counts = {'A': spec['lift_arms'], 'O5': spec['lift_arms'],
              'B': spec['lift_cylinder']['count'], 'C': spec['lift_cylinder']['count'],
              'D': spec['bucket_cylinder']['count'], 'E': spec['bucket_cylinder']['count'],
              'F': spec['bellcranks'], 'G': spec['bellcranks'], 'H': spec['bellcranks']}
    assert loader['pins_per_joint'] == counts
    for pin, row in loader['cases']['breakout']['without_weights']['pins'].items():
        assert row['magnitude'] == pytest.approx(math.hypot(row['x'], row['z']), rel=1e-12)
        assert row['per_pin'] == pytest.approx(row['magnitude'] / counts[pin], rel=1e-12)


def test_li2015_has_no_mass_no_relief_and_says_so(capsys):
    data = _json(capsys, 'li2015')
    assert data['cases'] == {'insertion': None, 'breakout': None, 'combined': None}
    notes = ' '.join(data['notes'])
    for needed in ('--machine-mass', '--breakout-force', 'no bodies', 'outside the strokes'):
        assert needed in notes
    status, out, _ = _run(capsys, 'li2015')
    assert status == 0 and out.count('not computed') == 3


def test_li2015_with_the_loads_given_balances_every_body(capsys):
    data = _json(capsys, 'li2015', '--machine-mass', '16000', '--breakout-force', '150000')
    linkage = load_linkage('li2015')
    # Outside the strokes (a note says so): placed by the angles, the stroke check off.
    state = inverse(linkage.mechanism, data['pose']['theta2'], data['pose']['theta14'],
                    check_stroke=False)
    assert float(state.r3) == pytest.approx(data['pose']['r3'], rel=1e-12)
    at = {k: (float(v[0]), float(v[1])) for k, v in pin_positions(linkage, state).items()}
    _check_every_body(data, at)
    facing = linkage.facing
    assert data['cases']['insertion']['without_weights']['force'] == pytest.approx(
        [-facing * 0.65 * 16000 * G, 0.0], rel=1e-12)
    assert data['cases']['breakout']['without_weights']['force'] == [0.0, -150000.0]
    for name in CASES:
        case = data['cases'][name]
        assert case['with_weights'] is None
        assert case['without_weights']['holds'] is None          # no bores, no relief
        assert case['without_weights']['lift_pressure'] is None
    status, out, _ = _run(capsys, 'li2015', '--machine-mass', '16000', '--breakout-force',
                          '150000')
    assert status == 0 and 'not checked' in out and 'n/a' in out


def test_a_bucket_cylinder_on_the_lift_arm_loads_the_frame_at_a_and_b(capsys, tmp_path):
    """With D on the lift arm the frame carries A and B only, and still the whole load."""
    from test_hinge import arm_based_description
    description = arm_based_description()
    path = tmp_path / 'arm_based.yaml'
    path.write_text(yaml.safe_dump(description), encoding='utf-8')
    data = _json(capsys, str(path))
    linkage = load_linkage(str(path))
    state = inverse(linkage.mechanism, data['pose']['theta2'], data['pose']['theta14'],
                    check_stroke=False)
    at = {k: (float(v[0]), float(v[1])) for k, v in pin_positions(linkage, state).items()}
    _check_every_body(data, at, on_arm=True)
    weights = {name: (body['mass'], tuple(body['com']))
               for name, body in description['bodies'].items()}
    for name in CASES:
        _check_frame_load(data['cases'][name]['with_weights'], weights)
    # D is a pin of the lift arm: counted on the frame, the load would be off by its force.
    plain = data['cases']['breakout']['without_weights']
    assert math.hypot(*_vec(plain['pins']['D'])) > 1e4


def _key_paths(value, prefix=''):
    """Every key path of the JSON, case, variant and pin names as CASE, VARIANT, PIN."""
    paths = set()
    if isinstance(value, dict):
        for key, item in value.items():
            name = key
            if prefix == 'cases.':
                name = 'CASE'
            elif prefix.startswith('cases.CASE.') and prefix.count('.') == 2 and key in (
                    'without_weights', 'with_weights'):
                name = 'VARIANT'
            elif prefix.endswith('pins.') or prefix == 'pins_per_joint.':
                name = 'PIN'
            path = prefix + name
            paths.add(path)
            paths |= _key_paths(item, path + '.')
    return paths


def test_json_keys_are_the_manual_table(loader):
    rows = [line for line in section('`loadcases --json` keys').splitlines()
            if line.startswith('| `')]
    documented = [re.match(r'\| `([^`]+)`', row).group(1) for row in rows]
    assert len(documented) == len(set(documented)), 'a key documented twice'
    assert set(documented) == _key_paths(loader)


def test_text_table_shows_the_json_figures(capsys, loader):
    status, out, _ = _run(capsys, 'loader_5t')
    assert status == 0
    pin_a = loader['cases']['combined']['without_weights']['pins']['A']
    row = next(line for line in out.split('Case combined')[1].splitlines()
               if line.startswith('  A '))
    assert [float(v) for v in row.split()[1:5]] == pytest.approx(
        [pin_a[k] / 1e3 for k in ('x', 'z', 'magnitude', 'per_pin')], abs=0.06)
    assert 'NO' in out.split('Case combined')[1]


@pytest.mark.parametrize('argv, named', [
    (['no_such_loader'], 'no_such_loader'),
    (['--adhesion', '-0.5'], '--adhesion'),
    (['--adhesion', 'nan'], '--adhesion'),
    (['--adhesion', '3'], '--adhesion'),
    (['--machine-mass', 'nan'], '--machine-mass'),
    (['--breakout-force', '-1'], '--breakout-force'),
    (['--pressure', 'inf'], '--pressure'),
    (['--adhesion', 'abc'], '--adhesion'),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, named):
    status, out, err = _run(capsys, *argv)
    assert status == 2
    assert out == ''
    lines = err.strip().splitlines()
    assert len(lines) == 1 and named in lines[0] and 'Traceback' not in err, err
    assert lines[0].startswith('wheel-loader-kinematics loadcases: error: ')


def test_the_manual_figures_of_loader_5t_are_the_command_s(loader):
    """The table of loader_5t's load cases: each row's first figures, as printed now."""
    rows = {line.split('|')[1].strip(): [c.strip() for c in line.split('|')[2:-1]]
            for line in section("loader_5t's load cases").splitlines()
            if line.startswith('| ') and line.split('|')[1].strip() in CASES}
    assert list(rows) == list(CASES)
    for name, cells in rows.items():
        case = loader['cases'][name]
        plain, weighted = case['without_weights'], case['with_weights']
        numbers = [float(v) for v in re.findall(r'-?\d+(?:\.\d+)?', cells[0])]
        assert numbers[:2] == pytest.approx([f / 1e3 for f in plain['force']], abs=0.06)
        assert float(cells[1].split()[0]) == pytest.approx(plain['lift_force'] / 1e3, abs=0.6)
        assert float(cells[2].split()[0]) == pytest.approx(plain['bucket_force'] / 1e3, abs=0.6)
        a_total, a_pin = (float(v) for v in cells[3].split('->')[0].split('/'))
        assert (a_total, a_pin) == pytest.approx(
            (plain['pins']['A']['magnitude'] / 1e3, plain['pins']['A']['per_pin'] / 1e3),
            abs=0.6)
        with_a = float(cells[3].split('->')[1].split('/')[0])
        assert with_a == pytest.approx(weighted['pins']['A']['magnitude'] / 1e3, abs=0.6)
        assert float(cells[7].split('->')[0]) == pytest.approx(
            plain['pins']['H']['magnitude'] / 1e3, abs=0.6)
