"""
Holds of the arm after a part-lever lift: the lift resonance, its weighing and its detection.

After a lift at spool command 0.3 on loader_5t the arm rings in its lift
mode (4.5 Hz, damping ratio about 0.02: the oil springs of the closed
chambers against the arm and the payload): r3' swings by +-25 mm/s, the
sensed lift force by +-230 kN about the statics' holding force, while r3
moves by +-1 mm.  Checked against independent truth: the filters against
the closed-form derivatives of a sine; the rates by the oil against the
closed-form pressures of closed chambers (mass conservation, constant
bulk modulus); on the hydraulic plant, the declared holds against the
plant's own rate and the payload simulated.
"""

import math

import numpy as np
import pytest
from wheel_loader_kinematics.descriptions import load_description
from wheel_loader_kinematics.estimation import weighing as w
from wheel_loader_kinematics.estimation.lifts import record_lift
from wheel_loader_kinematics.hydraulics.circuit import load_circuit

LINKAGE, CIRCUIT = load_circuit('loader_5t')
KEY = w.machine_key(load_description('loader_5t')[1])
RATED = LINKAGE.bucket.rated_load
SETTINGS = w.Settings.default(LINKAGE)
#: The manual's bound on a noise-free hold (doc/estimation.md, "Accuracy"): 0.05 % of rated.
HELD = 0.0005 * RATED


def _sine(f, n=600, dt=0.01, amplitude=1e-3):
    t = dt * np.arange(n)
    return t, 1.8 + amplitude * np.sin(2.0 * math.pi * f * t)


@pytest.mark.parametrize('f', [0.5, 2.0, 4.47, 8.0])
def test_the_pressures_filter_keeps_the_inertia_of_the_accelerations(f):
    """A force m r'' filtered as the pressures is m times the weigher's acceleration."""
    t, r = _sine(f)
    w_ = 2.0 * math.pi * f
    exact = -w_ * w_ * (r - 1.8)            # r'' in closed form
    p = np.stack([exact] * 4, -1)
    samples = w.Samples(t=t, r3=r, r8=np.full_like(t, 1.7), p=p)
    _, _, a3, *_ = w._smooth(samples, SETTINGS)
    filtered = w._smooth_pressures(samples, SETTINGS)[:, 0]
    inner = slice(60, -60)
    # The sampled sine's second difference is r'' (2 - 2 cos(w dt)) / (w dt)^2.
    tol = 0.01 * w_ * w_ * 1e-3 * (1.0 + (w_ * 0.01) ** 2)
    assert filtered[inner] == pytest.approx(a3[inner], abs=tol)


def _closed_chambers(t, r3, r8, p0=(12e6, 4e6, 7e6, 5e6)):
    """Pressures of closed chambers: p = p0 - beta ln(V / V0), the oil's mass conserved."""
    m = LINKAGE.mechanism
    beta = CIRCUIT.bulk_modulus
    out = []
    for k, (cyl, ch, r, lo, hi) in enumerate((
            (LINKAGE.cylinders()[0], CIRCUIT.lift_cylinder, r3, m.r3_min, m.r3_max),
            (LINKAGE.cylinders()[1], CIRCUIT.bucket_cylinder, r8, m.r8_min, m.r8_max))):
        va = ch.dead_volume_piston + cyl.piston_area * (r - lo)
        vb = ch.dead_volume_annulus + cyl.annulus_area * (hi - r)
        out += [p0[2 * k] - beta * np.log(va / va[0]), p0[2 * k + 1] - beta * np.log(vb / vb[0])]
    return w.Samples(t=t, r3=r3, r8=r8, p=np.stack(out, -1))


def test_the_rates_by_the_oil_are_the_pistons_rates():
    t, r3 = _sine(1.0, amplitude=2e-3)
    r8 = 1.7 + 1e-3 * np.cos(2.0 * math.pi * 1.5 * t)
    v = w.oil_rates(LINKAGE, CIRCUIT, _closed_chambers(t, r3, r8), SETTINGS)
    inner = slice(10, -10)
    truth3 = 2e-3 * 2.0 * math.pi * np.cos(2.0 * math.pi * t)
    truth8 = -1e-3 * 3.0 * math.pi * np.sin(2.0 * math.pi * 1.5 * t)
    assert v[inner, 0] == pytest.approx(truth3[inner], abs=3e-4)
    assert v[inner, 1] == pytest.approx(truth8[inner], abs=3e-4)
    # A still arm at constant pressures has none; the lengths' noise does not enter.
    still = w.Samples(t=t, r3=1.8 + np.random.default_rng(1).normal(0, 1e-3, len(t)),
                      r8=np.full_like(t, 1.7), p=np.full((len(t), 4), 8e6))
    assert np.max(np.abs(w.oil_rates(LINKAGE, CIRCUIT, still, SETTINGS))) < 1e-6


