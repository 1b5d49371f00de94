"""
The machine on the ground: the drive: section, the axle loads, traction and the stop rule.

Independent truths: the lever rule by hand from the description's numbers
(a machine at rest, and a load hung at the bucket pivot); in an absent pile
the required traction is the rolling resistance of the machine's weight
plus its mass times the travel's acceleration, the acceleration by central
differences of the run's own speeds; a drive with too little adhesion
stops the machine (its travel constant over the steps it slips, the later
advances the programme's own increments), one with ample traction changes
nothing of the run, to the last bit; the section's bad values are one line
naming ``drive.KEY``.
"""

import copy
import math

import numpy as np
import pytest
from wheel_loader_kinematics.descriptions import load_machine
from wheel_loader_kinematics.digging.drive import axle_loads, Drive, drive_from_dict, DriveError
from wheel_loader_kinematics.digging.run import (
    default_survey,
    digging_run,
    DigProgramme,
    Keyframe,
    LOADING_PILE,
    LOADING_PROGRAMME,
)
from wheel_loader_kinematics.kinematics.compound import forward
from wheel_loader_kinematics.loader.hinge import builtin_loader_path
from wheel_loader_kinematics.loader.tipping import carry_state, machine_com
import yaml

G = 9.80665


@pytest.fixture(scope='module')
def five_t():
    return load_machine('loader_5t')


@pytest.fixture(scope='module')
def numbers():
    """Return the description's numbers, read from the YAML here (not through the package)."""
    return yaml.safe_load(builtin_loader_path().read_text(encoding='utf-8'))


def test_a_machine_at_rest_stands_on_its_axles_by_the_lever_rule(five_t, numbers):
    m = numbers['machine']
    mass, (cx, cz), xf, xr = m['mass'], m['com'], m['front_axle_x'], m['rear_axle_x']
    # At the carry pose the machine's centre is the description's com.
    com, _ = machine_com(five_t.linkage, carry_state(five_t.linkage))
    assert com == pytest.approx((cx, cz), abs=1e-9)
    front, rear = axle_loads(five_t.machine_data, com, (0.0, 0.0), 0.0, (2.0, 0.5))
    weight = mass * G
    assert front + rear == pytest.approx(weight, rel=1e-12)
    assert front == pytest.approx(weight * (cx - xr) / (xf - xr), rel=1e-9)      # 64.3 kN
    assert rear == pytest.approx(weight * (xf - cx) / (xf - xr), rel=1e-9)
    # A 10 kN load hung at a point 2 m ahead of the front axle: the front takes 10 (2 - xr) / L,
    # the rear gives up 10 * 2 / L; a moment of 5 kN m nose down moves 5 / L from rear to front.
    front2, rear2 = axle_loads(five_t.machine_data, com, (0.0, -10.0e3), -5.0e3, (2.0, 0.5))
    span = xf - xr
    assert front2 - front == pytest.approx(10.0e3 * (2.0 - xr) / span + 5.0e3 / span, rel=1e-12)
    assert rear2 - rear == pytest.approx(-10.0e3 * 2.0 / span - 5.0e3 / span, rel=1e-12)
    # Accelerating forward moves M a h / L from the front to the rear (h the centre's height).
    front3, rear3 = axle_loads(five_t.machine_data, com, (0.0, 0.0), 0.0, (2.0, 0.5), 0.5)
    assert front - front3 == pytest.approx(mass * 0.5 * cz / span, rel=1e-12)
    assert rear3 - rear == pytest.approx(mass * 0.5 * cz / span, rel=1e-12)


def test_in_an_absent_pile_the_traction_is_rolling_resistance_and_inertia(five_t, numbers):
    drive = five_t.drive
    run = digging_run(five_t.linkage, 'gravel', LOADING_PROGRAMME, pile=None, drive=drive)
    assert np.all(run.resistance == 0.0) and np.all(run.contents_mass == 0.0)
    mass = numbers['machine']['mass']
    f_r = numbers['drive']['rolling_resistance']
    np.testing.assert_allclose(run.front_axle_load + run.rear_axle_load, mass * G, rtol=1e-12)
    moving = run.machine_speed > 0.0
    assert moving.sum() > 60 and not run.slip.any()
    # The travel's acceleration by central differences of the run's speeds (h = 0.05 s).
    h = run.t[1] - run.t[0]
    inner = np.flatnonzero(moving[1:-1] & moving[:-2] & moving[2:]) + 1
    knots = [f.t for f in LOADING_PROGRAMME.keyframes]   # the cubics' acceleration jumps there
    inner = np.array([k for k in inner if min(abs(run.t[k] - knot) for knot in knots) > 1e-9])
    a = (run.machine_speed[inner + 1] - run.machine_speed[inner - 1]) / (2.0 * h)
    hand = f_r * mass * G + mass * a
    np.testing.assert_allclose(run.traction_required[inner], hand, rtol=0.0, atol=150.0)
    assert np.ptp(mass * a) > 5.0e3                  # the inertia is there to be checked
    # At constant speed (travel linear in time) the rolling resistance alone: 4942.6 N.
    steady = DigProgramme(keyframes=(Keyframe(0.0, 0.05, -0.05, 0.0),
                                     Keyframe(2.0, 0.05, -0.05, 0.6)))
    run = digging_run(five_t.linkage, 'gravel', steady, pile=None, drive=drive)
    np.testing.assert_allclose(run.traction_required, f_r * mass * G, rtol=1e-9)
    assert f_r * mass * G == pytest.approx(4942.55, abs=0.01)


