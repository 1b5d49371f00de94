"""
Payload weighing (estimation.weighing) against independent truth.

The payload's regressors against the dynamics' own payload term; a held
pose against the plant's holding pressures (closed form); simulated lifts on
the hydraulic plant, whose friction (1.5 x) and load centre (+0.2 m) differ
from what the weigher knows, against the payload simulated; the
Savitzky-Golay rates against a known motion; the command line's bad input.
"""

from dataclasses import replace
import json
import re

from manual import section
import numpy as np
import pytest
from wheel_loader_kinematics import cli
from wheel_loader_kinematics import estimate as command
from wheel_loader_kinematics.csvio import write_columns
from wheel_loader_kinematics.descriptions import load_description
from wheel_loader_kinematics.estimation import weighing as w
from wheel_loader_kinematics.estimation.columns import smoothing_span
from wheel_loader_kinematics.estimation.lifts import record_lift, Truth, truth_plant
from wheel_loader_kinematics.hydraulics.circuit import load_circuit
from wheel_loader_kinematics.hydraulics.coupling import holding_pressures
from wheel_loader_kinematics.kinematics.compound import forward
from wheel_loader_kinematics.loader.dynamics import inverse_dynamics
import yaml

LINKAGE, CIRCUIT = load_circuit('loader_5t')
KEY = w.machine_key(load_description('loader_5t')[1])
RATED = LINKAGE.bucket.rated_load


def _with_load(local):
    return replace(LINKAGE, bucket=replace(LINKAGE.bucket, load_point=local))


def test_payload_regressors_are_the_dynamics_payload_term():
    """J^-T Q(theta) equals inverse_dynamics(with payload) - inverse_dynamics(empty)."""
    rng = np.random.default_rng(1)
    m = LINKAGE.mechanism
    r3 = rng.uniform(m.r3_min + 0.05, m.r3_max - 0.05, 6)
    r8 = rng.uniform(m.r8_min + 0.05, m.r8_max - 0.05, 6)
    state = forward(m, r3, r8, rng.normal(0, 0.1, 6), rng.normal(0, 0.1, 6),
                    rng.normal(0, 0.5, 6), rng.normal(0, 0.5, 6))
    basis = w._basis(LINKAGE, state)
    for mass, (u, v) in ((800.0, (0.3, 0.2)), (5000.0, (0.65, 0.45)), (1.0, (-0.2, 0.9))):
        linkage = _with_load((u, v))
        loaded = np.stack(inverse_dynamics(linkage, state, mass), -1)
        empty = np.stack(inverse_dynamics(linkage, state, 0.0), -1)
        theta = np.array([mass, mass * u, mass * v, mass * (u * u + v * v)])
        assert basis @ theta == pytest.approx(loaded - empty, rel=1e-9, abs=1e-6)


def _held(payload, local, r3=1.8, r8=1.75, n=300):
    """Return a noise-free record of the arm held at the plant's holding pressures."""
    linkage = _with_load(local)
    s = forward(LINKAGE.mechanism, r3, r8)
    p = holding_pressures(linkage, CIRCUIT, (float(s.theta2), float(s.theta14)), payload)
    t = 0.01 * np.arange(n)
    return w.Samples.from_columns({'t': t, 'r3': np.full(n, r3), 'r8': np.full(n, r8),
                                   **{name: np.full(n, p[2 + k]) for k, name in
                                      enumerate(w.SENSOR_COLUMNS[3:])}})