def _record(hold_s, noise=None, seed=12):
    kw = {} if noise else {'noise': None}
    return record_lift(LINKAGE, CIRCUIT, 6000.0, 0.3, seed=seed, rest_s=3.0, hold_s=hold_s, **kw)


@pytest.fixture(scope='module')
def calibration():
    records = [(w.Samples.from_columns(record_lift(LINKAGE, CIRCUIT, kg, u, seed=seed)), kg)
               for seed, (kg, u) in enumerate(((0.0, 1.0), (0.0, 0.3), (5000.0, 1.0),
                                               (5000.0, 0.3)))]
    return w.calibrate(LINKAGE, records, KEY, circuit=CIRCUIT)


@pytest.fixture(scope='module')
def part_lever():
    """6000 kg lifted at 0.3 and held 4 s, noise-free: the arm rings through the hold."""
    return _record(4.0)


def _closed(cols):
    """Index of the first sample with the lift spool's command back at zero, after the lift."""
    cmd = cols['truth_lift_command']
    return int(np.flatnonzero(cmd > 0.0)[-1]) + 1


def test_the_arm_rings_after_a_part_lever_lift(part_lever):
    """The plant's truth: the rate swings well beyond hold_speed while r3 hardly moves."""
    k = _closed(part_lever)
    t = part_lever['t']
    late = (t > t[k] + 2.0) & (t < t[k] + 3.0)
    rate = part_lever['truth_r3_dot'][late]
    assert np.max(np.abs(rate)) > 2.0 * SETTINGS.hold_speed
    assert np.ptp(part_lever['r3'][late]) < 2e-3
    s = w.Samples.from_columns(part_lever)
    v = w.oil_rates(LINKAGE, CIRCUIT, s, SETTINGS)[:, 0]
    assert np.max(np.abs(v[late])) > SETTINGS.hold_speed    # the oil sees it


def test_a_ringing_arm_weighs_its_payload(calibration, part_lever):
    """Two seconds of the ringing weighed as one window: within the held bound."""
    s = w.Samples.from_columns(part_lever)
    k = _closed(part_lever)
    a, b = k + 150, k + 350
    assert np.max(np.abs(part_lever['truth_r3_dot'][a:b])) > 2.0 * SETTINGS.hold_speed
    e = w.weigh_window(LINKAGE, s, calibration, w.Window('hold', a, b, s.t[a], s.t[b - 1]),
                       circuit=CIRCUIT)
    assert e.payload_kg == pytest.approx(6000.0, abs=HELD)


@pytest.mark.parametrize('hold_s', [4.0, 8.0])
def test_a_hold_is_declared_only_when_the_arm_is_still(calibration, part_lever, hold_s):
    """Each declared hold: the plant's rate below hold_speed, the payload within 2.5 kg."""
    cols = part_lever if hold_s == 4.0 else _record(hold_s)
    s = w.Samples.from_columns(cols)
    done, skipped = w.weigh(LINKAGE, s, calibration, circuit=CIRCUIT)
    assert not skipped
    holds = [e for e in done if e.kind == 'hold']
    lift_end = s.t[_closed(cols)]
    for e in holds:
        inside = (s.t >= e.t_start) & (s.t <= e.t_end)
        assert np.max(np.abs(cols['truth_r3_dot'][inside])) < SETTINGS.hold_speed, e
        assert e.payload_kg == pytest.approx(6000.0, abs=HELD), e
    assert [e.t_start < lift_end for e in holds] == [True] + [False] * (hold_s > 4.0)


def test_a_ringing_hold_is_refused_with_noisy_sensors(calibration):
    """With the sensors' noise the oil still sees the ringing; the still bottom stays a hold."""
    cols = _record(4.0, noise=True, seed=5)
    s = w.Samples.from_columns(cols)
    found = [x for x in w.windows(LINKAGE, s, calibration.settings, CIRCUIT) if x.kind == 'hold']
    assert [x.t_start < s.t[_closed(cols)] for x in found] == [True]
    # Without the circuit only the length's slope is seen: the ringing passes for a hold.
    blind = [x for x in w.windows(LINKAGE, s, calibration.settings) if x.kind == 'hold']
    assert len(blind) == 2
