"""
The standard deviation of a weighing (sigma_kg) against the spread of the estimates it describes.

Independent truth is the Monte Carlo of the sensors: one noise-free lift of
the hydraulic plant, sensed again and again with fresh noise (the
estimates' spread is what sigma_kg claims), and calibrations from the
calibration lifts sensed with fresh noise (the spread of a noise-free
lift's estimate over them is the calibration's part).  Then the coverage:
over a seeded set of lifts at the bench's commands and payloads, weighed
with one calibration, the fraction within 2 sigma_kg is that of 95 %, and
sigma_kg is not inflated beyond the errors it describes.
"""

from dataclasses import replace
import math

import numpy as np
import pytest
from wheel_loader_kinematics.descriptions import load_description
from wheel_loader_kinematics.estimation import weighing as w
from wheel_loader_kinematics.estimation.lifts import record_lift, sense, SensorNoise
from wheel_loader_kinematics.hydraulics.circuit import load_circuit
import yaml

LINKAGE, CIRCUIT = load_circuit('loader_5t')
KEY = w.machine_key(load_description('loader_5t')[1])
NOISE = SensorNoise()
#: The calibration lifts of bench/bench_weighing.py: (payload kg, lift command).
CALIBRATION = ((0.0, 1.0), (0.0, 0.3), (5000.0, 1.0), (5000.0, 0.3))


def _exact(kg, u, **kw):
    """Return the noise-free sensor columns of a lift (the plant's truth, sensed exactly)."""
    return record_lift(LINKAGE, CIRCUIT, kg, u, noise=None, **kw)


@pytest.fixture(scope='module')
def calibration_lifts():
    return [(_exact(kg, u), kg) for kg, u in CALIBRATION]


def _calibrate(lifts, seed):
    records = [(w.Samples.from_columns(sense(cols, NOISE, seed + k)), kg)
               for k, (cols, kg) in enumerate(lifts)]
    return w.calibrate(LINKAGE, records, KEY, circuit=CIRCUIT)


def _lift(samples, cal):
    done, skipped = w.weigh(LINKAGE, samples, cal, circuit=CIRCUIT)
    lifts = [e for e in done if e.kind == 'lift']
    assert len(lifts) == 1, skipped
    return lifts[0]


@pytest.fixture(scope='module')
def exact_calibration(calibration_lifts):
    """Return the calibration of noise-free lifts: the truth's friction, no calibration noise."""
    records = [(w.Samples.from_columns(cols), kg) for cols, kg in calibration_lifts]
    return w.calibrate(LINKAGE, records, KEY, circuit=CIRCUIT)


@pytest.mark.parametrize('kg, u', [(3000.0, 1.0), (6000.0, 0.3)])
def test_sigma_is_the_spread_of_the_estimate_over_the_sensors_noise(exact_calibration, kg, u):
    """40 noisy senses of one lift: their sd is the sigma_kg each reports (to its sampling)."""
    cols = _exact(kg, u)
    found = [_lift(w.Samples.from_columns(sense(cols, NOISE, 700 + s)), exact_calibration)
             for s in range(40)]
    spread = float(np.std([e.payload_kg for e in found], ddof=1))
    sigma = float(np.median([e.sigma_kg for e in found]))
    # The sd of 40 normal samples is within 22 % of the truth 95 % of the time.
    assert 0.75 * spread < sigma < 1.3 * spread, (sigma, spread)
    # One record's sigma hardly depends on the noise drawn (it is no sample variance).
    assert np.std([e.sigma_kg for e in found]) < 0.1 * sigma


def test_the_calibrations_covariance_is_the_spread_over_calibrations(calibration_lifts):
    """A noise-free lift weighed with 10 calibrations: its sd is the calibration's sigma."""
    samples = w.Samples.from_columns(_exact(3000.0, 1.0))
    found = [_lift(samples, _calibrate(calibration_lifts, 100 * s)) for s in range(10)]
    errors = np.array([e.payload_kg - 3000.0 for e in found])
    sigma = float(np.median([e.sigma_kg for e in found]))
    rms = float(np.sqrt(np.mean(errors ** 2)))     # the truth is known: rms about 0, not the mean
    # The rms of 10 normal samples is within 0.55..1.45 of the truth 99 % of the time.
    assert 0.55 * sigma < rms < 1.45 * sigma, (rms, sigma, errors)


def _binomial_floor(n, p, tail):
    """Return the largest k with P(X < k) <= tail, X ~ Binomial(n, p)."""
    total, k = 0.0, 0
    while True:
        total += math.comb(n, k) * p ** k * (1.0 - p) ** (n - k)
        if total > tail:
            return k
        k += 1


def test_two_sigma_covers_95_percent_of_seeded_lifts(calibration_lifts):
    """The bench's sweep, smaller: 100 lifts (0.3-1.0, 0-6000 kg, 5 seeds), one calibration."""
    cal = _calibrate(calibration_lifts, 1000)
    errors, sigmas = [], []
    for u in (0.3, 0.55, 0.8, 1.0):
        for kg in (0.0, 1500.0, 3000.0, 4500.0, 6000.0):
            cols = _exact(kg, u, hold_s=0.5)
            for seed in range(5):
                e = _lift(w.Samples.from_columns(sense(cols, NOISE, seed * 100 + int(kg)
                                                       + int(100 * u))), cal)
                errors.append(e.payload_kg - kg)
                sigmas.append(e.sigma_kg)
    errors, sigmas = np.array(errors), np.array(sigmas)
    within = int(np.sum(np.abs(errors) <= 2.0 * sigmas))
    # At 95.45 % coverage, fewer than this many of 100 (90) within 2 sigma happen 1 % of the
    # time; the standard deviation of the fit's residuals alone gave 85.
    assert within >= _binomial_floor(len(errors), 0.9545, 0.01), (within, len(errors))
    # sigma describes the errors, not a bound far beyond them.
    assert np.median(sigmas) < 1.5 * np.sqrt(np.mean(errors ** 2))


def test_the_covariance_round_trips_and_bad_covariance_is_one_line(exact_calibration, tmp_path):
    covariance = ((4.0, 1.0, 0.0, 0.0), (1.0, 9.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0),
                  (0.0, 0.0, 0.0, 2.0))
    cal = replace(exact_calibration, covariance=covariance)
    path = tmp_path / 'cal.yaml'
    cal.write(path)
    assert w.Calibration.read(path).covariance == cal.covariance
    data = yaml.safe_load(path.read_text())
    for bad in ([[1.0, 2.0]], [[1.0, 0.0, 0.0, 0.0]] * 3 + [[0.0, 0.0, 0.0, math.nan]], 3.0):
        path.write_text(yaml.safe_dump({**data, 'covariance': bad}))
        with pytest.raises(w.CalibrationError, match='covariance') as info:
            w.Calibration.read(path)
        assert '\n' not in str(info.value)