def _plain():
    return w.Calibration('loader_5t', KEY, w.Settings.default(LINKAGE), 0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize('payload, local', [(0.0, (0.35, 0.28)), (3000.0, (0.55, 0.3)),
                                            (6000.0, (0.35, 0.5))])
def test_a_held_arm_weighs_its_payload_wherever_the_centre_is(payload, local):
    done, skipped = w.weigh(LINKAGE, _held(payload, local), _plain(), circuit=CIRCUIT)
    assert not skipped
    assert [e.kind for e in done] == ['hold']
    assert done[0].payload_kg == pytest.approx(payload, abs=0.5)
    if payload:   # the horizontal place of the centre is identified at rest
        state = forward(LINKAGE.mechanism, 1.8, 1.75)
        from wheel_loader_kinematics.loader.geometry import bucket_point
        truth = bucket_point(LINKAGE, state, local).position[0]
        found = bucket_point(LINKAGE, state, done[0].centre).position[0]
        assert float(found) == pytest.approx(float(truth), abs=1e-3)


def test_savitzky_golay_rates_of_a_known_motion():
    t = 0.01 * np.arange(400)
    r3 = 1.6 + 0.1 * np.sin(1.3 * t)
    samples = w.Samples(t=t, r3=r3, r8=np.full_like(t, 1.7), p=np.zeros((len(t), 4)))
    _, v3, a3, *_ = w._smooth(samples, w.Settings.default(LINKAGE))
    inner = slice(60, -60)
    assert v3[inner] == pytest.approx((0.13 * np.cos(1.3 * t))[inner], abs=2e-4)
    assert a3[inner] == pytest.approx((-0.169 * np.sin(1.3 * t))[inner], abs=2e-3)


@pytest.mark.parametrize('n, dt, seconds, span', [
    (400, 0.01, 0.25, 25),    # 25 samples, odd: kept
    (400, 0.01, 0.24, 25),    # 24, even: one more
    (400, 0.01, 0.26, 27),
    (400, 0.01, 0.256, 27),   # 25.6 rounds to 26, then 27 (not cut to 25)
    (400, 0.004, 0.1, 25),    # 250 Hz
    (400, 0.01, 0.02, 5),     # 2 -> 3, below the floor of 5
    (400, 0.01, 0.0, 5),
    (400, 0.01, 10.0, 399),   # 1001 clipped: the longest odd span below 400 samples
    (401, 0.01, 10.0, 399),   # below 401: 399, not 401
    (402, 0.01, 10.0, 401),
    (10, 0.01, 0.25, 9),      # the shortest record the weigher takes
    (11, 0.01, 0.25, 9),
    (7, 0.01, 0.25, 5),
    (6, 0.01, 0.25, 5),
    (5, 0.01, 0.25, 5),       # n - 2 = 3 is below the floor: the whole record
])
def test_the_smoothing_span_rule_at_its_bounds(n, dt, seconds, span):
    # Hand-counted: seconds / dt samples, made odd, within [5, the longest odd span below n].
    assert smoothing_span(n, dt, seconds) == span


def test_truth_plant_differs_as_specified():
    plant, circuit = truth_plant(LINKAGE, CIRCUIT, Truth())
    assert circuit.lift_cylinder.coulomb_friction == 1.5 * CIRCUIT.lift_cylinder.coulomb_friction
    s = forward(LINKAGE.mechanism, *_layout())
    from wheel_loader_kinematics.loader.geometry import bucket_point
    a = bucket_point(LINKAGE, s, LINKAGE.bucket.load_point).position
    b = bucket_point(plant, s, plant.bucket.load_point).position
    assert (float(b[0] - a[0]), float(b[1] - a[1])) == pytest.approx((0.2, 0.0), abs=1e-12)


def _layout():
    from wheel_loader_kinematics.kinematics.compound import initial_state
    s = initial_state(LINKAGE.mechanism)
    return float(s.r3), float(s.r8)


def _samples(kg, u, seed, **kw):
    return w.Samples.from_columns(record_lift(LINKAGE, CIRCUIT, kg, u, seed=seed, **kw),
                                  f'{kg:g} kg at {u:g}')


@pytest.fixture(scope='module')
def calibration():
    records = [(_samples(kg, u, seed), kg)
               for seed, (kg, u) in enumerate(((0.0, 1.0), (0.0, 0.3), (5000.0, 1.0),
                                               (5000.0, 0.3)))]
    return w.calibrate(LINKAGE, records, KEY, circuit=CIRCUIT)


def test_calibration_recovers_the_truth_friction_at_lift_speeds(calibration):
    """The fitted friction at the speeds lifted is the truth plant's (1.5 x the description)."""
    c = CIRCUIT.lift_cylinder
    for v in (0.06, 0.14):
        truth = 1.5 * (c.coulomb_friction + c.viscous_friction * v)
        fitted = calibration.lift_coulomb + calibration.lift_viscous * v + calibration.lift_offset
        assert fitted == pytest.approx(truth, abs=1200.0)
    described = c.coulomb_friction + c.viscous_friction * 0.14
    assert abs(fitted - truth) < abs(described - truth)


@pytest.mark.parametrize('kg, u, seed', [(2500.0, 0.8, 11), (6000.0, 0.6, 12), (0.0, 0.3, 13),
                                         (4000.0, 1.0, 14)])
def test_dynamic_weighing_of_simulated_lifts(calibration, kg, u, seed):
    done, skipped = w.weigh(LINKAGE, _samples(kg, u, seed, rest_s=3.0, hold_s=4.0), calibration,
                            circuit=CIRCUIT)
    lifts = [e for e in done if e.kind == 'lift']
    assert len(lifts) == 1, skipped
    assert lifts[0].payload_kg == pytest.approx(kg, abs=0.01 * RATED)
    assert 0.5 < lifts[0].sigma_kg < 0.01 * RATED
    holds = [e for e in done if e.kind == 'hold']
    assert holds
    # One noisy hold: its error is the sensors' (sd about 10 kg here), so a single one may
    # pass the 0.5 % target, which is a 95 % figure (bench_weighing: 190 holds); the
    # noise-free record below holds the model to a tenth of it.
    for e in holds:
        assert e.payload_kg == pytest.approx(kg, abs=0.01 * RATED)
    exact, _ = w.weigh(LINKAGE, w.Samples.from_columns(record_lift(
        LINKAGE, CIRCUIT, kg, u, seed=seed, rest_s=3.0, hold_s=4.0, noise=None)), calibration,
        circuit=CIRCUIT)
    for e in exact:
        bound = 0.0005 * RATED if e.kind == 'hold' else 0.005 * RATED
        assert e.payload_kg == pytest.approx(kg, abs=bound), e


def test_without_friction_compensation_a_fast_lift_weighs_wrong(calibration):
    """The friction matters: weighed as frictionless, a full-speed lift is far off."""
    samples = _samples(3000.0, 1.0, 21)
    right, wrong = ([e for e in w.weigh(LINKAGE, samples, cal, circuit=CIRCUIT)[0]
                     if e.kind == 'lift'][0] for cal in (calibration, _plain()))
    assert abs(right.payload_kg - 3000.0) < 50.0 < abs(wrong.payload_kg - 3000.0)


def test_invalid_windows_are_skipped_with_their_reason(calibration):
    stopped = _samples(3000.0, 1.0, 31, r3_top=1.8)          # stops inside the window
    done, skipped = w.weigh(LINKAGE, stopped, calibration, circuit=CIRCUIT)
    assert not [e for e in done if e.kind == 'lift']
    assert any(s.kind == 'lift' and s.reason.startswith('reversal') for s in skipped)
    m = LINKAGE.mechanism
    on_stop = _samples(3000.0, 1.0, 32, r8_start=m.r8_max)    # bucket cylinder on its stop
    done, skipped = w.weigh(LINKAGE, on_stop, calibration, circuit=CIRCUIT)
    assert not done
    assert any(s.reason.startswith('against a stop: the bucket cylinder') for s in skipped)
    good = _samples(3000.0, 1.0, 33)
    win = [x for x in w.windows(LINKAGE, good, calibration.settings) if x.kind == 'lift'][0]
    p = good.p.copy()
    p[win.start + 10: win.start + 20, 0] = LINKAGE.relief_pressure
    done, skipped = w.weigh(LINKAGE, replace(good, p=p), calibration, circuit=CIRCUIT)
    assert not [e for e in done if e.kind == 'lift']
    assert any(s.reason.startswith('relief open: p_lift_piston') for s in skipped)


def test_calibration_file_round_trip(calibration, tmp_path):
    path = tmp_path / 'cal.yaml'
    calibration.write(path)
    back = w.Calibration.read(path)
    assert back == calibration
    assert yaml.safe_load(path.read_text())['machine_key'] == KEY


def _csv(path, samples):
    write_columns(path, {'t': samples.t, 'r3': samples.r3, 'r8': samples.r8,
                         **{n: samples.p[:, k] for k, n in enumerate(w.SENSOR_COLUMNS[3:])}})


def _cli(capsys, *argv):
    status = cli.main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_the_command_line_calibrates_and_weighs(capsys, tmp_path, calibration):
    files = []
    for name, (kg, u, seed) in {'empty': (0.0, 1.0, 41), 'known': (5000.0, 0.8, 42),
                                'load': (2000.0, 0.7, 43)}.items():
        files.append(tmp_path / f'{name}.csv')
        _csv(files[-1], _samples(kg, u, seed))
    cal = tmp_path / 'cal.yaml'
    status, out, err = _cli(capsys, 'calibrate-weigh', str(files[0]), str(files[1]),
                            '--known', '0', '5000', '--out', str(cal))
    assert status == 0, err
    assert 'wrote' in out
    status, out, err = _cli(capsys, 'weigh', str(files[2]), '--calibration', str(cal), '--json')
    assert status == 0, err
    lifts = json.loads(out)['lifts']
    assert len(lifts) == 1 and set(lifts[0]) == {'t_start', 't_end', 'payload_kg', 'sigma_kg'}
    assert lifts[0]['payload_kg'] == pytest.approx(2000.0, abs=0.01 * RATED)


def _one_line(err):
    assert err.count('\n') == 1 and 'Traceback' not in err, err
    return err


def test_bad_input_is_one_line_and_exit_1(capsys, tmp_path, calibration):
    cal = tmp_path / 'cal.yaml'
    calibration.write(cal)
    good = _samples(1000.0, 1.0, 51)
    # Missing pressure columns.
    path = tmp_path / 'nopressure.csv'
    write_columns(path, {'t': good.t, 'r3': good.r3, 'r8': good.r8})
    status, _, err = _cli(capsys, 'weigh', str(path), '--calibration', str(cal))
    assert status == 1 and 'p_lift_piston' in _one_line(err)
    # A NaN sample.
    path = tmp_path / 'nan.csv'
    _csv(path, good)
    lines = path.read_text().splitlines()
    fields = lines[50].split(',')
    fields[4] = 'nan'
    lines[50] = ','.join(fields)
    path.write_text('\n'.join(lines) + '\n')
    status, _, err = _cli(capsys, 'weigh', str(path), '--calibration', str(cal))
    assert status == 1 and "'p_lift_annulus'" in _one_line(err) and 'finite' in err
    # A lift that never reaches the window.
    path = tmp_path / 'short.csv'
    _csv(path, _samples(1000.0, 1.0, 52, r3_top=1.5))
    status, _, err = _cli(capsys, 'weigh', str(path), '--calibration', str(cal))
    assert status == 1 and 'never reaches the weighing window' in _one_line(err)
    # A calibration of another machine (one body's mass differs).
    from wheel_loader_kinematics.loader.hinge import builtin_loader_path
    data = yaml.safe_load(builtin_loader_path().read_text(encoding='utf-8'))
    data['bodies']['bucket']['mass'] = 1600.0
    path = tmp_path / 'good.csv'
    _csv(path, good)
    cal_other = tmp_path / 'cal_other.yaml'
    replace(calibration, machine_key=w.machine_key(data)).write(cal_other)
    status, _, err = _cli(capsys, 'weigh', str(path), '--calibration', str(cal_other))
    assert status == 1 and 'not of' in _one_line(err) and 'calibrate' in err
    status, _, err = _cli(capsys, 'calibrate-weigh', str(path), '--known', '0', '5',
                          '--out', str(cal_other))
    assert status == 2 and '--known' in _one_line(err)


def test_option_tables_match_the_parsers():
    for title, parser in (('`wheel-loader-kinematics weigh`', command._weigh_parser()),
                          ('`wheel-loader-kinematics calibrate-weigh`',
                           command._calibrate_parser())):
        names = set()
        for action in parser._actions:
            if action.dest != 'help':
                names.update(action.option_strings or [str(action.metavar or action.dest)])
        documented = {re.findall(r'`([^`]+)`', line.split('|')[1])[0].split()[0]
                      for line in section(title).splitlines()
                      if line.startswith('| `')}
        assert documented == names, title