def _survey(linkage, material):
    return default_survey(linkage, material, LOADING_PROGRAMME, LOADING_PILE)


def test_when_the_resistance_exceeds_the_adhesion_limit_the_machine_stops_and_slips(five_t):
    linkage = five_t.linkage
    slippery = Drive(rimpull=five_t.drive.rimpull, rated_power=five_t.drive.rated_power,
                     adhesion=0.05)
    run = digging_run(linkage, 'gravel', LOADING_PROGRAMME, pile=_survey(linkage, 'gravel'),
                      drive=slippery)
    planned = digging_run(linkage, 'gravel', LOADING_PROGRAMME, pile=_survey(linkage, 'gravel'))
    slipped = np.flatnonzero(run.slip)
    assert slipped.size > 20 and run.slip.max() == 1.0
    # Where it slips it stands: the travel is the step before's, the speed 0, and the required
    # traction exceeded the available.
    assert np.all(run.machine_x[slipped] == run.machine_x[slipped - 1])
    assert np.all(run.machine_speed[slipped] == 0.0)
    assert np.all(run.traction_required[slipped] > run.traction_available[slipped])
    # Where it moves, it advances by the programme's own increment: it does not catch up.
    moved = np.setdiff1d(np.arange(1, run.t.size), slipped)
    np.testing.assert_allclose(np.diff(run.machine_x)[moved - 1],
                               np.diff(planned.machine_x)[moved - 1], rtol=0.0, atol=1e-12)
    assert run.machine_x[-1] < planned.machine_x[-1] - 0.5
    # The dig's own figures: the loader_5t drive (adhesion 0.55) in gravel does not slip.
    own = digging_run(linkage, 'gravel', LOADING_PROGRAMME, pile=_survey(linkage, 'gravel'),
                      drive=five_t.drive)
    assert not own.slip.any()
    used = own.traction_required / own.traction_available
    assert 0.9 < used.max() < 1.0


def test_the_loading_programme_fills_loader_5t_in_gravel_as_a_loader_does(five_t, numbers):
    """
    The default pass in gravel against a 5-t-class loader's published figures, not the model's.

    A pass of 4-6 t, a fill factor of 0.8-1.1 of the heaped capacity (Caterpillar Performance
    Handbook, bucket fill factors of loose aggregates and loam), the bucket filled in 4-10 s;
    every chamber within the YAML's 18 MPa main relief, the force over the area of its bores;
    the traction within the tyres' adhesion (no slip), and the engine within its rated power.
    The heaped capacity is ISO 7546's on the outline (doc/digging.md, 3.160 m^3), held here
    within 6 % of the description's nominal 3.0 m^3.
    """
    from wheel_loader_kinematics.digging.material import PRESETS
    from wheel_loader_kinematics.digging.summary import engine_powers
    from wheel_loader_kinematics.loader.metrics import bucket_capacity

    linkage = five_t.linkage
    run = digging_run(linkage, 'gravel', LOADING_PROGRAMME, pile=_survey(linkage, 'gravel'),
                      drive=five_t.drive)
    payload = float(run.contents_mass[-1])
    heaped = bucket_capacity(linkage)['heaped']
    assert abs(heaped / numbers['bucket']['capacity'] - 1.0) < 0.06
    assert 4000.0 <= payload <= 6000.0
    assert 0.8 <= payload / (PRESETS['gravel'].loose_density * heaped) <= 1.1
    cutting = run.t[run.cutting]
    assert 4.0 <= cutting[-1] - cutting[0] <= 10.0
    relief = numbers['relief_pressure']
    for force, key in ((run.lift_force, 'lift_cylinder'), (run.bucket_force, 'bucket_cylinder')):
        c = numbers[key]
        piston = c['count'] * math.pi * c['bore'] ** 2 / 4.0
        annulus = c['count'] * math.pi * (c['bore'] ** 2 - c['rod'] ** 2) / 4.0
        assert force.max() / piston <= relief and -force.min() / annulus <= relief, key
    assert np.all(run.traction_required <= run.traction_available) and not run.slip.any()
    assert engine_powers(run).max() <= numbers['drive']['rated_power']


def test_a_very_cohesive_pile_stops_the_machine(five_t):
    linkage = five_t.linkage
    stiff = {'preset': 'clay_loam', 'name': 'stiff_clay', 'cohesion': 80.0e3,
             'adhesion': 20.0e3}
    run = digging_run(linkage, stiff, LOADING_PROGRAMME, pile=_survey(linkage, stiff),
                      drive=five_t.drive)
    assert run.slip.max() == 1.0
    slipped = np.flatnonzero(run.slip)
    assert np.all(run.machine_x[slipped] == run.machine_x[slipped - 1])


