"""Design metrics and the report command, against independent calculations."""

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from wheel_loader_kinematics.compound import forward
from wheel_loader_kinematics.loader.geometry import bucket_angle, pin_positions, tip_kinematics
from wheel_loader_kinematics.loader.hinge import (
    builtin_loader_path,
    linkage_from_hinge_dict,
    loader_5t_linkage,
)
from wheel_loader_kinematics.loader.metrics import (
    bucket_capacity,
    design_metrics,
    levelling,
    transmission_survey,
)
from wheel_loader_kinematics.loader.report import main
import yaml


@pytest.fixture(scope='module')
def five_t():
    linkage = loader_5t_linkage()
    return linkage, design_metrics(linkage)


def test_dump_clearance_and_reach_by_root_solve(five_t):
    linkage, metrics = five_t
    m = linkage.mechanism

    def floor(r8):
        return bucket_angle(linkage, forward(m, m.r3_max, r8)) + math.radians(45.0)

    # The 45 deg discharge on the branch before the dump toggle (larger r8).
    r8 = brentq(floor, 1.49, m.r8_max, xtol=1e-14)
    tip = tip_kinematics(linkage, forward(m, m.r3_max, r8)).position
    assert metrics['dump']['clearance_45'] == pytest.approx(tip[1] - linkage.ground_z, abs=1e-9)
    assert metrics['dump']['reach_45'] == pytest.approx(tip[0] - linkage.front_x, abs=1e-9)
    # The 5-t class (ZL50): about 2.9-3.1 m dump clearance and 1.1-1.3 m reach.
    assert 2.8 < metrics['dump']['clearance_45'] < 3.3
    assert 1.0 < metrics['dump']['reach_45'] < 1.4


def test_design_requirements_of_the_builtin(five_t):
    _, r = five_t
    deg = math.degrees
    assert deg(r['dump']['discharge_angle_max_height']) >= 45.0
    assert deg(r['rollback']['ground']) >= 42.0
    assert deg(r['rollback']['max_height']) >= 40.0
    assert deg(r['levelling']['held_at_full_rollback']['range']) <= 10.0
    for loop in ('lift', 'bellcrank', 'bucket'):
        assert not r['transmission'][loop]['dead_point']
        assert deg(r['transmission'][loop]['min']) >= 15.0
    assert r['transmission']['closed_fraction'] == 1.0
    for cyl in ('lift', 'bucket'):
        assert r['strokes'][cyl]['used'] <= r['strokes'][cyl]['available'] + 1e-12
    assert 4.0 < r['lift_arm']['hinge_pin_height_max'] < 4.4
    assert 2.9 < r['capacity']['heaped'] < 3.3
    assert r['notes'] == []


def test_rollback_and_discharge_by_scan(five_t):
    linkage, r = five_t
    m = linkage.mechanism
    r8 = np.linspace(m.r8_min, m.r8_max, 2001)
    top = bucket_angle(linkage, forward(m, np.full_like(r8, m.r3_max), r8))
    assert r['dump']['discharge_angle_max_height'] == pytest.approx(-top.min(), abs=1e-4)
    assert r['rollback']['max_height'] == pytest.approx(top.max(), abs=1e-4)
    # Carry position: bucket pivot at the carry height.
    th2 = forward(m, np.linspace(m.r3_min, m.r3_max, 4001), m.r8_max)
    z = pin_positions(linkage, th2)['O5'][1]
    k = int(np.argmin(np.abs(z - linkage.carry_height)))
    carry = bucket_angle(linkage, forward(m, np.full_like(r8, th2.r3[k]), r8)).max()
    assert r['rollback']['carry'] == pytest.approx(carry, abs=2e-3)


def test_levelling_of_parallelogram_is_zero():
    from test_hinge import parallelogram_description
    linkage = linkage_from_hinge_dict(parallelogram_description())
    lev = levelling(linkage, linkage.mechanism.r10)
    assert abs(lev['range']) < 1e-12 and abs(lev['start']) < 1e-12
    # Off the parallelogram length the bucket does tilt.
    assert levelling(linkage, 1.46)['range'] > 1e-3


def test_transmission_survey_finds_the_dump_toggle(five_t):
    linkage, _ = five_t
    m = linkage.mechanism
    survey = transmission_survey(linkage, samples=41)
    link = survey['link']
    assert link['r3'] == pytest.approx(m.r3_max) and link['r8'] == pytest.approx(m.r8_min)
    state = forward(m, m.r3_max, m.r8_min)
    assert link['min'] == pytest.approx(state.transmission_link, abs=1e-12)


def test_bucket_capacity_of_a_rectangle():
    data = yaml.safe_load(builtin_loader_path().read_text(encoding='utf-8'))
    data['bucket']['outline'] = [[3.252, 0.0], [2.252, 0.0], [2.252, 0.8], [3.252, 0.8]]
    data['bucket']['width'] = 2.0
    cap = bucket_capacity(linkage_from_hinge_dict(data))
    b = 0.8
    assert cap['struck'] == pytest.approx(1.0 * 0.8 * 2.0)
    assert cap['heaped'] == pytest.approx(1.6 + b * b * 2.0 / 8 - b ** 3 / 24)


def test_report_command(capsys, tmp_path):
    assert main([]) == 0
    out = capsys.readouterr().out
    assert 'dump clearance at 45 deg discharge' in out and 'loader_5t' in out
    assert main(['li2015']) == 0
    assert 'assumed' in capsys.readouterr().out
    assert main(['loader_5t', '--json', '--load-mass', '3000']) == 0
    data = json.loads(capsys.readouterr().out)
    assert data['statics']['load_mass'] == 3000.0


@pytest.mark.parametrize('argv, message', [
    (['/no/such/file.yaml'], 'neither a built-in'),
    (['BAD'], 'missing hinge point'),
    (['loader_5t', '--pressure', '-5'], '--pressure must be'),
    (['loader_5t', '--bogus'], 'unrecognized arguments'),
])
def test_report_rejects_bad_input(argv, message, capsys, tmp_path):
    if argv[0] == 'BAD':
        data = yaml.safe_load(builtin_loader_path().read_text(encoding='utf-8'))
        data['hinge_points'].pop('E')
        path = tmp_path / 'bad.yaml'
        path.write_text(yaml.safe_dump(data), encoding='utf-8')
        argv = [str(path)]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_pin_force_cases(five_t):
    linkage, r = five_t
    lift, bucket = linkage.cylinders()
    st = r['statics']
    assert st['breakout_effective'] == min(st['breakout_bucket_cylinder'],
                                           st['breakout_lift_cylinders'])
    # The 5-t loader's breakout is limited by the lift cylinders: at the effective force
    # they work at exactly the relief pressure.
    brk = r['pin_forces']['breakout']
    assert brk['C'] == pytest.approx(linkage.relief_pressure * lift.piston_area, rel=1e-9)
    assert brk['E'] < linkage.relief_pressure * bucket.piston_area
    carry = r['pin_forces']['carry']
    assert carry['G'] == pytest.approx(carry['H']) == pytest.approx(abs(carry['link']))
    assert all(v > 0.0 for v in carry.values())