def test_ample_traction_changes_nothing_of_the_run(five_t):
    linkage = five_t.linkage
    ample = Drive(rimpull=((0.0, 1.0e6), (1.0, 1.0e6)), rated_power=5.0e6, adhesion=1.5)
    survey = _survey(linkage, 'dry_sand')
    run = digging_run(linkage, 'dry_sand', LOADING_PROGRAMME, pile=survey, drive=ample)
    bare = digging_run(linkage, 'dry_sand', LOADING_PROGRAMME, pile=survey)
    assert bare.drive is None and bare.slip is None
    for name in ('machine_x', 'machine_speed', 'lift_force', 'bucket_force', 'wrench',
                 'resistance', 'depth', 'contents_area', 'contents_mass', 'pile_mass'):
        assert np.array_equal(getattr(run, name), getattr(bare, name)), name


def _section(**change):
    data = yaml.safe_load(builtin_loader_path().read_text(encoding='utf-8'))['drive']
    data = copy.deepcopy(data)
    data.update(change)
    return {k: v for k, v in data.items() if v is not None}


@pytest.mark.parametrize(('change', 'says'), [
    ({'adhesion': 2.0}, 'drive.adhesion = 2.0: expected a number > 0 and <= 1.5'),
    ({'adhesion': -0.5}, 'drive.adhesion = -0.5'),
    ({'rolling_resistance': -0.01}, 'drive.rolling_resistance = -0.01'),
    ({'rated_power': -162.0e3}, 'drive.rated_power = -162000.0'),
    ({'rated_power': 100.0e3}, "drive.rated_power = 100000.0: below the rimpull curve's power"),
    ({'rimpull': [[0.0, 140.0e3], [1.0, 150.0e3]]},
     'drive.rimpull[1] = [1.0, 150000.0]: above the rimpull at 0 m/s'),
    ({'rimpull': [[0.5, 140.0e3], [1.0, 100.0e3]]}, 'drive.rimpull[0]'),
    ({'rimpull': [[0.0, 140.0e3], [0.0, 100.0e3]]}, 'drive.rimpull[1]'),
    ({'rimpull': [[0.0, 140.0e3], [1.0, -1.0]]}, 'drive.rimpull[1]'),
    ({'rimpull': [[0.0, 140.0e3], [1.0, 'x']]}, 'drive.rimpull[1]'),
    ({'rimpull': [[0.0, 140.0e3]]}, 'drive.rimpull'),
    ({'rimpull': None}, "missing key 'rimpull'"),
    ({'hydraulic_efficiency': 1.2}, 'drive.hydraulic_efficiency = 1.2'),
    ({'adhesion': 'high'}, 'drive.adhesion'),
    ({'rimpul': [[0.0, 1.0]]}, 'unknown key(s) rimpul'),
])
def test_a_bad_drive_is_one_line_naming_the_key(change, says):
    with pytest.raises(DriveError) as caught:
        drive_from_dict(_section(**change))
    message = str(caught.value)
    assert '\n' not in message and says in message, message
    assert caught.value.path.startswith('drive')


def test_the_section_reads_with_its_defaults():
    drive = drive_from_dict({'rimpull': [[0.0, 1.0e5], [2.0, 5.0e4]], 'rated_power': 1.2e5})
    assert (drive.adhesion, drive.rolling_resistance, drive.hydraulic_efficiency) == \
        (0.45, 0.03, 0.6)
    assert drive.rimpull_at(1.0) == 7.5e4 and drive.rimpull_at(2.5) == 0.0
    # The curve's greatest power lies inside the segment: F = 1e5 - 2.5e4 v, v F at v = 2.
    assert drive.curve_power() == pytest.approx(1.0e5)
    inner = Drive(rimpull=((0.0, 1.0e5), (4.0, 0.0)), rated_power=1.0e5)
    assert inner.curve_power() == pytest.approx(1.0e5 * 2.0 / 2.0)   # v = 2, F = 5e4


def test_the_engine_power_is_the_cylinders_over_their_efficiency_and_the_drives_share(five_t):
    from wheel_loader_kinematics.digging.summary import engine_powers

    linkage = five_t.linkage
    run = digging_run(linkage, 'gravel', LOADING_PROGRAMME, pile=_survey(linkage, 'gravel'),
                      drive=five_t.drive)
    power = engine_powers(run)
    hydraulic = np.maximum(run.lift_force * run.r3_dot, 0.0) \
        + np.maximum(run.bucket_force * run.r8_dot, 0.0)
    curve = np.array(five_t.drive.rimpull)
    rimpull = np.interp(run.planned_speed, curve[:, 0], curve[:, 1], right=0.0)
    hand = hydraulic / 0.6 + 162.0e3 * np.maximum(run.traction, 0.0) / rimpull
    np.testing.assert_allclose(power, hand, rtol=1e-12)
    state = forward(linkage.mechanism, float(run.r3[0]), float(run.r8[0]))
    assert math.isfinite(float(state.theta2))
